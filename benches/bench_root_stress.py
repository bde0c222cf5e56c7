"""Root stress of the continuum roots against the whole part's plane-stress continuum.

Run: python benches/bench_root_stress.py [--designs 6] [--seed 1] [--angle-deg 1]

For the two thin TPU springs (the printable spring's centre line with 6 beams, B 12, H 1.41 mm and
5 beams, B 8, H 1.59 mm), the printable spring itself and seeded designs of
benches/bench_root_models.py (continuum roots), all at a small hub angle: the beam model's peak stress
at each ring's roots (its root zone's peak) and the whole part's small-strain plane-stress peak
within the radius of that zone's cut (the outline at the zones' polygon tolerance, P2 triangles of
H/4 and H/8 along the beams, stresses at the element nodes), with the ratio beam / whole part - 1,
the torques' ratio and the stress ratio at equal torque (the zone's own error, without the beam
model's stiffness error). Linear on both sides, so the angle only scales them.
"""

import argparse
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctedesign.continuum.mesher import MeshSize, mesh_polygons  # noqa: E402
from ctedesign.errors import DesignError, SolverError  # noqa: E402
from ctedesign.continuum.plane_stress import PlaneStressModel  # noqa: E402
from ctedesign.continuum.root_zones import node_stresses, von_mises_MPa, zone_outline_options  # noqa: E402
from ctedesign.geometry.outline import cte_outline  # noqa: E402
from ctedesign.mechanics.beam_section import BeamSection  # noqa: E402
from ctedesign.mechanics.cte_statics import BeamModel  # noqa: E402
from ctedesign.mechanics.validity import root_angles_deg  # noqa: E402
from ctedesign.study.cte import load_study  # noqa: E402

PRINTABLE = ROOT / "studies" / "elbow_tpu_printable.toml"
#: the whole part's element size along the beams over H (two levels)
FINE_PER_THICKNESS = (0.25, 0.125)
#: the fine band reaches this many H from the centre lines (the fillets lie within H/2 + 2 r)
BAND_PER_THICKNESS = 1.5


def thin_studies():
    """The two thin TPU springs with continuum roots (module docstring)."""
    base = load_study(PRINTABLE).replace_analysis(root_model="continuum")
    return [base.replace_cte(beams=6, width_mm=12.0, thickness_mm=1.41),
            base.replace_cte(beams=5, width_mm=8.0, thickness_mm=1.59)]


def whole_part_root_peaks(study, angle_rad: float, fine_per_thickness: float):
    """(hub root peak, outer root peak) von Mises (MPa) of the whole printed part in small-strain
    plane stress at a hub angle, stresses at the element nodes: the largest within the radius of
    the hub zone's cut, and beyond the outer zone's; the spring torque (N*mm) and the model's dofs."""
    design = study.cte
    options = zone_outline_options(design, study.export)
    outline = cte_outline(design, options)
    H = design.thickness_mm
    fine = fine_per_thickness * H
    wall = min(design.inner_ring_radius_mm - design.bore_radius_mm,
               design.outer_ring_radius_mm - design.outer_ring_inner_radius_mm)
    seeds = np.vstack([design.beam_points(i, 200) for i in range(design.beams)])
    points, triangles = mesh_polygons(outline.contours, MeshSize(fine, max(fine, min(8 * fine, wall)),
                                                                 BAND_PER_THICKNESS * H), seeds)
    model = PlaneStressModel(points, triangles, study.material.E_MPa, study.material.nu, design.width_mm,
                             hub_radius_mm=design.bore_radius_mm, clamp_radius_mm=design.outer_ring_radius_mm,
                             order=2, rim_tolerance_mm=2.0 * options.tolerance_mm, law="svk")
    where, components = node_stresses(model, model._linear_displacement(angle_rad))
    stress, radius = von_mises_MPa(components), np.hypot(where[0], where[1])
    hub_cut, outer_cut = cut_radii_mm(study)
    torque = model.linear(angle_rad).torque_Nmm
    return float(stress[radius <= hub_cut].max()), float(stress[radius >= outer_cut].max()), torque, model.dofs


