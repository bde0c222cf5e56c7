"""End-to-end behaviour of the command line: outputs, and one-line errors with exit codes.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import json
import math
import subprocess
import sys

import pytest

from ctedesign import __version__
from ctedesign.cli import main

from .conftest import STUDIES

ABS = str(STUDIES / "elbow_abs.toml")
TPU = str(STUDIES / "elbow_tpu.toml")


def error_lines(err):
    """stderr lines other than design warnings: an error must be exactly one of them."""
    return [line for line in err.splitlines() if not line.startswith("warning: ")]


def run(capsys, *args):
    with pytest.raises(SystemExit) as done:
        main(list(args))
    out, err = capsys.readouterr()
    return done.value.code, out, err


def test_version_and_materials(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0 and __version__ in out
    code, out, _ = run(capsys, "materials")
    assert code == 0
    for name in ("ABS", "TPU", "PLA"):
        assert name in out


def test_curve_prints_table_and_summary_and_writes_files(capsys, tmp_path):
    json_path, csv_path, png_path = tmp_path / "c.json", tmp_path / "c.csv", tmp_path / "c.png"
    code, out, err = run(capsys, "curve", ABS, "--json", str(json_path), "--csv", str(csv_path),
                         "--plot", str(png_path))
    assert code == 0, err
    assert "-15.00" in out and "peak stress" in out and "margin" in out
    data = json.loads(json_path.read_text())
    for key in ("angle_rad", "torque_Nmm", "torque_per_beam_Nmm", "stiffness_Nmm_per_rad",
                "max_stress_MPa", "stress_limit_MPa"):
        assert key in data
    assert data["angle_rad"] == sorted(data["angle_rad"]) and len(data["angle_rad"]) == 31
    assert data["stress_limit_MPa"] == 42.5
    assert data["torque_Nmm"][0] == pytest.approx(-651.44, rel=0.01)
    lines = csv_path.read_text().splitlines()
    assert lines[0].startswith("angle_rad,angle_deg,torque_Nmm") and len(lines) == 32
    assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*part"))


def test_curve_json_to_stdout_is_pure_json_and_overrides_apply(capsys):
    code, out, err = run(capsys, "curve", TPU, "--json", "-", "--thickness", "3.0", "--material", "pla",
                         "--max-angle", "10deg", "--step", "2.5deg", "--elements", "20")
    assert code == 0, err
    data = json.loads(out)
    assert data["thickness_mm"] == 3.0 and data["material"] == "PLA" and data["elements"] == 20
    assert data["angle_deg"] == pytest.approx([-10, -7.5, -5, -2.5, 0, 2.5, 5, 7.5, 10])
    assert "warning:" in err  # the Table 2 bend is still tighter than H/2 = 1.5 mm


def _write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


BAD_INPUTS = {
    "malformed": ("[cte\nbeams = 4", "malformed TOML"),
    "missing key": (open(ABS).read().replace("width_mm = 10.0", ""), "missing key cte.width_mm"),
    "negative thickness": (open(ABS).read().replace("thickness_mm = 1.014", "thickness_mm = -1.0"),
                           "cte.thickness_mm must be positive, got -1.0 mm"),
    "unknown material": (open(ABS).read().replace('name = "ABS"', 'name = "unobtainium"'),
                         "unknown material 'unobtainium'"),
    "unknown key": (open(ABS).read().replace("elements = 40", "elemnts = 40"), "unknown key analysis.elemnts"),
    "crossing spline": (open(ABS).read().replace("[11.33, 1.33]", "[30.0, 1.2]").replace(
        "[23.19, 1.70]", "[25.0, 1.9]").replace("[25.50, 1.37]", "[15.0, 1.2]"), "crosses itself"),
    "string for number": (open(ABS).read().replace("width_mm = 10.0", 'width_mm = "ten"'),
                          "cte.width_mm must be a finite number in mm"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_study_gives_one_line_error_exit_2_and_no_file(capsys, tmp_path, case):
    text, message = BAD_INPUTS[case]
    study = _write(tmp_path, text)
    out_json = tmp_path / "out.json"
    code, out, err = run(capsys, "curve", study, "--json", str(out_json))
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err
    assert "Traceback" not in err
    assert not out_json.exists()


def test_bad_option_values_give_one_line_errors(capsys, tmp_path):
    for args, message in ((["--max-angle", "fifteen"], "cannot read 'fifteen'"),
                          (["--material", "wood"], "unknown material 'wood'"),
                          (["--thickness", "-2"], "thickness_mm must be positive"),
                          (["--elements", "1"], "--elements"),
                          (["--step", "0deg"], "analysis.step must be positive")):
        code, _, err = run(capsys, "curve", ABS, *args)
        assert code == 2, args
        assert err.count("\n") == 1 and message in err, err
    code, _, err = run(capsys, "curve", str(tmp_path / "missing.toml"))
    assert code == 2 and "cannot read study file" in err


def test_range_that_does_not_converge_exits_1_with_one_line(capsys, tmp_path):
    out_json = tmp_path / "out.json"
    code, out, err = run(capsys, "curve", ABS, "--max-angle", "720deg", "--step", "45deg",
                         "--json", str(out_json))
    assert code == 1
    assert err.count("\n") == 1 and "no static equilibrium" in err and "points failed" in err
    assert "no convergence" in out
    data = json.loads(out_json.read_text())  # complete file, failed points as null
    assert None in data["torque_Nmm"] and data["converged"].count(False) == data["summary"]["failed_points"]


def test_unwritable_output_is_a_one_line_error(capsys, tmp_path):
    code, _, err = run(capsys, "curve", ABS, "--csv", str(tmp_path / "no" / "such" / "dir.csv"))
    assert code == 2 and err.count("\n") == 1 and "cannot write" in err


def test_installed_entry_point_runs(tmp_path):
    done = subprocess.run([sys.executable, "-m", "ctedesign.cli", "curve", ABS, "--max-angle", "2deg"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "peak stress" in done.stdout and done.stderr == ""
    assert math.isclose(float(done.stdout.split("\n")[3].split()[0]), -2.0)


def test_fit_json_and_text(capsys):
    code, out, err = run(capsys, "fit", TPU, "--json", "-")
    assert code == 0, err
    data = json.loads(out)
    assert data["degree"] == 2 and data["direction"] == "clockwise"
    assert data["a1_Nmm_per_rad"] > 0 and data["a2_Nmm_per_rad2"] > 0
    assert data["range_deg"] == pytest.approx([-15, 15])
    code, out, _ = run(capsys, "fit", TPU, "--degree", "4", "--range=-10deg,15deg")
    assert code == 0 and "fit of degree 4" in out and "-10.00 .. +15.00" in out
    code, _, err = run(capsys, "fit", TPU, "--range", "15deg")
    assert code == 2 and len(error_lines(err)) == 1 and "LO,HI" in err


def test_validate_fails_the_table2_tpu_spring_on_validity_and_printability_only(capsys, tmp_path):
    code, out, err = run(capsys, "validate", TPU, "--json", str(tmp_path / "t.json"))
    assert code == 1 and error_lines(err) == []
    rows = {c["requirement"]: c for c in json.loads((tmp_path / "t.json").read_text())["checks"]}
    failed = sorted(name for name, row in rows.items() if not row["passed"])
    assert failed == ["beam model validity: tightest bend R/(H/2)", "printable: narrowest gap / print.min_gap_mm"]
    assert rows["beam model validity: tightest bend R/(H/2)"]["achieved"] == pytest.approx(0.2425, abs=1e-3)
    assert "VERDICT: FAIL (2 of 7 requirements not met)" in out
    assert out.index("VERDICT") > out.index("note: not printable: gap of 0.08 mm")
    missed = _write(tmp_path, open(TPU).read().replace("[10000.0, 15000.0]", "[10000.0, 25000.0]"))
    code, out, err = run(capsys, "validate", missed, "--json", str(tmp_path / "v.json"))
    assert code == 1 and error_lines(err) == []
    assert "VERDICT: FAIL (4 of 7 requirements not met)" in out
    rows = {c["requirement"]: c for c in json.loads((tmp_path / "v.json").read_text())["checks"]}
    assert not rows["maximum joint stiffness"]["passed"] and rows["maximum joint stiffness"]["margin"] < 0
    code, out, _ = run(capsys, "validate", TPU, "--model", "quadratic")
    assert code == 1 and "degree-2 fit" in out and "VERDICT: FAIL (2 of 7" in out


def test_validate_without_requirements_is_a_one_line_error(capsys):
    code, _, err = run(capsys, "validate", ABS)
    assert code == 2 and err.count("\n") == 1 and "no [requirements]" in err


def test_optimize_writes_a_loadable_study_report_and_plot(capsys, tmp_path):
    out_toml, report, plot = tmp_path / "o.toml", tmp_path / "o.json", tmp_path / "o.png"
    code, out, err = run(capsys, "optimize", str(STUDIES / "optimize_thickness_tpu.toml"), "--out", str(out_toml),
                         "--report", str(report), "--plot", str(plot))
    # the paper's procedure enforces the stress limit only; its optimum is not printable (the fold at
    # p3) and says so instead of FEASIBLE, with exit 1 after writing its files
    assert code == 1 and error_lines(err) and "meets its constraints but is" in err
    assert f"it is written to {out_toml}" in err and "optimised study written" not in out
    assert "result: CONSTRAINTS MET, NOT A DESIGN TO PRINT" in out and "active constraints: stress" in out
    data = json.loads(report.read_text())
    assert data["feasible"] and data["history"] and data["active_constraints"] == ["stress"]
    assert any(c.startswith("not printable: gap of") for c in data["caveats"])
    assert plot.read_bytes()[:4] == b"\x89PNG"
    code, out, err = run(capsys, "curve", str(out_toml), "--json", "-")
    assert code == 0
    assert json.loads(out)["thickness_mm"] == pytest.approx(data["best"]["values"]["cte.thickness_mm"])


def test_infeasible_optimisation_exits_1_and_writes_the_closest_design(capsys, tmp_path):
    text = (STUDIES / "optimize_thickness_tpu.toml").read_text().replace(
        '"cte.thickness_mm" = [0.8, 8.0]', '"cte.thickness_mm" = [4.35, 8.0]').replace(
        'name = "TPU"', 'name = "TPU"\nstress_limit_MPa = 6.0')
    study = _write(tmp_path, text)
    out_toml = tmp_path / "closest.toml"
    code, out, err = run(capsys, "optimize", study, "--out", str(out_toml))
    assert code == 1 and len(error_lines(err)) == 1
    assert "infeasible" in err and "violates stress" in err and str(out_toml) in err
    assert "INFEASIBLE, blocked by stress" in out and out_toml.exists()
    # what was written is said once, by the error line, not as an optimised study
    assert "optimised study written" not in out


def test_hysteresis_command_prints_b1_and_writes_files(capsys, tmp_path):
    json_path, png_path = tmp_path / "h.json", tmp_path / "h.png"
    code, out, err = run(capsys, "hysteresis", TPU, "--elements", "20", "--json", str(json_path), "--plot", str(png_path))
    assert code == 0, err
    assert "b1 =" in out and "dissipated energy per cycle" in out
    data = json.loads(json_path.read_text())
    assert data["identification"]["b1_Nmms_per_rad"] > 100 and data["identification"]["energy_error"] < 0.05
    assert len(data["loop"]["torque_Nmm"]) == 200
    assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_hysteresis_without_material_damping_is_bad_input(capsys):
    code, _, err = run(capsys, "hysteresis", TPU, "--material", "PLA")
    assert code == 2 and error_lines(err) == ["error: material PLA has no retardation_time_s: no damping to simulate"]


def test_control_elbow_one_case_short_run(capsys, tmp_path):
    json_path = tmp_path / "c.json"
    code, out, err = run(capsys, "control", "elbow", TPU, "--case", "b", "--experiment", "sine", "--duration", "1.0",
                         "--uncertainty", "exact", "--uncertainty", "b1=+20%", "--json", str(json_path),
                         "--plot", str(tmp_path / "c"))
    assert code == 0, err
    assert "RMS q err" in out and "exact" in out and "b1 +20%" in out
    data = json.loads(json_path.read_text())
    assert [(r["case"], r["model"]) for r in data["runs"]] == [("b", "exact"), ("b", "b1 +20%")]
    assert data["runs"][0]["rms_position_error_deg"] < 0.05
    assert (tmp_path / "c_sine.png").read_bytes()[:4] == b"\x89PNG"
    assert "stiffness setpoints 12000, 14000, 11000 N*mm/rad; reachable" in out
    assert data["stiffness_setpoints"]["warnings"] == [] and "warning: stiffness" not in err


def test_control_elbow_warns_of_a_setpoint_the_joint_cannot_hold(capsys, tmp_path):
    text = (STUDIES / "elbow_tpu.toml").read_text().replace(
        "stiffness_steps_Nmm_per_rad = [[2.0, 14000.0], [5.0, 11000.0]]", "stiffness_steps_Nmm_per_rad = [[0.1, 40000.0]]")
    study = tmp_path / "stiff.toml"
    study.write_text(text)
    code, out, err = run(capsys, "control", "elbow", str(study), "--case", "b", "--experiment", "sine",
                         "--duration", "0.05", "--uncertainty", "exact")
    assert code == 0, err
    assert ("warning: stiffness setpoints 40000 N*mm/rad lie outside the joint's reachable range 8725..16979 N*mm/rad "
            "under the references' gravity load up to 160 N*mm") in err


def test_control_elbow_bad_uncertainty_is_one_line(capsys):
    code, _, err = run(capsys, "control", "elbow", TPU, "--uncertainty", "mass=5%")
    assert code == 2 and len(error_lines(err)) == 1 and "cannot read 'mass=5%'" in err


RADIAL = """
[cte]
beams = 3
width_mm = 10.0
thickness_mm = 1.5
bore_radius_mm = 6.5
inner_ring_radius_mm = 10.0
outer_ring_inner_radius_mm = 41.0
outer_ring_radius_mm = 46.0
control_points = [[10.0, 0.3], [25.0, 0.3], [41.0, 0.3]]

