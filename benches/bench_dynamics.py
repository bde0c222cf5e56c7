"""Simulated seconds per wall second: the Exudyn hysteresis run and the elbow controller at 1 kHz.

Run: python benches/bench_dynamics.py [--repeat N]
Prints the median over N repeats for the TPU study: the hysteresis run (2 cycles at 1 Hz, the
study's mesh and time steps) and a 4 s sine experiment of each controller case at 1 kHz with the
simulated-curve plant (RK4 at 0.5 ms).
"""

import argparse
import dataclasses
import time
from pathlib import Path

from timing import median_time  # benches/ is on sys.path when run as a script
from ctedesign.elbow.control import ElbowController, TabulatedCTE, simulate
from ctedesign.elbow.experiments import ElbowControlSettings, device_plant, nominal_model
from ctedesign.elbow.model import lie_terms
from ctedesign.elbow.joint import CTECharacteristic
from ctedesign.mechanics.cte_dynamics import identify_damping, simulate_hysteresis
from ctedesign.spring.pipeline import static_curve
from ctedesign.mechanics.fitting import fit_curve
from ctedesign.study.cte import load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    study = load_study(STUDIES / "elbow_tpu.toml")
    settings = study.hysteresis
    wall, loop = median_time(lambda: simulate_hysteresis(study.cte, study.material, settings, direction=-1),
                             args.repeat)
    b1 = identify_damping(loop).b1_Nmms_per_rad
    print(f"hysteresis: {settings.elements} elements, {settings.steps_per_cycle} steps/cycle, "
          f"{settings.duration_s:g} s simulated in {wall:.3f} s: {settings.duration_s / wall:.1f} simulated s per wall s")
    curve = static_curve(study)
    fit = fit_curve(curve)
    plant = device_plant(study.elbow, TabulatedCTE.from_characteristic(CTECharacteristic.from_curve(curve)), b1)
    model = nominal_model(study.elbow, fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2, b1)
    control = dataclasses.replace(study.elbow_control or ElbowControlSettings(), duration_s=4.0, sample_rate_Hz=1000.0)
    position, stiffness = control.references("sine")
    start = time.perf_counter()
    lie_terms()
    print(f"symbolic derivation and compilation of the Lie derivatives: {time.perf_counter() - start:.2f} s (once per process)")
    for case in "abc":
        controller = ElbowController(case, model, -control.position_pole_rad_per_s, -control.stiffness_pole_rad_per_s)
        wall, _ = median_time(lambda: simulate(plant, controller, position, stiffness, control.simulation()), args.repeat)
        print(f"elbow case {case} at 1 kHz (RK4 {control.step_s * 1e3:g} ms): {control.duration_s:g} s simulated in "
              f"{wall:.3f} s: {control.duration_s / wall:.1f} simulated s per wall s")


if __name__ == "__main__":
    main()
