"""Text, JSON and figures of a calibration and of a measured spring beside the model (no printing)."""

import math
from pathlib import Path

import numpy as np

from ..spring.calibration import CalibrationResult
from ..spring.measured import MeasuredComparison, measured_polynomial


def calibration_text(result: CalibrationResult, joint: dict | None = None) -> str:
    """The fitted parameters with standard errors, correlations, identifiability and residuals;
    ``joint``: optional reachable joint stiffness before/after (see :func:`joint_ranges`)."""
    m = result.measurement
    if result.drive:
        kind = (f"dynamic loop, {m.points} samples; sine {math.degrees(result.drive.amplitude_rad):.2f} deg at "
                f"{result.drive.frequency_Hz:.4g} Hz (angle off the sine by {100 * result.drive.residual_fraction:.2g} %"
                " of it)")
    else:
        kind = (f"static curve, {m.points} points over {math.degrees(m.angle_rad.min()):+.2f} .. "
                f"{math.degrees(m.angle_rad.max()):+.2f} deg")
    lines = [f"{result.original.name} against {Path(m.source).name}: {kind}, peak torque {m.peak_torque_Nmm:.1f} N*mm",
             f"{'parameter':<20} {'study':>10} {'calibrated':>12} {'std error':>11} {'rel':>8}  bounds"]
    for p in result.parameters:
        relative = f"{100 * p.standard_error / abs(p.value):.3g} %" if p.value else "-"
        flags = (" AT BOUND" if p.at_bound else "") + ("" if p.identifiable else " NOT IDENTIFIABLE")
        lines.append(f"{p.name:<20} {p.initial:>10.5g} {p.value:>12.6g} {p.standard_error:>11.3g} {relative:>8}  "
                     f"[{p.bounds[0]:.4g}, {p.bounds[1]:.4g}] {p.unit}{flags}")
    lines.append(f"residual RMS {result.residual_rms_Nmm:.4g} N*mm ({100 * result.residual_fraction:.3g} % of the peak "
                 f"torque); uncalibrated {result.initial_residual_rms_Nmm:.4g} N*mm "
                 f"({100 * result.initial_residual_rms_Nmm / m.peak_torque_Nmm:.3g} %)")
    names = [p.name for p in result.parameters]
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            rho = result.correlation[i, j]
            lines.append(f"correlation {names[i]}, {names[j]}: {rho:+.4f}"
                         + ("" if abs(rho) < 0.99 else ": NOT IDENTIFIABLE separately from this data"))
    if result.combination and result.combination["value"] is not None:
        c = result.combination
        lines.append(f"the data pin down {c['expression']} = {c['value']:.6g} (+- {100 * c['relative_standard_error']:.3g} %);"
                     " fix one of the two (measure H, or take E from a coupon test) and fit the other")
    elif not result.identifiable:
        lines.append("the correlated parameters trade off against each other: fix one and fit the rest")
    lines.append("standard errors are one sigma (about 68 % confidence) from the Jacobian at the fit, "
                 f"{result.evaluations} model evaluations ({result.status}); inf: not determined by the data")
    if joint:
        for label, value in joint.items():
            text = "none within the range" if value is None else f"{value[0]:.1f} .. {value[1]:.1f} N*mm/rad"
            lines.append(f"reachable joint stiffness as validate finds it, {label}: {text}")
    verdict = result.verdict
    if verdict is not None:
        scatter = ("" if verdict.scatter_Nmm is None or not verdict.scatter_Nmm > 0
                   else f", {result.residual_rms_Nmm / verdict.scatter_Nmm:.3g} times the data's scatter")
        lines.append(f"VERDICT: PASS (the fit is accepted: residual {100 * result.residual_fraction:.3g} % of the peak"
                     f"{scatter})" if verdict.passed else f"VERDICT: FAIL ({verdict.summary()})")
    return "\n".join(lines)


def joint_ranges(result: CalibrationResult) -> dict | None:
    """Reachable joint stiffness (validate's rows, simulated curve) before and after calibration,
    when the study has [requirements]."""
    from ..elbow.joint import CTECharacteristic
    from ..spring.pipeline import static_curve
    from ..elbow.validation import validate_joint

    if result.original.requirements is None:
        return None
    out = {}
    for label, study in (("uncalibrated", result.original), ("calibrated", result.study)):
        out[label] = validate_joint(CTECharacteristic.from_curve(static_curve(study)), study.material,
                                    study.requirements).reachable_stiffness_Nmm_per_rad
    return out


