"""Wall time and curve evaluations of the shipped optimisations.

Run: python benches/bench_optimize.py [--global]
Rows: the paper's thickness optimisation (ABS, TPU) and the a2/a1 shape optimisation (local SLSQP);
with --global also the shape optimisation by differential evolution on 2 worker processes.
"""

import argparse
import dataclasses
import time
from pathlib import Path

from ctedesign.optimize import optimize_study
from ctedesign.study import load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def run(label, study):
    start = time.perf_counter()
    result = optimize_study(study)
    elapsed = time.perf_counter() - start
    metrics = result.best.metrics
    print(f"{label:<34} {elapsed:8.2f} {result.evaluations:>6} {elapsed / result.evaluations * 1e3:8.1f} "
          f"{str(result.feasible):>8} {metrics['peak_stress_MPa']:9.3f} {metrics['a2_over_a1_per_rad']:8.4f} "
          f"{metrics['torque_per_beam_at_design_deflection_Nmm']:10.2f}")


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


if __name__ == "__main__":
    main()
