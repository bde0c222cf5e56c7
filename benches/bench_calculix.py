"""Independent referee: the plane-stress continuum of `ctedesign verify` against CalculiX on the same mesh.

Writes the verify mesh of a study (P2 triangles -> CalculiX CPS6, a thin section scaled to the
width B, see SECTION_MM) as a CalculiX deck: NLGEOM static step, the bore rim nodes moved to the exact rigid rotation, the outer
rim clamped, the material's law (neo-Hookean: *HYPERELASTIC, NEO HOOKE with C10 = mu/2, D1 = 2/K;
St Venant-Kirchhoff: *ELASTIC, which CalculiX uses with NLGEOM as S = C:E). Runs `ccx` (Debian
calculix-ccx), reads the hub reactions and displacements from the .dat file and prints the torque
about the axis beside the project's at each angle. Roots are sharp ([export] root_fillet_mm = 0),
the geometry the issue-11 CalculiX figures were computed on.

With --3d the same for the half-width solid (P2 tetrahedra -> C3D10, symmetry plane u_z = 0, bore
and outer rim with u_z = 0 too), torques doubled.

With --fillets the study's root fillets are kept (the geometry `export` writes); --smooth-fillets
outlines them at the root zones' chordal tolerance, the arc the beam model's zones see (the
export's 0.05 mm cuts a 1.75 mm fillet into 27 deg segments, whose corners CalculiX resolves as
the mesh is refined: 8.10 MPa at one corner of one root of a 5-beam spring at +15 deg).

With --beam the beam model's curve (the study's own models) stands beside CalculiX instead of the
product's continuum on the same mesh (which is then not solved), and CalculiX's peak von Mises
stress (its nodal stresses, extrapolated from the integration points) is printed too. The angles of
one sign run in one CalculiX job, one step each, smallest first. --keep DIR keeps the decks and
CalculiX's output files there.

Run: python benches/bench_calculix.py [--study studies/elbow_tpu.toml] [--mesh-size 1.09] [--angles=-15,15] [--3d]
     [--layers 2] [--fillets [--smooth-fillets]] [--beam] [--keep DIR]
"""

import argparse
import dataclasses
import math
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from skfem import Basis, ElementTriP2

from ctedesign.continuum.root_zones import zone_outline_options
from ctedesign.spring.verify import RIM_TOLERANCE_PER_CHORD, build_model, build_solid_model
from ctedesign.study.cte import load_study

ROOT = Path(__file__).resolve().parent.parent
#: CalculiX expands plane-stress elements into one layer of 3D elements of the section thickness:
#: at B = 10 mm that slab is not plane stress (13 % stiffer for the TPU spring at small strain); a
#: thin section is, and plane-stress torques scale with the thickness (mm)
SECTION_MM = 0.1


def deck(model, study, angles_rad, law: str, increment: float = 0.05) -> str:
    """CalculiX input of the plane-stress model: one step to each hub angle in turn."""
    mesh = model.mesh
    scalar = Basis(mesh, ElementTriP2())
    nodes = scalar.doflocs.T
    cells = scalar.element_dofs.T.copy()  # skfem P2: vertices 0 1 2, edges 01 12 02 = CPS6 order
    x, y = (nodes[cells[:, :3], k] for k in range(2))
    clockwise = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0]) < 0
    cells[clockwise] = cells[clockwise][:, [0, 2, 1, 5, 4, 3]]
    design = study.cte
    tolerance = RIM_TOLERANCE_PER_CHORD * study.export.tolerance_mm

    def rim(radius):
        facets = mesh.facets_satisfying(lambda p: np.abs(np.hypot(p[0], p[1]) - radius) < max(1e-3 * radius, tolerance),
                                        boundaries_only=True)
        return scalar.get_dofs(facets).all()

    hub, clamp = rim(design.bore_radius_mm), rim(design.outer_ring_radius_mm)
    material = study.material
    mu, K = material.E_MPa / (2 * (1 + material.nu)), material.E_MPa / (3 * (1 - 2 * material.nu))
    lines = ["*NODE"] + [f"{i + 1}, {px:.12g}, {py:.12g}, 0" for i, (px, py) in enumerate(nodes)]
    lines += ["*ELEMENT, TYPE=CPS6, ELSET=EALL"]
    lines += [f"{e + 1}, " + ", ".join(str(n + 1) for n in c) for e, c in enumerate(cells)]
    for name, ids in (("HUB", hub), ("CLAMP", clamp)):
        lines.append(f"*NSET, NSET={name}")
        lines += [", ".join(str(i + 1) for i in ids[k:k + 12]) for k in range(0, len(ids), 12)]
    lines.append("*MATERIAL, NAME=M")
    if law == "neo-hookean":
        lines += ["*HYPERELASTIC, NEO HOOKE", f"{mu / 2:.10g}, {2 / K:.10g}"]
    else:
        lines += ["*ELASTIC", f"{material.E_MPa:.10g}, {material.nu:.10g}"]
    lines += ["*SOLID SECTION, ELSET=EALL, MATERIAL=M", f"{SECTION_MM:.10g}"]
    return "\n".join(lines + _steps(nodes, hub, angles_rad, increment, ["CLAMP, 1, 2, 0"])) + "\n"


