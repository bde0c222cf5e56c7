"""A CTE designed from its requirement: a study with rings, width, beams and material but no
thickness or centre line, and an ``[optimize]`` table without ``[optimize.variables]``.

:func:`requirement_bounds` chooses the variables and their bounds from the envelope and the
printer: H from the printable wall (``print.min_wall_mm``) up to the thinnest ring wall, the
slenderness the validity domain asks of the shortest (radial) beam and, for elastic roots, its hub
bound H/R1; p1..p4 in overlapping radial
bands that fill the annulus, their angles and p_fin's within REQUIREMENT_ANGLE_SHARE of the beam
pitch of p_in (fixed, by symmetry). :class:`RequirementProblem` draws seeded Sobol samples of a
family of smooth centre lines in that box (:func:`sampled_values`: H, the sweep from p_in to p_fin,
two bows and a radial spacing, every line leaving and meeting its rings about radially) and screens them cheaply in sample order (the centre line's geometry first: annulus,
self-overlap, neighbours; then bend radius and validity; the outline's printability last, and no
curve), keeping the first ``optimize.starts`` that pass as the starting designs of the search
(:func:`ctedesign.optimize.core.optimize_study`). When none passes, the requirement cannot be met
in the envelope: :class:`RequirementError` says why and carries the closest design screened.
"""

import collections
import dataclasses
import math

import numpy as np

from ..errors import DesignError, SolverError
from ..geometry.envelope import DesignEnvelope
from ..geometry.printability import check_printability
from ..mechanics.validity import (MAX_THICKNESS_PER_HUB_RADIUS, MIN_RING_WALL_PER_THICKNESS, MIN_SLENDERNESS,
                                  bend_margin, beam_validity)
from ..study.cte import Study
from .core import TARGET_TOLERANCE
from .cte import CTEProblem

#: interior control points p1..p4 of a designed centre line (p_in and p_fin sit on the rings)
INTERIOR_POINTS = 4
#: p_k's radius lies in R1 + (R2 - R1) * (k / 5 -+ this share): overlapping bands over the annulus
REQUIREMENT_RADIAL_BAND = 0.18
#: the angles of p1..p4 and p_fin lie within this share of the beam pitch 2 pi / N (at most pi) of p_in's
REQUIREMENT_ANGLE_SHARE = 0.4
#: the thinnest H of the search, as a share of the thickest (but at least print.min_wall_mm)
THINNEST_PER_THICKEST = 0.25
#: the continuum check of a designed spring: its torque within this of the beam model's at the
#: range ends (verify's own default) ...
CONTINUUM_TORQUE_TOLERANCE = 0.05
#: ... and its peak von Mises stress at most this share above the allowed stress (the continuum's
#: peak at a filleted root or a bend is a local value the beam's section stress averages)
CONTINUUM_STRESS_TOLERANCE = 0.15
#: SLSQP's finite-difference step (scaled variables) for a design from a requirement: 1 % of each
#: variable's bounds, well above the mesh round-off of continuum root zones (about 2e-5 of the torque)
REQUIREMENT_GRADIENT_STEP = 1e-2


class RequirementError(SolverError):
    """A requirement no design of its envelope meets; ``closest`` is the closest design screened
    (a Study) or None when no sampled centre line made a design at all."""

    def __init__(self, message: str, closest: Study | None = None):
        super().__init__(message)
        self.closest = closest


def design_paths(beams_points: int = INTERIOR_POINTS + 2) -> list[str]:
    """The design paths of a designed CTE: H, then r and phi of p1..p4, then phi of p_fin."""
    interior = range(1, beams_points - 1)
    return (["cte.thickness_mm"] + [f"cte.control_points[{k}][0]" for k in interior]
            + [f"cte.control_points[{k}][1]" for k in interior] + [f"cte.control_points[{beams_points - 1}][1]"])


