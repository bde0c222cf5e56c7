"""Where the printable TPU spring's beam model is soft against its continuum, all in plane stress.

Every row sets the beam model (plane-stress continuum root zones, ``root_model = "continuum"``; the
section plane stress through the width: on the centre line, ``"plane_stress"``, or on the curved
bar's neutral axis, ``"curved_bar"``) beside the plane-stress continuum of the whole printed part
(`ctedesign verify`'s model, P2 triangles, fine size H/8) at small strain, so that neither the part's
width nor the 3D zones enter:

1. the shipped spring, and the same rings, H and roots with a radial centre line (every control
   point at 1.5 rad), over H;
2. the shipped spring with its root zones cut further along the beam (the cut's margin beyond the
   clean section, in H): the continuum takes over more of the beam;
3. circular arcs (centre-line radius R, thickness H, sweep) clamped at one end, the other end moved
   rigidly: the plane-stress continuum's end stiffness (tests/specimens.py, solve_arc)
   against the curved Timoshenko beam's (Castigliano: bending, axial and shear energy, shear factor
   5/6), the product's beam element reproduces the latter.

Run: python benches/bench_curved_beam_gap.py
"""

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import quad

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ctedesign.continuum.root_zones as root_zones_module  # noqa: E402
from ctedesign.mechanics.beam_section import RECTANGLE_SHEAR_FACTOR  # noqa: E402
from ctedesign.spring.verify import build_model  # noqa: E402
from ctedesign.study.cte import load_study  # noqa: E402
from tests.specimens import ArcSpecimen, solve_arc  # noqa: E402

STUDIES = ROOT / "studies"
PROBE_RAD = math.radians(1.0)
#: the plane-stress continuum's fine size over H (the spring's k0 changes by 0.03 % from H/4)
FINE_PER_THICKNESS = 1.0 / 8.0


def beam_stiffness(study, section_model: str = "plane_stress") -> float:
    """Small-strain stiffness (N*mm/rad) of the beam model with plane-stress zones."""
    analysis = dataclasses.replace(study.analysis, step_rad=math.radians(0.5), root_model="continuum",
                                   section_model=section_model, min_angle_rad=-PROBE_RAD, max_angle_rad=PROBE_RAD)
    curve = study.torque_curve(analysis)
    return curve.stiffness_Nmm_per_rad[curve.at(0.0)]


def continuum_stiffness(study) -> float:
    model = build_model(study, FINE_PER_THICKNESS * study.cte.thickness_mm)
    return model.linear(PROBE_RAD).torque_Nmm / PROBE_RAD


def arc_stiffness_continuum(specimen: ArcSpecimen) -> np.ndarray:
    """3 x 3 stiffness of end B (x, y mm, rotation rad -> F_x, F_y N, moment about B's centroid N*mm)."""
    R, phi = specimen.radius_mm, specimen.sweep_rad
    tip = np.array([R * math.cos(phi), R * math.sin(phi)])
    theta, arm = 1e-4, 10.0
    motions, forces = [], []
    for pivot in (tip, tip + [arm, 0.0], tip + [0.0, arm]):
        fx, fy, moment_origin = solve_arc(specimen, 6, rotation_rad=theta, pivot_mm=tuple(pivot)).reaction
        motions.append([-theta * (tip[1] - pivot[1]), theta * (tip[0] - pivot[0]), theta])
        forces.append([fx, fy, moment_origin - (tip[0] * fy - tip[1] * fx)])
    return np.array(forces).T @ np.linalg.inv(np.array(motions).T)