def solid_deck(model, study, angles_rad, law: str, increment: float = 0.05) -> str:
    """CalculiX input (C3D10) of the half-width 3D model: symmetry plane z = 0 (u_z = 0), bore rim
    rotated rigidly (u_z = 0), outer rim clamped."""
    from skfem import ElementTetP2

    mesh = model.mesh
    scalar = Basis(mesh, ElementTetP2())
    nodes = scalar.doflocs.T
    local = scalar.element_dofs.T  # (e, 10): vertices, then edge nodes in skfem's order
    cells = [local[:, :4]]
    for i, j in ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)):  # C3D10 edge order
        middle = 0.5 * (nodes[local[:, i]] + nodes[local[:, j]])
        distance = np.linalg.norm(nodes[local[:, 4:]] - middle[:, None, :], axis=2)
        cells.append(local[np.arange(len(local)), 4 + np.argmin(distance, axis=1)][:, None])
    cells = np.hstack(cells)
    tolerance = RIM_TOLERANCE_PER_CHORD * study.export.tolerance_mm

    def on(condition):
        return scalar.get_dofs(mesh.facets_satisfying(condition, boundaries_only=True)).all()

    design = study.cte
    hub = on(lambda p: np.abs(np.hypot(p[0], p[1]) - design.bore_radius_mm) < max(1e-3 * design.bore_radius_mm, tolerance))
    clamp = on(lambda p: np.abs(np.hypot(p[0], p[1]) - design.outer_ring_radius_mm)
               < max(1e-3 * design.outer_ring_radius_mm, tolerance))
    symmetry = on(lambda p: np.abs(p[2]) < 1e-9)
    material = study.material
    mu, K = material.E_MPa / (2 * (1 + material.nu)), material.E_MPa / (3 * (1 - 2 * material.nu))
    lines = ["*NODE"] + [f"{i + 1}, {px:.12g}, {py:.12g}, {pz:.12g}" for i, (px, py, pz) in enumerate(nodes)]
    lines += ["*ELEMENT, TYPE=C3D10, ELSET=EALL"]
    lines += [f"{e + 1}, " + ", ".join(str(n + 1) for n in c) for e, c in enumerate(cells)]
    for name, ids in (("HUB", hub), ("CLAMP", clamp), ("SYM", symmetry)):
        lines.append(f"*NSET, NSET={name}")
        lines += [", ".join(str(i + 1) for i in ids[k:k + 12]) for k in range(0, len(ids), 12)]
    lines.append("*MATERIAL, NAME=M")
    if law == "neo-hookean":
        lines += ["*HYPERELASTIC, NEO HOOKE", f"{mu / 2:.10g}, {2 / K:.10g}"]
    else:
        lines += ["*ELASTIC", f"{material.E_MPa:.10g}, {material.nu:.10g}"]
    lines += ["*SOLID SECTION, ELSET=EALL, MATERIAL=M"]
    fixed = ["CLAMP, 1, 3, 0", "SYM, 3, 3, 0", "HUB, 3, 3, 0"]
    return "\n".join(lines + _steps(nodes, hub, angles_rad, increment, fixed)) + "\n"


