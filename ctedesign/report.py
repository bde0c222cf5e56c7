"""Tables, summaries, CSV/JSON text and plots of torque curves. Pure functions returning text or
bytes; writing files is left to the caller (see :mod:`ctedesign.fileio`)."""

import csv
import dataclasses
import io
import json
import math

import numpy as np

from .mechanics.cte_statics import TorqueCurve
from .study import Study
from .units import finite_or_none

CSV_COLUMNS = ("angle_rad", "angle_deg", "torque_Nmm", "torque_per_beam_Nmm", "stiffness_Nmm_per_rad",
               "max_stress_MPa", "max_stress_arc_mm", "max_stress_feature", "strain_energy_Nmm", "converged")


def curve_summary(curve: TorqueCurve) -> dict:
    """Torque and stiffness at both ends of the range, peak stress against the limit."""
    stiffness = curve.stiffness_Nmm_per_rad
    ends = {}
    for label, index in (("clockwise_end", 0), ("counterclockwise_end", len(curve.angle_rad) - 1)):
        ends[label] = {
            "angle_deg": float(np.degrees(curve.angle_rad[index])),
            "torque_Nmm": finite_or_none(curve.torque_Nmm[index]),
            "torque_per_beam_Nmm": finite_or_none(curve.torque_per_beam_Nmm[index]),
            "stiffness_Nmm_per_rad": finite_or_none(stiffness[index]),
            "max_stress_MPa": finite_or_none(curve.max_stress_MPa[index]),
        }
    peak = curve.peak_stress_MPa()
    limit = curve.stress_limit_MPa
    where = int(np.nanargmax(curve.max_stress_MPa)) if np.any(curve.converged) else None
    return {
        **ends,
        "zero_angle_stiffness_Nmm_per_rad": finite_or_none(stiffness[curve.at(0.0)]),
        "peak_stress_MPa": finite_or_none(peak),
        "peak_stress_angle_deg": None if where is None else float(np.degrees(curve.angle_rad[where])),
        "peak_stress_arc_mm": None if where is None else finite_or_none(curve.max_stress_arc_mm[where]),
        "peak_stress_feature": None if where is None else curve.max_stress_feature[where],
        "stress_model": curve.stress_model,
        "root_model": curve.root_model,
        "root_fillet_mm": curve.root_fillet_mm,
        "in_validity_domain": None if curve.validity is None else curve.validity.inside,
        "validity": None if curve.validity is None else curve.validity.summary(),
        "stress_limit_MPa": limit,
        "stress_margin_MPa": finite_or_none(limit - peak),
        "stress_margin_percent": finite_or_none(100.0 * (limit - peak) / limit),
        "within_stress_limit": bool(math.isfinite(peak) and peak <= limit),
        "points": len(curve.angle_rad),
        "failed_points": int(np.count_nonzero(~curve.converged)),
    }


def curve_table(curve: TorqueCurve) -> str:
    """Fixed-width table, one row per angle; failed points say so."""
    header = (f"{'angle':>8} {'torque':>10} {'per beam':>10} {'stiffness':>11} {'stress':>8} {'at s':>6} where\n"
              f"{'deg':>8} {'N*mm':>10} {'N*mm':>10} {'N*mm/rad':>11} {'MPa':>8} {'mm':>6}")
    rows = [header]
    stiffness = curve.stiffness_Nmm_per_rad
    for i, angle in enumerate(curve.angle_rad):
        if not curve.converged[i]:
            rows.append(f"{math.degrees(angle):8.2f} {'no convergence':>47}")
            continue
        rows.append(
            f"{math.degrees(angle):8.2f} {curve.torque_Nmm[i]:10.2f} {curve.torque_per_beam_Nmm[i]:10.2f} "
            f"{_fmt(stiffness[i], 11, 1)} {curve.max_stress_MPa[i]:8.3f} {_fmt(curve.max_stress_arc_mm[i], 6, 1)}"
            f" {curve.max_stress_feature[i] or '-'}"
        )
    return "\n".join(rows)


def summary_text(summary: dict) -> str:
    """Human-readable summary of :func:`curve_summary`."""
    lines = []
    for label in ("clockwise_end", "counterclockwise_end"):
        end = summary[label]
        lines.append(
            f"{label.replace('_', ' '):>20}: {end['angle_deg']:+7.2f} deg  torque {_fmt(end['torque_Nmm'], 9, 2)} N*mm"
            f"  stiffness {_fmt(end['stiffness_Nmm_per_rad'], 9, 1)} N*mm/rad"
        )
    lines.append(f"{'stiffness at 0':>20}: {_fmt(summary['zero_angle_stiffness_Nmm_per_rad'], 9, 1)} N*mm/rad")
    verdict = "within limit" if summary["within_stress_limit"] else "ABOVE LIMIT"
    lines.append(
        f"{'peak stress':>20}: {_fmt(summary['peak_stress_MPa'], 7, 3)} MPa at {_fmt(summary['peak_stress_angle_deg'], 6, 2)} deg,"
        f" s = {_fmt(summary['peak_stress_arc_mm'], 5, 1)} mm ({summary['peak_stress_feature'] or '-'});"
        f" limit {summary['stress_limit_MPa']:g} MPa,"
        f" margin {_fmt(summary['stress_margin_MPa'], 6, 3)} MPa ({_fmt(summary['stress_margin_percent'], 5, 1)} %): {verdict}"
    )
    fillet = f", root fillet {summary['root_fillet_mm']:g} mm" if summary["stress_model"] == "curved_beam" else ""
    lines.append(f"{'stress model':>20}: {summary['stress_model'].replace('_', ' ')}{fillet}; "
                 f"{summary['root_model']} roots")
    if summary["validity"]:
        lines.append(f"{'beam model':>20}: {summary['validity']}")
    if summary["failed_points"]:
        lines.append(f"{'failed points':>20}: {summary['failed_points']} of {summary['points']}")
    return "\n".join(lines)


