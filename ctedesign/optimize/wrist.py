"""The VS-Wrist transmission in the optimizer: maximise the coupler stiffness range (seed 001, Sect. 8.4).

A candidate is the study with its ``[optimize.variables]`` (``transmission.<field>`` paths) changed.
Everything is evaluated in the neutral posture, where the three legs carry the same deflection
-delta_ref and the unloaded equilibrium is the posture itself:

- K_0 = smallest eigenvalue of K_u at zero preload, K_top = smallest eigenvalue of K_u at the top of
  the preload command range delta_top = saturation preload: where the motor torque reaches its limit
  (or the lever end stop, when that comes first). In the neutral posture K_u is isotropic (both
  eigenvalues equal), so the smallest eigenvalue is also the norm;
- objective ``stiffness_range``: minimise -(K_top - K_0) / (K_top - K_0 of the study's own design),
  i.e. maximise the span of the coupler stiffness in N*mm/rad;
- constraints (feasible when >= 0):
  ``motor_torque`` = 1 - motor torque at delta_top / limit (the torque grows with the preload, so
  this covers the whole range 0..delta_top; zero when the motor limit sets delta_top, as it does by
  the definition of saturation, positive when the lever end stop comes first),
  ``spring_extension`` = 1 - extension of the more stretched spring at delta_top / its maximum (the
  extension grows with the preload, so the top of the range is the worst case),
  ``deflection_margin`` = (lever end-stop deflection - delta_top) / margin - 1: the link must still
  deflect ``deflection_margin_rad`` (``[optimize]``, default :data:`DEFAULT_DEFLECTION_MARGIN_RAD`)
  beyond the top preload before a lever hits its end stop, room for the payload and the posture.
  Without it the optimum is a lever driven against its toggle, where delta'(gamma) -> 0 and the
  stiffness grows without bound (a lab curiosity, not a controllable wrist),
  ``frame_fit`` = 1 - width of both branches / frame side (D sin 60 deg);
  with a ``[requirements]`` table also ``stiffness_low`` = (low - K_0) / low and ``stiffness_high``
  = (K_top - high) / high (less :data:`REQUIREMENT_MARGIN`): the range must still cover the required
  one, so that maximising the span cannot buy a high K_top with a stiff softest setting.
Objective ``stiffness_ratio`` maximises K_top / K_0 instead, with the same constraints.
A transmission that cannot be built (pulleys touching, tendon too short or too long, toggle inside
the lever travel...) is infeasible with ``validity`` = -1. The physics is evaluated on a copy without
the extension limit so that an over-stretched spring is a graded constraint, not an error.
"""

import math

import numpy as np

from .core import DesignProblem, Evaluation
from ..wrist.analysis import transmission_curve
from ..wrist.control import motor_references
from ..wrist.statics import Wrist, saturation_preload

#: default deflection the link must keep beyond the top preload before a lever end stop (rad);
#: the shipped wrist keeps 0.232 rad
DEFAULT_DEFLECTION_MARGIN_RAD = math.radians(10.0)
#: the stiffness_low/high constraints keep this relative distance from the required values, so that
#: a design at an active constraint still passes `validate` after the solver's feasibility tolerance
REQUIREMENT_MARGIN = 1e-5
#: wrist objective -> the metric it maximises
OBJECTIVE_METRICS = {"stiffness_range": "stiffness_range_Nmm_per_rad", "stiffness_ratio": "stiffness_ratio"}
#: preload points (0..delta_top) of the K_u curve drawn by the before/after plot
PLOT_PRELOADS = 25
#: deflection points (-delta_top..delta_top) of the transmission curve drawn by the plot
PLOT_DEFLECTIONS = 41


def neutral_stiffness_Nmm_per_rad(wrist: Wrist, preload: float) -> float:
    """Smallest eigenvalue of K_u (N*mm/rad) in the neutral posture at preload ``preload`` (rad)."""
    posture = np.zeros(2)
    motors = motor_references(wrist.geometry, posture, preload)
    return float(np.linalg.eigvalsh(wrist.stiffness(posture, motors))[0])


