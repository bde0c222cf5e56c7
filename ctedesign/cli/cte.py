"""The commands on one CTE study: curve, fit, validate (also a wrist study), hysteresis; the built-in materials."""

import math

import click

from ..cli_progress import Progress, quiet_option
from ..errors import SolverError
from ..materials import BUILTIN_MATERIALS
from ..units import parse_angle
from .group import EXIT_FAILED, _echo_model_warnings, _load, _range_ends, _simulate, _study_curve, _study_options, cli
from .output import _check_writable, _emit_json, _json_text, _one_stdout, _write_all, _wrote
from .types import ANGLE_UNIT_HELP, NUMBER, STIFFNESS, WholeType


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
    from ..report.cte import (curve_check_failures, curve_csv, curve_json, curve_plot_png, curve_summary, curve_table,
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
    from ..mechanics.fitting import fit_curve
    from ..report.cte import fit_text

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
    from ..errors import StudyError
    from ..elbow.validation import validate_converged
    from ..checks import validation_table
    from ..study.wrist import is_wrist_study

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
        from ..spring.verify import verify_study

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
            from ..report.calibration import measured_text

            click.echo(measured_text(measured))
    if not result.passed:
        ctx.exit(EXIT_FAILED)


def _measured(loaded, simulated, measured_path):
    """The measured spring of ``--measured`` beside the simulated curve (None without it)."""
    if not measured_path:
        return None
    from ..spring.measured import compare_measured
    from ..spring.measurement import read_measurement

    return compare_measured(loaded, simulated, read_measurement(measured_path))


def _reject_cte_options(ctx, names):
    """A wrist study has no CTE to override: refuse CTE-only options the user gave."""
    for name in names:
        if ctx.get_parameter_source(name) == click.core.ParameterSource.COMMANDLINE:
            option = next(p for p in ctx.command.params if p.name == name).opts[0]
            raise click.UsageError(f"{option} applies to CTE studies only, not to a wrist study")


def _validate_wrist(ctx, study, json_path):
    from ..errors import StudyError
    from ..checks import validation_table
    from ..study.wrist import load_wrist_study
    from ..wrist.validation import validate_wrist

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
@_study_options
@click.option("--json", "json_path", metavar="PATH|-", help="Write the loop and the identification as JSON.")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot the loop, the static curve and the eq 10 fit.")
@quiet_option
def hysteresis(study, thickness, material, max_angle, step, elements, json_path, plot_path, quiet):
    """Damped CTE under the rig's sinusoidal rotation: hysteresis loop and b1 of eq 10 (Exudyn)."""
    _check_writable(json_path, plot_path)
    from ..spring.pipeline import identify_cte
    from ..report.cte import hysteresis_json, hysteresis_plot_png, hysteresis_text

    loaded = _load(study, thickness, material, max_angle, step, elements)
    with Progress("hysteresis", quiet=quiet) as progress:
        identified = identify_cte(loaded, progress=progress)
    _write_all([(json_path, json_path and _json_text(hysteresis_json(identified, loaded))),
                (plot_path, plot_path and hysteresis_plot_png(identified,
                                                              f"{loaded.name}: {loaded.material.name} hysteresis"))])
    if json_path != "-":
        click.echo(hysteresis_text(identified, loaded))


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

