"""The commands that change a design: optimize (a CTE or a wrist study) and calibrate (to a rig measurement)."""

import dataclasses
import math

import click

from ..cli_progress import Progress, quiet_option
from ..errors import SolverError
from ..units import parse_quantity
from .group import _load, cli
from .output import _check_writable, _emit_json, _json_text, _printable_name, _write, _write_all
from .types import STIFFNESS, WHOLE, WholeType


@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--out", "out_path", metavar="PATH.toml", help="Optimised study (default NAME_optimized.toml here).")
@click.option("--report", "report_path", metavar="PATH|-", help="JSON report: history, constraints, status.")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Before/after torque and stiffness.")
@click.option("--method", type=click.Choice(["local", "cobyqa", "global"]), help="Override optimize.method.")
@click.option("--workers", type=WHOLE, help="Processes for the global method (-1: all cores).")
@click.option("--seed", type=WHOLE, help="Override optimize.seed.")
@click.option("--max-iterations", type=WholeType(min=1), help="Override optimize.max_iterations.")
@click.option("--resume", is_flag=True, help="Continue an interrupted run from its evaluation history (OUT.history.jsonl).")
@quiet_option
def optimize(study, out_path, report_path, plot_path, method, workers, seed, max_iterations, resume, quiet):
    """Optimise the design (CTE, or a wrist study's transmission) over the study's [optimize]
    variables; without [optimize.variables] design a CTE from its requirement. An interrupted run
    leaves the best design so far in OUT and its evaluation history in OUT.history.jsonl, which
    --resume continues from."""
    from pathlib import Path

    out_path = out_path or f"{Path(study).stem}_optimized.toml"
    _check_writable(report_path, plot_path, derived=[("--out", out_path)])

    from ..report import optimize as report
    from ..errors import StudyError
    from ..optimize.core import optimize_study
    from ..optimize.journal import EvaluationJournal, journal_path, study_fingerprint
    from ..optimize.requirement import RequirementError, unmet_requirement
    from ..study.cte import study_to_toml
    from ..report import wrist as wrist_report
    from ..study.wrist import is_wrist_study, load_wrist_study, wrist_study_to_toml

    if is_wrist_study(study):
        loaded, to_toml, plot_png = load_wrist_study(study), wrist_study_to_toml, wrist_report.optimization_plot_png
    else:
        loaded, to_toml, plot_png = _load(study, requirement=True), study_to_toml, report.optimization_plot_png
    if loaded.optimize is None:
        raise StudyError(f"{study}: no [optimize] table")
    changes = {k: v for k, v in (("method", method), ("workers", workers), ("seed", seed),
                                 ("max_iterations", max_iterations)) if v is not None}
    if changes:
        loaded = dataclasses.replace(loaded, optimize=dataclasses.replace(loaded.optimize, **changes))
    journal = EvaluationJournal(journal_path(out_path), study_fingerprint(loaded), resume)

    def keep_best(best_study, evaluation, evaluations):
        _write(out_path, to_toml(best_study, f"interrupted ctedesign optimize from {_printable_name(study)}: the "
                                             f"best design of {evaluations} evaluations "
                                             f"({'feasible' if evaluation.feasible else 'infeasible'}); "
                                             f"continue with --resume"))
        click.echo(f"optimize: interrupted; the best design so far is written to {out_path}, the evaluation "
                   f"history kept in {journal.path} (continue with --resume)", err=True)

    try:
        with Progress("optimize", "evaluations", quiet) as progress:
            result = optimize_study(loaded, progress, replay=journal.replay, journal=journal, interrupted=keep_best)
    except RequirementError as error:
        journal.close(remove=True)
        if error.closest is None:
            raise
        _write(out_path, to_toml(error.closest, f"closest design to the requirement of {_printable_name(study)} "
                                                f"found by ctedesign optimize: {error}"))
        raise SolverError(f"{error} to {out_path}") from None
    finally:
        journal.close()
    journal.close(remove=True)
    header = (f"optimised by ctedesign optimize from {_printable_name(study)}: objective "
              f"{loaded.optimize.objective}, {result.method}, {result.status}; "
              f"{result.verdict if result.feasible else 'INFEASIBLE (closest design found)'}")
    _write_all([(out_path, to_toml(result.study, header)),
                (report_path, report_path and _json_text({"study": loaded.name, "output": out_path,
                                                          **result.to_dict()})),
                (plot_path if result.best_curve is not None else None, plot_path and plot_png(result))])
    if report_path != "-":
        click.echo(report.optimization_text(result))
    unmet = unmet_requirement(result) if loaded.optimize.from_requirement else None
    if unmet:
        raise SolverError(f"{unmet}; it is written to {out_path}")
    if not result.feasible:
        blocking = result.blocking_constraint
        detail = result.best.error or f"{blocking} = {result.best.constraints[blocking]:.3g}, needs >= 0"
        raise SolverError(f"infeasible: the closest design found violates {blocking} ({detail}); "
                          f"it is written to {out_path}")
    if result.mesh_changed:
        raise SolverError(f"not converged in the mesh: the optimum's {', '.join(result.mesh_changed)} constraint turns between held and violated on "
                          f"{result.mesh['refined_elements']} beam elements (the study has {result.mesh['elements']}); "
                          f"re-run with [analysis] elements = {result.mesh['refined_elements']}; it is written to {out_path}")
    if result.target_met is False:
        raise SolverError(f"target missed: the closest design found is {100 * result.best.metrics['target_error']:.3g} % "
                          f"off the objective's target; it is written to {out_path}")
    if result.caveats:
        more = len(result.caveats) - 1
        hint = "; [optimize] design_checks enforces them" if result.caveats[0].startswith(("outside", "not printable")) else ""
        raise SolverError(f"the optimised design meets its constraints but is {result.caveats[0]}"
                          f"{f' (and {more} more)' if more else ''}{hint}; it is written to {out_path}")
    if report_path != "-":
        click.echo(f"optimised study written to {out_path}")


