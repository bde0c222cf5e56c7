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


@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--thickness", type=float, metavar="MM", help="Override cte.thickness_mm.")
@click.option("--material", metavar="NAME", help="Override the material by a built-in name.")
@click.option("--max-angle", type=ANGLE, help="Symmetric range +-ANGLE, e.g. 15deg.")
@click.option("--step", type=ANGLE, help="Output angle step, e.g. 1deg.")
@click.option("--elements", type=click.IntRange(min=2), help="Beam elements along the centre line.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the curve as JSON ('-' for stdout).")
@click.option("--csv", "csv_path", metavar="PATH", help="Write the curve as CSV.")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot torque, stiffness and stress.")
def curve(study, thickness, material, max_angle, step, elements, json_path, csv_path, plot_path):
    """Torque, stiffness and peak stress against hub rotation, both directions."""
    from .mechanics import torque_curve
    from .report import curve_csv, curve_json, curve_plot_png, curve_summary, curve_table, summary_text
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

    result = torque_curve(loaded.cte, loaded.material, loaded.analysis)

    if json_path:
        text = curve_json(result, loaded)
        if json_path == "-":
            click.echo(text, nl=False)
        else:
            _write(json_path, text)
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


@cli.command()
def materials():
    """List the built-in materials."""
    click.echo(f"{'name':<6} {'E MPa':>8} {'nu':>5} {'limit MPa':>10} {'density kg/m3':>14} {'damping N*s/mm':>15}")
    for m in BUILTIN_MATERIALS.values():
        damping = "-" if m.damping_Ns_per_mm is None else f"{m.damping_Ns_per_mm:g}"
        click.echo(f"{m.name:<6} {m.E_MPa:8g} {m.nu:5.2f} {m.stress_limit_MPa:10g} "
                   f"{m.density_t_per_mm3 * 1e12:14g} {damping:>15}")
        click.echo(f"       source: {m.source}")


# ------------------------------------------------------------------------------------- wrist
@cli.group()
def wrist():
    """The VS-Wrist: elastic transmission, kinematics and stiffness (seed 001)."""


def _emit_json(json_path, data):
    from .wrist.report import to_json

    if json_path == "-":
        click.echo(to_json(data), nl=False)
    elif json_path:
        _write(json_path, to_json(data))


@wrist.command("transmission")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--max-deflection", type=ANGLE, help="Range +-ANGLE of delta, e.g. 0.6rad.")
@click.option("--step", type=ANGLE, help="Deflection step, e.g. 0.05rad.")
@click.option("--exudyn", "with_exudyn", is_flag=True, help="Also solve the Exudyn model and compare.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the curve as JSON ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot torque and stiffness.")
def wrist_transmission(study, max_deflection, step, with_exudyn, json_path, plot_path):
    """Torque and stiffness of one leg's transmission against the deflection delta."""
    from .study import load_wrist_study
    from .wrist.analysis import transmission_curve
    from .wrist.report import transmission_plot_png, transmission_table

    loaded = load_wrist_study(study)
    curve = transmission_curve(loaded.transmission, max_deflection or loaded.max_deflection_rad,
                               step or loaded.step_rad, with_exudyn)
    _emit_json(json_path, curve)
    if plot_path:
        _write(plot_path, transmission_plot_png(curve, f"{loaded.name}: elastic transmission of one leg"))
    if json_path != "-":
        click.echo(transmission_table(curve))


@wrist.command("ik")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--posture", nargs=2, type=ANGLE, required=True, metavar="AY AZ",
              help="alpha_y alpha_z, e.g. 20deg -10deg.")
@click.option("--preload", type=ANGLE, default=0.0, help="delta_ref for the motor references (eq 22).")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the result as JSON ('-' for stdout).")
def wrist_ik(study, posture, preload, json_path):
    """Joint angles of the three legs and motor references for a posture."""
    from .study import load_wrist_study
    from .wrist.analysis import inverse_report
    from .wrist.report import kinematics_text

    report = inverse_report(load_wrist_study(study), posture, preload)
    _emit_json(json_path, report)
    if json_path != "-":
        click.echo(kinematics_text(report))


@wrist.command("fk")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--q1", nargs=2, type=ANGLE, required=True, metavar="QA QB",
              help="Measured first-joint angles of legs A and B (DH, 157.5deg is neutral).")
@click.option("--calibrated-at", "preload", type=ANGLE, help="Apply the eq 27 correction at this preload.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the result as JSON ('-' for stdout).")
def wrist_fk(study, q1, preload, json_path):
    """Posture of the coupler from the two measured first-joint angles."""
    from .study import load_wrist_study
    from .wrist.analysis import forward_report
    from .wrist.report import kinematics_text

    report = forward_report(load_wrist_study(study), q1[0], q1[1], preload)
    _emit_json(json_path, report)
    if json_path != "-":
        click.echo(kinematics_text(report))


@wrist.command("stiffness")
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--posture", nargs=2, type=ANGLE, default=(0.0, 0.0), metavar="AY AZ",
              help="Reference posture alpha_y alpha_z (default neutral).")
@click.option("--preload", type=ANGLE, multiple=True, help="delta_ref; repeat for a sweep (default 0..0.6 rad).")
@click.option("--no-load", is_flag=True, help="Skip the [load] payload.")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the reports as JSON ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Plot the compliance ellipses.")
def wrist_stiffness(study, posture, preload, no_load, json_path, plot_path):
    """Coupler stiffness K_u, motor torques and payload deflection against the preload."""
    from .study import load_wrist_study
    from .wrist.analysis import stiffness_sweep
    from .wrist.report import ellipse_plot_png, stiffness_table

    loaded = load_wrist_study(study)
    preloads = preload or tuple(0.1 * i for i in range(7))
    reports = stiffness_sweep(loaded, posture, preloads, with_payload=not no_load)
    _emit_json(json_path, reports)
    if plot_path:
        _write(plot_path, ellipse_plot_png(reports, f"{loaded.name}: compliance of the coupler"))
    if json_path != "-":
        click.echo(stiffness_table(reports))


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
