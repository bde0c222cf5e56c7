"""`ctedesign validate` on wrist studies: the shipped study passes, a missed requirement fails (exit 1),
bad requirements are one-line errors (exit 2).

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import json
import math

import numpy as np
import pytest
import tomlkit

from ctedesign.wrist.statics import stiffness_report
from ctedesign.study.wrist import load_wrist_study
from ctedesign.wrist.validation import checked_postures, validate_wrist

from .conftest import STUDIES
from .test_cli import run

WRIST = STUDIES / "wrist.toml"


def _study_file(tmp_path, **requirements):
    document = tomlkit.parse(WRIST.read_text())
    document["requirements"].update(requirements)
    path = tmp_path / "wrist_variant.toml"
    path.write_text(tomlkit.dumps(document))
    return str(path)


def test_shipped_wrist_study_passes_through_the_cli(capsys):
    code, out, err = run(capsys, "validate", str(WRIST), "--json", "-")
    assert code == 0, err
    data = json.loads(out)
    assert data["passed"] and len(data["checks"]) == 6
    rows = {c["requirement"]: c for c in data["checks"]}
    assert rows["lowest coupler stiffness, neutral, zero preload"]["achieved"] == pytest.approx(604.5, abs=0.1)
    assert rows["highest coupler stiffness, neutral, saturation"]["achieved"] == pytest.approx(1902.3, abs=0.1)
    # tilted postures need more motor torque for the same stiffness than the neutral one
    torque = rows["motor torque at high stiffness, tilt <= 20 deg"]
    assert 0 < torque["margin"] and torque["achieved"] < 1351.0
    assert data["preload_range_deg"][1] == pytest.approx(math.degrees(0.6), rel=1e-3)


def test_motor_torque_row_is_the_torque_at_the_preload_reaching_the_high_stiffness(tmp_path):
    study = load_wrist_study(_study_file(tmp_path, tilt_range_deg=0.0))
    result = validate_wrist(study)
    torque = next(c for c in result.checks if c.name.startswith("motor torque")).achieved
    # independent: bisect the neutral stiffness for 1200 N*mm/rad on the stiffness command's reports
    lo, hi = 0.0, 0.6
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        k = stiffness_report(study.wrist, (0.0, 0.0), mid)["stiffness_eigenvalues_Nmm_per_rad"][0]
        lo, hi = (mid, hi) if k < 1200.0 else (lo, mid)
    expected = max(map(abs, stiffness_report(study.wrist, (0.0, 0.0), hi)["motor_torques_Nmm"]))
    assert torque == pytest.approx(expected, abs=0.5)  # preload tolerance 1e-4 rad
    assert len(result.checks) == 5  # no tilt row without a tilt range


def test_tilted_postures_lie_on_the_required_tilt():
    postures = checked_postures(math.radians(20.0))
    assert np.allclose(postures[0], 0.0) and len(postures) == 13
    for posture in postures[1:]:
        alpha_y, alpha_z = posture
        axis_x = math.cos(alpha_z) * math.cos(alpha_y)
        assert math.degrees(math.acos(axis_x)) == pytest.approx(20.0, abs=1e-9)


@pytest.mark.parametrize("requirements, failing", [
    ({"stiffness_range_Nmm_per_rad": [650.0, 2500.0], "tilt_range_deg": 0.0},
     {"highest coupler stiffness, neutral, saturation", "motor torque at high stiffness, neutral"}),
    ({"stiffness_range_Nmm_per_rad": [500.0, 1200.0], "tilt_range_deg": 10.0, "payload_deflection_max_deg": 3.0},
     {"lowest coupler stiffness, neutral, zero preload", "lowest coupler stiffness, tilt <= 10 deg",
      "payload deflection at low stiffness, tilt <= 10 deg"}),
])
def test_missed_requirements_fail_with_exit_1(capsys, tmp_path, requirements, failing):
    code, out, err = run(capsys, "validate", _study_file(tmp_path, **requirements))
    assert code == 1, err
    failed = {line[:52].strip() for line in out.splitlines() if line.endswith("FAIL")}
    assert failed == failing
    assert "VERDICT: FAIL" in out


def test_a_lower_motor_limit_fails_the_torque_row(capsys, tmp_path):
    code, out, _ = run(capsys, "validate", _study_file(tmp_path, motor_torque_limit_Nmm=800.0, tilt_range_deg=0.0))
    assert code == 1
    assert "motor limit 800 N*mm" in out and "not reached within the preload command range" in out
    assert any(line.startswith("motor torque at high stiffness") and line.endswith("FAIL") for line in out.splitlines())


@pytest.mark.parametrize("requirements, message", [
    ({"stiffness_range_Nmm_per_rad": [1200.0, 650.0]}, "0 < low <= high"),
    ({"tilt_range_deg": 95.0}, "tilt_range must lie in [0, 90) deg"),
    ({"tilt_range_deg": 10.0, "tilt_range_rad": 0.1}, "not both"),
    ({"stiffnes_range_Nmm_per_rad": [1, 2]}, "unknown key requirements.stiffnes_range_Nmm_per_rad"),
    ({"payload_deflection_max_deg": -1.0}, "payload_deflection_max_deg must be positive"),
    ({"motor_torque_limit_Nmm": "1351"}, "motor_torque_limit_Nmm must be a finite number"),
])
def test_bad_wrist_requirements_are_one_line_errors(capsys, tmp_path, requirements, message):
    code, _, err = run(capsys, "validate", _study_file(tmp_path, **requirements))
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_missing_stiffness_range_and_cte_options_are_rejected(capsys, tmp_path):
    document = tomlkit.parse(WRIST.read_text())
    del document["requirements"]["stiffness_range_Nmm_per_rad"]
    path = tmp_path / "no_range.toml"
    path.write_text(tomlkit.dumps(document))
    code, _, err = run(capsys, "validate", str(path))
    assert code == 2 and "missing key requirements.stiffness_range_Nmm_per_rad" in err
    code, _, err = run(capsys, "validate", str(WRIST), "--thickness", "2")
    assert code == 2 and "--thickness applies to CTE studies only" in err
    del document["requirements"]
    path.write_text(tomlkit.dumps(document))
    code, _, err = run(capsys, "validate", str(path))
    assert code == 2 and "no [requirements] table" in err
