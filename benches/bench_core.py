"""The CTE core against what the hardware allows, in CPU time (the machine is shared: ratios are
the figures to trust, and every pair of timings is interleaved).

Run: python benches/bench_core.py [--repeat N] [--random N] [--quick]

1. Curve: ``torque_curve`` (Exudyn, the model of record) against benches/newton_bound.py (a
   compiled Newton solver of the same discretisation: same nodes, same Reissner elements, analytic
   tangent, block-tridiagonal solve, the product's Newton tolerances), at 40 elements / 31 angles
   and 160 elements / 121 angles, on the bundled studies and seeded random designs. Agreement, as
   the largest torque difference over the curve's largest torque: "vs curve", the bound against the
   product's curve, both at the product's Newton tolerances (what they leave); "exact", both solved
   to round-off (Exudyn's model by full Newton from each of the product's equilibria).
2. Start-up: ``ctedesign curve studies/elbow_abs.toml`` against ``python -c "import numpy, exudyn"``,
   both with this interpreter, CPU time of the child processes.
2b. Where a curve's time goes: Exudyn's own solver timer added up over the solves of a curve
   (Jacobian, sparse LU, residuals, linear solves), with its Newton iterations and Jacobians, set
   beside the whole curve and the bound: what of the curve is Exudyn's Newton and what is Python.
3. A sweep point (``evaluate_point``) and an optimisation evaluation (``CTEProblem.evaluate``)
   against the curve of the same design, with what a sweep point spends beside the curve (the
   design's checks, the printability verdict and its outline, the joint checks), each point a new
   design (the printability results a process keeps forgotten), and a point whose geometry the
   process met before (a sweep over materials or loads); a sweep worker's start-up on its own.

"curve" / "product" is a curve that builds its Exudyn model; "reused" a curve of the same mesh
after another (what sweeps and optimisations do: the model is updated, not rebuilt).
"""

import argparse
import collections
import concurrent.futures
import dataclasses
import inspect
import math
import multiprocessing
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import exudyn as exu
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import newton_bound  # noqa: E402

from ctedesign.errors import DesignError  # noqa: E402
from ctedesign.geometry.outline import cte_outline  # noqa: E402
from ctedesign.geometry import printability as printability_module  # noqa: E402
from ctedesign.geometry.printability import check_printability  # noqa: E402
from ctedesign.elbow.joint import CTECharacteristic  # noqa: E402
from ctedesign.elbow.validation import validate_joint  # noqa: E402
from ctedesign.continuum import root_zones as root_zones_module  # noqa: E402
from ctedesign.mechanics import cte_statics  # noqa: E402
from ctedesign.mechanics import AnalysisSettings, BeamModel, BeamSection, torque_curve  # noqa: E402
from ctedesign.optimize.cte import CTEProblem  # noqa: E402
from ctedesign.study.cte import load_study  # noqa: E402
try:
    from ctedesign.sweep import points as sweep_points, runners as sweep_runners  # noqa: E402
except ImportError:  # older versions, before the sweep's split into modules
    from ctedesign.sweep import core as sweep_points  # noqa: E402
    sweep_runners = sweep_points

ROOT = Path(__file__).resolve().parent.parent
STUDIES = ROOT / "studies"


def new_model_curve(study, settings=None):
    """A curve that builds its model (the first of a process, or of a new mesh)."""
    if hasattr(cte_statics, "_last_model"):  # (older versions build one every time)
        cte_statics._last_model.model = None
    settings = settings or study.analysis
    zones = study.root_zones() if settings.root_model == "continuum" else None  # cached per design
    return torque_curve(study.cte, study.material, settings, root_zones=zones)


#: the sweep's verdict (older versions: the optimizer's, all they had)
SWEEP_VERDICT = {"margin": False} if "margin" in inspect.signature(check_printability).parameters else {}


def fresh(function):
    """``function`` run as on a design met for the first time: no printability kept from before
    (a sweep over geometry; older versions keep none)."""
    def call():
        getattr(printability_module, "clear_cache", lambda: None)()
        return function()
    return call


def interleaved(functions: dict, repeat: int) -> dict:
    """Median CPU seconds of each function, the functions run in turn ``repeat`` times."""
    times = {name: [] for name in functions}
    for function in functions.values():  # warm-up (imports, JIT, caches)
        function()
    for _ in range(repeat):
        for name, function in functions.items():
            start = time.process_time()
            function()
            times[name].append(time.process_time() - start)
    return {name: statistics.median(values) for name, values in times.items()}


