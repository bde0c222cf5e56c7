"""Command-line interface. Thin: parse, call one library function, print or write."""

import dataclasses
import math
import sys

import click

from . import __version__
from .cli_progress import Progress, quiet_option
from .errors import CtedesignError, SolverError, StoreError
from .fileio import write_atomic_many
from .materials import BUILTIN_MATERIALS, builtin_material
from .units import QUANTITY_UNITS, check_magnitude, parse_angle, parse_quantity

EXIT_FAILED = 1  # the design or the simulation failed
EXIT_BAD_INPUT = 2  # the user's input is wrong


def _field(param) -> str:
    """The option as the user wrote it (``--calibrated-at``, not its parameter name ``preload``)."""
    if param is None:
        return "value"
    return next((name for name in param.opts if name.startswith("--")), f"--{param.name.replace('_', '-')}")


class AngleType(click.ParamType):
    """An angle such as 15deg or 0.26rad (plain numbers are degrees), converted to radians.

    ``radian_like_below_deg``: for a range or a limit, a bare number below it reads like radians
    written without the unit; it is taken as degrees, with a warning that says so."""

    name = "angle"

    def __init__(self, radian_like_below_deg: float | None = None):
        self.radian_like_below_deg = radian_like_below_deg

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        try:
            angle = parse_angle(value, field=_field(param))
        except CtedesignError as error:
            self.fail(str(error), param, ctx)
        bare = str(value).strip().lstrip("+-").replace(".", "", 1).isdigit()
        if bare and self.radian_like_below_deg and 0 < abs(math.degrees(angle)) < self.radian_like_below_deg:
            click.echo(f"warning: {_field(param)} {value} is read as {value} deg (a bare number is deg); "
                       f"write {value}rad for radians", err=True)
        return angle


ANGLE = AngleType()
#: a range or limit angle: a bare number below 1.6 (pi/2 as radians) gets the warning of AngleType
LIMIT_ANGLE = AngleType(radian_like_below_deg=1.6)
#: said in the help of every angle option
ANGLE_UNIT_HELP = "A bare number is deg; or write e.g. 15deg, 0.26rad."


class QuantityType(click.ParamType):
    """A length, torque or stiffness with an optional unit (``3.5mm``, ``2N*m``, ``1.2N*m/rad``), in
    the library's unit (mm, N*mm, N*mm/rad); a bare number is in the library's unit."""

    def __init__(self, kind: str, positive: bool = False):
        self.kind, self.name, self.positive = kind, kind, positive

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        try:
            quantity = parse_quantity(value, self.kind, field=_field(param), check_range=False)
        except CtedesignError as error:
            self.fail(str(error), param, ctx)
        problem = check_magnitude(quantity)
        if problem:
            self.fail(problem, param, ctx)
        if self.positive and not quantity > 0:
            self.fail(f"must be positive, got {value}", param, ctx)
        return quantity

    def unit_help(self) -> str:
        """The help's sentence on units: what a bare number is, what else may be written."""
        units = list(QUANTITY_UNITS[self.kind])
        return f"A bare number is {units[0]}; or write a unit ({', '.join(units[1:])})."


LENGTH = QuantityType("length")
STIFFNESS = QuantityType("stiffness")


class NumberType(click.FloatRange):
    """A float option that is finite and 0 or within units.NUMBER_MAGNITUDE (and the given range)."""

    name = "number"

    def _describe_range(self) -> str:
        return "" if self.min is None and self.max is None else super()._describe_range()

    def convert(self, value, param, ctx):
        value = super().convert(value, param, ctx)
        problem = check_magnitude(value)
        if problem:
            self.fail(problem, param, ctx)
        return value


NUMBER = NumberType()


class WholeType(click.IntRange):
    """A whole-number option of at most MAX_WHOLE_DIGITS digits (and within the given range), so that
    no error repeats a number of hundreds of digits."""

    name = "integer"

    def _describe_range(self) -> str:
        return "" if self.min is None and self.max is None else super()._describe_range()

    def convert(self, value, param, ctx):
        if isinstance(value, str) and len(value.strip().lstrip("+-")) > MAX_WHOLE_DIGITS:
            self.fail(f"must be a whole number of at most {MAX_WHOLE_DIGITS} digits, got {len(value.strip())} "
                      "characters", param, ctx)
        return super().convert(value, param, ctx)


#: most digits of a whole-number option (a 64-bit seed has 20)
MAX_WHOLE_DIGITS = 20
WHOLE = WholeType()


class PipeClosed(Exception):
    """stdout's reader went away (``ctedesign ... | head``): raised in place of click's silent exit 1."""


class _Group(click.Group):
    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except BrokenPipeError:
            raise PipeClosed() from None


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]}, invoke_without_command=True)
@click.version_option(__version__, prog_name="ctedesign")
@click.pass_context
def cli(ctx):
    """Design compliant torsion elements (CTE) for variable-stiffness joints."""
    if ctx.invoked_subcommand is None:
        click.echo(ctx.get_help())


def _study_options(command):
    """Options shared by the commands that simulate a study: override its design and analysis."""
    for option in reversed((
        click.option("--thickness", type=LENGTH, metavar="MM", help=f"Override cte.thickness_mm. {LENGTH.unit_help()}"),
        click.option("--material", metavar="NAME", help="Override the material by a built-in name."),
        click.option("--max-angle", type=LIMIT_ANGLE, help=f"Symmetric range +-ANGLE. {ANGLE_UNIT_HELP}"),
        click.option("--step", type=ANGLE, help=f"Output angle step. {ANGLE_UNIT_HELP}"),
        click.option("--elements", type=WholeType(min=2), help="Beam elements along the centre line."),
    )):
        command = option(command)
    return click.argument("study", type=click.Path(dir_okay=False))(command)


def _load(study, thickness=None, material=None, max_angle=None, step=None, elements=None, requirement=False):
    """Load a study and apply the command-line overrides (re-validated); warn on stderr. With
    ``requirement`` a study without a design is taken (optimize designs one)."""
    from .study.cte import load_study

    loaded = load_study(study, requirement=requirement)
    if thickness is not None:
        loaded = loaded.replace_cte(thickness_mm=thickness)
    if material is not None:
        loaded = dataclasses.replace(loaded, material=builtin_material(material))
    analysis_changes = {}
    if max_angle is not None:
        analysis_changes.update(max_angle_rad=abs(max_angle), min_angle_rad=-abs(max_angle))
    if step is not None:
        analysis_changes["step_rad"] = step
    if elements is not None:
        analysis_changes["elements"] = elements
    if analysis_changes:
        loaded = loaded.replace_analysis(**analysis_changes)
    for warning in loaded.cte.warnings() if loaded.cte is not None else ():
        click.echo(f"warning: {warning}", err=True)
    return loaded


def _study_curve(loaded, command: str, quiet: bool):
    """The study's torque curve; with continuum roots, whose FE takes seconds before the curve,
    with ``command``'s progress on stderr."""
    from .mechanics.root_zone import CONTINUUM_ROOT_MODELS

    if loaded.analysis.root_model not in CONTINUUM_ROOT_MODELS:
        return loaded.torque_curve()
    with Progress(command, "angles", quiet) as progress:
        return loaded.torque_curve(progress=progress)


def _simulate(loaded, command: str, quiet: bool):
    """The study's torque curve (:func:`_study_curve`); a failed point is an error for the commands
    built on the curve."""
    result = _study_curve(loaded, command, quiet)
    if not result.all_converged:
        raise SolverError(f"{result.failures[0]} (run `ctedesign curve` to see which points)")
    _echo_model_warnings(loaded, result)
    return result


