"""Wrist controller simulation (seed 001 Sects. 6 and 8.5): motor model, coupler equilibrium, the
circle experiment and the eq 28 identification against the model's K_u.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import dataclasses
import json
import math

import numpy as np
import pytest

from ctedesign.wrist.experiments import (
    PAPER_GAIN_PER_S,
    QuasiStaticCoupler,
    WristControlSettings,
    circle_reference,
    motor_speeds,
    run_wrist_experiment,
    simulate_circle,
    tabulated_transmission,
)
from ctedesign.errors import StudyError
from ctedesign.wrist.control import motor_references

from .conftest import STUDIES
from .test_cli import run

WRIST = str(STUDIES / "wrist.toml")


@pytest.fixture(scope="module")
def quick_experiment(wrist_study):
    return run_wrist_experiment(wrist_study, wrist_study.control.quick())


def test_transmission_table_matches_the_closed_form(wrist_study):
    design = wrist_study.transmission
    table = tabulated_transmission(design)
    deltas = np.linspace(-0.7, 0.7, 57)  # across both slack kinks (+-0.688 rad) and past saturation
    exact = np.array([design.joint_state(d)["torque_Nmm"] for d in deltas])
    stiffness = np.array([design.joint_state(d)["stiffness_Nmm_per_rad"] for d in deltas])
    assert np.max(np.abs(table.torque_Nmm(deltas) - exact)) < 1e-3  # N*mm, of torques up to ~2000
    assert np.max(np.abs(table.stiffness_Nmm_per_rad(deltas) - stiffness)) < 0.1  # N*mm/rad, of ~10^4


def test_coupler_equilibrium_agrees_with_the_statics_package(wrist_study):
    wrist, payload = wrist_study.wrist, wrist_study.payload
    posture = np.radians([12.0, -8.0])
    motors = motor_references(wrist.geometry, posture, 0.3)
    for load in (None, payload):
        expected = wrist.equilibrium(motors, load, start=posture)
        found = QuasiStaticCoupler(wrist, load).solve(motors, posture)
        assert found == pytest.approx(expected, abs=1e-7)


def test_motor_model_speed_limit_and_stall_at_the_torque_limit():
    settings = WristControlSettings()
    limit = 1351.0
    speeds = motor_speeds(settings, [10.0, -1.0, 1.0, 1.0], [0.0, 0.0, -limit, limit], limit)
    # clipped; free; stalled (the load opposes a positive motion); free (the load would aid it)
    assert speeds.tolist() == [settings.speed_limit_rad_per_s, -1.0, 0.0, 1.0]
    assert math.log(9) / PAPER_GAIN_PER_S == pytest.approx(0.15)  # the Sect. 8.2 rise time


def test_motor_step_response_is_the_first_order_lag_of_eq_23(wrist_study):
    """A preload step with no encoder quantisation: Theta follows 1 - exp(-K_P t) at the sample times."""
    settings = dataclasses.replace(WristControlSettings(), encoder_resolution_rad=0.0, sample_rate_Hz=1000.0,
                                   preload_ramp_s=1e-3, circle_radius_rad=1e-9, approach_s=0.5, circle_period_s=0.5,
                                   ps_amplitude_rad=0.0, speed_limit_rad_per_s=100.0)
    reference = circle_reference(wrist_study.wrist, 0.1, settings)
    result = simulate_circle(wrist_study.wrist, None, reference, settings)
    t = result.time_s
    late = t > 0.01
    expected = 0.1 * (1 - (1 - settings.motor_gain_per_s / settings.sample_rate_Hz) ** (t[late] * 1000 - 1))
    assert result.motor_rad[late, 0] == pytest.approx(expected, abs=2e-4)
    assert result.posture_rad[-1] == pytest.approx([0.0, 0.0], abs=1e-6)  # pure co-contraction does not move it


def test_unloaded_circles_are_equal_and_loaded_deviation_shrinks_with_preload(quick_experiment):
    rows = quick_experiment.table()
    unloaded = [r["unloaded_rms_deviation_deg"] for r in rows]
    loaded = [r["loaded_rms_deviation_deg"] for r in rows]
    deflection = [r["rms_load_deflection_deg"] for r in rows]
    assert max(unloaded) - min(unloaded) < 0.05  # the references equalise the unloaded circles
    assert all(a > b + 0.3 for a, b in zip(loaded, loaded[1:]))  # deg: each preload step clearly stiffer
    assert all(a > b + 0.3 for a, b in zip(deflection, deflection[1:]))
    assert all(r["stalled_fraction"] == 0.0 and r["peak_motor_torque_Nmm"] < 1351.0 for r in rows)


def test_identified_stiffness_agrees_with_the_model_within_10_percent(quick_experiment):
    for ident in quick_experiment.identifications:
        assert ident.relative_error < 0.10, ident.to_dict()
        # and the check could fail: the model K_u does change along the circle by more than the error
        assert ident.model_spread > ident.relative_error
    eigen = [min(np.linalg.eigvalsh(i.model_Nmm_per_rad)) for i in quick_experiment.identifications]
    assert all(a < b for a, b in zip(eigen, eigen[1:]))


def test_identification_detects_a_wrong_model(wrist_study, quick_experiment):
    """The same loaded/unloaded data against a model with 20 % stiffer springs fails the 10 % check."""
    from ctedesign.wrist.experiments import identify_stiffness

    stiffer = wrist_study.replace_transmission(spring_rate_N_per_mm=1.2 * wrist_study.transmission.spring_rate_N_per_mm)
    preload = quick_experiment.identifications[2].preload_rad
    ident = identify_stiffness(stiffer.wrist, wrist_study.payload, quick_experiment.run(preload, False),
                               quick_experiment.run(preload, True))
    assert ident.relative_error > 0.10


def test_preload_past_saturation_is_bad_input(wrist_study):
    with pytest.raises(StudyError, match="must lie in"):
        run_wrist_experiment(wrist_study, wrist_study.control.quick(), preloads=(0.7,))


def test_settings_reject_a_gain_too_high_for_the_rate():
    with pytest.raises(StudyError, match="motor_gain_per_s"):
        WristControlSettings(sample_rate_Hz=10.0)


def test_control_wrist_command(capsys, tmp_path):
    json_path = tmp_path / "w.json"
    code, out, err = run(capsys, "control", "wrist", WRIST, "--quick", "--preload", "0rad", "--preload", "0.4rad",
                         "--json", str(json_path), "--plot", str(tmp_path / "w"))
    assert code == 0, err
    assert "K_u identified" in out and len([line for line in out.splitlines() if line.startswith("  0.")]) == 2
    data = json.loads(json_path.read_text())
    assert [p["preload_rad"] for p in data["preloads"]] == [0.0, 0.4]
    assert all(p["relative_error"] < 0.1 for p in data["preloads"])
    assert len(data["runs"]) == 4 and data["runs"][1]["loaded"] is True
    for name in ("circles", "series"):
        assert (tmp_path / f"w_{name}.png").read_bytes()[:4] == b"\x89PNG"


def test_control_wrist_bad_input_is_one_line(capsys):
    code, _, err = run(capsys, "control", "wrist", WRIST, "--quick", "--preload", "0.7rad")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "must lie in" in err


def test_wrist_control_table_is_validated(wrist_study):
    import tomllib

    from ctedesign.study.wrist import wrist_study_from_dict

    data = tomllib.loads((STUDIES / "wrist.toml").read_text())
    data["wrist_control"]["circle_radius_deg"] = -5.0
    with pytest.raises(StudyError, match="wrist_control.circle_radius_rad must be positive"):
        wrist_study_from_dict(data)
    data["wrist_control"]["circle_radius_deg"] = 15.0
    data["wrist_control"]["gain"] = 3.0
    with pytest.raises(StudyError, match="unknown key wrist_control.gain"):
        wrist_study_from_dict(data)
    assert wrist_study.control.preloads_rad == (0.0, 0.2, 0.35, 0.5)
    assert wrist_study.control.encoder_resolution_rad == pytest.approx(math.radians(0.0879))
