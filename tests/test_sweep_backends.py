"""Sweep backends: the same rows in this process, in 2 local processes and on a Dask cluster; a
sweep killed with SIGKILL resumes to every point exactly once; a killed Dask worker loses nothing."""

import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from ctedesign.cli import main
from ctedesign.sweep.runners import local_cluster, run_sweep
from ctedesign.sweep.store import DATABASE_NAME

from .sweep_studies import GRID_12, GRID_64, load, stored_rows, write_study

#: seconds a subprocess sweep may take to store its first rows (imports included)
STARTUP_TIMEOUT_S = 60.0
#: seconds the workers of a killed sweep may take to notice and exit (they poll every 0.5 s)
WORKER_EXIT_TIMEOUT_S = 5.0


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("sweeps")


@pytest.fixture(scope="module")
def reference_12(folder):
    """GRID_12 computed point after point in this process (--jobs 1)."""
    result = run_sweep(load(folder, GRID_12, name="grid12.toml"), folder / "reference12", jobs=1)
    assert result.complete and result.computed == 12
    return stored_rows(folder / "reference12")


@pytest.fixture(scope="module")
def reference_64(folder):
    run_sweep(load(folder, GRID_64, name="grid64.toml"), folder / "reference64", jobs=1)
    return stored_rows(folder / "reference64")


@pytest.fixture(scope="module")
def cluster():
    """A 2-worker LocalCluster of processes on 127.0.0.1, started and stopped by the tests."""
    with local_cluster(2) as local:
        yield local


def test_two_local_processes_give_the_same_rows(folder, reference_12):
    result = run_sweep(load(folder, GRID_12, name="grid12.toml"), folder / "jobs2", jobs=2)
    assert result.backend == "2 local processes" and result.computed == 12
    assert stored_rows(folder / "jobs2") == reference_12  # exact, every column but the timing


def test_a_dask_cluster_gives_the_same_rows(folder, reference_12, cluster):
    result = run_sweep(load(folder, GRID_12, name="grid12.toml"), folder / "dask", scheduler=cluster.scheduler_address)
    assert result.backend.startswith("dask tcp://127.0.0.1:") and result.computed == 12
    assert stored_rows(folder / "dask") == reference_12


def test_scheduler_local_starts_and_stops_its_own_cluster(capsys, folder, reference_12):
    study = write_study(folder, GRID_12, name="grid12.toml")
    with pytest.raises(SystemExit) as done:
        main(["sweep", str(study), "--out", str(folder / "dask_local"), "--scheduler", "local", "--jobs", "2"])
    out, err = capsys.readouterr()
    assert done.value.code == 0, err
    assert "computed now on dask local" in out
    assert stored_rows(folder / "dask_local") == reference_12


def _stored_count(path) -> int:
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as connection:
            return connection.execute("SELECT COUNT(*) FROM points").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet
        return 0


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as handle:
        return [int(c) for c in handle.read().split()]


def _command_line(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as handle:
            return handle.read().replace(b"\0", b" ").decode(errors="replace").strip()
    except FileNotFoundError:
        return f"{pid} (gone)"


def _running(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_sigkill_part_way_then_resume_stores_every_point_exactly_once(capsys, folder, reference_64):
    study = write_study(folder, GRID_64, name="grid64.toml")
    out = folder / "killed"
    sweep = subprocess.Popen([sys.executable, "-m", "ctedesign.cli", "sweep", str(study), "--out", str(out),
                              "--jobs", "2"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while _stored_count(out / DATABASE_NAME) < 10 and time.monotonic() < deadline and sweep.poll() is None:
        time.sleep(0.005)
    workers = _children(sweep.pid)
    os.kill(sweep.pid, signal.SIGKILL)
    assert sweep.wait(timeout=10) == -signal.SIGKILL
    with sqlite3.connect(out / DATABASE_NAME) as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        survived = [r[0] for r in connection.execute("SELECT point_id FROM points ORDER BY point_id")]
    assert 10 <= len(survived) < 64, "the sweep was not killed part-way"
    assert stored_rows(out) == [reference_64[i] for i in survived]  # whole rows, equal to --jobs 1
    deadline = time.monotonic() + WORKER_EXIT_TIMEOUT_S
    while any(map(_running, workers)) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = [_command_line(pid) for pid in workers if _running(pid)]
    assert len(workers) >= 2 and not left, f"the killed sweep left processes behind: {left}"

    with pytest.raises(SystemExit) as done:
        main(["sweep", str(study), "--out", str(out), "--resume", "--jobs", "1"])
    stdout, err = capsys.readouterr()
    assert done.value.code == 0, err
    assert f"({64 - len(survived)} computed now" in stdout and f"{len(survived)} already stored" in stdout
    with sqlite3.connect(out / DATABASE_NAME) as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        ids = [r[0] for r in connection.execute("SELECT point_id FROM points")]
    assert sorted(ids) == list(range(64))  # every point, exactly once
    assert stored_rows(out) == reference_64  # and no row differs from an uninterrupted sweep


def test_a_dask_worker_killed_mid_sweep_loses_no_point(folder, reference_64, cluster):
    from distributed import Client

    with Client(cluster.scheduler_address) as client:
        pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    killed_at = []

    def kill_once(done, total):
        if done == 8 and not killed_at:
            os.kill(victim, signal.SIGKILL)
            killed_at.append(done)

    result = run_sweep(load(folder, GRID_64, name="grid64.toml"), folder / "dask_killed",
                       scheduler=cluster.scheduler_address, progress=kill_once)
    assert killed_at == [8] and result.computed == 64 and result.complete
    assert stored_rows(folder / "dask_killed") == reference_64
    with Client(cluster.scheduler_address) as client:
        assert victim not in client.run(os.getpid).values()
