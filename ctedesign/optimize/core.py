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
finite-difference gradients (from the start, or from the start re-sized to the stress limit when
the problem offers one, :meth:`DesignProblem.stress_sized`; on a fitted model, run again with the
model fitted about its best design while that leaves the model's box, :meth:`DesignProblem.refit_about`);
``cobyqa`` is scipy's COBYQA, a derivative-free trust-region method on quadratic models of the
objective and the constraints (for designs whose root-zone meshes leave round-off in the peak stress
that finite differences read as gradient); ``global`` is differential evolution (seeded, optional
worker processes) on a penalised objective, polished by SLSQP from its best feasible point.
"""

import math
import multiprocessing
import os
import signal
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import NonlinearConstraint, differential_evolution, minimize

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
#: the cobyqa method: the first and the last radius of its trust region in the scaled variables. The
#: last keeps its steps of the shape variables (2e-3 of their bounds: 0.4-1.4 % in the printable
#: TPU spring's peak stress) above the root zones' mesh round-off of that stress
#: (benches/bench_zone_noise.py)
COBYQA_INITIAL_RADIUS = 0.1
COBYQA_FINAL_RADIUS = 2e-3
#: ... started again from its result while that gains more than this in the (relative) objective,
#: at most COBYQA_RUNS runs
COBYQA_RESTART_GAIN = 1e-3
COBYQA_RUNS = 4
#: weight of squared constraint violations in the penalised objective of the global method
PENALTY_WEIGHT = 1e3
#: objective of an invalid candidate in the global method
INVALID_PENALTY = 1e6
#: the local method on a fitted model (reduced root zones): at most this many SLSQP runs, each
#: from the last one's best design with the model fitted again about it while that design leaves
#: the box the model was fitted over
MAX_MODEL_ROUNDS = 4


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

    #: how many times the problem's model was refitted (:meth:`refit_about`); evaluations of
    #: different rounds differ for the same point
    model_round = 0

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

    def stress_sized(self, z, evaluation: Evaluation):
        """A scaled point near ``z`` that meets the stress limit which ``evaluation`` (of ``z``)
        breaks, found without a search; None when there is none to offer (the default)."""
        return None

    def refit_about(self, values: dict) -> bool:
        """For a problem evaluated on a fitted model of part of its physics (a CTE's reduced root
        zones): when ``values`` lie outside the box the model was fitted over, fit it again about
        them, count a :attr:`model_round` and return True; otherwise (and without such a model) False."""
        return False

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


#: ``optimize.problem`` -> what makes its DesignProblem of a study (a class or a function); filled by
#: :func:`register_problem` (the package :mod:`ctedesign.optimize` registers the CTE and the wrist
#: problem on import)
PROBLEMS: dict[str, Callable] = {}


def register_problem(name: str, problem: Callable) -> None:
    """Make ``problem(study, progress)`` the DesignProblem of studies whose ``optimize.problem`` is
    ``name`` (``progress``: the run's progress callback or None, for what the problem builds before
    its first evaluation)."""
    PROBLEMS[name] = problem


def problem_for(study, progress: Callable | None = None) -> DesignProblem:
    """The optimisation problem of a study's ``[optimize]`` table: CTE or wrist."""
    if study.optimize is None:
        raise StudyError("the study has no [optimize] table")
    return PROBLEMS[study.optimize.problem](study, progress)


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
    #: what further checks of the best design found, one line each (a designed CTE's continuum check)
    checks: list[str] = field(default_factory=list)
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
            "caveats": list(self.caveats), "checks": list(self.checks), "verdict": self.verdict,
            "evaluations": self.evaluations, "mesh": self.mesh,
            "active_constraints": self.active_constraints, "blocking_constraint": self.blocking_constraint,
            "initial": self.initial.to_dict(), "best": self.best.to_dict(),
            "history": [e.to_dict() for e in self.history],
        }


ProgressCallback = Callable[[int], None]


def optimize_study(study, progress: ProgressCallback | None = None, replay: dict | None = None,
                   journal: Callable | None = None, interrupted: Callable | None = None) -> OptimizationResult:
    """Run the ``[optimize]`` problem of a CTE or wrist study; ``progress(evaluations)`` is called as
    it goes.

    ``journal(z, evaluation, model_round)`` hears every new evaluation (scaled point, result and
    the problem's :attr:`~DesignProblem.model_round`); ``replay`` (:func:`replay_key` of a scaled
    point and its round -> Evaluation, from an earlier run's journal) answers the
    points it holds without evaluating them, so a resumed run takes the path of an uninterrupted one.
    When the run ends by an exception (an interrupt, a crash), ``interrupted(study, evaluation,
    evaluations)`` hears the best design so far (a study), its evaluation and how many were made
    before the exception goes on."""
    problem = problem_for(study, progress)
    history: list[Evaluation] = []
    cache: dict[tuple, Evaluation] = {}
    replay = replay or {}

    def record(z, evaluation, new=True):
        cache[replay_key(z, problem.model_round)] = evaluation
        history.append(evaluation)
        if new and journal:
            journal(np.asarray(z, dtype=float), evaluation, problem.model_round)
        if progress:
            progress(len(history))
        return evaluation

    def evaluate(z):
        key = replay_key(z, problem.model_round)
        if key in cache:
            return cache[key]
        if key in replay:
            return record(z, replay[key], new=False)
        return record(z, problem.evaluate(z))

    try:
        return _search(problem, study.optimize, history, evaluate, record, replay)
    except BaseException:
        if interrupted is not None and history:
            best = _best(history)
            if best.error is None:
                interrupted(problem.study.with_values(best.values), best, len(history))
        raise