def thickness_bounds(envelope: DesignEnvelope, root_model: str) -> tuple[float, float]:
    """H bounds (mm): from the printable wall to the thinnest ring wall (the validity domain's
    ring wall >= H) and the slenderness of a radial beam; raises RequirementError when the printer's
    wall does not fit."""
    span = envelope.outer_ring_inner_radius_mm - envelope.inner_ring_radius_mm
    thickest = min(envelope.thinnest_ring_wall_mm / MIN_RING_WALL_PER_THICKNESS, span / MIN_SLENDERNESS[root_model])
    hub = ""
    if root_model == "elastic":
        thickest = min(thickest, MAX_THICKNESS_PER_HUB_RADIUS * envelope.inner_ring_radius_mm)
        hub = f", H/R1 <= {MAX_THICKNESS_PER_HUB_RADIUS:g} with elastic roots"
    thinnest = envelope.print_limits.min_wall_mm
    if thickest <= thinnest:
        raise RequirementError(
            f"cte: no room for a printable beam: the validity domain allows H up to {thickest:.3g} mm (the "
            f"thinnest ring wall {envelope.thinnest_ring_wall_mm:.3g} mm, a radial beam {span:.3g} mm long at L/H >= "
            f"{MIN_SLENDERNESS[root_model]:g}{hub}), the printer needs print.min_wall_mm = {thinnest:g} mm; "
            "no design to write")
    return max(thinnest, THINNEST_PER_THICKEST * thickest), thickest


def requirement_bounds(envelope: DesignEnvelope, root_model: str, phi_in_rad: float) -> dict:
    """Design path -> (low, high) of a design from a requirement (module docstring)."""
    r1, r2 = envelope.inner_ring_radius_mm, envelope.outer_ring_inner_radius_mm
    span = r2 - r1
    bounds = {"cte.thickness_mm": thickness_bounds(envelope, root_model)}
    edge = 0.02 * span
    for k in range(1, INTERIOR_POINTS + 1):
        centre = r1 + span * k / (INTERIOR_POINTS + 1)
        bounds[f"cte.control_points[{k}][0]"] = (max(r1 + edge, centre - REQUIREMENT_RADIAL_BAND * span),
                                                  min(r2 - edge, centre + REQUIREMENT_RADIAL_BAND * span))
    reach = REQUIREMENT_ANGLE_SHARE * min(envelope.pitch_rad, math.pi)
    for k in range(1, INTERIOR_POINTS + 2):
        bounds[f"cte.control_points[{k}][1]"] = (phi_in_rad - reach, phi_in_rad + reach)
    return {path: bounds[path] for path in design_paths()}


#: dimensions of the sampled family: H, sweep, first and second bow, radial spacing
SAMPLE_DIMENSIONS = 5
#: the bows' amplitudes over the angular reach of the bounds
FIRST_BOW_SHARE, SECOND_BOW_SHARE = 0.35, 0.15
#: the radial spacing: p_k at t_k = (k / 5) ** exp(s), s within this of 0 (points gathered to a ring)
SPACING_EXPONENT = 0.3


def sampled_values(unit, bounds: dict, phi_in_rad: float) -> dict:
    """The design path values of one point ``unit`` of [0, 1]^SAMPLE_DIMENSIONS: H across its bounds;
    the centre line phi(t) = phi_in + sweep (3 t^2 - 2 t^3) + a sin^2(pi t) + b sin(pi t) sin(2 pi t),
    level at both ends (the beam leaves and meets its rings about radially, as closed-form roots
    need), at the radial fractions t_k = (k / 5) ** exp(s) of the annulus (radii and angles kept in
    their bounds)."""
    h, sweep, first, second, spacing = np.asarray(unit, dtype=float)
    low, high = bounds["cte.thickness_mm"]
    values = {"cte.thickness_mm": low + h * (high - low)}
    last = INTERIOR_POINTS + 1
    lo_phi, hi_phi = bounds[f"cte.control_points[{last}][1]"]
    reach = 0.5 * (hi_phi - lo_phi)
    sweep = (2 * sweep - 1) * reach
    first, second = (2 * first - 1) * FIRST_BOW_SHARE * reach, (2 * second - 1) * SECOND_BOW_SHARE * reach
    exponent = math.exp((2 * spacing - 1) * SPACING_EXPONENT)
    r_low, _ = bounds["cte.control_points[1][0]"]
    _, r_high = bounds[f"cte.control_points[{INTERIOR_POINTS}][0]"]
    for k in range(1, last + 1):
        t = (k / last) ** exponent
        phi = (phi_in_rad + sweep * t * t * (3 - 2 * t) + first * math.sin(math.pi * t) ** 2
               + second * math.sin(math.pi * t) * math.sin(2 * math.pi * t))
        values[f"cte.control_points[{k}][1]"] = min(max(phi, lo_phi), hi_phi)
        if k < last:
            r_lo, r_hi = bounds[f"cte.control_points[{k}][0]"]
            r = r_low + t * (r_high - r_low)
            values[f"cte.control_points[{k}][0]"] = min(max(r, r_lo), r_hi)
    return {path: values[path] for path in bounds}


