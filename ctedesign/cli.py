"""Command-line interface. Thin: parse, call one library function, print or write."""

import dataclasses
import sys

import click

from . import __version__
from .errors import CtedesignError, SolverError
from .fileio import write_atomic
from .materials import BUILTIN_MATERIALS, builtin_material
from .units import parse_angle

EXIT_FAILED = 1  # the design or the simulation failed
EXIT_BAD_INPUT = 2  # the user's input is wrong


class AngleType(click.ParamType):
    """An angle such as 15deg or 0.26rad (plain numbers are degrees), converted to radians."""

    name = "angle"

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        try:
            return parse_angle(value, field=f"--{param.name.replace('_', '-')}" if param else "angle")
        except CtedesignError as error:
            self.fail(str(error), param, ctx)


ANGLE = AngleType()


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="ctedesign")
def cli():
    """Design compliant torsion elements (CTE) for variable-stiffness joints."""


def _study_options(command):
    """Options shared by the commands that simulate a study: override its design and analysis."""
    for option in reversed((
        click.option("--thickness", type=float, metavar="MM", help="Override cte.thickness_mm."),
        click.option("--material", metavar="NAME", help="Override the material by a built-in name."),
        click.option("--max-angle", type=ANGLE, help="Symmetric range +-ANGLE, e.g. 15deg."),
        click.option("--step", type=ANGLE, help="Output angle step, e.g. 1deg."),
        click.option("--elements", type=click.IntRange(min=2), help="Beam elements along the centre line."),
    )):
        command = option(command)
    return click.argument("study", type=click.Path(dir_okay=False))(command)


def _load(study, thickness=None, material=None, max_angle=None, step=None, elements=None):
    """Load a study and apply the command-line overrides (re-validated); warn on stderr."""
    from .study import load_study

    loaded = load_study(study)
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
    for warning in loaded.cte.warnings():
        click.echo(f"warning: {warning}", err=True)
    return loaded


def _simulate(loaded):
    """The study's torque curve; a failed point is an error for the commands built on the curve."""
    from .mechanics import torque_curve

    result = torque_curve(loaded.cte, loaded.material, loaded.analysis)
    if not result.all_converged:
        raise SolverError(f"{result.failures[0]} (run `ctedesign curve` to see which points)")
    return result


def _emit_json(path, text):
    if path == "-":
        click.echo(text, nl=False)
    elif path:
        _write(path, text)


@cli.command()
@_study_options
@click.option("--json", "json_path", metavar="PATH|-", help="Write the curve as JSON ('-' for stdout).")
@click.option("--csv", "csv_path", metavar="PATH", help="Write the curve as CSV.")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot torque, stiffness and stress.")
def curve(study, thickness, material, max_angle, step, elements, json_path, csv_path, plot_path):
    """Torque, stiffness and peak stress against hub rotation, both directions."""
    from .mechanics import torque_curve
    from .report import curve_csv, curve_json, curve_plot_png, curve_summary, curve_table, summary_text

    loaded = _load(study, thickness, material, max_angle, step, elements)
    result = torque_curve(loaded.cte, loaded.material, loaded.analysis)

    if json_path:
        _emit_json(json_path, curve_json(result, loaded))
    if csv_path:
        _write(csv_path, curve_csv(result))
    if plot_path:
        title = f"{loaded.name}: {loaded.material.name}, H = {loaded.cte.thickness_mm:g} mm, B = {loaded.cte.width_mm:g} mm"
        _write(plot_path, curve_plot_png(result, title))
    if json_path != "-":
        click.echo(f"{loaded.name}: {loaded.cte.beams} beams, {loaded.material.name}, "
                   f"H = {loaded.cte.thickness_mm:g} mm, B = {loaded.cte.width_mm:g} mm, "
                   f"{loaded.analysis.elements} elements")
        click.echo(curve_table(result))
        click.echo()
        click.echo(summary_text(curve_summary(result)))
    if not result.all_converged:
        raise SolverError(
            f"{result.failures[0]}; {int((~result.converged).sum())} of {len(result.converged)} points "
            "failed (try a smaller --step, more --elements or a smaller --max-angle)"
        )


