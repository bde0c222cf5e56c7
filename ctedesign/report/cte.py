"""Tables, summaries, CSV/JSON text and plots of a CTE: torque curve, fit, export summary and
hysteresis. Pure functions returning text or bytes; writing files is left to the caller (see
:mod:`ctedesign.fileio`)."""

import csv
import io
import json
import math

import numpy as np

from ..mechanics.curve import TorqueCurve
from ..study.cte import Study
from ..units import finite_or_none
from .common import HUB_ROTATION_LABEL, _fmt, _png, limit_line, outside_legend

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
    touching = [None if angle is None else float(np.degrees(angle)) for angle in curve.touching_angles_rad()]
    return {
        **ends,
        "zero_angle_stiffness_Nmm_per_rad": finite_or_none(stiffness[curve.at(0.0)]),
        "peak_stress_MPa": finite_or_none(peak),
        "peak_stress_angle_deg": None if where is None else float(np.degrees(curve.angle_rad[where])),
        "peak_stress_arc_mm": None if where is None else finite_or_none(curve.max_stress_arc_mm[where]),
        "peak_stress_feature": None if where is None else curve.max_stress_feature[where],
        "stress_model": curve.stress_model,
        "root_model": curve.root_model,
        "section_model": curve.section_model,
        "root_fillet_mm": curve.root_fillet_mm,
        "in_validity_domain": None if curve.validity is None else curve.validity.inside,
        "validity": None if curve.validity is None else curve.validity.summary(),
        "stress_limit_MPa": limit,
        "stress_margin_MPa": finite_or_none(limit - peak),
        "stress_margin_percent": finite_or_none(100.0 * (limit - peak) / limit),
        "within_stress_limit": bool(math.isfinite(peak) and peak <= limit),
        "beams_touch_deg": touching,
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


def curve_check_failures(summary: dict) -> list[str]:
    """What of :func:`curve_summary` a designer must not build on: the stress limit, the beam
    model's validity domain, beams that touch, failed points (empty: the curve passes)."""
    failures = []
    if not summary["within_stress_limit"]:
        failures.append(f"peak stress {_fmt(summary['peak_stress_MPa'], 0, 3).strip()} MPa above the "
                        f"{summary['stress_limit_MPa']:g} MPa limit")
    if summary["in_validity_domain"] is False:
        failures.append("beam model outside its validity domain")
    touching = [f"{angle:+.2f} deg" for angle in summary["beams_touch_deg"] if angle is not None]
    if touching:
        failures.append(f"beams touch at {' and '.join(touching)}")
    if summary["failed_points"]:
        failures.append(f"{summary['failed_points']} of {summary['points']} points failed")
    return failures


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
                 f"{summary['root_model']} roots; {summary['section_model'].replace('_', '-')} section")
    if summary["validity"]:
        lines.append(f"{'beam model':>20}: {summary['validity']}")
    touching = [f"{angle:+.2f} deg" for angle in summary["beams_touch_deg"] if angle is not None]
    if touching:
        lines.append(f"{'beams touch':>20}: BEAMS TOUCH their neighbours at {' and '.join(touching)}: the model has "
                     "no contact, the curve past it is not physical (use a smaller --max-angle)")
    if summary["failed_points"]:
        lines.append(f"{'failed points':>20}: {summary['failed_points']} of {summary['points']}")
    failures = curve_check_failures(summary)
    lines.append(f"{'check':>20}: " + (f"FAIL ({'; '.join(failures)})" if failures else
                                        "PASS (stress within limit, inside the validity domain, beams clear)"))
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
    limit = curve.stress_limit_MPa
    limit_line(axes[2], limit, f"stress limit {limit:g} MPa")
    top = 1.15 * max(limit, float(np.nanmax(curve.max_stress_MPa)))
    axes[2].set_ylim(0, top)
    above = curve.max_stress_MPa > limit  # (NaN compares False)
    if np.any(above):  # what breaks the limit, on the plot: the band, the points, the worst one
        axes[2].axhspan(limit, top, color="tab:red", alpha=0.08, lw=0)
        axes[2].plot(degrees[above], curve.max_stress_MPa[above], "o", ms=7, mfc="none", mec="k", mew=1.2,
                     label="above the limit")
        worst = int(np.nanargmax(curve.max_stress_MPa))
        axes[2].annotate(f"ABOVE LIMIT: {curve.max_stress_MPa[worst]:.2f} MPa at {degrees[worst]:+.1f} deg",
                         (0.5, 0.75), xycoords="axes fraction", ha="center", va="top", fontsize=9,
                         color="tab:red", fontweight="bold",
                         bbox={"facecolor": "white", "alpha": 0.9, "edgecolor": "tab:red", "boxstyle": "round"})
    touching = [math.degrees(angle) for angle in curve.touching_angles_rad() if angle is not None]
    for angle in touching:
        for ax in axes:
            ax.axvline(angle, color="tab:purple", ls="--", lw=1.0)
    if touching:
        limit_line(axes[0], touching[0], "beams touch (no contact in the model)", vertical=True, color="tab:purple")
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
    """Coefficients, residuals and trusted range of a :class:`~ctedesign.mechanics.fitting.PolynomialFit`."""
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


def export_summary_text(summary: dict) -> str:
    """Human-readable summary of :meth:`ctedesign.spring.export.ExportResult.summary`."""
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
    lines.append(f"{'beam model':>14}: {summary['validity']}")
    if not summary["in_validity_domain"]:
        lines.append(f"{'':>14}  note: printable, but the simulated torque and stress of this part are "
                     "unconfirmed (check them with `ctedesign verify`)")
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


# --------------------------------------------------------------------------------- wrist control


# --- sweeps ---------------------------------------------------------------------------------------

#: with [requirements], "passed" judges the joint at its needed settings, so its stress margin is
#: shown too: the spring's own margin over the whole simulated range may be negative
