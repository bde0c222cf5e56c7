"""The beam model's inputs: the section of a CTE beam (:class:`BeamSection`: stiffness, fillets, the
wide-strip scale) and the analysis settings (:class:`AnalysisSettings`: range, mesh, stress, root and
section models), with the bounds a curve may not exceed.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..geometry.cte import CTEDesign
from ..materials import Material
from .root_zone import CONTINUUM_ROOT_MODELS
from .wide_section import SECTION_MODELS

#: shear correction factor of a rectangular section (Timoshenko)
RECTANGLE_SHEAR_FACTOR = 5.0 / 6.0
#: most output angles a curve may have (a guard against a step typed in the wrong unit; a curve holds
#: about 50 kB per angle while it is solved, so 5000 angles take about 300 MB)
MAX_CURVE_POINTS = 5000
#: most beam elements along a centre line (mesh convergence needs about 40 to 160)
MAX_ELEMENTS = 2000
#: most elements x output angles of one curve (about a minute on one core)
MAX_CURVE_WORK = 2_000_000
#: how node stress is read from section forces (see :mod:`.cte_statics`)
STRESS_MODELS = ("curved_beam", "straight_beam")
#: how the beam ends are held: clamped in rigid rings, or through the rotational compliance of the
#: ring material around an elastic root (see :func:`root_rotational_stiffness_Nmm_per_rad`)
ROOT_MODELS = ("rigid", "elastic") + CONTINUUM_ROOT_MODELS
#: root rotational stiffness k = ROOT_STIFFNESS_FACTOR * E * B * H^2 (N*mm/rad) of a beam built into
#: the ring material: O'Donnell's root rotation of a cantilever on an elastic support (W. J.
#: O'Donnell, "The additional deflection of a cantilever due to the elasticity of the support",
#: J. Appl. Mech. 27, 1960: theta = 16.67 M / (pi E B H^2)); radial bars between the Table 1 rings
#: match the plane-stress continuum with it within 2 % for L/H from 10 to 31, where rigid clamps
#: are 10-22 % too stiff (tests/test_root_compliance.py)
ROOT_STIFFNESS_FACTOR = math.pi / 16.67
#: samples per element of the fillet's thickness profile
FILLET_SAMPLES = 16


@dataclass(frozen=True)
class BeamSection:
    """Rectangular beam section stiffness (mm, N, MPa)."""

    E_MPa: float
    G_MPa: float
    width_mm: float
    thickness_mm: float
    density_t_per_mm3: float = 0.0
    shear_factor: float = RECTANGLE_SHEAR_FACTOR
    retardation_time_s: float = 0.0

    def __post_init__(self):
        for name, unit in (("E_MPa", "MPa"), ("G_MPa", "MPa"), ("width_mm", "mm"), ("thickness_mm", "mm")):
            if not getattr(self, name) > 0:
                raise DesignError(f"section.{name} must be positive, got {getattr(self, name)} {unit}")
        if not (self.density_t_per_mm3 >= 0 and self.retardation_time_s >= 0):
            raise DesignError(f"section density ({self.density_t_per_mm3} t/mm^3) and retardation time "
                              f"({self.retardation_time_s} s) must be >= 0")

    @classmethod
    def of(cls, design: CTEDesign, material: Material, **overrides) -> "BeamSection":
        """Section of ``design``'s beams made of ``material``; keywords override fields. The
        material's retardation time (0 when unknown) sets the Kelvin-Voigt damping."""
        values = dict(E_MPa=material.E_MPa, G_MPa=material.G_MPa, width_mm=design.width_mm,
                      thickness_mm=design.thickness_mm,
                      density_t_per_mm3=material.density_t_per_mm3,
                      retardation_time_s=material.retardation_time_s or 0.0)
        values.update(overrides)
        return cls(**values)

    @property
    def area_mm2(self) -> float:
        return self.width_mm * self.thickness_mm

    @property
    def poisson_ratio(self) -> float:
        """nu = E / (2 G) - 1 (-)."""
        return self.E_MPa / (2.0 * self.G_MPa) - 1.0

    @property
    def second_moment_mm4(self) -> float:
        return self.width_mm * self.thickness_mm**3 / 12.0

    @property
    def bending_stiffness_Nmm2(self) -> float:
        return self.E_MPa * self.second_moment_mm4

    @property
    def axial_stiffness_N(self) -> float:
        return self.E_MPa * self.area_mm2

    @property
    def shear_stiffness_N(self) -> float:
        return self.shear_factor * self.G_MPa * self.area_mm2

    @property
    def bending_damping_Nmm2s(self) -> float:
        """Kelvin-Voigt bending damping tau_d * EI (N*mm^2*s): moment per curvature rate."""
        return self.retardation_time_s * self.bending_stiffness_Nmm2

    @property
    def axial_damping_Ns(self) -> float:
        """tau_d * EA (N*s): axial force per axial strain rate."""
        return self.retardation_time_s * self.axial_stiffness_N

    @property
    def shear_damping_Ns(self) -> float:
        """tau_d * kGA (N*s): shear force per shear strain rate."""
        return self.retardation_time_s * self.shear_stiffness_N

    def stress_MPa(self, axial_force_N, moment_Nmm):
        """Peak fibre stress |N|/A + |M|(H/2)/I (MPa)."""
        return (np.abs(axial_force_N) / self.area_mm2
                + np.abs(moment_Nmm) * 0.5 * self.thickness_mm / self.second_moment_mm4)


