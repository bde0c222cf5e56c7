"""Elastic against continuum roots over seeded designs inside the elastic roots' validity domain.

Run: python benches/bench_root_models.py [--designs 40] [--seed 0] [--reference continuum|continuum_3d]

Draws designs around the printable TPU spring's envelope (beams 3-6, H 1.2-3.5 mm, B 6-14 mm, ring
radii and walls, root angles at both rings up to 25 deg off radial either way, root fillets 0.2-1 H
and at most half the thinner wall, TPU or ABS), keeps those inside the beam model's validity domain
with the default elastic roots (every check, the axial strain of their curve included, but the H/R1
bound this scan sets), and solves each with elastic roots and with the reference continuum roots
(plane stress by default), both with the beam section that matches those zones. Prints a row a design: root angles at hub and outer ring (deg), the
thinner ring wall over H, H over the inner ring radius, the fillet over H, and the departure
elastic / continuum - 1 of the torque (at -15, -7.5, +7.5, +15 deg) and of the peak stress over the
range; then the worst rows and the worst departure under bounds on the root angle and on H/R1, the
bound the validity domain takes for elastic roots (ctedesign/mechanics/validity.py).
"""

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctedesign.errors import DesignError  # noqa: E402
from ctedesign.geometry.outline import ROOT_FILLET_PER_RING_WALL  # noqa: E402
from ctedesign.mechanics.validity import root_angles_deg  # noqa: E402
from ctedesign.study.cte import load_study  # noqa: E402

BASE_STUDY = ROOT / "studies" / "elbow_tpu_printable.toml"
ANGLES_DEG = (-15.0, -7.5, 7.5, 15.0)
STEP_DEG = 2.5
MATERIALS = ("TPU", "ABS")


@dataclass(frozen=True)
class Departure:
    """One design of the scan: its shape figures and elastic / continuum - 1 of torque and stress."""

    index: int
    material: str
    beams: int
    hub_angle_deg: float
    outer_angle_deg: float
    wall_per_thickness: float
    thickness_per_ring_radius: float
    fillet_per_thickness: float
    torque: np.ndarray  # at ANGLES_DEG
    stress: float  # peak over the range

    @property
    def root_angle_deg(self) -> float:
        return max(self.hub_angle_deg, self.outer_angle_deg)

    @property
    def worst_torque(self) -> float:
        return float(self.torque[np.argmax(np.abs(self.torque))])


def _polar(point) -> list[float]:
    return [float(math.hypot(*point)), float(math.atan2(point[1], point[0]))]


def sample_study(rng: np.random.Generator, base=None):
    """A study drawn around the base's envelope (module docstring), or None when the draw makes no
    valid design (the design checks reject it)."""
    base = base or load_study(BASE_STUDY)
    H = rng.uniform(1.2, 3.5)
    R1, R2 = rng.uniform(8.0, 14.0), rng.uniform(32.0, 44.0)
    bore = R1 - H * rng.uniform(1.0, 3.0)
    outer = R2 + H * rng.uniform(1.0, 3.0)
    sweep = rng.uniform(0.2, 1.0)  # polar angle from the beam's start to its end (rad)
    hub_angle, outer_angle = np.radians(rng.uniform(-25.0, 25.0, 2))
    start = np.array([R1, 0.0])
    end = R2 * np.array([math.cos(sweep), math.sin(sweep)])
    radial_end = end / R2
    tangential_end = np.array([-radial_end[1], radial_end[0]])
    span = R2 - R1
    p1 = start + rng.uniform(0.12, 0.3) * span * np.array([math.cos(hub_angle), math.sin(hub_angle)])
    p4 = end - rng.uniform(0.12, 0.3) * span * (math.cos(outer_angle) * radial_end
                                                + math.sin(outer_angle) * tangential_end)
    middle = [[R1 + f * span, phi] for f, phi in
              ((rng.uniform(0.3, 0.45), rng.uniform(0.2, 0.5) * sweep),
               (rng.uniform(0.55, 0.7), rng.uniform(0.5, 0.8) * sweep))]
    points = [[R1, 0.0], _polar(p1), *middle, _polar(p4), [R2, sweep]]
    material = MATERIALS[int(rng.integers(len(MATERIALS)))]
    try:
        study = base.with_values({"material.name": material}).replace_cte(
            beams=int(rng.integers(3, 7)), width_mm=rng.uniform(6.0, 14.0), thickness_mm=H,
            bore_radius_mm=bore, inner_ring_radius_mm=R1, outer_ring_inner_radius_mm=R2,
            outer_ring_radius_mm=outer, control_points=tuple(map(tuple, points)))
        fillet = min(rng.uniform(0.2, 1.0) * H, ROOT_FILLET_PER_RING_WALL * min(R1 - bore, outer - R2))
        return study.replace_export(root_fillet_mm=fillet).replace_analysis(
            root_model="elastic", step_rad=math.radians(STEP_DEG))
    except DesignError:
        return None


#: the beam section set beside each continuum root model: the plane-stress section with plane-stress
#: zones, the wide strip (the printed roots' default) with 3D zones
SECTIONS = {"continuum": "plane_stress", "continuum_3d": "wide_strip"}
#: the validity check this scan sets (ctedesign/mechanics/validity.py); the scan measures the
#: domain without it
HUB_CHECK = "hub H / R1"


