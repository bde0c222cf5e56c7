"""The commands on the printed part: export (solids and outline) and verify (the beam model against the continuum)."""

import click

from ..cli_progress import Progress, quiet_option
from ..units import parse_angle
from .group import EXIT_FAILED, _load, _range_ends, _simulate, _study_options, cli
from .output import _check_writable, _json_text, _write_all
from .types import ANGLE_UNIT_HELP, LENGTH, NUMBER, WholeType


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

    from ..errors import DesignError
    from ..spring.export import export_study
    from ..geometry.exporters import OUTLINE_FORMATS
    from ..report.cte import export_summary_text

    if outline_path and Path(outline_path).suffix.lower() not in OUTLINE_FORMATS:
        raise click.UsageError(f"--outline: {outline_path} must end in {' or '.join(OUTLINE_FORMATS)}")
    _check_writable(stl_path, threemf_path, outline_path, step_path)
    if step_path:
        from ..geometry.step import require_ocp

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
    from ..spring.verify import verify_study
    from ..report.continuum import verification_plot_png, verification_text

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