def _echo_model_warnings(loaded, result):
    """The curve's warnings beyond the design's own (those were shown when the study loaded)."""
    shown = set(loaded.cte.warnings())
    for warning in result.warnings:
        if warning not in shown:
            click.echo(f"warning: {warning}", err=True)


#: output options whose file format is fixed: the name must end in this suffix
OUTPUT_SUFFIXES = {"plot_path": ".png", "stl_path": ".stl", "threemf_path": ".3mf"}


#: command parameters that name files the command reads (a sweep-report DIRECTORY holds its store)
INPUT_PARAMS = ("study", "measured_path", "directory")


def _check_output_options(*derived, new_folder=None):
    """Refuse, naming the option, before any work: an empty output path, a file name whose suffix is
    not the format written (OUTPUT_SUFFIXES), and any output that breaks the output rule of
    :func:`ctedesign.fileio.check_output_paths` (it would replace an input or another output, is a
    folder, a dangling symlink, in a missing folder, or holds a control character). The outputs are
    the command's ``*_path`` options and ``derived`` ``(label, path)`` pairs: default names (--out)
    and names made from a prefix or in the folder ``new_folder`` that the command creates; the inputs
    are the INPUT_PARAMS the command has."""
    from pathlib import Path

    from .fileio import OutputPathError, check_output_paths

    ctx = click.get_current_context()
    outputs, inputs = [], []
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if value is None:
            continue
        label = param.opts[0] if param.opts[0].startswith("-") else param.name.upper()
        if param.name in INPUT_PARAMS:
            inputs.append((label, value))
            if param.name == "directory":
                from .sweep.store import DATABASE_NAME

                inputs.append((f"the store of {label}", str(Path(value) / DATABASE_NAME)))
            continue
        if not param.name.endswith(("_path", "_prefix", "_dir")):
            continue
        if value == "":
            raise click.UsageError(f"{label}: the path is empty")
        suffix = OUTPUT_SUFFIXES.get(param.name)
        if suffix and Path(value).suffix.lower() != suffix:
            raise click.UsageError(f"{label} writes {suffix[1:].upper()}: {value} must end in {suffix}")
        if param.name.endswith("_path"):
            outputs.append((label, value))
    try:
        every = {(label, str(path)): path for label, path in outputs + list(derived) if path is not None}
        check_output_paths([(label, path) for (label, _), path in every.items()], inputs,
                           () if new_folder is None else (new_folder,))
    except OutputPathError as error:
        raise click.UsageError(str(error)) from None


def _check_writable(*paths, derived=()):
    """Refuse, before any work, the output options :func:`_check_output_options` refuses (``paths``
    are the command's output options, checked there by name) and the ``derived`` outputs."""
    del paths  # the options are read from the command's parameters, with their names
    _check_output_options(*derived)


def _check_out_dir(out_dir):
    """An --out folder: created if missing, but its parent must exist (the rule of _check_writable)."""
    from pathlib import Path

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise click.UsageError(f"--out: {out} exists and is not a folder")
    if not out.resolve().parent.is_dir():
        raise click.UsageError(f"--out: cannot create {out}: no such folder {out.resolve().parent}")
    return out


def _wrote(paths, data_on_stdout: bool):
    """One 'wrote PATH' line per file written (stdout, or stderr when stdout carries data)."""
    for path in paths:
        if path and path != "-":
            click.echo(f"wrote {path}", err=data_on_stdout)


def _one_stdout(**paths):
    """At most one output may go to stdout ('-')."""
    dashes = [f"--{name}" for name, path in paths.items() if path == "-"]
    if len(dashes) > 1:
        raise click.UsageError(f"{' and '.join(dashes)}: only one output can go to stdout ('-')")


def _printable_name(path) -> str:
    """A file's name for a comment or a line of text: control characters (a TOML comment may not hold
    them, a newline would split the line) written as Python escapes."""
    from pathlib import Path

    name = Path(path).name
    return name if name.isprintable() else repr(name)[1:-1]


def _range_ends(loaded) -> list[float]:
    """The non-zero ends of a study's analysis range (rad): the angles a check compares by default."""
    return [a for a in (loaded.analysis.min_angle_rad, loaded.analysis.max_angle_rad) if a != 0]


def _emit_json(path, document):
    """Write a JSON document (:func:`_json_text`) to ``path``, or stdout for '-'."""
    if path:
        _write_all([(path, _json_text(document))])


@cli.command()
@_study_options
@click.option("--json", "json_path", metavar="PATH|-", help="Write the curve as JSON ('-' for stdout).")
@click.option("--csv", "csv_path", metavar="PATH|-", help="Write the curve as CSV ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot torque, stiffness and stress.")
@click.option("--check", "check_limits", is_flag=True,
              help="Exit 1 when the stress limit, the validity domain or the beams' clearance is broken.")
@quiet_option
def curve(study, thickness, material, max_angle, step, elements, json_path, csv_path, plot_path, check_limits, quiet):
    """Torque, stiffness and peak stress against hub rotation, both directions. Exit 0 for a computed
    curve (its summary says what it breaks); with --check, exit 1 when it breaks a limit."""
    _one_stdout(json=json_path, csv=csv_path)
    _check_writable(json_path, csv_path, plot_path)
    from .report.cte import (curve_check_failures, curve_csv, curve_json, curve_plot_png, curve_summary, curve_table,
                             summary_text)

    loaded = _load(study, thickness, material, max_angle, step, elements)
    result = _study_curve(loaded, "curve", quiet)
    _echo_model_warnings(loaded, result)

    title = f"{loaded.name}: {loaded.material.name}, H = {loaded.cte.thickness_mm:g} mm, B = {loaded.cte.width_mm:g} mm"
    _write_all([(json_path, json_path and _json_text(curve_json(result, loaded))),
                (csv_path, csv_path and curve_csv(result)),
                (plot_path, plot_path and curve_plot_png(result, title))])
    data_on_stdout = "-" in (json_path, csv_path)
    if not data_on_stdout:
        click.echo(f"{loaded.name}: {loaded.cte.beams} beams, {loaded.material.name}, "
                   f"H = {loaded.cte.thickness_mm:g} mm, B = {loaded.cte.width_mm:g} mm, "
                   f"{loaded.analysis.elements} elements")
        click.echo(curve_table(result))
        click.echo()
        click.echo(summary_text(curve_summary(result)))
    _wrote((json_path, csv_path, plot_path), data_on_stdout)
    if not result.all_converged:
        raise SolverError(
            f"{result.failures[0]}; {int((~result.converged).sum())} of {len(result.converged)} points "
            "failed (try a smaller --step, more --elements or a smaller --max-angle)"
        )
    failures = curve_check_failures(curve_summary(result))
    if check_limits and failures:
        raise SolverError(f"curve check: FAIL ({'; '.join(failures)})")


DIRECTIONS = {"auto": None, "clockwise": -1, "counterclockwise": 1}


@cli.command()
@_study_options
@click.option("--degree", type=WholeType(min=1, max=9), default=2, show_default=True,
              help="2 is the paper's psi = a2 e^2 + a1 e; higher is a monotone polynomial.")
@click.option("--range", "fit_range", metavar="LO,HI", help=f"Deflection range to fit, e.g. -10deg,15deg. {ANGLE_UNIT_HELP}")
@click.option("--floor", type=STIFFNESS, metavar="N*mm/rad",
              help=f"Lowest allowed fitted stiffness psi'(e). {STIFFNESS.unit_help()}")
