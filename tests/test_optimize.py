"""Optimisation: the paper's thickness optimisation, a shape optimisation, infeasibility."""

import dataclasses
import math
import tomllib

import pytest

from ctedesign.errors import StudyError
from ctedesign.optimize.core import optimize_study
from ctedesign.study.cte import load_study, study_from_dict, study_to_toml

from .conftest import STUDIES


def test_paper_thickness_optimisation_abs():
    result = optimize_study(load_study(STUDIES / "optimize_thickness_abs.toml"))
    assert result.feasible and result.active_constraints == ["stress"]
    assert result.best.values["cte.thickness_mm"] == pytest.approx(1.014, rel=0.02)
    assert -result.best.metrics["torque_per_beam_at_design_deflection_Nmm"] == pytest.approx(162.86, rel=0.01)
    assert result.best.metrics["peak_stress_MPa"] <= 42.5
    assert result.best.metrics["peak_stress_MPa"] == pytest.approx(42.5, rel=1e-3)
    # stress is the paper's only constraint; the optimum lies outside the validity domain (p3)
    assert result.verdict.startswith("CONSTRAINTS MET, NOT A DESIGN TO PRINT")
    assert any("tightest bend" in c for c in result.caveats)


def test_paper_thickness_optimisation_tpu():
    result = optimize_study(load_study(STUDIES / "optimize_thickness_tpu.toml"))
    assert result.feasible
    assert result.best.values["cte.thickness_mm"] == pytest.approx(4.35, rel=0.03)
    assert result.best.metrics["peak_stress_MPa"] == pytest.approx(8.0, rel=1e-3)


@pytest.mark.slow  # an optimisation of about 400 evaluations that ends infeasible (below)
@pytest.mark.xfail(strict=True, reason="with the root zones' converged stress (the fillet meshed as an arc, "
                   "sampled on its surface; about 15 % above the old reading) the study's target cannot be "
                   "met under the stress limit: INFEASIBLE, blocked by stress, target missed by 16.2 %; "
                   "optimize_shape_tpu.toml's target or bounds are to be re-set")
def test_shape_optimisation_ends_feasible_and_its_result_exports_without_force():
    from ctedesign.spring.export import export_study

    study = load_study(STUDIES / "optimize_shape_tpu.toml")
    result = optimize_study(study)
    assert result.verdict == "FEASIBLE" and not result.caveats
    assert result.best.metrics["a1_Nmm_per_rad"] == pytest.approx(study.optimize.target_a1_Nmm_per_rad, rel=1e-3)
    assert result.best.metrics["peak_stress_MPa"] <= study.material.stress_limit_MPa
    # the stiffening survives the softer start
    assert result.best.metrics["a2_over_a1_per_rad"] == pytest.approx(result.initial.metrics["a2_over_a1_per_rad"],
                                                                      rel=0.01)
    exported = export_study(result.study)
    assert exported.printable, exported.problems
    assert result.study.torque_curve().validity.inside
    # the written study reloads to the optimised design
    text = study_to_toml(result.study, "test")
    assert study_from_dict(tomllib.loads(text)).cte == result.study.cte


def _global(study, workers, iterations=3):
    settings = dataclasses.replace(study.optimize, method="global", workers=workers, seed=7,
                                   max_iterations=iterations, population=5)
    return optimize_study(dataclasses.replace(study, optimize=settings))


def test_global_method_is_seeded_and_worker_count_does_not_change_it():
    study = load_study(STUDIES / "optimize_thickness_tpu.toml")
    serial, parallel = _global(study, 1), _global(study, 2)
    assert serial.best.values == parallel.best.values
    assert [e.values for e in serial.history] == [e.values for e in parallel.history]
    assert serial.feasible
    assert serial.best.values["cte.thickness_mm"] == pytest.approx(4.42, rel=0.01)  # polished


def test_infeasible_problem_reports_the_blocking_constraint():
    study = load_study(STUDIES / "optimize_thickness_tpu.toml")
    settings = dataclasses.replace(study.optimize, bounds={"cte.thickness_mm": (4.35, 8.0)})
    # every thickness in the bounds above about 4.42 mm breaks the stress limit; demand more torque
    # than the material can give by shrinking the allowed stress
    stiff = dataclasses.replace(study, optimize=settings,
                                material=dataclasses.replace(study.material, stress_limit_MPa=6.0))
    result = optimize_study(stiff)
    assert not result.feasible
    assert result.blocking_constraint == "stress"
    assert result.best.values["cte.thickness_mm"] == pytest.approx(4.35, rel=1e-6)  # least violation


def test_a_start_over_the_stress_limit_is_resized_in_H_before_the_local_search():
    """The paper's TPU spring (rigid roots) under a 6 MPa limit: its start breaks it, and SLSQP
    starts from H scaled by 0.98 * limit / peak. The bending stress at a given deflection grows
    about as H (within 5 % here, the stiffening shifts it), so that start meets the limit."""
    study = load_study(STUDIES / "optimize_thickness_tpu.toml")
    strict = dataclasses.replace(study, material=dataclasses.replace(study.material, stress_limit_MPa=6.0),
                                 optimize=dataclasses.replace(study.optimize, max_iterations=3))
    result = optimize_study(strict)
    start, sized = result.history[0], result.history[1]
    assert start.constraints["stress"] < 0
    H = start.values["cte.thickness_mm"] * 0.98 * 6.0 / start.metrics["peak_stress_MPa"]
    assert sized.values["cte.thickness_mm"] == pytest.approx(H, rel=1e-9)
    assert sized.metrics["peak_stress_MPa"] == pytest.approx(0.98 * 6.0, rel=0.05)


