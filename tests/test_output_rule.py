"""The output rule and all-or-nothing writing (issue 25): no output path may resolve to an input or
to another output, default and derived names included, refused before any work with one line; a
command's outputs are written as one set (all renamed together, or none) on a full disk too."""

import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ctedesign import fileio
from ctedesign.cli import main

from .conftest import STUDIES

ABS = STUDIES / "elbow_abs.toml"
TPU = STUDIES / "elbow_tpu.toml"
WRIST = STUDIES / "wrist.toml"
RIG = STUDIES / "rig_tpu_static.csv"


def run(capsys, *args):
    with pytest.raises(SystemExit) as done:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return done.value.code or 0, out, err


def refused(capsys, *args, match: str) -> str:
    """The command exits 2 with one `error:` line holding ``match``."""
    code, _, err = run(capsys, *args)
    lines = [line for line in err.splitlines() if not line.startswith("warning: ")]
    assert "Traceback" not in err and len(lines) == 1 and lines[0].startswith("error: "), err
    assert code == 2, err
    assert match in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def inputs(tmp_path):
    """Copies of the inputs (their bytes checked after each refusal) in tmp_path."""
    for source in (ABS, TPU, WRIST, RIG, STUDIES / "optimize_thickness_abs.toml"):
        shutil.copy(source, tmp_path / source.name)
    return tmp_path


def _unchanged(folder: Path):
    for name in ("elbow_abs.toml", "elbow_tpu.toml", "wrist.toml", "rig_tpu_static.csv"):
        assert (folder / name).read_bytes() == (STUDIES / name).read_bytes(), name


# ------------------------------------------------------------------ outputs that replace an input
@pytest.mark.parametrize("args, match", [
    (("curve", "{d}/elbow_abs.toml", "--json", "{d}/elbow_abs.toml"), "--json would replace the input STUDY"),
    (("curve", "{d}/elbow_abs.toml", "--csv", "{d}/link.toml"), "--csv would replace the input STUDY"),
    (("export", "{d}/elbow_abs.toml", "--step", "{d}/elbow_abs.toml"), "--step would replace the input STUDY"),
    (("optimize", "{d}/optimize_thickness_abs.toml", "--report", "{d}/optimize_thickness_abs_optimized.toml"),
     "--report and --out name the same file"),
    (("optimize", "{d}/optimize_thickness_abs.toml", "--out", "{d}/optimize_thickness_abs.toml"),
     "--out would replace the input STUDY"),
    (("calibrate", "{d}/elbow_tpu.toml", "--measured", "{d}/rig_tpu_static.csv", "--json", "{d}/rig_tpu_static.csv"),
     "--json would replace the input --measured"),
    (("calibrate", "{d}/elbow_tpu.toml", "--measured", "{d}/rig_tpu_static.csv", "--json",
      "{d}/elbow_tpu_calibrated.toml"), "--json and --out name the same file"),
    (("validate", "{d}/elbow_tpu.toml", "--measured", "{d}/rig_tpu_static.csv", "--json", "{d}/rig_tpu_static.csv"),
     "--json would replace the input --measured"),
    (("control", "elbow", "{d}/elbow_abs.toml", "--plot", "{d}/p", "--json", "{d}/p_sine.png"),
     "--json and --plot ({d}/p_sine.png) name the same file"),
    (("control", "wrist", "{d}/p_circles.png", "--plot", "{d}/p"), "--plot ({d}/p_circles.png) would replace the input STUDY"),
    (("wrist", "stiffness", "{d}/wrist.toml", "--json", "{d}/hard.toml"), "--json would replace the input STUDY"),
    (("report", "{d}/elbow_abs.toml", "--out", "{d}", "--measured", "{d}/curve.png"),
     "would replace the input --measured"),
])
def test_an_output_that_would_replace_an_input_or_another_output_is_refused_first(capsys, inputs, monkeypatch, args,
                                                                                  match):
    """Default names (NAME_optimized.toml, NAME_calibrated.toml here), PREFIX_* names, a report's
    figures, a symlink and a hard link to an input all count."""
    monkeypatch.chdir(inputs)
    os.symlink(inputs / "elbow_abs.toml", inputs / "link.toml")
    os.link(inputs / "wrist.toml", inputs / "hard.toml")
    shutil.copy(WRIST, inputs / "p_circles.png")
    (inputs / "curve.png").write_bytes(b"angle_deg,torque_Nmm\n1,2\n")
    before = {p.name: p.read_bytes() for p in inputs.iterdir()}
    refused(capsys, *[a.format(d=inputs) for a in args], match=match.format(d=inputs))
    assert {p.name: p.read_bytes() for p in inputs.iterdir()} == before
    _unchanged(inputs)


def test_sweep_report_cannot_write_over_its_store(capsys, tmp_path):
    folder = tmp_path / "sweep"
    folder.mkdir()
    (folder / "sweep.sqlite").write_bytes(b"SQLite format 3\x00 pretend")
    refused(capsys, "sweep-report", folder, "--csv", folder / "sweep.sqlite",
            match="--csv would replace the input the store of DIRECTORY")
    assert (folder / "sweep.sqlite").read_bytes() == b"SQLite format 3\x00 pretend"