def calibration_plot_png(result: CalibrationResult, calibrated_curve, initial_curve, title: str = "") -> bytes:
    """Measured points, calibrated and uncalibrated model (static curves, or loops for a dynamic run),
    and the residuals below."""
    from matplotlib.figure import Figure

    from .common import _png

    m = result.measurement
    figure = Figure(figsize=(7.0, 7.0), layout="constrained")
    top, bottom = figure.subplots(2, 1, height_ratios=(3, 1))
    degrees = np.degrees(m.angle_rad)
    top.plot(degrees, m.torque_Nmm, ".", ms=4, color="0.4", label=f"measured ({m.points} points)")
    labels = ", ".join(f"{p.name} {p.value:.4g}" for p in result.parameters)
    if result.drive:
        order = np.argsort(result.drive.phase(m.time_s))
        closed = np.append(order, order[0])
        top.plot(degrees[closed], result.model_Nmm[closed], "-", color="tab:blue", label=f"calibrated loop ({labels})")
        top.plot(degrees[closed], result.initial_model_Nmm[closed], "--", color="tab:red", label="uncalibrated loop")
        x, xlabel = m.time_s, "time [s]"
    else:
        x, xlabel = degrees, "hub rotation [deg] (negative: clockwise)"
    top.plot(np.degrees(calibrated_curve.angle_rad), calibrated_curve.torque_Nmm, "-" if not result.drive else ":",
             color="tab:blue", label=f"calibrated static curve ({labels})" if not result.drive else "calibrated static curve")
    top.plot(np.degrees(initial_curve.angle_rad), initial_curve.torque_Nmm, "--" if not result.drive else ":",
             color="tab:red", alpha=0.8 if not result.drive else 0.5, label="uncalibrated static curve")
    top.set_xlabel("hub rotation [deg] (negative: clockwise)")
    top.set_ylabel("torque [N*mm]")
    top.legend(fontsize=8)
    bottom.plot(x, result.initial_model_Nmm - m.torque_Nmm, ".", ms=3, color="tab:red", label="uncalibrated - measured")
    bottom.plot(x, result.residual_Nmm, ".", ms=3, color="tab:blue",
                label=f"calibrated - measured (RMS {result.residual_rms_Nmm:.3g} N*mm)")
    bottom.axhline(0.0, color="k", lw=0.8)
    bottom.set_xlabel(xlabel)
    bottom.set_ylabel("model - measured [N*mm]")
    bottom.legend(fontsize=8)
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    if title:
        figure.suptitle(title)
    return _png(figure)


def measured_text(comparison: MeasuredComparison) -> str:
    """Lines for ``validate --measured`` and the report: the model against the measured spring and
    the joint of two measured springs."""
    m = comparison.measurement
    lo, hi = comparison.unloaded_stiffness_range_Nmm_per_rad
    lines = [f"measured ({Path(m.source).name}, {'dynamic loop' if m.dynamic else 'static'}, {m.points} points, "
             f"{math.degrees(m.angle_rad.min()):+.2f} .. {math.degrees(m.angle_rad.max()):+.2f} deg): model - measured "
             f"torque RMS {comparison.model_minus_measured_rms_Nmm:.4g} N*mm "
             f"({100 * comparison.fraction_of_peak:.3g} % of the peak {m.peak_torque_Nmm:.1f} N*mm"
             + ("; the loop's elastic part)" if m.dynamic else ")")]
    span = comparison.characteristic.range_rad
    lines.append(f"joint of two measured springs: 2 psi'(sigma) spans {lo:.1f} .. {hi:.1f} N*mm/rad over preloads "
                 f"{math.degrees(span[0]):+.2f} .. {math.degrees(span[1]):+.2f} deg")
    if comparison.validation is not None:
        reach = comparison.validation.reachable_stiffness_Nmm_per_rad
        verdict = "PASS" if comparison.validation.passed else "FAIL"
        lines.append("reachable joint stiffness with the measured springs: "
                     + (f"{reach[0]:.1f} .. {reach[1]:.1f} N*mm/rad" if reach else "none")
                     + f" over allowed preloads (requirements with the measured springs: {verdict})")
    return "\n".join(lines)


