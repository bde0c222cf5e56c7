"""Parameter sweeps of a study: every point simulated, fitted and checked, results in SQLite.

The points come from the study's ``[sweep]`` table (:mod:`ctedesign.study.sweep_settings`), numbered
0, 1, ... in a fixed order (the point id). Each point is evaluated by :func:`evaluate_point`, a pure
function of (study, point) that never raises for a bad design: an invalid geometry or a solver
failure becomes a row with its status and reason. Points run in this process (``jobs=1``), in
local worker processes, or on a dask.distributed cluster; whichever runs them, the main process
alone writes each row to ``DIR/sweep.sqlite`` as soon as it arrives, one committed transaction per
row (WAL journal), so a sweep killed at any moment keeps every finished row intact.

Resume is exact: the store records a hash of the study definition (the parsed TOML without its
``[study]`` name and description, so comments do not matter) and of the generated points; a rerun
with the same study skips the ids already stored, and a changed study is refused. Nothing is held
per point but the set of finished ids, so memory stays flat in the number of points.
"""

import concurrent.futures
import contextlib
import dataclasses
import fcntl
import functools
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import sqlite3
import time
import tomllib
import urllib.parse
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from .. import __version__
from ..errors import CtedesignError, DesignError, SolverError, StoreError, StudyError
from ..processes import bind_to_parent, stop_resource_tracker
from ..study.cte import MAX_STUDY_BYTES, Study, parse_toml, study_from_dict
from ..study.optimize_settings import MAX_WORKERS
from ..study.sweep_settings import MAX_SWEEP_POINTS, SweepSettings

DATABASE_NAME = "sweep.sqlite"
LOCK_NAME = "sweep.lock"
#: bump when the table layout changes; an older store is refused rather than misread
STORE_FORMAT = 1
#: tasks kept in flight per worker, so that workers never wait for the next point
TASKS_IN_FLIGHT_PER_WORKER = 4
#: points per dask task: a 20 ms point is too short a task for the scheduler (each costs about a
#: millisecond of its time); 8 make a task of about 0.2 s
DASK_POINTS_PER_TASK = 8
#: how long to try to reach a dask scheduler given by address (s)
SCHEDULER_CONNECT_TIMEOUT_S = 10

#: status of a point: computed, geometrically invalid/unprintable, or failed (solver, fit, ...)
STATUSES = ("ok", "invalid", "failed")

#: result columns of each row after the point id and the swept paths: (name, SQL type, meaning)
RESULT_COLUMNS = (
    ("status", "TEXT NOT NULL", "ok, invalid (geometry/printability) or failed (solver, fit)"),
    ("error", "TEXT", "why the point is invalid or failed"),
    ("torque_clockwise_end_Nmm", "REAL", "spring torque at analysis.min_angle"),
    ("torque_counterclockwise_end_Nmm", "REAL", "spring torque at analysis.max_angle"),
    ("stiffness_clockwise_end_Nmm_per_rad", "REAL", "tangent stiffness at analysis.min_angle"),
    ("stiffness_counterclockwise_end_Nmm_per_rad", "REAL", "tangent stiffness at analysis.max_angle"),
    ("stiffness_min_Nmm_per_rad", "REAL", "smallest tangent stiffness over the range (k_min)"),
    ("stiffness_max_Nmm_per_rad", "REAL", "largest tangent stiffness over the range (k_max)"),
    ("stiffness_span_Nmm_per_rad", "REAL", "k_max - k_min"),
    ("working_direction", "TEXT", "stiffening direction the fit measures e in"),
    ("a1_Nmm_per_rad", "REAL", "quadratic fit psi = a2 e^2 + a1 e"),
    ("a2_Nmm_per_rad2", "REAL", "quadratic fit psi = a2 e^2 + a1 e"),
    ("fit_residual_rms_Nmm", "REAL", "RMS residual of the fit"),
    ("peak_stress_MPa", "REAL", "largest peak stress over the range"),
    ("allowed_stress_MPa", "REAL", "stress limit / requirements.stress_safety_factor"),
    ("stress_margin_MPa", "REAL", "allowed - peak stress over the whole range (> 0: room to spare)"),
    ("joint_stress_margin_MPa", "REAL", "allowed - peak stress at the joint's needed settings ([requirements] only)"),
    ("joint_stiffness_low_Nmm_per_rad", "REAL", "reachable joint stiffness, low end ([requirements] only)"),
    ("joint_stiffness_high_Nmm_per_rad", "REAL", "reachable joint stiffness, high end ([requirements] only)"),
    ("in_validity_domain", "INTEGER", "1: the design lies in the beam model's validity domain"),
    ("validity", "TEXT", "the validity conditions the design breaks, with their numbers"),
    ("printable", "INTEGER", "1: the exported outline meets the [print] limits (the rule export applies)"),
    ("printability", "TEXT", "the printability limits the exported outline breaks"),
    ("failed_checks", "TEXT", "requirements not met, '; '-separated ([requirements] only)"),
    ("passed", "INTEGER", "1: every requirement met, inside the validity domain and printable "
                          "(no [requirements]: peak stress <= allowed, valid and printable)"),
    ("elapsed_s", "REAL", "wall time of this point in its worker"),
)
RESULT_NAMES = tuple(name for name, _, _ in RESULT_COLUMNS)
#: columns that depend on the machine, not on the design: left out when comparing runs
TIMING_COLUMNS = ("elapsed_s",)

