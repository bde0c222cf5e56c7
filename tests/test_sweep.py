"""Sweeps: the [sweep] table, its points, one point's row, the store, resume rules and reports.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import json
import math
import sqlite3

import numpy as np
import pytest

from ctedesign.cli import main
from ctedesign.errors import StudyError
from ctedesign.study.cte import load_study
from ctedesign.sweep.points import RESULT_NAMES, evaluate_point, iter_points
from ctedesign.sweep.results import load_results, pareto_front
from ctedesign.sweep.runners import run_sweep
from ctedesign.sweep.store import DATABASE_NAME

from .conftest import STUDIES
from .sweep_studies import COARSE_TPU, GRID_12, load, stored_rows, write_study


def run(capsys, *args):
    with pytest.raises(SystemExit) as done:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return done.value.code, out, err


def error_lines(err):
    return [line for line in err.splitlines() if not line.startswith("warning: ")]


# --- definitions ------------------------------------------------------------------------------------

def test_grid_is_the_cartesian_product_in_order_with_exact_range_values(tmp_path):
    study = load(tmp_path, GRID_12)
    points = list(iter_points(study.sweep))
    assert study.sweep.point_count == len(points) == 12
    assert [i for i, _ in points] == list(range(12))
    assert points[0][1] == {"cte.thickness_mm": 3.0, "cte.control_points[2][0]": 20.0}
    assert points[1][1] == {"cte.thickness_mm": 3.0, "cte.control_points[2][0]": 22.0}  # last axis fastest
    assert points[11][1] == {"cte.thickness_mm": 5.0, "cte.control_points[2][0]": 24.0}
    candidate = study.with_values(points[7][1])
    assert candidate.cte.thickness_mm == 4.35 and candidate.cte.control_points[2] == (22.0, 1.70)


@pytest.mark.parametrize("method, samples", [("latin_hypercube", 16), ("sobol", 16)])
def test_sampling_is_seeded_inside_the_bounds_and_crossed_with_listed_values(tmp_path, method, samples):
    table = f"""
