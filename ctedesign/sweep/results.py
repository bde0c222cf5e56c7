"""Reading a sweep's results: the stored rows, the best points, the Pareto front, a point's study."""

import sqlite3
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import CtedesignError, StudyError
from ..study.cte import Study
from .points import _study_from_text
from .store import DATABASE_NAME, STORE_FORMAT, SweepStore


@dataclass(frozen=True)
class SweepResults:
    """The rows of a finished (or partial) sweep, by point id, with its study."""

    directory: Path
    study: Study
    parameters: tuple[str, ...]
    columns: tuple[str, ...]
    rows: tuple[dict, ...]
    point_count: int

    def column(self, name: str) -> np.ndarray:
        """Values of a numeric column as floats (NaN where NULL)."""
        return np.array([np.nan if r[name] is None else r[name] for r in self.rows], dtype=float)


def load_results(directory: str | Path) -> SweepResults:
    """Read ``DIR/sweep.sqlite`` (for reports; holds all rows in memory)."""
    directory = Path(directory)
    if not (directory / DATABASE_NAME).is_file():
        raise StudyError(f"{directory}: no sweep results ({DATABASE_NAME} not found)")
    store = SweepStore(directory, read_only=True)
    try:
        meta = store.meta()
        if meta.get("store_format") != STORE_FORMAT:
            raise StudyError(f"not a ctedesign sweep store of format {STORE_FORMAT}")
        study = _study_from_text(meta["study_text"], meta["study_name"])
        if study.sweep is None or [p.path for p in study.sweep.parameters] != meta["parameters"]:
            raise StudyError("the stored study's [sweep] parameters are not the store's columns")
        rows = tuple(store.checked_rows(meta))
        return SweepResults(directory=directory, study=study, parameters=tuple(meta["parameters"]),
                            columns=tuple(store.columns()), rows=rows, point_count=meta["point_count"])
    except CtedesignError as error:
        message = str(error)
        raise type(error)(message if message.startswith(str(store.path)) else f"{store.path}: {message}") from None
    except (sqlite3.Error, RecursionError) as error:
        raise StudyError(f"{store.path}: not a usable ctedesign sweep store ({str(error)[:200]})") from None
    finally:
        store.close()


def best_rows(results: SweepResults, column: str, top: int, ascending: bool = False) -> list[dict]:
    """The ``top`` computed points that pass first, then by ``column`` (largest first unless
    ``ascending``); points without a value in that column come last."""
    if column not in results.columns:
        raise StudyError(f"unknown column {column!r} (known: {', '.join(results.columns)})")
    ok = [r for r in results.rows if r["status"] == "ok"]
    sign = 1.0 if ascending else -1.0

    def key(row):
        value = row[column]
        if isinstance(value, str) or value is None:
            return (-(row["passed"] or 0), value is None, str(value))
        return (-(row["passed"] or 0), False, sign * value)

    return sorted(ok, key=key)[:top]


def pareto_front(maximise: np.ndarray, minimise: np.ndarray) -> np.ndarray:
    """Indices of the points not dominated in (largest ``maximise``, smallest ``minimise``),
    ordered by ``minimise``; NaN points are ignored."""
    finite = np.flatnonzero(np.isfinite(maximise) & np.isfinite(minimise))
    order = finite[np.lexsort((-maximise[finite], minimise[finite]))]
    front, best = [], -np.inf
    for index in order:
        if maximise[index] > best:
            front.append(index)
            best = maximise[index]
    return np.array(front, dtype=int)


def point_study(results: SweepResults, row: dict) -> Study:
    """The study of one stored point (to simulate its curve again)."""
    return results.study.with_values({p: row[p] for p in results.parameters})

