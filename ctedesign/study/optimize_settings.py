"""The ``[optimize]`` table of a study: what to optimise, over which design paths, how.

One table for both mechanisms: ``problem`` says which (``"cte"`` for CTE studies, ``"wrist"`` for
wrist studies, set by the loader from the study's tables) and picks the objectives allowed."""

import math
from dataclasses import dataclass, field

from ..errors import StudyError
from ..mechanics.root_zone import ROOT_ZONE_EVALUATIONS

#: objective name -> what it means
OBJECTIVES = {
    "max_torque": "maximise |torque| at the design deflection, peak stress <= limit over the range",
    "target_coefficients": "match target a1, a2 and/or a2/a1 of the quadratic fit, stress <= limit",
    "target_curve": "match target torque points [angle, torque], stress <= limit",
    "stiffness_range": "reach the [requirements] joint stiffness range with the largest stress margin",
}
#: wrist objective name -> what it means (ctedesign.optimize.wrist)
WRIST_OBJECTIVES = {
    "stiffness_range": "maximise the coupler stiffness range K_u(saturation preload) - K_u(0) in the neutral "
                       "posture, spring extension <= its maximum, geometry valid, fits the frame",
    "stiffness_ratio": "maximise K_u(saturation preload) / K_u(0) in the neutral posture, same constraints",
}
#: problem -> its objectives
PROBLEM_OBJECTIVES = {"cte": OBJECTIVES, "wrist": WRIST_OBJECTIVES}
METHODS = ("local", "cobyqa", "global")
#: CTE design checks an optimisation can enforce as constraints besides stress -> what they ask
DESIGN_CHECKS = {
    "bend_radius": "tightest centre-line bend radius >= min_bend_radius_per_thickness * H",
    "validity": "slenderness and ring walls inside the beam model's validity domain",
    "printable": "thinnest wall and narrowest gap of the exported outline within the [print] limits",
}
#: default smallest bend radius over H: R/(H/2) = 1.5, the validity domain's bound
DEFAULT_MIN_BEND_RADIUS_PER_THICKNESS = 0.75
#: root_zones = "reduced": the reduced zones are fitted over the variables' bounds narrowed to the
#: start plus or minus this fraction of each bound's span (the optimiser's neighbourhood)
REDUCED_ZONE_BOX = 0.1
#: largest optimize.stress_margin (a fraction of the allowed stress)
MAX_STRESS_MARGIN = 0.5
#: most worker processes of one optimisation or sweep on this machine
MAX_WORKERS = 256