@click.option("--direction", type=click.Choice(list(DIRECTIONS)), default="auto", show_default=True,
              help="Hub rotation that counts as positive deflection e; auto: the stiffening one.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the fit as JSON ('-' for stdout).")
@quiet_option
def fit(study, thickness, material, max_angle, step, elements, degree, fit_range, floor, direction, json_path, quiet):
    """Fit the torque curve: psi(e) = a2 e^2 + a1 e with psi' >= floor (cvxpy)."""
    _check_writable(json_path)
    from .mechanics.fitting import fit_curve
    from .report.cte import fit_text

    loaded = _load(study, thickness, material, max_angle, step, elements)
    range_rad = None
    if fit_range is not None:
        parts = fit_range.split(",")
        if len(parts) != 2:
            raise click.UsageError(f"--range: write LO,HI such as -10deg,15deg, got {fit_range!r}")
        range_rad = tuple(parse_angle(p, field="--range") for p in parts)
    result = fit_curve(_simulate(loaded, "fit", quiet), degree, floor, range_rad, DIRECTIONS[direction])
    _emit_json(json_path, {"study": loaded.name, **result.to_dict()})
    if json_path != "-":
        click.echo(fit_text(result))


@cli.command()
@_study_options
@click.option("--model", type=click.Choice(["curve", "quadratic"]), default="curve", show_default=True,
              help="CTE torque from the simulated curve or from its quadratic fit.")
@click.option("--verify", "with_verify", is_flag=True,
              help="Add the plane-stress continuum check of the torque at both range ends (minutes).")
@click.option("--verify-tolerance", type=NUMBER, default=5.0, show_default=True, metavar="PERCENT",
              help="Largest accepted torque difference beam vs continuum.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the checks as JSON ('-' for stdout).")
@click.option("--measured", "measured_path", metavar="RIG.csv", help="Rig data: the measured spring beside the model.")
@quiet_option
@click.pass_context
def validate(ctx, study, thickness, material, max_angle, step, elements, model, with_verify, verify_tolerance,
             json_path, measured_path, quiet):
    """Pass/fail of the study's [requirements] (a joint of two such CTEs, or a wrist study's coupler);
    exit 1 on any fail. A CTE verdict is checked on a refined beam mesh and, where it would change,
    taken on the refined mesh."""
    _check_writable(json_path)
    from .errors import StudyError
    from .elbow.validation import validate_converged
    from .checks import validation_table
    from .study.wrist import is_wrist_study

    if is_wrist_study(study):
        _reject_cte_options(ctx, ("thickness", "material", "max_angle", "step", "elements", "model", "with_verify",
                                  "verify_tolerance", "measured_path"))
        _validate_wrist(ctx, study, json_path)
        return
    loaded = _load(study, thickness, material, max_angle, step, elements)
    if loaded.requirements is None:
        raise StudyError(f"{study}: no [requirements] table to validate against")
    simulated = _simulate(loaded, "validate", quiet)
    verification = None
    if with_verify:
        from .spring.verify import verify_study

        verification = verify_study(loaded, _range_ends(loaded), tolerance=verify_tolerance / 100.0)
    result, judged, simulated, mesh = validate_converged(loaded, model, verification, simulated,
                                                         solve=lambda s: _simulate(s, "validate", quiet))
    measured = _measured(judged, simulated, measured_path)
    _emit_json(json_path, {"study": loaded.name, **result.to_dict(), "elements": judged.analysis.elements,
                           "mesh": mesh.to_dict(),
                           **({"measured": measured.to_dict()} if measured else {})})
    if json_path != "-":
        click.echo(f"{loaded.name}: joint of two CTEs, {loaded.material.name}, H = {loaded.cte.thickness_mm:g} mm, "
                   f"{judged.analysis.elements} beam elements")
        click.echo(validation_table(result))
        if measured:
            from .report.calibration import measured_text

            click.echo(measured_text(measured))
    if not result.passed:
        ctx.exit(EXIT_FAILED)


def _measured(loaded, simulated, measured_path):
    """The measured spring of ``--measured`` beside the simulated curve (None without it)."""
    if not measured_path:
        return None
    from .spring.calibration import compare_measured, read_measurement

    return compare_measured(loaded, simulated, read_measurement(measured_path))


def _reject_cte_options(ctx, names):
    """A wrist study has no CTE to override: refuse CTE-only options the user gave."""
    for name in names:
        if ctx.get_parameter_source(name) == click.core.ParameterSource.COMMANDLINE:
            option = next(p for p in ctx.command.params if p.name == name).opts[0]
            raise click.UsageError(f"{option} applies to CTE studies only, not to a wrist study")


def _validate_wrist(ctx, study, json_path):
    from .errors import StudyError
    from .checks import validation_table
    from .study.wrist import load_wrist_study
    from .wrist.validation import validate_wrist

    loaded = load_wrist_study(study)
    if loaded.requirements is None:
        raise StudyError(f"{study}: no [requirements] table to validate against")
    result = validate_wrist(loaded)
    _emit_json(json_path, {"study": loaded.name, **result.to_dict()})
    if json_path != "-":
        requirements, transmission = loaded.requirements, loaded.transmission
        click.echo(f"{loaded.name}: VS-Wrist coupler, springs {transmission.spring_rate_N_per_mm:g} N/mm, motor limit "
                   f"{requirements.motor_torque_limit_Nmm or transmission.motor_torque_limit_Nmm:g} N*mm, "
                   f"postures tilted up to {math.degrees(requirements.tilt_range_rad):g} deg")
        click.echo(validation_table(result))
    if not result.passed:
        ctx.exit(EXIT_FAILED)


