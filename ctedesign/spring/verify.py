"""Continuum check of the beam model (seed 000 verified its CTE with a 3D FEA, Sect. 4, Fig. 8).

The printed outline (:func:`ctedesign.geometry.outline.cte_outline`, the object `export` writes) is
meshed with gmsh, refined near the beam centre lines, and solved in plane stress with the CTE width
B as thickness: the bore rim turned rigidly by theta, the outer rim clamped. The mesh is refined
(fine size halved) until the small-strain hub stiffness changes by less than ``mesh_tolerance``;
the geometrically non-linear solution at the requested angles then runs on that mesh and is set
beside the beam model's torque and peak stress. The hyperelastic law is the material's
(``Material.continuum_law``: neo-Hookean for TPU, St Venant-Kirchhoff for the stiff plastics) unless
``law`` overrides it; every angle reports the smallest det F and the largest principal nominal
strain, and an angle whose solution inverts an element fails with the reason.

With ``solid`` the non-linear solution runs on the outline extruded over half the width (P2
tetrahedra, symmetry plane, :mod:`ctedesign.continuum.solid`), after a mesh study of its own: plane
meshes SOLID_SIZE_FACTORS times the plane-stress size, coarsest first, until the small-strain
stiffness changes by less than ``mesh_tolerance``. In plane stress, a part wider than
MAX_PLANE_STRESS_WIDTH_PER_THICKNESS H gets a note that plane stress is not the referee, with the
3D small-strain stiffness. Both report the tangent stiffness at 0 deg and at the ends of the
compared range, beam model against continuum (the stiffness range is what ``validate`` judges).

The FE peak von Mises stress sits where the beam roots meet the rings: a re-entrant corner, where
linear elasticity has a stress singularity unless the root is filleted ([export] root_fillet_mm).
Such a peak grows with refinement; it is flagged, and the beam model's stress is the design value.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import DesignError
from ..geometry.outline import cte_outline
from ..study.cte import Study
from ..continuum.mesher import MeshSize, mesh_polygons
from ..continuum.root_zones import zone_outline_options
from ..continuum.laws import make_law
from ..continuum.plane_stress import PlaneStressModel
from ..continuum.solid import SolidModel

#: stop refining when the small-strain hub torque changes by less than this fraction
MESH_TOLERANCE = 0.01
MAX_REFINEMENTS = 4
#: default fine element size as a fraction of the beam thickness H (quadratic elements)
FINE_SIZE_PER_THICKNESS = 0.5
#: coarse (ring) element size as a multiple of the fine size, capped by the ring wall
COARSE_FACTOR = 4.0
#: the fine region reaches this many thicknesses from the beam centre lines
BAND_PER_THICKNESS = 1.0
#: a stress peak within this many thicknesses of a ring radius counts as at a beam root
ROOT_ZONE_PER_THICKNESS = 1.0
#: a peak counts as at a bend where the centre-line radius is below this many thicknesses
BEND_RADIUS_PER_THICKNESS = 1.0
#: continuation step of the non-linear solve (rad)
NONLINEAR_STEP_RAD = math.radians(5.0)
#: rim facets are found within this multiple of the outline's chordal tolerance of the rim circle
RIM_TOLERANCE_PER_CHORD = 2.0
#: centre-line samples per beam used to refine the mesh
REFINE_SAMPLES = 200
#: element layers over the half width B/2 of the 3D model (P2 tetrahedra, 3 per prism)
SOLID_LAYERS = 2
#: the 3D model's plane mesh is this many times the plane-stress size the refinement settled on
#: (TPU Table 2: 2.17 mm, 64k dofs, about 4 min on 2 shared cores; 2 x took over 40 min)
SOLID_SIZE_FACTOR = 4.0
#: the 3D mesh study: plane-mesh sizes as multiples of the plane-stress size, coarsest first; it
#: stops at the first small-strain stiffness change under MESH_TOLERANCE
SOLID_SIZE_FACTORS = (2.0 * SOLID_SIZE_FACTOR, SOLID_SIZE_FACTOR, 0.5 * SOLID_SIZE_FACTOR)
#: B/H beyond which plane stress is not the referee: at B/H = 2.3 to 10 the 3D part was 4-8 % stiffer
#: at small strain (CalculiX on both Table 2 springs: 6-8 %; a 3.5 mm printable TPU spring at 2.9:
#: +4.0 %), on that outline narrowed to B/H = 1 and 0.5 +0.6 % and +0.4 %
MAX_PLANE_STRESS_WIDTH_PER_THICKNESS = 1.0
#: angle step (rad) of the one-sided differences that give the continuum's tangent stiffness at
#: the ends of the compared range
STIFFNESS_STEP_RAD = math.radians(0.5)


@dataclass(frozen=True)
class AngleComparison:
    """Beam model and continuum at one hub angle (torques N*mm for the spring, stresses MPa)."""

    angle_rad: float
    beam_torque_Nmm: float
    continuum_torque_Nmm: float | None
    beam_stress_MPa: float
    continuum_von_mises_MPa: float | None
    continuum_peak_mm: tuple[float, float] | None
    peak_feature: str | None  # "root, ...", "bend (radius ...), ..." or "span, ..." with beam and s
    min_J: float | None = None  # smallest det F over quadrature points and element nodes (-)
    max_principal_strain: float | None = None  # largest principal stretch - 1 (nominal strain, -)
    failure: str | None = None  # why the continuum has no state here (e.g. an inverted element)

    @property
    def torque_difference(self) -> float | None:
        """|continuum| / |beam| - 1: positive when the continuum is stiffer."""
        if self.continuum_torque_Nmm is None or self.beam_torque_Nmm == 0:
            return None
        return abs(self.continuum_torque_Nmm) / abs(self.beam_torque_Nmm) - 1

    def to_dict(self) -> dict:
        peak = self.continuum_peak_mm
        return {
            "angle_deg": math.degrees(self.angle_rad), "beam_torque_Nmm": self.beam_torque_Nmm,
            "continuum_torque_Nmm": self.continuum_torque_Nmm, "torque_difference": self.torque_difference,
            "beam_stress_MPa": self.beam_stress_MPa, "continuum_von_mises_MPa": self.continuum_von_mises_MPa,
            "continuum_peak_r_mm": None if peak is None else math.hypot(*peak),
            "continuum_peak_deg": None if peak is None else math.degrees(math.atan2(peak[1], peak[0])),
            "peak_feature": self.peak_feature, "min_J": self.min_J,
            "max_principal_nominal_strain": self.max_principal_strain, "failure": self.failure,
        }


@dataclass
class VerificationResult:
    """What the continuum check found; ``agrees`` compares every torque with ``tolerance``."""

    study: str
    angles: list[AngleComparison]
    refinement: list[dict]
    converged_mesh: bool
    fine_size_mm: float
    elements: int
    dofs: int
    linear_stiffness_continuum_Nmm_per_rad: float
    linear_stiffness_beam_Nmm_per_rad: float
    tolerance: float
    notes: list[str] = field(default_factory=list)
    law: str = "svk"  # "neo-hookean" or "svk"
    model: str = "plane stress"  # or "3D"
    #: the 3D model's mesh study (as ``refinement``; empty in plane stress)
    solid_refinement: list[dict] = field(default_factory=list)
    #: tangent stiffness (N*mm/rad) at 0 deg and at the ends of the compared range: angle_deg,
    #: beam, continuum, difference (continuum / beam - 1)
    stiffness: list[dict] = field(default_factory=list)
    #: with plane stress past MAX_PLANE_STRESS_WIDTH_PER_THICKNESS: the 3D small-strain stiffness
    #: (N*mm/rad) on the plane mesh SOLID_SIZE_FACTOR times the plane-stress size
    solid_linear_stiffness_Nmm_per_rad: float | None = None

    @property
    def agrees(self) -> bool:
        return all(a.torque_difference is not None and abs(a.torque_difference) <= self.tolerance
                   for a in self.angles)

    def to_dict(self) -> dict:
        return {
            "study": self.study, "agrees": self.agrees, "tolerance": self.tolerance, "law": self.law,
            "model": self.model,
            "converged_mesh": self.converged_mesh, "fine_size_mm": self.fine_size_mm,
            "elements": self.elements, "dofs": self.dofs,
            "linear_stiffness_continuum_Nmm_per_rad": self.linear_stiffness_continuum_Nmm_per_rad,
            "linear_stiffness_beam_Nmm_per_rad": self.linear_stiffness_beam_Nmm_per_rad,
            "refinement": self.refinement, "solid_refinement": self.solid_refinement, "stiffness": self.stiffness,
            "solid_linear_stiffness_Nmm_per_rad": self.solid_linear_stiffness_Nmm_per_rad,
            "angles": [a.to_dict() for a in self.angles], "notes": self.notes,
        }


def build_model(study: Study, fine_mm: float, order: int = 2, law: str | None = None,
                smooth_fillets: bool = True) -> PlaneStressModel:
    """Plane-stress model of the study's printed outline with fine elements of ``fine_mm``; the
    material's continuum law unless ``law`` is given. ``smooth_fillets``: the outline at the root
    zones' chordal tolerance (:func:`ctedesign.continuum.root_zones.zone_outline_options`), so that
    a fillet is a smooth arc; otherwise at the export's, whose corners on the arc the FE resolves as
    re-entrant corners as the mesh is refined."""
    options = _outline_options(study, smooth_fillets)
    points, triangles = _mesh(study, options, fine_mm)
    design = study.cte
    return PlaneStressModel(points, triangles, study.material.E_MPa, study.material.nu, design.width_mm,
                            hub_radius_mm=design.bore_radius_mm, clamp_radius_mm=design.outer_ring_radius_mm,
                            order=order, rim_tolerance_mm=RIM_TOLERANCE_PER_CHORD * options.tolerance_mm,
                            law=law or study.material.continuum_law)


def build_solid_model(study: Study, fine_mm: float, layers: int = SOLID_LAYERS, law: str | None = None,
                      smooth_fillets: bool = True) -> SolidModel:
    """3D model (P2 tetrahedra) of the outline extruded over half the width B/2 in ``layers``
    layers, symmetry plane z = 0, with the plane mesh of ``fine_mm`` (``smooth_fillets`` as
    :func:`build_model`)."""
    options = _outline_options(study, smooth_fillets)
    points, triangles = _mesh(study, options, fine_mm)
    design = study.cte
    return SolidModel(points, triangles, design.width_mm / 2, layers, study.material.E_MPa, study.material.nu,
                      hub_radius_mm=design.bore_radius_mm, clamp_radius_mm=design.outer_ring_radius_mm,
                      rim_tolerance_mm=RIM_TOLERANCE_PER_CHORD * options.tolerance_mm,
                      law=law or study.material.continuum_law)


def _outline_options(study: Study, smooth_fillets: bool):
    return zone_outline_options(study.cte, study.export) if smooth_fillets else study.export


def _mesh(study: Study, options, fine_mm: float):
    design = study.cte
    outline = cte_outline(design, options)
    wall = min(design.inner_ring_radius_mm - design.bore_radius_mm,
               design.outer_ring_radius_mm - design.outer_ring_inner_radius_mm)
    size = MeshSize(fine_mm, max(fine_mm, min(COARSE_FACTOR * fine_mm, wall)),
                    BAND_PER_THICKNESS * design.thickness_mm)
    seeds = np.vstack([design.beam_points(i, REFINE_SAMPLES) for i in range(design.beams)])
    return mesh_polygons(outline.contours, size, seeds)


def verify_study(study: Study, angles_rad, fine_mm: float | None = None, order: int = 2,
                 tolerance: float = 0.05, refine: bool = True, progress=None, law: str | None = None,
                 solid: bool = False, layers: int = SOLID_LAYERS) -> VerificationResult:
    """Beam model against the continuum at ``angles_rad`` (see module docstring): plane stress, or
    with ``solid`` the extruded half-width 3D part on a plane mesh SOLID_SIZE_FACTOR times the size the
    plane-stress refinement settles on.
    ``law`` overrides the material's continuum law ("neo-hookean" or "svk")."""
    law = law or study.material.continuum_law
    make_law(law, study.material.E_MPa, study.material.nu)  # reject an unknown name before meshing
    if solid and order != 2:
        raise DesignError("verify --3d uses quadratic tetrahedra: --order must be 2")
    if not (isinstance(layers, int) and layers >= 1):
        raise DesignError(f"3D layers over the half width must be a whole number >= 1, got {layers}")
    angles = np.asarray(angles_rad, dtype=float)
    if angles.size == 0 or not np.all(np.isfinite(angles)):
        raise DesignError("verify needs at least one finite angle")
    if np.any(angles == 0):
        raise DesignError("verify compares torques: at 0 deg both are zero, give non-zero angles")
    if not tolerance > 0:
        raise DesignError(f"verify tolerance must be positive, got {tolerance}")
    design = study.cte
    fine = FINE_SIZE_PER_THICKNESS * design.thickness_mm if fine_mm is None else float(fine_mm)
    if not fine > 0:
        raise DesignError(f"--mesh-size must be positive, got {fine} mm")
    probe = math.radians(1.0)
    history, previous, converged = [], None, False
    for level in range(MAX_REFINEMENTS + 1 if refine else 1):
        model = build_model(study, fine, order, law)
        stiffness = model.linear(probe).torque_Nmm / probe
        change = None if previous is None else abs(stiffness / previous - 1)
        history.append({"fine_size_mm": fine, "elements": int(model.mesh.t.shape[1]), "dofs": model.dofs,
                        "linear_stiffness_Nmm_per_rad": stiffness, "relative_change": change})
        if progress:
            progress(f"mesh {fine:.3g} mm: {model.dofs} dofs, k0 = {stiffness:.1f} N*mm/rad")
        if change is not None and change < MESH_TOLERANCE:
            converged = True
            break
        previous = stiffness
        if level < (MAX_REFINEMENTS if refine else 0):
            fine /= 2
    solid_history, solid_linear = [], None
    if solid:
        plane_fine = fine
        for factor in SOLID_SIZE_FACTORS if refine else (SOLID_SIZE_FACTOR,):
            fine = plane_fine * factor
            model = build_solid_model(study, fine, layers, law)
            stiffness = model.linear(probe).torque_Nmm / probe
            change = None if not solid_history else abs(stiffness / solid_history[-1]["linear_stiffness_Nmm_per_rad"] - 1)
            solid_history.append({"fine_size_mm": fine, "elements": int(model.mesh.t.shape[1]), "dofs": model.dofs,
                                  "linear_stiffness_Nmm_per_rad": stiffness, "relative_change": change})
            if progress:
                progress(f"3D mesh {fine:.3g} mm: {model.dofs} dofs, k0 = {stiffness:.1f} N*mm/rad")
            converged = change is not None and change < MESH_TOLERANCE
            if converged:
                break
        plane_stiffness = build_model(study, fine, order, law).linear(probe).torque_Nmm / probe
    elif design.width_mm > MAX_PLANE_STRESS_WIDTH_PER_THICKNESS * design.thickness_mm:
        # the 3D figure: its ratio to plane stress on the coarsest 3D study mesh, on the converged
        # plane-stress stiffness
        coarse = fine * SOLID_SIZE_FACTORS[0]
        solid_ratio = (build_solid_model(study, coarse, layers, law).linear(probe).torque_Nmm
                       / build_model(study, coarse, order, law).linear(probe).torque_Nmm)
        solid_linear = solid_ratio * stiffness
        if progress:
            progress(f"3D small-strain check on the {coarse:.3g} mm plane mesh: {solid_ratio - 1:+.1%} on plane stress")
    ends = sorted({a for a in (float(angles.min()), float(angles.max())) if a != 0})
    extra = [end - math.copysign(k * STIFFNESS_STEP_RAD, end) for end in ends for k in (1, 2)]
    all_states = model.nonlinear(np.concatenate((angles, extra)), NONLINEAR_STEP_RAD)
    states, extra_states = all_states[:len(angles)], all_states[len(angles):]
    *beam, beam_minus, beam_plus = _beam_values(study, np.concatenate((angles, [-probe, probe])))
    beam_stiffness = _beam_stiffness(study, np.array(ends))
    stiffness_rows = [_stiffness_row(0.0, (beam_plus[0] - beam_minus[0]) / (2 * probe), stiffness)]
    for index, end in enumerate(ends):
        state = states[int(np.flatnonzero(angles == end)[0])]
        near = extra_states[2 * index:2 * index + 2]
        tangent = None
        if state is not None and all(n is not None for n in near):  # one-sided, second order
            tangent = (3 * state.torque_Nmm - 4 * near[0].torque_Nmm + near[1].torque_Nmm) / (
                2 * math.copysign(STIFFNESS_STEP_RAD, end))
        stiffness_rows.append(_stiffness_row(end, beam_stiffness[index], tangent))
    comparisons = []
    for index, (angle, state, (beam_torque, beam_stress)) in enumerate(zip(angles, states, beam)):
        solved = state is not None and angle != 0
        comparisons.append(AngleComparison(
            float(angle), beam_torque, None if state is None else state.torque_Nmm, beam_stress,
            None if state is None else state.max_von_mises_MPa,
            state.max_location_mm if solved else None,
            _feature_at(design, state.max_location_mm) if solved else None,
            state.min_J if solved else None, state.max_principal_strain if solved else None,
            model.failures.get(index)))
    notes = []
    width_ratio = design.width_mm / design.thickness_mm
    if solid:
        notes.append(f"3D: the outline extruded over half the width ({design.width_mm / 2:g} mm, {layers} layers of "
                     f"P2 tetrahedra, symmetry plane) on a plane mesh of {fine:.3g} mm ({fine / plane_fine:g} x the "
                     f"plane-stress size); small-strain stiffness {stiffness:.1f} N*mm/rad against {plane_stiffness:.1f} "
                     f"in plane stress on the same plane mesh ({stiffness / plane_stiffness - 1:+.1%})")
    elif solid_linear is not None:
        beam_k = (beam_plus[0] - beam_minus[0]) / (2 * probe)
        notes.append(f"plane stress is not the referee here: B/H = {width_ratio:.3g} is above "
                     f"{MAX_PLANE_STRESS_WIDTH_PER_THICKNESS:g} (at B/H = 2.3-10 the 3D part was 4-8 % stiffer: the width "
                     f"restrains the section); 3D small-strain stiffness about {solid_linear:.1f} N*mm/rad "
                     f"({solid_linear / stiffness - 1:+.1%} on plane stress, as on a plane mesh "
                     f"{SOLID_SIZE_FACTORS[0]:g} x as coarse), the beam model's {beam_k / solid_linear - 1:+.1%} on it; "
                     "run with --3d for the torques")
    else:
        notes.append(f"plane stress: B/H = {width_ratio:.3g}, at most {MAX_PLANE_STRESS_WIDTH_PER_THICKNESS:g}: "
                     "plane stress is the referee")
    if not converged and refine:
        last = (solid_history or history)[-1]
        notes.append(f"the small-strain stiffness still changed by {last['relative_change']:.2%} at the "
                     f"finest {'3D ' if solid else ''}mesh ({fine:.3g} mm); the torque comparison carries that uncertainty")
    for c in comparisons:
        if c.continuum_torque_Nmm is None:
            notes.append(f"continuum at {math.degrees(c.angle_rad):+g} deg: {c.failure or 'not solved'}")
    if any(c.peak_feature and c.peak_feature.startswith("bend") for c in comparisons):
        notes.append(f"the continuum stress peaks where the centre line bends with a radius below H = "
                     f"{design.thickness_mm:g} mm: a curved-beam and notch effect the beam formula |N|/A + |M|c/I "
                     "does not see")
    if any(c.peak_feature and c.peak_feature.startswith("root") for c in comparisons) and study.export.root_fillet_mm == 0:
        notes.append("the continuum stress peaks at a beam root, a sharp re-entrant corner: that value grows "
                     "with refinement (a singularity); set [export] root_fillet_mm to model a real fillet")
    return VerificationResult(
        study=study.name, angles=comparisons, refinement=history, converged_mesh=converged,
        fine_size_mm=fine, elements=int(model.mesh.t.shape[1]), dofs=model.dofs,
        linear_stiffness_continuum_Nmm_per_rad=stiffness,
        linear_stiffness_beam_Nmm_per_rad=(beam_plus[0] - beam_minus[0]) / (2 * probe),
        tolerance=tolerance, notes=notes, law=law, model="3D" if solid else "plane stress",
        solid_refinement=solid_history, stiffness=stiffness_rows, solid_linear_stiffness_Nmm_per_rad=solid_linear)