[sweep]
method = "{method}"
samples = {samples}
seed = 7
[sweep.parameters]
"material.name" = ["TPU", "PLA"]
"cte.thickness_mm" = {{ bounds = [3.5, 5.5] }}
"cte.control_points[2][1]" = {{ bounds = [1.6, 1.8] }}
"""
    study = load(tmp_path, table)
    points = list(iter_points(study.sweep))
    assert len(points) == study.sweep.point_count == 2 * samples
    assert [v["material.name"] for _, v in points] == ["TPU"] * samples + ["PLA"] * samples
    thickness = np.array([v["cte.thickness_mm"] for _, v in points])
    phi = np.array([v["cte.control_points[2][1]"] for _, v in points])
    assert np.all((3.5 <= thickness) & (thickness <= 5.5)) and np.all((1.6 <= phi) & (phi <= 1.8))
    # the same samples in both materials, and one sample in each of 16 equal strata per axis
    assert np.array_equal(thickness[:samples], thickness[samples:])
    strata = np.floor((thickness[:samples] - 3.5) / 2.0 * samples).astype(int)
    assert sorted(strata) == list(range(samples))
    assert list(iter_points(load(tmp_path, table, name="again.toml").sweep)) == points  # seeded
    other = list(iter_points(load(tmp_path, table.replace("seed = 7", "seed = 8"), name="other.toml").sweep))
    assert other != points


BAD_SWEEPS = {
    "unknown path": ('"cte.thicknes_mm" = [3.0, 4.0]', "unknown design path 'cte.thicknes_mm'"),
    "index out of range": ('"cte.control_points[9][0]" = [20.0]', "index out of range"),
    "empty range": ('"cte.thickness_mm" = { range = [5.0, 3.0], count = 4 }', "empty range [5.0, 3.0]"),
    "range without count": ('"cte.thickness_mm" = { range = [3.0, 5.0] }', "count must be a whole number >= 2"),
    "empty list": ('"cte.thickness_mm" = []', "empty list of values"),
    "bounds in a grid": ('"cte.thickness_mm" = { bounds = [3.0, 5.0] }', "bounds are for sampling"),
    "unknown parameter key": ('"cte.thickness_mm" = { valuez = [3.0] }', "unknown key sweep.parameters.cte.thickness_mm.valuez"),
    "string for a number": ('"cte.thickness_mm" = ["thick"]', "must list numbers"),
    "unknown material": ('"material.name" = ["TPU", "wood"]', "unknown material 'wood'"),
    "ranged beams": ('"cte.beams" = { range = [3, 5], count = 3 }', "cannot be ranged or sampled"),
    "repeated values": ('"cte.thickness_mm" = [4.0, 4.0]', "repeated values"),
}
BAD_METHODS = {
    "sampling without bounds": ('method = "latin_hypercube"\nsamples = 8', '"cte.thickness_mm" = [3.0, 4.0]',
                                "no parameter has bounds"),
    "sampling without samples": ('method = "sobol"', '"cte.thickness_mm" = { bounds = [3.0, 5.0] }',
                                 "sweep.samples must be a whole number >= 1"),
    "sobol not a power of 2": ('method = "sobol"\nsamples = 12', '"cte.thickness_mm" = { bounds = [3.0, 5.0] }',
                               "power of 2 for sobol"),
    "unknown method": ('method = "random"', '"cte.thickness_mm" = [3.0]', "sweep.method must be one of"),
    "unknown sweep key": ('methd = "grid"', '"cte.thickness_mm" = [3.0]', "unknown key sweep.methd"),
}


@pytest.mark.parametrize("case", list(BAD_SWEEPS) + list(BAD_METHODS))
def test_bad_sweep_definitions_are_one_line_errors_exit_2(capsys, tmp_path, case):
    if case in BAD_SWEEPS:
        head, parameter, message = "", *BAD_SWEEPS[case]
    else:
        head, parameter, message = BAD_METHODS[case]
    study = write_study(tmp_path, f"\n[sweep]\n{head}\n[sweep.parameters]\n{parameter}\n")
    code, out, err = run(capsys, "sweep", study, "--out", tmp_path / "out")
    assert code == 2, err
    assert len(error_lines(err)) == 1 and err.startswith("error: ") and message in err, err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_a_study_without_sweep_is_a_one_line_error(capsys, tmp_path):
    code, _, err = run(capsys, "sweep", STUDIES / "elbow_abs.toml", "--out", tmp_path / "out")
    assert code == 2 and len(error_lines(err)) == 1 and "no [sweep] table" in err


def test_a_folder_holding_something_else_is_a_one_line_error(capsys, tmp_path):
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / DATABASE_NAME).write_text("garbage")
    code, _, err = run(capsys, "sweep-report", junk)
    assert code == 2 and len(error_lines(err)) == 1 and "not a usable ctedesign sweep store" in err
    study = write_study(tmp_path, GRID_12, name="grid12.toml")
    code, _, err = run(capsys, "sweep", study, "--out", junk, "--jobs", "1")
    assert code == 2 and len(error_lines(err)) == 1 and "not a usable ctedesign sweep store" in err
    locked = tmp_path / "locked"
    (locked / "sweep.lock").mkdir(parents=True)
    code, _, err = run(capsys, "sweep", study, "--out", locked, "--jobs", "1")
    assert code == 2 and len(error_lines(err)) == 1 and "cannot create the sweep lock" in err


# --- one point ------------------------------------------------------------------------------------------

def test_a_point_row_has_every_column_and_matches_the_single_commands(tmp_path):
    from ctedesign.mechanics.fitting import fit_curve
    from ctedesign.elbow.validation import validate_study

    study = load_study(STUDIES / "elbow_tpu.toml").replace_analysis(step_rad=math.radians(5.0), elements=10)
    row = evaluate_point(study, 3, {"cte.thickness_mm": 4.35})
    assert set(row) == {"point_id", "cte.thickness_mm", *RESULT_NAMES}
    assert row["status"] == "ok" and row["error"] is None and row["point_id"] == 3
    curve = study.torque_curve()
    fit = fit_curve(curve)
    checks = validate_study(study, curve=curve)
    stiffness = curve.stiffness_Nmm_per_rad
    assert row["torque_clockwise_end_Nmm"] == curve.torque_Nmm[0] < 0 < row["torque_counterclockwise_end_Nmm"]
    assert row["stiffness_clockwise_end_Nmm_per_rad"] == stiffness[0]
    assert row["stiffness_max_Nmm_per_rad"] == stiffness.max() and row["stiffness_min_Nmm_per_rad"] == stiffness.min()
    assert row["a1_Nmm_per_rad"] == fit.a1_Nmm_per_rad and row["a2_Nmm_per_rad2"] == fit.a2_Nmm_per_rad2
    assert row["peak_stress_MPa"] == curve.peak_stress_MPa()
    assert row["stress_margin_MPa"] == pytest.approx(8.0 - curve.peak_stress_MPa(), abs=1e-12)
    # the Table 2 spring meets the joint requirements but lies outside the validity domain and does
    # not print: the row says so, as validate does
    assert row["passed"] == int(checks.passed) == 0
    assert row["failed_checks"] == "; ".join(c.name for c in checks.checks if not c.passed)
    assert row["failed_checks"] == "beam model validity: tightest bend R/(H/2); printable: narrowest gap / print.min_gap_mm"
    assert row["in_validity_domain"] == 0 and row["validity"].startswith("tightest bend R/(H/2) 0.242")
    assert row["printable"] == 0 and row["printability"].startswith("gap of 0.08 mm in a notch")
    assert (row["joint_stiffness_low_Nmm_per_rad"], row["joint_stiffness_high_Nmm_per_rad"]) == \
        checks.reachable_stiffness_Nmm_per_rad
    assert row["elapsed_s"] > 0


def test_invalid_and_failed_points_are_rows_with_their_reason():
    study = load_study(STUDIES / "elbow_abs.toml")
    invalid = evaluate_point(study, 0, {"cte.control_points[2][0]": 45.0})
    assert invalid["status"] == "invalid" and "control_points" in invalid["error"]
    assert invalid["peak_stress_MPa"] is None and invalid["passed"] is None
    far = study.replace_analysis(max_angle_rad=math.radians(720), min_angle_rad=-math.radians(720),
                                 step_rad=math.radians(45), elements=10)
    failed = evaluate_point(far, 1, {"cte.thickness_mm": 1.014})
    assert failed["status"] == "failed" and "no static equilibrium" in failed["error"]


def test_pareto_front_keeps_only_undominated_points():
    span = np.array([1.0, 2.0, 1.5, 3.0, np.nan, 2.5])
    stress = np.array([1.0, 2.0, 2.5, 3.0, 0.1, 2.0])
    assert list(pareto_front(span, stress)) == [0, 5, 3]  # 1 and 2 are dominated by 5, 4 is NaN


# --- the store and resume ---------------------------------------------------------------------------------

def test_sweep_stores_every_point_once_and_reports(capsys, tmp_path):
    study = write_study(tmp_path, GRID_12)
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "sweep", study, "--out", out, "--jobs", "1")
    assert code == 0, err
    assert "12 points (12 computed now" in stdout and "invalid 3" in stdout and error_lines(err) == []
    rows = stored_rows(out)
    assert [r["point_id"] for r in rows] == list(range(12))
    assert [r["point_id"] for r in rows if r["status"] == "invalid"] == [5, 8, 11]
    assert "overlaps itself" in rows[5]["error"] and rows[5]["peak_stress_MPa"] is None
    with sqlite3.connect(out / DATABASE_NAME) as connection:
        assert connection.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        meta = dict(connection.execute("SELECT key, value FROM meta").fetchall())
    assert json.loads(meta["point_count"]) == 12 and len(json.loads(meta["definition_sha256"])) == 64

    csv_path, parquet_path, plot_path = tmp_path / "r.csv", tmp_path / "r.parquet", tmp_path / "r.png"
    code, stdout, err = run(capsys, "sweep-report", out, "--csv", csv_path, "--parquet", parquet_path,
                            "--plot", plot_path, "--sort", "peak_stress_MPa", "--ascending", "--top", "3")
    assert code == 0, err
    assert "12 of 12 points stored" in stdout and "ok 9, invalid 3, failed 0" in stdout
    assert "best 3 by peak_stress_MPa (smallest first" in stdout
    table = stdout.split("passing designs first):\n")[1].splitlines()[1:]
    ok = [r for r in rows if r["status"] == "ok"]
    expected = sorted(ok, key=lambda r: (-r["passed"], r["peak_stress_MPa"]))[:3]
    assert [int(line.split()[0]) for line in table] == [r["point_id"] for r in expected]
    lines = csv_path.read_text().splitlines()
    assert lines[0].split(",")[:3] == ["point_id", "cte.thickness_mm", "cte.control_points[2][0]"]
    assert len(lines) == 13 and "stress_margin_MPa" in lines[0]
    import pyarrow.parquet as pq

    parquet = pq.read_table(parquet_path).to_pylist()
    assert [{k: v for k, v in r.items() if k != "elapsed_s"} for r in parquet] == rows
    assert plot_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*part"))
    code, _, err = run(capsys, "sweep-report", out, "--sort", "stifness")
    assert code == 2 and len(error_lines(err)) == 1 and "unknown column 'stifness'" in err


def test_rerun_resumes_and_a_changed_study_is_refused(capsys, tmp_path):
    study = write_study(tmp_path, GRID_12)
    out = tmp_path / "out"
    code, _, err = run(capsys, "sweep", study, "--out", out, "--resume")
    assert code == 2 and len(error_lines(err)) == 1 and "no sweep to resume" in err and not out.exists()
    assert run(capsys, "sweep", study, "--out", out, "--jobs", "1")[0] == 0
    before = stored_rows(out, keep_timing=True)
    study.write_text(study.read_text().replace("[sweep]", "# a comment does not change the study\n[sweep]"))
    code, stdout, err = run(capsys, "sweep", study, "--out", out, "--resume")
    assert code == 0 and "(0 computed now" in stdout and "12 already stored" in stdout
    assert stored_rows(out, keep_timing=True) == before
    study.write_text(study.read_text().replace("4.35, 5.0]", "4.35, 5.5]"))
    code, _, err = run(capsys, "sweep", study, "--out", out)
    assert code == 2 and len(error_lines(err)) == 1
    assert "holds a sweep of a different study (sweep.parameters.cte.thickness_mm changed since)" in err
    assert "refusing to mix results" in err
    changed_material = write_study(tmp_path, GRID_12, base=COARSE_TPU.replace('name = "TPU"', 'name = "PLA"'))
    code, _, err = run(capsys, "sweep", changed_material, "--out", out)
    assert code == 2 and "(material.name changed since)" in err
    assert stored_rows(out, keep_timing=True) == before


def test_library_reports_progress_and_refuses_an_overridden_study(tmp_path):
    study = load(tmp_path, GRID_12)
    calls = []
    result = run_sweep(study, tmp_path / "out", jobs=1, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(i, 12) for i in range(13)]
    assert result.complete and result.computed == 12 and result.counts["invalid"] == 3
    with pytest.raises(StudyError, match="differs from its file"):
        run_sweep(study.replace_analysis(elements=12), tmp_path / "other", jobs=1)
    assert len(load_results(tmp_path / "out").rows) == 12


def test_points_write_nothing_into_the_working_directory(tmp_path, monkeypatch):
    study = load(tmp_path / "..", GRID_12, name="cwd.toml")
    monkeypatch.chdir(tmp_path)
    assert evaluate_point(study, 0, {"cte.thickness_mm": 4.0, "cte.control_points[2][0]": 21.0})["status"] == "ok"
    assert list(tmp_path.iterdir()) == []  # Exudyn's solution/coordinatesSolution.txt used to appear here


def test_a_material_name_is_applied_before_fields_of_that_material():
    study = load_study(STUDIES / "elbow_tpu.toml")
    changed = study.with_values({"material.E_MPa": 90.0, "material.name": "PLA"})
    assert changed.material.name == "PLA" and changed.material.E_MPa == 90.0
    assert changed.material.stress_limit_MPa == 25.0


def test_sweep_report_marks_a_pass_whose_range_stress_is_above_the_allowed():
    """With [requirements], 'passed' is validate's verdict, which checks the stress at the joint's
    needed settings; the table's peak and margin are over the whole swept range. A passing row with
    a negative range margin (9.53 against 8 MPa) says 'yes*' and the note under the table says why."""
    from types import SimpleNamespace

    from ctedesign.report.sweep import PAST_NEEDED_NOTE, sweep_text

    def row(point, passed, peak, joint_margin):
        values = dict.fromkeys(("stiffness_min_Nmm_per_rad", "stiffness_max_Nmm_per_rad", "a1_Nmm_per_rad",
                                "a2_Nmm_per_rad2", "stiffness_span_Nmm_per_rad"), 1000.0)
        return {**values, "point_id": point, "status": "ok", "error": None, "passed": passed, "cte.thickness_mm": 4.0,
                "peak_stress_MPa": peak, "stress_margin_MPa": 8.0 - peak, "joint_stress_margin_MPa": joint_margin}

    rows = [row(0, 1, 9.53, 0.4), row(1, 1, 7.0, 1.0), row(2, 0, 9.0, -1.0)]
    study = SimpleNamespace(name="s", requirements=object(), sweep=SimpleNamespace(method="grid"))
    results = SimpleNamespace(rows=rows, point_count=3, parameters=["cte.thickness_mm"], study=study)
    text = sweep_text(results, rows, "stiffness_span_Nmm_per_rad", False)
    passed = {line.split()[0]: line.split()[-1] for line in text.split("passing designs first):\n")[1].splitlines()[1:4]}
    assert passed == {"0": "yes*", "1": "yes", "2": "no"}
    assert text.splitlines()[-1] == PAST_NEEDED_NOTE
    assert PAST_NEEDED_NOTE not in sweep_text(results, rows[1:], "stiffness_span_Nmm_per_rad", False)