def curve_csv(curve: TorqueCurve) -> str:
    """CSV text with the columns of :data:`CSV_COLUMNS`; failed points have empty values."""
    data = curve.to_dict()
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for i in range(len(curve.angle_rad)):
        writer.writerow(["" if data[c][i] is None else data[c][i] for c in CSV_COLUMNS])
    return buffer.getvalue()


def curve_json(curve: TorqueCurve, study: Study) -> str:
    """JSON document: the study's key numbers, the curve lists and the summary."""
    document = {
        "study": study.name,
        "material": study.material.name,
        "thickness_mm": study.cte.thickness_mm,
        "width_mm": study.cte.width_mm,
        **curve.to_dict(),
        "summary": curve_summary(curve),
    }
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


#: x-axis label of every plot against the hub rotation (the README's sign convention)
HUB_ROTATION_LABEL = "hub rotation [deg] (+: counter-clockwise, -: clockwise)"


def outside_legend(ax, **options):
    """Legend to the right of the axes, off the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8, **options)


def limit_line(ax, value: float, text: str, vertical: bool = False, color: str = "k", left: bool = False,
               below: bool = False):
    """A dotted limit line labelled on the plot itself (at its right end, or ``left``; above it, or
    ``below``; a vertical one at its top)."""
    if vertical:
        ax.axvline(value, color=color, ls=":", lw=1.2)
        ax.annotate(text, (value, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                    textcoords="offset points", ha="left", va="top", fontsize=8, color=color)
    else:
        ax.axhline(value, color=color, ls=":", lw=1.2)
        ax.annotate(text, (0.0 if left else 1.0, value), xycoords=("axes fraction", "data"),
                    xytext=(3 if left else -3, -3 if below else 3), textcoords="offset points",
                    ha="left" if left else "right", va="top" if below else "bottom", fontsize=8, color=color)


def stress_model_label(curve: TorqueCurve) -> str:
    """How the curve's peak stress was read, for a plot legend."""
    if curve.stress_model == "straight_beam":
        return "straight beam |N|/A + |M|c/I"
    return f"curved bar, root fillet {curve.root_fillet_mm:.2g} mm"


def curve_plot_png(curve: TorqueCurve, title: str = "") -> bytes:
    """PNG bytes of torque, stiffness and peak stress against angle, with the stress limit."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7.0, 8.0), layout="constrained")
    axes = figure.subplots(3, 1, sharex=True)
    degrees = np.degrees(curve.angle_rad)
    axes[0].plot(degrees, curve.torque_Nmm, "o-", ms=3, label="spring")
    axes[0].plot(degrees, curve.torque_per_beam_Nmm, "--", label="one beam")
    axes[0].set_ylabel("torque [N*mm]")
    outside_legend(axes[0])
    axes[1].plot(degrees, curve.stiffness_Nmm_per_rad, "o-", ms=3, color="tab:green")
    axes[1].set_ylabel("tangent stiffness [N*mm/rad]")
    axes[2].plot(degrees, curve.max_stress_MPa, "o-", ms=3, color="tab:red",
                 label=f"peak stress, {stress_model_label(curve)}")
    limit_line(axes[2], curve.stress_limit_MPa, f"stress limit {curve.stress_limit_MPa:g} MPa")
    axes[2].set_ylim(0, 1.15 * max(curve.stress_limit_MPa, float(np.nanmax(curve.max_stress_MPa))))
    axes[2].set_ylabel("peak stress [MPa]")
    axes[2].set_xlabel(HUB_ROTATION_LABEL)
    outside_legend(axes[2])
    failed = ~curve.converged
    if np.any(failed):
        for ax in axes:
            ax.plot(degrees[failed], np.zeros(np.count_nonzero(failed)), "kx", label="no convergence")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        figure.suptitle(title)
    return _png(figure)


def fit_text(fit) -> str:
    """Coefficients, residuals and trusted range of a :class:`~ctedesign.fitting.PolynomialFit`."""
    data = fit.to_dict()
    lines = [f"fit of degree {fit.degree} over e = {data['range_deg'][0]:+.2f} .. {data['range_deg'][1]:+.2f} deg "
             f"({data['direction']} hub rotation counts as positive e)"]
    if fit.degree == 2:
        lines.append(f"  psi(e) = a2 e^2 + a1 e:  a1 = {fit.a1_Nmm_per_rad:.2f} N*mm/rad,  "
                     f"a2 = {fit.a2_Nmm_per_rad2:.2f} N*mm/rad^2,  a2/a1 = {data['a2_over_a1_per_rad']:.4f} 1/rad")
    else:
        for k, c in enumerate(fit.coefficients, start=1):
            lines.append(f"  c{k} = {c:.6g} N*mm/rad^{k}")
    lines.append(f"  residual RMS {fit.residual_rms_Nmm:.3f} N*mm, max {fit.residual_max_Nmm:.3f} N*mm")
    state = "ACTIVE (the fit is held up by it)" if fit.floor_active else "inactive"
    lines.append(f"  stiffness floor psi'(e) >= {fit.stiffness_floor_Nmm_per_rad:.1f} N*mm/rad: {state}")
    lines.append(f"  trusted for e in {data['range_deg'][0]:+.2f} .. {data['range_deg'][1]:+.2f} deg")
    return "\n".join(lines)


def optimization_text(result) -> str:
    """Before/after table of an :class:`~ctedesign.optimize.OptimizationResult`."""
    lines = [f"objective {result.study.optimize.objective}, {result.method}: {result.status} "
             f"after {result.evaluations} evaluations ({result.message})"]
    lines.append(f"{'':<44} {'before':>12} {'after':>12}")
    for path in result.initial.values:
        lines.append(f"{path:<44} {result.initial.values[path]:12.4f} {result.best.values[path]:12.4f}")
    for key, value in result.initial.metrics.items():
        after = result.best.metrics.get(key)
        if isinstance(value, (int, float)) and isinstance(after, (int, float)):
            lines.append(f"{key:<44} {value:12.4f} {after:12.4f}")
    for name, value in result.best.constraints.items():
        lines.append(f"{'constraint ' + name + ' (>= 0)':<44} {result.initial.constraints.get(name, float('nan')):12.4g} {value:12.4g}")
    lines.append(f"objective (lower is better){'':<17} {result.initial.objective:12.6g} {result.best.objective:12.6g}")
    lines.append(f"active constraints: {', '.join(result.active_constraints) or 'none'}")
    lines.append(f"result: {result.verdict}")
    return "\n".join(lines)


def optimization_plot_png(result) -> bytes:
    """PNG bytes: torque and stiffness before and after an optimisation."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7.0, 6.0), layout="constrained")
    axes = figure.subplots(2, 1, sharex=True)
    for label, curve, style in (("before", result.initial_curve, "--"), ("after", result.best_curve, "-")):
        degrees = np.degrees(curve.angle_rad)
        axes[0].plot(degrees, curve.torque_Nmm, style, label=label)
        axes[1].plot(degrees, curve.stiffness_Nmm_per_rad, style, label=label)
    axes[0].set_ylabel("torque [N*mm]")
    axes[1].set_ylabel("stiffness [N*mm/rad]")
    axes[1].set_xlabel(HUB_ROTATION_LABEL)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        outside_legend(ax)
    figure.suptitle(f"{result.study.name}: {result.study.optimize.objective}")
    return _png(figure)


