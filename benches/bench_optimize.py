"""Wall time and curve evaluations of the shipped optimisations.

Run: python benches/bench_optimize.py [--global]
Rows: the paper's thickness optimisation (ABS, TPU) and the a2/a1 shape optimisation (local SLSQP);
with --global also the shape optimisation by differential evolution on 2 worker processes. Then the
wrist transmission (studies/optimize_wrist.toml): coupler stiffness range before and after, local and,
with --global, differential evolution (seed 1, 2 workers).
"""

import argparse
import dataclasses
import time
from pathlib import Path

from ctedesign.optimize.core import optimize_study
from ctedesign.study.cte import load_study
from ctedesign.study.wrist import load_wrist_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def run(label, study):
    start = time.perf_counter()
    result = optimize_study(study)
    elapsed = time.perf_counter() - start
    metrics = result.best.metrics
    print(f"{label:<34} {elapsed:8.2f} {result.evaluations:>6} {elapsed / result.evaluations * 1e3:8.1f} "
          f"{str(result.feasible):>8} {metrics['peak_stress_MPa']:9.3f} {metrics['a2_over_a1_per_rad']:8.4f} "
          f"{metrics['torque_per_beam_at_design_deflection_Nmm']:10.2f}")


def run_wrist(label, study):
    start = time.perf_counter()
    result = optimize_study(study)
    elapsed = time.perf_counter() - start
    before, after = result.initial.metrics, result.best.metrics
    print(f"{label:<34} {elapsed:8.2f} {result.evaluations:>6} {elapsed / result.evaluations * 1e3:8.1f} "
          f"{str(result.feasible):>8} {before['stiffness_range_Nmm_per_rad']:9.1f} "
          f"{after['stiffness_range_Nmm_per_rad']:9.1f} {after['motor_torque_at_saturation_Nmm']:9.1f} "
          f"{after['spring_extension_at_saturation_mm']:7.3f}")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--global", dest="global_", action="store_true", help="also run differential evolution")
    args = parser.parse_args()
    print(f"{'optimisation':<34} {'wall s':>8} {'evals':>6} {'ms/eval':>8} {'feasible':>8} "
          f"{'peak MPa':>9} {'a2/a1':>8} {'T/beam':>10}")
    run("thickness, ABS (paper)", load_study(STUDIES / "optimize_thickness_abs.toml"))
    run("thickness, TPU (paper)", load_study(STUDIES / "optimize_thickness_tpu.toml"))
    shape = load_study(STUDIES / "optimize_shape_tpu.toml")
    run("shape a2/a1 -> 1.1, TPU, local", shape)
    if args.global_:
        settings = dataclasses.replace(shape.optimize, method="global", workers=2, max_iterations=30, seed=1)
        run("shape a2/a1 -> 1.1, TPU, global x2", dataclasses.replace(shape, optimize=settings))
    print(f"\n{'wrist optimisation':<34} {'wall s':>8} {'evals':>6} {'ms/eval':>8} {'feasible':>8} "
          f"{'range 0':>9} {'range 1':>9} {'motor':>9} {'ext mm':>7}")
    wrist = load_wrist_study(STUDIES / "optimize_wrist.toml")
    run_wrist("wrist stiffness range, local", wrist)
    if args.global_:
        settings = dataclasses.replace(wrist.optimize, method="global", workers=2, max_iterations=20, seed=1)
        run_wrist("wrist stiffness range, global x2", dataclasses.replace(wrist, optimize=settings))


if __name__ == "__main__":
    main()
