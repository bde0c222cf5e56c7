"""Pre-fabrication check: does an antagonistic joint of two CTEs meet the designer's requirements?

The joint model is :class:`ctedesign.elbow.joint.AntagonisticJoint`. "Needed settings" are the symmetric
preloads whose unloaded joint stiffness lies in the required range (or zero preload when no range
is given); each is checked holding the external torque in both directions. A preload is "allowed"
when it holds that torque within the simulated range, under the stress limit divided by the safety
factor and under the motor torque limit; the reachable stiffness range is taken over allowed preloads.

Each row judges one quantity: the stress, motor-torque and travel rows over the needed settings that
hold the load; the external-torque row fails when any needed setting cannot hold it at all.

A verdict is only as good as the beam mesh behind it (:func:`validate_converged`): the curve is
solved again on a mesh of :data:`MESH_REFINEMENT` times the elements at a few check angles (the
range ends, their halves and 0); the study's curve corrected by the change there is validated again,
and when a row's pass or fail changes, the whole validation moves to the refined mesh, up to
:data:`MAX_MESH_REFINEMENTS` times; a verdict that still changes fails its own row.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import StudyError
from ..mechanics.beam_section import MAX_ELEMENTS
from .joint import PRELOAD_GRID_POINTS, AntagonisticJoint, CTECharacteristic
from ..materials import Material
from ..checks import Check, ValidationResult


@dataclass(frozen=True)
class Requirements:
    """What the joint must do. Stiffness in N*mm/rad, torques in N*mm at the CTE inner ring, angles in rad.

    Attributes:
        stiffness_range_Nmm_per_rad: (low, high) joint stiffness the joint must reach, or None.
        external_torque_Nmm: load torque held (both signs) at every needed setting.
        motor_torque_limit_Nmm: largest torque a motor may apply to its CTE, or None.
        stress_safety_factor: peak CTE stress must stay below stress_limit / factor.
        range_of_motion_rad: (low, high) joint positions, or None.
        motor_travel_rad: largest motor rotation either way, or None; with a range of motion it
            bounds the motor angle q + e needed.
    """

    stiffness_range_Nmm_per_rad: tuple[float, float] | None = None
    external_torque_Nmm: float = 0.0
    motor_torque_limit_Nmm: float | None = None
    stress_safety_factor: float = 1.0
    range_of_motion_rad: tuple[float, float] | None = None
    motor_travel_rad: float | None = None

    def __post_init__(self):
        if self.stiffness_range_Nmm_per_rad is not None:
            lo, hi = self.stiffness_range_Nmm_per_rad
            if not 0 < lo <= hi:
                raise StudyError(f"requirements.stiffness_range_Nmm_per_rad must be 0 < low <= high, got [{lo}, {hi}] N*mm/rad")
        if not (math.isfinite(self.external_torque_Nmm) and self.external_torque_Nmm >= 0):
            raise StudyError(f"requirements.external_torque_Nmm must be >= 0, got {self.external_torque_Nmm} N*mm")
        if self.motor_torque_limit_Nmm is not None and not self.motor_torque_limit_Nmm > 0:
            raise StudyError(f"requirements.motor_torque_limit_Nmm must be positive, got {self.motor_torque_limit_Nmm} N*mm")
        if not (math.isfinite(self.stress_safety_factor) and 1 <= self.stress_safety_factor <= 100):
            raise StudyError("requirements.stress_safety_factor must lie in 1 .. 100 (the allowed stress is the "
                             f"material limit divided by it), got {self.stress_safety_factor:.4g}")
        if self.range_of_motion_rad is not None and not self.range_of_motion_rad[0] <= self.range_of_motion_rad[1]:
            raise StudyError("requirements.range_of_motion_deg must be [low, high] with low <= high")
        if self.motor_travel_rad is not None and not self.motor_travel_rad > 0:
            raise StudyError("requirements.motor_travel_deg must be positive")
        if self.motor_travel_rad is not None and self.range_of_motion_rad is None:
            raise StudyError("requirements.motor_travel_deg needs requirements.range_of_motion_deg")


def validate_joint(cte: CTECharacteristic, material: Material, requirements: Requirements) -> ValidationResult:
    """Check ``requirements`` for a joint of two CTEs with characteristic ``cte``."""
    joint = AntagonisticJoint(cte)
    allowed_stress = material.stress_limit_MPa / requirements.stress_safety_factor
    load = requirements.external_torque_Nmm
    grid = np.linspace(*cte.range_rad, PRELOAD_GRID_POINTS)
    stiffness = joint.unloaded_stiffness_Nmm_per_rad(grid)
    if requirements.stiffness_range_Nmm_per_rad is not None:
        lo, hi = requirements.stiffness_range_Nmm_per_rad
        in_range = (stiffness >= lo) & (stiffness <= hi)
        needed = list(grid[in_range]) + [p for p in (joint.preload_for_stiffness(lo), joint.preload_for_stiffness(hi))
                                          if p is not None]
    else:
        needed = [0.0]
    # the loaded states of the grid and of the needed settings (mostly grid preloads), one per load
    # sign, all preloads at once
    preloads = list(dict.fromkeys(grid.tolist() + needed))
    per_sign = [joint.loaded_table(preloads, sign * load) for sign in ((1, -1) if load else (1,))]

    def allowed(states):
        return all(s is not None and s.max_stress_MPa <= allowed_stress and (
            requirements.motor_torque_limit_Nmm is None
            or max(abs(s.torque_alpha_Nmm), abs(s.torque_beta_Nmm)) <= requirements.motor_torque_limit_Nmm)
            for s in states)

    # the grid's verdicts from the arrays (the same comparisons as ``allowed`` on each state)
    allowed_grid = np.ones(len(grid), dtype=bool)
    for table in per_sign:
        ok = table.found[:len(grid)] & (table.max_stress_MPa[:len(grid)] <= allowed_stress)
        if requirements.motor_torque_limit_Nmm is not None:
            ok &= table.max_motor_torque_Nmm[:len(grid)] <= requirements.motor_torque_limit_Nmm
        allowed_grid &= ok | table.scalar[:len(grid)]
    for i in np.flatnonzero(np.any([table.scalar[:len(grid)] for table in per_sign], axis=0)):
        allowed_grid[i] = allowed(s for table in per_sign for s in table.states([i]))
    position = {p: i for i, p in enumerate(preloads)}
    reachable = ((float(stiffness[allowed_grid].min()), float(stiffness[allowed_grid].max()))
                 if np.any(allowed_grid) else None)
    checks, notes = [], []
    if requirements.stiffness_range_Nmm_per_rad is not None:
        lo, hi = requirements.stiffness_range_Nmm_per_rad
        low_reached = reachable[0] if reachable else math.nan
        high_reached = reachable[1] if reachable else math.nan
        checks.append(Check("minimum joint stiffness", f"<= {lo:g}", low_reached, lo - low_reached,
                            "N*mm/rad", bool(reachable) and low_reached <= lo))
        checks.append(Check("maximum joint stiffness", f">= {hi:g}", high_reached, high_reached - hi,
                            "N*mm/rad", bool(reachable) and high_reached >= hi))
        if not needed:
            notes.append("no preload within the simulated range gives a stiffness in the required range")
    needed_states = [[s for table in per_sign for s in table.states([position[p]])] for p in needed]
    held = [s for group in needed_states for s in group if s is not None]
    unheld = sum(s is None for group in needed_states for s in group)
    if needed:
        capacity = float(np.min(_holding_capacities(joint, np.array(needed, dtype=float))))
        checks.append(Check("external torque held at every needed setting", f">= {load:g}", capacity,
                            capacity - load, "N*mm", unheld == 0 and capacity >= load))
        peak = max((s.max_stress_MPa for s in held), default=math.nan)
        checks.append(Check(f"peak CTE stress (limit {material.stress_limit_MPa:g} MPa / SF {requirements.stress_safety_factor:g})",
                            f"<= {allowed_stress:.4g}", peak, allowed_stress - peak, "MPa",
                            bool(held) and peak <= allowed_stress))
        if requirements.motor_torque_limit_Nmm is not None:
            motor = max((max(abs(s.torque_alpha_Nmm), abs(s.torque_beta_Nmm)) for s in held), default=math.nan)
            limit = requirements.motor_torque_limit_Nmm
            checks.append(Check("motor torque", f"<= {limit:g}", motor, limit - motor, "N*mm",
                                bool(held) and motor <= limit))
        if requirements.motor_travel_rad is not None:
            q_extent = max(abs(a) for a in requirements.range_of_motion_rad)
            e_extent = max((max(abs(s.deflection_alpha_rad), abs(s.deflection_beta_rad)) for s in held), default=math.nan)
            travel = math.degrees(q_extent + e_extent)
            limit = math.degrees(requirements.motor_travel_rad)
            checks.append(Check("motor travel for the range of motion", f"<= {limit:g}", travel, limit - travel,
                                "deg", bool(held) and travel <= limit))
    if unheld:
        notes.append(f"{unheld} needed setting(s) cannot hold the external torque within the simulated "
                     f"range {math.degrees(cte.range_rad[0]):g}..{math.degrees(cte.range_rad[1]):g} deg; "
                     "widen [analysis] to look further")
    return ValidationResult(checks=checks, model=cte.source,
                            preload_range_deg=tuple(float(math.degrees(v)) for v in cte.range_rad),
                            reachable_stiffness_Nmm_per_rad=reachable, notes=notes)


def validate_study(study, model: str = "curve", verification=None, curve=None,
                   printability=None) -> ValidationResult:
    """Everything ``validate`` judges for a CTE study before printing: the joint's requirements
    (:func:`validate_joint`), the beam model's validity domain, printability of the part export
    builds and, when given, the continuum check (a VerificationResult). Every warning of the design
    and every broken limit is a note; a PASS needs every row to pass.

    ``model`` is "curve" (the simulated curve) or "quadratic" (its fit); ``curve`` reuses a solved
    torque curve of the study, ``printability`` its :func:`check_printability` result."""
    from ..errors import SolverError
    from ..mechanics.fitting import fit_curve
    from ..geometry.printability import check_printability

    if study.requirements is None:
        raise StudyError(f"{study.name}: no [requirements] table to validate against")
    curve = curve if curve is not None else study.torque_curve()
    if not curve.all_converged:
        raise SolverError(f"{curve.failures[0]} (run `ctedesign curve` to see which points)")
    characteristic = (CTECharacteristic.from_curve(curve) if model == "curve"
                      else CTECharacteristic.from_fit(fit_curve(curve), curve))
    result = validate_joint(characteristic, study.material, study.requirements)
    notes = list(curve.warnings)
    if curve.stress_model == "straight_beam":
        notes.append("stress read as |N|/A + |M|c/I ([analysis] stress_model = \"straight_beam\"): tight bends and "
                     "root fillets raise the printed part's stress above it")
    result.checks.append(validity_check(curve.validity, verification))
    notes.extend(f"beam model outside its validity domain: {c.text()}" for c in curve.validity.failed)
    if printability is None:
        printability = check_printability(study.cte, study.export)
    result.checks.append(printability_check(printability, study.cte))
    notes.extend(f"not printable: {problem}" for problem in printability.problems)
    if verification is not None:
        result.checks.append(continuum_check(verification))
        notes.extend(verification.notes)
    elif getattr(study.material, "continuum_law", "svk") == "neo-hookean":
        notes.append(f"{study.material.name} is an elastomer and the beam model's section is linear elastic (its "
                     "membrane strain is held to 3 %, where one beam of the printable TPU spring is within 3 % of "
                     "its neo-Hookean continuum); only the continuum of the printed part confirms the torque: "
                     "run validate --verify")
    result.notes[:0] = notes
    return result


#: the mesh check solves the curve on this many times the elements behind the verdict
MESH_REFINEMENT = 2
#: a verdict that still changes after this many refinements of the mesh fails
MAX_MESH_REFINEMENTS = 2
#: name of the validation row of a verdict that changes with the mesh
MESH_ROW = "verdict unchanged on a refined beam mesh"


@dataclass(frozen=True)
class MeshCheck:
    """The verdict's rows on the study's curve against the same curve corrected to a refined mesh.

    Attributes:
        elements, refined_elements: beam elements of the verdict's mesh and of the refined one.
        angles_deg: the check angles, where the refined mesh was solved.
        torque_change, stress_change: largest change there, as a fraction of the curve's largest
            torque and of its peak stress.
        changed: names of the rows whose pass or fail the refined mesh changes.
        converged: False when the refined curve did not converge (nothing could be compared).
    """

    elements: int
    refined_elements: int
    angles_deg: tuple[float, ...]
    torque_change: float
    stress_change: float
    changed: tuple[str, ...]
    converged: bool = True

    def note(self) -> str:
        angles = ", ".join(f"{a:+g}" for a in self.angles_deg)
        if not self.converged:
            return (f"mesh: the curve on {self.refined_elements} elements did not converge at {angles} deg; "
                    f"the verdict on {self.elements} elements is unchecked")
        change = (f"{self.elements} -> {self.refined_elements} elements at {angles} deg: torque within "
                  f"{100 * self.torque_change:.2g} %, stress within {100 * self.stress_change:.2g} %")
        if self.changed:
            return f"mesh: {change}; that changes the verdict of {'; '.join(self.changed)}"
        return f"mesh: {change}; the verdict is the same"

    def to_dict(self) -> dict:
        return {"elements": self.elements, "refined_elements": self.refined_elements,
                "angles_deg": list(self.angles_deg), "torque_change": self.torque_change,
                "stress_change": self.stress_change, "changed": list(self.changed), "converged": self.converged}


def check_mesh(study, curve, result: ValidationResult, model: str = "curve", verification=None,
               printability=None) -> MeshCheck:
    """Does the verdict ``result`` (of ``curve``) hold on a refined mesh? The refined curve is solved
    at the check angles only; the study's curve plus the interpolated change there is validated
    again and the rows compared (see the module docstring)."""
    import dataclasses

    from scipy.interpolate import CubicSpline

    analysis = study.analysis
    refined_elements = min(MESH_REFINEMENT * analysis.elements, MAX_ELEMENTS)
    half = 0.5 * max(abs(analysis.min_angle_rad), analysis.max_angle_rad)
    refined = study.torque_curve(dataclasses.replace(analysis, elements=refined_elements, step_rad=half))
    angles = tuple(float(math.degrees(a)) for a in refined.angle_rad)
    if not refined.all_converged:
        return MeshCheck(analysis.elements, refined_elements, angles, math.nan, math.nan, (), converged=False)
    ok = curve.converged
    at = refined.angle_rad
    torque_change = refined.torque_per_beam_Nmm - CubicSpline(curve.angle_rad[ok], curve.torque_per_beam_Nmm[ok])(at)
    # the peak stress has kinks where its location jumps: read it piecewise linearly
    stress_change = refined.max_stress_MPa - np.interp(at, curve.angle_rad[ok], curve.max_stress_MPa[ok])
    corrected = dataclasses.replace(
        curve, torque_per_beam_Nmm=curve.torque_per_beam_Nmm + np.interp(curve.angle_rad, at, torque_change),
        max_stress_MPa=curve.max_stress_MPa + np.interp(curve.angle_rad, at, stress_change),
        tangent_stiffness_per_beam_Nmm_per_rad=None)
    again = validate_study(study, model, verification, corrected, printability)
    changed = tuple(c.name for c, d in zip(result.checks, again.checks) if c.passed != d.passed)
    torque_scale = float(np.nanmax(np.abs(curve.torque_per_beam_Nmm))) or 1.0
    stress_scale = float(np.nanmax(curve.max_stress_MPa)) or 1.0
    return MeshCheck(analysis.elements, refined_elements, angles, float(np.max(np.abs(torque_change))) / torque_scale,
                     float(np.max(np.abs(stress_change))) / stress_scale, changed)


def validate_converged(study, model: str = "curve", verification=None, curve=None, printability=None,
                       solve=None):
    """:func:`validate_study` with the mesh behind its verdict checked (:func:`check_mesh`) and, where
    a row would change, the validation repeated on the refined mesh. Returns (result, study it was
    judged on, its curve, the last :class:`MeshCheck`); the result's notes say what the mesh check
    found, and a verdict that still changes after :data:`MAX_MESH_REFINEMENTS` refinements fails
    the row :data:`MESH_ROW`. ``solve(study)``: how a refined study's curve is solved (default
    ``study.torque_curve()``)."""
    from ..geometry.printability import check_printability

    solve = solve or (lambda s: s.torque_curve())
    curve = curve if curve is not None else solve(study)
    printability = printability if printability is not None else check_printability(study.cte, study.export)
    result = validate_study(study, model, verification, curve, printability)
    history = []
    for refinement in range(MAX_MESH_REFINEMENTS + 1):
        mesh = check_mesh(study, curve, result, model, verification, printability)
        history.append(mesh)
        if not mesh.changed or refinement == MAX_MESH_REFINEMENTS or mesh.refined_elements == mesh.elements:
            break
        study = study.replace_analysis(elements=mesh.refined_elements)
        curve = solve(study)
        result = validate_study(study, model, verification, curve, printability)
    notes = [m.note() for m in history]
    if len(history) > 1:
        notes.append(f"mesh: the verdict is taken on {history[-1].elements} elements (the study asks "
                     f"{history[0].elements}), where the refined mesh no longer changes it"
                     if not history[-1].changed else
                     f"mesh: the verdict still changes on {history[-1].refined_elements} elements")
    if history[-1].changed:
        result.checks.append(Check(MESH_ROW, "yes", math.nan, math.nan, "-", False))
    result.notes.extend(notes)
    return result, study, curve, history[-1]


def validity_check(validity, verification=None) -> Check:
    """A row for the beam model's validity domain: the check furthest below (or nearest to) its
    limit. Outside the domain it fails, unless a continuum check ran and agreed."""
    worst = min(validity.checks, key=lambda c: c.margin)
    agreed = verification is not None and verification.agrees
    name = f"beam model validity: {worst.name}" + (" (continuum agreed)" if agreed and not validity.inside else "")
    margin = worst.limit - worst.value if worst.upper else worst.value - worst.limit
    unit = "deg" if "(deg)" in worst.name else "ratio"
    return Check(name, f"{worst.relation} {worst.limit:g}", worst.value, margin, unit, validity.inside or agreed)


def printability_check(printability, design) -> Check:
    """A row for printability of the exported outline: its narrowest gap or thinnest wall against the
    [print] limit, as a ratio (>= 1 prints); fails on any broken limit."""
    limits = design.print_limits
    ratios = [(1.0, "print limits")]
    if printability.features.wall is not None:
        ratios.append((printability.features.wall.size_mm / limits.min_wall_mm, "thinnest wall / print.min_wall_mm"))
    if printability.features.gap is not None:
        ratios.append((printability.features.gap.size_mm / limits.min_gap_mm, "narrowest gap / print.min_gap_mm"))
    ratio, what = min(ratios[1:] or ratios)
    return Check(f"printable: {what}", ">= 1", ratio, ratio - 1.0, "ratio", printability.printable)


def continuum_check(verification) -> Check:
    """A validation row from a :class:`~ctedesign.spring.verify.VerificationResult`: the largest
    torque difference between beam model and plane-stress continuum against its tolerance."""
    differences = [abs(a.torque_difference) for a in verification.angles if a.torque_difference is not None]
    worst = 100 * max(differences) if len(differences) == len(verification.angles) else math.nan
    angles = ", ".join(f"{math.degrees(a.angle_rad):+g}" for a in verification.angles)
    limit = 100 * verification.tolerance
    return Check(f"beam vs continuum torque ({angles} deg)", f"<= {limit:g}", worst,
                 limit - worst, "%", verification.agrees)


def _holding_capacities(joint: AntagonisticJoint, preloads: np.ndarray) -> np.ndarray:
    """Largest torque (N*mm) the joint holds at each preload within the characteristic's range:
    psi(sigma + r) - psi(sigma - r) at the largest link deflection r the range allows (0 at none)."""
    lo, hi = joint.cte.range_rad
    reach = np.minimum(preloads - lo, hi - preloads)
    both = joint.cte.torque(np.concatenate((preloads + reach, preloads - reach)))
    return np.where(reach > 0, both[:len(preloads)] - both[len(preloads):], 0.0)