ProgressCallback = Callable[[int, int], None]


# --- points ---------------------------------------------------------------------------------------

def iter_points(settings: SweepSettings) -> Iterator[tuple[int, dict]]:
    """(point id, {path: value}) of every point, in id order; generated lazily for grids."""
    grid = settings.grid
    combinations = itertools.product(*(p.values for p in grid))
    if not settings.sampled:
        for point_id, combination in enumerate(combinations):
            yield point_id, dict(zip((p.path for p in grid), combination))
        return
    samples = _samples(settings)
    point_id = 0
    for combination in combinations:
        for row in samples:
            values = dict(zip((p.path for p in grid), combination))
            values.update({p.path: float(v) for p, v in zip(settings.sampled, row)})
            yield point_id, {p.path: values[p.path] for p in settings.parameters}
            point_id += 1


def _samples(settings: SweepSettings) -> np.ndarray:
    """(samples, sampled parameters) array in physical units, seeded."""
    from scipy.stats import qmc

    dimension = len(settings.sampled)
    if settings.method == "sobol":
        unit = qmc.Sobol(dimension, scramble=True, rng=settings.seed).random_base2(int(math.log2(settings.samples)))
    else:
        unit = qmc.LatinHypercube(dimension, rng=settings.seed).random(settings.samples)
    low, high = np.array([p.bounds for p in settings.sampled]).T
    return qmc.scale(unit, low, high)


def study_definition(study: Study) -> dict:
    """What the results depend on: the study's parsed TOML without the ``[study]`` table."""
    if not study.source_text:
        raise StudyError("a sweep needs a study loaded from a file (its text is stored with the results)")
    if _study_from_text(study.source_text, study.name) != study:
        raise StudyError("the study differs from its file (overridden after loading?); a sweep runs a study "
                         "file as written, so that its results can be resumed and reproduced")
    definition = tomllib.loads(study.source_text)
    definition.pop("study", None)
    return definition


def _digest(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, allow_nan=False).encode()).hexdigest()


def points_digest(settings: SweepSettings) -> str:
    """SHA-256 over the generated points (catches a sampler that changed between versions)."""
    digest = hashlib.sha256()
    for point in iter_points(settings):
        digest.update(json.dumps(point, sort_keys=True).encode())
    return digest.hexdigest()


# --- one point ------------------------------------------------------------------------------------