def _steps(nodes, hub, angles_rad, increment: float, fixed: list[str]) -> list[str]:
    """One NLGEOM step to each hub angle in turn (the hub rim's exact rigid rotation), the hub's
    displacements and reactions printed at the end of each step, nodal stresses in the .frd."""
    lines = []
    for angle_rad in angles_rad:
        lines += ["*STEP, NLGEOM, INC=1000", "*STATIC", f"{increment:g}, 1.0, 1e-6, {increment:g}", "*BOUNDARY"]
        lines += fixed
        c, s = math.cos(angle_rad), math.sin(angle_rad)
        for i in hub:
            px, py = nodes[i][:2]
            lines += [f"{i + 1}, 1, 1, {c * px - s * py - px:.12g}", f"{i + 1}, 2, 2, {s * px + c * py - py:.12g}"]
        lines += ["*NODE PRINT, NSET=HUB, FREQUENCY=1000", "U, RF", "*NODE FILE, FREQUENCY=1000", "S", "*END STEP"]
    return lines


def read_torques(dat: str, nodes: np.ndarray) -> list[float]:
    """Moment about the z axis (N*mm) of the hub reactions at their displaced positions, one per
    printed block pair of the .dat file (the end of each step)."""
    torques, blocks, current = [], {}, None
    for line in dat.splitlines() + [""]:  # the last block ends with the file
        words = line.split()
        if "for set HUB" in line:
            current = blocks["U" if words[0] == "displacements" else "RF"] = {}
        elif current is not None and words and words[0].isdigit():
            current[int(words[0])] = np.array([float(v) for v in words[1:3]])  # x, y components
        elif not words and current:
            current = None
            if "U" in blocks and "RF" in blocks:
                torque = 0.0
                for node, (fx, fy) in blocks["RF"].items():
                    x, y = nodes[node - 1][:2] + blocks["U"][node]
                    torque += x * fy - y * fx
                torques.append(torque)
                blocks = {}
    return torques


def read_peak_von_mises(frd: str) -> list[float]:
    """Largest von Mises stress (MPa) of CalculiX's nodal stresses, one per STRESS block of the .frd
    file (fixed columns: node in 10, six components in 12 characters each)."""
    peaks, block = [], None
    for line in frd.splitlines():
        if line.startswith(" -4  STRESS"):
            block = []
        elif block is not None and line.startswith(" -1"):
            block.append([float(line[13 + 12 * k:25 + 12 * k]) for k in range(6)])
        elif block is not None and line.startswith(" -3"):
            sxx, syy, szz, sxy, syz, szx = np.array(block).T
            peaks.append(float(np.max(np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2)
                                                + 3 * (sxy ** 2 + syz ** 2 + szx ** 2)))))
            block = None
    return peaks