@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--out", "out_path", metavar="PATH.toml", help="Optimised study (default NAME_optimized.toml here).")
@click.option("--report", "report_path", metavar="PATH|-", help="JSON report: history, constraints, status.")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Before/after torque and stiffness.")
@click.option("--method", type=click.Choice(["local", "global"]), help="Override optimize.method.")
@click.option("--workers", type=WHOLE, help="Processes for the global method (-1: all cores).")
@click.option("--seed", type=WHOLE, help="Override optimize.seed.")
@click.option("--max-iterations", type=WholeType(min=1), help="Override optimize.max_iterations.")
@click.option("--resume", is_flag=True, help="Continue an interrupted run from its evaluation history (OUT.history.jsonl).")
@quiet_option
def optimize(study, out_path, report_path, plot_path, method, workers, seed, max_iterations, resume, quiet):
    """Optimise the design (CTE, or a wrist study's transmission) over the study's [optimize]
    variables; without [optimize.variables] design a CTE from its requirement. An interrupted run
    leaves the best design so far in OUT and its evaluation history in OUT.history.jsonl, which
    --resume continues from."""
    from pathlib import Path

    out_path = out_path or f"{Path(study).stem}_optimized.toml"
    _check_writable(report_path, plot_path, derived=[("--out", out_path)])

    from .report import optimize as report
    from .errors import StudyError
    from .optimize.core import optimize_study
    from .optimize.journal import EvaluationJournal, journal_path, study_fingerprint
    from .optimize.requirement import RequirementError, unmet_requirement
    from .study.cte import study_to_toml
    from .report import wrist as wrist_report
    from .study.wrist import is_wrist_study, load_wrist_study, wrist_study_to_toml

    if is_wrist_study(study):
        loaded, to_toml, plot_png = load_wrist_study(study), wrist_study_to_toml, wrist_report.optimization_plot_png
    else:
        loaded, to_toml, plot_png = _load(study, requirement=True), study_to_toml, report.optimization_plot_png
    if loaded.optimize is None:
        raise StudyError(f"{study}: no [optimize] table")
    changes = {k: v for k, v in (("method", method), ("workers", workers), ("seed", seed),
                                 ("max_iterations", max_iterations)) if v is not None}
    if changes:
        loaded = dataclasses.replace(loaded, optimize=dataclasses.replace(loaded.optimize, **changes))
    journal = EvaluationJournal(journal_path(out_path), study_fingerprint(loaded), resume)

    def keep_best(best_study, evaluation, evaluations):
        _write(out_path, to_toml(best_study, f"interrupted ctedesign optimize from {_printable_name(study)}: the "
                                             f"best design of {evaluations} evaluations "
                                             f"({'feasible' if evaluation.feasible else 'infeasible'}); "
                                             f"continue with --resume"))
        click.echo(f"optimize: interrupted; the best design so far is written to {out_path}, the evaluation "
                   f"history kept in {journal.path} (continue with --resume)", err=True)

    try:
        with Progress("optimize", "evaluations", quiet) as progress:
            result = optimize_study(loaded, progress, replay=journal.replay, journal=journal, interrupted=keep_best)
    except RequirementError as error:
        journal.close(remove=True)
        if error.closest is None:
            raise
        _write(out_path, to_toml(error.closest, f"closest design to the requirement of {_printable_name(study)} "
                                                f"found by ctedesign optimize: {error}"))
        raise SolverError(f"{error} to {out_path}") from None
    finally:
        journal.close()
    journal.close(remove=True)
    header = (f"optimised by ctedesign optimize from {_printable_name(study)}: objective "
              f"{loaded.optimize.objective}, {result.method}, {result.status}; "
              f"{result.verdict if result.feasible else 'INFEASIBLE (closest design found)'}")
    _write_all([(out_path, to_toml(result.study, header)),
                (report_path, report_path and _json_text({"study": loaded.name, "output": out_path,
                                                          **result.to_dict()})),
                (plot_path if result.best_curve is not None else None, plot_path and plot_png(result))])
    if report_path != "-":
        click.echo(report.optimization_text(result))
        click.echo(f"optimised study written to {out_path}")
    unmet = unmet_requirement(result) if loaded.optimize.from_requirement else None
    if unmet:
        raise SolverError(f"{unmet}; it is written to {out_path}")
    if not result.feasible:
        blocking = result.blocking_constraint
        detail = result.best.error or f"{blocking} = {result.best.constraints[blocking]:.3g}, needs >= 0"
        raise SolverError(f"infeasible: the closest design found violates {blocking} ({detail}); "
                          f"it is written to {out_path}")
    if result.mesh_changed:
        raise SolverError(f"not converged in the mesh: the optimum's {', '.join(result.mesh_changed)} constraint turns between held and violated on "
                          f"{result.mesh['refined_elements']} beam elements (the study has {result.mesh['elements']}); "
                          f"re-run with [analysis] elements = {result.mesh['refined_elements']}; it is written to {out_path}")
    if result.target_met is False:
        raise SolverError(f"target missed: the closest design found is {100 * result.best.metrics['target_error']:.3g} % "
                          f"off the objective's target; it is written to {out_path}")
    if result.caveats:
        more = len(result.caveats) - 1
        raise SolverError(f"the optimised design meets its constraints but is {result.caveats[0]}"
                          f"{f' (and {more} more)' if more else ''}; [optimize] design_checks enforces them")

@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--measured", "measured_path", metavar="RIG.csv",
              help="Rig data: angle_deg or angle_rad, torque_Nmm, optional time_s (a dynamic loop).")
@click.option("--joint-range", metavar="LO,HI", help="Instead of rig data: a measured joint stiffness range "
              "(e.g. 2417,15830 of Table 1); which single parameter reaches it? "
              f"{STIFFNESS.unit_help()}")
@click.option("--parameters", metavar="A,B", help="What to fit, of E_MPa, thickness_mm, retardation_time_s "
              "(default E_MPa; E_MPa,retardation_time_s for a loop).")
@click.option("--out", "out_path", metavar="PATH.toml", help="Calibrated study (default NAME_calibrated.toml here).")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the calibration as JSON ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Measured, calibrated and uncalibrated model.")
@click.option("--force", is_flag=True, help="Write the calibrated study even when the fit is refused.")
def calibrate(study, measured_path, joint_range, parameters, out_path, json_path, plot_path, force):
    """Fit material and geometry to a spring measured on the rig; write the calibrated study.
    A fit that ends at a search bound, leaves a parameter undetermined or misses the data is
    refused (exit 1, no study; --force writes it anyway)."""
    from pathlib import Path

    default_out = None if out_path or joint_range is not None else f"{Path(study).stem}_calibrated.toml"
    _check_writable(json_path, plot_path, derived=[("--out", default_out)])

    if (measured_path is None) == (joint_range is None):
        raise click.UsageError("give --measured RIG.csv or --joint-range LO,HI")
    if joint_range is not None:
        if parameters or out_path or plot_path or force:
            raise click.UsageError("--joint-range checks the study as it is: no --parameters, --out, --plot or --force")
        _joint_range_check(study, joint_range, json_path)
        return

    from .spring.calibration import calibrate as fit, calibrated_toml, read_measurement
    from .report.calibration import calibration_plot_png, calibration_text, joint_ranges
    from .spring.pipeline import static_curve

    loaded = _load(study)
    measurement = read_measurement(measured_path)
    names = [n.strip() for n in parameters.split(",")] if parameters is not None else None
    with Progress("calibrate", "model evaluations") as progress:
        result = fit(loaded, measurement, names, progress)
    out_path = out_path or default_out
    fitted = ", ".join(f"{p.name} {p.initial:.6g} -> {p.value:.6g} +- {p.standard_error:.3g} {p.unit}"
                       for p in result.parameters)
    verdict = result.verdict
    header = (f"calibrated by ctedesign calibrate from {_printable_name(study)} against "
              f"{_printable_name(measured_path)}: "
              f"{fitted}; residual RMS {result.residual_rms_Nmm:.4g} N*mm"
              + ("" if result.identifiable else "; NOT IDENTIFIABLE separately (see the correlation)")
              + ("" if verdict.passed else f"; REFUSED by the fit check, written with --force: {verdict.summary()}"))
    calibrated_curve = static_curve(result.study)
    joint = joint_ranges(result)
    written = verdict.passed or force
    document = {"study": loaded.name, "output": out_path if written else None, **result.to_dict(),
                "joint_stiffness_Nmm_per_rad": joint,
                "calibrated_curve": {k: v for k, v in calibrated_curve.to_dict().items()
                                     if k in ("angle_deg", "torque_Nmm")}}
    _write_all([(written and out_path, written and calibrated_toml(result, header)),
                (json_path, json_path and _json_text(document)),
                (plot_path, plot_path and calibration_plot_png(
                    result, calibrated_curve, static_curve(loaded),
                    f"{loaded.name} calibrated against {_printable_name(measured_path)}"))])
    if json_path != "-":
        click.echo(calibration_text(result, joint))
        if written:
            click.echo(f"calibrated study written to {out_path}")
    if not verdict.passed:
        if not force:
            raise SolverError(f"calibration refused: {verdict.summary()} (no study written; --force writes it anyway)")
        click.echo(f"warning: calibration refused but written (--force): {verdict.summary()}", err=True)
    for a, b, rho in result.not_identifiable:
        click.echo(f"warning: {a} and {b} are not identifiable separately from this data (correlation {rho:+.4f})",
                   err=True)


