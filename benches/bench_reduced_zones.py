"""A new design's curve with continuum roots inside an optimisation: direct zones against reduced ones.

Run: python benches/bench_reduced_zones.py [STUDY] [--model continuum_3d|continuum] [--designs N]

On the study's shape optimisation (default: the printable TPU spring's, studies/optimize_shape_tpu.toml),
builds the reduced root zones as ``[optimize] root_zones = "reduced"`` does (the first design's cost,
printed apart: the FE of the sample designs), then takes N seeded designs near the start, as an
optimiser's steps (finite-difference steps and line-search steps of the scaled variables), and
prints per design the CPU time of its curve

- with rigid roots (the reference),
- with the zones condensed by FE for that design (the zone cache cleared: a new design),
- with the reduced zones,

the ratios to the rigid curve, and what the reduced zones change: the largest relative stiffness
difference against the FE of the same zones (same cut), the torque at every angle and the curve's
peak stress against the direct zones' curve. CPU time of this process, one run.
"""

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctedesign.continuum import root_zones as zones_module  # noqa: E402
from ctedesign.geometry.outline import cte_outline  # noqa: E402
from ctedesign.optimize.cte import CTEProblem  # noqa: E402
from ctedesign.study.cte import load_study  # noqa: E402

#: scaled steps of the nearby designs: SLSQP's finite-difference step, then line-search sized steps
STEPS = (1e-4, 1e-4, 3e-3, 1e-2, 3e-2, 5e-2)


def cpu_s(function):
    """(CPU seconds, result) of one call."""
    start = time.process_time()
    result = function()
    return time.process_time() - start, result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", nargs="?", default=str(ROOT / "studies" / "optimize_shape_tpu.toml"))
    parser.add_argument("--model", default="continuum_3d", choices=("continuum", "continuum_3d"))
    parser.add_argument("--designs", type=int, default=len(STEPS))
    args = parser.parse_args()
    study = load_study(args.study).replace_analysis(root_model=args.model)
    study = dataclasses.replace(study, optimize=dataclasses.replace(study.optimize, root_zones="reduced"))
    first, problem = cpu_s(lambda: CTEProblem(study))
    reduced = problem.zones
    print(f"{study.name}, root_model = {args.model}: first design (the reduced zones' {reduced.samples} sample "
          f"designs' FE, their fit, the start's curve): {first:.1f} s CPU")
    print("leave-one-out error of the fit over its samples: "
          + ", ".join(f"{name} {100 * value:.2f} %" for name, value in reduced.errors.items()))
    rng = np.random.default_rng(0)
    print(f"\n{'design':<8} {'rigid s':>8} {'direct s':>9} {'/rigid':>7} {'reduced s':>10} {'/rigid':>7} "
          f"{'dK fit':>8} {'dT max':>8} {'dσ peak':>8}")
    ratios = []
    for index, step in enumerate(STEPS[:args.designs]):
        direction = rng.normal(size=len(problem.paths))
        scaled = np.clip(problem.start + step * direction / np.linalg.norm(direction), 0.0, 1.0)
        candidate = study.with_values(problem.values(scaled))
        rigid_s, _ = cpu_s(lambda: candidate.replace_analysis(root_model="rigid").torque_curve())
        zones_module._cached_root_zones.cache_clear()
        direct_s, direct = cpu_s(candidate.torque_curve)
        reduced_s, fast = cpu_s(lambda: problem.curve(candidate))
        zones = reduced.zones(candidate.cte, candidate.export, candidate.material.E_MPa)
        outline = cte_outline(candidate.cte, candidate.export)
        fit = max(np.abs(zone.stiffness - fe.stiffness).max() / np.abs(fe.stiffness).max() for zone, fe in (
            (zone, zones_module.root_zone_at(candidate.cte, candidate.export, outline, zone.side, zone.arc_mm,
                                             candidate.material.E_MPa, candidate.material.nu,
                                             args.model == "continuum_3d")) for zone in zones))
        loaded = np.abs(direct.torque_Nmm) > 1.0
        torque = np.abs(fast.torque_Nmm[loaded] / direct.torque_Nmm[loaded] - 1).max()
        stress = fast.peak_stress_MPa() / direct.peak_stress_MPa() - 1
        ratios.append(reduced_s / rigid_s)
        print(f"{index:<8} {rigid_s:8.3f} {direct_s:9.2f} {direct_s / rigid_s:7.1f} {reduced_s:10.3f} "
              f"{reduced_s / rigid_s:7.2f} {100 * fit:7.2f}% {100 * torque:7.2f}% {100 * stress:+7.2f}%")
    print(f"\nreduced / rigid: median {np.median(ratios):.2f}, largest {max(ratios):.2f}")


if __name__ == "__main__":
    main()