def random_designs(count: int, seed: int = 16) -> list:
    """Seeded valid variations of the TPU Table 2 spring: thickness and the interior control points."""
    base = load_study(STUDIES / "elbow_tpu.toml")
    rng = np.random.default_rng(seed)
    found = []
    while len(found) < count:
        values = {"cte.thickness_mm": float(rng.uniform(2.5, 5.5))}
        for i in range(1, len(base.cte.control_points) - 1):
            values[f"cte.control_points[{i}][0]"] = base.cte.control_points[i][0] * float(rng.uniform(0.93, 1.07))
            values[f"cte.control_points[{i}][1]"] = base.cte.control_points[i][1] + float(rng.uniform(-0.05, 0.05))
        try:
            found.append((f"random {len(found)}", base.with_values(values)))
        except DesignError:
            continue
    return found


def exudyn_to_round_off(study, settings: AnalysisSettings) -> np.ndarray:
    """Torque per beam of Exudyn's model at every angle, each equilibrium of the product's
    continuation polished by full Newton to round-off (N*mm)."""
    section = BeamSection.of(study.cte, study.material)
    model = BeamModel(study.cte, section, settings.elements, settings.bend_refinement_mm,
                      root_model=settings.root_model)
    newton = model._settings.staticSolver.newton
    newton.useModifiedNewton = False
    newton.relativeTolerance = 1e-30
    newton.absoluteTolerance = 1e-12 * section.axial_stiffness_N
    newton.maxIterations = 30
    angles = settings.angles()
    torque = np.zeros(len(angles))
    for limit in (settings.max_angle_rad, settings.min_angle_rad):
        model.reset()
        for angle in settings.branch(limit)[1:]:
            model.advance(float(angle), settings.step_rad)
            coordinates, reaction = model.snapshot()
            torque[int(np.argmin(np.abs(angles - angle)))] = model.recover(coordinates[None], reaction[None])[
                "torque_Nmm"][0]
    return torque


def curve_rows(designs, meshes, repeat: int):
    print(f"{'design':<12} {'elements':>8} {'angles':>6} {'product ms':>10} {'reused ms':>9} {'bound ms':>9} "
          f"{'ratio':>6} {'reused':>6} {'solves':>6} {'vs curve':>9} {'exact':>9}")
    ratios = {}
    for elements, step_deg in meshes:
        for name, study in designs:
            settings = AnalysisSettings(max_angle_rad=math.radians(15), step_rad=math.radians(step_deg),
                                        elements=elements)
            section = BeamSection.of(study.cte, study.material)
            model = BeamModel(study.cte, section, elements, settings.bend_refinement_mm, root_model=settings.root_model)
            nodes, root_k = model.reference_mm, model.root_stiffness_Nmm_per_rad
            angles = settings.angles()
            curve = torque_curve(study.cte, study.material, settings)
            bound, solves = newton_bound.curve_torques(nodes, section, angles, root_stiffness_Nmm_per_rad=root_k)
            scale = np.abs(curve.torque_per_beam_Nmm).max()
            versus_curve = np.abs(bound - curve.torque_per_beam_Nmm).max() / scale
            exact, _ = newton_bound.curve_torques(nodes, section, angles, 0.0, 0.0, root_k)
            versus_exact = np.abs(exact - exudyn_to_round_off(study, settings)).max() / scale
            cpu = interleaved({"product": lambda: new_model_curve(study, settings),
                               "reused": lambda: torque_curve(study.cte, study.material, settings),
                               "bound": lambda: newton_bound.curve_torques(nodes, section, angles,
                                                                           root_stiffness_Nmm_per_rad=root_k)}, repeat)
            ratio, reused = cpu["product"] / cpu["bound"], cpu["reused"] / cpu["bound"]
            ratios.setdefault(elements, []).append((ratio, reused))
            print(f"{name:<12} {elements:>8} {len(angles):>6} {cpu['product'] * 1e3:10.2f} {cpu['reused'] * 1e3:9.2f} "
                  f"{cpu['bound'] * 1e3:9.3f} {ratio:6.1f} {reused:6.1f} {solves:>6} {versus_curve:9.1e} "
                  f"{versus_exact:9.1e}")
    for elements, values in ratios.items():
        print(f"median ratio at {elements} elements: {statistics.median(v[0] for v in values):.1f} "
              f"(model reused: {statistics.median(v[1] for v in values):.1f})")