DIRECTIONS = {"auto": None, "clockwise": -1, "counterclockwise": 1}


@cli.command()
@_study_options
@click.option("--degree", type=click.IntRange(min=1, max=9), default=2, show_default=True,
              help="2 is the paper's psi = a2 e^2 + a1 e; higher is a monotone polynomial.")
@click.option("--range", "fit_range", metavar="LO,HI", help="Deflection range to fit, e.g. -10deg,15deg.")
@click.option("--floor", type=float, metavar="N*mm/rad", help="Lowest allowed fitted stiffness psi'(e).")
@click.option("--direction", type=click.Choice(list(DIRECTIONS)), default="auto", show_default=True,
              help="Hub rotation that counts as positive deflection e; auto: the stiffening one.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the fit as JSON ('-' for stdout).")
def fit(study, thickness, material, max_angle, step, elements, degree, fit_range, floor, direction, json_path):
    """Fit the torque curve: psi(e) = a2 e^2 + a1 e with psi' >= floor (cvxpy)."""
    import json

    from .fitting import fit_curve
    from .report import fit_text

    loaded = _load(study, thickness, material, max_angle, step, elements)
    range_rad = None
    if fit_range is not None:
        parts = fit_range.split(",")
        if len(parts) != 2:
            raise click.UsageError(f"--range: write LO,HI such as -10deg,15deg, got {fit_range!r}")
        range_rad = tuple(parse_angle(p, field="--range") for p in parts)
    result = fit_curve(_simulate(loaded), degree, floor, range_rad, DIRECTIONS[direction])
    _emit_json(json_path, json.dumps({"study": loaded.name, **result.to_dict()}, indent=2) + "\n")
    if json_path != "-":
        click.echo(fit_text(result))


@cli.command()
@_study_options
@click.option("--model", type=click.Choice(["curve", "quadratic"]), default="curve", show_default=True,
              help="CTE torque from the simulated curve or from its quadratic fit.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the checks as JSON ('-' for stdout).")
@click.pass_context
def validate(ctx, study, thickness, material, max_angle, step, elements, model, json_path):
    """Pass/fail of the study's [requirements] for a joint of two such CTEs; exit 1 on any fail."""
    import json

    from .errors import StudyError
    from .fitting import fit_curve
    from .joint import CTECharacteristic
    from .validation import validate_joint, validation_table

    loaded = _load(study, thickness, material, max_angle, step, elements)
    if loaded.requirements is None:
        raise StudyError(f"{study}: no [requirements] table to validate against")
    simulated = _simulate(loaded)
    characteristic = (CTECharacteristic.from_curve(simulated) if model == "curve"
                      else CTECharacteristic.from_fit(fit_curve(simulated), simulated))
    result = validate_joint(characteristic, loaded.material, loaded.requirements)
    _emit_json(json_path, json.dumps({"study": loaded.name, **result.to_dict()}, indent=2) + "\n")
    if json_path != "-":
        click.echo(f"{loaded.name}: joint of two CTEs, {loaded.material.name}, H = {loaded.cte.thickness_mm:g} mm")
        click.echo(validation_table(result))
    if not result.passed:
        ctx.exit(EXIT_FAILED)