def design_at(envelope: DesignEnvelope, values: dict, phi_in_rad: float):
    """The CTEDesign of design path values (raises DesignError for an invalid centre line)."""
    r1, r2 = envelope.inner_ring_radius_mm, envelope.outer_ring_inner_radius_mm
    last = INTERIOR_POINTS + 1
    points = [(r1, phi_in_rad)] + [(values[f"cte.control_points[{k}][0]"], values[f"cte.control_points[{k}][1]"])
                                   for k in range(1, last)] + [(r2, values[f"cte.control_points[{last}][1]"])]
    return envelope.design(values["cte.thickness_mm"], points)


@dataclasses.dataclass
class Screening:
    """What the screen of the sampled centre lines found: the scaled points that pass (sample
    order), how many were tried, why the others failed (reason -> count), and the closest failure
    (a design and its smallest margin) when any made a design."""

    starts: list
    tried: int
    failures: collections.Counter
    closest: tuple | None


def screen_design(design, study: Study) -> float:
    """Smallest margin of ``design`` against the enforced design checks that need no curve (>= 0:
    passes): bend radius, validity (without the curve's axial strain) and, last and dearest,
    printability."""
    settings = study.optimize
    margins = []
    if "bend_radius" in settings.design_checks:
        margins.append(bend_margin(design, 2.0 * settings.min_bend_radius_per_thickness))
    if "validity" in settings.design_checks:
        margins += [c.margin for c in beam_validity(design, study.analysis.root_model).checks
                    if not c.name.startswith("tightest bend")]
    if margins and min(margins) < 0:
        return min(margins)
    if "printable" in settings.design_checks:
        printability = check_printability(design, study.export, sizes=False)
        margin = printability.margin(design)
        margins.append(margin if printability.printable or margin < 0 else -1.0)
    return min(margins, default=1.0)


def screen_samples(study: Study, bounds: dict, phi_in_rad: float) -> Screening:
    """Seeded Sobol samples of the scaled box of ``bounds`` screened in sample order until
    ``optimize.starts`` pass (module docstring)."""
    from scipy.stats import qmc  # only a design from a requirement samples

    settings = study.optimize
    paths = list(bounds)
    lower = np.array([bounds[p][0] for p in paths])
    upper = np.array([bounds[p][1] for p in paths])
    unit = qmc.Sobol(SAMPLE_DIMENSIONS, scramble=True, rng=settings.seed).random_base2(int(math.log2(settings.samples)))
    starts, failures, closest, tried = [], collections.Counter(), None, 0
    for u in unit:
        tried += 1
        values = sampled_values(u, bounds, phi_in_rad)
        z = (np.array([values[p] for p in paths]) - lower) / (upper - lower)
        try:
            design = design_at(study.envelope, values, phi_in_rad)
            margin = screen_design(design, study)
        except DesignError as error:
            failures[str(error).split(":")[0] + _reason(str(error))] += 1
            continue
        if margin >= 0:
            starts.append(z)
            if len(starts) == settings.starts:
                break
        else:
            failures["design checks (bend, validity, printability)"] += 1
            if closest is None or margin > closest[1]:
                closest = (design, margin)
    return Screening(starts, tried, failures, closest)