#: Exudyn solver timer fields of each part of a Newton iteration
NEWTON_PARTS = {"Jacobian": ("jacobianODE2", "jacobianAE"), "sparse LU": ("factorization",),
                "residuals": ("ODE2RHS", "AERHS"), "linear solves": ("newtonIncrement",)}


class TimedSolver:
    """An Exudyn static solver that adds up its own timer (wall seconds) and Newton counts over
    every solve it runs; it stands in for a model's solver object."""

    def __init__(self):
        self.solver = exu.MainSolverStatic()
        self.seconds = collections.Counter()
        self.iterations = self.jacobians = self.calls = 0

    def SolveSystem(self, mbs, settings):  # noqa: N802 (Exudyn's name)
        converged = self.solver.SolveSystem(mbs, settings)
        timer, iteration = self.solver.timer, self.solver.it
        for part, names in NEWTON_PARTS.items():
            self.seconds[part] += sum(getattr(timer, name) for name in names)
        self.seconds["Exudyn's Newton (SolveSteps)"] += timer.total
        self.iterations += iteration.newtonStepsCount
        self.jacobians += iteration.newtonJacobiCount
        self.calls += 1
        return converged


def branch_solve_torques(model: BeamModel, settings: AnalysisSettings, keep_jacobian: bool) -> np.ndarray:
    """The curve of ``model`` (built for its design) solved the other way the issue suggests: one
    Exudyn static solve per direction, a load step per output angle, before which a pre-step
    function turns the hub and starts Newton from the product's secant prediction.
    ``keep_jacobian``: modified Newton keeps its Jacobian across angles (else a new one at each
    angle's start, like the product's solve per angle). Torque per beam at ``settings.angles()``."""
    mbs, data, static = model.mbs, model.mbs.systemData, model._settings.staticSolver
    saved = (static.numberOfLoadSteps, static.adaptiveStep, static.useLoadFactor,
             static.newton.modifiedNewtonJacUpdatePerStep)
    static.adaptiveStep, static.useLoadFactor = False, False
    static.newton.modifiedNewtonJacUpdatePerStep = not keep_jacobian
    angles, snapshots, reached = settings.angles(), [], [0.0]
    try:
        model.reset()
        snapshots.append(model.snapshot())
        for limit in (settings.max_angle_rad, settings.min_angle_rad):
            if limit == settings.min_angle_rad:
                model.restart()
            branch = settings.branch(limit)[1:].tolist()

            def before_step(mbs_, time_s, branch=branch):
                step = round(time_s * len(branch))  # load step k (1..n) ends at time k / n
                if step > 1:  # the last step's equilibrium, read before the hub turns
                    snapshots.append(model.snapshot())
                    model._converged = (model._converged + [(branch[step - 2], data.GetODE2Coordinates())])[-2:]
                angle = branch[step - 1]
                model._set_hub_angle(angle)
                data.SetODE2Coordinates(model.prediction(angle), configuration=exu.ConfigurationType.Current)
                return True

            static.numberOfLoadSteps = len(branch)
            mbs.SetPreStepUserFunction(before_step)
            if not model._solver.SolveSystem(mbs, model._settings):
                raise RuntimeError("the branch solve failed")
            snapshots.append(model.snapshot())
            reached += branch
    finally:
        mbs.SetPreStepUserFunction(0)
        (static.numberOfLoadSteps, static.adaptiveStep, static.useLoadFactor,
         static.newton.modifiedNewtonJacUpdatePerStep) = saved
    torque = model.recover(np.array([c for c, _ in snapshots]), np.array([r for _, r in snapshots]))["torque_Nmm"]
    return torque[np.argsort(reached)][np.searchsorted(np.sort(reached), angles)]


