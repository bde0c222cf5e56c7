"""Time of the continuum check (`ctedesign verify`) for the shipped studies, and the mesh it settles on.

Run: python benches/bench_verify.py [--no-refine] [--3d] [--sharp]
Columns: study, law, model (plane stress or 3D), fine element size (mm), elements, dofs, wall time
(refinement study and non-linear solves at +-15 deg), beam/continuum torque difference, the FE
torques, the smallest det F and the largest principal nominal strain over both angles. --3d adds a
3D row per study (half width, P2 tetrahedra); --sharp sets [export] root_fillet_mm = 0 (the
geometry of the issue-11 CalculiX figures).
"""

import argparse
import dataclasses
import math
import time
from pathlib import Path

from ctedesign.spring.verify import verify_study
from ctedesign.study.cte import load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--no-refine", action="store_true")
    parser.add_argument("--3d", dest="solid", action="store_true")
    parser.add_argument("--sharp", action="store_true")
    parser.add_argument("--studies", default="elbow_abs,elbow_tpu")
    args = parser.parse_args()
    print(f"{'study':<10} {'law':<12} {'model':<12} {'fine mm':>7} {'elements':>8} {'dofs':>7} {'wall s':>7} "
          f"{'diff -15 %':>10} {'diff +15 %':>10} {'T -15':>8} {'T +15':>8} {'min J':>6} {'max ε':>6}")
    for name in args.studies.split(","):
        study = load_study(STUDIES / f"{name}.toml")
        if args.sharp:
            study = dataclasses.replace(study, export=dataclasses.replace(study.export, root_fillet_mm=0.0))
        for solid in (False, True) if args.solid else (False,):
            start = time.perf_counter()
            result = verify_study(study, [-math.radians(15), math.radians(15)], refine=not args.no_refine, solid=solid)
            elapsed = time.perf_counter() - start
            a, b = result.angles
            diffs = [math.nan if c.torque_difference is None else 100 * c.torque_difference for c in (a, b)]
            torques = [math.nan if c.continuum_torque_Nmm is None else c.continuum_torque_Nmm for c in (a, b)]
            solved = [c for c in (a, b) if c.min_J is not None]
            min_J = min((c.min_J for c in solved), default=math.nan)
            strain = max((c.max_principal_strain for c in solved), default=math.nan)
            print(f"{name:<10} {result.law:<12} {result.model:<12} {result.fine_size_mm:7.3g} {result.elements:8d} "
                  f"{result.dofs:7d} {elapsed:7.1f} {diffs[0]:10.2f} {diffs[1]:10.2f} {torques[0]:8.1f} {torques[1]:8.1f} "
                  f"{min_J:6.3f} {strain:6.3f}")


if __name__ == "__main__":
    main()
