"""Design optimisation (SciPy) of a CTE over thickness, width and interior control points, or of a
wrist transmission over its ``transmission.<field>`` parameters (:mod:`ctedesign.optimize.wrist`).

The machinery is shared: a :class:`DesignProblem` scales the study's ``[optimize.variables]`` to
[0, 1] inside their bounds and turns a candidate into an :class:`Evaluation` (objective to minimise,
constraints feasible when >= 0, metrics); :func:`optimize_study` runs SLSQP or differential evolution
on whichever problem the study describes (:func:`problem_for`) and returns one
:class:`OptimizationResult`. The problems are :class:`ctedesign.optimize.cte.CTEProblem` and
:class:`ctedesign.optimize.wrist.WristProblem`.

A candidate that is geometrically invalid or unprintable (the CTEDesign checks) or whose curve does
not converge (for the wrist: whose transmission cannot be built) is infeasible with constraint
``validity`` = -1. ``local`` is SLSQP with
finite-difference gradients; ``global`` is differential evolution (seeded, optional worker
processes) on a penalised objective, polished by SLSQP from its best feasible point.
"""

import math
import multiprocessing
import os
import signal
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import differential_evolution, minimize

from ..errors import CtedesignError, StudyError
from ..processes import bind_to_parent, stop_resource_tracker
from ..units import finite_or_none

#: constraint value below which a constraint counts as active at the solution
ACTIVE_TOLERANCE = 1e-3
#: a constraint counts as satisfied down to this (relative) violation
FEASIBILITY_TOLERANCE = 1e-6
#: the stress and design-check constraints keep this relative distance from their limits, so that a
#: design at an active constraint still passes `validate` after the solver's own feasibility tolerance
CONSTRAINT_MARGIN = 1e-5
#: target_coefficients and target_curve: the target counts as met when every relative error
#: (for a curve, the RMS over the largest target torque) is at most this
TARGET_TOLERANCE = 0.01
#: finite-difference step of SLSQP in the scaled [0, 1] variables
GRADIENT_STEP = 1e-4
#: weight of squared constraint violations in the penalised objective of the global method
PENALTY_WEIGHT = 1e3
#: objective of an invalid candidate in the global method
INVALID_PENALTY = 1e6


@dataclass
class Evaluation:
    """One candidate: its design values, objective (lower is better), constraints (>= 0 is
    feasible) and the numbers a designer reads (``metrics``)."""

    values: dict
    objective: float
    constraints: dict
    metrics: dict
    error: str | None = None

    @property
    def violation(self) -> float:
        return float(sum(max(0.0, -g) for g in self.constraints.values()))

    @property
    def feasible(self) -> bool:
        return self.error is None and all(g >= -FEASIBILITY_TOLERANCE for g in self.constraints.values())

    def to_dict(self) -> dict:
        return {"values": self.values, "objective": finite_or_none(self.objective), "constraints": self.constraints,
                "metrics": self.metrics, "feasible": self.feasible, "error": self.error}


class DesignProblem:
    """Picklable evaluation of candidate designs of one study (ship it to worker processes).

    The study must offer ``optimize`` (OptimizeSettings), ``value(path)`` and ``with_values(dict)``;
    subclasses implement :meth:`score` (an Evaluation of a candidate study) and :meth:`curve` (what
    the before/after plot draws)."""

    def __init__(self, study):
        if study.optimize is None:
            raise StudyError("the study has no [optimize] table")
        self.study = study
        self.settings = study.optimize
        self.paths = list(self.settings.bounds)
        self.lower = np.array([self.settings.bounds[p][0] for p in self.paths])
        self.upper = np.array([self.settings.bounds[p][1] for p in self.paths])
        start = np.array([study.value(p) for p in self.paths])
        outside = [p for p, v, lo, hi in zip(self.paths, start, self.lower, self.upper) if not lo <= v <= hi]
        if outside:
            raise StudyError(f"optimize.variables: the study's own value of {outside[0]} lies outside its bounds")
        self.start = self.scaled(dict(zip(self.paths, start)))

    def values(self, scaled) -> dict:
        """Design path -> physical value for a point of the scaled [0, 1] box."""
        physical = self.lower + np.clip(scaled, 0.0, 1.0) * (self.upper - self.lower)
        return {p: float(v) for p, v in zip(self.paths, physical)}

    def scaled(self, values: dict) -> np.ndarray:
        """The scaled point of design values (inverse of :meth:`values`)."""
        return (np.array([values[p] for p in self.paths]) - self.lower) / (self.upper - self.lower)

    def evaluate(self, scaled) -> Evaluation:
        values = self.values(scaled)
        try:
            return self.score(values, self.study.with_values(values))
        except CtedesignError as error:
            return Evaluation(values, math.inf, {"validity": -1.0}, {}, error=str(error))

    def score(self, values: dict, candidate) -> Evaluation:
        raise NotImplementedError

    def curve(self, study):
        raise NotImplementedError

    def caveats(self, study, curve) -> list[str]:
        """What a design breaks that a designer must hear even where no constraint enforces it
        (``curve``: the design's :meth:`curve`)."""
        return []

    def mesh_check(self, study, best: Evaluation) -> dict | None:
        """The ``best`` design (``study``) scored again on a refined mesh: ``elements``,
        ``refined_elements``, ``constraints`` (name -> margin there) and ``changed`` (constraints
        the refined mesh turns from held to violated or back); None for a problem without a mesh."""
        return None