@dataclass(frozen=True)
class AnalysisSettings:
    """What to compute: angle range and step (rad) and the mesh.

    Attributes:
        max_angle_rad: largest counter-clockwise hub rotation (rad), >= 0.
        min_angle_rad: largest clockwise rotation as a negative number (rad); default -max.
        step_rad: output angle step (rad).
        elements: beam elements along the centre line.
        bend_refinement_mm: node spacing is uniform in s + bend_refinement_mm * (turning angle),
            so tight bends get more elements (mm per rad; 0 for uniform arc length).
        stress_model: ``"curved_beam"`` or ``"straight_beam"`` (module docstring).
        root_model: ``"rigid"`` clamps or ``"elastic"`` roots (ROOT_MODELS).
        section_model: ``"wide_strip"`` (the part's width and thick bends, :mod:`.wide_section`),
            ``"curved_bar"`` (the thick bends alone, plane stress through the width) or
            ``"plane_stress"``; None (default): plane stress with rigid clamps (the paper's beam
            between ideal clamps), the wide strip with every printed root model
            (:attr:`effective_section_model`).
    """

    max_angle_rad: float = math.radians(15.0)
    min_angle_rad: float | None = None
    step_rad: float = math.radians(1.0)
    elements: int = 40
    bend_refinement_mm: float = 6.0
    stress_model: str = "curved_beam"
    root_model: str = "elastic"
    section_model: str | None = None

    def __post_init__(self):
        if self.min_angle_rad is None:
            object.__setattr__(self, "min_angle_rad", -self.max_angle_rad)
        if not (math.isfinite(self.max_angle_rad) and self.max_angle_rad >= 0):
            raise DesignError(f"analysis.max_angle must be >= 0, got {math.degrees(self.max_angle_rad):g} deg")
        if not (math.isfinite(self.min_angle_rad) and self.min_angle_rad <= 0):
            raise DesignError(f"analysis.min_angle must be <= 0, got {math.degrees(self.min_angle_rad):g} deg")
        if self.max_angle_rad - self.min_angle_rad <= 0:
            raise DesignError("analysis: the angle range is empty (min_angle = max_angle = 0)")
        if not (math.isfinite(self.step_rad) and self.step_rad > 0):
            raise DesignError(f"analysis.step must be positive, got {math.degrees(self.step_rad):g} deg")
        points = (self.max_angle_rad - self.min_angle_rad) / self.step_rad
        if points > MAX_CURVE_POINTS:
            raise DesignError(f"analysis.step = {math.degrees(self.step_rad):g} deg gives {points:.3g} points over the "
                              f"range; at most {MAX_CURVE_POINTS} (use a larger step)")
        if isinstance(self.elements, bool) or not isinstance(self.elements, int) or not 2 <= self.elements <= MAX_ELEMENTS:
            raise DesignError(f"analysis.elements must be a whole number from 2 to {MAX_ELEMENTS}, got {self.elements!r}")
        if self.elements * points > MAX_CURVE_WORK:
            raise DesignError(f"analysis: {self.elements} elements x {points:.0f} angle steps exceeds the "
                              f"{MAX_CURVE_WORK} element-steps a curve may take (use fewer elements or a larger step)")
        if not (math.isfinite(self.bend_refinement_mm) and self.bend_refinement_mm >= 0):
            raise DesignError(f"analysis.bend_refinement_mm must be >= 0, got {self.bend_refinement_mm} mm")
        if self.root_model not in ROOT_MODELS:
            raise DesignError(f"analysis.root_model must be one of {', '.join(ROOT_MODELS)}, got {self.root_model!r}")
        if self.stress_model not in STRESS_MODELS:
            raise DesignError(f"analysis.stress_model must be one of {', '.join(STRESS_MODELS)}, "
                              f"got {self.stress_model!r}")
        if self.section_model is not None and self.section_model not in SECTION_MODELS:
            raise DesignError(f"analysis.section_model must be one of {', '.join(SECTION_MODELS)}, "
                              f"got {self.section_model!r}")

    @property
    def effective_section_model(self) -> str:
        """The section model the curve uses: the one set, or the root model's default."""
        if self.section_model is not None:
            return self.section_model
        return "plane_stress" if self.root_model == "rigid" else "wide_strip"

    def branch(self, limit_rad: float) -> np.ndarray:
        """Angles 0, step, 2 step, ... up to ``limit_rad`` (either sign), ending on it exactly."""
        count = max(1, math.ceil(abs(limit_rad) / self.step_rad - 1e-9))  # a step beyond the range: the end
        angles = np.minimum(np.arange(count + 1) * self.step_rad, abs(limit_rad))
        return math.copysign(1.0, limit_rad) * angles if limit_rad else np.zeros(1)

    def angles(self) -> np.ndarray:
        """All output angles, ascending (rad)."""
        return np.concatenate((self.branch(self.min_angle_rad)[:0:-1], self.branch(self.max_angle_rad)))


