"""Text and plot of the beam model against the continuum (`verify`)."""

import numpy as np

from .common import HUB_ROTATION_LABEL, _fmt, _png, limit_line, outside_legend
from .cte import stress_model_label


def verification_text(result) -> str:
    """Beam model against continuum, one row per angle, for :class:`~ctedesign.spring.verify.VerificationResult`."""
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
    for step in result.solid_refinement:
        change = "" if step["relative_change"] is None else f", change {100 * step['relative_change']:.2f} %"
        lines.append(f"  3D on the {step['fine_size_mm']:.3g} mm plane mesh: {step['dofs']} dofs, small-strain stiffness "
                     f"{step['linear_stiffness_Nmm_per_rad']:.1f} N*mm/rad{change}")
    if len(result.solid_refinement) > 1:
        lines.append("  3D mesh converged (< 1 % change)" if result.converged_mesh else
                     "  3D mesh NOT converged (>= 1 % change)")
    if result.stiffness:
        lines.append("tangent stiffness dT/dθ (N*mm/rad; the continuum's at the range ends from one-sided differences):")
        lines.append("  " + "; ".join(
            f"{row['angle_deg']:+g} deg: beam {row['beam_Nmm_per_rad']:.0f}, FE {_fmt(row['continuum_Nmm_per_rad'], 0, 0)}"
            + ("" if row["difference"] is None else f" ({100 * row['difference']:+.2f} %)") for row in result.stiffness))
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