def _fmt(value, width: int, decimals: int) -> str:
    return f"{'-':>{width}}" if value is None or not math.isfinite(value) else f"{value:{width}.{decimals}f}"


def export_summary_text(summary: dict) -> str:
    """Human-readable summary of :meth:`ctedesign.export.ExportResult.summary`."""
    low, high = summary["bbox_min_mm"], summary["bbox_max_mm"]
    size = " x ".join(f"{b - a:.2f}" for a, b in zip(low, high))

    def feature(kind):
        value = summary[f"min_{kind}_mm"]
        if value is None:
            return f"none below {summary['searched_up_to_mm']:.2f} mm"
        return f"{value:.2f} mm, {summary[f'min_{kind}_where']}"

    lines = [
        f"{'outline area':>14}: {summary['area_mm2']:.2f} mm^2 (tolerance {summary['tolerance_mm']:g} mm, "
        f"{summary['triangles']} triangles, genus {summary['genus']})",
        f"{'volume':>14}: {summary['volume_mm3']:.1f} mm^3",
        f"{'mass':>14}: {summary['mass_g']:.2f} g of {summary['material']}",
        f"{'bounding box':>14}: {size} mm (x {low[0]:.2f}..{high[0]:.2f}, y {low[1]:.2f}..{high[1]:.2f}, "
        f"z {low[2]:.2f}..{high[2]:.2f})",
        f"{'min wall':>14}: {feature('wall')} (limit {summary['limit_min_wall_mm']:g} mm)",
        f"{'min gap':>14}: {feature('gap')} (limit {summary['limit_min_gap_mm']:g} mm)",
    ]
    if summary["fillet_area_mm2"] > 0:
        lines.append(f"{'root fillets':>14}: radius {summary['root_fillet_mm']:.3g} mm, {summary['fillet_area_mm2']:.2f} mm^2 "
                     "(the beam model's roots and root stress take them in)")
    verdict = "yes" if summary["printable"] else f"NO ({len(summary['problems'])} limit(s) broken)"
    lines.append(f"{'printable':>14}: {verdict} for a {summary['nozzle_mm']:g} mm nozzle")
    lines.extend(f"{'':>14}  {problem}" for problem in summary["problems"])
    return "\n".join(lines)
# ------------------------------------------------------------------------ hysteresis and control

def hysteresis_text(identified, study: Study) -> str:
    """The loop's energy and the identified eq-10 coefficients."""
    loop, damping = identified.loop, identified.damping
    settings = loop.settings
    data = damping.to_dict()
    lines = [
        f"{study.name}: {loop.material}, retardation time {loop.retardation_time_s:g} s, drive "
        f"{math.degrees(settings.amplitude_rad):g} deg at {settings.frequency_Hz:g} Hz "
        f"({settings.elements} elements, {settings.steps_per_cycle} steps per cycle, Exudyn generalized-alpha)",
        f"  dissipated energy per cycle W = {damping.dissipated_energy_Nmm:.3f} N*mm, loss factor "
        f"{damping.loss_factor:.4f}",
        f"  eq 10 fit psi = a2 e^2 + a1 e + b1 de/dt ({'clockwise' if loop.direction < 0 else 'counterclockwise'} "
        "rotation counts as positive e):",
    ]
    if "a1_Nmm_per_rad" in data:
        lines.append(f"    a1 = {data['a1_Nmm_per_rad']:.2f} N*mm/rad, a2 = {data['a2_Nmm_per_rad2']:.2f} N*mm/rad^2 "
                     f"(static fit: a1 = {identified.fit.a1_Nmm_per_rad:.2f}, a2 = {identified.fit.a2_Nmm_per_rad2:.2f})")
    lines += [
        f"    b1 = {damping.b1_Nmms_per_rad:.4g} N*mm*s/rad (least squares), "
        f"{damping.b1_energy_Nmms_per_rad:.4g} N*mm*s/rad (energy-equivalent)",
        f"    residual RMS {damping.residual_rms_Nmm:.3f} N*mm",
        f"  energy of the fitted model per cycle {damping.model_energy_Nmm:.3f} N*mm: "
        f"{100 * damping.energy_error:.3f} % from the simulated loop",
    ]
    return "\n".join(lines)