def replay_key(z, model_round: int = 0) -> tuple:
    """The key of a scaled point (evaluated in a problem's ``model_round``) in the evaluation cache
    and a journal's replay."""
    point = tuple(np.round(np.asarray(z, dtype=float), 12))
    return point if model_round == 0 else (("round", model_round),) + point


def _search(problem: "DesignProblem", settings, history, evaluate, record, replay) -> OptimizationResult:
    study = problem.study
    step = settings.gradient_step or GRADIENT_STEP
    starts = getattr(problem, "starts", None)  # a design from a requirement: its screened designs
    initial = evaluate(problem.start)
    first = 0  # where the last model round's evaluations start in the history
    if initial.error is not None and starts is None:
        raise StudyError(f"the study's own design cannot be evaluated: {initial.error}")
    if starts is not None:
        status, message = _multi_start(problem, history, evaluate, record, replay, starts, settings, step)
    elif settings.method in ("local", "cobyqa"):
        # a start that breaks the stress limit: SLSQP starts from it re-sized (one more curve), on a
        # fitted model fitted again about the re-sized start when that leaves the model's box;
        # COBYQA's trust region starts from the design itself
        sized = problem.stress_sized(problem.start, initial) if settings.method == "local" else None
        if sized is not None and problem.refit_about(problem.values(sized)):
            first = len(history)
        status, message = _local(problem, evaluate, problem.start if sized is None else sized, settings, step)
        while problem.model_round < MAX_MODEL_ROUNDS - 1:
            best_so_far = _best(history[first:])
            if best_so_far.error is not None or not problem.refit_about(best_so_far.values):
                break
            first = len(history)
            status, message = _local(problem, evaluate, problem.scaled(best_so_far.values), settings, step)
        if problem.model_round:
            message += (f" (the last of {problem.model_round + 1} runs, its fitted model fitted again about "
                        f"the best design {problem.model_round} time(s))")
    else:
        status, message = _differential_evolution(problem, evaluate, record, replay, settings)
        best_so_far = _best(history)
        if best_so_far.feasible:
            _, polish_message = _slsqp(problem, evaluate, problem.scaled(best_so_far.values),
                                       settings.max_iterations, step)
            message += f"; SLSQP polish: {polish_message}"
    best = _best(history[first:])  # of the last round: the model its designs were evaluated on
    feasible = best.feasible
    active = sorted(name for name, g in best.constraints.items() if abs(g) <= ACTIVE_TOLERANCE)
    blocking = None if feasible else min(best.constraints, key=best.constraints.get)
    best_study = study.with_values(best.values) if best.error is None else study
    best_curve = problem.curve(best_study) if best.error is None else None
    caveats = [] if best_curve is None else problem.caveats(best_study, best_curve)
    return OptimizationResult(
        study=best_study, initial=initial, best=best, history=history, method=settings.method,
        status=status, message=message, feasible=feasible, active_constraints=active,
        blocking_constraint=blocking, initial_curve=problem.curve(study), best_curve=best_curve,
        evaluations=len(history), caveats=caveats, checks=list(getattr(problem, "check_lines", [])),
        mesh=None if best.error is not None else problem.mesh_check(best_study, best))


def _multi_start(problem, history, evaluate, record, replay, starts, settings, step) -> tuple[str, str]:
    """A design from a requirement: the curves of its screened starting designs (or, with the
    global method, differential evolution from them as its first population), then the local solver
    (:func:`_local`; SLSQP with the global method) from the ``polishes`` best valid designs evaluated
    so far."""
    if settings.method == "global":
        _, search = _differential_evolution(problem, evaluate, record, replay, settings, np.array(starts))
    else:
        sized = [problem.stress_sized(z, evaluate(z)) for z in starts]
        for z in sized:
            if z is not None:
                evaluate(z)
        search = (f"{len(starts)} screened starting designs ({sum(z is not None for z in sized)} re-sized to "
                  "the stress limit)")
    seen = {}
    for evaluation in history:
        if evaluation.error is None:
            z = problem.scaled(evaluation.values)
            seen.setdefault(replay_key(z), (z, evaluation))
    if not seen:
        return "stopped", f"{search}: no starting design could be evaluated"
    ranked = sorted(seen.values(), key=lambda item: _rank(item[1]))
    outcomes = [_local(problem, evaluate, z, settings, step) for z, _ in ranked[:settings.polishes]]
    polished = sum(status == "converged" for status, _ in outcomes)
    # the status is that of the polish from the best start
    solver = "COBYQA" if settings.method == "cobyqa" else "SLSQP"
    return outcomes[0][0], (f"{search}; {solver} from the best {len(outcomes)} of them, {polished} converged "
                            f"(from the best: {outcomes[0][1]})")