def arc_stiffness_beam(specimen: ArcSpecimen) -> np.ndarray:
    """The same stiffness of the curved Timoshenko beam (Castigliano)."""
    sp = specimen
    E, G = sp.E_MPa, sp.E_MPa / (2 * (1 + sp.nu))
    area, inertia = sp.width_mm * sp.thickness_mm, sp.width_mm * sp.thickness_mm**3 / 12
    R, phi = sp.radius_mm, sp.sweep_rad
    tip = np.array([R * math.cos(phi), R * math.sin(phi)])

    def section(load, angle):
        point = R * np.array([math.cos(angle), math.sin(angle)])
        tangent, normal = np.array([-math.sin(angle), math.cos(angle)]), np.array([math.cos(angle), math.sin(angle)])
        arm = tip - point
        return load[2] + arm[0] * load[1] - arm[1] * load[0], load[:2] @ tangent, load[:2] @ normal

    def energy(angle, i, j):
        (m1, n1, v1), (m2, n2, v2) = section(np.eye(3)[i], angle), section(np.eye(3)[j], angle)
        return R * (m1 * m2 / (E * inertia) + n1 * n2 / (E * area) + v1 * v2 / (RECTANGLE_SHEAR_FACTOR * G * area))

    flexibility = np.array([[quad(energy, 0.0, phi, args=(i, j), limit=200)[0] for j in range(3)] for i in range(3)])
    return np.linalg.inv(flexibility)


def main():
    study = load_study(STUDIES / "elbow_tpu_printable.toml")
    radial = [(r, 1.5) for r, _ in study.cte.control_points]
    print("1. small-strain stiffness, N*mm/rad: beam model (plane-stress zones) against the plane-stress part")
    print(f"{'centre line':>12} {'H mm':>6} {'continuum':>10} {'beam':>9} {'beam %':>7} {'curved bar':>11} {'%':>7}")
    for name, points in (("shipped", None), ("radial", radial)):
        for H in (1.2, 2.0, study.cte.thickness_mm):
            changes = {"thickness_mm": H} if points is None else {"thickness_mm": H, "control_points": points}
            variant = study.replace_cte(**changes)
            fe, beam, curved = continuum_stiffness(variant), beam_stiffness(variant), beam_stiffness(variant, "curved_bar")
            print(f"{name:>12} {H:6.3g} {fe:10.1f} {beam:9.1f} {100 * (beam / fe - 1):7.2f} {curved:11.1f} "
                  f"{100 * (curved / fe - 1):7.2f}", flush=True)
    print("\n2. the shipped spring's zones cut further along the beam")
    print(f"{'margin H':>9} {'hub cut mm':>11} {'outer cut mm':>13} {'beam':>9}")
    original = root_zones_module.CUT_MARGIN_PER_THICKNESS
    try:
        for margin in (original, 1.0, 2.0, 3.0):
            root_zones_module.CUT_MARGIN_PER_THICKNESS = margin
            root_zones_module._cached_root_zones.cache_clear()
            zones = study.root_zones("continuum")
            print(f"{margin:9.2f} {zones[0].arc_mm:11.2f} {zones[1].arc_mm:13.2f} {beam_stiffness(study):9.1f}",
                  flush=True)
    finally:
        root_zones_module.CUT_MARGIN_PER_THICKNESS = original
        root_zones_module._cached_root_zones.cache_clear()
    print(f"   (the part: {continuum_stiffness(study):.1f})")
    print("\n3. arcs clamped at one end (TPU, B 10 mm): the curved Timoshenko beam's end stiffness over the continuum's")
    print(f"{'H mm':>5} {'R mm':>5} {'sweep deg':>9} {'K_xx':>7} {'K_yy':>7} {'K_rot':>7}")
    for H, R, sweep in ((3.5, 40.0, 40.0), (3.5, 20.0, 80.0), (3.5, 10.0, 100.0), (1.75, 10.0, 100.0)):
        specimen = ArcSpecimen(radius_mm=R, thickness_mm=H, width_mm=10.0, sweep_rad=math.radians(sweep),
                               E_MPa=study.material.E_MPa, nu=study.material.nu)
        ratio = np.diag(arc_stiffness_beam(specimen)) / np.diag(arc_stiffness_continuum(specimen))
        print(f"{H:5.3g} {R:5.3g} {sweep:9.0f} " + " ".join(f"{r:7.4f}" for r in ratio), flush=True)


if __name__ == "__main__":
    main()
