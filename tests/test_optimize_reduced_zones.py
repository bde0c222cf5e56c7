"""An optimisation on a fitted model of part of its physics (root_zones = "reduced"): the model
fitted again about the best design while the search leaves the model's box, resumable; the
best design checked on direct zones; the search's stress margin; progress while the zones build."""

import dataclasses
import math

import numpy as np
import pytest

from ctedesign.errors import StudyError
from ctedesign.optimize import core
from ctedesign.optimize.core import DesignProblem, Evaluation, optimize_study
from ctedesign.optimize.cte import CTEProblem
from ctedesign.optimize.journal import EvaluationJournal
from ctedesign.study.cte import load_study, study_from_dict
from ctedesign.study.optimize_settings import OptimizeSettings

from .conftest import STUDIES

#: the true optimum of the toy problem, in its [0, 1] box
OPTIMUM = {"x": 0.8, "y": 0.7}
#: half width of the toy model's box
REACH = 0.1


@dataclasses.dataclass(frozen=True)
class ToyStudy:
    """Just what DesignProblem needs of a study: [optimize], value(path), with_values(values)."""

    values: dict
    optimize: OptimizeSettings = OptimizeSettings(objective="max_torque", bounds={"x": (0.0, 1.0), "y": (0.0, 1.0)},
                                                  max_iterations=100)

    def value(self, path):
        return self.values[path]

    def with_values(self, values):
        return dataclasses.replace(self, values=dict(values))


class ToyFittedProblem(DesignProblem):
    """Minimise |v - OPTIMUM|^2 on a model that is exact inside a box of half width REACH about its
    centre and wrong outside it (a quadratic pull back into the box), as a fitted model is; after
    ``interrupt_after`` evaluations an evaluation raises KeyboardInterrupt."""

    def __init__(self, study, interrupt_after=None):
        super().__init__(study)
        self.centre = dict(study.values)
        self.evaluated = 0
        self.interrupt_after = interrupt_after

    def score(self, values, candidate):
        self.evaluated += 1
        if self.interrupt_after is not None and self.evaluated > self.interrupt_after:
            raise KeyboardInterrupt
        true = sum((values[p] - OPTIMUM[p]) ** 2 for p in OPTIMUM)
        outside = sum(max(0.0, abs(values[p] - self.centre[p]) - REACH) ** 2 for p in OPTIMUM)
        return Evaluation(values, true + outside, {"bound": 1.0}, {})

    def refit_about(self, values):
        if all(abs(values[p] - self.centre[p]) <= REACH for p in OPTIMUM):
            return False
        self.centre = dict(values)
        self.model_round += 1
        return True

    def curve(self, study):
        return None


def _run(monkeypatch, interrupt_after=None, journal=None, replay=None):
    made = []

    def factory(study, progress=None):
        made.append(ToyFittedProblem(study, interrupt_after))
        return made[-1]

    monkeypatch.setitem(core.PROBLEMS, "cte", factory)
    result = optimize_study(ToyStudy({"x": 0.2, "y": 0.2}), journal=journal, replay=replay)
    return result, made[-1]


def test_the_model_is_fitted_again_until_the_optimum_lies_in_its_box(monkeypatch):
    result, problem = _run(monkeypatch)
    # each round's optimum is pulled back into the box: 0.2 -> 0.63 -> 0.78 -> 0.8 in x (hand solved)
    assert problem.model_round == 2
    assert result.best.values["x"] == pytest.approx(0.8, abs=1e-4)
    assert result.best.values["y"] == pytest.approx(0.7, abs=1e-4)
    assert "fitted again about the best design 2 time(s)" in result.message
    # the best is of the last round's model, where it is exact
    assert result.best.objective == pytest.approx(0.0, abs=1e-7)


def test_without_a_refit_the_search_stays_near_its_first_box(monkeypatch):
    monkeypatch.setattr(ToyFittedProblem, "refit_about", lambda self, values: False)
    result, problem = _run(monkeypatch)
    assert problem.model_round == 0
    # min (x - 0.8)^2 + (x - 0.3)^2 over x > 0.3: x = 0.55
    assert result.best.values["x"] == pytest.approx(0.55, abs=1e-3)


def test_a_run_with_refits_resumes_to_the_uninterrupted_result(monkeypatch, tmp_path):
    whole, _ = _run(monkeypatch)
    path = tmp_path / "toy.history.jsonl"
    journal = EvaluationJournal(path, "toy")
    with pytest.raises(KeyboardInterrupt):
        _run(monkeypatch, interrupt_after=len(whole.history) - 5, journal=journal)
    journal.close()
    assert '"round": 2' in path.read_text()  # interrupted in the third round
    resumed_journal = EvaluationJournal(path, "toy", resume=True)
    resumed, problem = _run(monkeypatch, journal=resumed_journal, replay=resumed_journal.replay)
    resumed_journal.close()
    assert resumed.best.values == whole.best.values and len(resumed.history) == len(whole.history)
    assert problem.evaluated == 5  # only what the interrupted run had not evaluated


