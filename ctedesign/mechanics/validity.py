"""Where the beam model of a CTE holds: its validity domain, checked on the design and its curve.

The beam model treats each beam as a rod held by the rings at its two roots and reads the stress
with curved-bar theory. Four conditions keep those assumptions within a few per cent, and a fifth
the closed-form roots (elastic or rigid; continuum roots are the printed part's own):

- tightest bend: the centre-line radius R against the half thickness c = H/2. The curved-bar stress
  was checked against the plane-stress continuum down to R/c = 1.5 (tests/test_stress_oracles.py);
  below, the inner fibre's radius falls under H/4 and the section is a notch, not a beam (R/c < 1
  is a fold: the printed outline closes over it);
- slenderness: centre-line length L over H; a Timoshenko beam element with elastic roots is a good
  model of a rod several thicknesses long, not of a block. With rigid clamps the root compliance is
  missing: radial bars between the Table 1 rings come out 10 % too stiff at L/H = 31 and 22 % at
  L/H = 10 against the continuum, so rigid clamps need a much longer beam;
- ring walls: the thinner ring wall against H; a ring thinner than the beams bends with them, which
  neither root model sees (the root springs are a beam's root in a thick support);
- membrane strain: the largest axial strain |N|/EA over the simulated range. The beam's material is
  linear; an elastomer's is not (a neo-Hookean bar's force is E eps (1 - eps) to first order), and a
  spring that stiffens by stretching its beams carries that error straight into its torque, where
  bending strains cancel it to first order. For a printable TPU design at 4 % axial strain the
  neo-Hookean continuum was 20 % softer at -15 deg, for the shipped one at the 3 % bound 17 %: the
  bound keeps the worst out, it does not make the model exact for elastomers (see docs/model.md).
- root angle: how far each beam's centre line leaves its ring off the ring's normal (radial), in
  degrees, for elastic and rigid roots. O'Donnell's root spring and the Roark/Peterson root
  stress-concentration factors are for a beam meeting its support at right angles: the stress
  oracle's fillets at 25 deg already had a Kt 7-12 % above the formula (unsafe), and a printable TPU
  spring whose hub root left its 3.5 mm wall 50 deg off radial differed from its neo-Hookean
  continuum by -17 % (at -15 deg) to +33 % (at +15 deg) with elastic roots, by less than 4 % with
  continuum roots (``root_model = "continuum"`` or ``"continuum_3d"``, which the check does not
  apply to).
- hub thickness: the beam thickness over the hub radius H/R1, for elastic roots. A seeded scan of
  designs inside the other bounds (benches/bench_root_models.py) found the elastic roots stiffer
  than the plane-stress continuum roots by up to 100 %, most at -15 deg where the beams pull on
  their rings, and the more the larger H/R1 (root angle, ring wall and fillet showed no such trend):
  a thick beam on a small hub bends and stretches the ring, which a root spring at a right-angled
  root in a thick support does not see. The bound keeps the scan's torque departure
  within ELASTIC_ROOT_TORQUE_TOLERANCE; the elastic root stress is then above the continuum roots'
  (conservative). Continuum roots take any H/R1.
"""

import math
from dataclasses import dataclass

from ..geometry.cte import CTEDesign
from .root_zone import CONTINUUM_ROOT_MODELS

#: smallest centre-line radius over the half thickness, R / (H/2)
MIN_BEND_RADIUS_PER_HALF_THICKNESS = 1.5
#: smallest centre-line length over the thickness, with elastic roots and with rigid clamps
MIN_SLENDERNESS = {"elastic": 8.0, "continuum": 8.0, "continuum_3d": 8.0, "rigid": 40.0}
#: smallest ring wall over the beam thickness
MIN_RING_WALL_PER_THICKNESS = 1.0
#: largest axial (membrane) strain |N| / EA over the simulated range
MAX_AXIAL_STRAIN = 0.03
#: largest angle (deg) between a beam's centre line and its ring's normal at a root, for the
#: closed-form (elastic, rigid) roots
MAX_ROOT_ANGLE_DEG = 25.0
#: largest beam thickness over the hub radius, H / R1, for elastic roots (module docstring)
MAX_THICKNESS_PER_HUB_RADIUS = 0.10
#: the torque departure elastic / continuum roots - 1 that MAX_THICKNESS_PER_HUB_RADIUS keeps the
#: scan of benches/bench_root_models.py within (worst of -15, -7.5, +7.5, +15 deg)
ELASTIC_ROOT_TORQUE_TOLERANCE = 0.05


@dataclass(frozen=True)
class ValidityCheck:
    """One condition of the domain: ``value`` must be at least ``limit`` (at most, when ``upper``);
    dimensionless ratios, or degrees where the name says so."""

    name: str
    value: float
    limit: float
    detail: str
    #: the value must stay at most the limit (default: at least)
    upper: bool = False

    @property
    def passed(self) -> bool:
        return self.value <= self.limit if self.upper else self.value >= self.limit

    @property
    def margin(self) -> float:
        """Relative room to the limit: >= 0 inside the domain."""
        if self.upper:
            return self.limit / self.value - 1.0 if self.value > 0 else math.inf
        return self.value / self.limit - 1.0

    @property
    def relation(self) -> str:
        return "<=" if self.upper else ">="

    def text(self) -> str:
        verdict = "inside" if self.passed else "OUTSIDE"
        bound = "at most" if self.upper else "at least"
        return f"{self.name} {self.value:.3g} ({bound} {self.limit:g}): {self.detail}; {verdict}"

    def to_dict(self) -> dict:
        return {"name": self.name, "value": self.value, "limit": self.limit, "relation": self.relation,
                "passed": self.passed, "detail": self.detail}