def cut_radii_mm(study) -> tuple[float, float]:
    """Radii (mm) of the hub zone's and the outer zone's cut points."""
    line = study.cte.centerline
    return tuple(float(np.hypot(*line.point(line.parameter_at_arc(zone.arc_mm)))) for zone in study.root_zones())


def beam_root_peaks(study, angle_rad: float) -> tuple[float, float, float]:
    """(hub, outer) root stress (MPa) of the beam model with the study's continuum roots at a hub
    angle (the zones' peak, or the beam's fibre stress at the cut if larger) and the spring torque
    (N*mm); the plane-stress beam section, as the plane-stress zones and the whole part."""
    design, settings = study.cte, study.analysis
    model = BeamModel(design, BeamSection.of(design, study.material), settings.elements,
                      settings.bend_refinement_mm, settings.stress_model, study.root_fillet_mm,
                      settings.root_model, study.root_zones())
    model._solve_reference()
    state = model.solve(angle_rad, settings.step_rad)
    return float(state.node_stress_MPa[0]), float(state.node_stress_MPa[-1]), design.beams * state.torque_Nmm


def comparison(study, angle_rad: float, levels=FINE_PER_THICKNESS):
    """((hub, outer, torque) of the beam model, [(hub, outer, torque, dofs) of the whole part per
    level])."""
    return beam_root_peaks(study, angle_rad), [whole_part_root_peaks(study, angle_rad, level) for level in levels]


def _scan_studies(count: int, seed: int):
    spec = importlib.util.spec_from_file_location("bench_root_models", ROOT / "benches" / "bench_root_models.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return [module.drawn_study(seed, i)
            for i in range(count * 4)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=6, help="seeded designs beside the three named ones")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--angle-deg", type=float, default=0.02)
    args = parser.parse_args()
    angle = math.radians(args.angle_deg)
    thin = thin_studies()
    named = [("thin 6 beams", thin[0]), ("thin 5 beams", thin[1]),
             ("printable", load_study(PRINTABLE).replace_analysis(root_model="continuum"))]
    drawn = [(f"seed {args.seed} #{i}", s.replace_analysis(root_model="continuum"))
             for i, s in enumerate(_scan_studies(args.designs, args.seed)) if s is not None][:args.designs]
    print(f"root stress at {args.angle_deg:g} deg (per degree): beam model (continuum roots) against the whole "
          "part (plane stress, small strain, stresses at element nodes)")
    print(f"{'design':>14} {'N':>2} {'H':>5} {'H/R1':>6} {'angle':>6} {'ring':>5} {'beam':>8} {'H/4':>8} "
          f"{'H/8':>8} {'change':>7} {'beam/FE':>8} {'T b/FE':>7} {'σ/T b/FE':>8}")
    print(f"{'':>14} {'':>2} {'mm':>5} {'-':>6} {'deg':>6} {'':>5} {'MPa/deg':>8} {'MPa/deg':>8} {'MPa/deg':>8} {'%':>7} {'%':>8} "
          f"{'%':>7} {'%':>8}")
    for name, study in named + drawn:
        design = study.cte
        try:
            (*ours, torque), ((*coarse, _, _), (*fine, fine_torque, _)) = comparison(study, angle)
        except (DesignError, SolverError) as error:  # a drawn design the zones cannot cut: say so, go on
            print(f"{name:>14}: {error}")
            continue
        per_degree = 1.0 / args.angle_deg  # linear: the stresses per degree of hub angle
        for ring, root_angle, beam, low, high in zip(("hub", "outer"), root_angles_deg(design), ours, coarse, fine):
            beam, low, high = beam * per_degree, low * per_degree, high * per_degree
            print(f"{name:>14} {design.beams:2d} {design.thickness_mm:5.2f} "
                  f"{design.thickness_mm / design.inner_ring_radius_mm:6.3f} {root_angle:6.1f} {ring:>5} "
                  f"{beam:8.4f} {low:8.4f} {high:8.4f} {100 * (low / high - 1):+7.2f} {100 * (beam / high - 1):+8.2f} "
                  f"{100 * (torque / fine_torque - 1):+7.2f} {100 * (beam * fine_torque / (torque * high) - 1):+8.2f}",
                  flush=True)


if __name__ == "__main__":
    main()
