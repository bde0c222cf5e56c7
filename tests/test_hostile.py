"""Hostile input and faults (issue 12): each finding of the fuzz campaign as a regression test.

Every command must end in exit 0, 1 or 2 with no traceback; bad input is one `error:` line naming the
field (and its bound); exit 0 never carries a wrong verdict.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import dataclasses
import json
import math
import os

import pytest

from ctedesign.cli import main

from .conftest import STUDIES

ABS = str(STUDIES / "elbow_abs.toml")
TPU = str(STUDIES / "elbow_tpu.toml")
WRIST = str(STUDIES / "wrist.toml")
ABS_TEXT = (STUDIES / "elbow_abs.toml").read_text()
WRIST_TEXT = (STUDIES / "wrist.toml").read_text()
TPU_TEXT = (STUDIES / "elbow_tpu.toml").read_text()
SHAPE_TEXT = (STUDIES / "optimize_shape_tpu.toml").read_text()


def run(capsys, *args):
    with pytest.raises(SystemExit) as done:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return done.value.code or 0, out, err


def error_line(err: str) -> str:
    """The single error line of stderr (warnings aside); fails on a traceback or several lines."""
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if not line.startswith("warning: ")]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def refused(capsys, *args, match: str, code: int = 2) -> str:
    got, _, err = run(capsys, *args)
    line = error_line(err)
    assert got == code, err
    assert match in line, line
    return line


# ------------------------------------------------------------------------ false passes (exit 0)
def test_a_step_beyond_the_range_still_gives_both_range_ends(capsys):
    code, out, _ = run(capsys, "curve", ABS, "--step", "3e8rad", "--json", "-")
    assert code == 0
    angles = json.loads(out)["angle_deg"]
    assert angles == pytest.approx([-15.0, 0.0, 15.0])


def test_a_huge_step_in_the_study_still_gives_both_range_ends(capsys, tmp_path):
    code, out, _ = run(capsys, "curve", write(tmp_path, ABS_TEXT.replace("step_deg = 1.0", "step_deg = 1e12")),
                       "--json", "-")
    assert code == 0
    document = json.loads(out)
    assert document["angle_deg"] == pytest.approx([-15.0, 0.0, 15.0])
    assert document["summary"]["peak_stress_MPa"] > 30.0  # the loaded ends, not only the 0 row


def test_a_fit_range_beyond_the_simulated_curve_is_refused(capsys):
    line = refused(capsys, "fit", TPU, "--range=-100deg,100deg", match="beyond the simulated deflections")
    assert "-15 .. 15 deg" in line


def test_a_fit_floor_of_inf_1e300_or_1e11_is_refused(capsys):
    refused(capsys, "fit", ABS, "--floor", "inf", match="'--floor': must be a finite number, got inf")
    refused(capsys, "fit", ABS, "--floor", "1e300", match="'--floor': lies outside the magnitudes")
    refused(capsys, "fit", ABS, "--floor", "1e11", match="times the mean secant stiffness")


def test_the_fit_refuses_an_infinite_floor_itself():
    import numpy as np

    from ctedesign.errors import DesignError
    from ctedesign.mechanics.fitting import fit_quadratic

    e = np.linspace(-0.2, 0.2, 9)
    with pytest.raises(DesignError, match="stiffness floor must be positive and finite, got inf"):
        fit_quadratic(e, 100 * e, stiffness_floor_Nmm_per_rad=math.inf)


def test_a_tiny_safety_factor_cannot_make_the_stress_row_pass(capsys, tmp_path):
    text = TPU_TEXT.replace("stress_safety_factor = 1.0", "stress_safety_factor = 5e-324")
    refused(capsys, "validate", write(tmp_path, text), match="stress_safety_factor")
    text = TPU_TEXT.replace("stress_safety_factor = 1.0", "stress_safety_factor = 0.01")
    refused(capsys, "validate", write(tmp_path, text), match="stress_safety_factor must lie in 1 .. 100")


@pytest.mark.parametrize("target", ["100.0", "-5.0"])
def test_optimize_with_an_unreachable_target_says_target_missed_and_exits_1(capsys, tmp_path, target):
    # a stress limit with room: the target alone is what no design meets
    text = SHAPE_TEXT.replace("target_a1_Nmm_per_rad = 5500.0", f"target_a2_over_a1_per_rad = {target}").replace(
        "max_iterations = 40", "max_iterations = 3").replace('name = "TPU"\n', 'name = "TPU"\nstress_limit_MPa = 12.0\n', 1)
    head, _, tail = text.partition("[optimize.variables]")  # two variables keep this cheap
    text = (head + '[optimize.variables]\n"cte.control_points[2][0]" = [15.0, 24.0]\n"cte.control_points[2][1]" = [1.4, 1.9]\n\n'
            + tail[tail.index("# The elbow device"):])
    out_path = tmp_path / "best.toml"
    code, out, err = run(capsys, "optimize", write(tmp_path, text), "--out", out_path, "--report", tmp_path / "r.json",
                         "--quiet")
    assert code == 1
    assert "target missed" in error_line(err)
    assert "TARGET MISSED" in out and "result: FEASIBLE\n" not in out
    assert json.loads((tmp_path / "r.json").read_text())["target_met"] is False
    assert out_path.exists()


# ------------------------------------------------------------------------ tracebacks -> one line
@pytest.mark.parametrize("value, match", [
    ("1" + "0" * 400, "cte.width_mm is an integer of 401 digits, beyond the 64-bit range"),
    ("1" + "0" * 5000, "an integer with thousands of digits"),
    ("[" * 3000 + "]" * 3000, "nested deeper than 8 levels"),
    ("[[[[[[[[[1.0]]]]]]]]]", "cte.width_mm[0][0][0][0][0][0] nests tables or arrays deeper than 8 levels"),
    ("1e308", "cte.width_mm lies outside the magnitudes ctedesign accepts (0 or 1e-12 .. 1e+12), got 1e+308"),
    ("5e-324", "cte.width_mm lies outside the magnitudes ctedesign accepts (0 or 1e-12 .. 1e+12), got 4.94e-324"),
    ("inf", "cte.width_mm must be a finite number, got inf"),
    ("nan", "cte.width_mm must be a finite number, got nan"),
])
def test_hostile_numbers_in_any_study_key_are_one_line_errors(capsys, tmp_path, value, match):
    study = write(tmp_path, ABS_TEXT.replace("width_mm = 10.0", f"width_mm = {value}"))
    refused(capsys, "curve", study, match=match)


@pytest.mark.parametrize("command", [("wrist", "transmission"), ("wrist", "stiffness"), ("control", "wrist")])
def test_hostile_numbers_in_wrist_studies_are_one_line_errors(capsys, tmp_path, command):
    for value, match in (("1" + "0" * 400, "beyond the 64-bit range"), ("5e-324", "outside the magnitudes")):
        study = write(tmp_path, WRIST_TEXT.replace("spring_rate_N_per_mm = 56.89", f"spring_rate_N_per_mm = {value}"))
        refused(capsys, *command, study, match="transmission.spring_rate_N_per_mm")
        refused(capsys, *command, study, match=match)


def test_a_seed_may_be_any_64_bit_integer_but_not_beyond(tmp_path):
    from ctedesign.errors import StudyError
    from ctedesign.study.reading import parse_toml

    assert parse_toml("seed = 9223372036854775807\n")["seed"] == 2**63 - 1
    with pytest.raises(StudyError, match="seed is an integer of 20 digits"):
        parse_toml("seed = 18446744073709551616\n")


@pytest.mark.parametrize("objective", ["[]", "{ a = 1 }", "3"])
def test_a_non_string_objective_is_a_one_line_error(capsys, tmp_path, objective):
    study = write(tmp_path, SHAPE_TEXT.replace('objective = "target_coefficients"', f"objective = {objective}"))
    refused(capsys, "optimize", study, "--out", tmp_path / "o.toml", match="optimize.objective: unknown")
    wrist = (STUDIES / "optimize_wrist.toml").read_text().replace('objective = "stiffness_range"',
                                                                 f"objective = {objective}")
    refused(capsys, "optimize", write(tmp_path, wrist, "w.toml"), "--out", tmp_path / "o.toml",
            match="optimize.objective: unknown")
    assert not (tmp_path / "o.toml").exists()


@pytest.mark.parametrize("option, value, match", [
    ("--root-fillet", "1e308", "'--root-fillet': lies outside the magnitudes ctedesign accepts"),
    ("--root-fillet", "1e11", "export.root_fillet_mm must lie in 0 .. 1000 mm, got 1e+11 mm"),
    ("--tolerance", "1e-11", "export.tolerance_mm must lie in"),
    ("--thickness", "1e11", "cte.thickness_mm = 1e+11 mm lies outside the sizes ctedesign models (0.1 .. 1000 mm)"),
])
def test_huge_export_options_are_refused_before_any_geometry(capsys, tmp_path, option, value, match):
    refused(capsys, "export", ABS, option, value, "--outline", tmp_path / "o.svg", match=match)
    assert not (tmp_path / "o.svg").exists()


def test_circle_segments_of_a_tiny_tolerance_ratio_is_finite():
    from ctedesign.geometry.outline import circle_segments

    # the chord of 2 pi r / n deviates by r (1 - cos(pi / n)) ~ r (pi / n)^2 / 2 from the circle
    n = circle_segments(1e4, 1e-3)
    assert 1e4 * (1 - math.cos(math.pi / n)) <= 1e-3 < 1e4 * (1 - math.cos(math.pi / (n - 1)))


def test_elements_beyond_the_bound_are_refused_with_the_bound(capsys):
    refused(capsys, "curve", ABS, "--elements", "1" + "0" * 19, match="analysis.elements must be a whole number "
                                                                        "from 2 to 2000")
    refused(capsys, "curve", ABS, "--elements", "1" + "0" * 60, match="'--elements': must be a whole number of at "
                                                                        "most 20 digits, got 61 characters")
    refused(capsys, "fit", ABS, "--degree", "9" * 400, match="at most 20 digits")
    refused(capsys, "curve", ABS, "--elements", "2000", "--step", "0.01deg", match="element-steps a curve may take")
    refused(capsys, "curve", ABS, "--step", "0.0001deg", match="at most 5000")
    refused(capsys, "curve", ABS, "--elements", "1000", "--step", "0.01deg",
            match="1000 elements x 3000 angle steps exceeds")


@pytest.mark.parametrize("text, match", [
    (ABS_TEXT.replace("width_mm = 10.0", "width_mm = 1e-9"), "cte.width_mm = 1e-09 mm lies outside the sizes "
                                                              "ctedesign models (0.1 .. 1000 mm)"),
    (ABS_TEXT.replace('name = "ABS"', "E_MPa = 1e-6\nnu = 0.35\nstress_limit_MPa = 1e-7"),
     "material.E_MPa = 1e-06 MPa lies outside the moduli ctedesign models (0.1 .. 1e+06 MPa)"),
])
def test_values_where_the_solver_tolerances_fail_are_refused_naming_the_range(capsys, tmp_path, text, match):
    refused(capsys, "curve", write(tmp_path, text), match=match)
    refused(capsys, "export", write(tmp_path, text), "--stl", tmp_path / "a.stl", match=match)


def test_torque_per_width_and_stress_are_scale_invariant_at_the_ends_of_the_accepted_range(abs_study):
    """Oracle: torque is linear in E*B, stress linear in E (displacement control): the solver must
    resolve both at the smallest accepted width and modulus."""
    from ctedesign.materials import E_RANGE_MPA
    from ctedesign.geometry.cte import SIZE_RANGE_MM
    from ctedesign.mechanics import torque_curve

    study = abs_study.replace_analysis(step_rad=math.radians(15.0))
    base = torque_curve(study.cte, study.material, study.analysis)
    small = study.replace_cte(width_mm=SIZE_RANGE_MM[0])
    soft = dataclasses.replace(study.material, E_MPa=E_RANGE_MPA[0])
    scaled = torque_curve(small.cte, soft, small.analysis)
    factor = (SIZE_RANGE_MM[0] / study.cte.width_mm) * (E_RANGE_MPA[0] / study.material.E_MPa)
    assert scaled.torque_Nmm == pytest.approx(base.torque_Nmm * factor, rel=1e-4, abs=1e-12)
    assert scaled.max_stress_MPa == pytest.approx(base.max_stress_MPa * E_RANGE_MPA[0] / study.material.E_MPa,
                                                  rel=1e-4, abs=1e-12)


# ------------------------------------------------------------------------ hard bounds on input files
def test_dev_zero_and_a_fifo_are_refused_at_once(capsys, tmp_path):
    refused(capsys, "curve", "/dev/zero", match="/dev/zero: not a regular file")
    fifo = tmp_path / "study.toml"
    os.mkfifo(fifo)
    refused(capsys, "curve", fifo, match="not a regular file")
    refused(capsys, "wrist", "transmission", fifo, match="not a regular file")


def test_a_study_file_larger_than_the_bound_is_refused(capsys, tmp_path):
    from ctedesign.study.reading import MAX_STUDY_BYTES

    study = write(tmp_path, ABS_TEXT + "#" * MAX_STUDY_BYTES + "\n")
    refused(capsys, "curve", study, match=f"larger than a study may be ({MAX_STUDY_BYTES} bytes)")


@pytest.mark.parametrize("args, match", [
    (("control", "wrist", WRIST, "--sample-rate", "1e9"), "sample rate x duration = 1e+09 Hz x 6 s = 6e+09 samples "
                                                          "per run, at most 20000"),
    (("control", "elbow", TPU, "--sample-rate", "1e9"), "= 8e+09 steps per run, at most 200000"),
    (("control", "elbow", TPU, "--duration", "1e6"), "steps per run, at most 200000"),
])
def test_sample_rate_times_duration_is_bounded(capsys, args, match):
    refused(capsys, *args, match=match)


# ------------------------------------------------------------------------ ranges and names
def test_the_wrist_transmission_range_ends_on_its_maximum(capsys):
    code, out, _ = run(capsys, "wrist", "transmission", WRIST, "--step", "0.83rad", "--json", "-")
    assert code == 0
    assert json.loads(out)["delta_rad"] == pytest.approx([-0.6, 0.0, 0.6])
    code, out, _ = run(capsys, "wrist", "transmission", WRIST, "--max-deflection", "0.25rad", "--step", "0.1rad",
                       "--json", "-")
    assert json.loads(out)["delta_rad"] == pytest.approx([-0.25, -0.2, -0.1, 0.0, 0.1, 0.2, 0.25])
    refused(capsys, "wrist", "transmission", WRIST, "--max-deflection", "1e-9rad",
            match="the deflection range must be at least 0.001 rad")


@pytest.mark.parametrize("args", [
    ("wrist", "ik", WRIST, "--posture", "0", "0", "--preload", "1e9rad"),
    ("wrist", "fk", WRIST, "--q1", "157.5deg", "157.5deg", "--calibrated-at", "1e9rad"),
    ("wrist", "stiffness", WRIST, "--preload", "0.7rad"),
    ("wrist", "ik", WRIST, "--posture", "0", "0", "--preload", "-0.1rad"),
])
def test_every_wrist_command_has_the_same_preload_bound(capsys, args):
    from ctedesign.wrist.statics import saturation_preload
    from ctedesign.study.wrist import load_wrist_study

    highest = saturation_preload(load_wrist_study(WRIST).transmission)
    refused(capsys, *args, match=f"must lie in [0, {highest:.4f}] rad (the motors saturate beyond it")


def test_the_preload_bound_admits_the_saturation_preload_itself(capsys):
    from ctedesign.wrist.statics import saturation_preload
    from ctedesign.study.wrist import load_wrist_study

    highest = saturation_preload(load_wrist_study(WRIST).transmission)
    code, _, err = run(capsys, "wrist", "ik", WRIST, "--posture", "0", "0", "--preload", f"{highest}rad")
    assert code == 0, err


@pytest.mark.parametrize("args, match", [
    (("curve", ABS, "--plot", "{tmp}/x.jpg"), "--plot writes PNG: {tmp}/x.jpg must end in .png"),
    (("curve", ABS, "--plot", "{tmp}/x.svg"), "must end in .png"),
    (("curve", ABS, "--plot", "{tmp}/x.pdf"), "must end in .png"),
    (("export", ABS, "--stl", "{tmp}/a.stl", "--3mf", "{tmp}/a.stl"), "--3mf writes 3MF: {tmp}/a.stl must end in .3mf"),
    (("export", ABS, "--stl", "{tmp}/a.3mf"), "--stl writes STL"),
    (("curve", ABS, "--json", "{tmp}/a.json", "--csv", "{tmp}/./a.json"), "--json and --csv name the same file"),
    (("curve", ABS, "--json", ""), "--json: the path is empty"),
    (("sweep", str(STUDIES / "sweep_tpu.toml"), "--out", ""), "--out: the path is empty"),
])
def test_output_options_are_checked_before_any_work(capsys, tmp_path, args, match):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    refused(capsys, *args, match=match.replace("{tmp}", str(tmp_path)))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option, value", [("--thickness", "1e308"), ("--thickness", "inf"), ("--floor", "nan"),
                                           ("--step", "1e300deg"), ("--max-angle", "5e-324rad")])
def test_command_line_numbers_are_finite_and_of_sane_magnitude(capsys, option, value):
    line = refused(capsys, "fit", ABS, option, value, match=option)
    assert "must be a finite number" in line or "lies outside the magnitudes ctedesign accepts" in line
    assert len(line) < 200  # no 300-digit numbers


def test_no_error_prints_a_300_digit_number(capsys, tmp_path):
    text = WRIST_TEXT.replace("max_deflection_rad = 0.6", "max_deflection_rad = 1e12").replace(
        "step_rad = 0.05", "step_rad = 1e11")
    line = refused(capsys, "wrist", "transmission", write(tmp_path, text), match="past the lever's end stop")
    assert len(line) < 250


# ------------------------------------------------------------------------ faults: writes
def test_a_multi_file_write_renames_nothing_when_one_file_fails(tmp_path, monkeypatch):
    from ctedesign import fileio

    old_stl, old_3mf = tmp_path / "a.stl", tmp_path / "a.3mf"
    old_stl.write_bytes(b"old stl")
    old_3mf.write_bytes(b"old 3mf")
    real = fileio._stage

    def fail_second(path, data):
        if path.suffix == ".3mf":
            raise OSError(28, "No space left on device")
        return real(path, data)

    monkeypatch.setattr(fileio, "_stage", fail_second)
    with pytest.raises(OSError, match="No space left") as error:
        fileio.write_atomic_many([(old_stl, b"new stl"), (old_3mf, b"new 3mf")])
    assert error.value.filename == str(old_3mf)
    assert old_stl.read_bytes() == b"old stl" and old_3mf.read_bytes() == b"old 3mf"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.3mf", "a.stl"]  # no temporary left


def test_stale_temporary_files_of_a_killed_run_are_removed_on_the_next_write(tmp_path):
    from ctedesign.fileio import STALE_TEMPORARY_AGE_S, write_atomic

    target = tmp_path / "a.stl"
    stale = tmp_path / ".a.stl.x1y2z3.part"
    fresh = tmp_path / ".a.stl.q9w8e7.part"  # maybe a concurrent writer's: kept
    other = tmp_path / ".b.stl.x1y2z3.part"
    for path in (stale, fresh, other):
        path.write_bytes(b"half")
    old = os.path.getmtime(stale) - 2 * STALE_TEMPORARY_AGE_S
    os.utime(stale, (old, old))
    os.utime(other, (old, old))
    write_atomic(target, b"whole")
    assert target.read_bytes() == b"whole"
    assert not stale.exists() and fresh.exists() and other.exists()


def test_export_writes_all_its_files_or_none(capsys, tmp_path, monkeypatch):
    from ctedesign import fileio

    stl, threemf = tmp_path / "a.stl", tmp_path / "a.3mf"
    stl.write_bytes(b"old")
    real = fileio._stage

    def full_at_3mf(path, data):
        if path.suffix == ".3mf":
            raise OSError(28, "No space left on device")
        return real(path, data)

    monkeypatch.setattr(fileio, "_stage", full_at_3mf)
    refused(capsys, "export", ABS, "--stl", stl, "--3mf", threemf, match=f"cannot write {threemf}: No space")
    assert stl.read_bytes() == b"old" and not threemf.exists()
    assert "wrote" not in capsys.readouterr().out


# ------------------------------------------------------------------------ faults: the sweep store
@pytest.fixture(scope="module")
def sweep_folder(tmp_path_factory):
    return tmp_path_factory.mktemp("hostile_sweeps")


@pytest.fixture(scope="module")
def grid_64_reference(sweep_folder):
    from ctedesign.sweep.runners import run_sweep

    from .sweep_studies import GRID_64, load, stored_rows

    run_sweep(load(sweep_folder, GRID_64, name="grid64.toml"), sweep_folder / "reference64", jobs=1)
    return stored_rows(sweep_folder / "reference64")


@pytest.fixture(scope="module")
def grid_12_reference(sweep_folder):
    from ctedesign.sweep.runners import run_sweep

    from .sweep_studies import GRID_12, load, stored_rows

    run_sweep(load(sweep_folder, GRID_12, name="grid12.toml"), sweep_folder / "reference", jobs=1)
    return stored_rows(sweep_folder / "reference")


def _limit_pages(monkeypatch, rows_before_full: int | None):
    """SQLite's own 'database or disk is full': after ``rows_before_full`` stored rows the store may
    not grow by another page (None: no room even to create it)."""
    from ctedesign.sweep import store as sweep_store

    real_init, real_insert = sweep_store.SweepStore.__init__, sweep_store.SweepStore.insert

    def init(self, directory, read_only=False):
        real_init(self, directory, read_only)
        if rows_before_full is None and not read_only:
            self.connection.execute("PRAGMA max_page_count = 1")

    def insert(self, row):
        real_insert(self, row)
        if self.connection.execute("SELECT COUNT(*) FROM points").fetchone()[0] == rows_before_full:
            pages = self.connection.execute("PRAGMA page_count").fetchone()[0]
            self.connection.execute(f"PRAGMA max_page_count = {pages}")

    monkeypatch.setattr(sweep_store.SweepStore, "__init__", init)
    monkeypatch.setattr(sweep_store.SweepStore, "insert", insert)


def _integrity(directory) -> str:
    import sqlite3

    with sqlite3.connect(directory / "sweep.sqlite") as connection:
        return connection.execute("PRAGMA integrity_check").fetchone()[0]


def test_a_full_disk_mid_sweep_is_one_line_exit_1_and_resume_is_exact(capsys, sweep_folder, grid_64_reference,
                                                                      monkeypatch):
    from .sweep_studies import GRID_64, stored_rows, write_study

    study = write_study(sweep_folder, GRID_64, name="grid64.toml")
    out = sweep_folder / "full"
    _limit_pages(monkeypatch, 20)
    code, _, err = run(capsys, "sweep", study, "--out", out, "--jobs", "1")
    line = error_line(err)
    assert code == 1 and "cannot store point" in line and "database or disk is full" in line
    assert "points stored are intact: free space and run the sweep again" in line
    assert _integrity(out) == "ok"
    survived = stored_rows(out)
    assert 20 <= len(survived) < 64 and survived == grid_64_reference[:len(survived)]
    monkeypatch.undo()  # space returns
    code, stdout, err = run(capsys, "sweep", study, "--out", out, "--resume", "--jobs", "1")
    assert code == 0, err
    assert f"{len(survived)} already stored" in stdout
    assert stored_rows(out) == grid_64_reference


def test_a_disk_full_before_the_store_exists_says_so_and_a_rerun_creates_it(capsys, sweep_folder, grid_12_reference,
                                                                             monkeypatch):
    from .sweep_studies import GRID_12, stored_rows, write_study

    study = write_study(sweep_folder, GRID_12, name="grid12.toml")
    out = sweep_folder / "full_at_start"
    _limit_pages(monkeypatch, None)
    code, _, err = run(capsys, "sweep", study, "--out", out, "--jobs", "1")
    line = error_line(err)
    assert code == 1 and "cannot create the sweep store (database or disk is full)" in line
    assert "not a usable" not in line
    monkeypatch.undo()
    code, _, err = run(capsys, "sweep", study, "--out", out, "--jobs", "1")
    assert code == 0, err
    assert stored_rows(out) == grid_12_reference


def test_sweep_report_opens_a_store_it_cannot_write_immutable_and_writes_nothing(capsys, sweep_folder,
                                                                                 grid_12_reference, monkeypatch):
    import shutil

    from ctedesign.sweep import store as sweep_store

    store = sweep_folder / "read_only"
    store.mkdir()
    shutil.copy(sweep_folder / "reference" / "sweep.sqlite", store / "sweep.sqlite")  # a complete store
    store.chmod(0o555)
    (store / "sweep.sqlite").chmod(0o444)
    # as root the permissions above do not bind: tell the store what an ordinary user would find
    readable = os.access
    monkeypatch.setattr(sweep_store.os, "access", lambda path, mode: not mode & os.W_OK and readable(path, mode))
    try:
        code, out, err = run(capsys, "sweep-report", store)
    finally:
        store.chmod(0o755)
    assert code == 0, err
    assert "12 of 12 points stored" in out
    assert sorted(p.name for p in store.iterdir()) == ["sweep.sqlite"]  # no -wal, -shm or lock


@pytest.mark.parametrize("signum", ["SIGTERM", "SIGHUP"])
def test_a_signal_to_the_sweep_process_itself_stops_it_like_ctrl_c(capsys, sweep_folder, grid_12_reference,
                                                                    monkeypatch, signum):
    """Cheap version of the test below: the sweep sends itself the signal after 5 stored rows."""
    import signal

    from ctedesign.sweep import store as sweep_store

    from .sweep_studies import GRID_12, stored_rows, write_study

    study = write_study(sweep_folder, GRID_12, name="grid12.toml")
    out = sweep_folder / f"self_{signum}"
    number, real = getattr(signal, signum), sweep_store.SweepStore.insert

    def insert(self, row):
        real(self, row)
        if row["point_id"] == 4:
            os.kill(os.getpid(), number)

    monkeypatch.setattr(sweep_store.SweepStore, "insert", insert)
    previous = signal.getsignal(number)
    code, _, err = run(capsys, "sweep", study, "--out", out, "--jobs", "1")
    assert code == 128 + number
    assert error_line(err) == f"error: aborted ({signum})"
    assert signal.getsignal(number) is previous  # main() restores the handler it replaced
    assert _integrity(out) == "ok" and stored_rows(out) == grid_12_reference[:5]
    monkeypatch.undo()
    code, _, err = run(capsys, "sweep", study, "--out", out, "--jobs", "1")
    assert code == 0 and stored_rows(out) == grid_12_reference


@pytest.mark.slow
@pytest.mark.parametrize("signum", ["SIGTERM", "SIGHUP"])
def test_sigterm_and_sighup_end_a_sweep_like_ctrl_c(capsys, sweep_folder, signum):
    import signal
    import subprocess
    import sys
    import time

    from .sweep_studies import GRID_64, stored_rows, write_study

    study = write_study(sweep_folder, GRID_64, name="grid64.toml")
    out = sweep_folder / f"signal_{signum}"
    sweep = subprocess.Popen([sys.executable, "-m", "ctedesign.cli", "sweep", str(study), "--out", str(out),
                              "--jobs", "2", "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    while _stored(out) < 6 and time.monotonic() < deadline and sweep.poll() is None:
        time.sleep(0.01)
    number = getattr(signal, signum)
    sweep.send_signal(number)
    _, err = sweep.communicate(timeout=30)
    assert sweep.returncode == 128 + number, err
    assert "Traceback" not in err and "leaked" not in err, err
    assert [line for line in err.splitlines() if line and not line.startswith("warning: ")] == [
        f"error: aborted ({signum})"]
    assert _integrity(out) == "ok"
    survived = stored_rows(out)
    assert 6 <= len(survived) < 64, "the sweep was not stopped part-way"
    code, stdout, err = run(capsys, "sweep", study, "--out", out, "--resume", "--jobs", "1")
    assert code == 0 and f"{len(survived)} already stored" in stdout
    ids = [row["point_id"] for row in stored_rows(out)]
    assert ids == list(range(64))


def _stored(directory) -> int:
    import sqlite3

    try:
        with sqlite3.connect(f"file:{directory / 'sweep.sqlite'}?mode=ro", uri=True) as connection:
            return connection.execute("SELECT COUNT(*) FROM points").fetchone()[0]
    except sqlite3.Error:
        return 0


def test_numpy_runtime_warnings_do_not_reach_stderr_before_the_error_line():
    import subprocess
    import sys

    # a real numpy overflow in the library, then a real error: only the error line may show
    script = ("import numpy as np, ctedesign.study.cte as m\n"
              "from ctedesign.errors import SolverError\n"
              "def failing(*args, **kwargs):\n"
              "    np.float64(1e308) * 10\n"
              "    raise SolverError('no static equilibrium (test)')\n"
              "m.torque_curve = failing\n"
              "from ctedesign.cli import main\n"
              f"main(['curve', {ABS!r}])\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert [line for line in done.stderr.splitlines() if line] == ["error: no static equilibrium (test)"]


@pytest.mark.parametrize("args, match", [
    (("sweep", str(STUDIES / "sweep_tpu.toml"), "--out", "{tmp}/s", "--jobs", "1000000000"), "jobs must be 1 .. 256"),
    (("optimize", str(STUDIES / "optimize_thickness_tpu.toml"), "--out", "{tmp}/o.toml", "--method", "global",
      "--workers", "1000000000"), "optimize.workers must be -1 (all cores) or 1 .. 256"),
])
def test_worker_counts_are_bounded(capsys, tmp_path, args, match):
    refused(capsys, *[a.replace("{tmp}", str(tmp_path)) for a in args], match=match)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("bound, match", [
    ("[0.8, 1e11]", "optimize.variables.cte.thickness_mm: bounds [0.8, 1e+11] reach outside 0.1 .. 1000 mm"),
    ("[0.8, inf]", "optimize.variables.cte.thickness_mm[1] must be a finite number, got inf"),
    ("[0.8, 1e308]", "optimize.variables.cte.thickness_mm[1] lies outside the magnitudes"),
])
def test_optimize_bounds_outside_the_design_range_are_refused(capsys, tmp_path, bound, match):
    text = (STUDIES / "optimize_thickness_tpu.toml").read_text().replace('"cte.thickness_mm" = [0.8, 8.0]',
                                                                           f'"cte.thickness_mm" = {bound}')
    refused(capsys, "optimize", write(tmp_path, text), "--out", tmp_path / "o.toml", match=match)
    assert not (tmp_path / "o.toml").exists()


def test_a_number_deep_in_an_array_is_named_by_its_index(capsys, tmp_path):
    study = write(tmp_path, ABS_TEXT.replace("[23.19, 1.70]", "[23.19, 1e300]"))
    refused(capsys, "curve", study, match="cte.control_points[2][1] lies outside the magnitudes")


def test_the_wall_and_gap_search_of_a_large_outline_is_bounded(abs_study, monkeypatch):
    """A 1 m outer ring: probes thinned to MAX_PROBES, the thinnest wall is still the beam."""
    from ctedesign.spring.export import export_study
    from ctedesign.geometry import printability

    study = abs_study.replace_cte(outer_ring_radius_mm=1000.0).replace_export(tolerance_mm=0.5)
    counted = []
    real = printability._probes

    def probes(contours, spacing_mm=printability.PROBE_SPACING_MM):
        found = real(contours, spacing_mm)
        counted.append(len(found[0]))
        return found

    monkeypatch.setattr(printability, "_probes", probes)
    result = export_study(study)
    assert counted and counted[0] <= printability.MAX_PROBES * 1.01
    assert result.features.wall.size_mm == pytest.approx(study.cte.thickness_mm, abs=0.1)