def _rank(evaluation: Evaluation) -> tuple:
    """Order of starting designs: feasible by objective, then the least infeasible, invalid last."""
    if evaluation.error is not None:
        return (2, math.inf, math.inf)
    return (0, evaluation.objective, 0.0) if evaluation.feasible else (1, evaluation.violation, evaluation.objective)


def _best(history: list[Evaluation]) -> Evaluation:
    feasible = [e for e in history if e.feasible]
    if feasible:
        return min(feasible, key=lambda e: e.objective)
    valid = [e for e in history if e.error is None] or history
    return min(valid, key=lambda e: (e.violation, e.objective))


def _scipy_functions(evaluate):
    """(objective, constraints) of scaled points for scipy's local solvers: an invalid candidate's
    objective is INVALID_PENALTY and its constraints all -1 (the names are those of the first valid
    candidate)."""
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

    return objective, constraints


def _local(problem: DesignProblem, evaluate, start, settings, step: float = GRADIENT_STEP) -> tuple[str, str]:
    """The study's local solver from ``start``: COBYQA for ``method = "cobyqa"``, else SLSQP."""
    if settings.method == "cobyqa":
        return _cobyqa(problem, evaluate, start, settings.max_iterations)
    return _slsqp(problem, evaluate, start, settings.max_iterations, step)


def _slsqp(problem: DesignProblem, evaluate, start, max_iterations: int, step: float = GRADIENT_STEP) -> tuple[str, str]:
    objective, constraints = _scipy_functions(evaluate)
    evaluate(start)
    constraints(start)
    result = minimize(objective, start, method="SLSQP", bounds=[(0.0, 1.0)] * len(start),
                      constraints=[{"type": "ineq", "fun": constraints}],
                      options={"maxiter": max_iterations, "ftol": 1e-7, "eps": step})
    return ("converged" if result.success else "stopped"), f"SLSQP: {result.message}"


def _cobyqa(problem: DesignProblem, evaluate, start, max_iterations: int) -> tuple[str, str]:
    """COBYQA (scipy): quadratic models of the objective and constraints interpolated through the
    evaluated designs, in a trust region that shrinks from COBYQA_INITIAL_RADIUS to
    COBYQA_FINAL_RADIUS of the scaled box; no finite differences, so no step as small as a root
    zone mesh's round-off. A run whose models stall on a kink (the peak stress is the largest of
    several roots and angles) is started again from its result with a fresh trust region, while a
    new run gains more than COBYQA_RESTART_GAIN in the objective, at most COBYQA_RUNS runs in all,
    within ``max_iterations`` iterations in all."""
    objective, constraints = _scipy_functions(evaluate)
    z, left, runs, last = np.asarray(start, dtype=float), max_iterations, 0, math.inf
    while True:
        evaluate(z)
        constraints(z)
        result = minimize(objective, z, method="COBYQA", bounds=[(0.0, 1.0)] * len(z),
                          constraints=[NonlinearConstraint(constraints, 0.0, np.inf)],
                          options={"maxiter": left, "initial_tr_radius": COBYQA_INITIAL_RADIUS,
                                   "final_tr_radius": COBYQA_FINAL_RADIUS})
        runs, left = runs + 1, left - result.nit
        feasible = evaluate(result.x).feasible
        if not result.success or left < 1 or runs == COBYQA_RUNS or not (
                feasible and result.fun < last - COBYQA_RESTART_GAIN):
            break
        z, last = result.x, result.fun
    return ("converged" if result.success else "stopped"), f"COBYQA ({runs} run(s)): {result.message}"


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


def _differential_evolution(problem: DesignProblem, evaluate, record, replay, settings,
                            population=None) -> tuple[str, str]:
    """Differential evolution from ``x0`` = the start (or from ``population``, scaled points, when
    given); points of ``replay`` are not evaluated again."""
    workers = multiprocessing.cpu_count() if settings.workers == -1 else settings.workers
    pool = multiprocessing.get_context("spawn").Pool(workers, initializer=_start_worker,
                                                     initargs=(os.getpid(),)) if workers > 1 else None

    def mapper(_, population):
        population = list(population)
        new = [z for z in population if replay_key(z) not in replay]
        computed = iter(pool.map(problem.evaluate, new) if pool else [problem.evaluate(z) for z in new])
        return [_Penalised.value(record(z, replay[replay_key(z)], new=False) if replay_key(z) in replay
                                 else record(z, next(computed))) for z in population]

    start = {"x0": problem.start} if population is None else {"init": population}
    try:
        result = differential_evolution(
            lambda z: _Penalised.value(evaluate(z)), bounds=[(0.0, 1.0)] * len(problem.paths),
            seed=settings.seed, maxiter=settings.max_iterations, popsize=settings.population,
            polish=False, updating="deferred", workers=mapper, tol=1e-6, **start)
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