def _reason(message: str) -> str:
    """A short kind of a DesignError message, for the tally of screened failures."""
    for words, kind in (("overlaps itself", " (self-overlap)"), ("beam 1", " (neighbouring beams)"),
                        ("leaves the annulus", " (leaves the annulus)"), ("crosses itself", " (self-crossing)"),
                        ("off radial", " (root angle)")):
        if words in message:
            return kind
    return ""


class RequirementProblem(CTEProblem):
    """The CTE problem of a study without [optimize.variables]: its variables, bounds and starting
    designs chosen here (module docstring); the study's own design, when it has one, is the first
    start."""

    def __init__(self, study: Study, progress=None):
        own = study.cte if study.cte is not None and len(study.cte.control_points) == INTERIOR_POINTS + 2 else None
        self.envelope = study.envelope
        self.phi_in_rad = own.control_points[0][1] if own is not None else 0.0
        bounds = requirement_bounds(self.envelope, study.analysis.root_model, self.phi_in_rad)
        screening = screen_samples(study, bounds, self.phi_in_rad)
        self.screening = screening
        settings = study.optimize
        if not screening.starts:
            raise self._no_room(study, screening)
        unit = screening.starts
        lower = np.array([b[0] for b in bounds.values()])
        upper = np.array([b[1] for b in bounds.values()])
        first = design_at(self.envelope, dict(zip(bounds, (lower + unit[0] * (upper - lower)).tolist())), self.phi_in_rad)
        if own is not None:
            values = _values_of(own)
            if not all(lo <= values[p] <= hi for p, (lo, hi) in bounds.items()):
                own = None
        base = dataclasses.replace(study, cte=own or first, optimize=dataclasses.replace(
            settings, bounds=bounds, gradient_step=settings.gradient_step or REQUIREMENT_GRADIENT_STEP))
        super().__init__(base, progress)
        self.starts = ([self.start] if own is not None else []) + [np.asarray(z, dtype=float) for z in unit]

    def caveats(self, study: Study, curve) -> list[str]:
        """The CTE caveats and, with ``optimize.continuum_check``, the plane-stress continuum of the
        printed part against the beam model at the range ends (torque and peak stress, the figures in
        :attr:`check_lines`)."""
        found = super().caveats(study, curve)
        if not self.settings.continuum_check:
            return found
        from ..spring.verify import verify_study  # meshing and FE only for a designed spring

        analysis = study.analysis
        angles = [a for a in (analysis.min_angle_rad, analysis.max_angle_rad) if a != 0]
        result = verify_study(study, angles, fine_mm=self.settings.continuum_mesh_mm, refine=False,
                              tolerance=CONTINUUM_TORQUE_TOLERANCE)
        self.check_lines += ["plane-stress continuum of the printed part (" + f"{result.dofs} dofs, "
                            f"{result.fine_size_mm:.3g} mm elements) against the beam model: " + "; ".join(
                                f"{math.degrees(a.angle_rad):+g} deg torque {a.continuum_torque_Nmm:.5g} N*mm "
                                f"({a.torque_difference:+.1%}), peak stress {a.continuum_von_mises_MPa:.3g} MPa"
                                if a.torque_difference is not None else f"{math.degrees(a.angle_rad):+g} deg not solved"
                                for a in result.angles)]
        for angle in result.angles:
            where = f"{math.degrees(angle.angle_rad):+g} deg"
            if angle.torque_difference is None:
                found.append(f"the continuum check has no state at {where}: {angle.failure or 'not solved'}")
                continue
            if abs(angle.torque_difference) > CONTINUUM_TORQUE_TOLERANCE:
                found.append(f"its plane-stress continuum's torque differs by {angle.torque_difference:+.1%} at {where} "
                             f"(tolerance {CONTINUUM_TORQUE_TOLERANCE:.0%})")
            limit = (1 + CONTINUUM_STRESS_TOLERANCE) * self.allowed_stress_MPa
            if angle.continuum_von_mises_MPa > limit:
                found.append(f"its plane-stress continuum's peak stress is {angle.continuum_von_mises_MPa:.3g} MPa at "
                             f"{where}, above {limit:.3g} MPa (the allowed stress + {CONTINUUM_STRESS_TOLERANCE:.0%})")
        return found

    def _no_room(self, study: Study, screening: Screening) -> RequirementError:
        envelope = self.envelope
        common = ", ".join(f"{count} {reason}" for reason, count in screening.failures.most_common(3))
        text = (f"cte.beams: no room for {envelope.beams} printable beams between R1 = "
                f"{envelope.inner_ring_radius_mm:g} and R2 = {envelope.outer_ring_inner_radius_mm:g} mm: none of "
                f"{screening.tried} sampled centre lines is a valid design that passes the design checks ({common})")
        closest = None
        if screening.closest is not None:
            design, margin = screening.closest
            closest = dataclasses.replace(study, cte=design)
            text += f"; the closest (smallest check margin {margin:.3g}) is written"
        else:
            text += "; no design to write"
        return RequirementError(text, closest)


