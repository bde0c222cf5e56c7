"""Viscoelastic CTE dynamics: oracles for the hysteresis loop and the identified b1 of eq 10."""

import dataclasses
import math

import numpy as np
import pytest

from ctedesign.errors import DesignError, SolverError
from ctedesign.materials import builtin_material
from ctedesign.mechanics import AnalysisSettings, torque_curve
from ctedesign.mechanics.cte_dynamics import HysteresisSettings, identify_damping, simulate_hysteresis

#: a coarse mesh and time grid: the oracles below hold on it with margin (the CLI uses 40 / 200)
COARSE = HysteresisSettings(elements=20, steps_per_cycle=100)


@pytest.fixture(scope="module")
def tpu_loop(tpu_study):
    return simulate_hysteresis(tpu_study.cte, tpu_study.material, COARSE, direction=-1)


@pytest.fixture(scope="module")
def tpu_identified(tpu_loop):
    return identify_damping(tpu_loop)


def test_undamped_loop_is_the_static_curve_and_dissipates_nothing(tpu_study, tpu_loop):
    """With no material damping the 1 Hz drive is quasi-static: the dynamic hub torque follows the
    static curve (this also pins the sign of the dynamic constraint forces) and the loop has no area
    beyond the integrator's numerical dissipation."""
    elastic = dataclasses.replace(tpu_study.material, retardation_time_s=0.0)
    loop = simulate_hysteresis(tpu_study.cte, elastic, COARSE, direction=-1)
    static = torque_curve(tpu_study.cte, elastic, AnalysisSettings(elements=COARSE.elements, step_rad=math.radians(0.5),
                                                                     root_model="rigid"))
    cycle = loop.loop
    expected = np.interp(loop.angle_rad[cycle], static.angle_rad, static.torque_Nmm)
    scale = np.abs(static.torque_Nmm).max()
    assert np.abs(loop.torque_Nmm[cycle] - expected).max() < 0.01 * scale
    assert abs(loop.dissipated_energy_Nmm) < 0.01 * tpu_loop.dissipated_energy_Nmm


def test_b1_is_retardation_time_times_stiffness(tpu_loop, tpu_identified):
    """Kelvin-Voigt with one retardation time: the damping forces are tau_d times the (material)
    stiffness forces, so for a sine loop b1 = tau_d * a1 to first order in the amplitude."""
    a1 = tpu_identified.elastic_coefficients[0]
    assert tpu_identified.b1_Nmms_per_rad == pytest.approx(tpu_loop.retardation_time_s * a1, rel=0.03)
    # the loss factor of a Kelvin-Voigt solid is omega * tau_d
    assert tpu_identified.loss_factor == pytest.approx(2 * math.pi * 1.0 * 0.04, rel=0.05)


def test_identified_b1_reproduces_dissipated_energy(tpu_study, tpu_identified):
    """Within the loop (the least-squares and the energy-equivalent b1 coincide for a sine cycle),
    and predictively: the b1 of the 15 deg, 1 Hz loop predicts the energy of a 7.5 deg, 2 Hz loop."""
    assert tpu_identified.energy_error < 0.05
    assert tpu_identified.b1_energy_Nmms_per_rad == pytest.approx(tpu_identified.b1_Nmms_per_rad, rel=0.05)
    other = simulate_hysteresis(tpu_study.cte, tpu_study.material, dataclasses.replace(
        COARSE, amplitude_rad=math.radians(7.5), frequency_Hz=2.0), direction=-1)
    omega, amplitude = 2 * math.pi * 2.0, math.radians(7.5)
    predicted = tpu_identified.b1_Nmms_per_rad * math.pi * omega * amplitude**2
    assert predicted == pytest.approx(other.dissipated_energy_Nmm, rel=0.05)


def test_abs_damps_far_less_than_tpu(abs_study, tpu_identified):
    loop = simulate_hysteresis(abs_study.cte, abs_study.material, COARSE, direction=-1)
    identified = identify_damping(loop)
    assert identified.energy_error < 0.05
    # tau_d is 16 times smaller and the ABS spring about 3 times softer
    assert identified.b1_Nmms_per_rad < tpu_identified.b1_Nmms_per_rad / 20
    assert identified.b1_Nmms_per_rad > 0


def test_material_retardation_time_ratio_is_the_papers():
    tpu, abs_ = builtin_material("TPU"), builtin_material("ABS")
    assert tpu.retardation_time_s / abs_.retardation_time_s == pytest.approx(16.0)
    assert tpu.damping_Ns_per_mm / abs_.damping_Ns_per_mm == pytest.approx(16.0)


def test_bad_settings_and_a_loop_without_dissipation_are_errors(tpu_loop):
    with pytest.raises(DesignError, match="amplitude_rad"):
        HysteresisSettings(amplitude_rad=0.0)
    with pytest.raises(DesignError, match="steps_per_cycle"):
        HysteresisSettings(steps_per_cycle=10)
    reversed_loop = dataclasses.replace(tpu_loop, torque_Nmm=-tpu_loop.torque_Nmm)  # generates energy
    with pytest.raises(SolverError, match="dissipates no energy"):
        identify_damping(reversed_loop)


def _hysteresis_of(study, material=None):
    """The study's hysteresis loop on COARSE, its ends held by the study's root model."""
    from ctedesign.mechanics.root_zone import CONTINUUM_ROOT_MODELS

    analysis = study.analysis
    zones = study.root_zones() if analysis.root_model in CONTINUUM_ROOT_MODELS else None
    return simulate_hysteresis(study.cte, material or study.material, COARSE, direction=-1,
                               root_model=analysis.root_model, root_zones=zones,
                               root_fillet_mm=study.root_fillet_mm, stress_model=analysis.stress_model,
                               section_model=analysis.effective_section_model)


@pytest.mark.parametrize("root_model", ["elastic", "continuum"])
def test_hysteresis_spring_is_the_static_curves_spring(tpu_study, root_model):
    """With elastic root springs or continuum root zones, the a1 identified on the loop equals the
    static fit's a1 within 0.5 % (the rigid clamps the loop used before were 1.2 % and 3 % stiffer),
    and without damping the loop lies on the static curve."""
    from ctedesign.mechanics.fitting import fit_curve

    study = tpu_study.replace_analysis(root_model=root_model, elements=COARSE.elements)
    curve = study.torque_curve()
    a1_static = fit_curve(curve).a1_Nmm_per_rad
    identified = identify_damping(_hysteresis_of(study))
    assert identified.elastic_coefficients[0] == pytest.approx(a1_static, rel=0.005)
    rigid = identify_damping(_hysteresis_of(study.replace_analysis(root_model="rigid")))
    assert abs(rigid.elastic_coefficients[0] / a1_static - 1) > 0.01
    elastic = dataclasses.replace(study.material, retardation_time_s=0.0)
    loop = _hysteresis_of(study, elastic)
    cycle = loop.loop
    expected = np.interp(loop.angle_rad[cycle], curve.angle_rad, curve.torque_Nmm)
    assert np.abs(loop.torque_Nmm[cycle] - expected).max() < 0.005 * np.abs(curve.torque_Nmm).max()
