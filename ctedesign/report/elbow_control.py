"""Text, JSON and plots of the elbow control experiments (`control elbow`)."""

import json

import numpy as np

from ..elbow.control import CASES
from ..study.cte import Study
from .common import _png


def elbow_control_text(result, identified) -> str:
    """The summary table: RMS and peak position (deg) and stiffness (N*mm/rad) errors per run."""
    model = result.model
    lines = [
        f"model: J_q = {model.link_inertia_Nmms2:.3f} N*mm*s^2, J_m = {model.motor_inertia_Nmms2:.3f} N*mm*s^2, "
        f"a1 = {model.a1_Nmm_per_rad:.1f} N*mm/rad, a2 = {model.a2_Nmm_per_rad2:.1f} N*mm/rad^2, "
        f"b1 = {model.b1_Nmms_per_rad:.2f} N*mm*s/rad, G = {model.gravity_torque_Nmm:.1f} N*mm",
        f"plant: {result.plant.cte.source} + b1; motor limit {result.plant.motor_torque_limit_Nmm:.0f} N*mm; "
        f"controller {'continuous' if result.settings.sample_rate_Hz is None else f'at {result.settings.sample_rate_Hz:g} Hz'}, "
        f"poles -{result.settings.position_pole_rad_per_s:g} (position{_order_four_poles(result.settings)}), "
        f"-{result.settings.stiffness_pole_rad_per_s:g} (stiffness) rad/s",
        *_setpoint_lines(result.setpoints),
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


def _setpoint_lines(setpoints) -> list[str]:
    """The stiffness setpoints against the joint's reach and the spring where the model puts them."""
    if setpoints is None:
        return []
    reach = ("none" if setpoints.reachable_Nmm_per_rad is None
             else "{:.0f}..{:.0f} N*mm/rad".format(*setpoints.reachable_Nmm_per_rad))
    errors = ", ".join("beyond the curve" if e is None else f"{e:+.0f}" for e in setpoints.model_errors_Nmm_per_rad)
    return [f"stiffness setpoints {', '.join(f'{k:.0f}' for k in setpoints.setpoints_Nmm_per_rad)} N*mm/rad; "
            f"reachable {reach} holding up to {setpoints.load_Nmm:.0f} N*mm; the spring at the model's preloads: "
            f"{errors} N*mm/rad off"]


def _order_four_poles(settings) -> str:
    """What the text says of the order-4 chains' pole when it differs from case b's."""
    if settings.pole_placement == "equal_poles":
        return ""
    return f"; cases a, c -{settings.position_pole_rad_per_s_of('c'):.1f}, the same bandwidth"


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
        "pole_placement": result.settings.pole_placement,
        "position_pole_by_case_rad_per_s": {case: -result.settings.position_pole_rad_per_s_of(case) for case in CASES},
        "stiffness_pole_rad_per_s": -result.settings.stiffness_pole_rad_per_s,
        "stiffness_setpoints": result.setpoints.to_dict() if result.setpoints else None,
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


def control_findings(result, curve, direction: int, tolerance: float, judged_case: str = "c"):
    """(failures, caveats) of what the controller achieved: per run, the RMS stiffness error against
    the RMS setpoint; beyond ``tolerance`` a failure for ``judged_case`` on the nominal model, else a
    caveat; motor saturation and CTE deflection beyond the simulated range are caveats. A miss is
    given its cause when the controller's quadratic CTE model explains it: the preload the model
    sets for each setpoint (2 psi'(sigma) = k_d with psi = a1 e + a2 e^2) and the joint stiffness the
    simulated ``curve`` (its ``direction``) gives there."""
    from ..elbow.joint import CTECharacteristic

    failures, caveats = [], []
    misses = []
    for run in result.runs:
        reference = run.stiffness_reference_Nmm_per_rad
        error = run.stiffness_error_Nmm_per_rad
        relative = float(np.sqrt(np.mean(error**2)) / np.sqrt(np.mean(reference**2)))
        name = f"{run.experiment} {run.case} ({run.label})"
        if relative > tolerance:
            misses.append((run, name, relative, float(error.min()), float(error.max())))
        if run.saturated_fraction > 0:
            caveats.append(f"control {name}: the motors are at their torque limit {100 * run.saturated_fraction:.2g} % "
                           "of the run")
        if not run.within_cte_range:
            caveats.append(f"control {name}: the CTE deflection leaves the simulated range (the plant is extrapolated)")
    if not misses:
        return failures, caveats
    for run, name, relative, low, high in misses:
        text = (f"control {name}: the joint stiffness misses its setpoint by {100 * relative:.3g} % RMS "
                f"({low:+.0f} .. {high:+.0f} N*mm/rad; at most {100 * tolerance:g} % is accepted)")
        nominal = run.label == result.runs[0].label
        (failures if run.case == judged_case and nominal else caveats).append(text)
    cause = _stiffness_model_cause(result, CTECharacteristic.from_curve(curve, direction))
    (failures if failures else caveats).append(
        f"control: cause of the stiffness misses: {cause}" if cause else
        "control: no cause found for the stiffness misses (the controller's quadratic CTE model explains under "
        "half of them)")
    return failures, caveats


def _stiffness_model_cause(result, cte) -> str | None:
    """The stiffness offset the controller's quadratic CTE model makes at the study's setpoints,
    when it is at least half the size of the nominal runs' mean error, in words (else None)."""
    model, settings = result.model, result.settings
    a1, a2 = model.a1_Nmm_per_rad, model.a2_Nmm_per_rad2
    setpoints = sorted({settings.stiffness_initial_Nmm_per_rad, *(k for _, k in settings.stiffness_steps_Nmm_per_rad)})
    if not a2:
        return None
    offsets = []
    for k in setpoints:
        preload = (0.5 * k - a1) / (2.0 * a2)  # where the model's 2 psi'(sigma) is k
        if not cte.range_rad[0] <= preload <= cte.range_rad[1]:
            continue  # beyond the simulated curve: nothing to compare with
        offsets.append(2.0 * float(cte.stiffness(preload)) - k)
    nominal = [r for r in result.runs if r.label == result.runs[0].label]
    if not offsets:
        return None
    observed = float(np.mean([np.mean(r.stiffness_error_Nmm_per_rad) for r in nominal]))
    mean_offset = float(np.mean(offsets))
    if not (mean_offset * observed > 0 and abs(mean_offset) >= 0.5 * abs(observed)):
        return None
    return (f"the controller's quadratic CTE model (eq 4: a1 = {a1:.0f} N*mm/rad, a2 = {a2:.0f} N*mm/rad^2) "
            f"sets the preload for {setpoints[0]:.0f} .. {setpoints[-1]:.0f} N*mm/rad where the simulated spring "
            f"gives {min(offsets):+.0f} .. {max(offsets):+.0f} N*mm/rad off the setpoint (the runs' mean error: "
            f"{observed:+.0f} N*mm/rad)")