[material]
name = "ABS"

[analysis]
max_angle_deg = 5.0
"""


def test_verify_compares_beam_and_continuum_and_exits_on_disagreement(capsys, tmp_path):
    study = _write(tmp_path, RADIAL, "radial.toml")
    out_json = tmp_path / "v.json"
    code, out, err = run(capsys, "verify", study, "--angles", "5deg", "--mesh-size", "1.0", "--no-refine",
                         "--tolerance", "30", "--json", str(out_json), "--plot", str(tmp_path / "v.png"))
    assert code == 0, err
    assert "VERDICT: AGREE" in out and "single mesh" in out
    data = json.loads(out_json.read_text())
    assert data["agrees"] and len(data["angles"]) == 1 and data["angles"][0]["angle_deg"] == pytest.approx(5.0)
    assert (tmp_path / "v.png").read_bytes()[:4] == b"\x89PNG"
    code, out, _ = run(capsys, "verify", study, "--angles", "5deg", "--mesh-size", "1.0", "--no-refine",
                       "--tolerance", "1")
    assert code == 1 and "VERDICT: DISAGREE" in out and "beyond tolerance" in out
    code, _, err = run(capsys, "verify", study, "--mesh-size", "-1")
    assert code == 2 and len(error_lines(err)) == 1 and "mesh-size" in err


def test_verify_3d_and_law_override_reach_the_json_and_the_text(capsys, tmp_path):
    study = _write(tmp_path, RADIAL, "radial.toml")
    out_json = tmp_path / "v3.json"
    code, out, err = run(capsys, "verify", study, "--angles", "5deg", "--mesh-size", "1.0", "--no-refine", "--3d",
                         "--layers", "1", "--law", "neo-hookean", "--tolerance", "30", "--json", str(out_json))
    assert code == 0, err
    assert "3D continuum (P2 tetrahedra, neo-Hookean" in out and "note: 3D: the outline extruded" in out
    data = json.loads(out_json.read_text())
    assert data["model"] == "3D" and data["law"] == "neo-hookean"
    assert 0.9 < data["angles"][0]["min_J"] <= 1.0 and data["angles"][0]["failure"] is None
    code, _, err = run(capsys, "verify", study, "--law", "mooney")
    assert code == 2 and "--law" in err


def test_binary_study_file_step_too_small_and_missing_output_folder_are_one_line_errors(capsys, tmp_path):
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00bad")
    for args, message in ((["curve", str(binary)], "not a text (UTF-8) study file"),
                          (["curve", ABS, "--step", "1e-9deg"], "at most 5000"),
                          (["optimize", str(STUDIES / "optimize_thickness_tpu.toml"), "--out",
                            str(tmp_path / "no" / "x.toml")], "no such folder")):
        code, _, err = run(capsys, *args)
        assert code == 2 and len(error_lines(err)) == 1 and message in err, (args, err)
