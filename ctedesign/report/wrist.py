"""Text, JSON and plots of the wrist analyses. Pure functions returning text or bytes."""

import io
import math

import numpy as np

from ..wrist.kinematics import LEG_NAMES


def transmission_table(curve: dict) -> str:
    """Fixed-width table of the transmission curve and its summary lines."""
    has_exudyn = "exudyn_torque_Nmm" in curve
    header = (f"{'delta':>7} {'torque':>9} {'stiffness':>10} {'energy':>8} {'gamma R':>8} {'gamma L':>8}"
              f" {'T right':>8} {'T left':>8}" + (f" {'Exudyn':>9}" if has_exudyn else "") + "\n"
              f"{'rad':>7} {'N*mm':>9} {'N*mm/rad':>10} {'N*mm':>8} {'deg':>8} {'deg':>8} {'N':>8} {'N':>8}"
              + (f" {'N*mm':>9}" if has_exudyn else ""))
    rows = [header]
    for i, delta in enumerate(curve["delta_rad"]):
        row = (f"{delta:7.3f} {curve['torque_Nmm'][i]:9.2f} {curve['stiffness_Nmm_per_rad'][i]:10.1f}"
               f" {curve['energy_Nmm'][i]:8.2f} {math.degrees(curve['right_gamma_rad'][i]):8.3f}"
               f" {math.degrees(curve['left_gamma_rad'][i]):8.3f} {curve['right_tension_N'][i]:8.2f}"
               f" {curve['left_tension_N'][i]:8.2f}")
        if has_exudyn:
            row += f" {curve['exudyn_torque_Nmm'][i]:9.2f}"
        rows.append(row)
    pack = curve["packaging"]
    rows += [
        "",
        f"motor torque limit {curve['motor_torque_limit_Nmm']:g} N*mm reached at |delta| = "
        f"{curve['saturation_preload_rad']:.4f} rad (largest preload in the neutral posture)",
        f"antagonist branch slack beyond |delta| = {curve['slack_deflection_rad']:.4f} rad; lever end stop at "
        f"{curve['lever_travel_deflection_rad']:.4f} rad",
        f"packaging: {pack['width_mm']:.2f} mm wide (frame side {pack['frame_width_mm']:.2f} mm: "
        f"{'fits' if pack['fits'] else 'DOES NOT FIT'}), {pack['length_mm']:.1f} mm long",
    ]
    if has_exudyn:
        rows.append(f"Exudyn model vs closed form: largest deviation {curve['exudyn_max_deviation_percent']:.3f} % "
                    "of the largest torque")
    return "\n".join(rows)


def kinematics_text(report: dict) -> str:
    """Joint angles of the legs and the pose, in degrees."""
    lines = []
    if "pose" in report:
        ax, ay, az, x, y, z = report["pose"]
        lines.append(f"pose: alpha_x {math.degrees(ax):9.4f} deg  alpha_y {math.degrees(ay):9.4f} deg  "
                     f"alpha_z {math.degrees(az):9.4f} deg  O_e ({x:.3f}, {y:.3f}, {z:.3f}) mm")
    if "calibrated_pose" in report:
        ax, ay, az = (math.degrees(v) for v in report["calibrated_pose"][:3])
        lines.append(f"calibrated (eq 27, preload {report['preload_rad']:.3f} rad): alpha_x {ax:9.4f} deg  "
                     f"alpha_y {ay:9.4f} deg  alpha_z {az:9.4f} deg")
    lines.append(f"{'leg':>4} {'q1 deg':>10} {'q2 deg':>10} {'q3 deg':>10} {'q4 deg':>10}")
    for name in LEG_NAMES:
        lines.append(f"{name:>4} " + " ".join(f"{math.degrees(v):10.4f}" for v in report["legs"][name]))
    if "motor_references_rad" in report:
        refs = ", ".join(f"{math.degrees(v):.4f}" for v in report["motor_references_rad"])
        lines.append(f"motor references (eq 22, from the neutral posture, preload {report['preload_rad']:.3f} rad): "
                     f"{refs} deg")
    return "\n".join(lines)


