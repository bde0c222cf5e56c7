"""``ctedesign control``: closed-loop simulations of the elbow and wrist controllers."""

import dataclasses

import click

from ..cli_progress import Progress, quiet_option
from .group import _load, cli
from .output import _check_writable, _json_text, _write_all
from .types import ANGLE, ANGLE_UNIT_HELP, LIMIT_ANGLE, WHOLE, NumberType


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
    from ..elbow.experiments import DEFAULT_UNCERTAINTIES, EXPERIMENTS, ElbowControlSettings, Uncertainty

    experiments = EXPERIMENTS if experiment == "all" else (experiment,)
    plots = {name: f"{plot_prefix}_{name}.png" for name in experiments} if plot_prefix else {}
    _check_writable(json_path, derived=[(f"--plot ({path})", path) for path in plots.values()])
    from ..elbow.control import CASES
    from ..spring.pipeline import elbow_control_study
    from ..report.elbow_control import elbow_control_json, elbow_control_plot_png, elbow_control_text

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
    from ..wrist.experiments import WristControlSettings, run_wrist_experiment
    from ..report.wrist_control import wrist_circles_plot_png, wrist_control_json, wrist_control_text, wrist_series_plot_png
    from ..study.wrist import load_wrist_study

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