@pytest.mark.parametrize("change, message", [
    ({"cte.widthmm": [1, 2]}, "unknown design path"),
    ({"cte.control_points[0][0]": [9, 11]}, "end point"),
    ({"cte.control_points[9][0]": [9, 11]}, "index out of range"),
    ({"cte.beams": [2, 6]}, "cannot be optimised"),
    ({"cte.thickness_mm": [5.0, 6.0]}, "outside its bounds"),
    ({"cte.thickness_mm": [6.0, 5.0]}, "low must be below high"),
])
def test_bad_optimize_tables_are_rejected(tmp_path, change, message):
    data = tomllib.loads((STUDIES / "optimize_thickness_tpu.toml").read_text())
    data["optimize"]["variables"] = change
    with pytest.raises(StudyError, match=message):
        study = study_from_dict(data)
        optimize_study(study)


def test_objectives_need_their_targets():
    data = tomllib.loads((STUDIES / "optimize_thickness_tpu.toml").read_text())
    data["optimize"]["objective"] = "target_coefficients"
    with pytest.raises(StudyError, match="needs target_a1"):
        study_from_dict(data)
    data["optimize"]["objective"] = "stiffness_range"
    with pytest.raises(StudyError, match="needs requirements.stiffness_range"):
        optimize_study(study_from_dict(data))


def test_target_curve_objective_recovers_a_known_thickness():
    data = tomllib.loads((STUDIES / "optimize_thickness_tpu.toml").read_text())
    target = load_study(STUDIES / "elbow_tpu.toml").replace_cte(thickness_mm=4.0)
    from ctedesign.mechanics import torque_curve

    curve = torque_curve(target.cte, target.material, target.analysis)
    points = [[math.degrees(a), float(t)] for a, t in zip(curve.angle_rad[::5], curve.torque_Nmm[::5])]
    data["optimize"].update(objective="target_curve", target_torque_Nmm=points)
    result = optimize_study(study_from_dict(data))
    assert result.best.values["cte.thickness_mm"] == pytest.approx(4.0, rel=1e-3)


def test_stiffness_range_objective_reaches_the_range_with_a_stress_margin():
    data = tomllib.loads((STUDIES / "optimize_thickness_tpu.toml").read_text())
    data["requirements"] = {"stiffness_range_Nmm_per_rad": [10000.0, 15000.0], "external_torque_Nmm": 500.0}
    data["optimize"] = {"objective": "stiffness_range", "variables": {"cte.thickness_mm": [4.0, 4.8]},
                        "design_checks": []}  # the Table 2 line: only the joint and the stress
    result = optimize_study(study_from_dict(data))
    assert result.feasible
    low, high = result.best.metrics["reachable_stiffness_Nmm_per_rad"]
    assert low <= 10000.0 and high >= 15000.0
    assert result.best.metrics["stress_margin_MPa"] > 0
    assert result.best.objective <= result.initial.objective
    assert set(result.best.constraints) == {"stress", "stiffness_low", "stiffness_high", "torque_held"}


def test_every_candidate_reports_the_same_constraints():
    """SLSQP fixes the constraint names at the start: a design that reaches no needed setting must
    still report torque_held (violated), not drop it."""
    from ctedesign.optimize.core import problem_for

    data = tomllib.loads((STUDIES / "optimize_thickness_tpu.toml").read_text())
    data["requirements"] = {"stiffness_range_Nmm_per_rad": [10000.0, 15000.0], "external_torque_Nmm": 500.0,
                            "motor_torque_limit_Nmm": 2000.0}
    data["optimize"] = {"objective": "stiffness_range", "variables": {"cte.thickness_mm": [3.0, 4.8]},
                        "design_checks": []}
    problem = problem_for(study_from_dict(data))
    start, thin = problem.evaluate(problem.start), problem.evaluate([0.0])  # H = 3 mm: far too soft
    assert set(start.constraints) == set(thin.constraints) == {
        "stress", "stiffness_low", "stiffness_high", "torque_held", "motor_torque"}
    assert thin.constraints["stiffness_high"] < 0 and not thin.feasible


@pytest.mark.parametrize("change, message", [
    ({"objective": "target_coefficients", "target_a2_Nmm_per_rad2": 0.0}, "non-zero"),
    ({"seed": -1}, "optimize.seed"),
    ({"workers": 0}, "optimize.workers"),
    ({"design_deflection_deg": -30.0}, "outside the analysis range"),
])
def test_optimize_settings_that_cannot_work_are_rejected(change, message):
    data = tomllib.loads((STUDIES / "optimize_thickness_tpu.toml").read_text())
    data["optimize"].update(change)
    with pytest.raises(StudyError, match=message):
        study_from_dict(data)