def stiffness_table(reports: list[dict]) -> str:
    """One row per preload: stiffness eigenvalues, motor torques, drift and load deflection."""
    header = (f"{'preload':>8} {'K_u min':>9} {'K_u max':>9} {'max motor':>10} {'drift':>8} {'load defl':>10}\n"
              f"{'rad':>8} {'N*mm/rad':>9} {'N*mm/rad':>9} {'N*mm':>10} {'deg':>8} {'deg':>10}")
    rows = [header]
    for r in reports:
        drift = math.degrees(float(np.linalg.norm(np.subtract(r["unloaded_posture_rad"], r["posture_rad"]))))
        load = r.get("load_deflection_rad")
        rows.append(f"{r['preload_rad']:8.3f} {r['stiffness_eigenvalues_Nmm_per_rad'][0]:9.1f}"
                    f" {r['stiffness_eigenvalues_Nmm_per_rad'][1]:9.1f} {max(map(abs, r['motor_torques_Nmm'])):10.1f}"
                    f" {drift:8.4f} " + (f"{math.degrees(load):10.4f}" if load is not None else f"{'-':>10}"))
    return "\n".join(rows)


def transmission_plot_png(curve: dict, title: str) -> bytes:
    """Torque and stiffness against delta (PNG bytes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .common import limit_line, outside_legend

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.6, 6.4), sharex=True, layout="constrained")
    top.plot(curve["delta_rad"], curve["torque_Nmm"], label="closed form")
    if "exudyn_torque_Nmm" in curve:
        top.plot(curve["delta_rad"], curve["exudyn_torque_Nmm"], "o", mfc="none", label="Exudyn")
    limit = curve["motor_torque_limit_Nmm"]
    limit_line(top, limit, f"motor limit +{limit:g} N*mm", color="grey")
    limit_line(top, -limit, f"motor limit -{limit:g} N*mm", color="grey", left=True)
    top.set_ylim(-1.2 * limit, 1.2 * limit)
    top.set_ylabel("joint torque [N*mm]\n(restoring: opposite sign to delta)")
    outside_legend(top)
    bottom.plot(curve["delta_rad"], curve["stiffness_Nmm_per_rad"])
    bottom.set_ylabel("stiffness [N*mm/rad]")
    bottom.set_xlabel("deflection delta [rad]")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return _png(fig)


def ellipse_plot_png(reports: list[dict], title: str) -> bytes:
    """Compliance ellipses of the coupler rotation (projected on the base y-z plane) per preload."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .common import outside_legend

    fig, ax = plt.subplots(figsize=(7.4, 5.6), layout="constrained")
    angle = np.linspace(0, 2 * math.pi, 181)
    for r in reports:
        ellipse = r["compliance_ellipse"]
        axes = np.array(ellipse["axes"])
        semi = np.array(ellipse["semi_axes_rad_per_Nmm"])
        points = (semi[0] * np.outer(np.cos(angle), axes[0]) + semi[1] * np.outer(np.sin(angle), axes[1]))
        ax.plot(points[:, 1] * 1e3, points[:, 2] * 1e3, label=f"preload {r['preload_rad']:.2f} rad")
    ax.set_aspect("equal")
    ax.set_xlabel("rotation about y per unit torque [mrad/(N*mm)]")
    ax.set_ylabel("rotation about z per unit torque [mrad/(N*mm)]")
    ax.grid(True, alpha=0.3)
    outside_legend(ax)
    ax.set_title(title)
    return _png(fig)


