"""Everyday output of the command line: stdout for '-', 'wrote' lines, help, Ctrl-C, and one rule
for missing output folders.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import csv
import io
import os
import signal
import subprocess
import sys

import pytest

from .test_cli import ABS, error_lines, run
from .conftest import STUDIES

SWEEP = str(STUDIES / "sweep_tpu.toml")


def test_csv_dash_writes_the_curve_to_stdout_and_nothing_else(capsys, tmp_path):
    os.chdir(tmp_path)
    code, out, err = run(capsys, "curve", ABS, "--step", "5deg", "--csv", "-")
    assert code == 0 and not (tmp_path / "-").exists()
    rows = list(csv.DictReader(io.StringIO(out)))
    assert [float(r["angle_deg"]) for r in rows] == pytest.approx([-15, -10, -5, 0, 5, 10, 15])
    assert float(rows[0]["torque_Nmm"]) < 0 < float(rows[-1]["torque_Nmm"])


def test_json_and_csv_cannot_both_take_stdout(capsys, tmp_path):
    code, out, err = run(capsys, "curve", ABS, "--json", "-", "--csv", "-")
    assert code == 2 and out == "" and error_lines(err) == ["error: --json and --csv: only one output can go "
                                                            "to stdout ('-')"]


def test_curve_says_what_it_wrote(capsys, tmp_path):
    plot, table = tmp_path / "c.png", tmp_path / "c.csv"
    code, out, err = run(capsys, "curve", ABS, "--step", "5deg", "--plot", str(plot), "--csv", str(table))
    assert code == 0 and plot.stat().st_size > 0 and table.stat().st_size > 0
    assert f"wrote {table}" in out.splitlines() and f"wrote {plot}" in out.splitlines()
    code, out, err = run(capsys, "curve", ABS, "--step", "5deg", "--plot", str(plot), "--json", "-")
    assert out.lstrip().startswith("{") and f"wrote {plot}" in err.splitlines()  # stdout stays JSON


def test_bare_command_prints_help_and_exits_0(capsys):
    code, out, err = run(capsys)
    assert code == 0 and err == ""
    assert out.startswith("Usage: ctedesign") and "Commands:" in out and "curve" in out


def test_control_help_summaries_are_whole_sentences(capsys):
    code, out, _ = run(capsys, "control", "--help")
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ")}
    assert code == 0
    assert lines["elbow"].rstrip().endswith("Sect. 6 experiments.")
    assert lines["wrist"].rstrip().endswith("eq 28.")


@pytest.mark.parametrize("args", [
    ("curve", ABS, "--csv", "{missing}/c.csv"),
    ("curve", ABS, "--plot", "{missing}/c.png"),
    ("export", ABS, "--stl", "{missing}/a.stl"),
    ("report", ABS, "--quick", "--out", "{missing}/report"),
    ("sweep", SWEEP, "--out", "{missing}/sweep"),
])
def test_missing_parent_folders_are_refused_the_same_way(capsys, tmp_path, args):
    """The one rule: nothing creates a missing parent folder; an --out folder itself is created."""
    missing = tmp_path / "no" / "such"
    code, out, err = run(capsys, *(a.format(missing=missing) for a in args))
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1
    assert lines[0].startswith("error: ") and f"no such folder {missing}" in lines[0]
    assert not (tmp_path / "no").exists()


#: SIGINTs sent to verify, each followed by a wait for it to end (s): a generous bound on a loaded machine
SIGINT_TRIES, SIGINT_WAIT_S = 30, 10.0


def test_ctrl_c_in_verify_says_aborted(tmp_path):
    """SIGINT while verify meshes and solves: 'error: aborted' and exit 130, like every command.
    The signal goes after verify's first progress line (not after a fixed time, which a loaded
    machine may spend still importing), and again until verify ends."""
    from ctedesign import cli_progress

    command = [sys.executable, "-c", "from ctedesign.cli import main; main()", "verify", ABS,
               "--angles", "-15deg", "--mesh-size", "0.2"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                               env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path),
                                    cli_progress.INTERVAL_ENV: "0.05"})
    line = process.stderr.readline()
    while line.startswith("warning: "):
        line = process.stderr.readline()
    assert line.startswith("verify: "), line
    for _ in range(SIGINT_TRIES):  # a SIGINT that lands while gmsh starts up is its own to drop: send again
        process.send_signal(signal.SIGINT)
        try:
            out, err = process.communicate(timeout=SIGINT_WAIT_S)
            break
        except subprocess.TimeoutExpired:
            continue
    else:
        process.kill()
        pytest.fail(f"verify ignored {SIGINT_TRIES} SIGINTs")
    assert process.returncode == 130, err
    assert err.rstrip().splitlines()[-1] == "error: aborted"


def test_gmsh_meshes_with_python_ctrl_c_handling_in_place(monkeypatch):
    """gmsh.initialize(interruptible=True) would set SIGINT to SIG_DFL: Ctrl-C kills the process
    without a message."""
    import gmsh
    import numpy as np

    from ctedesign.continuum.mesher import MeshSize, mesh_polygons

    seen = []
    real_generate = gmsh.model.mesh.generate
    monkeypatch.setattr(gmsh.model.mesh, "generate",
                        lambda dim: (seen.append(signal.getsignal(signal.SIGINT)), real_generate(dim)))
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    mesh_polygons([square], MeshSize(0.5, 0.5, 0.5))
    assert seen == [signal.default_int_handler]


WRIST = str(STUDIES / "wrist.toml")


@pytest.mark.parametrize("quiet", [False, True])
def test_progress_lines_on_a_non_terminal_stderr_and_none_when_quiet(capsys, monkeypatch, quiet):
    """stderr under capsys is not a terminal: a progress line every interval (shortened here from
    the default 10 s), each naming the command, runs done and time elapsed; --quiet: none."""
    from ctedesign import cli_progress

    monkeypatch.setenv(cli_progress.INTERVAL_ENV, "0.2")
    code, out, err = run(capsys, "control", "wrist", WRIST, "--quick", "--preload", "0.2rad",
                         *(["--quiet"] if quiet else []))
    assert code == 0 and "circle" in out.lower()
    progress = [line for line in err.splitlines() if line.startswith("control wrist: ")]
    if quiet:
        assert err == ""
    else:
        assert len(progress) >= 2 and all(line.endswith("elapsed") for line in progress)
        assert "\r" not in err and any("/2 runs" in line for line in progress)


def test_progress_interval_must_be_a_positive_number(capsys, monkeypatch):
    from ctedesign import cli_progress

    monkeypatch.setenv(cli_progress.INTERVAL_ENV, "soon")
    code, out, err = run(capsys, "control", "wrist", WRIST, "--quick", "--preload", "0.2rad")
    assert code == 2 and error_lines(err) == [
        f"error: {cli_progress.INTERVAL_ENV}: a number of seconds or 'off', got 'soon'"]


def test_the_test_session_runs_with_progress_off(capsys, monkeypatch):
    """conftest pins progress off, so that no test's output depends on how long a run takes: even an
    interval far below the run's length writes no line when the variable says off."""
    from ctedesign import cli_progress

    assert os.environ[cli_progress.INTERVAL_ENV] == cli_progress.INTERVAL_OFF
    with cli_progress.Progress("anything", "steps") as progress:
        assert progress is None
    code, out, err = run(capsys, "control", "wrist", WRIST, "--quick", "--preload", "0.2rad")
    assert code == 0 and err == ""


@pytest.mark.parametrize("quiet", [False, True])
def test_curve_says_while_it_builds_continuum_root_zones(capsys, monkeypatch, quiet):
    """The continuum roots' FE takes seconds before the curve (the shipped printable spring's 3D
    zones about 3 s): the progress names it; --quiet: nothing on stderr."""
    from ctedesign import cli_progress
    from ctedesign.continuum import root_zones

    root_zones._cached_root_zones.cache_clear()  # built here, not remembered from another test
    monkeypatch.setenv(cli_progress.INTERVAL_ENV, "0.02")
    code, out, err = run(capsys, "curve", SWEEP, "--step", "5deg", *(["--quiet"] if quiet else []))
    assert code == 0 and "torque" in out.lower()
    if quiet:
        assert err == ""
    else:
        building = [line for line in err.splitlines()
                    if line.startswith("curve: root zones: plane-stress FE of the hub and the outer ring, ")]
        assert building and all(line.endswith("elapsed") for line in building)
