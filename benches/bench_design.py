"""Springs designed from their requirements: several envelopes, materials and beam counts.

Run: python benches/bench_design.py [CASE ...] [--list]
Each case is a study without thickness, centre line or [optimize.variables] (its text below),
designed by ``optimize_study`` as ``ctedesign optimize`` does. For each: evaluations, wall and CPU
time, whether it met its target within 5 % (target objectives; stiffness_range: the range reached),
lies inside the validity domain, keeps the peak stress within the limit, exports without --force, and
passes the continuum check (plane-stress continuum of the printed part at the range ends: torque
within 5 %, peak stress within 15 % of the limit), and the verdict.
"""

import argparse
import time

from ctedesign.geometry.printability import check_printability
from ctedesign.optimize.core import optimize_study
from ctedesign.optimize.requirement import CONTINUUM_TORQUE_TOLERANCE, RequirementError
from ctedesign.spring.export import export_study
from ctedesign.study.cte import study_from_dict
from ctedesign.study.reading import parse_toml

ANALYSIS = """
[analysis]
max_angle_deg = {angle}
min_angle_deg = -{angle}
step_deg = 2.0
elements = 20
root_model = "continuum"
"""
SEARCH = """samples = 64
starts = 6
polishes = 2
max_iterations = 25
"""

#: name -> (what it is, study text)
CASES = {
    "tpu_3": ("TPU, 3 beams, 8..30 mm, target curve", """
[cte]
beams = 3
width_mm = 8.0
bore_radius_mm = 5.0
inner_ring_radius_mm = 8.0
outer_ring_inner_radius_mm = 30.0
outer_ring_radius_mm = 34.0
[material]
name = "TPU"
""" + ANALYSIS.format(angle=10.0) + """
[optimize]
objective = "target_curve"
target_torque_Nmm = [[-10.0, -150.0], [10.0, 100.0]]
""" + SEARCH),
    "abs_4": ("ABS, 4 beams, Table 1 rings, max torque", """
[cte]
beams = 4
width_mm = 10.0
bore_radius_mm = 6.5
inner_ring_radius_mm = 10.0
outer_ring_inner_radius_mm = 41.0
outer_ring_radius_mm = 46.0
[material]
name = "ABS"
""" + ANALYSIS.format(angle=15.0) + """
[optimize]
objective = "max_torque"
design_deflection_deg = -15.0
""" + SEARCH),
    "soft_5": ("custom soft (E 20 MPa), 5 beams, 6..26 mm, target a1", """
[cte]
beams = 5
width_mm = 6.0
bore_radius_mm = 4.0
inner_ring_radius_mm = 6.5
outer_ring_inner_radius_mm = 26.0
outer_ring_radius_mm = 30.0
[material]
E_MPa = 20.0
nu = 0.45
stress_limit_MPa = 3.0
""" + ANALYSIS.format(angle=10.0) + """
[optimize]
objective = "target_coefficients"
target_a1_Nmm_per_rad = 150.0
""" + SEARCH),
    "stiff_6": ("custom stiff (E 2000 MPa), 6 beams, 12..45 mm, target curve", """
[cte]
beams = 6
width_mm = 8.0
bore_radius_mm = 8.0
inner_ring_radius_mm = 12.0
outer_ring_inner_radius_mm = 45.0
outer_ring_radius_mm = 50.0
[material]
E_MPa = 2000.0
nu = 0.38
stress_limit_MPa = 20.0
""" + ANALYSIS.format(angle=8.0) + """
[optimize]
objective = "target_curve"
target_torque_Nmm = [[-8.0, -1500.0], [8.0, 1200.0]]
""" + SEARCH),
    "tpu_4_range": ("TPU, 4 beams, Table 1 rings, the elbow's stiffness range", """
[cte]
beams = 4
width_mm = 10.0
bore_radius_mm = 6.5
inner_ring_radius_mm = 10.0
outer_ring_inner_radius_mm = 41.0
outer_ring_radius_mm = 46.0
[material]
name = "TPU"
[requirements]
stiffness_range_Nmm_per_rad = [10000.0, 15000.0]
external_torque_Nmm = 500.0
motor_torque_limit_Nmm = 2000.0
""" + ANALYSIS.format(angle=15.0) + """
[optimize]
objective = "stiffness_range"
""" + SEARCH),
}


def design(name: str) -> dict:
    """Design one case and check what it gave."""
    study = study_from_dict(parse_toml(f'[study]\nname = "{name}"\n' + CASES[name][1]))
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        result = optimize_study(study)
    except RequirementError as error:
        return {"name": name, "verdict": f"no design: {error}", "wall": time.perf_counter() - wall,
                "cpu": time.process_time() - cpu}
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    best = result.study
    curve = result.best_curve
    metrics = result.best.metrics
    if "target_error" in metrics:
        target = f"{100 * metrics['target_error']:.2g} %: {'yes' if metrics['target_error'] <= 0.05 else 'NO'}"
    elif study.optimize.objective == "stiffness_range":
        held = all(result.best.constraints.get(k, -1) >= -1e-6 for k in ("stiffness_low", "stiffness_high"))
        target = "range: " + ("yes" if held else "NO")
    else:
        target = "(none)"
    continuum = [c for c in result.caveats if "continuum" in c]
    return {
        "name": name, "evaluations": result.evaluations, "wall": wall, "cpu": cpu, "target": target,
        "valid": curve.validity.inside,
        "stress": f"{metrics['peak_stress_MPa']:.3g}/{best.material.stress_limit_MPa:g}",
        "export": export_study(best).printable and check_printability(best.cte, best.export).printable,
        "verify": "no" if continuum else "yes", "H": best.cte.thickness_mm,
        "verdict": result.verdict.split(";")[0],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", help=f"of {', '.join(CASES)} (default all)")
    parser.add_argument("--list", action="store_true", help="list the cases")
    arguments = parser.parse_args()
    if arguments.list:
        for name, (what, _) in CASES.items():
            print(f"{name:<12} {what}")
        return
    names = arguments.cases or list(CASES)
    print(f"{'case':<12} {'evals':>5} {'wall s':>7} {'CPU s':>6} {'H mm':>5} {'target met (5 %)':<17} {'valid':<5} "
          f"{'stress MPa':<11} {'export':<6} {'verify':<6} verdict")
    for name in names:
        row = design(name)
        if "evaluations" not in row:
            print(f"{name:<12} {'':>5} {row['wall']:7.0f} {row['cpu']:6.0f} {row['verdict']}")
            continue
        print(f"{name:<12} {row['evaluations']:>5} {row['wall']:7.0f} {row['cpu']:6.0f} {row['H']:5.2f} "
              f"{row['target']:<17} {str(row['valid']):<5} {row['stress']:<11} {str(row['export']):<6} "
              f"{row['verify']:<6} {row['verdict']}", flush=True)
    print(f"continuum check: torque within {CONTINUUM_TORQUE_TOLERANCE:.0%}; wall times as this machine was loaded")


if __name__ == "__main__":
    main()