def _stiffness_row(angle_rad: float, beam: float, continuum: float | None) -> dict:
    """One row of the stiffness comparison (N*mm/rad)."""
    return {"angle_deg": math.degrees(angle_rad), "beam_Nmm_per_rad": beam, "continuum_Nmm_per_rad": continuum,
            "difference": None if continuum is None or beam == 0 else continuum / beam - 1}


def _feature_at(design, point_mm) -> str:
    """Where a stress peak sits, named by the nearest centre-line point: "root" near a ring radius,
    "bend" where the centre line turns with a radius below BEND_RADIUS_PER_THICKNESS * H,
    otherwise "span"; with the beam and arc length, e.g. "bend, beam 2 at s = 21.3 mm"."""
    zone = ROOT_ZONE_PER_THICKNESS * design.thickness_mm
    r = math.hypot(*point_mm)
    line = design.centerline
    _, arc = line.samples(REFINE_SAMPLES)
    distances = np.array([np.linalg.norm(design.beam_points(i, REFINE_SAMPLES) - point_mm, axis=1)
                          for i in range(design.beams)])  # (beams, samples)
    beam, index = np.unravel_index(int(np.argmin(distances)), distances.shape)
    where = f"beam {beam} at s = {arc[index]:.1f} mm"
    if abs(r - design.inner_ring_radius_mm) < zone or abs(r - design.outer_ring_inner_radius_mm) < zone:
        return f"root, {where}"
    curvature = abs(float(line.curvature(line.parameter_at_arc(arc[index]))))
    if curvature * BEND_RADIUS_PER_THICKNESS * design.thickness_mm > 1:
        return f"bend (radius {1 / curvature:.2f} mm), {where}"
    return f"span, {where}"