def newton_rows(meshes, repeat: int):
    """Exudyn's share of a curve whose model is reused (elbow_tpu), per curve."""
    study = load_study(STUDIES / "elbow_tpu.toml")
    columns = []
    for elements, step_deg in meshes:
        settings = AnalysisSettings(max_angle_rad=math.radians(15), step_rad=math.radians(step_deg),
                                    elements=elements)
        section = BeamSection.of(study.cte, study.material)
        reference = BeamModel(study.cte, section, elements, settings.bend_refinement_mm, root_model=settings.root_model)
        angles = settings.angles()
        bound = lambda: newton_bound.curve_torques(reference.reference_mm, section, angles,  # noqa: E731
                                                   root_stiffness_Nmm_per_rad=reference.root_stiffness_Nmm_per_rad)
        curve = lambda: torque_curve(study.cte, study.material, settings)  # noqa: E731
        cpu = interleaved({"curve": curve, "bound": bound}, repeat)
        model = cte_statics._last_model.model
        plain_solver, timed = model._solver, TimedSolver()
        model._solver = timed
        model._settings.show.computationTime = True
        for _ in range(repeat):
            curve()
        rows = {name: seconds / repeat for name, seconds in timed.seconds.items()}
        rows["curve, model reused (CPU, not timed)"] = cpu["curve"]
        counts = {"a solve per angle (the product)": (timed.calls / repeat, timed.iterations / repeat,
                                                      timed.jacobians / repeat, rows["Exudyn's Newton (SolveSteps)"], 0.0)}
        product = curve().torque_per_beam_Nmm
        for keep in (False, True):  # the suggestion: one solve per direction
            timed = TimedSolver()
            model._solver = timed
            for _ in range(repeat):
                torque = branch_solve_torques(model, settings, keep)
            difference = np.abs(torque - product).max() / np.abs(product).max()
            counts[f"a solve per direction, {'Jacobian kept' if keep else 'a Jacobian an angle'}"] = (
                timed.calls / repeat, timed.iterations / repeat, timed.jacobians / repeat,
                timed.seconds["Exudyn's Newton (SolveSteps)"] / repeat, difference)
        model._solver = plain_solver
        model._settings.show.computationTime = False
        columns.append((f"{elements} el / {len(angles)} angles", rows, cpu["bound"], counts))
    print(f"\n{'where a curve goes (elbow_tpu, Exudyn timer)':<46}" + "".join(f"{c[0]:>22}" for c in columns))
    for name in columns[0][1]:
        print(f"{name:<46}" + "".join(f"{f'{rows[name] * 1e3:.2f} ms {rows[name] / bound:5.2f}x':>22}"
                                      for _, rows, bound, _ in columns))
    print(f"{'the bound (CPU)':<46}" + "".join(f"{f'{bound * 1e3:.2f} ms {1:5.2f}x':>22}" for _, _, bound, _ in columns))
    print(f"\n{'Exudyn Newton, solved another way':<46}{'mesh':>20} {'calls':>6} {'iterations':>10} {'Jacobians':>9} "
          f"{'Newton ms':>9} {'x bound':>7} {'torque vs product':>17}")
    for label, _, bound, counts in columns:
        for name, (calls, iterations, jacobians, newton, difference) in counts.items():
            print(f"{name:<46}{label:>20} {calls:6.0f} {iterations:10.0f} {jacobians:9.0f} {newton * 1e3:9.2f} "
                  f"{newton / bound:7.2f} {difference:17.1e}")


