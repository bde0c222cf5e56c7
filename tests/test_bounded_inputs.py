"""Bounded inputs and the crashes of the second fault campaign (issue 25): every input stream is a
regular file of bounded size, every grid and sample count is bounded before it is allocated (in total
over the options), every command-line number obeys the magnitude rule, and tampered sweep stores are
read through the bounded study reader and refused with one line."""

import json
import math
import os
import shutil
import sqlite3

import pytest

from ctedesign.cli import main

from .conftest import STUDIES

ABS = STUDIES / "elbow_abs.toml"
TPU = STUDIES / "elbow_tpu.toml"
WRIST = STUDIES / "wrist.toml"
SWEEP_TEXT = (STUDIES / "sweep_tpu.toml").read_text()


def run(capsys, *args):
    with pytest.raises(SystemExit) as done:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return done.value.code or 0, out, err


def refused(capsys, *args, match: str, code: int = 2) -> str:
    got, _, err = run(capsys, *args)
    lines = [line for line in err.splitlines() if not line.startswith("warning: ")]
    assert "Traceback" not in err and len(lines) == 1 and lines[0].startswith("error: "), err
    assert got == code, err
    assert match in lines[0], lines[0]
    return lines[0]


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# ---------------------------------------------------------------------------- input streams
def test_a_rig_csv_from_dev_zero_or_a_fifo_is_refused_before_it_is_read(capsys, tmp_path):
    refused(capsys, "calibrate", TPU, "--measured", "/dev/zero", "--out", tmp_path / "o.toml",
            match="/dev/zero: not a regular file (rig data is a CSV text file)")
    fifo = tmp_path / "rig.csv"
    os.mkfifo(fifo)
    refused(capsys, "calibrate", TPU, "--measured", fifo, "--out", tmp_path / "o.toml", match="not a regular file")
    refused(capsys, "validate", TPU, "--measured", fifo, match="not a regular file")


def test_a_rig_csv_larger_than_the_bound_is_refused(capsys, tmp_path, monkeypatch):
    from ctedesign.spring import measurement

    monkeypatch.setattr(measurement, "MAX_MEASUREMENT_BYTES", 1000)
    rig = write(tmp_path, "angle_deg,torque_Nmm\n" + "1.0,2.0\n" * 200, "rig.csv")
    refused(capsys, "calibrate", TPU, "--measured", rig, "--out", tmp_path / "o.toml",
            match="larger than a measurement may be (1000 bytes)")


def test_rig_torques_of_1e300_are_refused_by_the_magnitude_rule(capsys, tmp_path):
    rig = write(tmp_path, "angle_deg,torque_Nmm\n-10,-1e300\n0,0\n10,1e300\n", "rig.csv")
    refused(capsys, "calibrate", TPU, "--measured", rig, "--out", tmp_path / "o.toml",
            match="line 2, column torque_Nmm: '-1e300' lies outside the magnitudes")
    assert not (tmp_path / "o.toml").exists()


def test_a_calibration_without_a_finite_result_is_a_solver_error_and_writes_nothing(tmp_path, tpu_study,
                                                                                    monkeypatch):
    from ctedesign.errors import SolverError
    from ctedesign.spring import calibration
    from ctedesign.spring.measurement import parse_measurement

    measurement = parse_measurement("angle_deg,torque_Nmm\n-10,-900\n-5,-400\n0,0\n5,400\n10,900\n")
    real = calibration.least_squares

    def diverged(*args, **kwargs):
        solution = real(*args, **kwargs)
        solution.fun = solution.fun * math.inf
        return solution

    monkeypatch.setattr(calibration, "least_squares", diverged)
    with pytest.raises(SolverError, match="gave no finite result"):
        calibration.calibrate(tpu_study, measurement)


def test_a_utf8_byte_order_mark_in_a_study_is_skipped(capsys, tmp_path):
    study = tmp_path / "bom.toml"
    study.write_bytes(b"\xef\xbb\xbf" + ABS.read_bytes())
    code, out, err = run(capsys, "curve", study, "--step", "5deg", "--json", "-")
    assert code == 0, err
    assert json.loads(out)["angle_deg"][-1] == pytest.approx(15.0)