def test_a_resized_start_outside_the_box_has_the_model_fitted_about_it(monkeypatch):
    """A start the problem re-sizes (as a CTE start over the stress limit is re-sized in H) far
    outside the model's box: the model is fitted about the re-sized start before SLSQP leaves it."""
    monkeypatch.setattr(ToyFittedProblem, "stress_sized", lambda self, z, evaluation: np.array([0.75, 0.75]))
    result, problem = _run(monkeypatch)
    assert result.history[1].values == {"x": 0.75, "y": 0.75}  # SLSQP's first point: the re-sized start
    # its model was fitted about it: exact there (the first box, about 0.2, would add 2 * 0.45^2)
    assert result.history[1].objective == pytest.approx(0.05**2 + 0.05**2, abs=1e-12)
    assert problem.model_round == 1
    assert result.best.values["x"] == pytest.approx(0.8, abs=1e-4)


@pytest.fixture(scope="module")
def shape_study():
    """The shape study on plane-stress reduced zones (what the default suite affords)."""
    study = load_study(STUDIES / "optimize_shape_tpu.toml").replace_analysis(root_model="continuum")
    return dataclasses.replace(study, optimize=dataclasses.replace(study.optimize, root_zones="reduced",
                                                                   stress_margin=0.05))


@pytest.fixture(scope="module")
def shape_problem(shape_study):
    said = []
    problem = CTEProblem(shape_study, progress=lambda *args: said.append(args))
    return problem, said


def test_the_zones_build_with_a_progress_line_and_are_refitted_about_a_design_outside_their_box(shape_problem):
    problem, said = shape_problem
    texts = [args[0] for args in said]
    assert texts[0] == "reduced root zones: FE of the sample designs"
    assert texts[1].startswith("reduced root zones: the FE of 1 of ") and texts[1].endswith(" sample designs done")
    assert texts[-1] == ""  # the line then counts evaluations
    inside = dict(problem.values(problem.start))
    assert not problem.refit_about(inside) and problem.model_round == 0
    box = problem.zone_box
    path = "cte.control_points[2][0]"  # bounds 15 .. 24 mm, the start 17.58 mm
    outside = dict(inside, **{path: box[path][1] + 0.5})
    zones = problem.zones
    assert problem.refit_about(outside) and problem.model_round == 1 and problem.zones is not zones
    low, high = problem.zone_box[path]
    assert low < outside[path] < high and (high - low) == pytest.approx(2 * 0.1 * (24.0 - 15.0))


def test_the_search_holds_the_stress_margin_and_the_check_judges_the_allowed_stress(shape_study, shape_problem):
    problem, _ = shape_problem
    assert problem.search_stress_MPa == pytest.approx(0.95 * 8.0)
    evaluation = problem.evaluate(problem.start)
    peak = evaluation.metrics["peak_stress_MPa"]
    assert evaluation.constraints["stress"] == pytest.approx(1 - peak / 7.6 - core.CONSTRAINT_MARGIN, rel=1e-12)
    study = shape_study.with_values(problem.values(problem.start))
    reduced = problem.curve(study)
    found = problem.caveats(study, reduced)
    direct = study.torque_curve()  # the direct plane-stress zones: the independent FE of the same roots
    line, = problem.check_lines
    assert line.startswith("direct root zones (the model validate judges)")
    assert f"peak stress {direct.peak_stress_MPa():.3g} MPa" in line
    # the reduced zones follow the direct ones within their tolerance on this design
    at = reduced.at(problem.design_deflection_rad)
    assert abs(direct.torque_Nmm[at] / reduced.torque_Nmm[at] - 1) < 0.03
    refused = [c for c in found if c.startswith("on its direct root zones")]
    assert bool(refused) == (direct.peak_stress_MPa() > 8.0)  # the shape study's start reads about 8.6 MPa
    # an allowed stress just over and just under the direct peak: the check passes, then refuses
    allowed = problem.allowed_stress_MPa
    try:
        for factor, refuses in ((1.01, False), (0.99, True)):
            problem.allowed_stress_MPa = factor * direct.peak_stress_MPa()
            assert any(c.startswith("on its direct root zones the peak stress is")
                       for c in problem.caveats(study, reduced)) == refuses
    finally:
        problem.allowed_stress_MPa = allowed


@pytest.mark.parametrize("margin", [-0.01, 0.6, math.nan])
def test_a_bad_stress_margin_is_a_one_line_error(margin):
    import tomllib

    data = tomllib.loads((STUDIES / "optimize_shape_tpu.toml").read_text())
    data["optimize"]["stress_margin"] = margin
    with pytest.raises(StudyError, match=r"optimize\.stress_margin must be a"):
        study_from_dict(data, "x")