def run_ccx(text: str, folder: Path, name: str) -> tuple[str, str, float]:
    """Run CalculiX on one deck in ``folder``: (.dat text, .frd text, seconds)."""
    (folder / f"{name}.inp").write_text(text)
    start = time.perf_counter()
    subprocess.run(["ccx", name], cwd=folder, check=True, capture_output=True,
                   env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})
    return (folder / f"{name}.dat").read_text(), (folder / f"{name}.frd").read_text(), time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--study", default=str(ROOT / "studies" / "elbow_tpu.toml"))
    parser.add_argument("--mesh-size", type=float, default=1.09, help="fine element size (mm)")
    parser.add_argument("--angles", default="-15,15", help="hub angles (deg)")
    parser.add_argument("--law", choices=["neo-hookean", "svk"])
    parser.add_argument("--3d", dest="solid", action="store_true", help="half-width P2 tetrahedra (C3D10)")
    parser.add_argument("--layers", type=int, default=2, help="with --3d: layers over the half width")
    parser.add_argument("--increment", type=float, default=0.05,
                        help="CalculiX's largest load increment (fraction of the step)")
    parser.add_argument("--fillets", action="store_true", help="keep the study's root fillets (default: sharp roots)")
    parser.add_argument("--smooth-fillets", action="store_true",
                        help="with --fillets: outline the fillets at the root zones' chordal tolerance (8 deg "
                             "segments) instead of the export's, whose corners on the arc raise CalculiX's peak "
                             "stress as the mesh is refined")
    parser.add_argument("--beam", action="store_true",
                        help="compare with the beam model's curve (not the product's continuum) and print the peak stress")
    parser.add_argument("--keep", help="folder to keep the decks and CalculiX's output files in")
    args = parser.parse_args()
    if shutil.which("ccx") is None:
        raise SystemExit("error: ccx not found (apt-get install calculix-ccx)")
    if args.smooth_fillets and not args.fillets:
        parser.error("--smooth-fillets needs --fillets (sharp roots have no fillet arc to outline)")
    study = load_study(args.study)
    if not args.fillets:
        study = dataclasses.replace(study, export=dataclasses.replace(study.export, root_fillet_mm=0.0))
    elif args.smooth_fillets:
        study = dataclasses.replace(study, export=zone_outline_options(study.cte, study.export))
    law = args.law or study.material.continuum_law
    if args.solid:
        from skfem import ElementTetP2

        model = build_solid_model(study, args.mesh_size, args.layers, law, smooth_fillets=args.smooth_fillets)
        nodes, write, factor, kind = Basis(model.mesh, ElementTetP2()).doflocs.T, solid_deck, 2.0, "3D (half width)"
        kind += f", {args.layers} layers"
    else:
        model = build_model(study, args.mesh_size, law=law, smooth_fillets=args.smooth_fillets)
        nodes, write = Basis(model.mesh, ElementTriP2()).doflocs.T, deck
        factor, kind = study.cte.width_mm / SECTION_MM, "plane stress"
    angles = [float(a) for a in args.angles.split(",")]
    start = time.perf_counter()
    if args.beam:
        analysis = dataclasses.replace(study.analysis, step_rad=math.radians(0.5))
        beam = study.torque_curve(analysis)
        ours = {a: (beam.torque_Nmm[beam.at(math.radians(a))], beam.max_stress_MPa[beam.at(math.radians(a))])
                for a in angles}
        label = "beam model"
    else:
        states = model.nonlinear([math.radians(a) for a in angles], math.radians(5.0))
        ours = {a: (math.nan, math.nan) if s is None else (s.torque_Nmm, s.max_von_mises_MPa) for a, s in zip(angles, states)}
        label = "ctedesign continuum"
    ours_s = time.perf_counter() - start
    roots = f"root fillets {study.root_fillet_mm:g} mm" if args.fillets else "sharp roots"
    print(f"{study.name}, {law}, {kind}, fine size {args.mesh_size:g} mm, {model.dofs} dofs, {roots}; "
          f"CalculiX against the {label}")
    print(f"{'angle deg':>9} {'ours N*mm':>11} {'CalculiX N*mm':>14} {'diff %':>7} {'ours MPa':>9} {'ccx MPa':>8} "
          f"{'diff %':>7} {'ccx s':>6}")
    keep = Path(args.keep) if args.keep else None
    if keep:
        keep.mkdir(parents=True, exist_ok=True)
    for sign in (-1, 1):
        group = sorted((a for a in angles if a * sign > 0), key=abs)
        if not group:
            continue
        text = write(model, study, [math.radians(a) for a in group], law, args.increment)
        name = f"{study.name}_{'3d' if args.solid else 'ps'}_{args.mesh_size:g}mm_{'neg' if sign < 0 else 'pos'}"
        with tempfile.TemporaryDirectory() as scratch:
            dat, frd, ccx_s = run_ccx(text, keep or Path(scratch), name)
        torques = [t * factor for t in read_torques(dat, nodes)]
        stresses = read_peak_von_mises(frd)
        for angle, theirs, peak in zip(group, torques, stresses):
            mine, mine_stress = ours[angle]
            print(f"{angle:9.2f} {mine:11.2f} {theirs:14.2f} {100 * (mine / theirs - 1):7.2f} {mine_stress:9.3f} "
                  f"{peak:8.3f} {100 * (mine_stress / peak - 1):7.2f} {ccx_s / len(group):6.1f}")
    print(f"{label}: {ours_s:.1f} s (all angles)")


if __name__ == "__main__":
    main()
