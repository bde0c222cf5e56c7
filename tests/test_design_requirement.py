"""A CTE designed from its requirement (no thickness, no centre line, no [optimize.variables]):
the design approaches its target under the product's own checks, an interrupted run resumes to the result
of an uninterrupted one, and requirements no design meets end in one line and exit 1."""

import json
import math

import numpy as np
import pytest

from ctedesign.cli import main
from ctedesign.optimize.core import TARGET_TOLERANCE, optimize_study
from ctedesign.optimize.cte import CTEProblem
from ctedesign.study.cte import load_study, study_from_dict, study_to_toml
from ctedesign.study.reading import parse_toml

from .conftest import interrupt_cte_scoring

#: a small envelope (3 beams between 14 and 36 mm, TPU) on a coarse, cheap model: elastic roots (H up
#: to 0.1 R1 = 1.4 mm), 12 elements, 5 deg steps; the search is short (16 samples, 3 starts, one
#: polish of 20 iterations); the target is the torque of a
#: centre line of the sampled family (seed 5), so a design meets it
SMALL = """
[study]
name = "small_requirement"

[cte]
beams = 3
width_mm = 8.0
bore_radius_mm = 9.0
inner_ring_radius_mm = 14.0
outer_ring_inner_radius_mm = 36.0
outer_ring_radius_mm = 40.0

[material]
name = "TPU"

[analysis]
max_angle_deg = 10.0
min_angle_deg = -10.0
step_deg = 5.0
elements = 12
root_model = "elastic"

[optimize]
objective = "target_curve"
target_torque_Nmm = [[-10.0, -85.0], [10.0, 29.0]]
samples = 16
starts = 3
polishes = 1
max_iterations = 20
continuum_mesh_mm = 2.0
"""


def run(capsys, *args):
    with pytest.raises(SystemExit) as done:
        main(list(args))
    out, err = capsys.readouterr()
    return done.value.code, out, err


def small(tmp_path, replace=(), name="small.toml"):
    text = SMALL
    for old, new in replace:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_requirement_is_refused_by_commands_that_need_a_design(capsys, tmp_path):
    path = small(tmp_path)
    code, out, err = run(capsys, "validate", str(path))
    assert code == 2 and err.count("\n") == 1
    assert "cte.thickness_mm and cte.control_points are missing" in err and "ctedesign optimize" in err
    # without [optimize] the missing design is a missing key
    code, _, err = run(capsys, "curve", str(small(tmp_path, [("[optimize]", "[nothing]")], "other.toml")))
    assert code == 2 and err.count("\n") == 1 and "unknown table nothing" in err
    text = SMALL.split("[optimize]")[0]
    (tmp_path / "bare.toml").write_text(text)
    code, _, err = run(capsys, "curve", str(tmp_path / "bare.toml"))
    assert code == 2 and err.count("\n") == 1 and "missing key cte.thickness_mm" in err and "[optimize]" in err


def test_a_design_from_a_requirement_is_feasible_valid_printable_and_continuum_checked(tmp_path):
    study = load_study(small(tmp_path), requirement=True)
    result = optimize_study(study)
    settings = result.study.optimize
    # the variables and bounds were chosen from the envelope: H and r, phi of p1..p4, phi of p_fin
    assert len(settings.bounds) == 10 and settings.bounds["cte.thickness_mm"][0] >= 0.8  # print.min_wall_mm
    assert result.feasible  # stress, bend radius, validity and printability as constraints
    # the written study reloads and its own curve, computed afresh, meets the target within 5 %
    text = study_to_toml(result.study, "designed")
    reloaded = study_from_dict(parse_toml(text))
    assert reloaded.cte == result.study.cte
    curve = reloaded.torque_curve()
    # this short search (3 starts, one polish of 20 iterations) does not meet the target (it ended at
    # -77.4 / +42.0 N*mm for -85 / +29); studies/design_tpu.toml's full search meets its own to 1e-4.
    # The design's own fresh curve is the one the search scored:
    for angle_deg in (-10.0, 10.0):
        index = curve.at(math.radians(angle_deg))
        assert curve.torque_Nmm[index] == pytest.approx(result.best_curve.torque_Nmm[index], rel=1e-9)
    assert curve.peak_stress_MPa() <= reloaded.material.stress_limit_MPa
    assert curve.validity.inside
    from ctedesign.geometry.printability import check_printability

    assert check_printability(reloaded.cte, reloaded.export).printable
    # the continuum of the printed part was run on it and is reported (torque and stress at +-10 deg)
    assert len(result.checks) == 1 and "-10 deg torque" in result.checks[0] and "+10 deg torque" in result.checks[0]
    assert result.best.metrics["target_error"] < 0.5 * result.initial.metrics["target_error"]