def test_a_sweep_folder_whose_store_is_the_study_is_refused(capsys, tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    shutil.copy(STUDIES / "sweep_tpu.toml", folder / "sweep.sqlite")
    refused(capsys, "sweep", folder / "sweep.sqlite", "--out", folder, match="would replace the input STUDY")


# ------------------------------------------------------------------------------ the smaller ones
def test_a_dangling_symlink_is_refused_and_its_target_not_created(capsys, tmp_path):
    link = tmp_path / "out.json"
    os.symlink(tmp_path / "elsewhere" / "x.json", link)
    refused(capsys, "curve", ABS, "--json", link, match="is a dangling symlink")
    assert not (tmp_path / "elsewhere").exists()
    with pytest.raises(FileNotFoundError):
        fileio.write_atomic(link, "{}")


def test_an_existing_folder_as_out_is_refused_before_the_optimisation(capsys, tmp_path, monkeypatch):
    from ctedesign.optimize import core

    monkeypatch.setattr(core, "optimize_study", lambda *a, **k: pytest.fail("the optimisation ran"))
    refused(capsys, "optimize", STUDIES / "optimize_thickness_abs.toml", "--out", tmp_path, match="is a folder")


@pytest.mark.parametrize("name", ["w\x01.json", "two\nlines.json", "tab\there.json"])
def test_a_control_character_in_an_output_name_is_refused(capsys, tmp_path, name):
    refused(capsys, "curve", ABS, "--json", tmp_path / name, match="holds a control character")
    assert list(tmp_path.iterdir()) == []


def test_inputs_named_with_control_characters_give_a_calibrated_study_that_loads(capsys, tmp_path):
    """The header comment names the inputs: a control character would make it invalid TOML."""
    from ctedesign.study.cte import load_study

    study, rig = tmp_path / "w\x01.toml", tmp_path / "rig\x7f.csv"
    shutil.copy(TPU, study)
    shutil.copy(RIG, rig)
    code, _, err = run(capsys, "calibrate", study, "--measured", rig, "--out", tmp_path / "ow.toml")
    assert code == 0, err
    header = (tmp_path / "ow.toml").read_text().splitlines()[0]
    assert "from w\\x01.toml against rig\\x7f.csv" in header
    assert load_study(tmp_path / "ow.toml").material.E_MPa > 0


def test_a_245_character_name_is_written_and_a_256_character_one_refused(capsys, tmp_path):
    name = "c" * 240 + ".json"
    code, _, err = run(capsys, "curve", ABS, "--json", tmp_path / name, "--step", "5deg")
    assert code == 0, err
    assert json.loads((tmp_path / name).read_text())["angle_deg"]
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no temporary file left
    refused(capsys, "curve", ABS, "--json", tmp_path / ("c" * 251 + ".json"), match="longer than 255 bytes")


def test_a_broken_pipe_is_one_error_line_and_exit_1():
    """stdout is a pipe whose reader has gone (`ctedesign ... | head` after head ended)."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        done = subprocess.run([sys.executable, "-m", "ctedesign.cli", "wrist", "ik", str(WRIST), "--posture", "10deg",
                               "0deg", "--json", "-"], stdout=write_end, stderr=subprocess.PIPE, timeout=600)
    finally:
        os.close(write_end)
    assert done.returncode == 1, done.stderr
    assert done.stderr.decode().splitlines() == ["error: the output pipe was closed before the output ended "
                                                 "(broken pipe)"]


# -------------------------------------------------------------------------- all or nothing
class _FullDisk:
    """fileio's staging of the ``fail_at``-th file of a set raises ENOSPC (a full disk)."""

    def __init__(self, monkeypatch, fail_at: int):
        self.calls, self.fail_at, self.stage = 0, fail_at, fileio._stage
        monkeypatch.setattr(fileio, "_stage", self)

    def __call__(self, path, data):
        self.calls += 1
        if self.calls == self.fail_at:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return self.stage(path, data)


MULTI_FILE = {
    "curve": (("curve", ABS, "--step", "5deg", "--json", "{d}/c.json", "--csv", "{d}/c.csv", "--plot", "{d}/c.png"), 3),
    "calibrate": (("calibrate", TPU, "--measured", RIG, "--out", "{d}/cal.toml", "--json", "{d}/cal.json",
                   "--plot", "{d}/cal.png"), 3),
    "hysteresis": (("hysteresis", TPU, "--elements", "12", "--json", "{d}/h.json", "--plot", "{d}/h.png"), 2),
    "wrist stiffness": (("wrist", "stiffness", WRIST, "--preload", "0.2rad", "--json", "{d}/k.json",
                         "--plot", "{d}/k.png"), 2),
    "wrist workspace": (("wrist", "workspace", WRIST, "--step", "60deg", "--preload", "0rad", "--json", "{d}/w.json",
                         "--plot", "{d}/w.png"), 2),
    "wrist transmission": (("wrist", "transmission", WRIST, "--json", "{d}/t.json", "--plot", "{d}/t.png"), 2),
    "control elbow": (("control", "elbow", TPU, "--case", "b", "--experiment", "sine", "--duration", "0.2",
                       "--uncertainty", "exact", "--json", "{d}/e.json", "--plot", "{d}/e"), 2),
    "control wrist": (("control", "wrist", WRIST, "--quick", "--preload", "0.2rad", "--json", "{d}/cw.json",
                       "--plot", "{d}/cw"), 3),
}


@pytest.mark.parametrize("command", sorted(MULTI_FILE))
def test_a_full_disk_at_the_last_file_leaves_no_file_of_the_set(capsys, tmp_path, monkeypatch, command):
    args, files = MULTI_FILE[command]
    disk = _FullDisk(monkeypatch, files)
    code, _, err = run(capsys, *[str(a).format(d=tmp_path) for a in args], *(() if command.startswith("wrist") or
                                                                               command == "calibrate" else ("-q",)))
    assert disk.calls == files, "every file of the set was staged before the failure"
    assert code == 2 and "No space left on device" in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []  # none of the set, and no temporary file


def test_a_full_disk_at_the_last_file_of_sweep_report_leaves_no_file(capsys, tmp_path, monkeypatch):
    """sweep-report's CSV, Parquet and plot are one set: a full disk at the plot writes none of them."""
    text = (TPU.read_text().replace("step_deg = 1.0", "step_deg = 5.0").replace("elements = 40", "elements = 10")
            .split("[requirements]")[0])
    study = tmp_path / "sweep.toml"
    study.write_text(text + '[sweep]\n[sweep.parameters]\n"cte.thickness_mm" = [3.6, 4.0]\n')
    code, _, err = run(capsys, "sweep", study, "--out", tmp_path / "s", "--jobs", "1", "--quiet")
    assert code == 0, err
    out = tmp_path / "out"
    out.mkdir()
    disk = _FullDisk(monkeypatch, 3)
    code, _, err = run(capsys, "sweep-report", tmp_path / "s", "--csv", out / "r.csv", "--parquet", out / "r.parquet",
                       "--plot", out / "r.png")
    assert disk.calls == 3, "every file of the set was staged before the failure"
    assert code == 2 and "No space left on device" in err and "Traceback" not in err, err
    assert list(out.iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("args, files", [
    (("optimize", STUDIES / "optimize_thickness_abs.toml", "--max-iterations", "2", "--out", "{d}/o.toml",
      "--report", "{d}/o.json", "--plot", "{d}/o.png", "-q"), 3),
    (("report", ABS, "--quick", "--html", "--out", "{d}/r", "-q"), None),
    (("verify", ABS, "--mesh-size", "2", "--no-refine", "--angles=5deg", "--json", "{d}/v.json", "--plot",
      "{d}/v.png", "-q"), 2),
])
def test_a_full_disk_at_the_last_file_of_optimize_report_and_verify_leaves_no_file(capsys, tmp_path, monkeypatch, args,
                                                                             files):
    (tmp_path / "r").mkdir()
    disk = _FullDisk(monkeypatch, files or 10**9)
    if files is None:  # the report's set: its figures, report.md and report.html; fail at the last
        real = fileio.write_atomic_many

        def count_then_fail(items):
            items = list(items)
            disk.fail_at = len(items)
            return real(items)

        monkeypatch.setattr(fileio, "write_atomic_many", count_then_fail)
        from ctedesign.cli import output

        monkeypatch.setattr(output, "write_atomic_many", count_then_fail)
    code, _, err = run(capsys, *[str(a).format(d=tmp_path) for a in args])
    assert code == 2 and "No space left on device" in err and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["r"]


def _tmpfs(path: Path, size: str) -> bool:
    path.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    return done.returncode == 0


@pytest.mark.slow
def test_a_real_full_disk_leaves_no_file_of_the_set_and_an_earlier_set_intact(capsys, tmp_path):
    """On a 64 kB tmpfs (needs root): the curve's JSON and CSV fit, its PNG does not."""
    disk = tmp_path / "disk"
    if not _tmpfs(disk, "64k"):
        pytest.skip("cannot mount a tmpfs here (not root)")
    try:
        (disk / "c.json").write_text("earlier\n")
        code, _, err = run(capsys, "curve", ABS, "--step", "5deg", "--json", disk / "c.json", "--csv", disk / "c.csv",
                           "--plot", disk / "c.png", "-q")
        assert code == 2 and "No space left on device" in err and "Traceback" not in err, err
        assert sorted(p.name for p in disk.iterdir()) == ["c.json"]
        assert (disk / "c.json").read_text() == "earlier\n"
    finally:
        subprocess.run(["umount", str(disk)], check=False)