def departure(index: int, study, reference: str = "continuum", bounded: bool = False) -> Departure | None:
    """Elastic against ``reference`` roots for one study inside the elastic domain (without its
    H/R1 bound unless ``bounded``); None when it is outside or a curve does not converge. Both with
    the beam section that matches the reference zones (SECTIONS): the roots alone differ."""
    study = study.replace_analysis(section_model=SECTIONS[reference])
    try:
        elastic = study.torque_curve()
    except DesignError:
        return None
    if not (elastic.all_converged and elastic.validity is not None):
        return None
    if not all(c.passed for c in elastic.validity.checks if bounded or c.name != HUB_CHECK):
        return None
    try:
        continuum = study.replace_analysis(root_model=reference).torque_curve()
    except DesignError:
        return None
    if not continuum.all_converged:
        return None
    at = [int(np.argmin(np.abs(elastic.angle_rad - math.radians(a)))) for a in ANGLES_DEG]
    design = study.cte
    hub, outer = root_angles_deg(design)
    wall = min(design.inner_ring_radius_mm - design.bore_radius_mm,
               design.outer_ring_radius_mm - design.outer_ring_inner_radius_mm)
    return Departure(
        index, study.material.name, design.beams, hub, outer, wall / design.thickness_mm,
        design.thickness_mm / design.inner_ring_radius_mm, study.root_fillet_mm / design.thickness_mm,
        elastic.torque_Nmm[at] / continuum.torque_Nmm[at] - 1.0,
        float(elastic.max_stress_MPa.max() / continuum.max_stress_MPa.max() - 1.0))


def drawn_study(seed: int, draw: int, base=None):
    """The study of draw ``draw`` of the scan with ``seed`` (each draw has its own generator)."""
    return sample_study(np.random.default_rng([seed, draw]), base)


def scan(designs: int, seed: int = 0, reference: str = "continuum", draws: int | None = None, found=None,
         bounded: bool = False):
    """Up to ``designs`` departures from seeded draws (at most ``draws``, default 20 a design) inside
    the elastic domain (with its H/R1 bound when ``bounded``); ``found(row)`` is called with each."""
    base = load_study(BASE_STUDY)
    rows, draw = [], 0
    while len(rows) < designs and draw < (draws or 20 * designs):
        study = drawn_study(seed, draw, base)
        if study is not None and (row := departure(draw, study, reference, bounded)) is not None:
            rows.append(row)
            if found:
                found(row)
        draw += 1
    return rows


def row_text(row: Departure) -> str:
    torque = " ".join(f"{100 * t:+6.1f}" for t in row.torque)
    return (f"{row.index:5d} {row.material:>4} {row.beams:2d} {row.hub_angle_deg:6.1f} {row.outer_angle_deg:6.1f} "
            f"{row.wall_per_thickness:6.2f} {row.thickness_per_ring_radius:6.3f} {row.fillet_per_thickness:6.2f}  "
            f"{torque}  {100 * row.stress:+6.1f}")


HEADER = (f"{'draw':>5} {'mat':>4} {'N':>2} {'hub':>6} {'outer':>6} {'wall/H':>6} {'H/R1':>6} {'r/H':>6}  "
          + " ".join(f"{a:+6.1f}" for a in ANGLES_DEG) + f"  {'stress':>6}")
UNITS = (f"{'':>5} {'':>4} {'':>2} {'deg':>6} {'deg':>6} {'-':>6} {'-':>6} {'-':>6}  "
         + " ".join(f"{'% T':>6}" for _ in ANGLES_DEG) + f"  {'% σ':>6}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reference", choices=("continuum", "continuum_3d"), default="continuum")
    args = parser.parse_args()
    print(f"elastic / {args.reference} roots - 1, designs inside the elastic domain without its H/R1 bound, "
          f"seed {args.seed}")
    print(HEADER)
    print(UNITS)
    rows = scan(args.designs, args.seed, args.reference, found=lambda row: print(row_text(row), flush=True))
    print("worst torque and stress departures:")
    for row in sorted(rows, key=lambda r: -abs(r.worst_torque))[:3]:
        print(row_text(row))
    for row in sorted(rows, key=lambda r: -abs(r.stress))[:3]:
        print(row_text(row))
    for name, value, bounds in (("root angle", lambda r: r.root_angle_deg, (25.0, 20.0, 15.0, 10.0)),
                                ("H/R1", lambda r: r.thickness_per_ring_radius, (0.3, 0.2, 0.15, 0.12, 0.1, 0.08))):
        for bound in bounds:
            inside = [r for r in rows if value(r) <= bound]
            if inside:
                print(f"{name} <= {bound:5.3g}: {len(inside):3d} designs, worst torque "
                      f"{100 * max(abs(r.worst_torque) for r in inside):+6.1f} %, stress "
                      f"{100 * min(r.stress for r in inside):+6.1f} .. {100 * max(r.stress for r in inside):+6.1f} %")


if __name__ == "__main__":
    main()