def _beam_stiffness(study: Study, angles: np.ndarray) -> np.ndarray:
    """Tangent stiffness (N*mm/rad) of the beam model at ``angles``: the derivative of the cubic
    interpolation of its curve over the range that covers them."""
    if angles.size == 0:
        return angles
    reach = max(float(np.abs(angles).max()), study.analysis.step_rad)
    curve = study.torque_curve(study.replace_analysis(max_angle_rad=reach, min_angle_rad=-reach).analysis)
    return CubicSpline(curve.angle_rad, curve.torque_Nmm).derivative()(angles)


def _beam_values(study: Study, angles: np.ndarray) -> list[tuple[float, float]]:
    """Spring torque (N*mm) and peak stress (MPa) of the beam model at ``angles`` (cubic
    interpolation of a curve whose range covers them, at the study's step)."""
    reach = max(float(np.abs(angles).max()), study.analysis.step_rad)
    settings = study.replace_analysis(max_angle_rad=reach, min_angle_rad=-reach).analysis
    curve = study.torque_curve(settings)
    if not curve.all_converged:
        raise DesignError(f"the beam model does not converge over +-{math.degrees(reach):g} deg: {curve.failures[0]}")
    torque = CubicSpline(curve.angle_rad, curve.torque_Nmm)(angles)
    stress = np.interp(angles, curve.angle_rad, curve.max_stress_MPa)
    return [(float(t), float(s)) for t, s in zip(torque, stress)]