@dataclass(frozen=True)
class BeamValidity:
    """The beam model's validity checks of one design."""

    checks: tuple[ValidityCheck, ...]

    @property
    def inside(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> tuple[ValidityCheck, ...]:
        return tuple(c for c in self.checks if not c.passed)

    def summary(self) -> str:
        """One line: inside, or the conditions that put the design outside, with their numbers."""
        if self.inside:
            return "inside the beam model's validity domain (" + "; ".join(
                f"{c.name} {c.value:.3g} {c.relation} {c.limit:g}" for c in self.checks) + ")"
        return "OUTSIDE the beam model's validity domain: " + "; ".join(
            f"{c.name} {c.value:.3g}, needs {c.relation} {c.limit:g} ({c.detail})" for c in self.failed)

    def to_dict(self) -> dict:
        return {"inside": self.inside, "checks": [c.to_dict() for c in self.checks]}


def beam_validity(design: CTEDesign, root_model: str = "elastic",
                  max_axial_strain: float | None = None) -> BeamValidity:
    """The validity checks of ``design`` for the beam model with ``root_model`` roots and, when
    given, the largest axial strain its curve reached (module docstring)."""
    half = design.thickness_mm / 2.0
    radius, where = design.centerline.min_bend_radius()
    inner = radius - half
    bend = ValidityCheck(
        "tightest bend R/(H/2)", radius / half, MIN_BEND_RADIUS_PER_HALF_THICKNESS,
        f"centre-line radius {radius:.3g} mm at s = {where:.1f} mm, inner fibre radius {inner:.3g} mm"
        f"{' (a fold)' if inner <= 0 else ''} with H = {design.thickness_mm:g} mm")
    length = design.centerline.length_mm
    slender = ValidityCheck("slenderness L/H", length / design.thickness_mm, MIN_SLENDERNESS[root_model],
                            f"centre line {length:.1f} mm long, H = {design.thickness_mm:g} mm, {root_model} roots")
    inner_wall = design.inner_ring_radius_mm - design.bore_radius_mm
    outer_wall = design.outer_ring_radius_mm - design.outer_ring_inner_radius_mm
    wall = min(inner_wall, outer_wall)
    which = "hub" if inner_wall <= outer_wall else "outer ring"
    rings = ValidityCheck("ring wall / H", wall / design.thickness_mm, MIN_RING_WALL_PER_THICKNESS,
                          f"{which} wall {wall:.3g} mm, H = {design.thickness_mm:g} mm")
    checks = [bend, slender, rings]
    if root_model not in CONTINUUM_ROOT_MODELS:
        checks.append(_root_angle_check(design, root_model))
    if root_model == "elastic":
        checks.append(ValidityCheck(
            "hub H / R1", design.thickness_mm / design.inner_ring_radius_mm, MAX_THICKNESS_PER_HUB_RADIUS,
            f"H = {design.thickness_mm:g} mm on a hub of R1 = {design.inner_ring_radius_mm:g} mm, elastic roots "
            f"(within {100 * ELASTIC_ROOT_TORQUE_TOLERANCE:g} % of continuum roots up to the bound); continuum roots "
            "take any", upper=True))
    if max_axial_strain is not None:
        checks.append(ValidityCheck("axial strain |N|/EA", max_axial_strain, MAX_AXIAL_STRAIN,
                                    f"largest over the simulated range, {100 * max_axial_strain:.2g} %", upper=True))
    return BeamValidity(tuple(checks))


def root_angles_deg(design: CTEDesign) -> tuple[float, float]:
    """Angles (deg) between the centre line and the radial direction where it leaves the hub and
    where it meets the outer ring."""
    line = design.centerline
    angles = []
    for u in (0.0, line.parameter_length):
        point, tangent = line.point(u), line.tangent(u)
        cosine = abs(float(point @ tangent)) / math.hypot(*point)
        angles.append(math.degrees(math.acos(min(1.0, cosine))))
    return angles[0], angles[1]


def _root_angle_check(design: CTEDesign, root_model: str) -> ValidityCheck:
    hub, outer = root_angles_deg(design)
    which = "hub" if hub >= outer else "outer ring"
    return ValidityCheck("root angle (deg)", max(hub, outer), MAX_ROOT_ANGLE_DEG,
                         f"the beam leaves the hub {hub:.1f} deg and meets the outer ring {outer:.1f} deg "
                         f"off radial (the {which}), {root_model} roots; continuum roots take any angle",
                         upper=True)


def bend_margin(design: CTEDesign, min_radius_per_half_thickness: float = MIN_BEND_RADIUS_PER_HALF_THICKNESS) -> float:
    """R_min / (limit * H/2) - 1: >= 0 when the tightest bend is wide enough (a smooth constraint)."""
    radius, _ = design.centerline.min_bend_radius()
    return radius / (min_radius_per_half_thickness * design.thickness_mm / 2.0) - 1.0 if math.isfinite(radius) else 1.0
