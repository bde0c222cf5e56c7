"""What the rig could add to the wrist's motor tracking error (seed 001 Sect. 8.2: RMS 1.21 deg).

`ctedesign control wrist studies/wrist.toml` gives an RMS motor error (Theta_ref - Theta over the
measured circle) of 0.57-0.64 deg. The motor loop does not depend on the coupler there: the worm
gear is non-backdrivable and no motor reaches its torque limit on this circle, so the spring (its
stiffness, its hysteresis) never changes a motor's motion. This bench therefore re-runs the motor
loop alone on the experiment's sampled motor references (eq 22, the study's settings) and adds, one
at a time, what the rig has and the model leaves out:

- encoder resolution (12 bit is the model's; exact, 10 bit);
- the loop rate (200 Hz; 1 kHz, 50 Hz) and a transport delay of whole samples (Simulink to NMMI);
- backlash between the motor and the encoded gearbox output (a play of width b: the output only
  moves once the motor has taken it up);
- Coulomb friction as a dead band of the speed command (the motor stands while K_P |e| is below it);
- the reference itself: Sect. 8.2 measured its 1.21 deg over "step functions, sine waves, and
  spiral posture references"; a P loop on a step of S leaves e(t) = S exp(-K_P t).

    python benches/bench_wrist_tracking.py

The first line checks the bench's loop against the product's (`simulate_circle`, same samples): they
must agree to round-off.
"""

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctedesign.study.wrist import load_wrist_study  # noqa: E402
from ctedesign.wrist.control import proportional_command  # noqa: E402
from ctedesign.wrist.experiments import circle_reference, quantized, simulate_circle  # noqa: E402

PAPER_RMS_DEG = 1.21


def motor_loop(references, settings, delay_samples=0, backlash_rad=0.0, dead_band_rad_per_s=0.0):
    """Leg motors A, B, C under eq 23 at the settings' rate: speed command K_P (ref - reading),
    clipped at the speed limit, zero inside the dead band; the reading (encoder) is of the gearbox
    output, which follows the motor through a play of ``backlash_rad``; the command uses the reading
    ``delay_samples`` samples old. Returns the output angles (n x 3, rad), sampled as the product's
    run records them (before each sample's move)."""
    period = 1.0 / settings.sample_rate_Hz
    motor = np.zeros(3)
    output = np.zeros(3)
    readings = [np.zeros(3)] * (delay_samples + 1)
    outputs = np.zeros((len(references), 3))
    for k, target in enumerate(references):
        outputs[k] = output
        readings = readings[1:] + [quantized(output, settings.encoder_resolution_rad)]
        command = proportional_command(settings.motor_gain_per_s, target, readings[0])
        speed = np.clip(command, -settings.speed_limit_rad_per_s, settings.speed_limit_rad_per_s)
        speed[np.abs(command) < dead_band_rad_per_s] = 0.0
        motor = motor + period * speed
        output = np.clip(output, motor - 0.5 * backlash_rad, motor + 0.5 * backlash_rad)
    return outputs


def rms_deg(references, outputs, mask):
    return float(np.degrees(np.sqrt(np.mean((references[mask] - outputs[mask]) ** 2))))


def main():
    study = load_wrist_study(ROOT / "studies" / "wrist.toml")
    settings = study.control
    preloads = (settings.preloads_rad[0], settings.preloads_rad[-1])
    cases = {}
    for preload in preloads:
        reference = circle_reference(study.wrist, preload, settings, study.calibration)
        cases[preload] = reference
    product = simulate_circle(study.wrist, None, cases[preloads[-1]], settings).metrics()["rms_motor_error_deg"]
    reference = cases[preloads[-1]]
    mask = reference.time_s >= settings.circle_start_s - 1e-12
    ours = rms_deg(reference.motor_rad[:, :3], motor_loop(reference.motor_rad[:, :3], settings), mask)
    print(f"check at preload {preloads[-1]:g} rad: product {product:.6f} deg, this loop {ours:.6f} deg")
    print(f"RMS motor error (deg) over the measured circle, legs A-C; the paper measured {PAPER_RMS_DEG} deg")
    print(f"{'what is added':<44} " + " ".join(f"{f'preload {p:g}':>12}" for p in preloads))

    def row(label, settings_=settings, **options):
        values = []
        for preload in preloads:
            ref = circle_reference(study.wrist, preload, settings_, study.calibration) if settings_ is not settings \
                else cases[preload]
            m = ref.time_s >= settings_.circle_start_s - 1e-12
            values.append(rms_deg(ref.motor_rad[:, :3], motor_loop(ref.motor_rad[:, :3], settings_, **options), m))
        print(f"{label:<44} " + " ".join(f"{v:12.3f}" for v in values), flush=True)

    row("nothing (the model: 12-bit encoders, 200 Hz)")
    row("exact encoders", dataclasses.replace(settings, encoder_resolution_rad=0.0))
    row("10-bit encoders", dataclasses.replace(settings, encoder_resolution_rad=2 * math.pi / 1024))
    row("1 kHz loop", dataclasses.replace(settings, sample_rate_Hz=1000.0))
    row("50 Hz loop", dataclasses.replace(settings, sample_rate_Hz=50.0))
    for samples in (1, 4, 10):
        row(f"delay {samples} samples ({1000 * samples / settings.sample_rate_Hz:g} ms)", delay_samples=samples)
    for degrees in (0.5, 1.0, 2.0, 3.0):
        row(f"backlash {degrees:g} deg", backlash_rad=math.radians(degrees))
    for degrees in (0.25, 0.5, 1.0):
        band = settings.motor_gain_per_s * math.radians(degrees)
        row(f"friction dead band K_P x {degrees:g} deg ({band:.3f} rad/s)", dead_band_rad_per_s=band)
    gain = settings.motor_gain_per_s
    print(f"steps instead of the circle: a P loop on a step of S held T s, RMS = S sqrt((1 - exp(-2 K_P T)) "
          f"/ (2 K_P T)), K_P = {gain:.1f} 1/s")
    for hold in (1.0, 2.0, 4.0):
        factor = math.sqrt(-math.expm1(-2 * gain * hold) / (2 * gain * hold))
        print(f"  held {hold:g} s: RMS {factor:.3f} S; {PAPER_RMS_DEG} deg needs S = {PAPER_RMS_DEG / factor:.1f} deg")


if __name__ == "__main__":
    main()