def neutral_range(study) -> dict:
    """The numbers of the module docstring for a wrist study: stiffness (N*mm/rad) at zero and at the
    saturation preload, that preload (rad), the motor torque (N*mm) and spring extension (mm) there,
    what sets it and the packaging."""
    transmission = study.transmission
    free = transmission.without_limits()
    wrist = Wrist(study.geometry, free)
    top = saturation_preload(free)
    low, high = neutral_stiffness_Nmm_per_rad(wrist, 0.0), neutral_stiffness_Nmm_per_rad(wrist, top)
    # the motors hold -tau of the deflection -delta_ref; |tau| grows with the preload
    torque = abs(free.torque_Nmm(-top))
    pack = transmission.packaging()
    return dict(stiffness_zero_preload_Nmm_per_rad=low, stiffness_saturation_Nmm_per_rad=high,
                stiffness_range_Nmm_per_rad=high - low, stiffness_ratio=high / low, saturation_preload_rad=top,
                motor_torque_at_saturation_Nmm=torque, motor_torque_limit_Nmm=transmission.motor_torque_limit_Nmm,
                spring_extension_at_saturation_mm=transmission.spring_extension_mm(top),
                spring_max_extension_mm=transmission.spring_max_extension_mm,
                preload_limited_by="motor" if top < free.deflection_range_rad else "lever end stop",
                deflection_beyond_saturation_rad=free.deflection_range_rad - top,
                width_mm=pack["width_mm"], frame_width_mm=pack["frame_width_mm"])


class WristProblem(DesignProblem):
    """Candidate transmissions of a wrist study (module docstring)."""

    def __init__(self, study, progress=None):
        """``progress`` is not called: a wrist problem builds nothing before its first evaluation."""
        super().__init__(study)
        self.metric = OBJECTIVE_METRICS[self.settings.objective]
        self.requirements = study.requirements
        self.scale = abs(neutral_range(study)[self.metric]) or 1.0
        margin = self.settings.deflection_margin_rad
        self.deflection_margin_rad = DEFAULT_DEFLECTION_MARGIN_RAD if margin is None else margin

    def score(self, values: dict, candidate) -> Evaluation:
        metrics = neutral_range(candidate)
        constraints = {
            "motor_torque": 1.0 - metrics["motor_torque_at_saturation_Nmm"] / metrics["motor_torque_limit_Nmm"],
            "spring_extension": 1.0 - metrics["spring_extension_at_saturation_mm"] / metrics["spring_max_extension_mm"],
            "deflection_margin": metrics["deflection_beyond_saturation_rad"] / self.deflection_margin_rad - 1.0,
            "frame_fit": 1.0 - metrics["width_mm"] / metrics["frame_width_mm"],
        }
        if self.requirements is not None:
            low, high = self.requirements.stiffness_range_Nmm_per_rad
            constraints["stiffness_low"] = ((low - metrics["stiffness_zero_preload_Nmm_per_rad"]) / low
                                            - REQUIREMENT_MARGIN)
            constraints["stiffness_high"] = ((metrics["stiffness_saturation_Nmm_per_rad"] - high) / high
                                             - REQUIREMENT_MARGIN)
        objective = -metrics[self.metric] / self.scale
        return Evaluation(values, objective, constraints, metrics)

    def curve(self, study) -> dict:
        """Torque and stiffness of one transmission over +-delta_top and the neutral K_u against the
        preload 0..delta_top, for the before/after plot."""
        free = study.transmission.without_limits()
        top = saturation_preload(free)
        curve = transmission_curve(free, top, top / ((PLOT_DEFLECTIONS - 1) // 2))
        wrist = Wrist(study.geometry, free)
        preloads = np.linspace(0.0, top, PLOT_PRELOADS)
        curve["preload_rad"] = preloads.tolist()
        curve["coupler_stiffness_Nmm_per_rad"] = [neutral_stiffness_Nmm_per_rad(wrist, p) for p in preloads]
        return curve

