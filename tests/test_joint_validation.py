"""Antagonistic joint (seed 000 eqs 1-6) and the validate checks."""

import math

import numpy as np
import pytest

from ctedesign.mechanics.fitting import PolynomialFit
from ctedesign.elbow.joint import AntagonisticJoint, CTECharacteristic
from ctedesign.materials import builtin_material
from ctedesign.elbow.validation import Requirements, validate_joint

A1, A2 = 6000.0, 4000.0


def quadratic_cte(stress_per_rad=30.0, lo=-0.3, hi=0.3):
    fit = PolynomialFit((A1, A2), (lo, hi), 100.0, 0.0, 0.0, False, -1)
    return CTECharacteristic(torque=fit.torque_Nmm, stiffness=fit.stiffness_Nmm_per_rad,
                             stress=lambda e: stress_per_rad * np.abs(e), range_rad=(lo, hi), source="test")


def test_quadratic_joint_matches_eqs_5_and_6(rng):
    joint = AntagonisticJoint(quadratic_cte())
    for q, ta, tb in rng.uniform(-0.1, 0.1, size=(20, 3)):
        torque = (A2 * (ta + tb) + A1) * (tb - ta + 2 * q)  # eq 5
        stiffness = 2 * (A2 * (ta + tb) + A1)  # eq 6
        assert joint.joint_torque_Nmm(q, ta, tb) == pytest.approx(torque, rel=1e-12)
        assert joint.joint_stiffness_Nmm_per_rad(q, ta, tb) == pytest.approx(stiffness, rel=1e-12)
        h = 1e-6
        numeric = (joint.joint_torque_Nmm(q + h, ta, tb) - joint.joint_torque_Nmm(q - h, ta, tb)) / (2 * h)
        assert numeric == pytest.approx(stiffness, rel=1e-6)


def test_loaded_state_balances_the_external_torque():
    joint = AntagonisticJoint(quadratic_cte())
    state = joint.loaded(0.1, 300.0)
    assert state.torque_beta_Nmm - state.torque_alpha_Nmm == pytest.approx(300.0, abs=1e-8)
    assert state.deflection_alpha_rad + state.deflection_beta_rad == pytest.approx(0.2)
    assert joint.loaded(0.29, 5000.0) is None  # needs a deflection beyond the range


@pytest.mark.parametrize("torque_Nmm", [0.0, 300.0, -300.0, 1000.0])
def test_loaded_many_is_loaded_bit_for_bit(tpu_study, torque_Nmm):
    """The batched equilibria (a vectorised brentq) against scipy's brentq one preload at a time:
    the same states to the last bit, inside, at the edge of and beyond the characteristic's range."""
    from ctedesign.mechanics import torque_curve

    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    for cte in (quadratic_cte(), CTECharacteristic.from_curve(curve)):
        joint = AntagonisticJoint(cte)
        lo, hi = cte.range_rad
        preloads = np.concatenate((np.linspace(lo - 0.02, hi + 0.02, 57), [lo, hi, 0.0]))
        many = joint.loaded_many(preloads, torque_Nmm)
        single = [joint.loaded(float(p), torque_Nmm) for p in preloads]
        assert many == single
        assert sum(s is None for s in single) >= 4 and sum(s is not None for s in single) >= 10


def test_brentq_each_is_scipys_brentq(rng):
    from scipy.optimize import brentq

    from ctedesign.elbow.joint import _brentq_each

    c = rng.normal(size=(200, 3))

    def f(x, rows):
        return np.sin(3 * x) * c[rows, 0] + x**3 + c[rows, 1] * x + 0.5 * c[rows, 2]

    roots, converged = _brentq_each(f, -np.ones(200), np.ones(200), xtol=1e-12)
    for i in range(200):
        try:
            root = brentq(lambda x: float(f(np.array([x]), np.array([i]))[0]), -1.0, 1.0, xtol=1e-12)
        except ValueError:  # no sign change
            assert not converged[i]
            continue
        assert converged[i] and roots[i] == root


def test_preload_for_stiffness_inverts_k_of_sigma():
    joint = AntagonisticJoint(quadratic_cte())
    sigma = joint.preload_for_stiffness(2 * (A1 + 2 * A2 * 0.12))
    assert sigma == pytest.approx(0.12, abs=1e-9)
    assert joint.preload_for_stiffness(1.0) is None


def test_validation_passes_and_fails_with_the_right_margins():
    cte = quadratic_cte()
    material = builtin_material("TPU")  # limit 8 MPa; test stress is 30 MPa/rad * |e|
    k_needed = (2 * (A1 - 2 * A2 * 0.1), 2 * (A1 + 2 * A2 * 0.1))
    ok = validate_joint(cte, material, Requirements(stiffness_range_Nmm_per_rad=k_needed))
    assert ok.passed
    high = ok.checks[1]
    # reachable range over the whole allowed preload range -0.3..0.3 (stress 9 MPa at 0.3 > 8: limited)
    assert high.achieved == pytest.approx(2 * (A1 + 2 * A2 * 8 / 30), rel=1e-3)
    stress = next(c for c in ok.checks if c.name.startswith("peak CTE stress"))
    assert stress.achieved == pytest.approx(3.0, rel=1e-6) and stress.margin == pytest.approx(5.0, rel=1e-6)
    too_stiff = validate_joint(cte, material, Requirements(stiffness_range_Nmm_per_rad=(k_needed[0], 20000.0)))
    assert not too_stiff.passed and not too_stiff.checks[1].passed
    assert too_stiff.checks[1].margin == pytest.approx(high.achieved - 20000.0, rel=1e-6)
    safety = validate_joint(cte, material, Requirements(stiffness_range_Nmm_per_rad=k_needed, stress_safety_factor=4.0))
    assert not safety.passed  # 3 MPa needed > 8 / 4
    motor = validate_joint(cte, material, Requirements(stiffness_range_Nmm_per_rad=k_needed, external_torque_Nmm=200.0,
                                                       motor_torque_limit_Nmm=500.0))
    motor_row = next(c for c in motor.checks if c.name == "motor torque")
    assert not motor_row.passed and motor_row.achieved > 500.0


