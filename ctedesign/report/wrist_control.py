"""Text, JSON and plots of the wrist control experiment (`control wrist`)."""

import dataclasses
import json
import math

import numpy as np

from .common import _png, limit_line, outside_legend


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

    from ..wrist.statics import compliance_ellipse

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
