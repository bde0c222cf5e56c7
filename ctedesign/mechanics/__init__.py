"""The mechanics of one CTE: Exudyn beam statics (cte_statics: the torque curve, elastic filleted
roots) and dynamics (cte_dynamics: hysteresis loop, b1), section_stress (curved-bar hoop stress,
root Kt), validity (the beam model's domain) and fitting (cvxpy fits of the torque curve).

Layer 3 (mechanics): imports errors, materials and geometry."""

from .cte_statics import AnalysisSettings, BeamModel, BeamSection, BeamState, TorqueCurve, torque_curve

__all__ = ["AnalysisSettings", "BeamModel", "BeamSection", "BeamState", "TorqueCurve", "torque_curve"]