def test_motor_travel_row_uses_range_of_motion():
    cte = quadratic_cte()
    result = validate_joint(cte, builtin_material("TPU"), Requirements(
        range_of_motion_rad=(-math.radians(100), math.radians(100)), motor_travel_rad=math.radians(110)))
    row = next(c for c in result.checks if c.name.startswith("motor travel"))
    assert row.passed and row.achieved == pytest.approx(100.0)  # zero preload, no load: no deflection


def test_validation_on_the_simulated_tpu_curve(tpu_study):
    from ctedesign.mechanics import torque_curve

    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    result = validate_joint(CTECharacteristic.from_curve(curve), tpu_study.material, tpu_study.requirements)
    assert result.passed
    k0 = 2 * curve.stiffness_Nmm_per_rad[curve.at(0.0)]
    assert result.reachable_stiffness_Nmm_per_rad[0] < k0 < result.reachable_stiffness_Nmm_per_rad[1]


def test_loaded_table_verdicts_are_those_of_its_states():
    """What validate_joint reads from the arrays (the larger stress, the larger motor torque) is
    what each LoadedState holds, NaN and ties included (Python's max keeps the first unless the
    second is larger)."""
    from ctedesign.elbow.joint import LoadedTable

    joint = AntagonisticJoint(quadratic_cte())
    table = joint.loaded_table(np.linspace(-0.32, 0.32, 41), 300.0)
    states = table.states()
    for i, state in enumerate(states):
        if state is not None:
            assert table.max_stress_MPa[i] == state.max_stress_MPa
            assert table.max_motor_torque_Nmm[i] == max(abs(state.torque_alpha_Nmm), abs(state.torque_beta_Nmm))
    nan = math.nan
    alpha, beta = np.array([nan, 1.0, 2.0, -0.0, 3.0]), np.array([1.0, nan, 2.0, 0.0, -4.0])
    ones = np.ones(5)
    odd = LoadedTable(joint, 0.0, ones, ones, ones, ones, alpha, beta, ones, ones, alpha, beta,
                      np.zeros(5, dtype=bool), np.ones(5, dtype=bool))
    python = [max(a, b) for a, b in zip(alpha.tolist(), beta.tolist())]
    assert [repr(v) for v in odd.max_stress_MPa.tolist()] == [repr(v) for v in python]
    motor = [max(abs(a), abs(b)) for a, b in zip(alpha.tolist(), beta.tolist())]
    assert [repr(v) for v in odd.max_motor_torque_Nmm.tolist()] == [repr(v) for v in motor]
    assert [s.max_stress_MPa for s in odd.states()][2:] == python[2:]


@pytest.mark.parametrize("motor_limit", [None, "bites"])
@pytest.mark.parametrize("load", [0.0, 300.0])
def test_validate_joint_grid_verdicts_match_the_states(tpu_study, motor_limit, load):
    """The reachable stiffness validate_joint reports equals the one read off each state (the
    stress or the motor torque limiting it)."""
    from ctedesign.elbow.joint import PRELOAD_GRID_POINTS
    from ctedesign.mechanics import torque_curve

    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    cte = CTECharacteristic.from_curve(curve)
    joint = AntagonisticJoint(cte)
    grid = np.linspace(*cte.range_rad, PRELOAD_GRID_POINTS)
    factor = tpu_study.material.stress_limit_MPa / float(np.median(cte.stress(grid)))  # half the grid too stressed
    if motor_limit == "bites":  # the motors, not the stress, too weak for the upper third
        motor_limit, factor = float(np.quantile(np.abs(cte.torque(grid)), 0.66)), 1.0
    requirements = Requirements(stiffness_range_Nmm_per_rad=(8000.0, 14000.0), external_torque_Nmm=load,
                                motor_torque_limit_Nmm=motor_limit, stress_safety_factor=factor)
    result = validate_joint(cte, tpu_study.material, requirements)
    allowed_stress = tpu_study.material.stress_limit_MPa / requirements.stress_safety_factor
    ok = []
    for preload in grid:
        states = [joint.loaded(float(preload), sign * load) for sign in ((1, -1) if load else (1,))]
        ok.append(all(s is not None and s.max_stress_MPa <= allowed_stress and (
            motor_limit is None or max(abs(s.torque_alpha_Nmm), abs(s.torque_beta_Nmm)) <= motor_limit)
            for s in states))
    stiffness = joint.unloaded_stiffness_Nmm_per_rad(grid)[np.array(ok)]
    assert 0 < len(stiffness) < len(grid)
    assert result.reachable_stiffness_Nmm_per_rad == (float(stiffness.min()), float(stiffness.max()))
