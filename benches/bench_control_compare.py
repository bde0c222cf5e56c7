"""Elbow controllers a, b, c compared over the spring's damping and the controller's model error.

The ABS spring of studies/elbow_abs_control.toml (the TPU study's elbow device, stiffness setpoints
4000/5000/3500 N*mm/rad) with its identified b1 scaled from the TPU spring's value down to 1e-3 of
its own (b1 is proportional to the Kelvin-Voigt retardation time, so this is the material's
damping scaled), and the TPU spring of studies/elbow_tpu.toml at its own b1 as in the paper. Each
row runs the sine experiment (8 s, 1 kHz sampling, the simulated curve as the plant, the quadratic
fit as the controller's model) for the three cases with the same sampling, the same measurement
noise (seeded) and, by default, the same closed-loop bandwidth: case b's order-3 position chain
has its three poles at -60 rad/s, the order-4 chains of a and c four poles at -70.3 rad/s, which
gives (w / (s + w))^n the same -3 dB bandwidth (31 rad/s). ``--placement equal_poles`` puts every
chain's poles at -60 rad/s instead.

    python benches/bench_control_compare.py [--placement equal_bandwidth|equal_poles]
        [--position-noise DEG] [--velocity-noise RAD_PER_S] [--duration S]

Prints one row per (spring, b1, model error): RMS position error (deg), RMS stiffness error
(N*mm/rad) and the fraction of samples with a motor at its limit, per case, and which case tracks
the position best (within 5 %) among the runs that did not saturate (over 1 % of the samples) or
diverge.
"""

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctedesign.elbow.control import TabulatedCTE  # noqa: E402
from ctedesign.elbow.experiments import (Uncertainty, device_plant, nominal_model,  # noqa: E402
                                         run_elbow_experiments)
from ctedesign.elbow.joint import CTECharacteristic  # noqa: E402
from ctedesign.errors import SolverError  # noqa: E402
from ctedesign.spring.pipeline import identify_cte  # noqa: E402
from ctedesign.study.cte import load_study  # noqa: E402

UNCERTAINTIES = (Uncertainty(), Uncertainty(0.2, 0.2, 0.2), Uncertainty(-0.2, -0.2, -0.2))
#: b1 of the ABS rows as multiples of the ABS spring's own (the first: the TPU spring's b1)
ABS_SCALES = ("tpu", 1.0, 0.1, 0.01, 0.001)
SATURATED = 0.01


def rows_of(name, study, identified, b1, settings):
    fit = identified.fit
    plant = device_plant(study.elbow, TabulatedCTE.from_characteristic(
        CTECharacteristic.from_curve(identified.curve, fit.direction)), b1)
    model = nominal_model(study.elbow, fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2, b1)
    for uncertainty in UNCERTAINTIES:
        cells = {}
        for case in "abc":
            try:
                run = run_elbow_experiments(plant, model, settings, cases=(case,), uncertainties=(uncertainty,),
                                            experiments=("sine",)).table()[0]
                cells[case] = run
            except SolverError:
                cells[case] = None
        yield name, b1, uncertainty.label, cells


def cell_text(run):
    if run is None:
        return f"{'diverged':>24}"
    return (f"{run['rms_position_error_deg']:8.4f} {run['rms_stiffness_error_Nmm_per_rad']:7.1f} "
            f"{100 * run['saturated_fraction']:6.1f}%")


def best(cells):
    """The cases within 5 % of the lowest RMS position error among those that neither diverged nor
    saturated."""
    fine = {c: r["rms_position_error_deg"] for c, r in cells.items()
            if r is not None and r["saturated_fraction"] <= SATURATED}
    if not fine:
        return "none"
    lowest = min(fine.values())
    return ", ".join(c for c in "abc" if c in fine and fine[c] <= 1.05 * lowest)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--placement", choices=("equal_bandwidth", "equal_poles"), default="equal_bandwidth")
    parser.add_argument("--position-noise", type=float, default=0.0, help="deg (standard deviation)")
    parser.add_argument("--velocity-noise", type=float, default=0.0, help="rad/s (standard deviation)")
    parser.add_argument("--duration", type=float, default=8.0, help="s")
    args = parser.parse_args()
    start = time.perf_counter()
    abs_study = load_study(ROOT / "studies" / "elbow_abs_control.toml")
    tpu_study = load_study(ROOT / "studies" / "elbow_tpu.toml")
    abs_identified, tpu_identified = identify_cte(abs_study), identify_cte(tpu_study)
    b1_abs, b1_tpu = abs_identified.damping.b1_Nmms_per_rad, tpu_identified.damping.b1_Nmms_per_rad

    def settings_of(study):
        return dataclasses.replace(study.elbow_control, pole_placement=args.placement, duration_s=args.duration,
                                   position_noise_rad=math.radians(args.position_noise),
                                   velocity_noise_rad_per_s=args.velocity_noise)

    print(f"sine experiment, {args.duration:g} s, {abs_study.elbow_control.sample_rate_Hz:g} Hz, {args.placement} "
          f"(position poles: b -{settings_of(abs_study).position_pole_rad_per_s_of('b'):.1f}, a and c "
          f"-{settings_of(abs_study).position_pole_rad_per_s_of('c'):.1f} rad/s), noise {args.position_noise:g} deg / "
          f"{args.velocity_noise:g} rad/s; identified b1: TPU {b1_tpu:.2f}, ABS {b1_abs:.3f} N*mm*s/rad")
    print(f"per case: RMS q error (deg), RMS k error (N*mm/rad), saturated samples; best: within 5 % of the "
          f"lowest q error, not saturating over {SATURATED:.0%}")
    header = f"{'spring':<6} {'b1 N*mm*s/rad':>13} {'model':<9} " + " ".join(
        f"{'case ' + c:^24}" for c in "abc") + "  best"
    print(header)
    print("-" * len(header))
    jobs = [("TPU", tpu_study, tpu_identified, b1_tpu)] + [
        ("ABS", abs_study, abs_identified, b1_tpu if scale == "tpu" else b1_abs * scale) for scale in ABS_SCALES]
    for name, study, identified, b1 in jobs:
        for spring, value, label, cells in rows_of(name, study, identified, b1, settings_of(study)):
            print(f"{spring:<6} {value:13.4g} {label:<9} " + " ".join(cell_text(cells[c]) for c in "abc")
                  + f"  {best(cells)}", flush=True)
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