# --------------------------------------------------------------------- counts before allocation
@pytest.mark.parametrize("count, match", [
    ("100000000", "count is 100000000, more than a sweep may have (1000000 points)"),
    ("1001", "1002001 grid combinations is more points than a sweep may have (1000000)"),
])
def test_a_sweep_grid_count_is_bounded_before_the_grid_is_made(capsys, tmp_path, count, match):
    text = SWEEP_TEXT.replace("count = 7 }", f"count = {count} }}")
    assert text.count(f"count = {count} }}") == 2
    refused(capsys, "curve", write(tmp_path, text), match=match)


def test_latin_hypercube_samples_are_bounded_and_leave_no_lock(capsys, tmp_path):
    text = SWEEP_TEXT.replace('method = "grid"', 'method = "latin_hypercube"\nsamples = 1000000000000')
    head, _, tail = text.partition("[sweep.parameters]")
    text = head + '[sweep.parameters]\n"cte.thickness_mm" = { bounds = [3.5, 4.8] }\n'
    refused(capsys, "sweep", write(tmp_path, text), "--out", tmp_path / "s",
            match="sweep.samples is 1000000000000, more than a sweep may have")
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("args, match", [
    (("--step", "1e-9deg"), "postures per preload; at most 40000"),
    (tuple(a for i in range(100) for a in ("--preload", f"{0.005 * i}rad")) + ("--step", "1.5deg"),
     "100 preloads of 14641 postures each are 1464100 postures; at most 160000 in one run"),
])
def test_workspace_postures_are_bounded_in_total_before_the_grid_is_made(capsys, args, match):
    refused(capsys, "wrist", "workspace", WRIST, *args, match=match)


def test_the_workspace_bound_is_checked_before_the_axis_is_allocated(wrist_study, monkeypatch):
    from ctedesign.errors import DesignError
    from ctedesign.wrist import workspace

    monkeypatch.setattr(workspace, "grid_axis", lambda *a: pytest.fail("the axis was allocated"))
    with pytest.raises(DesignError, match="at most 40000"):
        workspace.workspace_map(wrist_study, (0.0,), math.radians(1e-9))


def test_a_hysteresis_amplitude_of_15e6_deg_is_refused_at_once(capsys, tmp_path):
    text = TPU.read_text().replace("amplitude_deg = 15.0", "amplitude_deg = 15000000")
    refused(capsys, "hysteresis", write(tmp_path, text), match="hysteresis.amplitude is 1.5e+07 deg, more than half a turn")


def test_a_curve_step_of_a_thousandth_degree_is_refused(capsys):
    refused(capsys, "curve", ABS, "--step", "0.001deg", match="at most 5000")


@pytest.mark.parametrize("value, match", [("1e300,1e308", "lies outside the magnitudes ctedesign accepts"),
                                          ("1e-300,1", "lies outside the magnitudes ctedesign accepts")])
def test_a_joint_range_obeys_the_magnitude_rule(capsys, value, match):
    refused(capsys, "calibrate", TPU, "--joint-range", value, match=f"--joint-range {match}")


def test_the_preload_of_fk_is_named_by_its_own_option(capsys):
    refused(capsys, "wrist", "fk", WRIST, "--q1", "157.5deg", "157.5deg", "--calibrated-at", "1e300",
            match="--calibrated-at lies outside the magnitudes")


# ------------------------------------------------------------------------------------ crashes
STRAIGHT = "control_points = [[10.0, 1.27], [41.0, 1.73]]"


def _straight_study(tmp_path):
    text = TPU.read_text()
    start = text.index("control_points = [")
    end = text.index("]\n\n", start) + 1
    return write(tmp_path, text[:start] + STRAIGHT + text[end:], "straight.toml")


def test_a_straight_two_point_centre_line_exports_and_validates(capsys, tmp_path):
    study = _straight_study(tmp_path)
    code, out, err = run(capsys, "export", study, "--stl", tmp_path / "s.stl", "--force")
    assert code == 0 and "Traceback" not in err, err
    assert (tmp_path / "s.stl").stat().st_size > 1000
    code, _, err = run(capsys, "validate", study, "--step", "5deg")
    assert code in (0, 1) and "Traceback" not in err, err


def test_the_chords_of_a_straight_centre_line_are_its_two_ends(tmp_path):
    from ctedesign.study.cte import load_study

    line = load_study(_straight_study(tmp_path)).cte.centerline
    u = line.chordal_parameters(0.01)
    assert u[0] == 0.0 and u[-1] == pytest.approx(line.parameter_length)
    points = line.point(u)
    assert len(points) == 2 and math.dist(*points) == pytest.approx(line.length_mm)


