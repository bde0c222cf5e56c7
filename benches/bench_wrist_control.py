"""Simulated seconds per wall second of the wrist controller (seed 001 Sect. 6, ctedesign.wrist.experiments).

Run: python benches/bench_wrist_control.py [--repeat N] [--rate HZ]
Prints the median over N repeats, for the study's [wrist_control] settings at the highest preload:
the sampled references (eq 22 with the equal-unloaded-circle shift), an unloaded and a loaded run
(P loop, motors, quasi-static coupler at every sample), and the whole four-preload experiment once.
"""

import argparse
import dataclasses
import time
from pathlib import Path

from timing import median_time  # benches/ is on sys.path when run as a script
from ctedesign.wrist.experiments import circle_reference, run_wrist_experiment, simulate_circle, tabulated_transmission
from ctedesign.study.wrist import load_wrist_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--rate", type=float, help="P-loop rate (Hz); default the study's")
    args = parser.parse_args()
    study = load_wrist_study(STUDIES / "wrist.toml")
    settings = study.control
    if args.rate:
        settings = dataclasses.replace(settings, sample_rate_Hz=args.rate)
    start = time.perf_counter()
    tabulated_transmission(study.transmission)
    print(f"transmission table: {time.perf_counter() - start:.3f} s (once per process)")
    preload = settings.preloads_rad[-1]
    duration = settings.duration_s
    wall, reference = median_time(lambda: circle_reference(study.wrist, preload, settings, study.calibration),
                                  args.repeat)
    print(f"references at {settings.sample_rate_Hz:g} Hz, preload {preload:g} rad: {duration:g} s in {wall:.3f} s: "
          f"{duration / wall:.1f} simulated s per wall s")
    for payload, label in ((None, "unloaded"), (study.payload, "loaded")):
        wall, _ = median_time(lambda: simulate_circle(study.wrist, payload, reference, settings), args.repeat)
        print(f"{label} run at {settings.sample_rate_Hz:g} Hz: {duration:g} s simulated in {wall:.3f} s: "
              f"{duration / wall:.1f} simulated s per wall s")
    start = time.perf_counter()
    run_wrist_experiment(study, settings)
    wall = time.perf_counter() - start
    total = 2 * len(settings.preloads_rad) * duration
    print(f"Sect. 8.5 experiment ({len(settings.preloads_rad)} preloads x 2 runs + eq 28): {total:g} s simulated in "
          f"{wall:.2f} s: {total / wall:.1f} simulated s per wall s")


if __name__ == "__main__":
    main()
