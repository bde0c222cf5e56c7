"""The reduced root zones (ctedesign.continuum.reduced_zones) against the zones' own FE: stiffness
and peak stress at held-out designs, the curve against today's zones, and smoothness in a design
variable."""

import math
import pickle

import numpy as np
import pytest
from scipy.stats import qmc

from ctedesign.continuum import root_zones as zones_module
from ctedesign.continuum.reduced_zones import build_reduced_root_zones
from ctedesign.errors import StudyError
from ctedesign.geometry.outline import cte_outline
from ctedesign.mechanics.cte_statics import torque_curve
from ctedesign.study.cte import load_study, study_from_dict
from ctedesign.sweep.points import _StudyEvaluator

from .conftest import STUDIES

#: a box about the printable spring's centre line: the radii of p2 and p3 (mm)
BOX = {"cte.control_points[2][0]": (17.3, 17.9), "cte.control_points[3][0]": (33.4, 34.0)}


def _designs(study, count: int, seed: int):
    paths = list(BOX)
    low, high = np.array([BOX[p] for p in paths]).T
    rows = qmc.scale(qmc.Sobol(len(paths), scramble=True, rng=seed).random(count), low, high)
    return [study.with_values(dict(zip(paths, row.tolist()))) for row in rows]


@pytest.fixture(scope="module")
def spring():
    """The printable spring's shape study with plane-stress zones (what the default suite affords)."""
    return load_study(STUDIES / "optimize_shape_tpu.toml").replace_analysis(root_model="continuum")


@pytest.fixture(scope="module")
def reduced(spring):
    """Plane-stress reduced zones fitted to the spring and 8 seeded designs of the box."""
    designs = [spring.cte] + [s.cte for s in _designs(spring, 8, seed=0)]
    return build_reduced_root_zones(designs, spring.export, spring.material.E_MPa, spring.material.nu, False)


def test_reduced_zones_match_their_fe_at_held_out_designs(spring, reduced):
    """At 3 designs of the box that are not samples, the reduced zones against the FE of the same
    zones (the same cut): each stiffness entry within 2 % of the matrix's largest, the peak von
    Mises stress of seeded cut motions within 20 % (the FE's own peak moves by up to 15 % from one
    mesh to the next on these zones: the fit smooths it)."""
    rng = np.random.default_rng(4)
    for study in _designs(spring, 4, seed=7)[1:]:
        design = study.cte
        options = zones_module.zone_outline_options(design, spring.export)
        outline = cte_outline(design, options)
        for zone in reduced.zones(design, spring.export, spring.material.E_MPa):
            fe = zones_module.root_zone_at(design, options, outline, zone.side, zone.arc_mm,
                                           spring.material.E_MPa, spring.material.nu, False)
            scale = np.abs(fe.stiffness).max()
            assert np.abs(zone.stiffness - fe.stiffness).max() < 0.02 * scale
            motions = rng.normal(size=(20, 3)) * [0.05, 0.05, 0.01]
            np.testing.assert_allclose(zone.peak_stress_MPa(motions), fe.peak_stress_MPa(motions), rtol=0.20)
    assert reduced.errors["hub stiffness rotation"] < 0.02 and reduced.errors["outer stiffness rotation"] < 0.02


def test_curve_with_reduced_zones_is_the_direct_zones_curve(spring, reduced):
    """The spring's curve with the reduced zones against today's zones (cut at each design's own
    clean section): torque within 2 % at every angle, peak stress within 8 %."""
    study = _designs(spring, 2, seed=11)[1]
    with zones_module.using_reduced_zones(reduced):
        fast = study.torque_curve()
        assert study.root_zones()[0].dofs == reduced.zones(study.cte, study.export, 1.0)[0].dofs
    direct = study.torque_curve()
    assert fast.all_converged and direct.all_converged
    nonzero = np.abs(direct.torque_Nmm) > 1.0
    np.testing.assert_allclose(fast.torque_Nmm[nonzero], direct.torque_Nmm[nonzero], rtol=0.02)
    assert fast.peak_stress_MPa() == pytest.approx(direct.peak_stress_MPa(), rel=0.08)


