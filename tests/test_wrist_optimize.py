"""The wrist transmission in the optimizer: a wider coupler stiffness range within the motor limit,
the spring's extension and the frame; the same command, result and report as the CTE.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import dataclasses
import json
import tomllib

import numpy as np
import pytest
import tomlkit

from ctedesign.errors import StudyError
from ctedesign.optimize.core import optimize_study
from ctedesign.optimize.wrist import neutral_range, neutral_stiffness_Nmm_per_rad
from ctedesign.wrist.statics import Wrist, stiffness_report
from ctedesign.study.wrist import load_wrist_study, wrist_study_from_dict, wrist_study_to_toml

from .conftest import STUDIES
from .test_cli import run

OPTIMIZE_WRIST = STUDIES / "optimize_wrist.toml"


@pytest.fixture(scope="module")
def local_result():
    return optimize_study(load_wrist_study(OPTIMIZE_WRIST))


def test_neutral_range_of_the_shipped_wrist_agrees_with_the_stiffness_command(wrist_study):
    metrics = neutral_range(wrist_study)
    assert metrics["saturation_preload_rad"] == pytest.approx(0.6, rel=0.05)  # Sect. 8.4
    assert metrics["motor_torque_at_saturation_Nmm"] == pytest.approx(1351.0, rel=1e-9)
    for preload, key in ((0.0, "stiffness_zero_preload_Nmm_per_rad"),
                         (metrics["saturation_preload_rad"], "stiffness_saturation_Nmm_per_rad")):
        # stiffness_report solves the equilibrium; in the neutral posture it must stay there
        report = stiffness_report(wrist_study.wrist, (0.0, 0.0), preload)
        assert np.abs(report["unloaded_posture_rad"]).max() < 1e-9
        assert metrics[key] == pytest.approx(report["stiffness_eigenvalues_Nmm_per_rad"][0], rel=1e-9)
        # isotropic in the neutral posture: the smallest eigenvalue is the norm
        assert report["stiffness_eigenvalues_Nmm_per_rad"][1] == pytest.approx(metrics[key], rel=1e-6)


def test_local_optimisation_widens_the_stiffness_range_within_the_limits(local_result):
    result = local_result
    before, after = result.initial.metrics, result.best.metrics
    assert result.feasible and result.study.optimize.problem == "wrist"
    assert before["stiffness_range_Nmm_per_rad"] == pytest.approx(1297.7, abs=0.1)
    assert after["stiffness_range_Nmm_per_rad"] >= 1.3 * before["stiffness_range_Nmm_per_rad"]
    assert after["stiffness_ratio"] > before["stiffness_ratio"]
    limits = result.study.transmission
    assert after["motor_torque_at_saturation_Nmm"] <= limits.motor_torque_limit_Nmm * (1 + 1e-9)
    assert after["spring_extension_at_saturation_mm"] <= limits.spring_max_extension_mm
    assert after["width_mm"] <= after["frame_width_mm"] * (1 + 1e-9)  # an active bound, met to round-off
    # the softest setting still meets the required low end (the constraint that stops the span
    # from being bought with pretension) and the motor limit sets the top preload
    assert after["stiffness_zero_preload_Nmm_per_rad"] <= 650.0
    assert {"motor_torque", "stiffness_low", "deflection_margin"} <= set(result.active_constraints)
    # the optimised study's own physics gives the reported numbers
    wrist = Wrist(result.study.geometry, result.study.transmission)
    assert neutral_stiffness_Nmm_per_rad(wrist, after["saturation_preload_rad"]) == pytest.approx(
        after["stiffness_saturation_Nmm_per_rad"], rel=1e-12)


def test_optimised_wrist_study_reloads_with_comments_kept(local_result):
    text = wrist_study_to_toml(local_result.study, "header line")
    assert text.startswith("# header line\n")
    assert "# Values the paper leaves out were chosen here" in text
    reloaded = wrist_study_from_dict(tomllib.loads(text))
    assert reloaded.transmission == local_result.study.transmission
    source = OPTIMIZE_WRIST.read_text()
    assert "arm_angle_deg = 70.56" in source and "arm_angle_deg = 70.56\n" in text  # untouched keys stay


def test_spring_extension_constraint_binds_with_a_shorter_spring():
    study = load_wrist_study(OPTIMIZE_WRIST)
    short = study.replace_transmission(spring_max_extension_mm=4.6)  # the shipped spring reaches 4.52 mm
    result = optimize_study(short)
    assert result.feasible
    assert "spring_extension" in result.active_constraints
    assert result.best.metrics["spring_extension_at_saturation_mm"] <= 4.6 * (1 + 1e-6)
    assert result.best.metrics["stiffness_range_Nmm_per_rad"] > result.initial.metrics["stiffness_range_Nmm_per_rad"]


def _global(study, workers):
    settings = dataclasses.replace(study.optimize, method="global", workers=workers, seed=7, max_iterations=3,
                                   population=5)
    return optimize_study(dataclasses.replace(study, optimize=settings))


def test_global_method_is_seeded_and_reproducible():
    study = load_wrist_study(OPTIMIZE_WRIST)
    first, second = _global(study, 1), _global(study, 1)
    assert [e.values for e in first.history] == [e.values for e in second.history]
    assert first.best.values == second.best.values
    assert first.feasible
    assert first.best.metrics["stiffness_range_Nmm_per_rad"] > 1.2 * first.initial.metrics["stiffness_range_Nmm_per_rad"]


@pytest.mark.slow
def test_global_method_does_not_depend_on_the_worker_count():
    study = load_wrist_study(OPTIMIZE_WRIST)
    serial, parallel = _global(study, 1), _global(study, 2)
    assert [e.values for e in serial.history] == [e.values for e in parallel.history]


def test_optimize_command_writes_study_report_and_plot(capsys, tmp_path):
    out, report, png = tmp_path / "best.toml", tmp_path / "report.json", tmp_path / "plot.png"
    code, stdout, err = run(capsys, "optimize", str(OPTIMIZE_WRIST), "--out", str(out), "--report", str(report),
                            "--plot", str(png), "--max-iterations", "3")
    assert code == 0, err
    assert "objective stiffness_range, local" in stdout and "constraint spring_extension (>= 0)" in stdout
    data = json.loads(report.read_text())
    assert data["problem"] == "wrist" and data["evaluations"] == len(data["history"])
    assert data["best"]["metrics"]["stiffness_range_Nmm_per_rad"] > data["initial"]["metrics"]["stiffness_range_Nmm_per_rad"]
    assert load_wrist_study(out).transmission.spring_rate_N_per_mm == pytest.approx(
        data["best"]["values"]["transmission.spring_rate_N_per_mm"], rel=1e-12)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("change, message", [
    ({"variables": {"transmission.spring_rate": [20, 100]}}, "unknown design path"),
    ({"variables": {"transmission.motor_torque_limit_Nmm": [1000, 2000]}}, "cannot be optimised"),
    ({"variables": {"transmission.lever_pivot_mm": [15, 25]}}, "needs an index"),
    ({"variables": {"transmission.spring_rate_N_per_mm[0]": [20, 100]}}, "takes no index"),
    ({"variables": {"transmission.spring_rate_N_per_mm": [100, 20]}}, "low must be below high"),
    ({"variables": {"transmission.spring_rate_N_per_mm": [60, 100]}}, "outside its bounds"),
    ({"variables": {"cte.thickness_mm": [1, 2]}}, "unknown design path"),
    ({"objective": "max_torque"}, "unknown 'max_torque' for a wrist study"),
    ({"deflection_margin_deg": -5.0}, "deflection_margin_deg must be a positive angle"),
    ({"population": 2}, "population must be >= 4"),
    ({"design_deflection_deg": 10.0}, "unknown key optimize.design_deflection_deg"),
])
def test_bad_wrist_optimize_tables_are_one_line_errors(capsys, tmp_path, change, message):
    data = tomllib.loads(OPTIMIZE_WRIST.read_text())
    data["optimize"].update(change)
    with pytest.raises(StudyError, match=message):
        optimize_study(wrist_study_from_dict(data))
    path = tmp_path / "bad.toml"
    document = tomlkit.parse(OPTIMIZE_WRIST.read_text())
    document["optimize"].update(change)
    path.write_text(tomlkit.dumps(document))
    code, _, err = run(capsys, "optimize", str(path), "--out", str(tmp_path / "never.toml"))
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "never.toml").exists()


def test_point_and_angle_paths_are_written_back_in_the_files_units():
    study = load_wrist_study(OPTIMIZE_WRIST)
    changed = study.with_values({"transmission.lever_pivot_mm[0]": 18.5, "transmission.arm_angle_rad": 1.25})
    assert changed.transmission.lever_pivot_mm == (18.5, -37.0)
    assert changed.value("transmission.lever_pivot_mm[0]") == 18.5
    text = wrist_study_to_toml(changed)
    assert "lever_pivot_mm = [18.5, -37.0]" in text and "arm_angle_rad" not in text
    assert wrist_study_from_dict(tomllib.loads(text)).transmission.arm_angle_rad == pytest.approx(1.25, rel=1e-15)