@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--out", "out_path", metavar="PATH.toml", help="Optimised study (default NAME_optimized.toml here).")
@click.option("--report", "report_path", metavar="PATH|-", help="JSON report: history, constraints, status.")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Before/after torque and stiffness.")
@click.option("--method", type=click.Choice(["local", "global"]), help="Override optimize.method.")
@click.option("--workers", type=int, help="Processes for the global method (-1: all cores).")
@click.option("--seed", type=int, help="Override optimize.seed.")
@click.option("--max-iterations", type=click.IntRange(min=1), help="Override optimize.max_iterations.")
def optimize(study, out_path, report_path, plot_path, method, workers, seed, max_iterations):
    """Optimise the design over the study's [optimize] variables and objective."""
    import json
    from pathlib import Path

    from .errors import StudyError
    from .optimize import optimize_study
    from .report import optimization_plot_png, optimization_text
    from .study import study_to_toml

    loaded = _load(study)
    if loaded.optimize is None:
        raise StudyError(f"{study}: no [optimize] table")
    changes = {k: v for k, v in (("method", method), ("workers", workers), ("seed", seed),
                                 ("max_iterations", max_iterations)) if v is not None}
    if changes:
        loaded = dataclasses.replace(loaded, optimize=dataclasses.replace(loaded.optimize, **changes))
    progress = None
    if sys.stderr.isatty():
        def progress(count):
            click.echo(f"\r{count} evaluations", err=True, nl=False)
    result = optimize_study(loaded, progress)
    if progress:
        click.echo(err=True)
    out_path = out_path or f"{Path(study).stem}_optimized.toml"
    header = (f"optimised by ctedesign optimize from {Path(study).name}: objective "
              f"{loaded.optimize.objective}, {result.method}, {result.status}; "
              f"{'feasible' if result.feasible else 'INFEASIBLE (closest design found)'}")
    _write(out_path, study_to_toml(result.study, header))
    _emit_json(report_path, json.dumps({"study": loaded.name, "output": out_path, **result.to_dict()},
                                       indent=2, allow_nan=False) + "\n")
    if plot_path and result.best_curve is not None:
        _write(plot_path, optimization_plot_png(result))
    if report_path != "-":
        click.echo(optimization_text(result))
        click.echo(f"optimised study written to {out_path}")
    if not result.feasible:
        blocking = result.blocking_constraint
        detail = result.best.error or f"{blocking} = {result.best.constraints[blocking]:.3g}, needs >= 0"
        raise SolverError(f"infeasible: the closest design found violates {blocking} ({detail}); "
                          f"it is written to {out_path}")


@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", required=True, metavar="DIR", help="Directory of the results (DIR/sweep.sqlite).")
@click.option("--jobs", type=click.IntRange(min=1), help="Worker processes (default: all cores; 1 runs here). "
              "With --scheduler local: the cluster's workers.")
@click.option("--scheduler", metavar="ADDRESS|local", help="Run on the dask.distributed scheduler at ADDRESS; "
              "'local' starts a LocalCluster on 127.0.0.1.")
@click.option("--resume", is_flag=True, help="Continue the sweep in DIR; an error if there is none. "
              "(A sweep of the same study in DIR is continued anyway.)")
def sweep(study, out_dir, jobs, scheduler, resume):
    """Simulate, fit and check every point of the study's [sweep]; rows go to DIR/sweep.sqlite."""
    from .errors import StudyError
    from .sweep import DATABASE_NAME, run_sweep

    loaded = _load(study)
    if loaded.sweep is None:
        raise StudyError(f"{study}: no [sweep] table")
    with _SweepProgress(sys.stderr.isatty()) as progress:
        result = run_sweep(loaded, out_dir, jobs=jobs, scheduler=scheduler, resume=resume, progress=progress)
    counts = result.counts
    click.echo(f"{result.study_name}: {result.total} points ({result.computed} computed now on {result.backend} "
               f"at {result.rate_points_per_s:.2f} points/s, {result.skipped} already stored): ok {counts['ok']}, "
               f"invalid {counts['invalid']}, failed {counts['failed']}; passed {counts['passed']}")
    click.echo(f"results in {result.directory / DATABASE_NAME} (ctedesign sweep-report {result.directory})")