def _joint_range_check(study, joint_range, json_path):
    from .spring.calibration import table1_check
    from .report.calibration import table1_text

    parts = joint_range.split(",")
    # each end under the magnitude rule, named by the option (parse_quantity's error)
    target = tuple(parse_quantity(v, "stiffness", field="--joint-range") for v in parts) if len(parts) == 2 else ()
    if len(target) != 2 or not (math.isfinite(target[0]) and 0 < target[0] < target[1] < math.inf):
        raise click.UsageError(f"--joint-range: write LO,HI in N*mm/rad with 0 < LO < HI, got {joint_range[:80]!r}")
    loaded = _load(study)
    with Progress("calibrate", "joint curves") as progress:
        check = table1_check(loaded, target, progress)
    _emit_json(json_path, {"study": loaded.name, **check})
    if json_path != "-":
        click.echo(table1_text(check))


@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--stl", "stl_path", metavar="PATH", help="Write the solid as binary STL.")
@click.option("--3mf", "threemf_path", metavar="PATH", help="Write the solid as 3MF.")
@click.option("--outline", "outline_path", metavar="PATH.dxf|.svg", help="Write the planar outline.")
@click.option("--step", "step_path", metavar="PATH.step", help="Write the exact solid as STEP for CAD (needs [cad]).")
@click.option("--tolerance", type=LENGTH, metavar="MM", help=f"Override export.tolerance_mm (chordal). {LENGTH.unit_help()}")
@click.option("--root-fillet", type=LENGTH, metavar="MM", help=f"Override export.root_fillet_mm. {LENGTH.unit_help()}")
@click.option("--thickness", type=LENGTH, metavar="MM", help=f"Override cte.thickness_mm. {LENGTH.unit_help()}")
@click.option("--force", is_flag=True, help="Write files even if printability limits are broken.")
def export(study, stl_path, threemf_path, outline_path, step_path, tolerance, root_fillet, thickness, force):
    """Printable solid (STL, 3MF), exact solid (STEP) and outline (DXF, SVG) of exactly the simulated geometry."""
    from pathlib import Path

    from .errors import DesignError
    from .spring.export import export_study
    from .geometry.exporters import OUTLINE_FORMATS
    from .report.cte import export_summary_text

    if outline_path and Path(outline_path).suffix.lower() not in OUTLINE_FORMATS:
        raise click.UsageError(f"--outline: {outline_path} must end in {' or '.join(OUTLINE_FORMATS)}")
    _check_writable(stl_path, threemf_path, outline_path, step_path)
    if step_path:
        from .geometry.step import require_ocp

        require_ocp()
    loaded = _load(study, thickness)
    export_changes = {}
    if tolerance is not None:
        export_changes["tolerance_mm"] = tolerance
    if root_fillet is not None:
        export_changes["root_fillet_mm"] = root_fillet
    if export_changes:
        loaded = loaded.replace_export(**export_changes)

    result = export_study(loaded)
    design = loaded.cte
    click.echo(f"{loaded.name}: {design.beams} beams, {loaded.material.name}, H = {design.thickness_mm:g} mm, "
               f"B = {design.width_mm:g} mm")
    click.echo(export_summary_text(result.summary()))
    if result.problems and not force:
        more = len(result.problems) - 1
        raise DesignError(f"not printable: {result.problems[0]}{f' (and {more} more)' if more else ''}; "
                          "--force writes the files anyway")
    if result.problems:
        click.echo(f"warning: --force: writing despite {len(result.problems)} broken printability "
                   "limit(s)", err=True)
    outputs = [(stl_path, result.stl), (threemf_path, result.threemf),
               (outline_path, lambda: result.outline(Path(outline_path).suffix)), (step_path, result.step)]
    files = [(path, make()) for path, make in outputs if path]
    _write_all(files)
    for path, _ in files:
        click.echo(f"wrote {path}")


@cli.command()
@_study_options
@click.option("--json", "json_path", metavar="PATH|-", help="Write the loop and the identification as JSON.")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot the loop, the static curve and the eq 10 fit.")
@quiet_option
def hysteresis(study, thickness, material, max_angle, step, elements, json_path, plot_path, quiet):
    """Damped CTE under the rig's sinusoidal rotation: hysteresis loop and b1 of eq 10 (Exudyn)."""
    _check_writable(json_path, plot_path)
    from .spring.pipeline import identify_cte
    from .report.cte import hysteresis_json, hysteresis_plot_png, hysteresis_text

    loaded = _load(study, thickness, material, max_angle, step, elements)
    with Progress("hysteresis", quiet=quiet) as progress:
        identified = identify_cte(loaded, progress=progress)
    _write_all([(json_path, json_path and _json_text(hysteresis_json(identified, loaded))),
                (plot_path, plot_path and hysteresis_plot_png(identified,
                                                              f"{loaded.name}: {loaded.material.name} hysteresis"))])
    if json_path != "-":
        click.echo(hysteresis_text(identified, loaded))


@cli.group()
def control():
    """Closed-loop simulations of the joint controllers."""


CASE_CHOICES = ["a", "b", "c", "all"]


@control.command("elbow", short_help="Elbow controllers a/b/c and the Sect. 6 experiments.")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--case", type=click.Choice(CASE_CHOICES), default="all", show_default=True,
              help="a: static FL without damping, b: static FL with damping, c: dynamic FL.")
@click.option("--uncertainty", "uncertainties", multiple=True, metavar="SPEC",
              help="Controller model error: exact, all=+20% or b1=+20%,a2=-20%,J_q=+20% (repeatable; "
                   "default: exact, all=+20%, all=-20%).")
@click.option("--experiment", type=click.Choice(["sine", "step", "all"]), default="all", show_default=True)
@click.option("--plant", "plant_model", type=click.Choice(["curve", "quadratic"]), default="curve",
              show_default=True, help="CTE torque of the plant: the simulated curve or the quadratic fit.")
@click.option("--sample-rate", type=NumberType(min=0), metavar="HZ",
              help="Override the controller rate; 0 for continuous feedback.")
@click.option("--position-noise", type=ANGLE, help=f"Measurement noise on the positions (std). {ANGLE_UNIT_HELP}")
@click.option("--velocity-noise", type=NumberType(min=0), metavar="RAD/S", help="Noise on the velocities (std).")
@click.option("--seed", type=WHOLE, help="Seed of the measurement noise.")
@click.option("--duration", type=NumberType(min=0, min_open=True), metavar="S", help="Override the duration.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the runs (metrics and 100 Hz series) as JSON.")
@click.option("--plot", "plot_prefix", metavar="PREFIX", help="Write PREFIX_sine.png and PREFIX_step.png.")
@quiet_option
def control_elbow(study, case, uncertainties, experiment, plant_model, sample_rate, position_noise, velocity_noise,
                  seed, duration, json_path, plot_prefix, quiet):
    """Elbow position and stiffness control, cases a/b/c, the Sect. 6 experiments of seed 000."""
    from .elbow.experiments import DEFAULT_UNCERTAINTIES, EXPERIMENTS, ElbowControlSettings, Uncertainty

    experiments = EXPERIMENTS if experiment == "all" else (experiment,)
    plots = {name: f"{plot_prefix}_{name}.png" for name in experiments} if plot_prefix else {}
    _check_writable(json_path, derived=[(f"--plot ({path})", path) for path in plots.values()])
    from .elbow.control import CASES
    from .spring.pipeline import elbow_control_study
    from .report.elbow_control import elbow_control_json, elbow_control_plot_png, elbow_control_text

    loaded = _load(study)
    settings = loaded.elbow_control or ElbowControlSettings()
    changes = {k: v for k, v in (("position_noise_rad", position_noise), ("velocity_noise_rad_per_s", velocity_noise),
                                 ("seed", seed), ("duration_s", duration)) if v is not None}
    if sample_rate is not None:
        changes["sample_rate_Hz"] = sample_rate or None
    if changes:
        settings = dataclasses.replace(settings, **changes)
    loaded = dataclasses.replace(loaded, elbow_control=settings)
    scenarios = tuple(Uncertainty.parse(u) for u in uncertainties) or DEFAULT_UNCERTAINTIES
    cases = CASES if case == "all" else (case,)
    with Progress("control elbow", "runs", quiet) as progress:
        result, identified = elbow_control_study(loaded, cases, scenarios, plant_model, progress,
                                                 experiments=experiments)
    _write_all([(json_path, json_path and _json_text(elbow_control_json(result, identified, loaded)))]
               + [(path, elbow_control_plot_png(result, name, f"{loaded.name}: {name} experiment"))
                  for name, path in plots.items()])
    if json_path != "-":
        click.echo(elbow_control_text(result, identified))
    outside = [r for r in result.runs if not r.within_cte_range]
    if outside:
        click.echo(f"warning: {len(outside)} runs deflected a CTE beyond the simulated range "
                   "(widen [analysis] or lower the references)", err=True)
    for warning in result.warnings:
        click.echo(f"warning: {warning}", err=True)


