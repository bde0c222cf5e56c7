"""A sweep's worker processes end with it: finished, stopped (SIGTERM, Ctrl-C) or killed (SIGKILL)."""

import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from ctedesign.sweep.store import DATABASE_NAME

from .sweep_studies import GRID_64, write_study

#: seconds a subprocess sweep may take to store its first rows (imports included)
STARTUP_TIMEOUT_S = 60.0
#: after a SIGKILL the kernel kills the workers (parent-death signal); this is time to be scheduled
KILLED_WORKER_GRACE_S = 1.0


def _group(pgid: int) -> dict[int, str]:
    """Live (not zombie) processes of process group ``pgid``: pid -> command line."""
    found = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{entry}/cmdline", "rb") as handle:
                command = handle.read().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found[int(entry)] = command
    return found


def _stored(path) -> int:
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as connection:
            return connection.execute("SELECT COUNT(*) FROM points").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def _default_sigint():
    """Ctrl-C as from a terminal: a test run started in the background hands its children an
    inherited 'ignore' of SIGINT, which the CLI keeps."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("how", ["finished", "SIGTERM", pytest.param("SIGINT", marks=pytest.mark.slow),
                                 pytest.param("SIGKILL", marks=pytest.mark.slow)])
def test_no_worker_outlives_the_sweep_command(tmp_path, how):
    study = write_study(tmp_path, GRID_64)
    out = tmp_path / "out"
    # a session of its own: everything the sweep starts is in the process group pgid = its pid
    sweep = subprocess.Popen([sys.executable, "-m", "ctedesign.cli", "sweep", str(study), "--out", str(out),
                              "--jobs", "2"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             start_new_session=True, preexec_fn=_default_sigint)
    try:
        if how != "finished":
            deadline = time.monotonic() + STARTUP_TIMEOUT_S
            while _stored(out / DATABASE_NAME) < 4 and sweep.poll() is None and time.monotonic() < deadline:
                time.sleep(0.005)
            assert sweep.poll() is None, "the sweep ended before it could be stopped"
            workers = set(_group(sweep.pid)) - {sweep.pid}
            os.kill(sweep.pid, getattr(signal, how))
        code = sweep.wait(timeout=STARTUP_TIMEOUT_S)
        left = _group(sweep.pid)
        if how == "SIGKILL":
            deadline = time.monotonic() + KILLED_WORKER_GRACE_S
            while set(left) & workers and time.monotonic() < deadline:
                time.sleep(0.01)
                left = _group(sweep.pid)
            left = {pid: command for pid, command in left.items() if pid in workers}
            assert len(workers) >= 2
        stderr = sweep.stderr.read().decode()
        assert not left, f"{how} sweep left processes behind: {left}"
        expected = {"finished": 0, "SIGTERM": 143, "SIGINT": 130, "SIGKILL": -signal.SIGKILL}[how]
        assert code == expected, stderr
    finally:
        for pid in _group(sweep.pid):
            os.kill(pid, signal.SIGKILL)
        sweep.stderr.close()
