"""The ``ctedesign`` command group, its exit codes, and the options and loading shared by the commands that
simulate a study."""

import dataclasses

import click

from .. import __version__
from ..cli_progress import Progress
from ..errors import SolverError
from ..materials import builtin_material
from .types import ANGLE, ANGLE_UNIT_HELP, LENGTH, LIMIT_ANGLE, WholeType

EXIT_FAILED = 1  # the design or the simulation failed
EXIT_BAD_INPUT = 2  # the user's input is wrong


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
    from ..study.cte import load_study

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
    from ..mechanics.root_zone import CONTINUUM_ROOT_MODELS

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


def _range_ends(loaded) -> list[float]:
    """The non-zero ends of a study's analysis range (rad): the angles a check compares by default."""
    return [a for a in (loaded.analysis.min_angle_rad, loaded.analysis.max_angle_rad) if a != 0]

