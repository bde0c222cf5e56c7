"""Verdicts on converged numbers and verdicts that carry through: the mesh behind validate's and
optimize's verdicts, report's exit code and its judgement of what the elbow controller achieved."""

import dataclasses

import numpy as np
import pytest

from ctedesign.checks import verdict_line
from ctedesign.elbow import validation
from ctedesign.elbow.validation import MESH_ROW, validate_converged, validate_study

from .conftest import STUDIES
from .test_cli import run

TPU = STUDIES / "elbow_tpu.toml"


def with_motor_limit(study, limit_Nmm, elements):
    requirements = dataclasses.replace(study.requirements, motor_torque_limit_Nmm=limit_Nmm)
    return dataclasses.replace(study, requirements=requirements).replace_analysis(elements=elements)


def motor_row(result):
    return next(c for c in result.checks if c.name == "motor torque")


# ------------------------------------------------------------------------ the mesh behind a verdict
def test_a_verdict_the_mesh_changes_is_taken_on_the_refined_mesh(tpu_study):
    # 6 elements put the motor torque at 1154 N*mm, under a 1200 N*mm limit; converged it is about
    # 1245: the coarse PASS of that row is wrong, and validate must not give it
    coarse = with_motor_limit(tpu_study, 1200.0, elements=6)
    assert motor_row(validate_study(coarse)).passed
    result, judged, curve, mesh = validate_converged(coarse)
    assert judged.analysis.elements == 24 and curve.elements == 24
    assert not motor_row(result).passed and not result.passed
    assert not mesh.changed and MESH_ROW not in [c.name for c in result.checks]
    assert any("6 -> 12 elements" in n and "changes the verdict of" in n and "motor torque" in n for n in result.notes)
    assert any("the verdict is taken on 24 elements (the study asks 6)" in n for n in result.notes)
    # the oracle: the rows on a mesh twice as fine again give the same verdicts
    fine = validate_study(with_motor_limit(tpu_study, 1200.0, elements=96))
    assert [c.passed for c in result.checks] == [c.passed for c in fine.checks]
    # refined until the verdict stops changing, not until the number converges: 24 elements are 2 % off
    assert motor_row(result).achieved == pytest.approx(motor_row(fine).achieved, rel=0.03)


def test_a_converged_verdict_costs_one_check_at_five_angles(tpu_study):
    result, judged, _, mesh = validate_converged(with_motor_limit(tpu_study, 2000.0, elements=40))
    assert judged.analysis.elements == 40 and mesh.refined_elements == 80
    assert mesh.angles_deg == pytest.approx((-15.0, -7.5, 0.0, 7.5, 15.0))
    assert mesh.changed == () and 0 < mesh.torque_change < 0.005
    assert [n for n in result.notes if n.startswith("mesh:")] == [mesh.note()]
    assert mesh.note().endswith("the verdict is the same")


def test_a_verdict_that_keeps_changing_fails_its_own_row(tpu_study, monkeypatch):
    monkeypatch.setattr(validation, "MAX_MESH_REFINEMENTS", 0)
    result, judged, _, mesh = validate_converged(with_motor_limit(tpu_study, 1200.0, elements=6))
    assert judged.analysis.elements == 6 and "motor torque" in mesh.changed
    row = next(c for c in result.checks if c.name == MESH_ROW)
    assert not row.passed and not result.passed


def test_validate_says_which_mesh_its_verdict_is_on(capsys, tmp_path):
    study = tmp_path / "tpu_1200.toml"
    study.write_text(TPU.read_text().replace("motor_torque_limit_Nmm = 2000.0", "motor_torque_limit_Nmm = 1200.0"))
    code, text, _ = run(capsys, "validate", str(study), "--elements", "6", "--quiet")
    assert code == 1
    assert "H = 4.35 mm, 24 beam elements" in text.splitlines()[0]
    assert "note: mesh: 6 -> 12 elements" in text and "VERDICT: FAIL" in text


def test_optimize_checks_the_best_design_on_a_refined_mesh(tpu_study):
    # the stress constraint of the thickness optimisation, with the stress limit between the peak
    # stress on 6 and on 12 elements: the refined mesh turns its sign
    from ctedesign.optimize.cte import CTEProblem
    from ctedesign.study.cte import load_study

    from ctedesign.optimize.core import CONSTRAINT_MARGIN

    study = load_study(STUDIES / "optimize_thickness_tpu.toml").replace_analysis(elements=6)
    peaks = [study.replace_analysis(elements=n).torque_curve().peak_stress_MPa() for n in (6, 12)]
    assert abs(peaks[1] / peaks[0] - 1) > 0.01
    factor = study.requirements.stress_safety_factor if study.requirements else 1.0
    limit = float(np.mean(peaks)) / (1 - CONSTRAINT_MARGIN) * factor  # allowed stress between the two peaks
    study = dataclasses.replace(study, material=dataclasses.replace(study.material, stress_limit_MPa=limit))
    problem = CTEProblem(study)
    best = problem.evaluate(problem.start)
    mesh = problem.mesh_check(study, best)
    assert mesh["elements"] == 6 and mesh["refined_elements"] == 12
    assert mesh["changed"] == ["stress"]
    assert (best.constraints["stress"] >= 0) != (mesh["constraints"]["stress"] >= 0)
    converged = study.replace_analysis(elements=40)
    assert problem.mesh_check(converged, problem.score(best.values, converged))["changed"] == []


