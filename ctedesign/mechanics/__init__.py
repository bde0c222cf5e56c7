"""The mechanics of one CTE: Exudyn beam statics (beam_section: the section and the analysis
settings; cte_statics: the beam model and the torque curve, elastic filleted roots; curve: the
TorqueCurve it gives) and dynamics (cte_dynamics: hysteresis loop, b1), root_zone (a root condensed
from the continuum), wide_section (the wide-strip section model), section_stress (curved-bar hoop
stress, root Kt), validity (the beam model's domain) and fitting (cvxpy fits of the torque curve).

Layer 3 (mechanics): imports errors, materials and geometry."""

from .beam_section import AnalysisSettings, BeamSection
from .cte_statics import BeamModel, torque_curve
from .curve import BeamState, TorqueCurve

__all__ = ["AnalysisSettings", "BeamModel", "BeamSection", "BeamState", "TorqueCurve", "torque_curve"]
