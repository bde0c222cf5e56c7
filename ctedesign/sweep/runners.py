"""Running a sweep: in this process (``jobs=1``), in local worker processes, or on a
dask.distributed cluster. Whichever runs the points, the main process alone writes each row to the
store as soon as it arrives, so a sweep killed at any moment keeps every finished row intact. Nothing
is held per point but the set of finished ids, so memory stays flat in the number of points.
"""

import concurrent.futures
import contextlib
import itertools
import math
import multiprocessing
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from ..errors import SolverError, StudyError
from ..processes import bind_to_parent, stop_resource_tracker
from ..study.cte import Study
from ..study.optimize_settings import MAX_WORKERS
from .points import (STATUSES, _digest, _StudyEvaluator, iter_points, points_digest, study_definition,
                     swept_reduced_zones)
from .store import DATABASE_NAME, _exclusive, _open_store

#: tasks kept in flight per worker, so that workers never wait for the next point
TASKS_IN_FLIGHT_PER_WORKER = 4
#: points per dask task: a 20 ms point is too short a task for the scheduler (each costs about a
#: millisecond of its time); 8 make a task of about 0.2 s
DASK_POINTS_PER_TASK = 8
#: how long to try to reach a dask scheduler given by address (s)
SCHEDULER_CONNECT_TIMEOUT_S = 10


ProgressCallback = Callable[[int, int], None]


@dataclass(frozen=True)
class SweepRun:
    """What one run of a sweep did. Counts of the whole store after the run."""

    directory: Path
    study_name: str
    total: int
    skipped: int
    computed: int
    counts: dict
    wall_time_s: float
    backend: str

    @property
    def complete(self) -> bool:
        return sum(self.counts[s] for s in STATUSES) == self.total

    @property
    def rate_points_per_s(self) -> float:
        return self.computed / self.wall_time_s if self.wall_time_s > 0 else math.nan


