"""The cobyqa method (a derivative-free trust region): the paper's thickness optimum, a shape search
that ends at its stress limit, an interrupted run that resumes to the uninterrupted result."""

import dataclasses
import json

import pytest

from ctedesign.cli import main
from ctedesign.optimize.core import COBYQA_FINAL_RADIUS, optimize_study
from ctedesign.optimize.cte import CTEProblem
from ctedesign.study.cte import load_study

from .conftest import STUDIES, interrupt_cte_scoring

#: the paper's TPU thickness study with two interior control points free (rigid roots: cheap)
SHAPE_VARIABLES = '''"cte.thickness_mm" = [0.8, 8.0]
"cte.control_points[2][0]" = [20.0, 26.0]
"cte.control_points[3][1]" = [1.2, 1.6]
'''


def _with_method(study, method, **changes):
    return dataclasses.replace(study, optimize=dataclasses.replace(study.optimize, method=method, **changes))


def test_cobyqa_finds_the_thickness_optimum_that_slsqp_finds():
    study = load_study(STUDIES / "optimize_thickness_tpu.toml")
    slsqp, cobyqa = (optimize_study(_with_method(study, m)) for m in ("local", "cobyqa"))
    assert cobyqa.status == "converged" and cobyqa.message.startswith("COBYQA")
    # the optimum sits on the stress limit: H to within the final trust radius of the 0.8..8 mm box
    H = {r.method: r.best.values["cte.thickness_mm"] for r in (slsqp, cobyqa)}
    assert H["cobyqa"] == pytest.approx(H["local"], abs=COBYQA_FINAL_RADIUS * 7.2)
    assert cobyqa.best.metrics["peak_stress_MPa"] == pytest.approx(8.0, rel=1e-3)
    assert cobyqa.best.metrics["peak_stress_MPa"] <= 8.0 * (1 + 1e-6)


def _shape_study(tmp_path, method="cobyqa", iterations=100):
    text = (STUDIES / "optimize_thickness_tpu.toml").read_text()
    text = text.replace('"cte.thickness_mm" = [0.8, 8.0]\n', SHAPE_VARIABLES)
    text = text.replace('method = "local"', f'method = "{method}"\nmax_iterations = {iterations}')
    path = tmp_path / "shape.toml"
    path.write_text(text)
    return path


def test_a_cobyqa_shape_search_reaches_slsqps_optimum_on_the_stress_limit(tmp_path):
    study = load_study(_shape_study(tmp_path))
    result, slsqp = optimize_study(study), optimize_study(_with_method(study, "local"))
    assert result.feasible and result.active_constraints == ["stress"]
    assert result.best.objective < result.initial.objective - 0.3  # over 30 % more torque than the start
    # the optimum SLSQP's gradients find on this smooth (rigid-root) model, to what the final trust
    # radius (2e-3 of the bounds) resolves; the first COBYQA run stalls short of it (-1.083 against
    # -1.413) and the restarts go on to it
    assert "run(s)" in result.message and not result.message.startswith("COBYQA (1 run")
    assert result.best.objective == pytest.approx(slsqp.best.objective, rel=3e-3)
    assert result.best.metrics["peak_stress_MPa"] == pytest.approx(8.0, rel=2e-3)


def run(capsys, *args):
    with pytest.raises(SystemExit) as done:
        main(list(args))
    out, err = capsys.readouterr()
    return done.value.code, out, err


def test_an_interrupted_cobyqa_run_resumes_to_the_uninterrupted_result(capsys, tmp_path, monkeypatch):
    path = _shape_study(tmp_path, iterations=15)
    whole, broken = tmp_path / "whole.toml", tmp_path / "broken.toml"
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(whole),
                       "--report", str(tmp_path / "whole.json"))
    assert code in (0, 1), err
    score = interrupt_cte_scoring(monkeypatch, 12)
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(broken))
    assert code == 130 and "the best design so far is written to" in err
    monkeypatch.setattr(CTEProblem, "score", score)
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(broken), "--resume",
                       "--report", str(tmp_path / "broken.json"))
    assert code in (0, 1), err
    resumed, uninterrupted = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("broken", "whole"))
    assert len(resumed["history"]) > 12
    assert resumed["history"] == uninterrupted["history"] and resumed["best"] == uninterrupted["best"]