@dataclass(frozen=True)
class OptimizeSettings:
    """Attributes:
        objective: a key of PROBLEM_OBJECTIVES[problem].
        bounds: design path -> (low, high) in the path's unit (mm, rad or N/mm).
        design_deflection_rad: signed angle where max_torque measures the torque; default the
            stiffening end of the analysis range.
        target_*: targets of target_coefficients (a1 N*mm/rad, a2 N*mm/rad^2, a2/a1 1/rad).
        target_torque_Nmm: ((angle_rad, torque_Nmm), ...) for target_curve.
        method: "local" (SLSQP, finite-difference gradients), "cobyqa" (COBYQA: a trust region on
            quadratic models through the evaluated designs, no finite differences; max_iterations
            counts its iterations, about one design each after the first 2 n + 1) or "global"
            (differential evolution).
        seed, max_iterations, workers (global: processes, -1 = all cores), population (global).
        problem: "cte" or "wrist", the mechanism the design paths belong to.
        deflection_margin_rad: wrist only: deflection the link keeps beyond the top preload before a
            lever end stop (rad); None: ctedesign.optimize.wrist.DEFAULT_DEFLECTION_MARGIN_RAD.
        design_checks: CTE only: the keys of DESIGN_CHECKS enforced as constraints (default all);
            those left out are still reported on the result as caveats.
        min_bend_radius_per_thickness: CTE only: the bend_radius check's bound, R_min / H.
        samples: CTE designs from a requirement (no ``bounds``): seeded Sobol samples of centre
            lines screened for validity and printability (a power of 2).
        starts: ... of those that pass, how many have their curve evaluated (in sample order).
        polishes: ... and from how many of the best of them SLSQP polishes.
        gradient_step: SLSQP's finite-difference step in the variables scaled to [0, 1]; None:
            ctedesign.optimize.core.GRADIENT_STEP, or for a design from a requirement
            REQUIREMENT_GRADIENT_STEP (wide enough to step over a root zone mesh's round-off).
        continuum_check: a design from a requirement is FEASIBLE only when the plane-stress
            continuum of its printed part (ctedesign.spring.verify) confirms its torque and peak
            stress at the ends of the analysis range; continuum_mesh_mm: that check's fine element
            size (mm; None: verify's default, H/2).
        root_zones: CTE only: how continuum root zones are evaluated (ROOT_ZONE_EVALUATIONS): "direct"
            or "reduced" (fitted over the variables' box, REDUCED_ZONE_BOX of their bounds about the start;
            the local method fits them again about its best design while that leaves the box, and the
            result is checked on direct zones).
        stress_margin: CTE only: the search holds the peak stress this fraction under the allowed
            stress (for what the search's model may miss: reduced zones, a finer root-zone model);
            the result's checks judge it against the allowed stress itself.
    """

    objective: str
    bounds: dict = field(default_factory=dict)
    design_deflection_rad: float | None = None
    target_a1_Nmm_per_rad: float | None = None
    target_a2_Nmm_per_rad2: float | None = None
    target_a2_over_a1_per_rad: float | None = None
    target_torque_Nmm: tuple = ()
    method: str = "local"
    seed: int = 0
    max_iterations: int = 100
    workers: int = 1
    population: int = 15
    problem: str = "cte"
    deflection_margin_rad: float | None = None
    design_checks: tuple[str, ...] = tuple(DESIGN_CHECKS)
    min_bend_radius_per_thickness: float = DEFAULT_MIN_BEND_RADIUS_PER_THICKNESS
    root_zones: str = "direct"
    samples: int = 256
    starts: int = 12
    polishes: int = 3
    gradient_step: float | None = None
    continuum_check: bool = True
    continuum_mesh_mm: float | None = None
    stress_margin: float = 0.0

    @property
    def from_requirement(self) -> bool:
        """No [optimize.variables]: optimize chooses them and their bounds (a CTE design from its
        requirement)."""
        return not self.bounds

    def __post_init__(self):
        if self.root_zones not in ROOT_ZONE_EVALUATIONS:
            raise StudyError(f"optimize.root_zones must be one of {', '.join(map(repr, ROOT_ZONE_EVALUATIONS))}, "
                             f"got {self.root_zones!r}")
        if not 0.0 <= self.stress_margin <= MAX_STRESS_MARGIN:
            raise StudyError(f"optimize.stress_margin must be a fraction of the allowed stress from 0 to "
                             f"{MAX_STRESS_MARGIN:g}, got {self.stress_margin:g}")
        if self.problem not in PROBLEM_OBJECTIVES:
            raise StudyError(f"optimize: unknown problem {self.problem!r} (known: {', '.join(PROBLEM_OBJECTIVES)})")
        objectives = PROBLEM_OBJECTIVES[self.problem]
        if not isinstance(self.objective, str) or self.objective not in objectives:
            raise StudyError(f"optimize.objective: unknown {self.objective!r} for a {self.problem} study "
                             f"(known: {', '.join(objectives)})")
        if self.method not in METHODS:
            raise StudyError(f"optimize.method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.objective == "target_coefficients" and all(
                t is None for t in (self.target_a1_Nmm_per_rad, self.target_a2_Nmm_per_rad2,
                                    self.target_a2_over_a1_per_rad)):
            raise StudyError("optimize: objective target_coefficients needs target_a1_Nmm_per_rad, "
                             "target_a2_Nmm_per_rad2 or target_a2_over_a1_per_rad")
        if self.objective == "target_curve" and len(self.target_torque_Nmm) < 2:
            raise StudyError("optimize: objective target_curve needs target_torque_Nmm with at least 2 points")
        for name in ("target_a1_Nmm_per_rad", "target_a2_Nmm_per_rad2", "target_a2_over_a1_per_rad"):
            target = getattr(self, name)
            if target is not None and not (math.isfinite(target) and target != 0):
                raise StudyError(f"optimize.{name} must be a finite non-zero number (the error is relative), "
                                 f"got {target}")
        if self.target_torque_Nmm and not max(abs(t) for _, t in self.target_torque_Nmm) > 0:
            raise StudyError("optimize.target_torque_Nmm: at least one target torque must be non-zero")
        if not 0 <= self.seed < 2**32:
            raise StudyError(f"optimize.seed must be a whole number from 0 to 2^32 - 1, got {self.seed}")
        if not (self.workers == -1 or 1 <= self.workers <= MAX_WORKERS):
            raise StudyError(f"optimize.workers must be -1 (all cores) or 1 .. {MAX_WORKERS}, got {self.workers}")
        if self.max_iterations < 1:
            raise StudyError(f"optimize.max_iterations must be >= 1, got {self.max_iterations}")
        if self.population < 4:
            raise StudyError(f"optimize.population must be >= 4, got {self.population}")
        if self.deflection_margin_rad is not None and not (
                self.problem == "wrist" and math.isfinite(self.deflection_margin_rad) and self.deflection_margin_rad > 0):
            raise StudyError("optimize.deflection_margin_deg must be a positive angle (wrist studies only)")
        unknown = [c for c in self.design_checks if c not in DESIGN_CHECKS]
        if unknown:
            raise StudyError(f"optimize.design_checks: unknown {unknown[0]!r} (known: {', '.join(DESIGN_CHECKS)})")
        if not (math.isfinite(self.min_bend_radius_per_thickness) and self.min_bend_radius_per_thickness > 0):
            raise StudyError("optimize.min_bend_radius_per_thickness must be a positive ratio R/H, got "
                             f"{self.min_bend_radius_per_thickness}")
        if self.samples < 2 or self.samples & (self.samples - 1):
            raise StudyError(f"optimize.samples must be a power of 2 (a balanced Sobol sequence), got {self.samples}")
        for name in ("starts", "polishes"):
            if getattr(self, name) < 1:
                raise StudyError(f"optimize.{name} must be >= 1, got {getattr(self, name)}")
        if self.gradient_step is not None and not (math.isfinite(self.gradient_step) and 0 < self.gradient_step <= 0.1):
            raise StudyError(f"optimize.gradient_step must lie in (0, 0.1] (a share of each variable's bounds), "
                             f"got {self.gradient_step}")
        if self.continuum_mesh_mm is not None and not (math.isfinite(self.continuum_mesh_mm) and self.continuum_mesh_mm > 0):
            raise StudyError(f"optimize.continuum_mesh_mm must be a positive size in mm, got {self.continuum_mesh_mm}")
        if self.design_deflection_rad is not None and not math.isfinite(self.design_deflection_rad):
            raise StudyError("optimize.design_deflection_deg must be a finite angle")
