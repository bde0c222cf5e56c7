"""Flexible-body models (Exudyn) of the compliant elements."""

from .cte_statics import AnalysisSettings, BeamModel, BeamSection, BeamState, TorqueCurve, torque_curve

__all__ = ["AnalysisSettings", "BeamModel", "BeamSection", "BeamState", "TorqueCurve", "torque_curve"]