@control.command("wrist", short_help="Wrist P control, the Sect. 8.5 experiment and eq 28.")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--preload", "preloads", type=LIMIT_ANGLE, multiple=True,
              help=f"delta_ref of a stiffness level; repeat (default: the study's four, e.g. 0rad 0.2rad ...). {ANGLE_UNIT_HELP}")
@click.option("--sample-rate", type=NumberType(min=0, min_open=True), metavar="HZ",
              help="Override the P-loop rate.")
@click.option("--quick", is_flag=True, help="Coarse run: 50 Hz, a 2 s circle, 0.5 s ramps.")
@click.option("--radius", type=LIMIT_ANGLE, help=f"Override the circle radius. {ANGLE_UNIT_HELP}")
@click.option("--center", nargs=2, type=ANGLE, metavar="AY AZ", help=f"Circle centre (alpha_y, alpha_z), e.g. 0 40deg. {ANGLE_UNIT_HELP}")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the runs (metrics and 50 Hz series) as JSON.")
@click.option("--plot", "plot_prefix", metavar="PREFIX", help="Write PREFIX_circles.png and PREFIX_series.png.")
@quiet_option
def control_wrist(study, preloads, sample_rate, quick, radius, center, json_path, plot_prefix, quiet):
    """Wrist P control and the Sect. 8.5 experiment of seed 001: circles loaded and unloaded, eq 28."""
    plots = {name: f"{plot_prefix}_{name}.png" for name in ("circles", "series")} if plot_prefix else {}
    _check_writable(json_path, derived=[(f"--plot ({path})", path) for path in plots.values()])
    from .wrist.experiments import WristControlSettings, run_wrist_experiment
    from .report.wrist_control import wrist_circles_plot_png, wrist_control_json, wrist_control_text, wrist_series_plot_png
    from .study.wrist import load_wrist_study

    loaded = load_wrist_study(study)
    settings = loaded.control or WristControlSettings()
    if quick:
        settings = settings.quick()
    if sample_rate is not None:
        settings = dataclasses.replace(settings, sample_rate_Hz=sample_rate)
    if radius is not None or center:
        settings = dataclasses.replace(settings, circle_center_rad=center or settings.circle_center_rad,
                                       circle_radius_rad=settings.circle_radius_rad if radius is None else radius)
    with Progress("control wrist", "runs", quiet) as progress:
        result = run_wrist_experiment(loaded, settings, preloads or None, progress)
    _write_all([(json_path, json_path and _json_text(wrist_control_json(result)))]
               + ([(plots["circles"], wrist_circles_plot_png(result, loaded.geometry, f"{loaded.name}: Sect. 8.5")),
                   (plots["series"], wrist_series_plot_png(result, f"{loaded.name}: stiffest preload"))] if plots else []))
    if json_path != "-":
        click.echo(wrist_control_text(result))


@cli.command("report")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", required=True, metavar="DIR", help="Folder for report.md and its figures.")
@click.option("--quick", is_flag=True, help="Coarser hysteresis and shorter control runs.")
@click.option("--verify", is_flag=True, help="Add the plane-stress continuum check at the study's +-max angle (slow).")
@click.option("--measured", "measured_path", metavar="RIG.csv", help="Rig data: the measured spring beside the model.")
@click.option("--html", "with_html", is_flag=True, help="Also write report.html, self-contained (figures inline).")
@quiet_option
@click.pass_context
def report_command(ctx, study, out_dir, quick, verify, measured_path, with_html, quiet):
    """Run the whole chain for a study and write one Markdown report with its figures into DIR;
    exit 1 when its verdict is FAIL (as validate)."""
    from pathlib import Path

    from .report.document import REPORT_FILES, build_report

    names = [name for name in REPORT_FILES if with_html or name != "report.html"]
    out = _check_out_dir(out_dir)
    _check_output_options(*[(f"--out ({out / name})", str(out / name)) for name in names], new_folder=out_dir)
    with Progress("report", quiet=quiet) as progress:
        document = build_report(study, quick, verify, progress, measured_path)
    try:
        out.mkdir(exist_ok=True)
    except OSError as error:
        raise click.UsageError(f"cannot create {out}: {error.strerror or error}") from None
    _write_all([(str(out / name), png) for name, png in document.figures.items()]
               + [(str(out / "report.md"), document.markdown)]
               + ([(str(out / "report.html"), document.html)] if with_html else []))
    click.echo(f"wrote {out / 'report.md'} and {len(document.figures)} figures "
               f"({', '.join(document.figures)})")
    if with_html:
        click.echo(f"wrote {out / 'report.html'}")
    if document.failures is not None:
        click.echo(document.verdict)
        for caveat in document.caveats:
            click.echo(f"caveat: {caveat}")
    if not document.passed:
        ctx.exit(EXIT_FAILED)


@cli.command()
@_study_options
@click.option("--angles", metavar="A,B,...", help=f"Hub angles to compare (default: both ends of the range). {ANGLE_UNIT_HELP}")
@click.option("--mesh-size", type=LENGTH, metavar="MM", help=f"Starting fine element size (default H/2). {LENGTH.unit_help()}")
@click.option("--order", type=click.Choice(["1", "2"]), default="2", show_default=True, help="Triangle order.")
@click.option("--no-refine", is_flag=True, help="One mesh only, no refinement study.")
@click.option("--tolerance", type=NUMBER, default=5.0, show_default=True, metavar="PERCENT",
              help="Largest accepted torque difference beam vs continuum.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the comparison as JSON ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot beam curve and continuum points.")
@click.option("--law", type=click.Choice(["neo-hookean", "svk"]),
              help="Hyperelastic law (default: the material's; neo-Hookean for TPU, St Venant-Kirchhoff else).")
@click.option("--3d", "solid", is_flag=True, help="Extruded half-width 3D model (P2 tetrahedra) instead of plane stress.")
@click.option("--layers", type=WholeType(min=1), default=2, show_default=True,
              help="With --3d: element layers over the half width.")