class _SweepProgress:
    """Progress bar with rate and ETA on stderr when it is a terminal; silent otherwise."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.bar = None
        self.first = None

    def __enter__(self):
        return self if self.enabled else None

    def __call__(self, done: int, total: int):
        import time

        if self.bar is None:
            self.first, self.start = done, time.perf_counter()
            label = f"sweep ({done} of {total} already stored)" if done else "sweep"
            self.bar = click.progressbar(length=max(total - done, 1), label=label, file=sys.stderr,
                                         show_eta=True, show_pos=True, item_show_func=lambda text: text)
            self.bar.__enter__()
            return
        elapsed = time.perf_counter() - self.start
        rate = (done - self.first) / elapsed if elapsed > 0 else 0.0
        self.bar.update(1, f"{rate:.1f} points/s")

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)
        return False


@cli.command("sweep-report")
@click.argument("directory", type=click.Path(file_okay=False))
@click.option("--csv", "csv_path", metavar="PATH", help="Every row as CSV.")
@click.option("--parquet", "parquet_path", metavar="PATH", help="Every row as Parquet (needs pyarrow).")
@click.option("--plot", "plot_path", metavar="PATH.png",
              help="k_max vs k_min by stress margin, torque of the best, Pareto front of span vs stress.")
@click.option("--sort", "sort_column", default="stiffness_span_Nmm_per_rad", show_default=True, metavar="COLUMN",
              help="Rank the computed points by this column (passing ones first).")
@click.option("--ascending", is_flag=True, help="Smallest first (default: largest first).")
@click.option("--top", type=click.IntRange(min=1), default=10, show_default=True, help="Best designs shown and plotted.")
def sweep_report(directory, csv_path, parquet_path, plot_path, sort_column, ascending, top):
    """Table of a sweep's best designs by a column; CSV, Parquet and plots of all its rows."""
    from .mechanics import torque_curve
    from .report import sweep_csv, sweep_parquet, sweep_plot_png, sweep_text
    from .sweep import best_rows, load_results, point_study

    results = load_results(directory)
    best = best_rows(results, sort_column, top, ascending)
    if csv_path:
        _write(csv_path, sweep_csv(results))
    if parquet_path:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise click.UsageError("--parquet needs pyarrow: pip install 'ctedesign[parquet]'") from None
        _write(parquet_path, sweep_parquet(results))
    if plot_path:
        curves = []
        for row in best[:5]:
            candidate = point_study(results, row)
            curves.append(torque_curve(candidate.cte, candidate.material, candidate.analysis))
        _write(plot_path, sweep_plot_png(results, best[:5], curves))
    click.echo(sweep_text(results, best, sort_column, ascending))


@cli.command()
def materials():
    """List the built-in materials."""
    click.echo(f"{'name':<6} {'E MPa':>8} {'nu':>5} {'limit MPa':>10} {'density kg/m3':>14} {'damping N*s/mm':>15}")
    for m in BUILTIN_MATERIALS.values():
        damping = "-" if m.damping_Ns_per_mm is None else f"{m.damping_Ns_per_mm:g}"
        click.echo(f"{m.name:<6} {m.E_MPa:8g} {m.nu:5.2f} {m.stress_limit_MPa:10g} "
                   f"{m.density_t_per_mm3 * 1e12:14g} {damping:>15}")
        click.echo(f"       source: {m.source}")


def _write(path: str, data: str | bytes):
    try:
        write_atomic(path, data)
    except OSError as error:
        raise click.UsageError(f"cannot write {path}: {error.strerror or error}") from None


def main(argv=None):
    """Entry point: run the CLI and turn every expected error into one line and an exit code."""
    try:
        code = cli.main(args=argv, prog_name="ctedesign", standalone_mode=False)
    except click.exceptions.Exit as done:
        code = done.exit_code
    except click.exceptions.Abort:
        click.echo("error: aborted", err=True)
        code = 130
    except click.UsageError as error:
        click.echo(f"error: {error.format_message()}", err=True)
        code = EXIT_BAD_INPUT
    except click.ClickException as error:
        click.echo(f"error: {error.format_message()}", err=True)
        code = error.exit_code
    except SolverError as error:
        click.echo(f"error: {error}", err=True)
        code = EXIT_FAILED
    except CtedesignError as error:
        click.echo(f"error: {error}", err=True)
        code = EXIT_BAD_INPUT
    sys.exit(code or 0)


if __name__ == "__main__":
    main()
