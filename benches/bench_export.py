"""Export time and mesh size at two chordal tolerances.

Run: python benches/bench_export.py [--repeat N]
Prints, per study and tolerance, the median wall time of the whole export (outline, extrusion,
validity checks, wall/gap measurement, STL bytes), split into outline + solid, measurement and
STL encoding, with the triangle count and the STL size. Target: under 1 s at 0.05 mm.
"""

import argparse
import statistics
import time
from pathlib import Path

from ctedesign.spring.export import export_study
from ctedesign.geometry.outline import cte_outline
from ctedesign.geometry.printability import measure_features
from ctedesign.geometry.solid import extrude_outline
from ctedesign.study.cte import load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"
TOLERANCES_MM = (0.05, 0.01)


def timed(function, *args):
    start = time.perf_counter()
    value = function(*args)
    return value, time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per case (median reported)")
    args = parser.parse_args()
    print(f"{'study':<10} {'tol mm':>7} {'total s':>8} {'solid s':>8} {'measure s':>9} {'stl s':>6} "
          f"{'triangles':>10} {'STL kB':>7}")
    for name in ("elbow_abs", "elbow_tpu"):
        base = load_study(STUDIES / f"{name}.toml")
        for tolerance in TOLERANCES_MM:
            study = base.replace_export(tolerance_mm=tolerance)
            totals, solids, measures, stls = [], [], [], []
            for _ in range(args.repeat):
                start = time.perf_counter()
                result = export_study(study)
                stl, stl_time = timed(result.stl)
                totals.append(time.perf_counter() - start)
                solid, solid_time = timed(lambda: extrude_outline(cte_outline(study.cte, study.export)))
                _, measure_time = timed(measure_features, solid.outline.contours, study.cte)
                solids.append(solid_time)
                measures.append(measure_time)
                stls.append(stl_time)
            print(f"{name:<10} {tolerance:7.2f} {statistics.median(totals):8.3f} "
                  f"{statistics.median(solids):8.3f} {statistics.median(measures):9.3f} "
                  f"{statistics.median(stls):6.3f} {result.solid.triangles:10d} {len(stl) / 1000:7.1f}")


if __name__ == "__main__":
    main()
