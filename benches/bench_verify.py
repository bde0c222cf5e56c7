"""Time of the continuum check (`ctedesign verify`) for the shipped studies, and the mesh it settles on.

Run: python benches/bench_verify.py [--no-refine]
Columns: study, fine element size (mm), elements, dofs, wall time of the refinement study (small-strain
solves) and of the non-linear solves at +-15 deg, and the beam/continuum torque difference.
"""

import argparse
import math
import time
from pathlib import Path

from ctedesign.continuum.verify import verify_study
from ctedesign.study import load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--no-refine", action="store_true")
    args = parser.parse_args()
    print(f"{'study':<10} {'fine mm':>8} {'elements':>9} {'dofs':>7} {'wall s':>7} {'diff -15 %':>10} {'diff +15 %':>10}")
    for name in ("elbow_abs", "elbow_tpu"):
        study = load_study(STUDIES / f"{name}.toml")
        start = time.perf_counter()
        result = verify_study(study, [-math.radians(15), math.radians(15)], refine=not args.no_refine)
        elapsed = time.perf_counter() - start
        diffs = [100 * a.torque_difference for a in result.angles]
        print(f"{name:<10} {result.fine_size_mm:8.3g} {result.elements:9d} {result.dofs:7d} {elapsed:7.1f} "
              f"{diffs[0]:10.2f} {diffs[1]:10.2f}")


if __name__ == "__main__":
    main()