@quiet_option
@click.pass_context
def verify(ctx, study, thickness, material, max_angle, step, elements, angles, mesh_size, order, no_refine,
           tolerance, json_path, plot_path, law, solid, layers, quiet):
    """FE of the printed outline (plane stress, or 3D with --3d) against the beam model; exit 1 if they disagree."""
    _check_writable(json_path, plot_path)
    from .spring.verify import verify_study
    from .report.continuum import verification_plot_png, verification_text

    loaded = _load(study, thickness, material, max_angle, step, elements)
    if angles is None:
        angle_list = _range_ends(loaded)
    else:
        angle_list = [parse_angle(a, field="--angles") for a in angles.split(",")]
    with Progress("verify", quiet=quiet) as progress:
        result = verify_study(loaded, angle_list, mesh_size, int(order), tolerance / 100.0, not no_refine, progress,
                              law=law, solid=solid, layers=layers)
    _write_all([(json_path, json_path and _json_text(result.to_dict())),
                (plot_path, plot_path and verification_plot_png(result, _simulate(loaded, "verify", quiet)))])
    if json_path != "-":
        click.echo(verification_text(result))
    if not result.agrees:
        ctx.exit(EXIT_FAILED)


@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", required=True, metavar="DIR", help="Directory of the results (DIR/sweep.sqlite).")
@click.option("--jobs", type=WholeType(min=1), help="Worker processes (default: all cores; 1 runs here). "
              "With --scheduler local: the cluster's workers.")
@click.option("--scheduler", metavar="ADDRESS|local", help="Run on the dask.distributed scheduler at ADDRESS; "
              "'local' starts a LocalCluster on 127.0.0.1.")
@click.option("--resume", is_flag=True, help="Continue the sweep in DIR; an error if there is none. "
              "(A sweep of the same study in DIR is continued anyway.)")
@quiet_option
def sweep(study, out_dir, jobs, scheduler, resume, quiet):
    """Simulate, fit and check every point of the study's [sweep]; rows go to DIR/sweep.sqlite."""
    from pathlib import Path

    from .errors import StudyError
    from .sweep.runners import run_sweep
    from .sweep.store import DATABASE_NAME

    _check_out_dir(out_dir)
    _check_output_options((f"--out ({Path(out_dir) / DATABASE_NAME})", str(Path(out_dir) / DATABASE_NAME)),
                          new_folder=out_dir)
    loaded = _load(study)
    if loaded.sweep is None:
        raise StudyError(f"{study}: no [sweep] table")
    with Progress("sweep", "points", quiet) as progress:
        result = run_sweep(loaded, out_dir, jobs=jobs, scheduler=scheduler, resume=resume, progress=progress)
    counts = result.counts
    click.echo(f"{result.study_name}: {result.total} points ({result.computed} computed now on {result.backend} "
               f"at {result.rate_points_per_s:.2f} points/s, {result.skipped} already stored): ok {counts['ok']}, "
               f"invalid {counts['invalid']}, failed {counts['failed']}; passed {counts['passed']}")
    click.echo(f"results in {result.directory / DATABASE_NAME} (ctedesign sweep-report {result.directory})")


@cli.command("sweep-report")
@click.argument("directory", type=click.Path(file_okay=False))
@click.option("--csv", "csv_path", metavar="PATH|-", help="Every row as CSV ('-' for stdout).")
@click.option("--parquet", "parquet_path", metavar="PATH", help="Every row as Parquet (needs pyarrow).")
@click.option("--plot", "plot_path", metavar="PATH.png",
              help="k_max vs k_min by stress margin, torque of the best, Pareto front of span vs stress.")
@click.option("--sort", "sort_column", default="stiffness_span_Nmm_per_rad", show_default=True, metavar="COLUMN",
              help="Rank the computed points by this column (passing ones first).")
@click.option("--ascending", is_flag=True, help="Smallest first (default: largest first).")
@click.option("--top", type=WholeType(min=1), default=10, show_default=True, help="Best designs shown and plotted.")
def sweep_report(directory, csv_path, parquet_path, plot_path, sort_column, ascending, top):
    """Table of a sweep's best designs by a column; CSV, Parquet and plots of all its rows."""
    _check_writable(csv_path, parquet_path, plot_path)
    from .report.sweep import sweep_csv, sweep_parquet, sweep_plot_png, sweep_text
    from .sweep.results import best_rows, load_results, point_study

    results = load_results(directory)
    best = best_rows(results, sort_column, top, ascending)
    if parquet_path:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise click.UsageError("--parquet needs pyarrow: pip install 'ctedesign[parquet]'") from None
    plot = None
    if plot_path:
        curves = [point_study(results, row).torque_curve() for row in best[:5]]
        plot = sweep_plot_png(results, best[:5], curves)
    _write_all([(csv_path, csv_path and sweep_csv(results)),
                (parquet_path, parquet_path and sweep_parquet(results)), (plot_path, plot)])
    if csv_path != "-":
        click.echo(sweep_text(results, best, sort_column, ascending))


@cli.command()
def materials():
    """List the built-in materials."""
    click.echo(f"{'name':<6} {'E MPa':>8} {'nu':>5} {'limit MPa':>10} {'density kg/m3':>14} {'damping N*s/mm':>15}"
               f" {'tau_d s':>8}")
    for m in BUILTIN_MATERIALS.values():
        damping = "-" if m.damping_Ns_per_mm is None else f"{m.damping_Ns_per_mm:g}"
        retardation = "-" if m.retardation_time_s is None else f"{m.retardation_time_s:g}"
        click.echo(f"{m.name:<6} {m.E_MPa:8g} {m.nu:5.2f} {m.stress_limit_MPa:10g} "
                   f"{m.density_t_per_mm3 * 1e12:14g} {damping:>15} {retardation:>8}")
        click.echo(f"       source: {m.source}")


# ------------------------------------------------------------------------------------- wrist
@cli.group()
def wrist():
    """The VS-Wrist: elastic transmission, kinematics and stiffness (seed 001)."""


@wrist.command("transmission")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--max-deflection", type=LIMIT_ANGLE, help=f"Range +-ANGLE of delta, e.g. 0.6rad. {ANGLE_UNIT_HELP}")
@click.option("--step", type=ANGLE, help=f"Deflection step, e.g. 0.05rad. {ANGLE_UNIT_HELP}")
@click.option("--exudyn", "with_exudyn", is_flag=True, help="Also solve the Exudyn model and compare.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the curve as JSON ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot torque and stiffness.")
def wrist_transmission(study, max_deflection, step, with_exudyn, json_path, plot_path):
    """Torque and stiffness of one leg's transmission against the deflection delta."""
    _check_writable(json_path, plot_path)
    from .study.wrist import load_wrist_study
    from .wrist.analysis import transmission_curve
    from .report.wrist import transmission_plot_png, transmission_table

    loaded = load_wrist_study(study)
    curve = transmission_curve(loaded.transmission,
                               loaded.max_deflection_rad if max_deflection is None else max_deflection,
                               loaded.step_rad if step is None else step, with_exudyn)
    _write_all([(json_path, json_path and _json_text(curve)),
                (plot_path, plot_path and transmission_plot_png(curve, f"{loaded.name}: elastic transmission of one leg"))])
    if json_path != "-":
        click.echo(transmission_table(curve))


@wrist.command("ik")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--posture", nargs=2, type=ANGLE, required=True, metavar="AY AZ",
              help=f"alpha_y alpha_z, e.g. 20deg -10deg. {ANGLE_UNIT_HELP}")
