"""The wrist commands: outputs, JSON, and one-line errors with exit codes.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import json

import pytest

from ctedesign.errors import StudyError
from ctedesign.study.cte import load_study
from ctedesign.study.wrist import load_wrist_study

from .conftest import STUDIES
from .test_cli import run

WRIST = str(STUDIES / "wrist.toml")


def test_transmission_table_json_and_plot(capsys, tmp_path):
    png = tmp_path / "t.png"
    code, out, err = run(capsys, "wrist", "transmission", WRIST, "--step", "0.1rad", "--plot", str(png))
    assert code == 0, err
    assert "reached at |delta| = 0.6000 rad" in out and "fits" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, err = run(capsys, "wrist", "transmission", WRIST, "--json", "-", "--exudyn", "--max-deflection",
                         "0.6rad", "--step", "0.2rad")
    assert code == 0, err
    data = json.loads(out)
    assert data["delta_rad"] == pytest.approx([-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6])
    assert data["exudyn_max_deviation_percent"] < 2.0
    assert abs(data["torque_Nmm"][-1]) == pytest.approx(1351.0, rel=0.05)


def test_ik_then_fk_through_the_cli(capsys):
    code, out, err = run(capsys, "wrist", "ik", WRIST, "--posture", "20deg", "-10deg", "--json", "-")
    assert code == 0, err
    legs = json.loads(out)["legs"]
    code, out, err = run(capsys, "wrist", "fk", WRIST, "--q1", f"{legs['A'][0]}rad", f"{legs['B'][0]}rad",
                         "--json", "-")
    assert code == 0, err
    assert json.loads(out)["posture_rad"] == pytest.approx([0.349065850, -0.174532925], abs=1e-8)


def test_stiffness_sweep_and_ellipse_plot(capsys, tmp_path):
    png = tmp_path / "e.png"
    code, out, err = run(capsys, "wrist", "stiffness", WRIST, "--preload", "0rad", "--preload", "0.3rad",
                         "--posture", "10deg", "5deg", "--plot", str(png))
    assert code == 0, err
    assert "K_u min" in out and len(out.strip().splitlines()) == 4
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args, message", [
    (("ik", WRIST, "--posture", "80deg", "150deg"), "beyond the workspace limit"),
    (("stiffness", WRIST, "--preload", "0.65rad"), "past saturation"),
    (("fk", WRIST, "--q1", "-135deg", "105deg"), "do not close the loop"),
    (("transmission", "missing.toml"), "cannot read study file"),
])
def test_bad_input_is_one_line_with_exit_2(capsys, args, message):
    code, out, err = run(capsys, "wrist", *args)
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_short_tendon_study_is_one_line_error(capsys, tmp_path):
    text = (STUDIES / "wrist.toml").read_text().replace("tendon_length_mm = 154.063", "tendon_length_mm = 130.0")
    path = tmp_path / "short.toml"
    path.write_text(text)
    code, _, err = run(capsys, "wrist", "transmission", str(path))
    assert code == 2 and "too short to close" in err and len(err.strip().splitlines()) == 1


def test_wrist_study_loader_rejects_unknown_keys_and_cte_loader_redirects(tmp_path):
    text = (STUDIES / "wrist.toml").read_text()
    path = tmp_path / "typo.toml"
    path.write_text(text.replace("spring_rate_N_per_mm", "spring_rate_N_mm"))
    with pytest.raises(StudyError, match="unknown key transmission.spring_rate_N_mm"):
        load_wrist_study(path)
    path.write_text(text.replace("[load]", "[lod]"))
    with pytest.raises(StudyError, match="unknown table lod"):
        load_wrist_study(path)
    with pytest.raises(StudyError, match="wrist study"):
        load_study(STUDIES / "wrist.toml")
    study = load_wrist_study(STUDIES / "wrist.toml")
    assert study.payload.mass_t == pytest.approx(6.4e-4) and study.payload.arm_mm == 78.2


def test_a_cte_study_given_to_a_wrist_command_says_so(capsys):
    from ctedesign.cli import main

    with pytest.raises(SystemExit) as done:
        main(["wrist", "stiffness", str(STUDIES / "elbow_tpu.toml")])
    _, err = capsys.readouterr()
    assert done.value.code == 2 and err.count("\n") == 1 and "this is a CTE study" in err
