"""How smooth the continuum roots' peak stress is in a design variable: what an optimizer's
finite-difference gradient sees.

Run: python benches/bench_zone_noise.py [--study studies/elbow_tpu_printable.toml] [--path cte.thickness_mm]
     [--step 0.005] [--points 9] [--angle-deg -15] [--fine-per-thickness 0.333]

Steps one design variable in equal steps about the study's value (each design meshes its own root
zones) and prints, at the angle, the torque and the peak stress with their residuals from a quadratic
fitted over the scan. The torque's residual is the zones' stiffness noise, the stress's the noise of
the largest nodal stress (which node of a re-meshed fillet carries the peak); a finite-difference
step must give changes well above them. --fine-per-thickness sets the zones' element size over H
near the roots (ctedesign.continuum.root_zones.FINE_PER_THICKNESS).
"""

import argparse
import math
import time
from pathlib import Path

import numpy as np

from ctedesign.continuum import root_zones
from ctedesign.errors import CtedesignError
from ctedesign.study.cte import load_study

ROOT = Path(__file__).resolve().parent.parent


def scan(study, path: str, values, angle_rad: float):
    """(torque N*mm, peak stress MPa, CPU s) at ``angle_rad`` for each value of ``path``."""
    rows = []
    for value in values:
        start = time.process_time()
        curve = study.with_values({path: float(value)}).torque_curve()
        i = curve.at(angle_rad)
        rows.append((curve.torque_Nmm[i], curve.max_stress_MPa[i], time.process_time() - start))
    return np.array(rows)


def residual_percent(x, y) -> np.ndarray:
    """Residuals (% of the fit) of ``y`` from a quadratic in ``x``."""
    fit = np.polyval(np.polyfit(x, y, 2), x)
    return 100.0 * (y / fit - 1.0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default=str(ROOT / "studies" / "elbow_tpu_printable.toml"))
    parser.add_argument("--path", default="cte.thickness_mm", help="the design variable stepped")
    parser.add_argument("--step", type=float, default=0.005, help="its step (its unit)")
    parser.add_argument("--points", type=int, default=9)
    parser.add_argument("--angle-deg", type=float, default=-15.0)
    parser.add_argument("--fine-per-thickness", type=float, default=root_zones.FINE_PER_THICKNESS,
                        help="the zones' element size over H near the roots")
    args = parser.parse_args()
    if args.points < 3 or not args.step > 0 or not args.fine_per_thickness > 0:
        parser.error("--points must be at least 3 (a quadratic is fitted), --step and --fine-per-thickness positive")
    root_zones.FINE_PER_THICKNESS = args.fine_per_thickness
    try:
        study = load_study(args.study)
        centre = float(study.value(args.path))
        values = centre + args.step * (np.arange(args.points) - (args.points - 1) / 2)
        rows = scan(study, args.path, values, math.radians(args.angle_deg))
    except CtedesignError as error:  # a bad study, path or stepped design: one line
        raise SystemExit(f"error: {error}") from None
    torque_residual = residual_percent(values, rows[:, 0])
    stress_residual = residual_percent(values, rows[:, 1])
    print(f"{study.name}, root model {study.analysis.root_model} (zones at H x {args.fine_per_thickness:.3g}): "
          f"{args.path} in steps of {args.step:g} at {args.angle_deg:g} deg")
    print(f"{'value':>10} {'torque N*mm':>12} {'resid %':>8} {'stress MPa':>11} {'resid %':>8} {'CPU s':>6}")
    for value, (torque, stress, cpu), rt, rs in zip(values, rows, torque_residual, stress_residual):
        print(f"{value:10.4f} {torque:12.2f} {rt:+8.3f} {stress:11.3f} {rs:+8.3f} {cpu:6.1f}")
    print(f"largest residual: torque {np.abs(torque_residual).max():.3f} %, stress {np.abs(stress_residual).max():.3f} %; "
          f"stress change over one step of the fit: "
          f"{100 * abs(np.polyval(np.polyder(np.polyfit(values, rows[:, 1], 2)), centre)) * args.step / rows[:, 1].mean():.3f} %")


if __name__ == "__main__":
    main()