@click.option("--preload", type=LIMIT_ANGLE, default=0.0, help=f"delta_ref for the motor references (eq 22). {ANGLE_UNIT_HELP}")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the result as JSON ('-' for stdout).")
def wrist_ik(study, posture, preload, json_path):
    """Joint angles of the three legs and motor references for a posture."""
    _check_writable(json_path)
    from .study.wrist import load_wrist_study
    from .wrist.analysis import inverse_report
    from .report.wrist import kinematics_text

    report = inverse_report(load_wrist_study(study), posture, preload)
    _emit_json(json_path, report)
    if json_path != "-":
        click.echo(kinematics_text(report))


@wrist.command("fk")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--q1", nargs=2, type=ANGLE, required=True, metavar="QA QB",
              help=f"Measured first-joint angles of legs A and B (DH, 157.5deg is neutral). {ANGLE_UNIT_HELP}")
@click.option("--calibrated-at", "preload", type=LIMIT_ANGLE, help=f"Apply the eq 27 correction at this preload. {ANGLE_UNIT_HELP}")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the result as JSON ('-' for stdout).")
def wrist_fk(study, q1, preload, json_path):
    """Posture of the coupler from the two measured first-joint angles."""
    _check_writable(json_path)
    from .study.wrist import load_wrist_study
    from .wrist.analysis import forward_report
    from .report.wrist import kinematics_text

    report = forward_report(load_wrist_study(study), q1[0], q1[1], preload)
    _emit_json(json_path, report)
    if json_path != "-":
        click.echo(kinematics_text(report))


@wrist.command("stiffness")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--posture", nargs=2, type=ANGLE, default=(0.0, 0.0), metavar="AY AZ",
              help=f"Reference posture alpha_y alpha_z (default neutral). {ANGLE_UNIT_HELP}")
@click.option("--preload", type=LIMIT_ANGLE, multiple=True, help=f"delta_ref; repeat for a sweep (default 0..0.6 rad). {ANGLE_UNIT_HELP}")
@click.option("--no-load", is_flag=True, help="Skip the [load] payload.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the reports as JSON ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot the compliance ellipses.")
def wrist_stiffness(study, posture, preload, no_load, json_path, plot_path):
    """Coupler stiffness K_u, motor torques and payload deflection against the preload."""
    _check_writable(json_path, plot_path)
    from .study.wrist import load_wrist_study
    from .wrist.analysis import stiffness_sweep
    from .report.wrist import ellipse_plot_png, stiffness_table

    loaded = load_wrist_study(study)
    preloads = preload or tuple(0.1 * i for i in range(7))
    skipped = None if preload else []  # the default sweep stops where this posture saturates the motors
    reports = stiffness_sweep(loaded, posture, preloads, with_payload=not no_load, skipped=skipped)
    for message in skipped or ():
        click.echo(f"warning: left out: {message}", err=True)
    _write_all([(json_path, json_path and _json_text(reports)),
                (plot_path, plot_path and ellipse_plot_png(reports, f"{loaded.name}: compliance of the coupler"))])
    if json_path != "-":
        click.echo(stiffness_table(reports))


@wrist.command("workspace")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--preload", "preloads", type=LIMIT_ANGLE, multiple=True,
              help=f"delta_ref of one map; repeat (default 0rad and 0.5rad). {ANGLE_UNIT_HELP}")
@click.option("--step", type=ANGLE, default="5deg", show_default=True, help=f"Grid step in alpha_y and alpha_z. {ANGLE_UNIT_HELP}")
@click.option("--no-load", is_flag=True, help="Skip the [load] payload.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the maps as JSON ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Heat maps of the quantities, reachable boundary drawn.")
def wrist_workspace(study, preloads, step, no_load, json_path, plot_path):
    """Reachable postures, the limits that stop the others, K_u, motor and tendon margins and payload
    deflection over the whole workspace."""
    _check_writable(json_path, plot_path)
    import time

    from .report.wrist import workspace_plot_png, workspace_text
    from .study.wrist import load_wrist_study
    from .wrist.workspace import workspace_map

    loaded = load_wrist_study(study)
    started = time.perf_counter()
    with Progress("wrist workspace", "postures") as progress:
        result = workspace_map(loaded, preloads or (0.0, 0.5), step, with_payload=not no_load, progress=progress)
    elapsed = time.perf_counter() - started
    _write_all([(json_path, json_path and _json_text(result)),
                (plot_path, plot_path and workspace_plot_png(result,
                                                             f"{loaded.name}: workspace (reachable boundary in black)"))])
    if json_path != "-":
        click.echo(workspace_text(result, elapsed))


def _write(path: str, data: str | bytes):
    """Write one output file whole (:func:`_write_all`)."""
    _write_all([(path, data)])


def _write_all(files):
    """Write a command's outputs as one set: every ``(path, data)`` file whole, all renamed together
    once all are complete (fileio.write_atomic_many), or none of them; then the one that is '-'
    (stdout). A None path is skipped."""
    files = [(path, data) for path, data in files if path]
    try:
        write_atomic_many([(path, data) for path, data in files if path != "-"])
    except OSError as error:
        raise click.UsageError(f"cannot write {error.filename}: {error.strerror or error}") from None
    for path, data in files:
        if path == "-":
            click.echo(data, nl=False)


def _json_text(document) -> str:
    """A JSON document (a dict, or text already formatted), indented, with no NaN or inf."""
    import json

    return document if isinstance(document, str) else json.dumps(document, indent=2, allow_nan=False) + "\n"


class Terminated(BaseException):
    """SIGTERM or SIGHUP, raised in the main thread so that a command stops as on Ctrl-C: workers
    shut down, stores closed, no partial file (a BaseException: no ``except Exception`` holds it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def _stdout_to_devnull():
    """After a broken pipe: point stdout at /dev/null, so that the interpreter's last flush of what is
    still buffered does not fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout replaced by an object without a descriptor
        pass


def main(argv=None):
    """Entry point: run the CLI and turn every expected error into one line and an exit code.
    SIGTERM and SIGHUP end a command like Ctrl-C ("error: aborted"), with exit 128 + the signal."""
    import signal
    import threading
    import warnings

    handled = (signal.SIGTERM, signal.SIGHUP) if threading.current_thread() is threading.main_thread() else ()
    previous = {signum: signal.signal(signum, _raise_terminated) for signum in handled
                if signal.getsignal(signum) is not signal.SIG_IGN}  # nohup's inherited 'ignore' holds
    try:
        with warnings.catch_warnings():
            # numerical warnings (overflow, invalid value): results are checked for NaN and inf and
            # reported as one error line, not as a warning in front of it
            warnings.simplefilter("ignore", RuntimeWarning)
            code = cli.main(args=argv, prog_name="ctedesign", standalone_mode=False)
    except click.exceptions.Exit as done:
        code = done.exit_code
    except click.exceptions.Abort:
        click.echo("error: aborted", err=True)
        code = 128 + signal.SIGINT
    except Terminated as terminated:
        click.echo(f"error: aborted ({signal.Signals(terminated.signum).name})", err=True)
        code = 128 + terminated.signum
    except click.UsageError as error:
        click.echo(f"error: {error.format_message()}", err=True)
        code = EXIT_BAD_INPUT
    except click.ClickException as error:
        click.echo(f"error: {error.format_message()}", err=True)
        code = error.exit_code
    except (PipeClosed, BrokenPipeError):
        _stdout_to_devnull()
        click.echo("error: the output pipe was closed before the output ended (broken pipe)", err=True)
        code = EXIT_FAILED
    except (SolverError, StoreError) as error:
        click.echo(f"error: {error}", err=True)
        code = EXIT_FAILED
    except CtedesignError as error:
        click.echo(f"error: {error}", err=True)
        code = EXIT_BAD_INPUT
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    sys.exit(code or 0)


if __name__ == "__main__":
    main()