def _values_of(design) -> dict:
    """Design path -> value of a designed CTE (the inverse of :func:`design_at`)."""
    points = design.control_points
    values = {"cte.thickness_mm": design.thickness_mm}
    for k in range(1, INTERIOR_POINTS + 1):
        values[f"cte.control_points[{k}][0]"], values[f"cte.control_points[{k}][1]"] = points[k]
    values[f"cte.control_points[{INTERIOR_POINTS + 1}][1]"] = points[-1][1]
    return values


#: constraint -> the requirement it holds, as the study names it
REQUIREMENT_OF_CONSTRAINT = {
    "stress": "the allowed stress (material.stress_limit_MPa / requirements.stress_safety_factor)",
    "stiffness_low": "requirements.stiffness_range_Nmm_per_rad (its low end)",
    "stiffness_high": "requirements.stiffness_range_Nmm_per_rad (its high end)",
    "torque_held": "requirements.external_torque_Nmm",
    "motor_torque": "requirements.motor_torque_limit_Nmm",
    "validity": "the beam model's validity domain (ring walls, slenderness)",
    "printable": "the [print] limits (print.min_wall_mm, print.min_gap_mm)",
    "bend_radius": "optimize.min_bend_radius_per_thickness",
}


def unmet_requirement(result) -> str | None:
    """One line naming the requirement a design from a requirement (an OptimizationResult) does not
    meet and how close its best design came; None when it meets them all. A missed target comes
    first (with the constraints that held the design back), then a constraint no design held."""
    best = result.best
    error = best.metrics.get("target_error")
    held = list(result.active_constraints)
    if not result.feasible and result.blocking_constraint not in held:
        held.append(result.blocking_constraint)
    if error is not None and error > TARGET_TOLERANCE:
        settings = result.study.optimize
        target = ("optimize.target_torque_Nmm" if settings.objective == "target_curve" else
                  ", ".join(f"optimize.{name}" for name in ("target_a1_Nmm_per_rad", "target_a2_Nmm_per_rad2",
                                                            "target_a2_over_a1_per_rad")
                            if getattr(settings, name) is not None))
        names = [REQUIREMENT_OF_CONSTRAINT.get(name, name).split(" (")[0] for name in held]
        return (f"requirement not met: {target}: the closest design found is {100 * error:.3g} % off the target"
                + (f", held back by {', '.join(names)}" if names else ""))
    if not result.feasible:
        blocking = result.blocking_constraint
        detail = best.error or f"{blocking} margin {best.constraints[blocking]:.3g}, needs >= 0"
        return (f"requirement not met: {REQUIREMENT_OF_CONSTRAINT.get(blocking, blocking)} cannot be held by any "
                f"design found in this envelope (closest: {detail})")
    return None