def hysteresis_json(identified, study: Study) -> str:
    document = {"study": study.name, "identification": identified.damping.to_dict(),
                "static_fit": identified.fit.to_dict(), **identified.loop.to_dict()}
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


def hysteresis_plot_png(identified, title: str = "") -> bytes:
    """Loop torque against rotation, with the static curve and the fitted eq-10 model."""
    from matplotlib.figure import Figure

    loop, damping = identified.loop, identified.damping
    # the last cycle with its closing sample (the first of the next period), so the loop is shut
    cycle = slice(loop.loop.start, min(loop.loop.stop + 1, len(loop.angle_rad)))
    e = loop.direction * loop.angle_rad[cycle]
    rate = loop.direction * loop.rate_rad_per_s[cycle]
    powers = np.arange(1, len(damping.elastic_coefficients) + 1)
    model = (e[:, None] ** powers) @ np.array(damping.elastic_coefficients) + damping.b1_Nmms_per_rad * rate
    figure = Figure(figsize=(7.0, 5.0), layout="constrained")
    ax = figure.subplots()
    ax.plot(np.degrees(e), loop.direction * loop.torque_Nmm[cycle], label="Exudyn, damped (last cycle)")
    ax.plot(np.degrees(e), model, "--", label=f"eq 10 fit, b1 = {damping.b1_Nmms_per_rad:.3g} N*mm*s/rad")
    curve = identified.curve
    ax.plot(loop.direction * np.degrees(curve.angle_rad), loop.direction * curve.torque_Nmm, "k:", label="static curve")
    turn = "clockwise" if loop.direction < 0 else "counter-clockwise"
    sign = "-" if loop.direction < 0 else "+"
    ax.set_xlabel(f"deflection e = {sign}hub rotation [deg] (+: {turn}, the stiffening direction)")
    ax.set_ylabel("CTE torque psi [N*mm] (same sign as e)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8)
    if title:
        figure.suptitle(title)
    return _png(figure)


def elbow_control_text(result, identified) -> str:
    """The summary table: RMS and peak position (deg) and stiffness (N*mm/rad) errors per run."""
    model = result.model
    lines = [
        f"model: J_q = {model.link_inertia_Nmms2:.3f} N*mm*s^2, J_m = {model.motor_inertia_Nmms2:.3f} N*mm*s^2, "
        f"a1 = {model.a1_Nmm_per_rad:.1f} N*mm/rad, a2 = {model.a2_Nmm_per_rad2:.1f} N*mm/rad^2, "
        f"b1 = {model.b1_Nmms_per_rad:.2f} N*mm*s/rad, G = {model.gravity_torque_Nmm:.1f} N*mm",
        f"plant: {result.plant.cte.source} + b1; motor limit {result.plant.motor_torque_limit_Nmm:.0f} N*mm; "
        f"controller {'continuous' if result.settings.sample_rate_Hz is None else f'at {result.settings.sample_rate_Hz:g} Hz'}, "
        f"poles -{result.settings.position_pole_rad_per_s:g} (position), -{result.settings.stiffness_pole_rad_per_s:g} "
        "(stiffness) rad/s",
        f"{'experiment':<10} {'case':<4} {'model':<22} {'RMS q err':>10} {'peak q err':>10} {'RMS k err':>10} "
        f"{'peak k err':>10} {'peak tau':>9} {'sat':>5}",
        f"{'':<10} {'':<4} {'':<22} {'deg':>10} {'deg':>10} {'N*mm/rad':>10} {'N*mm/rad':>10} {'N*mm':>9} {'%':>5}",
    ]
    for row in result.table():
        flag = "" if row["within_cte_range"] else "  (CTE deflection beyond the simulated range)"
        lines.append(
            f"{row['experiment']:<10} {row['case']:<4} {row['model']:<22} {row['rms_position_error_deg']:10.4f} "
            f"{row['peak_position_error_deg']:10.4f} {row['rms_stiffness_error_Nmm_per_rad']:10.1f} "
            f"{row['peak_stiffness_error_Nmm_per_rad']:10.1f} {row['peak_motor_torque_Nmm']:9.0f} "
            f"{100 * row['saturated_fraction']:5.1f}{flag}")
    return "\n".join(lines)


#: time series in the JSON are thinned to at most this rate (Hz)
JSON_SERIES_RATE_HZ = 100.0


def elbow_control_json(result, identified, study: Study) -> str:
    runs = []
    for run in result.runs:
        stride = max(1, int(round(1.0 / (JSON_SERIES_RATE_HZ * (run.time_s[1] - run.time_s[0])))))
        runs.append({
            "experiment": run.experiment, "case": run.case, "model": run.label, **run.metrics(),
            "series": {
                "time_s": run.time_s[::stride].tolist(),
                "position_deg": np.degrees(run.position_rad[::stride]).tolist(),
                "position_reference_deg": np.degrees(run.position_reference_rad[::stride]).tolist(),
                "stiffness_Nmm_per_rad": run.stiffness_Nmm_per_rad[::stride].tolist(),
                "stiffness_reference_Nmm_per_rad": run.stiffness_reference_Nmm_per_rad[::stride].tolist(),
                "motor_torque_Nmm": run.motor_torque_Nmm[::stride].tolist(),
            },
        })
    model = result.model
    document = {
        "study": study.name,
        "b1_Nmms_per_rad": model.b1_Nmms_per_rad,
        "model": {"link_inertia_Nmms2": model.link_inertia_Nmms2, "motor_inertia_Nmms2": model.motor_inertia_Nmms2,
                  "link_damping_Nmms_per_rad": model.link_damping_Nmms_per_rad,
                  "a1_Nmm_per_rad": model.a1_Nmm_per_rad, "a2_Nmm_per_rad2": model.a2_Nmm_per_rad2,
                  "gravity_torque_Nmm": model.gravity_torque_Nmm},
        "plant_cte": result.plant.cte.source,
        "motor_torque_limit_Nmm": result.plant.motor_torque_limit_Nmm,
        "sample_rate_Hz": result.settings.sample_rate_Hz,
        "position_pole_rad_per_s": -result.settings.position_pole_rad_per_s,
        "stiffness_pole_rad_per_s": -result.settings.stiffness_pole_rad_per_s,
        "runs": runs,
    }
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


#: line styles of the model-error scenarios in the control plots, in the order of the runs
SCENARIO_STYLES = ("-", "--", ":", "-.")


def elbow_control_plot_png(result, experiment: str, title: str = "") -> bytes:
    """Figs. 13-18 style: references, position error and stiffness error against time, every run
    (colour: case, line style: model error). Case b is drawn wide and pale beneath c, whose
    stiffness error it shares, so both stay visible; the legend sits outside the axes."""
    from matplotlib.figure import Figure

    runs = [r for r in result.runs if r.experiment == experiment]
    labels = list(dict.fromkeys(r.label for r in runs))
    figure = Figure(figsize=(9.5, 9.0), layout="constrained")
    axes = figure.subplots(4, 1, sharex=True)
    first = runs[0]
    axes[0].plot(first.time_s, np.degrees(first.position_reference_rad), "k")
    axes[0].set_ylabel("joint angle q_d [deg]\n(+: counter-clockwise)")
    axes[1].plot(first.time_s, first.stiffness_reference_Nmm_per_rad, "k")
    axes[1].set_ylabel("joint stiffness k_d\n[N*mm/rad]")
    colors = {"a": "tab:red", "b": "tab:blue", "c": "tab:green"}
    widths = {"a": 1.2, "b": 3.2, "c": 1.2}
    alphas = {"a": 1.0, "b": 0.45, "c": 1.0}
    for run in sorted(runs, key=lambda r: r.case != "b"):  # b first, beneath
        style = SCENARIO_STYLES[labels.index(run.label) % len(SCENARIO_STYLES)]
        name = f"case {run.case}, {run.label}"
        common = dict(color=colors[run.case], lw=widths[run.case], alpha=alphas[run.case], label=name)
        axes[2].plot(run.time_s, np.degrees(run.position_error_rad), style, **common)
        axes[3].plot(run.time_s, run.stiffness_error_Nmm_per_rad, style, **common)
    axes[2].set_ylabel("position error q - q_d\n[deg]")
    axes[3].set_ylabel("stiffness error k - k_d\n[N*mm/rad]")
    axes[3].set_xlabel("time [s]")
    handles, names = axes[2].get_legend_handles_labels()
    order = sorted(range(len(names)), key=lambda k: (names[k][:6], labels.index(names[k][8:])))
    figure.legend([handles[k] for k in order], [names[k] for k in order], loc="outside right center",
                  fontsize=8, title="controller, model error", title_fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    figure.suptitle(title or f"{experiment} experiment")
    return _png(figure)


def _png(figure, dpi: int = 110) -> bytes:
    """PNG bytes of a matplotlib figure."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def verification_text(result) -> str:
    """Beam model against continuum, one row per angle, for :class:`~ctedesign.continuum.verify.VerificationResult`."""
    law = {"neo-hookean": "neo-Hookean", "svk": "St Venant-Kirchhoff"}.get(result.law, result.law)
    kind = "3D continuum (P2 tetrahedra" if result.model == "3D" else "plane-stress continuum (P2 triangles"
    lines = [f"{result.study}: {kind}, {law}, {result.elements} elements, {result.dofs} dofs, "
             f"fine size {result.fine_size_mm:.3g} mm) against the beam model"]
    for step in result.refinement:
        change = "" if step["relative_change"] is None else f", change {100 * step['relative_change']:.2f} %"
        lines.append(f"  mesh {step['fine_size_mm']:.3g} mm: {step['dofs']} dofs, small-strain stiffness "
                     f"{step['linear_stiffness_Nmm_per_rad']:.1f} N*mm/rad{change}")
    if len(result.refinement) == 1:
        state = "single mesh, no refinement study"
    else:
        state = "mesh converged (< 1 % change)" if result.converged_mesh else "mesh NOT converged (>= 1 % change)"
    lines.append(f"  {state}; beam model small-strain stiffness {result.linear_stiffness_beam_Nmm_per_rad:.1f} N*mm/rad")
    lines.append("diff = |FE T| / |beam T| - 1 (positive: the continuum is stiffer)")
    lines.append("min J: smallest det F at quadrature points and element nodes; max ε: largest principal "
                 "stretch - 1 (nominal strain)")
    lines.append(f"{'angle':>8} {'beam T':>10} {'FE T':>10} {'diff':>8} {'beam σ':>8} {'FE σvM':>8} {'min J':>6} "
                 f"{'max ε':>6} {'at r':>6} {'at':>7}  where")
    lines.append(f"{'deg':>8} {'N*mm':>10} {'N*mm':>10} {'%':>8} {'MPa':>8} {'MPa':>8} {'-':>6} {'-':>6} {'mm':>6} {'deg':>7}")
    for a in result.angles:
        d = a.to_dict()
        diff = d["torque_difference"]
        flag = "" if diff is None or abs(diff) <= result.tolerance else "  <- beyond tolerance"
        if d["failure"]:
            flag = "  <- no continuum state (see note)"
        where = "" if d["peak_feature"] is None else f"  {d['peak_feature']}"
        lines.append(f"{d['angle_deg']:8.2f} {d['beam_torque_Nmm']:10.2f} {_fmt(d['continuum_torque_Nmm'], 10, 2)} "
                     f"{_fmt(None if diff is None else 100 * diff, 8, 2)} {d['beam_stress_MPa']:8.3f} "
                     f"{_fmt(d['continuum_von_mises_MPa'], 8, 3)} {_fmt(d['min_J'], 6, 3)} "
                     f"{_fmt(d['max_principal_nominal_strain'], 6, 3)} {_fmt(d['continuum_peak_r_mm'], 6, 2)} "
                     f"{_fmt(d['continuum_peak_deg'], 7, 1)}{where}{flag}")
    lines.extend(f"note: {n}" for n in result.notes)
    lines.append(f"VERDICT: {'AGREE' if result.agrees else 'DISAGREE'} (torque tolerance {100 * result.tolerance:g} %)")
    return "\n".join(lines)


def verification_plot_png(result, curve) -> bytes:
    """PNG bytes: the beam torque curve with the continuum points, and the two peak stresses."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7.0, 6.0), layout="constrained")
    torque_axis, stress_axis = figure.subplots(2, 1, sharex=True)
    degrees = np.degrees(curve.angle_rad)
    torque_axis.plot(degrees, curve.torque_Nmm, "-", label="beam model")
    stress_axis.plot(degrees, curve.max_stress_MPa, "-", label=f"beam model, {stress_model_label(curve)}")
    points = [a.to_dict() for a in result.angles if a.continuum_torque_Nmm is not None]
    kind = "3D" if result.model == "3D" else "plane-stress"
    torque_axis.plot([p["angle_deg"] for p in points], [p["continuum_torque_Nmm"] for p in points], "o",
                     label=f"{kind} continuum ({result.law})")
    stress_axis.plot([p["angle_deg"] for p in points], [p["continuum_von_mises_MPa"] for p in points], "o",
                     label="continuum peak von Mises")
    limit_line(stress_axis, curve.stress_limit_MPa, f"stress limit {curve.stress_limit_MPa:g} MPa")
    highest = max([curve.stress_limit_MPa, float(np.nanmax(curve.max_stress_MPa))]
                  + [p["continuum_von_mises_MPa"] for p in points])
    stress_axis.set_ylim(0, 1.15 * highest)
    torque_axis.set_ylabel("spring torque [N*mm]")
    stress_axis.set_ylabel("peak stress [MPa]")
    stress_axis.set_xlabel(HUB_ROTATION_LABEL)
    outside_legend(torque_axis)
    outside_legend(stress_axis)
    for ax in (torque_axis, stress_axis):
        ax.grid(True, alpha=0.3)
    figure.suptitle(f"{result.study}: beam model against continuum")
    return _png(figure)

# --------------------------------------------------------------------------------- wrist control

def wrist_control_text(result) -> str:
    """Per preload: circle deviation unloaded and loaded (deg), identified and model K_u (eq 28)."""
    s = result.settings
    lines = [
        f"{result.study}: circle of {math.degrees(s.circle_radius_rad):g} deg in (alpha_y, alpha_z)"
        + (" about ({:g}, {:g}) deg, ".format(*np.degrees(s.circle_center_rad)) if any(s.circle_center_rad) else ", ") +
        f"{s.circle_period_s:g} s per turn; P loop at {s.sample_rate_Hz:g} Hz, K_P = {s.motor_gain_per_s:.3g} 1/s, "
        f"speed limit {s.speed_limit_rad_per_s:g} rad/s; "
        f"{'unloaded circles equalised' if s.equalize_unloaded else 'eq 22 with the study calibration'}",
        f"{'preload':>7} {'unloaded':>15} {'loaded':>15} {'load defl':>9} {'K_u identified':>22} "
        f"{'K_u model':>22} {'error':>6} {'motor':>6} {'peak tau':>8}",
        f"{'rad':>7} {'RMS/peak deg':>15} {'RMS/peak deg':>15} {'RMS deg':>9} {'[yy yz; zy zz] N*mm/rad':>22} "
        f"{'N*mm/rad':>22} {'%':>6} {'RMS deg':>6} {'N*mm':>8}",
    ]

    def matrix(k):
        return f"[{k[0][0]:4.0f} {k[0][1]:4.0f}; {k[1][0]:4.0f} {k[1][1]:4.0f}]"

    for row in result.table():
        lines.append(
            f"{row['preload_rad']:7.3f} {row['unloaded_rms_deviation_deg']:7.3f}/{row['unloaded_peak_deviation_deg']:<7.3f}"
            f" {row['loaded_rms_deviation_deg']:7.3f}/{row['loaded_peak_deviation_deg']:<7.3f}"
            f" {row['rms_load_deflection_deg']:9.3f} {matrix(row['identified_stiffness_Nmm_per_rad']):>22}"
            f" {matrix(row['model_stiffness_Nmm_per_rad']):>22} {100 * row['relative_error']:6.2f}"
            f" {row['rms_motor_error_deg']:6.3f} {row['peak_motor_torque_Nmm']:8.0f}"
            + ("  (motor stalled at the torque limit)" if row["stalled_fraction"] > 0 else ""))
    lines.append("deviation: |u - u_ref| on the measured circle; load defl: |u_loaded - u_unloaded|; error: "
                 "||K_id - K_model||_F / ||K_model||_F, K_model the mean along the unloaded circle")
    return "\n".join(lines)


#: time series in the wrist JSON are thinned to at most this rate (Hz)
WRIST_JSON_SERIES_RATE_HZ = 50.0


def wrist_control_json(result) -> str:
    runs = []
    for run in result.runs:
        stride = max(1, int(round(result.settings.sample_rate_Hz / WRIST_JSON_SERIES_RATE_HZ)))
        runs.append({**run.metrics(), "series": {
            "time_s": run.time_s[::stride].tolist(),
            "posture_reference_deg": np.degrees(run.posture_reference_rad[::stride]).tolist(),
            "posture_deg": np.degrees(run.posture_rad[::stride]).tolist(),
            "motor_reference_deg": np.degrees(run.motor_reference_rad[::stride]).tolist(),
            "motor_deg": np.degrees(run.motor_rad[::stride]).tolist(),
            "joint_torque_Nmm": run.joint_torque_Nmm[::stride].tolist(),
        }})
    settings = {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in dataclasses.asdict(result.settings).items()}
    document = {"study": result.study, "settings": settings, "preloads": result.table(), "runs": runs}
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


def wrist_circles_plot_png(result, geometry, title: str = "") -> bytes:
    """Fig. 16 style: (a) unloaded (dashed) and loaded (solid) circles per preload; (b) compliance
    ellipses of the coupler rotation (neutral posture) from the identified (solid) and model (dashed) K_u."""
    from matplotlib.figure import Figure

    from .wrist.statics import compliance_ellipse

    from matplotlib.lines import Line2D

    figure = Figure(figsize=(13.0, 5.6), layout="constrained")
    circles, ellipses = figure.subplots(1, 2)
    first = result.runs[0]
    c = first.circle
    # the reference wide and pale underneath, so the unloaded circles on it stay visible
    circles.plot(*np.degrees(first.posture_reference_rad[c]).T, "-", color="0.6", lw=4, alpha=0.4, zorder=1,
                 label="reference circle")
    angle = np.linspace(0, 2 * math.pi, 181)
    for i, ident in enumerate(result.identifications):
        color = f"C{i}"
        for loaded, style in ((False, "--"), (True, "-")):
            run = result.run(ident.preload_rad, loaded)
            label = f"preload {ident.preload_rad:.2f} rad" if loaded else None
            circles.plot(*np.degrees(run.posture_rad[run.circle]).T, style, color=color, lw=1.2, label=label,
                         zorder=2)
        for matrix, style in ((ident.identified_Nmm_per_rad, "-"), (ident.model_Nmm_per_rad, "--")):
            ellipse = compliance_ellipse(geometry, (0.0, 0.0), 0.5 * (matrix + matrix.T))
            axes, semi = np.array(ellipse["axes"]), np.array(ellipse["semi_axes_rad_per_Nmm"])
            points = semi[0] * np.outer(np.cos(angle), axes[0]) + semi[1] * np.outer(np.sin(angle), axes[1])
            ellipses.plot(points[:, 1] * 1e3, points[:, 2] * 1e3, style, color=color,
                          label=f"{ident.preload_rad:.2f} rad, {'identified' if style == '-' else 'model'}")
    circles.set_xlabel("coupler rotation alpha_y [deg]")
    circles.set_ylabel("coupler rotation alpha_z [deg]")
    circles.set_aspect("equal")
    circles.set_title("coupler posture: unloaded dashed, loaded solid")
    handles, _ = circles.get_legend_handles_labels()
    handles += [Line2D([], [], color="k", ls="--", lw=1.2, label="unloaded (each preload)"),
                Line2D([], [], color="k", ls="-", lw=1.2, label="loaded (each preload)")]
    outside_legend(circles, handles=handles)
    ellipses.set_aspect("equal")
    ellipses.set_xlabel("rotation about y per unit torque [mrad/(N*mm)]")
    ellipses.set_ylabel("rotation about z per unit torque [mrad/(N*mm)]")
    ellipses.set_title("compliance ellipses (eq 28 vs model)")
    outside_legend(ellipses)
    for ax in (circles, ellipses):
        ax.grid(True, alpha=0.3)
    if title:
        figure.suptitle(title)
    return _png(figure)


def wrist_series_plot_png(result, title: str = "") -> bytes:
    """Motor references and angles, posture error and joint torques against time for the stiffest
    preload, unloaded (dashed) and loaded (solid)."""
    from matplotlib.figure import Figure

    preload = result.identifications[-1].preload_rad
    figure = Figure(figsize=(9.0, 8.0), layout="constrained")
    axes = figure.subplots(3, 1, sharex=True)
    for loaded, style in ((False, "--"), (True, "-")):
        run = result.run(preload, loaded)
        for leg in range(3):
            if loaded:
                axes[0].plot(run.time_s, np.degrees(run.motor_reference_rad[:, leg]), ":", color=f"C{leg}", lw=1)
            axes[0].plot(run.time_s, np.degrees(run.motor_rad[:, leg]), style, color=f"C{leg}", lw=1,
                         label=f"motor {'ABC'[leg]}" if loaded else None)
            axes[2].plot(run.time_s, run.joint_torque_Nmm[:, leg], style, color=f"C{leg}", lw=1)
        error = np.degrees(np.linalg.norm(run.posture_rad - run.posture_reference_rad, axis=1))
        axes[1].plot(run.time_s, error, style, color="k", lw=1, label="loaded" if loaded else "unloaded")
    axes[0].set_ylabel("motor angle Theta [deg]\n(dotted: reference)")
    outside_legend(axes[0])
    axes[1].set_ylabel("posture error |u - u_ref|\n[deg]")
    outside_legend(axes[1])
    axes[2].set_ylabel("joint torque [N*mm]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        limit_line(ax, result.settings.circle_start_s, "circle starts", vertical=True, color="grey")
    figure.suptitle(title or f"preload {preload:.2f} rad")
    return _png(figure)


# --- sweeps ---------------------------------------------------------------------------------------

#: result columns shown in the table of best designs, with their short headers
SWEEP_TABLE_COLUMNS = (("stiffness_min_Nmm_per_rad", "k_min N*mm/rad"), ("stiffness_max_Nmm_per_rad", "k_max N*mm/rad"),
                       ("a1_Nmm_per_rad", "a1 N*mm/rad"), ("a2_Nmm_per_rad2", "a2 N*mm/rad2"),
                       ("peak_stress_MPa", "peak MPa"), ("stress_margin_MPa", "margin MPa"))
#: with [requirements], "passed" judges the joint at its needed settings, so its stress margin is
#: shown too: the spring's own margin over the whole simulated range may be negative


def sweep_text(results, best: list[dict], column: str, ascending: bool) -> str:
    """Counts of a sweep's store, a few failure reasons, and the table of the best designs."""
    rows = results.rows
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "invalid", "failed")}
    passed = sum(r["passed"] == 1 for r in rows)
    settings = results.study.sweep
    lines = [f"{results.study.name}: {len(rows)} of {results.point_count} points stored "
             f"({settings.method} over {', '.join(results.parameters)})",
             f"  ok {counts['ok']}, invalid {counts['invalid']}, failed {counts['failed']}; "
             f"passed {passed} ({'[requirements]' if results.study.requirements else 'peak stress <= limit'})"]
    for row in [r for r in rows if r["status"] != "ok"][:3]:
        lines.append(f"  e.g. point {row['point_id']} {row['status']}: {row['error']}")
    if not best:
        lines.append("no computed point to rank")
        return "\n".join(lines)
    table_columns = SWEEP_TABLE_COLUMNS + ((("joint_stress_margin_MPa", "joint margin MPa"),)
                                           if results.study.requirements else ())
    shown = [(c, h) for c, h in table_columns if c != column] + [(column, column)]
    headers = ["point"] + list(results.parameters) + [h for _, h in shown] + ["passed"]
    widths = [max(len(h), 9) for h in headers]
    lines.append(f"best {len(best)} by {column} ({'smallest' if ascending else 'largest'} first, passing designs first):")
    lines.append("  ".join(f"{h:>{w}}" for h, w in zip(headers, widths)))
    for row in best:
        cells = [str(row["point_id"])] + [_cell(row[p]) for p in results.parameters]
        cells += [_cell(row[c]) for c, _ in shown] + ["yes" if row["passed"] else "no"]
        lines.append("  ".join(f"{c:>{w}}" for c, w in zip(cells, widths)))
    return "\n".join(lines)


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if isinstance(value, int):
        return str(value)
    return f"{value:.1f}" if abs(value) >= 100 else f"{value:.4g}"


def sweep_csv(results) -> str:
    """CSV text of every stored row, by point id; NULL is an empty field."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(results.columns)
    for row in results.rows:
        writer.writerow(["" if row[c] is None else row[c] for c in results.columns])
    return buffer.getvalue()


def sweep_parquet(results) -> bytes:
    """Parquet bytes of every stored row (needs pyarrow)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({c: [row[c] for row in results.rows] for c in results.columns})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def sweep_plot_png(results, best: list[dict], curves: list[TorqueCurve]) -> bytes:
    """PNG bytes: k_max against k_min coloured by stress margin; torque curves of the best
    designs; the Pareto front of stiffness span against peak stress."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.figure import Figure

    from .sweep import pareto_front

    figure = Figure(figsize=(16.0, 5.0), layout="constrained")
    scatter_axes, curve_axes, pareto_axes = figure.subplots(1, 3)
    ok = [r for r in results.rows if r["status"] == "ok"]
    k_min = np.array([r["stiffness_min_Nmm_per_rad"] for r in ok], dtype=float)
    k_max = np.array([r["stiffness_max_Nmm_per_rad"] for r in ok], dtype=float)
    margin = np.array([r["stress_margin_MPa"] for r in ok], dtype=float)
    peak = np.array([r["peak_stress_MPa"] for r in ok], dtype=float)
    passed = np.array([bool(r["passed"]) for r in ok])
    if ok:
        spread = max(float(np.nanmax(np.abs(margin))), 1e-9)
        points = scatter_axes.scatter(k_min, k_max, c=margin, cmap="RdYlGn", norm=TwoSlopeNorm(0.0, -spread, spread),
                                      s=18, edgecolors="none")
        scatter_axes.scatter(k_min[passed], k_max[passed], s=40, facecolors="none", edgecolors="k", linewidths=0.6,
                             label="passes")
        figure.colorbar(points, ax=scatter_axes, label="stress margin [MPa]")
        scatter_axes.legend(loc="upper left")
    scatter_axes.set_xlabel("k_min: smallest spring stiffness [N*mm/rad]")
    scatter_axes.set_ylabel("k_max: largest spring stiffness [N*mm/rad]")
    scatter_axes.set_title(f"{len(ok)} computed of {len(results.rows)} stored points")
    for row, curve in zip(best, curves):
        label = ", ".join(f"{p.split('.')[-1]}={_cell(row[p])}" for p in results.parameters)
        curve_axes.plot(np.degrees(curve.angle_rad), curve.torque_Nmm, label=f"#{row['point_id']}: {label}")
    curve_axes.set_xlabel(HUB_ROTATION_LABEL)
    curve_axes.set_ylabel("spring torque [N*mm]")
    curve_axes.set_title(f"torque of the best {len(curves)}")
    if curves:  # below the axes, off the curves
        curve_axes.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=7)
    span = k_max - k_min
    if ok:
        pareto_axes.scatter(peak, span, s=12, color="0.7", label="computed points")
        front = pareto_front(span, peak)
        pareto_axes.plot(peak[front], span[front], "o-", color="tab:blue", ms=4, label="Pareto front")
        allowed = float(np.nanmax(np.array([r["allowed_stress_MPa"] for r in ok], dtype=float)))
        limit_line(pareto_axes, allowed, f"allowed stress {allowed:g} MPa", vertical=True)
        pareto_axes.legend()
    pareto_axes.set_xlabel("peak stress [MPa]")
    pareto_axes.set_ylabel("stiffness span k_max - k_min [N*mm/rad]")
    pareto_axes.set_title("stiffness span against peak stress")
    for ax in (scatter_axes, curve_axes, pareto_axes):
        ax.grid(True, alpha=0.3)
    figure.suptitle(f"sweep {results.study.name}")
    return _png(figure, dpi=100)
