"""``ctedesign wrist``: the VS-Wrist's transmission, kinematics, stiffness and workspace."""

import click

from ..cli_progress import Progress
from .group import cli
from .output import _check_writable, _emit_json, _json_text, _write_all
from .types import ANGLE, ANGLE_UNIT_HELP, LIMIT_ANGLE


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
    from ..study.wrist import load_wrist_study
    from ..wrist.analysis import transmission_curve
    from ..report.wrist import transmission_plot_png, transmission_table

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
    from ..study.wrist import load_wrist_study
    from ..wrist.analysis import inverse_report
    from ..report.wrist import kinematics_text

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
    from ..study.wrist import load_wrist_study
    from ..wrist.analysis import forward_report
    from ..report.wrist import kinematics_text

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
    from ..study.wrist import load_wrist_study
    from ..wrist.analysis import stiffness_sweep
    from ..report.wrist import ellipse_plot_png, stiffness_table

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

    from ..report.wrist import workspace_plot_png, workspace_text
    from ..study.wrist import load_wrist_study
    from ..wrist.workspace import workspace_map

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

