"""Continuum root zones through the width: plane stress against 3D, on a shipped study.

Run: python benches/bench_root_zones.py [STUDY] [--repeat N]

Prints, for each zone model (``root_model = "continuum"`` and ``"continuum_3d"``), the CPU time of
building the two zones of a new design (the cache cleared before every build), their dofs, the
diagonal of their 3 x 3 stiffness (N/mm, N/mm, N*mm/rad), and the beam model's torque and peak
stress at -15 / -7.5 / +7.5 / +15 deg with those roots. Default study: the printable TPU spring.

Then, for each zone of each model, the two steps of a build that the product does its own way,
against the library's plain way on the same zone: the stiffness assembled by direction pairs
against scikit-fem's linear-elasticity form (CPU s, largest entry difference over the largest
entry), and the held stiffness factorised once, symmetric and without pivoting, against SuperLU's
default pivoting LU (CPU s, solution difference for the axial load case).
"""

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.sparse.linalg import splu
from skfem import asm
from skfem.models.elasticity import linear_elasticity

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctedesign.continuum import root_zones as zones_module  # noqa: E402
from ctedesign.mechanics.root_zone import ROOT_SIDES  # noqa: E402
from ctedesign.study.cte import load_study  # noqa: E402

ANGLES_DEG = (-15.0, -7.5, 7.5, 15.0)
MODELS = ("continuum", "continuum_3d")


def build_cpu_s(study, root_model: str, repeat: int) -> float:
    """Median CPU time (s) of building both zones of a design not in the cache."""
    times = []
    for _ in range(repeat):
        zones_module._cached_root_zones.cache_clear()
        start = time.process_time()
        study.root_zones(root_model)
        times.append(time.process_time() - start)
    return statistics.median(times)


def cpu_s(function):
    """(CPU seconds, result) of one call."""
    start = time.process_time()
    result = function()
    return time.process_time() - start, result


def step_rows(study):
    """The product's zone assembly and factorisation against the library's plain ones, per zone."""
    models, condense = [], zones_module._CutLoads.condense

    def recorded(model):
        models.append(model)
        return condense(model)

    zones_module._CutLoads.condense = recorded
    try:
        for model in MODELS:
            zones_module._cached_root_zones.cache_clear()
            study.root_zones(model)
    finally:
        zones_module._CutLoads.condense = condense
    print(f"\n{'zone':<24} {'dofs':>6} {'pairs s':>8} {'skfem s':>8} {'dK/K':>8} {'sym LU s':>9} "
          f"{'LU s':>7} {'du/u':>8}")
    for index, model in enumerate(models):  # each model's zones in ROOT_SIDES order
        pairs, K = cpu_s(model._linear_stiffness_matrix)
        plain, reference = cpu_s(lambda: asm(linear_elasticity(model.lam, model.mu), model.basis) * model.scale)
        load = sum(model._section_load(beam, 0, model._cut_basis(beam)) for beam in range(len(model._cuts)))
        symmetric, (interior, factor) = cpu_s(lambda: model._held_factor(K))
        u = factor.solve(load[interior])
        pivoting, v = cpu_s(lambda: splu(K[interior][:, interior].tocsc(), permc_spec="MMD_AT_PLUS_A").solve(
            load[interior]))
        name = f"{'3D' if model.dim == 3 else 'plane stress'} {ROOT_SIDES[index % len(ROOT_SIDES)]}"
        print(f"{name:<24} {K.shape[0]:6d} {pairs:8.3f} {plain:8.3f} {abs(K - reference).max() / abs(reference).max():8.1e} "
              f"{symmetric:9.3f} {pivoting:7.3f} {np.abs(u - v).max() / np.abs(v).max():8.1e}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", nargs="?", default=str(ROOT / "studies" / "elbow_tpu_printable.toml"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    study = load_study(args.study)
    print(f"{study.name}: B = {study.cte.width_mm:g} mm, H = {study.cte.thickness_mm:.4g} mm, "
          f"nu = {study.material.nu:g}; CPU time, median of {args.repeat}")
    results = {}
    for model in MODELS:
        cpu = build_cpu_s(study, model, args.repeat)
        zones = study.root_zones(model)
        curve = study.replace_analysis(root_model=model).torque_curve()
        index = [curve.at(math.radians(a)) for a in ANGLES_DEG]
        results[model] = (cpu, zones, curve.torque_Nmm[index], curve.max_stress_MPa[index])
    print(f"{'zones':<14} {'build s':>8} {'dofs hub/outer':>16}  stiffness diagonal hub | outer")
    for model, (cpu, zones, _, _) in results.items():
        diagonal = " | ".join(" ".join(f"{k:8.1f}" for k in np.diag(z.stiffness)) for z in zones)
        print(f"{model:<14} {cpu:8.2f} {zones[0].dofs:>8}/{zones[1].dofs:<7}  {diagonal}")
    plane, solid = (results[m][1] for m in MODELS)
    ratios = " | ".join(" ".join(f"{r:8.4f}" for r in np.diag(s.stiffness) / np.diag(p.stiffness))
                        for p, s in zip(plane, solid))
    print(f"{'3D / plane':<14} {'':>8} {'':>16}  {ratios}")
    print()
    print(f"{'zones':<14} " + " ".join(f"{f'T {a:+g} deg':>12}" for a in ANGLES_DEG)
          + " " + " ".join(f"{f'σ {a:+g} deg':>10}" for a in ANGLES_DEG))
    for model, (_, _, torque, stress) in results.items():
        print(f"{model:<14} " + " ".join(f"{t:12.1f}" for t in torque) + " " + " ".join(f"{s:10.3f}" for s in stress))
    change = results["continuum_3d"][2] / results["continuum"][2] - 1
    print(f"{'3D / plane - 1':<14} " + " ".join(f"{100 * c:11.2f}%" for c in change))
    step_rows(study)


if __name__ == "__main__":
    main()