#: ``optimize.problem`` -> its DesignProblem class; filled by :func:`register_problem` (the package
#: :mod:`ctedesign.optimize` registers the CTE and the wrist problem on import)
PROBLEMS: dict[str, type] = {}


def register_problem(name: str, problem: type) -> None:
    """Make ``problem`` the DesignProblem of studies whose ``optimize.problem`` is ``name``."""
    PROBLEMS[name] = problem


def problem_for(study) -> DesignProblem:
    """The optimisation problem of a study's ``[optimize]`` table: CTE or wrist."""
    if study.optimize is None:
        raise StudyError("the study has no [optimize] table")
    return PROBLEMS[study.optimize.problem](study)


@dataclass
class OptimizationResult:
    """What an optimisation found. ``best`` is the best feasible evaluation, or the least
    infeasible one when none was feasible (then ``blocking_constraint`` names the worst)."""

    study: object  # the optimised Study or WristStudy
    initial: Evaluation
    best: Evaluation
    history: list[Evaluation]
    method: str
    status: str
    message: str
    feasible: bool
    active_constraints: list[str]
    blocking_constraint: str | None
    initial_curve: object  # DesignProblem.curve of the initial and the best design
    best_curve: object | None
    evaluations: int = field(default=0)
    #: what the best design breaks beyond the enforced constraints (validity, printability)
    caveats: list[str] = field(default_factory=list)
    #: the best design scored on a refined mesh (:meth:`DesignProblem.mesh_check`), None without one
    mesh: dict | None = None

    @property
    def mesh_changed(self) -> list[str]:
        """Constraints whose verdict the refined mesh changes (empty when it changes none)."""
        return list(self.mesh["changed"]) if self.mesh else []

    @property
    def verdict(self) -> str:
        """FEASIBLE only when every enforced constraint holds, the target (if any) is met and no
        caveat stands; a solver that stopped short says so."""
        if not self.feasible:
            verdict = f"INFEASIBLE, blocked by {self.blocking_constraint}"
        elif self.caveats:
            verdict = f"CONSTRAINTS MET, NOT A DESIGN TO PRINT: {'; '.join(self.caveats)}"
        else:
            verdict = "FEASIBLE"
        if self.target_met is False:
            verdict += (f"; TARGET MISSED (off by {100 * self.best.metrics['target_error']:.3g} %, "
                        f"tolerance {100 * TARGET_TOLERANCE:g} %)")
        if self.status != "converged":
            verdict += f"; the solver stopped ({self.message}): the best design seen, not an optimum"
        if self.mesh_changed:
            verdict += (f"; NOT CONVERGED IN THE MESH: on {self.mesh['refined_elements']} beam elements "
                        f"{', '.join(self.mesh_changed)} turns between held and violated")
        return verdict

    @property
    def target_met(self) -> bool | None:
        """Whether the best design meets the objective's target within TARGET_TOLERANCE (None for
        objectives without a target)."""
        error = self.best.metrics.get("target_error")
        return None if error is None else bool(error <= TARGET_TOLERANCE)

    def to_dict(self) -> dict:
        return {
            "problem": self.study.optimize.problem,
            "method": self.method, "objective": self.study.optimize.objective, "status": self.status,
            "message": self.message, "feasible": self.feasible, "target_met": self.target_met,
            "caveats": list(self.caveats), "verdict": self.verdict, "evaluations": self.evaluations,
            "mesh": self.mesh,
            "active_constraints": self.active_constraints, "blocking_constraint": self.blocking_constraint,
            "initial": self.initial.to_dict(), "best": self.best.to_dict(),
            "history": [e.to_dict() for e in self.history],
        }


ProgressCallback = Callable[[int], None]


