"""Elastic transmission of one leg: energy consistency, exact derivatives, the shipped design's
saturation point and fit, the Exudyn cross-check and the bad-design errors."""

import dataclasses
import math

import numpy as np
import pytest

from ctedesign.errors import DesignError
from ctedesign.wrist.statics import saturation_preload
from ctedesign.wrist.transmission_exudyn import TransmissionModel

# deflections inside the range, away from delta = 0 and from the slack point (0.688 rad), where
# the one-sided derivatives differ
DELTAS = (-0.55, -0.31, -0.12, 0.07, 0.23, 0.44, 0.6)
H = 1e-5


def test_torque_is_minus_energy_derivative(wrist_study):
    design = wrist_study.transmission
    for delta in DELTAS:
        derivative = (design.energy_Nmm(delta + H) - design.energy_Nmm(delta - H)) / (2 * H)
        assert design.torque_Nmm(delta) == pytest.approx(-derivative, rel=1e-6, abs=1e-6)


def test_stiffness_is_minus_torque_derivative(wrist_study):
    design = wrist_study.transmission
    for delta in DELTAS:
        derivative = (design.torque_Nmm(delta + H) - design.torque_Nmm(delta - H)) / (2 * H)
        assert design.stiffness_Nmm_per_rad(delta) == pytest.approx(-derivative, rel=1e-6)


def test_lever_derivative_matches_congruence(wrist_study):
    design = wrist_study.transmission
    for gamma in np.linspace(0.05, design.lever_travel_rad - 0.05, 5):
        first, second = design._deflection_derivatives(gamma)
        plus, minus = design.deflection_of_lever(gamma + H), design.deflection_of_lever(gamma - H)
        assert first == pytest.approx((plus - minus) / (2 * H), rel=1e-7)
        slope_plus, slope_minus = design._deflection_derivatives(gamma + H)[0], design._deflection_derivatives(gamma - H)[0]
        assert second == pytest.approx((slope_plus - slope_minus) / (2 * H), rel=1e-6)


def test_branches_are_antagonistic_and_odd(wrist_study):
    design = wrist_study.transmission
    for delta in DELTAS:
        assert design.torque_Nmm(-delta) == pytest.approx(-design.torque_Nmm(delta), rel=1e-12, abs=1e-9)
        state = design.joint_state(delta)
        # a tendon only pulls: the right branch turns the joint back, the left one forward
        assert state["right"]["torque_Nmm"] < 0 < state["left"]["torque_Nmm"]
        assert state["torque_Nmm"] * delta < 0
    assert design.torque_Nmm(0.0) == pytest.approx(0.0, abs=1e-9)


def test_shipped_design_saturates_at_0_6_rad_and_fits_the_frame(wrist_study):
    design = wrist_study.transmission
    assert abs(design.torque_Nmm(0.6)) == pytest.approx(1351.0, rel=0.05)
    assert saturation_preload(design) == pytest.approx(0.6, abs=0.01)
    pack = design.packaging()
    assert pack["fits"] and pack["width_mm"] <= 70.0 * math.sin(math.pi / 3)
    assert design.oblique_arm_mm == 18.0 and math.degrees(design.arm_angle_rad) == pytest.approx(70.56)
    stiffness = [design.stiffness_Nmm_per_rad(d) for d in np.linspace(0, 0.6, 13)]
    assert np.all(np.diff(stiffness) > 0)  # stiffening with the deflection


def test_exudyn_model_agrees_with_closed_form(wrist_study):
    design = wrist_study.transmission
    deltas = np.linspace(-0.6, 0.6, 13)
    states = TransmissionModel(design).torque_curve(deltas)
    closed = np.array([design.torque_Nmm(d) for d in deltas])
    exudyn = np.array([s["torque_Nmm"] for s in states])
    assert np.max(np.abs(exudyn - closed)) <= 0.02 * np.max(np.abs(closed))
    big = np.abs(closed) > 100
    assert np.all(np.abs(exudyn[big] - closed[big]) <= 0.02 * np.abs(closed[big]))
    for state, delta in zip(states, deltas):
        right = design.joint_state(delta)["right"]["gamma_rad"]
        assert state["gamma_rad"][0] == pytest.approx(right, abs=1e-3)


def test_tendon_too_short_or_too_long_is_an_error(wrist_study):
    design = wrist_study.transmission
    with pytest.raises(DesignError, match="too short to close"):
        dataclasses.replace(design, tendon_length_mm=design.tendon_length_mm - 20).torque_Nmm(0.1)
    with pytest.raises(DesignError, match="tendon too long"):
        dataclasses.replace(design, tendon_length_mm=design.tendon_length_mm + 8).torque_Nmm(0.1)
    with pytest.raises(DesignError, match="past the lever's end stop"):
        design.torque_Nmm(0.9)


def test_invalid_fields_name_field_and_unit(wrist_study):
    design = wrist_study.transmission
    with pytest.raises(DesignError, match=r"spring_rate_N_per_mm must be positive \(N/mm\)"):
        dataclasses.replace(design, spring_rate_N_per_mm=-1.0)
    with pytest.raises(DesignError, match="cannot be compressed"):
        dataclasses.replace(design, spring_rest_length_mm=design.spring_free_length_mm - 1)
    with pytest.raises(DesignError, match="touches the motor pulley"):
        dataclasses.replace(design, lever_pivot_mm=(0.0, -17.0))
