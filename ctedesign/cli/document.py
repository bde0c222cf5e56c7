"""``ctedesign report``: the whole chain of a study as one Markdown (and HTML) report with its figures."""

import click

from ..cli_progress import Progress, quiet_option
from .group import EXIT_FAILED, cli
from .output import _check_out_dir, _check_output_options, _write_all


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
    from ..report.document import REPORT_FILES, build_report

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