def root_rotational_stiffness_Nmm_per_rad(section: BeamSection, root_thickness_mm: float) -> float:
    """Rotational stiffness (N*mm/rad) of an elastic beam root in its ring, ROOT_STIFFNESS_FACTOR
    E B H_root^2, with H_root the beam's width at the ring face (H plus both fillets)."""
    return ROOT_STIFFNESS_FACTOR * section.E_MPa * section.width_mm * root_thickness_mm**2


def fillet_profile_mm(distance_mm, fillet_mm: float):
    """Height (mm) a fillet of radius ``fillet_mm`` adds to one beam face at ``distance_mm`` from the
    ring face: the circle tangent to both, r - sqrt(r^2 - (r - d)^2) for d < r, else 0."""
    if fillet_mm <= 0:
        return np.zeros_like(np.asarray(distance_mm, dtype=float))
    d = np.clip(np.asarray(distance_mm, dtype=float), 0.0, fillet_mm)
    return fillet_mm - np.sqrt(fillet_mm**2 - (fillet_mm - d) ** 2)


def filleted_stiffness_scale(node_arc_mm: np.ndarray, thickness_mm: float, fillet_mm: float,
                          samples: int = FILLET_SAMPLES) -> dict[str, np.ndarray]:
    """Per element of the nodes at ``node_arc_mm``, the bending and axial stiffness factors of the
    filleted beam (H + 2 fillet heights, both faces) over the uniform one: the harmonic mean of
    (H(s)/H)^3 and of H(s)/H over the element, sampled at ``samples`` points."""
    start, end = node_arc_mm[:-1, None], node_arc_mm[1:, None]
    s = start + (end - start) * (np.arange(samples) + 0.5) / samples
    distance = np.minimum(s, node_arc_mm[-1] - s)
    ratio = 1.0 + 2.0 * fillet_profile_mm(distance, fillet_mm) / thickness_mm
    return {"bending": 1.0 / np.mean(ratio**-3, axis=1), "axial": 1.0 / np.mean(1.0 / ratio, axis=1)}

