"""Cost of the wrist workspace map (ctedesign.wrist.workspace): postures per second per preload.

Run: python benches/bench_wrist_workspace.py [--step DEG] [--preload RAD ...]
Prints, for each preload, the wall and CPU time of one map over the grid, per posture, with and
without the [load] payload (the loaded equilibrium is the larger part). Say the load (uptime) beside it.
"""

import argparse
import math
import os
import time
from pathlib import Path

from ctedesign.study.wrist import load_wrist_study
from ctedesign.wrist.workspace import workspace_map

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--step", type=float, default=10.0, help="grid step (deg)")
    parser.add_argument("--preload", type=float, action="append", help="preload (rad); repeat")
    args = parser.parse_args()
    study = load_wrist_study(STUDIES / "wrist.toml")
    preloads = args.preload or [0.0, 0.5]
    print(f"load average {os.getloadavg()[0]:.2f}; grid step {args.step:g} deg")
    print(f"{'preload':>8} {'payload':>8} {'postures':>9} {'wall s':>8} {'cpu s':>8} {'cpu ms/posture':>15}")
    for preload in preloads:
        for with_payload in (False, True):
            wall, cpu = time.perf_counter(), time.process_time()
            result = workspace_map(study, [preload], math.radians(args.step), with_payload=with_payload)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            count = sum(result["maps"][0]["counts"].values())
            print(f"{preload:8.3f} {str(with_payload):>8} {count:9d} {wall:8.2f} {cpu:8.2f} {1e3 * cpu / count:15.2f}")


if __name__ == "__main__":
    main()
