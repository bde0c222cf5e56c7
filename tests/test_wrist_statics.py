"""Statics and stiffness of the wrist: Appendix A against virtual work, K_u against the Hessian of
the elastic energy, preload modulation, saturation and the Sect. 8.5 payload."""

import math

import numpy as np
import pytest

from ctedesign.errors import DesignError
from ctedesign.wrist.control import motor_references
from ctedesign.wrist.kinematics import first_joint_angles, inverse_kinematics
from ctedesign.wrist.statics import rigid_statics, stiffness_report, twist_jacobian

from .test_wrist_kinematics import random_postures

DEG = math.radians(1.0)


def test_appendix_a_torques_satisfy_virtual_work(wrist_study, rng):
    geometry = wrist_study.geometry
    h = 1e-5
    for posture in random_postures(rng, 8, max_tilt=math.radians(70)):
        statics = rigid_statics(geometry, inverse_kinematics(geometry, posture))
        wrench = rng.normal(size=6) * np.array([5, 5, 5, 300, 300, 300])
        torques = statics.actuated_torques(wrench, internal=rng.normal() * 500)
        twist = twist_jacobian(geometry, posture)
        for i in range(2):
            step = np.eye(2)[i] * h
            dq = (first_joint_angles(geometry, posture + step) - first_joint_angles(geometry, posture - step)) / (2 * h)
            work = torques @ dq + wrench @ twist[:, i]
            scale = np.abs(torques) @ np.abs(dq) + np.abs(wrench) @ np.abs(twist[:, i])
            assert abs(work) <= 1e-8 * scale
            assert abs(statics.internal_torque_basis @ dq) <= 1e-8


def test_internal_torques_are_equal_in_the_neutral_posture(wrist_study):
    statics = rigid_statics(wrist_study.geometry, inverse_kinematics(wrist_study.geometry, (0.0, 0.0)))
    assert statics.internal_torque_basis == pytest.approx(np.ones(3) / math.sqrt(3), abs=1e-9)


def test_stiffness_is_hessian_of_elastic_energy(wrist_study):
    wrist = wrist_study.wrist
    h = 2e-4
    for posture, preload in (((0.0, 0.0), 0.3), ((15 * DEG, -10 * DEG), 0.2), ((-5 * DEG, 25 * DEG), 0.45)):
        motors = motor_references(wrist.geometry, posture, preload)
        u = wrist.equilibrium(motors, None, start=posture)
        energy = lambda v: wrist.elastic_energy_Nmm(np.asarray(v), motors)
        hessian = np.zeros((2, 2))
        for i in range(2):
            for j in range(2):
                ei, ej = np.eye(2)[i] * h, np.eye(2)[j] * h
                hessian[i, j] = (energy(u + ei + ej) - energy(u + ei - ej) - energy(u - ei + ej)
                                 + energy(u - ei - ej)) / (4 * h * h)
        stiffness = wrist.stiffness(u, motors)
        assert np.max(np.abs(stiffness - hessian)) <= 1e-4 * np.max(np.abs(stiffness))


def test_loaded_equilibrium_matches_appendix_a(wrist_study):
    wrist, payload = wrist_study.wrist, wrist_study.payload
    posture = np.array([20 * DEG, 10 * DEG])
    motors = motor_references(wrist.geometry, posture, 0.3)
    loaded = wrist.equilibrium(motors, payload, start=posture)
    torques = np.array([wrist.transmission.torque_Nmm(d) for d in wrist.deflections(loaded, motors)])
    statics = rigid_statics(wrist.geometry, inverse_kinematics(wrist.geometry, loaded))
    lam = statics.internal_torque_basis @ torques
    expected = statics.actuated_torques(payload.wrench(wrist.geometry, loaded), internal=lam)
    assert torques == pytest.approx(expected, abs=1e-6 * np.max(np.abs(torques)))


def test_preload_modulates_stiffness_and_saturates_at_0_6_rad(wrist_study):
    reports = [stiffness_report(wrist_study.wrist, (0.0, 0.0), p) for p in np.linspace(0.0, 0.6, 7)]
    eigenvalues = np.array([r["stiffness_eigenvalues_Nmm_per_rad"] for r in reports])
    assert np.all(np.diff(eigenvalues, axis=0) > 0)
    assert max(map(abs, reports[-1]["motor_torques_Nmm"])) == pytest.approx(1351.0, rel=0.05)
    for r in reports:
        assert r["unloaded_posture_rad"] == pytest.approx([0.0, 0.0], abs=1e-9)
    with pytest.raises(DesignError, match="past saturation"):
        stiffness_report(wrist_study.wrist, (0.0, 0.0), 0.62)


def test_opposite_preload_sign_would_soften(wrist_study):
    """Why eq 22 keeps its printed '+ Delta_ref': deflecting the springs the other way softens K_u."""
    wrist = wrist_study.wrist
    stiffening = wrist.stiffness((0.0, 0.0), motor_references(wrist.geometry, (0.0, 0.0), 0.2))
    softening = wrist.stiffness((0.0, 0.0), motor_references(wrist.geometry, (0.0, 0.0), -0.2))
    relaxed = wrist.stiffness((0.0, 0.0), motor_references(wrist.geometry, (0.0, 0.0), 0.0))
    assert np.linalg.eigvalsh(softening)[0] < np.linalg.eigvalsh(relaxed)[0] < np.linalg.eigvalsh(stiffening)[0]


def test_payload_deflection_shrinks_with_preload(wrist_study):
    posture = (20 * DEG, 0.0)
    deflections = [stiffness_report(wrist_study.wrist, posture, p, wrist_study.payload)["load_deflection_rad"]
                   for p in (0.0, 0.15, 0.3, 0.45)]
    assert deflections[0] > 0.01
    assert np.all(np.diff(deflections) < 0)
