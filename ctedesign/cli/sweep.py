"""The sweep commands: sweep (run or continue a study's [sweep]) and sweep-report (its best designs and files)."""

import click

from ..cli_progress import Progress, quiet_option
from .group import _load, cli
from .output import _check_out_dir, _check_output_options, _check_writable, _write_all
from .types import WholeType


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

    from ..errors import StudyError
    from ..sweep.runners import run_sweep
    from ..sweep.store import DATABASE_NAME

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
    from ..report.sweep import sweep_csv, sweep_parquet, sweep_plot_png, sweep_text
    from ..sweep.results import best_rows, load_results, point_study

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

