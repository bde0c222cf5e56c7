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
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--stl", "stl_path", metavar="PATH", help="Write the solid as binary STL.")
@click.option("--3mf", "threemf_path", metavar="PATH", help="Write the solid as 3MF.")
@click.option("--outline", "outline_path", metavar="PATH.dxf|.svg", help="Write the planar outline.")
@click.option("--tolerance", type=float, metavar="MM", help="Override export.tolerance_mm (chordal).")
@click.option("--root-fillet", type=float, metavar="MM", help="Override export.root_fillet_mm.")
@click.option("--thickness", type=float, metavar="MM", help="Override cte.thickness_mm.")
@click.option("--force", is_flag=True, help="Write files even if printability limits are broken.")
def export(study, stl_path, threemf_path, outline_path, tolerance, root_fillet, thickness, force):
    """Printable solid (STL, 3MF) and outline (DXF, SVG) of exactly the simulated geometry."""
    from pathlib import Path

    from .errors import DesignError
    from .export import export_study
    from .geometry.exporters import OUTLINE_FORMATS
    from .report import export_summary_text
    from .study import load_study

    if outline_path and Path(outline_path).suffix.lower() not in OUTLINE_FORMATS:
        raise click.UsageError(f"--outline: {outline_path} must end in {' or '.join(OUTLINE_FORMATS)}")
    for path in (stl_path, threemf_path, outline_path):
        if path and not Path(path).resolve().parent.is_dir():
            raise click.UsageError(f"cannot write {path}: no such folder {Path(path).resolve().parent}")
    loaded = load_study(study)
    if thickness is not None:
        loaded = loaded.replace_cte(thickness_mm=thickness)
    export_changes = {}
    if tolerance is not None:
        export_changes["tolerance_mm"] = tolerance
    if root_fillet is not None:
        export_changes["root_fillet_mm"] = root_fillet
    if export_changes:
        loaded = loaded.replace_export(**export_changes)
    for warning in loaded.cte.warnings():
        click.echo(f"warning: {warning}", err=True)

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
               (outline_path, lambda: result.outline(Path(outline_path).suffix))]
    for path, make in outputs:
        if path:
            _write(path, make())
            click.echo(f"wrote {path}")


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