def child_cpu_s(command: list) -> float:
    """CPU seconds of a child process, run outside the checkout (PYTHONPATH picks the ctedesign)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   cwd=tempfile.gettempdir())
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def startup_rows(repeat: int):
    commands = {
        "ctedesign curve studies/elbow_abs.toml": [sys.executable, "-m", "ctedesign.cli", "curve",
                                                   str(STUDIES / "elbow_abs.toml")],
        "python -c 'import numpy, exudyn'": [sys.executable, "-c", "import numpy, exudyn"],
        "ctedesign --version": [sys.executable, "-m", "ctedesign.cli", "--version"],
    }
    times = {name: [] for name in commands}
    for _ in range(repeat):
        for name, command in commands.items():
            times[name].append(child_cpu_s(command))
    cpu = {name: statistics.median(values) for name, values in times.items()}
    base = cpu["python -c 'import numpy, exudyn'"]
    print(f"\n{'process':<42} {'CPU ms':>8} {'x import numpy, exudyn':>22}")
    for name, seconds in cpu.items():
        print(f"{name:<42} {seconds * 1e3:8.0f} {seconds / base:22.2f}")


def point_rows(repeat: int):
    tpu = load_study(STUDIES / "elbow_tpu.toml")
    values = {"cte.thickness_mm": 4.2, "cte.control_points[2][0]": 22.0}
    candidate = tpu.with_values(values)
    without = dataclasses.replace(tpu, requirements=None)
    curve = torque_curve(candidate.cte, candidate.material, candidate.analysis)
    characteristic = CTECharacteristic.from_curve(curve)
    cpu = interleaved({
        "curve": lambda: new_model_curve(candidate),
        "curve, model reused": lambda: torque_curve(candidate.cte, candidate.material, candidate.analysis),
        "sweep point": fresh(lambda: sweep_points.evaluate_point(without, 0, values)),
        "sweep point with [requirements]": fresh(lambda: sweep_points.evaluate_point(tpu, 0, values)),
        "  of which: the design and its checks": lambda: tpu.with_values(values),
        "  the printability verdict (outline, search)": fresh(lambda: check_printability(
            candidate.cte, candidate.export, sizes=False, **SWEEP_VERDICT)),
        "  (the optimizer's, with its margin)": fresh(lambda: check_printability(candidate.cte, candidate.export,
                                                                                sizes=False)),
        "  the outline alone": lambda: cte_outline(candidate.cte, candidate.export),
        "  the joint checks (validate_joint)": lambda: validate_joint(characteristic, candidate.material,
                                                                     candidate.requirements),
    }, repeat)
    # (on its own: the others forget what the process keeps)
    cpu.update(interleaved({"sweep point, its geometry met before": lambda: sweep_points.evaluate_point(without, 0, values)},
                           repeat))
    print(f"\n{'per design (elbow_tpu, 40 elements, 31 angles)':<46} {'CPU ms':>8} {'x curve':>8}")
    for name, seconds in cpu.items():
        print(f"{name:<46} {seconds * 1e3:8.2f} {seconds / cpu['curve']:8.2f}")
    for study_name in ("optimize_shape_tpu", "optimize_thickness_abs"):
        study = load_study(STUDIES / f"{study_name}.toml")
        if study.analysis.root_model == "continuum":  # the overhead beside a curve; the zones: below
            study = study.replace_analysis(root_model="elastic")
        problem = CTEProblem(study)
        z = np.clip(problem.start + 0.01, 0.0, 1.0)
        design = study.with_values(problem.values(z))
        cpu = interleaved({"curve": lambda: new_model_curve(design), "evaluation": fresh(lambda: problem.evaluate(z))},
                          repeat)
        print(f"{'optimisation evaluation, ' + study_name:<46} {cpu['evaluation'] * 1e3:8.2f} "
              f"{cpu['evaluation'] / cpu['curve']:8.2f}")
    # plane-stress continuum roots (the printable spring's sweep and shape optimisation): a new
    # design's zones (the shipped spring's 3D zones: benches/bench_root_zones.py)
    printable = load_study(STUDIES / "elbow_tpu_printable.toml").replace_analysis(root_model="continuum")

    def new_zones():
        root_zones_module._cached_root_zones.cache_clear()
        printable.root_zones()

    cpu = interleaved({"zones": new_zones, "curve": lambda: new_model_curve(printable)}, repeat)
    print(f"{'plane-stress root zones of a new design':<46} {cpu['zones'] * 1e3:8.2f} "
          f"{cpu['zones'] / cpu['curve']:8.2f}  (x its curve, the zones cached)")
    # a local sweep worker: spawn, import, initialise, one point; minus the point measured warm here
    point = interleaved({"point": fresh(lambda: sweep_points.evaluate_point(without, 0, values))}, repeat)["point"]
    starts = []
    for _ in range(max(2, repeat // 4)):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        context = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(1, mp_context=context, initializer=sweep_runners._set_worker_evaluator,
                                                    initargs=(sweep_points._StudyEvaluator(without), os.getpid())) as pool:
            pool.submit(sweep_runners._evaluate_in_worker, 0, values).result()
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        starts.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime - point)
    print(f"{'sweep worker start-up (once per worker)':<46} {statistics.median(starts) * 1e3:8.0f}")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--random", type=int, default=4, help="seeded random designs besides the bundled ones")
    parser.add_argument("--quick", action="store_true", help="40 elements only, bundled designs only")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; bound compiled by numba: "
          f"{newton_bound.COMPILED}")
    designs = [(name, load_study(STUDIES / f"{name}.toml")) for name in ("elbow_abs", "elbow_tpu")]
    meshes = [(40, 1.0)] if args.quick else [(40, 1.0), (160, 0.25)]
    curve_rows(designs + ([] if args.quick else random_designs(args.random)), meshes, args.repeat)
    newton_rows(meshes, args.repeat)
    startup_rows(max(3, args.repeat // 3))
    point_rows(args.repeat)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