def test_curve_with_reduced_zones_is_smooth_in_a_design_variable(spring, reduced):
    """Torque at -15 and +15 deg and the peak stress over a fine scan of p2's radius (11 points,
    0.02 mm apart): the torques' second differences stay below 5 % of their first ones (a jump of
    1 % of the torque would be ten times the first differences), and the peak stress moves by less
    than 0.5 % a step, smoothly: no step changes by half the largest step (a jump is its own
    largest step; measured with the zones meshed as the direct zones are: 0.005-0.05 % a step,
    shrinking steadily; a re-meshed zone jumps by about 1 % of its stiffness and up to 15 % of its
    peak stress between such neighbours)."""
    torques, peaks = [], []
    with zones_module.using_reduced_zones(reduced):
        for r in 17.5 + 0.02 * np.arange(11):
            curve = spring.with_values({"cte.control_points[2][0]": float(r)}).torque_curve()
            torques.append(curve.torque_Nmm[[0, -1]])
            peaks.append(curve.peak_stress_MPa())
    torques = np.array(torques)
    first, second = np.diff(torques, axis=0), np.diff(torques, 2, axis=0)
    assert np.all(np.abs(first) > 0)
    assert np.all(np.abs(second).max(axis=0) < 0.05 * np.abs(first).min(axis=0))
    steps = np.diff(peaks)
    assert np.abs(steps).max() < 5e-3 * max(peaks)
    assert np.abs(np.diff(steps)).max() < 0.5 * np.abs(steps).max()  # no jump among the steps


def test_a_reused_model_with_continuum_roots_is_a_new_one(spring, reduced):
    """The next design's curve updates the last model with its zones: the same numbers as a model
    built for it."""
    from ctedesign.mechanics import cte_statics

    other = spring.with_values({"cte.control_points[2][0]": 17.8, "cte.thickness_mm": 3.3})
    with zones_module.using_reduced_zones(reduced):
        spring.torque_curve()
        reused = other.torque_curve()
        cte_statics._last_model.model = None
        new = other.torque_curve()
    np.testing.assert_array_equal(reused.torque_Nmm, new.torque_Nmm)
    np.testing.assert_array_equal(reused.max_stress_MPa, new.max_stress_MPa)


def test_reduced_zones_scale_with_E_and_stay_out_of_other_contexts(spring, reduced):
    """Zones are linear in E; a design with another ring is not the model's (direct FE)."""
    soft, stiff = (reduced.zones(spring.cte, spring.export, E) for E in (10.0, 30.0))
    np.testing.assert_allclose(stiff[0].stiffness, 3.0 * soft[0].stiffness, rtol=1e-12)
    np.testing.assert_allclose(stiff[1].peak_stress_MPa([0.1, 0.0, 0.01]),
                               3.0 * soft[1].peak_stress_MPa([0.1, 0.0, 0.01]), rtol=1e-12)
    other = spring.replace_cte(outer_ring_radius_mm=47.0).cte
    assert reduced.covers(spring.cte, spring.export, spring.material.nu, False)
    assert not reduced.covers(other, spring.export, spring.material.nu, False)
    assert not reduced.covers(spring.cte, spring.export, spring.material.nu, True)


def test_sweep_evaluator_ships_its_reduced_zones(spring, reduced):
    """A sweep worker gets the evaluator by pickle: the reduced model travels with it."""
    evaluator = _StudyEvaluator(load_study(STUDIES / "sweep_tpu.toml"), reduced)
    copy = pickle.loads(pickle.dumps(evaluator))
    zone, again = (e.zones.zones(spring.cte, spring.export, 20.0)[0] for e in (evaluator, copy))
    np.testing.assert_array_equal(zone.stiffness, again.stiffness)


@pytest.mark.parametrize("table", ["sweep", "optimize"])
def test_root_zones_setting_names_its_values(table):
    text = (STUDIES / ("sweep_tpu.toml" if table == "sweep" else "optimize_shape_tpu.toml")).read_text()
    import tomllib

    data = tomllib.loads(text)
    data[table]["root_zones"] = "fast"
    with pytest.raises(StudyError, match=rf"{table}\.root_zones must be one of 'direct', 'reduced', got 'fast'"):
        study_from_dict(data, "x")


@pytest.mark.slow
def test_reduced_3d_zones_match_their_fe(spring):
    """3D zones (root_model = "continuum_3d"): the reduced model of 8 samples against the FE at a
    held-out design, stiffness entries within 2 % of the largest and peak stress within 20 %."""
    designs = [spring.cte] + [s.cte for s in _designs(spring, 8, seed=0)]
    reduced = build_reduced_root_zones(designs, spring.export, spring.material.E_MPa, spring.material.nu, True)
    design = _designs(spring, 4, seed=7)[2].cte
    options = zones_module.zone_outline_options(design, spring.export)
    outline = cte_outline(design, options)
    rng = np.random.default_rng(5)
    for zone in reduced.zones(design, spring.export, spring.material.E_MPa):
        fe = zones_module.root_zone_at(design, options, outline, zone.side, zone.arc_mm,
                                       spring.material.E_MPa, spring.material.nu, True)
        assert np.abs(zone.stiffness - fe.stiffness).max() < 0.02 * np.abs(fe.stiffness).max()
        motions = rng.normal(size=(20, 3)) * [0.05, 0.05, 0.01]
        np.testing.assert_allclose(zone.peak_stress_MPa(motions), fe.peak_stress_MPa(motions), rtol=0.20)
    assert math.isfinite(reduced.errors["hub peak stress"])