def optimize_study(study, progress: ProgressCallback | None = None) -> OptimizationResult:
    """Run the ``[optimize]`` problem of a CTE or wrist study; ``progress(evaluations)`` is called as
    it goes."""
    problem = problem_for(study)
    history: list[Evaluation] = []
    cache: dict[tuple, Evaluation] = {}

    def record(z, evaluation):
        cache[tuple(np.round(z, 12))] = evaluation
        history.append(evaluation)
        if progress:
            progress(len(history))
        return evaluation

    def evaluate(z):
        key = tuple(np.round(z, 12))
        return cache[key] if key in cache else record(z, problem.evaluate(z))

    initial = evaluate(problem.start)
    if initial.error is not None:
        raise StudyError(f"the study's own design cannot be evaluated: {initial.error}")
    settings = study.optimize
    if settings.method == "local":
        status, message = _slsqp(problem, evaluate, problem.start, settings.max_iterations)
    else:
        status, message = _differential_evolution(problem, evaluate, record, settings)
        best_so_far = _best(history)
        if best_so_far.feasible:
            _, polish_message = _slsqp(problem, evaluate, problem.scaled(best_so_far.values),
                                       settings.max_iterations)
            message += f"; SLSQP polish: {polish_message}"
    best = _best(history)
    feasible = best.feasible
    active = sorted(name for name, g in best.constraints.items() if abs(g) <= ACTIVE_TOLERANCE)
    blocking = None if feasible else min(best.constraints, key=best.constraints.get)
    best_study = study.with_values(best.values) if best.error is None else study
    best_curve = problem.curve(best_study) if best.error is None else None
    return OptimizationResult(
        study=best_study, initial=initial, best=best, history=history, method=settings.method,
        status=status, message=message, feasible=feasible, active_constraints=active,
        blocking_constraint=blocking, initial_curve=problem.curve(study), best_curve=best_curve,
        evaluations=len(history), caveats=[] if best_curve is None else problem.caveats(best_study, best_curve),
        mesh=None if best.error is not None else problem.mesh_check(best_study, best))


def _best(history: list[Evaluation]) -> Evaluation:
    feasible = [e for e in history if e.feasible]
    if feasible:
        return min(feasible, key=lambda e: e.objective)
    valid = [e for e in history if e.error is None] or history
    return min(valid, key=lambda e: (e.violation, e.objective))


def _slsqp(problem: DesignProblem, evaluate, start, max_iterations: int) -> tuple[str, str]:
    names = None

    def objective(z):
        value = evaluate(z).objective
        return value if math.isfinite(value) else INVALID_PENALTY

    def constraints(z):
        nonlocal names
        evaluation = evaluate(z)
        if names is None and evaluation.error is None:
            names = list(evaluation.constraints)
        if evaluation.error is not None:
            return -np.ones(len(names or [0]))
        return np.array([evaluation.constraints[n] for n in names])

    evaluate(start)
    constraints(start)
    result = minimize(objective, start, method="SLSQP", bounds=[(0.0, 1.0)] * len(start),
                      constraints=[{"type": "ineq", "fun": constraints}],
                      options={"maxiter": max_iterations, "ftol": 1e-7, "eps": GRADIENT_STEP})
    return ("converged" if result.success else "stopped"), f"SLSQP: {result.message}"


class _Penalised:
    """Penalised objective of one evaluation (picklable, module level)."""

    @staticmethod
    def value(evaluation: Evaluation) -> float:
        if evaluation.error is not None:
            return INVALID_PENALTY
        violation = sum(max(0.0, -g) ** 2 for g in evaluation.constraints.values())
        return evaluation.objective + PENALTY_WEIGHT * violation


def _start_worker(parent: int):
    """A pool worker leaves Ctrl-C and a closed terminal to the optimisation's process (which stops the
    pool) and ends with it (:func:`ctedesign.processes.bind_to_parent`)."""
    for signum in (signal.SIGINT, signal.SIGHUP):
        signal.signal(signum, signal.SIG_IGN)
    bind_to_parent(parent)


def _differential_evolution(problem: DesignProblem, evaluate, record, settings) -> tuple[str, str]:
    workers = multiprocessing.cpu_count() if settings.workers == -1 else settings.workers
    pool = multiprocessing.get_context("spawn").Pool(workers, initializer=_start_worker,
                                                     initargs=(os.getpid(),)) if workers > 1 else None

    def mapper(_, population):
        population = list(population)
        evaluations = pool.map(problem.evaluate, population) if pool else [problem.evaluate(z) for z in population]
        return [_Penalised.value(record(z, e)) for z, e in zip(population, evaluations)]

    try:
        result = differential_evolution(
            lambda z: _Penalised.value(evaluate(z)), bounds=[(0.0, 1.0)] * len(problem.paths),
            x0=problem.start, seed=settings.seed, maxiter=settings.max_iterations,
            popsize=settings.population, polish=False, updating="deferred", workers=mapper, tol=1e-6)
    except BaseException:  # Ctrl-C, SIGTERM, an error: the workers stop now, mid-population
        if pool:
            pool.terminate()  # the resource tracker stays: the traceback still holds the pool's semaphores,
            pool.join()       # and the tracker ends with this process
        raise
    if pool:
        pool.close()
        pool.join()
        pool = None  # its semaphores are collected before the tracker stops (see stop_resource_tracker)
        stop_resource_tracker()
    return ("converged" if result.success else "stopped"), f"differential evolution: {result.message}"