# ------------------------------------------------------------------------ one vocabulary
def test_one_vocabulary_for_pass_fail_and_caveat():
    assert verdict_line([], []) == "VERDICT: PASS"
    assert verdict_line(["a", "b"], ["c"]) == "VERDICT: FAIL (a; b)"
    assert verdict_line([], ["c", "d"]).startswith("VERDICT: PASS with 2 caveat(s)")


# ------------------------------------------------------------------------ report
def _control_result(tpu_study, a1_factor: float, achieved):
    """Runs of the sine experiment whose plant stiffness is ``achieved(reference)``; the
    controller's model is the curve's quadratic fit with a1 scaled by ``a1_factor``."""
    from ctedesign.elbow.control import ElbowRun
    from ctedesign.elbow.experiments import ElbowControlResult, ElbowControlSettings
    from ctedesign.elbow.model import ModelParameters
    from ctedesign.mechanics.fitting import fit_curve

    curve = tpu_study.torque_curve()
    fit = fit_curve(curve)
    model = ModelParameters(3.4, 3.9, 0.0, 300.0, a1_factor * fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2)
    settings = ElbowControlSettings()
    time = np.linspace(0.0, 8.0, 801)
    reference = settings.references("sine")[1]
    k_d = np.array([reference(t)[0] for t in time])
    runs = [ElbowRun(case, time, np.zeros_like(time), np.zeros_like(time), achieved(k_d), k_d,
                     np.zeros((len(time), 2)), np.zeros((len(time), 4)), 0.0, (-0.1, 0.1), (-0.26, 0.26),
                     label=label, experiment="sine")
            for label in ("exact", "all +20%") for case in ("a", "b", "c")]
    return ElbowControlResult(runs, model, None, settings), curve, fit.direction


def test_the_report_judges_the_stiffness_the_controller_achieved(tpu_study):
    from ctedesign.elbow.joint import AntagonisticJoint, CTECharacteristic
    from ctedesign.report.elbow_control import control_findings

    # a model 20 % too soft in a1 sets too large a preload: the plant's stiffness, 2 psi'(sigma) of
    # the simulated curve at the model's preload, misses the setpoint; the judgement names that cause
    result, curve, direction = _control_result(tpu_study, 0.8, lambda k: k)
    joint = AntagonisticJoint(CTECharacteristic.from_curve(curve, direction))
    a1, a2 = result.model.a1_Nmm_per_rad, result.model.a2_Nmm_per_rad2
    for run in result.runs:
        run.stiffness_Nmm_per_rad = joint.unloaded_stiffness_Nmm_per_rad((0.5 * run.stiffness_reference_Nmm_per_rad - a1)
                                                                         / (2 * a2))
    error = result.runs[2].stiffness_error_Nmm_per_rad
    relative = np.sqrt(np.mean(error**2)) / np.sqrt(np.mean(result.runs[2].stiffness_reference_Nmm_per_rad ** 2))
    assert relative > 0.10
    failures, caveats = control_findings(result, curve, direction, 0.10)
    assert failures[0].startswith("control sine c (exact): the joint stiffness misses its setpoint by "
                                  f"{100 * relative:.3g} % RMS")
    assert failures[-1].startswith("control: cause of the stiffness misses: the controller's quadratic CTE model")
    assert len(failures) == 2 and len(caveats) == 5  # the other five runs miss too: caveats
    # a controller that tracks within 2 %: nothing to say
    result, curve, direction = _control_result(tpu_study, 1.0, lambda k: 0.98 * k)
    assert control_findings(result, curve, direction, 0.10) == ([], [])


def test_the_report_puts_its_verdict_first_and_its_caveats_in_a_list(tpu_study):
    from ctedesign.report.document import cte_report

    elastic = dataclasses.replace(tpu_study, material=dataclasses.replace(tpu_study.material, retardation_time_s=None),
                                  elbow=None)
    document = cte_report(elastic)
    assert not document.passed and document.verdict.startswith("VERDICT: FAIL (validation: beam model validity")
    markdown, page = document.markdown, document.html
    assert markdown.index(f"**{document.verdict}**") < markdown.index("## ")
    assert page.index("<p class=verdict><strong>VERDICT: FAIL") < page.index("<h2>")
    caveats = page[page.index("<h2>Caveats"):]
    assert caveats.index("<ul><li>warning: cte.control_points") < caveats.index("</ul>") < caveats.index("<h2>", 1)
    assert "<li>roots: rigid clamps</li>" in caveats
    assert "white-space:pre-wrap" in page  # long lines of the tables wrap instead of leaving the page


@pytest.mark.slow
def test_report_of_the_printable_spring_fails_on_its_stiffness_control(capsys, tmp_path):
    code, text, err = run(capsys, "report", str(STUDIES / "elbow_tpu_printable.toml"), "--out", str(tmp_path / "r"),
                          "--quick", "--quiet")
    assert code == 1, err
    assert "VERDICT: FAIL (control sine c (exact): the joint stiffness misses its setpoint by 3" in text
    assert "cause of the stiffness misses: the controller's quadratic CTE model" in text
