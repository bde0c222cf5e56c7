"""Text and plot of a CTE optimisation (the wrist's plot is in :mod:`ctedesign.report.wrist`)."""

import numpy as np

from .common import HUB_ROTATION_LABEL, _png, outside_legend


def optimization_text(result) -> str:
    """Before/after table of an :class:`~ctedesign.optimize.core.OptimizationResult`."""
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
    mesh = result.mesh
    if mesh and mesh["constraints"] is not None:
        margins = ", ".join(f"{name} {value:.4g}" for name, value in mesh["constraints"].items())
        lines.append(f"mesh: the best design on {mesh['refined_elements']} beam elements (it was found on "
                     f"{mesh['elements']}): constraints {margins}; "
                     + (f"{', '.join(mesh['changed'])} turns between held and violated" if mesh["changed"]
                        else "each holds or is violated as on the search's mesh"))
    elif mesh:
        lines.append(f"mesh: the best design on {mesh['refined_elements']} beam elements failed: {mesh['changed'][0]}")
    lines += [f"check: {line}" for line in result.checks]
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
