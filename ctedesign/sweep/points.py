"""The points of a sweep and the result row of one point.

The points come from the study's ``[sweep]`` table (:mod:`ctedesign.study.sweep_settings`), numbered
0, 1, ... in a fixed order (the point id). Each point is evaluated by :func:`evaluate_point`, a pure
function of (study, point) that never raises for a bad design: an invalid geometry or a solver
failure becomes a row with its status and reason.
"""

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import time
import tomllib
from typing import Iterator

import numpy as np

from ..errors import DesignError, SolverError, StudyError
from ..study.cte import Study, study_from_dict
from ..study.reading import MAX_STUDY_BYTES, parse_toml
from ..study.sweep_settings import SweepSettings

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

