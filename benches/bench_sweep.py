"""Sweep throughput per backend, and peak memory against the number of points.

Run: python benches/bench_sweep.py [--points N] [--memory]

Throughput: the Table 2 TPU spring at the default mesh (40 elements, 1 deg steps, +-15 deg) over a
grid of valid designs (thickness x radius of p2), swept in this process (--jobs 1), in 2 local
processes and on a 2-worker dask LocalCluster, with and without the [requirements] joint checks.
Points/s counts wall time from the call to the last stored row, start-up of the workers included;
"steady" counts from the first stored row to the last (start-up excluded). "CPU ms/point" is the
CPU time per point of this process (with the dask scheduler and client), its local workers and the
cluster's workers, local workers' start-up included: 2000 / it is the rate 2 idle cores would
reach, whatever else shares the machine while the bench runs.

--memory: peak resident memory of sweeps of 2,000 and 20,000 Latin hypercube points (coarse mesh,
10 elements and 5 deg steps, so that 20,000 points take minutes, not hours), each in a fresh
process with 2 local workers: the main process (which streams points and rows) and the largest
worker. Flat in the number of points means streamed, not held.
"""

import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ctedesign.study.cte import load_study
from ctedesign.sweep.runners import local_cluster, run_sweep

STUDIES = Path(__file__).resolve().parent.parent / "studies"
BASE = (STUDIES / "elbow_tpu.toml").read_text()
WITHOUT_REQUIREMENTS = BASE.split("[requirements]")[0]


def grid_table(points: int) -> str:
    """A thickness x p2-radius grid of about ``points`` designs, all valid."""
    thickness = max(2, round(math.sqrt(points * 2)))
    radius = max(1, math.ceil(points / thickness))
    return f"""
[sweep]
[sweep.parameters]
"cte.thickness_mm" = {{ range = [3.0, 5.0], count = {thickness} }}
"cte.control_points[2][0]" = {{ range = [21.0, 22.5], count = {radius} }}
"""


def throughput(points: int):
    print(f"{'backend':<28} {'requirements':>12} {'points':>7} {'wall s':>8} {'points/s':>9} {'steady':>9} {'CPU ms/point':>12} {'ok':>5}")
    from distributed import Client

    with tempfile.TemporaryDirectory() as folder, local_cluster(2) as cluster, Client(cluster) as client:
        for label, base in (("no", WITHOUT_REQUIREMENTS), ("yes", BASE)):
            path = Path(folder) / f"bench_{label}.toml"
            path.write_text(base + grid_table(points))
            study = load_study(path)
            for backend, options in (("this process (--jobs 1)", {"jobs": 1}),
                                     ("2 local processes", {"jobs": 2}),
                                     ("dask LocalCluster, 2 workers", {"scheduler": cluster.scheduler_address})):
                out = Path(folder) / f"{label}-{options}"
                stored_at = []
                cpu_before = _cpu_s() + _cluster_cpu_s(client)
                result = run_sweep(study, out, progress=lambda done, total: stored_at.append(time.perf_counter()),
                                   **options)
                # steady rate: from the first stored row to the last, worker start-up excluded
                steady = (len(stored_at) - 2) / (stored_at[-1] - stored_at[1])
                cpu = f"{1e3 * (_cpu_s() + _cluster_cpu_s(client) - cpu_before) / result.computed:.1f}"
                print(f"{backend:<28} {label:>12} {result.computed:>7} {result.wall_time_s:8.2f} "
                      f"{result.rate_points_per_s:9.2f} {steady:9.2f} {cpu:>12} {result.counts['ok']:>5}")


def _cpu_s() -> float:
    """User + system CPU seconds of this process and of its waited-for children."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _cluster_cpu_s(client) -> float:
    """CPU seconds of the cluster's worker processes (the scheduler runs in this process)."""
    return sum(client.run(_cpu_s).values())


MEMORY_TABLE = """
[sweep]
method = "latin_hypercube"
samples = {samples}
seed = 1
[sweep.parameters]
"cte.thickness_mm" = {{ bounds = [3.5, 5.5] }}
"cte.control_points[2][0]" = {{ bounds = [19.0, 22.5] }}
"""


def memory_run(samples: int):
    """One sweep in this (fresh) process; prints points, wall time and peak RSS in MB."""
    coarse = WITHOUT_REQUIREMENTS.replace("step_deg = 1.0", "step_deg = 5.0").replace("elements = 40", "elements = 10")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "memory.toml"
        path.write_text(coarse + MEMORY_TABLE.format(samples=samples))
        result = run_sweep(load_study(path), Path(folder) / "out", jobs=2)
    main_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    worker_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"{result.computed} {result.wall_time_s:.1f} {main_mb:.1f} {worker_mb:.1f}")


def memory():
    print(f"{'points':>7} {'wall s':>8} {'points/s':>9} {'main MB':>8} {'worker MB':>10}")
    for samples in (2_000, 20_000):
        done = subprocess.run([sys.executable, __file__, "--memory-run", str(samples)], capture_output=True,
                              text=True, check=True, env=os.environ)
        points, wall, main_mb, worker_mb = done.stdout.split()
        print(f"{points:>7} {float(wall):8.1f} {int(points) / float(wall):9.1f} {float(main_mb):8.1f} "
              f"{float(worker_mb):10.1f}")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--points", type=int, default=48, help="designs per throughput run")
    parser.add_argument("--memory", action="store_true", help="also measure peak memory of 2,000 and 20,000 points")
    parser.add_argument("--memory-run", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_run:
        memory_run(args.memory_run)
        return
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    throughput(args.points)
    if args.memory:
        memory()


if __name__ == "__main__":
    main()