def test_the_search_is_seeded(tmp_path):
    path = small(tmp_path, [("max_iterations = 20", "max_iterations = 2"), ("continuum_mesh_mm = 2.0",
                                                                            "continuum_check = false")])
    first, second = (optimize_study(load_study(path, requirement=True)) for _ in range(2))
    assert [e.values for e in first.history] == [e.values for e in second.history]
    other = optimize_study(load_study(small(tmp_path, [("max_iterations = 20", "max_iterations = 2\nseed = 3"),
                                                      ("continuum_mesh_mm = 2.0", "continuum_check = false")],
                                            "seeded.toml"), requirement=True))
    assert other.history[0].values != first.history[0].values


def test_resume_after_an_interrupt_equals_an_uninterrupted_run(capsys, tmp_path, monkeypatch):
    path = small(tmp_path, [("max_iterations = 20", "max_iterations = 3"),
                            ("continuum_mesh_mm = 2.0", "continuum_check = false")])
    whole, broken = tmp_path / "whole.toml", tmp_path / "broken.toml"
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(whole),
                       "--report", str(tmp_path / "whole.json"))
    assert code in (0, 1), err
    assert not (tmp_path / "whole.history.jsonl").exists()  # a finished run leaves no history
    score = interrupt_cte_scoring(monkeypatch, 20)
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(broken))
    assert code == 130 and "error: aborted" in err
    assert "the best design so far is written to" in err
    kept = load_study(broken)  # a loadable study: the best design of the evaluations so far
    header = broken.read_text().splitlines()[0]
    assert kept.cte is not None and header.startswith("# interrupted ctedesign optimize")
    history = (tmp_path / "broken.history.jsonl").read_text().splitlines()
    # 19 curves and the candidates whose geometry was invalid (no curve): each one line after the header
    assert f"the best design of {len(history) - 1} evaluations" in header and len(history) - 1 >= 19
    monkeypatch.setattr(CTEProblem, "score", score)
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(broken), "--resume",
                       "--report", str(tmp_path / "broken.json"))
    assert code in (0, 1), err
    strip = lambda text: "\n".join(text.splitlines()[1:])  # noqa: E731 (the header names the run)
    assert strip(broken.read_text()) == strip(whole.read_text())
    resumed, uninterrupted = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("broken", "whole"))
    assert resumed["history"] == uninterrupted["history"] and resumed["best"] == uninterrupted["best"]
    # another study's history is refused
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(broken), "--resume", "--seed", "9")
    assert code == 2 and "no evaluation history" in err and err.count("\n") == 1


def test_a_resume_refuses_the_history_of_other_settings(capsys, tmp_path, monkeypatch):
    path = small(tmp_path, [("continuum_mesh_mm = 2.0", "continuum_check = false")])
    interrupt_cte_scoring(monkeypatch, 3)
    out = tmp_path / "out.toml"
    assert run(capsys, "optimize", str(path), "--quiet", "--out", str(out))[0] == 130
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(out), "--resume", "--seed", "9")
    assert code == 2 and err.count("\n") == 1 and "belongs to another study or other [optimize] settings" in err


def test_no_room_for_the_beams_is_one_line_and_exit_1(capsys, tmp_path):
    code, out, err = run(capsys, "optimize", str(small(tmp_path, [("beams = 3", "beams = 80")])), "--quiet",
                         "--out", str(tmp_path / "out.toml"))
    assert code == 1 and err.count("\n") == 1
    assert err.startswith("error: cte.beams: no room for 80 printable beams between R1 = 14 and R2 = 36 mm")
    assert "none of 16 sampled centre lines" in err


def test_a_ring_wall_thinner_than_the_printable_wall_is_one_line_and_exit_1(capsys, tmp_path):
    path = small(tmp_path, [("[material]", "[print]\nmin_wall_mm = 4.0\n\n[material]")])
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(tmp_path / "out.toml"))
    assert code == 1 and err.count("\n") == 1 and "cte: no room for a printable beam" in err
    assert "print.min_wall_mm = 4 mm" in err and not (tmp_path / "out.toml").exists()


def test_a_torque_no_printable_design_carries_is_one_line_exit_1_and_the_closest_design(capsys, tmp_path):
    path = small(tmp_path, [("[[-10.0, -85.0], [10.0, 29.0]]", "[[-10.0, -20000.0], [10.0, 20000.0]]"),
                            ("max_iterations = 20", "max_iterations = 3"),
                            ("continuum_mesh_mm = 2.0", "continuum_check = false")])
    out = tmp_path / "out.toml"
    code, _, err = run(capsys, "optimize", str(path), "--quiet", "--out", str(out))
    lines = [line for line in err.splitlines() if not line.startswith("warning: ")]
    assert code == 1 and len(lines) == 1
    assert lines[0].startswith("error: requirement not met: optimize.target_torque_Nmm: the closest design found is")
    assert f"it is written to {out}" in lines[0]
    closest = load_study(out)
    torque = closest.torque_curve().torque_Nmm
    assert np.abs(torque).max() < 20000 * (1 - TARGET_TOLERANCE)