def evaluate_point(study: Study, point_id: int, values: dict) -> dict:
    """The result row of one point: simulate, fit, check; never raises for a bad design."""
    from ..mechanics.fitting import fit_curve
    from ..geometry.printability import check_printability
    from ..elbow.validation import validate_study

    start = time.perf_counter()
    row = {"point_id": point_id, **values, **dict.fromkeys(RESULT_NAMES)}
    try:
        candidate = study.with_values(values)
        curve = candidate.torque_curve()
        if not curve.all_converged:
            raise SolverError(curve.failures[0])
        stiffness = curve.stiffness_Nmm_per_rad
        fit = fit_curve(curve)
        requirements = candidate.requirements
        allowed = candidate.material.stress_limit_MPa / (requirements.stress_safety_factor if requirements else 1.0)
        peak = curve.peak_stress_MPa()
        row.update(
            torque_clockwise_end_Nmm=curve.torque_Nmm[0], torque_counterclockwise_end_Nmm=curve.torque_Nmm[-1],
            stiffness_clockwise_end_Nmm_per_rad=stiffness[0], stiffness_counterclockwise_end_Nmm_per_rad=stiffness[-1],
            stiffness_min_Nmm_per_rad=np.min(stiffness), stiffness_max_Nmm_per_rad=np.max(stiffness),
            stiffness_span_Nmm_per_rad=np.max(stiffness) - np.min(stiffness),
            working_direction="clockwise" if fit.direction < 0 else "counterclockwise",
            a1_Nmm_per_rad=fit.a1_Nmm_per_rad, a2_Nmm_per_rad2=fit.a2_Nmm_per_rad2,
            fit_residual_rms_Nmm=fit.residual_rms_Nmm, peak_stress_MPa=peak, allowed_stress_MPa=allowed,
            stress_margin_MPa=allowed - peak, in_validity_domain=curve.validity.inside,
            validity="; ".join(c.text() for c in curve.validity.failed) or None)
        printability = check_printability(candidate.cte, candidate.export, sizes=False, margin=False)
        row.update(printable=printability.printable, printability="; ".join(printability.problems) or None)
        if requirements is None:
            row["passed"] = peak <= allowed and curve.validity.inside and printability.printable
        else:
            result = validate_study(candidate, curve=curve, printability=printability)
            reachable = result.reachable_stiffness_Nmm_per_rad or (None, None)
            stress_checks = [c.margin for c in result.checks if c.name.startswith("peak CTE stress")]
            row.update(joint_stiffness_low_Nmm_per_rad=reachable[0], joint_stiffness_high_Nmm_per_rad=reachable[1],
                       joint_stress_margin_MPa=stress_checks[0] if stress_checks else None,
                       failed_checks="; ".join(c.name for c in result.checks if not c.passed),
                       passed=result.passed)
        row["status"] = "ok"
    except (DesignError, StudyError) as error:
        row.update(status="invalid", error=str(error))
    except SolverError as error:
        row.update(status="failed", error=str(error))
    except Exception as error:  # a bug or an unforeseen case must not stop 20,000 other points
        row.update(status="failed", error=f"unexpected {type(error).__name__}: {error}")
    row["elapsed_s"] = time.perf_counter() - start
    return {key: _plain(value) for key, value in row.items()}


def _plain(value):
    """SQLite-ready: numpy scalars to Python, NaN to NULL, booleans to 0/1."""
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def swept_reduced_zones(study: Study):
    """With ``[sweep] root_zones = "reduced"``: the reduced root zones of the study over the box of
    its swept values (:meth:`Study.reduced_root_zones`), else None."""
    if study.sweep.root_zones != "reduced":
        return None
    bounds = {p.path: p.bounds if p.sampled else (min(p.values), max(p.values)) for p in study.sweep.parameters}
    return study.reduced_root_zones(bounds)


class _StudyEvaluator:
    """Picklable ``(point_id, values) -> row`` for one study, its continuum root zones from the
    reduced model ``zones`` when given. It pickles as the study's text (about 2 kB instead of the
    design's cached geometry), parsed once per worker process, and the reduced model."""

    def __init__(self, study: Study, zones=None):
        self.study = study
        self.zones = zones

    def __call__(self, point_id: int, values: dict) -> dict:
        if self.zones is None:
            return evaluate_point(self.study, point_id, values)
        from ..continuum.root_zones import using_reduced_zones  # FE libraries only for continuum roots

        with using_reduced_zones(self.zones):
            return evaluate_point(self.study, point_id, values)

    def __reduce__(self):
        return _evaluator_from_text, (self.study.source_text, self.study.name, self.zones)


def _evaluator_from_text(text: str, name: str, zones=None) -> _StudyEvaluator:
    return _StudyEvaluator(_parsed_study(text, name), zones)


@functools.lru_cache(maxsize=4)
def _parsed_study(text: str, name: str) -> Study:
    return _study_from_text(text, name)


def _study_from_text(text: str, name: str) -> Study:
    """The study a store holds, read by the bounds of a study file (size, nesting, numbers)."""
    if len(text.encode("utf-8", "surrogatepass")) > MAX_STUDY_BYTES:
        raise StudyError(f"the stored study is larger than a study may be ({MAX_STUDY_BYTES} bytes)")
    return dataclasses.replace(study_from_dict(parse_toml(text, "the stored study"), name), source_text=text)


# --- the store ------------------------------------------------------------------------------------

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


# --- running --------------------------------------------------------------------------------------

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


# --- reading results ------------------------------------------------------------------------------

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
