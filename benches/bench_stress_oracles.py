"""Beam-model fibre stresses against the converged continuum specimens (issue 11's bars).

Run: python benches/bench_stress_oracles.py [--tolerance 0.01]
Prints two tables. Circular-arc bars between rigid ends, R/(H/2) = 1.5 ... 10, three end loads (pure
moment; end B turned about the arc centre O; about end A's centroid): the continuum peak, the
plane-elasticity closed form (Golovin + Timoshenko & Goodier sec. 31) and the beam model's curved-beam
formula for end B turned by +1e-3 rad, with the error and the worst error over both directions and
both beam frames (kappa > 0 and kappa < 0). Filleted roots r/H = 0.25 ... 1 under an end moment and an
end force and tension, and in bending with the beam inclined 25 deg to the block-face normal (Table
2's inner root): the continuum Kt (at the root section and at the peak's section) and the beam model's
Kt (root_tension_concentration for tension).
Mesh levels (elements per H) and wall time per row; stresses in MPa for E = 1000 MPa, H = B = 1 mm.
"""

import argparse
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctedesign.mechanics.section_stress import (fibre_stresses_MPa, root_stress_concentration,  # noqa: E402
                                                root_tension_concentration)
from tests.specimens import (ArcSpecimen, FilletSpecimen, converge, curved_bar_hoop_stress_MPa,  # noqa: E402
                             solve_arc, solve_fillet)

THICKNESS_MM, WIDTH_MM = 1.0, 1.0
RATIOS = (1.5, 2.0, 3.0, 5.0, 10.0)
FILLETS = (0.25, 0.5, 0.75, 1.0)
#: inclination of Table 2's inner beam root to the hub's normal (deg)
INCLINED_DEG = 25.0


def arc_rows(tolerance):
    """One row per arc and load: the + rotation in the counter-clockwise frame; ``worst`` is the largest
    |error| over both rotation directions and both frames, ``signs`` whether the formula has the
    continuum's sign at its peak in all four."""
    H, B = THICKNESS_MM, WIDTH_MM
    print(f"{'R/c':>5} {'load':>8} {'levels /H':>12} {'fibre':>6} {'continuum':>10} {'exact':>10} "
          f"{'formula':>10} {'error':>7} {'worst':>7} {'signs':>5} {'s':>5}")
    for ratio in RATIOS:
        specimen = ArcSpecimen(ratio * H / 2, H, B)
        R, a, b = specimen.radius_mm, specimen.inner_radius_mm, specimen.outer_radius_mm
        for label, pivot in (("moment", None), ("pivot O", (0.0, 0.0)), ("pivot A", (R, 0.0))):
            start = time.perf_counter()
            rows, signs = [], True
            for sign in (1, -1):
                result = converge(lambda n: solve_arc(specimen, n, rotation_rad=sign * 1e-3, pivot_mm=pivot),
                                  tolerance=tolerance)
                for ccw in (True, False):
                    cmp = result.solution.compare(lambda N, M, k: fibre_stresses_MPa(N, M, k, H, B), ccw)
                    signs &= cmp.formula_at_continuum_peak_MPa * cmp.continuum_MPa > 0
                    rows.append((result, cmp))
            seconds = time.perf_counter() - start
            result, first = rows[0]
            # the closed form takes the counter-clockwise frame (inner fibre at y = +H/2)
            exact = result.solution.compare(lambda N, M, k: (curved_bar_hoop_stress_MPa(a, b, B, N, M, a),
                                                             curved_bar_hoop_stress_MPa(a, b, B, N, M, b)))
            worst = max((cmp.error for _, cmp in rows), key=abs)
            levels = ",".join(f"{n:.3g}" for n, _ in result.levels)
            print(f"{ratio:5.1f} {label:>8} {levels:>12} {first.fibre:>6} {first.continuum_MPa:10.5f} "
                  f"{exact.formula_MPa:10.5f} {first.formula_MPa:10.5f} {100 * first.error:+6.1f}% "
                  f"{100 * worst:+6.1f}% {'ok' if signs else 'WRONG':>5} {seconds:5.2f}")


def fillet_rows(tolerance):
    """Beam square to the block face, and inclined by INCLINED_DEG (Table 2's inner root) in bending."""
    H, B = THICKNESS_MM, WIDTH_MM
    print(f"{'r/H':>5} {'incl':>5} {'load':>7} {'levels /H':>12} {'peak at x,y mm':>15} {'Kt root':>8} "
          f"{'Kt local':>9} {'formula':>8} {'err root':>9} {'err local':>9} {'s':>5}")
    cases = [(0.0, "moment", {"moment_Nmm": 1.0}), (0.0, "force", {"force_N": 1.0}),
             (0.0, "tension", {"axial_N": 1.0}), (INCLINED_DEG, "moment", {"moment_Nmm": 1.0})]
    for ratio in FILLETS:
        for inclination, label, load in cases:
            specimen = FilletSpecimen(H, ratio * H, B, inclination_rad=math.radians(inclination))
            kt = (root_tension_concentration if label == "tension" else root_stress_concentration)(ratio * H, H)
            start = time.perf_counter()
            result = converge(lambda n: solve_fillet(specimen, n, **load), tolerance=tolerance)
            seconds = time.perf_counter() - start
            s = result.solution
            levels = ",".join(f"{n:.3g}" for n, _ in result.levels)
            where = f"{s.peak_location_mm[0]:.2f},{s.peak_location_mm[1]:+.2f}"
            print(f"{ratio:5.2f} {inclination:5.1f} {label:>7} {levels:>12} {where:>15} {s.kt:8.4f} {s.kt_local:9.4f} "
                  f"{kt:8.4f} {100 * (kt / s.kt - 1):+8.1f}% {100 * (kt / s.kt_local - 1):+8.1f}% {seconds:5.2f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tolerance", type=float, default=0.01, help="mesh convergence of the peak (relative)")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    arc_rows(args.tolerance)
    print()
    fillet_rows(args.tolerance)


if __name__ == "__main__":
    main()