def measured_plot_png(comparison: MeasuredComparison, curve, title: str = "") -> bytes:
    """Measured points and their polynomial beside the model curve: torque and stiffness."""
    from matplotlib.figure import Figure

    from .common import _png

    m = comparison.measurement
    polynomial = measured_polynomial(m)
    figure = Figure(figsize=(7.0, 6.5), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    grid = np.linspace(m.angle_rad.min(), m.angle_rad.max(), 200)
    top.plot(np.degrees(m.angle_rad), m.torque_Nmm, ".", ms=4, color="0.4", label="measured")
    top.plot(np.degrees(grid), polynomial(grid), "-", color="tab:orange", label="measured, elastic fit")
    top.plot(np.degrees(curve.angle_rad), curve.torque_Nmm, "--", color="tab:blue", label="model")
    top.set_ylabel("torque [N*mm]")
    bottom.plot(np.degrees(grid), polynomial.deriv()(grid), "-", color="tab:orange", label="measured, elastic fit")
    bottom.plot(np.degrees(curve.angle_rad), curve.stiffness_Nmm_per_rad, "--", color="tab:blue", label="model")
    bottom.set_ylabel("CTE stiffness [N*mm/rad]")
    bottom.set_xlabel("hub rotation [deg] (negative: clockwise)")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        figure.suptitle(title)
    return _png(figure)


def table1_text(check: dict) -> str:
    """The joint check of :func:`~ctedesign.spring.joint_reach.table1_check` as a table and a verdict."""
    lo, hi = check["target_Nmm_per_rad"]
    labels = ("motors only", "motors and stress limit")
    lines = [f"joint of two CTEs, unloaded: k = 2 psi'(sigma) over the symmetric preloads sigma the motors can set, "
             f"|psi(sigma)| <= {check['motor_limit_Nmm']:.1f} N*mm ({check['motor_limit_source']}); "
             f"CTE curve simulated to +-{check['span_deg']:g} deg",
             f"target: {lo:g} .. {hi:g} N*mm/rad (max/min {check['target_ratio']:.2f})",
             f"{'':<34} {'motors only':^36}   {'motors and stress limit':^36}",
             f"{'case':<34} " + "   ".join([f"{'k min':>8} {'k max':>8} {'ratio':>6} {'preload deg':>11}"] * 2)]

    def cells(reach):
        low, high = reach["stiffness_Nmm_per_rad"]
        preload = reach["preload_deg"]
        if low is None:
            return f"{'-':>8} {'-':>8} {'-':>6} {'none':>11}"
        return f"{low:>8.1f} {high:>8.1f} {reach['ratio']:>6.2f} {preload[0]:>+5.1f}..{preload[1]:<+5.1f}"

    values = check["study_values"]
    simulated = check["simulated"]
    study_label = f"simulated (E {values['E_MPa']:g}, H {values['thickness_mm']:g})"
    lines.append(f"{study_label:<34} {cells(simulated['motors only'])}   {cells(simulated['motors and stress limit'])}")
    lines.append(f"{'simulated, no motor limit':<34} {cells(simulated['no motor limit'])}")
    for name, finding in check["parameters"].items():
        rows = {round(row["value"], 12): row for row in finding["scan"]}
        shown = []
        for end, text in (("nearest_low_end", "k min"), ("nearest_high_end", "k max")):
            value = finding["motors and stress limit"][end]
            if value is not None and value not in shown:
                shown.append(value)
                row = rows[round(value, 12)]
                label = f"{name} {value:.4g} ({text} nearest)"
                lines.append(f"{label:<34} {cells(row['motors only'])}   {cells(row['motors and stress limit'])}")
        ratios = ", ".join(f"{finding[label]['largest_ratio'] or math.nan:.2f} ({label})" for label in labels)
        scanned = [row["value"] for row in finding["scan"]]
        lines.append(f"  {name} scanned {min(scanned):.4g} .. {max(scanned):.4g}: largest max/min {ratios}")
    covering = {name: finding[label]["covers_target"] for name, finding in check["parameters"].items()
                for label in labels if finding[label]["covers_target"]}
    if check["single_parameter_can"]:
        lines.append("verdict: " + "; ".join(f"{name} = {values_[0]:.4g} .. {values_[-1]:.4g} covers the target"
                                             for name, values_ in covering.items()))
    else:
        lines.append(f"verdict: no single parameter brings the joint to {lo:g} .. {hi:g} N*mm/rad: a value that "
                     "reaches one end misses the other (the range's max/min ratio is a property of the curve's "
                     "shape and of the preload window, not of its scale)")
    return "\n".join(lines)