def default_jobs() -> int:
    """Cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_sweep(study: Study, directory: str | Path, jobs: int | None = None, scheduler: str | None = None,
              resume: bool = False, progress: ProgressCallback | None = None) -> SweepRun:
    """Run (or continue) the study's sweep into ``directory``.

    Args:
        jobs: worker processes (default: all cores); 1 runs in this process. With ``scheduler``
            "local", the LocalCluster's workers.
        scheduler: None for local processes, "local" for a dask LocalCluster on 127.0.0.1, else
            the address of a dask.distributed scheduler.
        resume: require an existing store (a store of the same study is always continued).
        progress: ``progress(done, total)`` after every stored point (done counts earlier runs).
    """
    if study.sweep is None:
        raise StudyError("the study has no [sweep] table")
    if jobs is not None and not 1 <= jobs <= MAX_WORKERS:
        raise StudyError(f"jobs must be 1 .. {MAX_WORKERS}, got {jobs}")
    directory = Path(directory)
    if resume and not (directory / DATABASE_NAME).is_file():
        raise StudyError(f"{directory}: no sweep to resume (no {DATABASE_NAME})")
    try:
        directory.mkdir(exist_ok=True)
    except OSError as error:
        raise StudyError(f"cannot create {directory}: {error.strerror or error}") from None
    settings = study.sweep
    total = settings.point_count
    start = time.perf_counter()
    with _exclusive(directory):
        store = _open_store(directory, study, points_digest(settings))
        try:
            finished = store.finished_ids()
            if not all(isinstance(i, int) and not isinstance(i, bool) and 0 <= i < total for i in finished):
                raise StudyError(f"{store.path}: not a usable ctedesign sweep store (its point ids are not "
                                 f"0 .. {total - 1})")
            skipped = len(finished)
            pending = ((i, v) for i, v in iter_points(settings) if i not in finished)
            if progress:
                progress(skipped, total)
            done = skipped
            zones = swept_reduced_zones(study) if skipped < total else None
            evaluator = _StudyEvaluator(study, zones)
            if scheduler is None and (jobs or default_jobs()) == 1:
                backend, rows = "this process", (evaluator(i, v) for i, v in pending)
            elif scheduler is None:
                backend, rows = f"{jobs or default_jobs()} local processes", _local_rows(evaluator, pending, jobs)
            else:
                key_prefix = f"ctedesign-{_digest(study_definition(study))[:16]}"
                backend, rows = f"dask {scheduler}", _dask_rows(evaluator, pending, scheduler, jobs, key_prefix)
            with contextlib.closing(rows):  # stops the workers on any error or interrupt
                for row in rows:
                    store.insert(row)
                    done += 1
                    if progress:
                        progress(done, total)
            counts = store.status_counts()
        finally:
            store.close()
    return SweepRun(directory=directory, study_name=study.name, total=total, skipped=skipped,
                    computed=done - skipped, counts=counts, wall_time_s=time.perf_counter() - start,
                    backend=backend)


def _local_rows(evaluator: _StudyEvaluator, pending, jobs: int | None) -> Iterator[dict]:
    """Rows as they complete in a pool of spawned processes, a bounded number in flight."""
    workers = jobs or default_jobs()
    context = multiprocessing.get_context("spawn")
    pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=context, initializer=_set_worker_evaluator,
                                                  initargs=(evaluator, os.getpid()))
    in_flight = set()

    def completed():
        nonlocal in_flight
        finished, in_flight = concurrent.futures.wait(in_flight, return_when=concurrent.futures.FIRST_COMPLETED)
        return [_worker_result(future) for future in finished]

    try:
        for point_id, values in pending:
            in_flight.add(pool.submit(_evaluate_in_worker, point_id, values))
            if len(in_flight) >= TASKS_IN_FLIGHT_PER_WORKER * workers:
                yield from completed()
        while in_flight:
            yield from completed()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)  # joins the workers
        del pool
        stop_resource_tracker()


def _worker_result(future) -> dict:
    try:
        return future.result()
    except concurrent.futures.process.BrokenProcessPool as error:
        raise SolverError(f"a sweep worker process died ({error}); the finished points are stored: "
                          "run the sweep again to continue") from None


_worker_evaluator: _StudyEvaluator | None = None


def _set_worker_evaluator(evaluator: _StudyEvaluator, parent: int):
    """Initialise a pool worker: keep the evaluator, and end with the sweep's process ``parent``
    (:func:`ctedesign.processes.bind_to_parent`)."""
    global _worker_evaluator
    _worker_evaluator = evaluator
    bind_to_parent(parent)


def _evaluate_in_worker(point_id: int, values: dict) -> dict:
    return _worker_evaluator(point_id, values)


def local_cluster(workers: int | None = None):
    """A dask LocalCluster of single-threaded worker processes bound to 127.0.0.1 only, without
    dashboard (its HTTP health routes on a free port, not 8787); a context manager."""
    import logging

    from distributed import LocalCluster

    return LocalCluster(n_workers=workers or default_jobs(), threads_per_worker=1, processes=True,
                        host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR, preload=["ctedesign.processes"],
                        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})


@contextlib.contextmanager
def dask_client(scheduler: str, workers: int | None = None):
    """A dask.distributed Client: on a new :func:`local_cluster` for "local", else connected to
    the scheduler at that address."""
    from distributed import Client

    if scheduler != "local":
        try:
            client = Client(scheduler, timeout=SCHEDULER_CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as error:
            raise StudyError(f"--scheduler {scheduler}: cannot connect ({error})") from None
        with client:
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


def _dask_rows(evaluator: _StudyEvaluator, pending, scheduler: str, jobs: int | None,
               key_prefix: str) -> Iterator[dict]:
    """Rows as they complete on a dask cluster, DASK_POINTS_PER_TASK points per task. The
    scheduler reruns the tasks of a worker that dies; a task that kills its workers again and
    again (KilledWorker) stops the run, with the finished points stored. The evaluator travels
    with each task (a few kB), so no data lives only on a worker that may die."""
    from distributed import as_completed

    batches = iter(lambda: list(itertools.islice(pending, DASK_POINTS_PER_TASK)), [])
    with dask_client(scheduler, jobs) as client:
        workers = max(1, sum(client.nthreads().values()))

        def submit(batch):
            ids = [point_id for point_id, _ in batch]
            return client.submit(_evaluate_batch, evaluator, batch, pure=False,
                                 key=f"{key_prefix}-{ids[0]}-{_digest(ids)[:8]}")

        futures = as_completed([submit(b) for b in itertools.islice(batches, TASKS_IN_FLIGHT_PER_WORKER * workers)])
        for future in futures:
            try:
                rows = future.result()
            except Exception as error:
                raise SolverError(f"dask could not compute {future.key}: {type(error).__name__}: {error}; "
                                  "the finished points are stored: run the sweep again to continue") from None
            future.release()
            yield from rows
            for batch in itertools.islice(batches, 1):
                futures.add(submit(batch))


def _evaluate_batch(evaluator: _StudyEvaluator, batch: list) -> list[dict]:
    return [evaluator(point_id, values) for point_id, values in batch]

