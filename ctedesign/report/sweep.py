"""Text, CSV, Parquet and plot of a sweep's results (`sweep-report`)."""

import csv
import io

import numpy as np

from ..mechanics.curve import TorqueCurve
from .common import HUB_ROTATION_LABEL, _png, limit_line


#: result columns shown in the table of best designs, with their short headers
SWEEP_TABLE_COLUMNS = (("stiffness_min_Nmm_per_rad", "k_min N*mm/rad"), ("stiffness_max_Nmm_per_rad", "k_max N*mm/rad"),
                       ("a1_Nmm_per_rad", "a1 N*mm/rad"), ("a2_Nmm_per_rad2", "a2 N*mm/rad2"),
                       ("peak_stress_MPa", "peak MPa"), ("stress_margin_MPa", "margin MPa"))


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
    requirements = results.study.requirements
    table_columns = SWEEP_TABLE_COLUMNS + ((("joint_stress_margin_MPa", "joint margin MPa"),) if requirements else ())
    shown = [(c, h) for c, h in table_columns if c != column] + [(column, column)]
    headers = ["point"] + list(results.parameters) + [h for _, h in shown] + ["passed"]
    widths = [max(len(h), 9) for h in headers]
    lines.append(f"best {len(best)} by {column} ({'smallest' if ascending else 'largest'} first, passing designs first):")
    lines.append("  ".join(f"{h:>{w}}" for h, w in zip(headers, widths)))
    past_needed = False
    for row in best:
        cells = [str(row["point_id"])] + [_cell(row[p]) for p in results.parameters]
        over_range = row["stress_margin_MPa"] is not None and row["stress_margin_MPa"] < 0
        past_needed |= bool(row["passed"]) and over_range
        passed = ("yes*" if over_range else "yes") if row["passed"] else "no"
        cells += [_cell(row[c]) for c, _ in shown] + [passed]
        lines.append("  ".join(f"{c:>{w}}" for c, w in zip(cells, widths)))
    if past_needed:
        lines.append(PAST_NEEDED_NOTE)
    return "\n".join(lines)


#: under the table when a passing design's peak stress over the swept range is above the allowed
PAST_NEEDED_NOTE = ("  * passed with the peak stress over the swept range above the allowed (margin < 0): "
                    "[requirements] check the stress at the joint's needed settings (joint margin), which "
                    "the design meets; the higher stress lies past them")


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

    from ..sweep.results import pareto_front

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
