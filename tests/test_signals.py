"""Signals that hold (issue 25): gmsh's initialisation no longer takes SIGTERM and SIGHUP from the
CLI, a signal during the OpenCascade import is delivered after it (never lost or taken for a missing
OpenCascade), an inherited 'ignore' (nohup) is kept, and every worker pool ends with its parent."""

import ctypes
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ctedesign.cli import main
from ctedesign.processes import signal_handlers_kept, signals_deferred

from .conftest import STUDIES

LIBC = ctypes.CDLL(None)
ENV = {**os.environ, "CTEDESIGN_PROGRESS_INTERVAL_S": "1e9"}


def disposition(signum: int) -> int | None:
    """The C-level handler address of ``signum`` (None: SIG_DFL, 1: SIG_IGN)."""
    buffer = ctypes.create_string_buffer(512)
    assert LIBC.sigaction(signum, None, buffer) == 0
    return ctypes.c_void_p.from_buffer(buffer).value


@pytest.fixture
def python_handlers():
    """Python handlers on SIGTERM and SIGHUP for the test, the previous ones put back after it."""
    previous = {s: signal.signal(s, lambda *_: None) for s in (signal.SIGTERM, signal.SIGHUP)}
    yield
    for signum, handler in previous.items():
        signal.signal(signum, handler)


def test_meshing_with_gmsh_keeps_the_handlers_of_sigterm_and_sighup(python_handlers):
    from ctedesign.continuum.mesher import MeshSize, mesh_polygons

    before = {s: disposition(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    assert before[signal.SIGTERM] not in (None, 1)
    square = [np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])]
    points, triangles = mesh_polygons(square, MeshSize(fine_mm=0.5, coarse_mm=0.5, band_mm=0.5))
    assert len(triangles) > 0
    assert {s: disposition(s) for s in before} == before


def test_the_kept_handlers_include_an_inherited_ignore():
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with signal_handlers_kept():
            signal.signal(signal.SIGHUP, signal.SIG_DFL)  # what gmsh.initialize() does
        assert disposition(signal.SIGHUP) == 1
    finally:
        signal.signal(signal.SIGHUP, previous)


class _Stop(Exception):
    pass


def _raise_stop(signum, frame):
    raise _Stop(signum)


def test_a_signal_during_a_deferred_block_is_raised_after_it():
    previous = signal.signal(signal.SIGTERM, _raise_stop)
    reached_the_end = False
    try:
        with pytest.raises(_Stop):
            with signals_deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)
                reached_the_end = True
        assert reached_the_end
        assert signal.getsignal(signal.SIGTERM) is _raise_stop
    finally:
        signal.signal(signal.SIGTERM, previous)


@pytest.mark.parametrize("ignored, code", [(True, 0), (False, 128 + signal.SIGHUP)])
def test_an_inherited_ignore_of_sighup_is_kept_by_the_cli(capsys, monkeypatch, ignored, code):
    from ctedesign.wrist import analysis

    real = analysis.inverse_report

    def hangup_then_solve(*args):
        os.kill(os.getpid(), signal.SIGHUP)
        time.sleep(0.05)
        return real(*args)

    monkeypatch.setattr(analysis, "inverse_report", hangup_then_solve)
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN if ignored else signal.SIG_DFL)
    try:
        with pytest.raises(SystemExit) as done:
            main(["wrist", "ik", str(STUDIES / "wrist.toml"), "--posture", "10deg", "0deg"])
    finally:
        signal.signal(signal.SIGHUP, previous)
    _, err = capsys.readouterr()
    assert (done.value.code or 0) == code, err
    assert ("error: aborted (SIGHUP)" in err) == (not ignored)


# ------------------------------------------------------------------------- whole processes
def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # as from a terminal: a background job inherits 'ignore'


def _start(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ctedesign.cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=ENV, text=True, preexec_fn=_default_sigint)


def _wait_for(condition, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.02)


def _children(pid: int) -> set[int]:
    """Processes whose parent is ``pid``, read from /proc."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_after_gmsh_has_run_stops_the_curve_with_its_line(signum):
    """The printable spring's 3D root zones are meshed by gmsh first; the signal comes after."""
    process = _start("curve", STUDIES / "elbow_tpu_printable.toml")
    try:
        _wait_for(lambda: any("gmsh" in line for line in open(f"/proc/{process.pid}/maps")), 120, "gmsh to load")
        time.sleep(4.0)  # the first zone is meshed and built
        process.send_signal(signum)
        _, err = process.communicate(timeout=120)
    finally:
        process.kill()
    expected = "error: aborted" if signum == signal.SIGINT else f"error: aborted ({signal.Signals(signum).name})"
    assert process.returncode == 128 + signum, err
    assert err.strip().splitlines()[-1] == expected, err


@pytest.mark.slow
def test_sigterm_during_the_opencascade_import_is_an_abort_not_a_missing_opencascade(tmp_path):
    pytest.importorskip("OCP")
    process = _start("export", STUDIES / "elbow_abs.toml", "--step", tmp_path / "a.step")
    try:
        _wait_for(lambda: any("libTK" in line for line in open(f"/proc/{process.pid}/maps")), 120,
                  "OpenCascade to start loading")
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines() == ["error: aborted (SIGTERM)"]
    assert list(tmp_path.iterdir()) == []


def _global_optimisation(tmp_path) -> subprocess.Popen:
    process = _start("optimize", STUDIES / "optimize_thickness_abs.toml", "--method", "global", "--workers", "2",
                     "--out", tmp_path / "o.toml", "-q")
    _wait_for(lambda: len(_children(process.pid)) >= 3, 120, "the pool's two workers and its resource tracker")
    time.sleep(1.0)  # the workers have started on the population
    return process


@pytest.mark.slow
def test_sigterm_to_a_global_optimisation_stops_its_pool_at_once(tmp_path):
    process = _global_optimisation(tmp_path)
    workers = _children(process.pid)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines()[-1] == "error: aborted (SIGTERM)"
    _wait_for(lambda: not any(_alive(pid) for pid in workers), 5, "the pool's processes to end")
    assert not (tmp_path / "o.toml").exists()


@pytest.mark.slow
def test_kill_9_of_a_global_optimisation_leaves_no_process_after_5_s(tmp_path):
    process = _global_optimisation(tmp_path)
    workers = _children(process.pid)
    process.kill()
    process.communicate(timeout=60)
    _wait_for(lambda: not any(_alive(pid) for pid in workers), 5, "the pool's processes to end")
