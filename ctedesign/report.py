"""Tables, summaries, CSV/JSON text and plots of torque curves. Pure functions returning text or
bytes; writing files is left to the caller (see :mod:`ctedesign.fileio`)."""

import csv
import io
import json
import math

import numpy as np

from .mechanics.cte_statics import TorqueCurve
from .study import Study

CSV_COLUMNS = ("angle_rad", "angle_deg", "torque_Nmm", "torque_per_beam_Nmm", "stiffness_Nmm_per_rad",
               "max_stress_MPa", "max_stress_arc_mm", "strain_energy_Nmm", "converged")


def curve_summary(curve: TorqueCurve) -> dict:
    """Torque and stiffness at both ends of the range, peak stress against the limit."""
    stiffness = curve.stiffness_Nmm_per_rad
    ends = {}
    for label, index in (("clockwise_end", 0), ("counterclockwise_end", len(curve.angle_rad) - 1)):
        ends[label] = {
            "angle_deg": float(np.degrees(curve.angle_rad[index])),
            "torque_Nmm": _finite(curve.torque_Nmm[index]),
            "torque_per_beam_Nmm": _finite(curve.torque_per_beam_Nmm[index]),
            "stiffness_Nmm_per_rad": _finite(stiffness[index]),
            "max_stress_MPa": _finite(curve.max_stress_MPa[index]),
        }
    peak = curve.peak_stress_MPa()
    limit = curve.stress_limit_MPa
    where = int(np.nanargmax(curve.max_stress_MPa)) if np.any(curve.converged) else None
    return {
        **ends,
        "zero_angle_stiffness_Nmm_per_rad": _finite(stiffness[curve.at(0.0)]),
        "peak_stress_MPa": _finite(peak),
        "peak_stress_angle_deg": None if where is None else float(np.degrees(curve.angle_rad[where])),
        "peak_stress_arc_mm": None if where is None else _finite(curve.max_stress_arc_mm[where]),
        "stress_limit_MPa": limit,
        "stress_margin_MPa": _finite(limit - peak),
        "stress_margin_percent": _finite(100.0 * (limit - peak) / limit),
        "within_stress_limit": bool(math.isfinite(peak) and peak <= limit),
        "points": len(curve.angle_rad),
        "failed_points": int(np.count_nonzero(~curve.converged)),
    }


def curve_table(curve: TorqueCurve) -> str:
    """Fixed-width table, one row per angle; failed points say so."""
    header = (f"{'angle':>8} {'torque':>10} {'per beam':>10} {'stiffness':>11} {'stress':>8} {'at s':>6}\n"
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
        f" s = {_fmt(summary['peak_stress_arc_mm'], 5, 1)} mm; limit {summary['stress_limit_MPa']:g} MPa,"
        f" margin {_fmt(summary['stress_margin_MPa'], 6, 3)} MPa ({_fmt(summary['stress_margin_percent'], 5, 1)} %): {verdict}"
    )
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
    axes[0].legend()
    axes[1].plot(degrees, curve.stiffness_Nmm_per_rad, "o-", ms=3, color="tab:green")
    axes[1].set_ylabel("stiffness [N*mm/rad]")
    axes[2].plot(degrees, curve.max_stress_MPa, "o-", ms=3, color="tab:red", label="peak stress")
    axes[2].axhline(curve.stress_limit_MPa, color="k", ls=":", label=f"limit {curve.stress_limit_MPa:g} MPa")
    axes[2].set_ylabel("stress [MPa]")
    axes[2].set_xlabel("hub rotation [deg] (negative: clockwise)")
    axes[2].legend()
    failed = ~curve.converged
    if np.any(failed):
        for ax in axes:
            ax.plot(degrees[failed], np.zeros(np.count_nonzero(failed)), "kx", label="no convergence")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        figure.suptitle(title)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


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
    lines.append("result: FEASIBLE" if result.feasible else f"result: INFEASIBLE, blocked by {result.blocking_constraint}")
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
    axes[1].set_xlabel("hub rotation [deg] (negative: clockwise)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend()
    figure.suptitle(f"{result.study.name}: {result.study.optimize.objective}")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


def _finite(value):
    value = float(value)
    return value if math.isfinite(value) else None


def _fmt(value, width: int, decimals: int) -> str:
    return f"{'-':>{width}}" if value is None or not math.isfinite(value) else f"{value:{width}.{decimals}f}"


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
    curve_axes.set_xlabel("hub rotation [deg] (negative: clockwise)")
    curve_axes.set_ylabel("spring torque [N*mm]")
    curve_axes.set_title(f"torque of the best {len(curves)}")
    if curves:
        curve_axes.legend(fontsize="small")
    span = k_max - k_min
    if ok:
        pareto_axes.scatter(peak, span, s=12, color="0.7", label="computed points")
        front = pareto_front(span, peak)
        pareto_axes.plot(peak[front], span[front], "o-", color="tab:blue", ms=4, label="Pareto front")
        pareto_axes.axvline(float(np.nanmax(np.array([r["allowed_stress_MPa"] for r in ok], dtype=float))),
                            color="k", ls=":", label="allowed stress")
        pareto_axes.legend()
    pareto_axes.set_xlabel("peak stress [MPa]")
    pareto_axes.set_ylabel("stiffness span k_max - k_min [N*mm/rad]")
    pareto_axes.set_title("stiffness span against peak stress")
    for ax in (scatter_axes, curve_axes, pareto_axes):
        ax.grid(True, alpha=0.3)
    figure.suptitle(f"sweep {results.study.name}")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    return buffer.getvalue()