def optimization_plot_png(result) -> bytes:
    """Before/after of a wrist optimisation (PNG bytes): joint torque and stiffness of one
    transmission against delta, and the neutral coupler stiffness against the preload."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .common import limit_line, outside_legend

    fig, (torque, stiffness, coupler) = plt.subplots(3, 1, figsize=(7.6, 8.4), layout="constrained")
    for label, curve, style in (("before", result.initial_curve, "--"), ("after", result.best_curve, "-")):
        torque.plot(curve["delta_rad"], curve["torque_Nmm"], style, label=label)
        stiffness.plot(curve["delta_rad"], curve["stiffness_Nmm_per_rad"], style, label=label)
        coupler.plot(curve["preload_rad"], curve["coupler_stiffness_Nmm_per_rad"], style, label=label)
    limit = result.best_curve["motor_torque_limit_Nmm"]
    limit_line(torque, limit, f"motor limit +{limit:g} N*mm", color="grey")
    limit_line(torque, -limit, f"motor limit -{limit:g} N*mm", color="grey", left=True)
    torque.set_ylim(-1.2 * limit, 1.2 * limit)
    torque.set_ylabel("joint torque [N*mm]\n(restoring: opposite sign to delta)")
    stiffness.set_ylabel("transmission stiffness\n[N*mm/rad]")
    for ax in (torque, stiffness):
        ax.set_xlabel("deflection delta [rad], to the saturation preload")
    coupler.set_ylabel("coupler stiffness, smallest\neigenvalue of K_u [N*mm/rad]")
    coupler.set_xlabel("preload delta_ref [rad], neutral posture, 0 to saturation")
    for ax in (torque, stiffness, coupler):
        ax.grid(True, alpha=0.3)
        outside_legend(ax)
    fig.suptitle(f"{result.study.name}: {result.study.optimize.objective}")
    return _png(fig)


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


#: one character per limit in the text map of `wrist workspace` (None: reachable)
LIMIT_SYMBOLS = {None: ".", "parametrisation": "P", "tilt_limit": "T", "leg_singularity": "X",
                 "lever_end_stop": "L", "spring_extension": "E", "motor_torque": "M", "stability": "S",
                 "solver": "?"}
#: the heat maps of `wrist workspace --plot`: quantity key, panel title, unit scale
WORKSPACE_PANELS = (
    ("stiffness_min_Nmm_per_rad", "K_u smallest eigenvalue", "N*mm/rad", 1.0),
    ("stiffness_max_Nmm_per_rad", "K_u largest eigenvalue", "N*mm/rad", 1.0),
    ("motor_torque_margin_Nmm", "motor torque margin", "N*mm", 1.0),
    ("min_tendon_tension_N", "smallest tendon tension", "N", 1.0),
    ("load_rotation_rad", "payload deflection", "deg", 180.0 / math.pi),
)
#: a map whose values vary by less than this share of their magnitude is drawn as one colour and
#: labelled with its value (a colour scale over round-off would mean nothing)
FLAT_SHARE = 1e-6


def workspace_text(result: dict, elapsed_s: float | None = None) -> str:
    """Summary per preload and a character map of the reachable postures and the stopping limits."""
    axis = np.degrees(result["alpha_y_rad"])
    lines = [f"workspace: u = (alpha_y, alpha_z) on a {axis.size} x {axis.size} grid from {axis[0]:g} to {axis[-1]:g} "
             f"deg, step {math.degrees(result['step_rad']):g} deg; "
             f"tilt limit {math.degrees(result['tilt_limit_rad']):g} "
             f"deg; payload {'on' if result['payload'] else 'off'}"
             + (f"; {elapsed_s:.1f} s" if elapsed_s is not None else "")]
    for grid in result["maps"]:
        counts = grid["counts"]
        total = sum(counts.values())
        stops = ", ".join(f"{key} {n}" for key, n in sorted(counts.items()) if key != "reachable")
        lines.append("")
        lines.append(f"preload {grid['preload_rad']:.3f} rad: "
                     f"{counts.get('reachable', 0)} of {total} postures reachable"
                     + (f"; stopped by {stops}" if stops else ""))
        ranges = []
        for key, label, unit, scale in (("stiffness_min_Nmm_per_rad", "K_u min", "N*mm/rad", 1.0),
                                        ("stiffness_max_Nmm_per_rad", "K_u max", "N*mm/rad", 1.0),
                                        ("motor_torque_margin_Nmm", "motor margin", "N*mm", 1.0),
                                        ("min_tendon_tension_N", "tendon tension", "N", 1.0),
                                        ("tendon_slack_margin_rad", "slack margin", "rad", 1.0),
                                        ("drift_rad", "drift", "deg", 180 / math.pi),
                                        ("load_rotation_rad", "load deflection", "deg", 180 / math.pi)):
            values = np.array(grid[key], float) * scale
            if np.any(np.isfinite(values)):
                ranges.append(f"{label} {np.nanmin(values):.4g} to {np.nanmax(values):.4g} {unit}")
        for start in range(0, len(ranges), 3):
            lines.append("  " + "; ".join(ranges[start:start + 3]))
        for key, example in sorted(grid["examples"].items()):
            ay, az = np.degrees(example["posture_rad"])
            lines.append(f"  {key} first at ({ay:g}, {az:g}) deg: {example['message']}")
        lines.append(f"  map: rows alpha_y {axis[-1]:g} .. {axis[0]:g} deg (top to bottom), columns alpha_z "
                     f"{axis[0]:g} .. {axis[-1]:g} deg")
        for row in reversed(grid["limit"]):
            lines.append("    " + "".join(LIMIT_SYMBOLS.get(limit, "?") for limit in row))
    used = sorted({limit for grid in result["maps"] for row in grid["limit"] for limit in row if limit})
    lines.append("")
    lines.append("legend: . reachable" + "".join(f", {LIMIT_SYMBOLS.get(k, '?')} {k}" for k in used))
    for key in used:
        if key in result["limits"]:
            limit = result["limits"][key]
            lines.append(f"  {key}: {limit['bounds']} ({limit['source']})")
    return "\n".join(lines)


def workspace_plot_png(result: dict, title: str) -> bytes:
    """Heat maps over (alpha_z, alpha_y) in deg, one row per preload: the stopping limits, then one
    panel per quantity of WORKSPACE_PANELS (its unit on the colour bar; a flat map says its value
    instead); the reachable boundary drawn in black on every panel."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    axis = np.degrees(result["alpha_y_rad"])
    half = (axis[1] - axis[0]) / 2 if axis.size > 1 else 1.0
    edges = np.append(axis - half, axis[-1] + half)
    panels = [p for p in WORKSPACE_PANELS if result["payload"] or p[0] != "load_rotation_rad"]
    columns = 3
    per_preload = -(-(len(panels) + 1) // columns)
    rows = len(result["maps"]) * per_preload
    fig = Figure(figsize=(4.2 * columns, 3.6 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False)
    keys = list(LIMIT_SYMBOLS)
    colours = ["#f2f2f2", "#7f7f7f", "#bdbdbd", "#6a3d9a", "#e31a1c", "#ff7f00", "#1f78b4", "#33a02c", "#000000"]
    limit_map = ListedColormap(colours)
    for index, grid in enumerate(result["maps"]):
        row = axes[index * per_preload:(index + 1) * per_preload].ravel()
        preload = f"preload {grid['preload_rad']:.2f} rad"
        codes = np.array([[keys.index(limit) if limit in keys else len(keys) - 1 for limit in line]
                          for line in grid["limit"]], float)
        reachable = np.array(grid["reachable"], float)
        row[0].pcolormesh(edges, edges, codes, cmap=limit_map,
                          norm=BoundaryNorm(np.arange(len(keys) + 1) - 0.5, len(keys)))
        present = sorted({int(c) for c in codes.ravel()})
        handles = [Rectangle((0, 0), 1, 1, color=colours[c]) for c in present]
        row[0].legend(handles, ["reachable" if keys[c] is None else keys[c] for c in present], fontsize=6,
                      loc="center", framealpha=0.8)
        row[0].set_title(f"{preload}: what stops it", fontsize=9)
        for ax, (key, label, unit, scale) in zip(row[1:], panels):
            values = np.ma.masked_invalid(np.array(grid[key], float) * scale)
            ax.set_title(f"{label}, {preload}", fontsize=8)
            low, high = (float(values.min()), float(values.max())) if values.count() else (0.0, 0.0)
            if high - low <= FLAT_SHARE * max(abs(low), abs(high)):
                ax.pcolormesh(edges, edges, np.ma.masked_array(np.zeros(values.shape), values.mask),
                              cmap=ListedColormap(["#9ecae1"]))
                text = f"{high:.4g} [{unit}]\nat every posture" if values.count() else "no value"
                ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=9,
                        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
                continue
            mesh = ax.pcolormesh(edges, edges, values, cmap="viridis", vmin=low, vmax=high)
            bar = fig.colorbar(mesh, ax=ax, shrink=0.85)
            bar.set_label(f"[{unit}]", fontsize=7)
            bar.ax.tick_params(labelsize=7)
        for ax in row[len(panels) + 1:]:
            ax.axis("off")
        for ax in row[:len(panels) + 1]:
            if 0 < reachable.sum() < reachable.size:
                ax.contour(axis, axis, reachable, levels=[0.5], colors="k", linewidths=1.0)
            ax.set_aspect("equal")
            ax.set_xlabel("alpha_z [deg]", fontsize=8)
            ax.set_ylabel("alpha_y [deg]", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(title)
    return _png(fig)
