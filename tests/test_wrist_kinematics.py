"""Parallel-manipulator kinematics: DH ground truth, IK/FK round trip, eq 13 against a numerical
loop closure, the double universal joint and the calibration corrections."""

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from ctedesign.errors import WorkspaceError
from ctedesign.wrist.control import PAPER_PS_GAIN_PER_RAD, PAPER_PS_OFFSET, Calibration
from ctedesign.wrist.kinematics import (
    WristGeometry,
    coupler_transform,
    forward_kinematics,
    inverse_kinematics,
    leg_forward,
    loop_closure_residual,
    pose_from_transform,
    ps_chain,
    ps_joint_angles,
    second_joint_of_leg_b,
    transform_from_pose,
)

GEOMETRY = WristGeometry()


def random_postures(rng, count, max_tilt=math.radians(85)):
    """Postures u uniformly over the tilt cap of the workspace."""
    out = []
    for _ in range(count):
        tilt, heading = max_tilt * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        axis = (math.cos(tilt), math.sin(tilt) * math.cos(heading), math.sin(tilt) * math.sin(heading))
        out.append(np.array([math.asin(-axis[2]), math.atan2(axis[1], axis[0])]))
    return out


def test_neutral_posture_of_table_1():
    joints = inverse_kinematics(GEOMETRY, (0.0, 0.0))
    assert GEOMETRY.center_distance_mm == pytest.approx(37.5, abs=0.01)
    for leg, eta in zip(joints, GEOMETRY.leg_angles_rad):
        assert leg == pytest.approx([math.radians(157.5), -math.pi / 2, math.pi / 2, -math.radians(157.5)], abs=1e-12)
        assert leg_forward(GEOMETRY, eta, leg) == pytest.approx(translation_x(GEOMETRY.center_distance_mm), abs=1e-12)


def translation_x(x):
    out = np.eye(4)
    out[0, 3] = x
    return out


def test_ik_then_fk_round_trip_and_legs_agree(rng):
    for posture in random_postures(rng, 200):
        joints = inverse_kinematics(GEOMETRY, posture)
        target = coupler_transform(GEOMETRY, posture)
        for leg, eta in zip(joints, GEOMETRY.leg_angles_rad):
            assert np.max(np.abs(leg_forward(GEOMETRY, eta, leg) - target)) < 1e-9
        result = forward_kinematics(GEOMETRY, joints[0, 0], joints[1, 0])
        assert np.max(np.abs(result["posture"] - posture)) < 1e-9
        assert np.max(np.abs(result["joints"] - joints)) < 1e-9


def test_corrected_eq13_matches_numerical_loop_closure(rng):
    for posture in random_postures(rng, 30):
        q1_a, q1_b = inverse_kinematics(GEOMETRY, posture)[:2, 0]
        numeric = least_squares(lambda v: loop_closure_residual(GEOMETRY, q1_a, q1_b, v[0], v[1]),
                                x0=[-math.pi / 2, -math.pi / 2], xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert np.max(np.abs(numeric.fun)) < 1e-9
        assert second_joint_of_leg_b(GEOMETRY, q1_a, q1_b) == pytest.approx(numeric.x[1], abs=1e-9)


def test_printed_eq10_q1_is_atan_of_sin_q1(rng):
    """The printed denominator is the common factor of sin q1 and cos q1 (the documented correction)."""
    d, alpha = GEOMETRY.link_offset_mm, GEOMETRY.link_twist_rad
    ca, sa = math.cos(alpha), math.sin(alpha)
    for posture in random_postures(rng, 10):
        x, y, z = coupler_transform(GEOMETRY, posture)[:3, 3]
        q1, q2 = inverse_kinematics(GEOMETRY, posture)[0, :2]
        printed = math.atan2(x * (1 - ca) + y * sa * math.sin(q2), d * (1 - ca) * (2 - (1 + ca) * math.cos(q2) ** 2))
        assert printed == pytest.approx(math.atan(math.sin(q1)), abs=1e-9)
        assert abs(printed - q1) > 1.0


def test_double_universal_joint_tracks_the_coupler(rng):
    for posture in random_postures(rng, 50):
        target = coupler_transform(GEOMETRY, posture)
        beta = ps_joint_angles(GEOMETRY, target)
        assert beta[2] == pytest.approx(beta[1], abs=1e-9) and beta[3] == pytest.approx(beta[0], abs=1e-9)
        assert np.max(np.abs(ps_chain(GEOMETRY, beta) - target)) < 1e-9
        assert np.max(np.abs(transform_from_pose(pose_from_transform(target)) - target)) < 1e-9


def test_calibration_defaults_change_nothing_and_paper_values_shrink_angles(rng):
    posture = random_postures(rng, 1)[0]
    target = coupler_transform(GEOMETRY, posture)
    assert np.max(np.abs(Calibration().corrected_transform(GEOMETRY, target, 0.4) - target)) < 1e-12
    paper = Calibration(ps_gain_per_rad=PAPER_PS_GAIN_PER_RAD, ps_offset=PAPER_PS_OFFSET)
    beta = ps_joint_angles(GEOMETRY, target)
    corrected = ps_joint_angles(GEOMETRY, paper.corrected_transform(GEOMETRY, target, 0.3))
    scale = np.array(PAPER_PS_GAIN_PER_RAD) * 0.3 + np.array(PAPER_PS_OFFSET)
    assert corrected[:2] == pytest.approx(scale[:2] * beta[:2], abs=1e-9)
    shifted = Calibration(posture_polynomial_y=(0.0, 0.1), posture_polynomial_z=(0.02,))
    assert shifted.compensated_posture((0.1, 0.2), 0.5) == pytest.approx([0.15, 0.22])


def test_unreachable_postures_raise():
    with pytest.raises(WorkspaceError, match="beyond the workspace limit"):
        inverse_kinematics(GEOMETRY, (math.radians(60), math.radians(150)))
    with pytest.raises(WorkspaceError, match="must stay below 90 deg"):
        inverse_kinematics(GEOMETRY, (math.radians(95), 0.0))
    with pytest.raises(WorkspaceError, match="do not close the loop"):
        forward_kinematics(GEOMETRY, math.radians(-135), math.radians(105))
    with pytest.raises(WorkspaceError, match="another assembly mode"):
        forward_kinematics(GEOMETRY, math.radians(157.5), math.radians(157.5 + 170))
