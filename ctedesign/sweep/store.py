"""The store of a sweep: ``DIR/sweep.sqlite`` (WAL journal, one committed transaction per row) and its lock.

Resume is exact: the store records a hash of the study definition (the parsed TOML without its
``[study]`` name and description, so comments do not matter) and of the generated points; a rerun
with the same study skips the ids already stored, and a changed study is refused.
"""

import contextlib
import fcntl
import json
import math
import os
import sqlite3
import time
import urllib.parse
from pathlib import Path
from typing import Iterator

from .. import __version__
from ..errors import StoreError, StudyError
from ..study.cte import Study
from ..study.sweep_settings import MAX_SWEEP_POINTS
from .points import RESULT_COLUMNS, RESULT_NAMES, STATUSES, _digest, study_definition

DATABASE_NAME = "sweep.sqlite"
LOCK_NAME = "sweep.lock"
#: bump when the table layout changes; an older store is refused rather than misread
STORE_FORMAT = 1


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


class SweepStore:
    """``DIR/sweep.sqlite``: a ``meta`` key/value table and one ``points`` row per finished point."""

    def __init__(self, directory: str | Path, read_only: bool = False):
        """``read_only``: for reports; a store in a folder this process cannot write (where WAL
        cannot keep its shared-memory file) is opened immutable."""
        self.directory = Path(directory)
        self.path = self.directory / DATABASE_NAME
        if self.path.exists() and not self.path.is_file():
            raise StudyError(f"{self.path}: not a regular file (a sweep store is an SQLite file)")
        try:
            if read_only:
                self.connection = self._connect_read_only()
                return
            self.connection = sqlite3.connect(self.path, isolation_level=None)
            self.connection.execute("PRAGMA journal_mode=WAL")
            # with WAL, NORMAL keeps every committed row through a killed process (not a power cut)
            self.connection.execute("PRAGMA synchronous=NORMAL")
            self.connection.execute("PRAGMA busy_timeout=10000")
        except sqlite3.Error as error:
            if _storage_failure(error):
                raise StoreError(f"{self.path}: cannot open or create the sweep store ({error})") from None
            raise StudyError(f"{self.path}: not a usable ctedesign sweep store ({error})") from None

    def _connect_read_only(self) -> sqlite3.Connection:
        uri = f"file:{urllib.parse.quote(str(self.path.resolve()))}"
        writable = os.access(self.directory, os.W_OK) and os.access(self.path, os.W_OK)
        connection = sqlite3.connect(f"{uri}?{'mode=ro' if writable else 'immutable=1'}", uri=True,
                                     isolation_level=None)
        connection.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()  # fails here if unreadable
        return connection

    def close(self):
        self.connection.close()

    def meta(self) -> dict:
        """The stored meta values, {} for a new store; those of an existing store checked by
        :func:`_check_meta`."""
        try:
            tables = {r[0] for r in self.connection.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            if not tables:
                return {}
            if "meta" not in tables:
                raise StudyError(f"{self.path}: not a ctedesign sweep store (it has no meta table)")
            meta = {key: json.loads(value) for key, value in self.connection.execute("SELECT key, value FROM meta")}
        except (sqlite3.Error, ValueError, TypeError, RecursionError) as error:
            raise StudyError(f"{self.path}: not a ctedesign sweep store ({str(error)[:200]})") from None
        if meta.get("store_format") == STORE_FORMAT:
            _check_meta(meta, self.path)
        return meta

    def create(self, meta: dict, parameter_columns: list[tuple[str, str]]):
        """Create both tables and the meta values in one transaction (none of them on a full disk)."""
        columns = ["point_id INTEGER PRIMARY KEY"] + [f"{_quote(n)} {t}" for n, t in parameter_columns] + [
            f"{name} {kind}" for name, kind, _ in RESULT_COLUMNS]
        try:
            with self._transaction():
                self.connection.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
                self.connection.execute(f"CREATE TABLE points ({', '.join(columns)})")
                self.connection.executemany("INSERT INTO meta VALUES (?, ?)",
                                            [(k, json.dumps(v)) for k, v in meta.items()])
        except sqlite3.OperationalError as error:
            if not _storage_failure(error):
                raise
            raise StoreError(f"{self.path}: cannot create the sweep store ({error})") from None

    @contextlib.contextmanager
    def _transaction(self):
        self.connection.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self.connection.execute("ROLLBACK")
            raise
        self.connection.execute("COMMIT")

    def finished_ids(self) -> set[int]:
        try:
            return {r[0] for r in self.connection.execute("SELECT point_id FROM points")}
        except sqlite3.DatabaseError as error:
            raise StudyError(f"{self.path}: not a usable ctedesign sweep store ({str(error)[:200]})") from None

    def insert(self, row: dict):
        """Store one row in its own committed transaction; a point id stored twice is an error. A
        full disk is a StoreError (the rows stored before stay intact)."""
        names = list(row)
        try:
            self.connection.execute(f"INSERT INTO points ({', '.join(map(_quote, names))}) "
                                    f"VALUES ({', '.join('?' * len(names))})", [row[n] for n in names])
        except sqlite3.OperationalError as error:
            if not _storage_failure(error):
                raise
            stored = self.connection.execute("SELECT COUNT(*) FROM points").fetchone()[0]
            raise StoreError(f"{self.path}: cannot store point {row.get('point_id')} ({error}); the {stored} "
                             "points stored are intact: free space and run the sweep again to continue") from None

    def columns(self) -> list[str]:
        return [r[1] for r in self.connection.execute("PRAGMA table_info(points)")]

    def rows(self) -> Iterator[dict]:
        """Every stored row as {column: value}, by point id."""
        cursor = self.connection.execute("SELECT * FROM points ORDER BY point_id")
        names = [d[0] for d in cursor.description]
        for values in cursor:
            yield dict(zip(names, values))

    def checked_rows(self, meta: dict) -> list[dict]:
        """Every stored row (:meth:`rows`), refused unless the table has the result and parameter
        columns, at most ``point_count`` rows and each value of its column's kind (a store edited by
        hand or by another program)."""
        columns = self.columns()
        missing = [name for name in ("point_id", *meta["parameters"], *RESULT_NAMES) if name not in columns]
        if missing:
            raise StudyError(f"the points table has no column {missing[0]!r}")
        stored = self.connection.execute("SELECT COUNT(*) FROM points").fetchone()[0]
        if stored > meta["point_count"]:
            raise StudyError(f"{stored} stored points, more than the sweep's {meta['point_count']}")
        kinds = {name: kind.split()[0] for name, kind, _ in RESULT_COLUMNS}
        rows = []
        for row in self.rows():
            _check_row(row, kinds, meta)
            rows.append(row)
        return rows

    def status_counts(self) -> dict:
        counts = dict.fromkeys(STATUSES, 0)
        for status, count in self.connection.execute("SELECT status, COUNT(*) FROM points GROUP BY status"):
            if status not in counts:
                raise StudyError(f"{self.path}: not a usable ctedesign sweep store (a point's status is "
                                 f"{str(status)[:40]!r}, not one of {', '.join(STATUSES)})")
            counts[status] = count
        counts["passed"] = self.connection.execute("SELECT COUNT(*) FROM points WHERE passed = 1").fetchone()[0]
        return counts


#: Python types a stored value of each SQLite column kind may have (None: no value)
_KIND_TYPES = {"TEXT": (str,), "REAL": (int, float), "INTEGER": (int,)}
#: meta values a store must hold, with their types
_META_TYPES = {"study_name": str, "study_text": str, "definition": dict, "definition_sha256": str,
               "points_sha256": str, "point_count": int, "parameters": list}


def _check_meta(meta: dict, path: Path):
    """Refuse a store whose meta values are missing or of the wrong type (StudyError naming the key)."""
    for key, kind in _META_TYPES.items():
        if key not in meta:
            raise StudyError(f"{path}: not a usable ctedesign sweep store (no {key} in its meta table)")
        if isinstance(meta[key], bool) or not isinstance(meta[key], kind):
            raise StudyError(f"{path}: not a usable ctedesign sweep store (meta {key} is not a {kind.__name__})")
    if not 0 < meta["point_count"] <= MAX_SWEEP_POINTS:
        raise StudyError(f"{path}: not a usable ctedesign sweep store (meta point_count {meta['point_count']} "
                         f"is not 1 .. {MAX_SWEEP_POINTS})")
    if not meta["parameters"] or not all(isinstance(p, str) for p in meta["parameters"]):
        raise StudyError(f"{path}: not a usable ctedesign sweep store (meta parameters is not a list of paths)")


def _check_row(row: dict, kinds: dict, meta: dict):
    point_id = row["point_id"]
    if isinstance(point_id, bool) or not isinstance(point_id, int) or not 0 <= point_id < meta["point_count"]:
        raise StudyError(f"a stored point_id {str(point_id)[:40]!r} is not 0 .. {meta['point_count'] - 1}")
    if row["status"] not in STATUSES:
        raise StudyError(f"point {point_id}: status {str(row['status'])[:40]!r} is not one of {', '.join(STATUSES)}")
    for name, kind in kinds.items():
        value = row[name]
        if value is not None and (isinstance(value, bool) or not isinstance(value, _KIND_TYPES[kind])):
            raise StudyError(f"point {point_id}: {name} holds {type(value).__name__} data, not {kind}")
        if kind == "REAL" and value is not None and not math.isfinite(value):
            raise StudyError(f"point {point_id}: {name} is {value!r}, not a finite number")
    for name in meta["parameters"]:
        value = row[name]
        if value is None or isinstance(value, bytes) or (isinstance(value, float) and not math.isfinite(value)):
            raise StudyError(f"point {point_id}: parameter {name} holds {str(value)[:40]!r}")


def _storage_failure(error: sqlite3.Error) -> bool:
    """Whether SQLite failed for want of space or permission rather than a broken file."""
    text = str(error).lower()
    return any(words in text for words in ("disk is full", "disk i/o error", "readonly", "read-only",
                                           "unable to open"))


@contextlib.contextmanager
def _exclusive(directory: Path):
    """Hold ``DIR/sweep.lock`` so that two sweeps never write one store (released on any exit)."""
    try:
        handle = open(directory / LOCK_NAME, "w")
    except OSError as error:
        raise StudyError(f"{directory / LOCK_NAME}: cannot create the sweep lock ({error.strerror or error})") from None
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise StudyError(f"{directory}: another sweep is writing to this directory") from None
        yield


def _flatten(data, prefix="") -> dict:
    if isinstance(data, dict):
        out = {}
        for key, value in data.items():
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    return {prefix.rstrip("."): data}


def _open_store(directory: Path, study: Study, points_hash: str) -> SweepStore:
    """Open the store for this study: create it, or check that it holds this very sweep."""
    definition = study_definition(study)
    store = SweepStore(directory)
    meta = store.meta()
    if not meta:
        settings = study.sweep
        parameter_columns = [(p.path, {"material.name": "TEXT", "cte.beams": "INTEGER"}.get(p.path, "REAL"))
                             for p in settings.parameters]
        store.create({
            "store_format": STORE_FORMAT, "ctedesign_version": __version__, "study_name": study.name,
            "study_text": study.source_text, "definition": definition,
            "definition_sha256": _digest(definition), "points_sha256": points_hash,
            "point_count": settings.point_count, "parameters": [p.path for p in settings.parameters],
            "created_unix_s": time.time()}, parameter_columns)
        return store
    try:
        if meta.get("store_format") != STORE_FORMAT:
            raise StudyError(f"{store.path}: store format {str(meta.get('store_format'))[:40]} is not {STORE_FORMAT} "
                             "(written by another ctedesign version); sweep into a new --out directory")
        if meta["definition_sha256"] != _digest(definition):
            try:
                old = _flatten(meta["definition"])
            except RecursionError:
                raise StudyError(f"{store.path}: not a usable ctedesign sweep store (its definition nests too deep)") from None
            new = _flatten(definition)
            changed = sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
            raise StudyError(f"{directory} holds a sweep of a different study ({', '.join(changed[:4])}"
                             f"{', ...' if len(changed) > 4 else ''} changed since); refusing to mix results: "
                             f"use another --out directory or delete {store.path}")
        if meta["points_sha256"] != points_hash:
            raise StudyError(f"{directory}: the same study generates different points here (another SciPy "
                             "sampler?); refusing to mix results: use another --out directory")
        columns = store.columns()
        missing = [n for n in ("point_id", *(p.path for p in study.sweep.parameters), *RESULT_NAMES) if n not in columns]
        if missing:
            raise StudyError(f"{store.path}: not a usable ctedesign sweep store (no column {missing[0]!r})")
    except BaseException:
        store.close()
        raise
    return store

