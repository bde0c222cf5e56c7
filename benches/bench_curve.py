"""Time per torque curve (31 angles, both directions) and where the time goes.

Run: python benches/bench_curve.py [--repeat N]
Prints, per study and mesh, the median CPU time of a whole curve, its split into model build,
Exudyn static solves and post-processing, the solver calls made, and the discretisation error of
the torque at +-15 deg against a 320-element reference.
"""

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np

from ctedesign.mechanics import AnalysisSettings, cte_statics, torque_curve
from ctedesign.study.cte import load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


class Clock:
    """Accumulates time spent in BeamModel construction and in its static solves."""

    def __init__(self):
        self.build = self.solve = 0.0
        self.solves = 0

    def install(self):
        build, solve = cte_statics.BeamModel.__init__, cte_statics.BeamModel._try_solve
        clock = self

        def timed_build(model, *args, **kwargs):
            start = time.process_time()
            build(model, *args, **kwargs)
            clock.build += time.process_time() - start

        def timed_solve(model, angle):
            start = time.process_time()
            try:
                return solve(model, angle)
            finally:
                clock.solve += time.process_time() - start
                clock.solves += 1

        cte_statics.BeamModel.__init__, cte_statics.BeamModel._try_solve = timed_build, timed_solve
        return lambda: setattr(cte_statics.BeamModel, "__init__", build) or setattr(
            cte_statics.BeamModel, "_try_solve", solve)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()
    print(f"{'study':<10} {'elements':>8} {'curve ms':>9} {'build ms':>9} {'solve ms':>9} "
          f"{'other ms':>9} {'solves':>6} {'err -15deg %':>12} {'err +15deg %':>12}")
    for name in ("elbow_abs", "elbow_tpu"):
        study = load_study(STUDIES / f"{name}.toml")
        reference = torque_curve(study.cte, study.material, AnalysisSettings(elements=320))
        for elements in (20, 40, 80):
            settings = AnalysisSettings(elements=elements)
            times, clocks = [], []
            for _ in range(args.repeat):
                clock = Clock()
                restore = clock.install()
                cte_statics._last_model.model = None  # build the model (a sweep's next curve updates it)
                start = time.process_time()
                curve = torque_curve(study.cte, study.material, settings)
                times.append(time.process_time() - start)
                restore()
                clocks.append(clock)
            median = statistics.median(times)
            clock = clocks[int(np.argsort(times)[len(times) // 2])]
            errors = [100 * abs(curve.torque_Nmm[curve.at(a)] / reference.torque_Nmm[reference.at(a)] - 1)
                      for a in (-math.radians(15), math.radians(15))]
            other = median - clock.build - clock.solve
            print(f"{name:<10} {elements:>8} {median * 1e3:9.1f} {clock.build * 1e3:9.1f} "
                  f"{clock.solve * 1e3:9.1f} {other * 1e3:9.1f} {clock.solves:>6} "
                  f"{errors[0]:12.3f} {errors[1]:12.3f}")


if __name__ == "__main__":
    main()
