"""The wide-strip section against the 3D part: the beam model's torque with the plane-stress section
(before) and the wide strip (after) beside CalculiX's 3D torque and, with --verify-3d, the product's
own 3D continuum (`ctedesign verify --3d`, as it is: one coarse mesh).

CalculiX: C3D10, NLGEOM, neo-Hookean (TPU) or St Venant-Kirchhoff (ABS), half the width with a
symmetry plane, the exported outline with its fillets outlined as smooth arcs, run by
`benches/bench_calculix.py --3d --fillets --smooth-fillets --beam --increment 0.25 --mesh-size M
--layers L` on the verify mesh: torques and peak stresses (CalculiX's nodal von Mises) of
elbow_tpu_printable and elbow_tpu_printable_5beams on the 1.2 mm plane mesh with 3 layers over B/2
(213k and 226k dofs), elbow_abs_wide on the 0.7 mm plane mesh with 3 layers (337k dofs). The finer meshes that
check them are in the docs' model page.

Run: python benches/bench_wide_section.py [--verify-3d]
"""

import argparse
import dataclasses
import math
from pathlib import Path

from ctedesign.spring.verify import verify_study
from ctedesign.study.cte import load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"
#: CalculiX's 3D torque (N*mm) by study and hub angle (deg), see the module docstring
CALCULIX_3D_NMM = {
    "elbow_tpu_printable": {-15.0: -3076.10, -7.5: -1016.80, 7.5: 402.73, 15.0: 679.83},
    "elbow_tpu_printable_5beams": {-15.0: -4086.54, -7.5: -1526.13, 7.5: 702.68, 15.0: 1038.63},
    "elbow_abs_wide": {-10.0: -597.00, -5.0: -242.12, 5.0: 167.70, 10.0: 291.17},
}
#: CalculiX's peak von Mises stress (MPa) at the same angles
CALCULIX_3D_PEAK_MPA = {
    "elbow_tpu_printable": {-15.0: 8.112, -7.5: 3.843, 7.5: 2.962, 15.0: 5.911},
    "elbow_tpu_printable_5beams": {-15.0: 8.438, -7.5: 3.985, 7.5: 3.674, 15.0: 6.708},
    "elbow_abs_wide": {-10.0: 35.144, -5.0: 15.232, 5.0: 14.942, 10.0: 30.356},
}
ANGLES_DEG = (-15.0, -7.5, 7.5, 15.0)


def curve(study, section_model):
    analysis = dataclasses.replace(study.analysis, step_rad=math.radians(0.5), section_model=section_model)
    return study.torque_curve(analysis)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--verify-3d", action="store_true", help="also run `verify --3d` (minutes to an hour each)")
    args = parser.parse_args()
    print(f"{'design':>27} {'deg':>6} {'plane N*mm':>11} {'wide N*mm':>10} {'CalculiX':>9} {'plane %':>8} "
          f"{'wide %':>7} {'verify3d':>9} {'wide %':>7} {'stress plane/wide MPa':>22} {'CalculiX':>8} {'wide %':>7}")
    for name, reference in CALCULIX_3D_NMM.items():
        study = load_study(STUDIES / f"{name}.toml")
        before, after = curve(study, "plane_stress"), curve(study, "wide_strip")
        angles = sorted(set(ANGLES_DEG) | set(reference))
        continuum = {}
        if args.verify_3d:
            result = verify_study(study, [math.radians(a) for a in ANGLES_DEG], solid=True)
            continuum = {round(math.degrees(c.angle_rad), 3): c.continuum_torque_Nmm for c in result.angles}
        for angle in angles:
            i = before.at(math.radians(angle))
            plane, wide = before.torque_Nmm[i], after.torque_Nmm[i]
            ccx = reference.get(angle, math.nan)
            peak = CALCULIX_3D_PEAK_MPA[name].get(angle, math.nan)
            solid = continuum.get(angle) or math.nan
            print(f"{name:>27} {angle:6.1f} {plane:11.2f} {wide:10.2f} {ccx:9.2f} {100 * (plane / ccx - 1):8.2f} "
                  f"{100 * (wide / ccx - 1):7.2f} {solid:9.2f} {100 * (wide / solid - 1):7.2f} "
                  f"{before.max_stress_MPa[i]:10.3f} / {after.max_stress_MPa[i]:.3f} {peak:8.3f} "
                  f"{100 * (after.max_stress_MPa[i] / peak - 1):7.2f}")
        k0 = before.at(0.0)
        print(f"{name:>27} small-strain stiffness: plane {before.stiffness_Nmm_per_rad[k0]:.1f}, "
              f"wide {after.stiffness_Nmm_per_rad[k0]:.1f} N*mm/rad")


if __name__ == "__main__":
    main()