def test_a_root_fillet_beyond_the_ring_wall_is_refused_not_clamped(capsys, tmp_path):
    refused(capsys, "export", TPU, "--stl", tmp_path / "a.stl", "--root-fillet", "100",
            match="export.root_fillet_mm = 100 mm is larger than the ring walls allow: at most 1.75 mm")
    assert not (tmp_path / "a.stl").exists()


# ------------------------------------------------------------------------- tampered sweep stores
@pytest.fixture(scope="module")
def small_store(tmp_path_factory):
    """A finished 3-point sweep store of the TPU sweep study, made once."""
    folder = tmp_path_factory.mktemp("store")
    head, _, tail = SWEEP_TEXT.partition("[sweep.parameters]")
    text = head + '[sweep.parameters]\n"cte.thickness_mm" = [3.6, 4.0, 4.4]\n'
    study = folder / "sweep.toml"
    study.write_text(text.replace("elements = 40", "elements = 12"))
    with pytest.raises(SystemExit) as done:
        main(["sweep", str(study), "--out", str(folder / "s"), "--jobs", "1", "-q"])
    assert done.value.code in (0, None)
    return folder / "s"


def _tamper(small_store, tmp_path, sql: str, *parameters):
    folder = tmp_path / "tampered"
    shutil.copytree(small_store, folder)
    with sqlite3.connect(folder / "sweep.sqlite") as connection:
        connection.execute(sql, parameters)
    return folder


DEEP_TOML = "a = " + "[" * 5000 + "]" * 5000


@pytest.mark.parametrize("sql, parameters, match", [
    ("UPDATE meta SET value = ? WHERE key = 'study_text'", (json.dumps("[cte\nthickness"),), "malformed TOML"),
    ("UPDATE meta SET value = ? WHERE key = 'study_text'", (json.dumps(DEEP_TOML),), "nested deeper"),
    ("UPDATE meta SET value = ? WHERE key = 'study_text'", (json.dumps("x = 1\n" * 200000),), "larger than a study"),
    ("UPDATE meta SET value = ? WHERE key = 'study_text'", ("12",), "meta study_text is not a str"),
    ("UPDATE meta SET value = ? WHERE key = 'parameters'", ('"cte.thickness_mm"',), "meta parameters is not a list"),
    ("UPDATE meta SET value = ? WHERE key = 'point_count'", ("1e300",), "meta point_count is not a int"),
    ("UPDATE meta SET value = ? WHERE key = 'point_count'", ("-3",), "point_count -3 is not 1 .. 1000000"),
    ("UPDATE meta SET value = ? WHERE key = 'definition'", ("[" * 100000 + "]" * 100000,), "not a ctedesign sweep store"),
    ("DELETE FROM meta WHERE key = ?", ("points_sha256",), "no points_sha256 in its meta table"),
    ("UPDATE points SET status = ?", ("weird",), "status 'weird' is not one of ok, invalid, failed"),
    ("UPDATE points SET peak_stress_MPa = ?", ("high",), "peak_stress_MPa holds str data, not REAL"),
    ("UPDATE points SET point_id = point_id + ?", (1000,), "is not 0 .. 2"),
    ("DROP TABLE points", (), "the points table has no column 'point_id'"),
    ("DROP TABLE meta", (), "not a ctedesign sweep store (it has no meta table)"),
    ("ALTER TABLE points DROP COLUMN status", (), "the points table has no column 'status'"),
])
def test_a_tampered_sweep_store_is_one_line_in_sweep_report_and_resume(capsys, tmp_path, small_store, sql,
                                                                      parameters, match):
    folder = _tamper(small_store, tmp_path, sql, *parameters)
    refused(capsys, "sweep-report", folder, match=match)
    study = small_store.parent / "sweep.toml"
    code, _, err = run(capsys, "sweep", study, "--out", folder, "--resume", "--jobs", "1", "-q")
    # resume reads the study from STUDY and checks the store's meta, columns and point ids, not the
    # stored study text nor the results: those tamperings do not stop it
    assert "Traceback" not in err and len(err.strip().splitlines()) == (1 if code else 0), err
    assert code in (0, 1, 2)


def test_a_sweep_store_that_is_a_fifo_is_refused(capsys, tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    os.mkfifo(folder / "sweep.sqlite")
    refused(capsys, "sweep-report", folder, match="no sweep results")
    refused(capsys, "sweep", write(tmp_path, SWEEP_TEXT), "--out", folder, match="not a regular file")