@cli.command()
@click.argument("study", type=click.Path(dir_okay=False))
@click.option("--measured", "measured_path", metavar="RIG.csv",
              help="Rig data: angle_deg or angle_rad, torque_Nmm, optional time_s (a dynamic loop).")
@click.option("--joint-range", metavar="LO,HI", help="Instead of rig data: a measured joint stiffness range "
              "(e.g. 2417,15830 of Table 1); which single parameter reaches it? "
              f"{STIFFNESS.unit_help()}")
@click.option("--parameters", metavar="A,B", help="What to fit, of E_MPa, thickness_mm, retardation_time_s "
              "(default E_MPa; E_MPa,retardation_time_s for a loop).")
@click.option("--out", "out_path", metavar="PATH.toml", help="Calibrated study (default NAME_calibrated.toml here).")
@click.option("--json", "json_path", metavar="PATH|-", help="Write the calibration as JSON ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH.png", help="Measured, calibrated and uncalibrated model.")
@click.option("--force", is_flag=True, help="Write the calibrated study even when the fit is refused.")
def calibrate(study, measured_path, joint_range, parameters, out_path, json_path, plot_path, force):
    """Fit material and geometry to a spring measured on the rig; write the calibrated study.
    A fit that ends at a search bound, leaves a parameter undetermined or misses the data is
    refused (exit 1, no study; --force writes it anyway)."""
    from pathlib import Path

    default_out = None if out_path or joint_range is not None else f"{Path(study).stem}_calibrated.toml"
    _check_writable(json_path, plot_path, derived=[("--out", default_out)])

    if (measured_path is None) == (joint_range is None):
        raise click.UsageError("give --measured RIG.csv or --joint-range LO,HI")
    if joint_range is not None:
        if parameters or out_path or plot_path or force:
            raise click.UsageError("--joint-range checks the study as it is: no --parameters, --out, --plot or --force")
        _joint_range_check(study, joint_range, json_path)
        return

    from ..spring.calibration import calibrate as fit, calibrated_toml
    from ..spring.measurement import read_measurement
    from ..report.calibration import calibration_plot_png, calibration_text, joint_ranges
    from ..spring.pipeline import static_curve

    loaded = _load(study)
    measurement = read_measurement(measured_path)
    names = [n.strip() for n in parameters.split(",")] if parameters is not None else None
    with Progress("calibrate", "model evaluations") as progress:
        result = fit(loaded, measurement, names, progress)
    out_path = out_path or default_out
    fitted = ", ".join(f"{p.name} {p.initial:.6g} -> {p.value:.6g} +- {p.standard_error:.3g} {p.unit}"
                       for p in result.parameters)
    verdict = result.verdict
    header = (f"calibrated by ctedesign calibrate from {_printable_name(study)} against "
              f"{_printable_name(measured_path)}: "
              f"{fitted}; residual RMS {result.residual_rms_Nmm:.4g} N*mm"
              + ("" if result.identifiable else "; NOT IDENTIFIABLE separately (see the correlation)")
              + ("" if verdict.passed else f"; REFUSED by the fit check, written with --force: {verdict.summary()}"))
    calibrated_curve = static_curve(result.study)
    joint = joint_ranges(result)
    written = verdict.passed or force
    document = {"study": loaded.name, "output": out_path if written else None, **result.to_dict(),
                "joint_stiffness_Nmm_per_rad": joint,
                "calibrated_curve": {k: v for k, v in calibrated_curve.to_dict().items()
                                     if k in ("angle_deg", "torque_Nmm")}}
    _write_all([(written and out_path, written and calibrated_toml(result, header)),
                (json_path, json_path and _json_text(document)),
                (plot_path, plot_path and calibration_plot_png(
                    result, calibrated_curve, static_curve(loaded),
                    f"{loaded.name} calibrated against {_printable_name(measured_path)}"))])
    if json_path != "-":
        click.echo(calibration_text(result, joint))
        if written:
            click.echo(f"calibrated study written to {out_path}")
    if not verdict.passed:
        if not force:
            raise SolverError(f"calibration refused: {verdict.summary()} (no study written; --force writes it anyway)")
        click.echo(f"warning: calibration refused but written (--force): {verdict.summary()}", err=True)
    for a, b, rho in result.not_identifiable:
        click.echo(f"warning: {a} and {b} are not identifiable separately from this data (correlation {rho:+.4f})",
                   err=True)


def _joint_range_check(study, joint_range, json_path):
    from ..spring.joint_reach import table1_check
    from ..report.calibration import table1_text

    parts = joint_range.split(",")
    # each end under the magnitude rule, named by the option (parse_quantity's error)
    target = tuple(parse_quantity(v, "stiffness", field="--joint-range") for v in parts) if len(parts) == 2 else ()
    if len(target) != 2 or not (math.isfinite(target[0]) and 0 < target[0] < target[1] < math.inf):
        raise click.UsageError(f"--joint-range: write LO,HI in N*mm/rad with 0 < LO < HI, got {joint_range[:80]!r}")
    loaded = _load(study)
    with Progress("calibrate", "joint curves") as progress:
        check = table1_check(loaded, target, progress)
    _emit_json(json_path, {"study": loaded.name, **check})
    if json_path != "-":
        click.echo(table1_text(check))

