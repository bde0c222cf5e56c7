"""The VS-Wrist over its whole workspace (issue 14): angles as angles (IK branch by continuity, no
motor-reference jumps), IK/FK round trips over the whole tilt cap, equilibria by continuation, the
mechanism limits named, and the workspace map agreeing with `wrist stiffness` and the energy Hessian.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import dataclasses
import json
import math

import numpy as np
import pytest
from ctedesign.wrist.experiments import WristControlSettings, circle_reference, simulate_circle
from ctedesign.errors import DesignError, StudyError, WorkspaceError
from ctedesign.wrist.control import motor_references
from ctedesign.wrist.kinematics import (
    MECHANISM_LIMITS,
    PostureLimitError,
    WristGeometry,
    angle_near,
    coupler_transform,
    first_joint_angles,
    forward_kinematics,
    inverse_kinematics,
    leg_forward,
    leg_inverse,
    posture_tilt,
    tilted_posture,
)
from ctedesign.wrist.statics import first_joint_gradient, stiffness_report
from ctedesign.wrist.workspace import grid_axis, posture_state, workspace_map

from .conftest import STUDIES
from .test_cli import run

WRIST = str(STUDIES / "wrist.toml")

GEOMETRY = WristGeometry()
DEG = math.pi / 180
Q1_NEUTRAL = GEOMETRY.neutral_first_joint_rad


def workspace_grid(step_deg):
    """Grid postures over the advertised workspace (tilt <= 90 deg): |alpha_y| < 90 (the
    parametrisation), |alpha_z| <= 90 deg, the tilt boundary included."""
    axis = np.arange(-90.0, 90.0 + 1e-9, step_deg)
    return [np.radians([ay, az]) for ay in axis if abs(ay) < 90 - 1e-9 for az in axis]


def cap_postures(rng, count, max_tilt):
    """Seeded postures uniform in area over the tilt cap up to ``max_tilt`` (rad)."""
    cosines = rng.uniform(math.cos(max_tilt), 1.0, count)
    return [tilted_posture(math.acos(c), rng.uniform(-math.pi, math.pi)) for c in cosines]


def assert_round_trip(posture):
    joints = inverse_kinematics(GEOMETRY, posture)
    target = coupler_transform(GEOMETRY, posture)
    for leg, eta in zip(joints, GEOMETRY.leg_angles_rad):
        assert np.max(np.abs(leg_forward(GEOMETRY, eta, leg) - target)) < 1e-9
    result = forward_kinematics(GEOMETRY, joints[0, 0], joints[1, 0])
    assert np.max(np.abs(result["posture"] - posture)) < 1e-9
    assert np.max(np.abs(result["joints"] - joints)) < 1e-9  # FK returns the same (unwrapped) branch
    # the neutral branch: |q1 - q1_neutral| <= tilt / 2, so it is continuous over the whole cap
    assert np.all(np.abs(joints[:, 0] - Q1_NEUTRAL) <= posture_tilt(posture) / 2 + 1e-9)


# ------------------------------------------------------------------------------ kinematics
@pytest.mark.parametrize("step_deg", [10.0, pytest.param(2.5, marks=pytest.mark.slow)])
def test_ik_then_fk_on_a_grid_over_the_whole_workspace(step_deg):
    postures = workspace_grid(step_deg)
    assert max(posture_tilt(u) for u in postures) == pytest.approx(math.pi / 2)
    for posture in postures:
        assert_round_trip(posture)


def test_ik_then_fk_on_seeded_random_postures_of_the_whole_cap(rng):
    for posture in cap_postures(rng, 300, GEOMETRY.tilt_limit_rad):
        assert_round_trip(posture)


def test_leg_a_turns_by_half_alpha_z_in_the_xy_plane():
    """Oracle: with alpha_y = 0 the coupler centre lies on the bisector at azimuth alpha_z / 2 in the
    base x-y plane, and leg A's first joint turns about z_b: q_A1 - q1_neutral = alpha_z / 2 (past
    alpha_z = 45 deg that is past q1 = 180 deg, where a wrapped atan2 jumped by -360 deg)."""
    for alpha_z in np.radians(np.arange(-90.0, 90.1, 7.5)):
        q1 = first_joint_angles(GEOMETRY, (0.0, alpha_z))
        assert q1[0] - Q1_NEUTRAL == pytest.approx(alpha_z / 2, abs=1e-12)


def test_the_issue_case_ik_0_50deg_is_25deg_not_minus_335deg(capsys):
    motors = motor_references(GEOMETRY, (0.0, 50 * DEG), 0.0)
    assert motors[0] == pytest.approx(25 * DEG, abs=1e-12)
    code, out, err = run(capsys, "wrist", "ik", WRIST, "--posture", "0", "50deg")
    assert code == 0, err
    assert "25.0000, -14.9055, -14.9055 deg" in out and "-335" not in out


def straight_paths():
    """Straight posture paths across the workspace, through alpha_z = 45 deg and up to the limit."""
    ends = [((0, 0), (0, 90)), ((0, 0), (0, -90)), ((-60, 20), (60, 70)), ((30, -89), (-30, 89)),
            ((0, 0), (80, 89)), ((-85, -60), (85, 60))]
    return [(np.radians(a), np.radians(b)) for a, b in ends]


@pytest.mark.parametrize("path", straight_paths())
def test_motor_references_along_straight_paths_have_no_jumps(path):
    start, end = path
    count = 361
    postures = [start + (end - start) * s for s in np.linspace(0.0, 1.0, count)]
    step = (end - start) / (count - 1)
    previous = None
    along = []
    for posture in postures:
        along.append(motor_references(GEOMETRY, posture, 0.3, previous=previous))
        previous = along[-1]
        # with or without the previous command the branch is the same
        assert motor_references(GEOMETRY, posture, 0.3) == pytest.approx(along[-1], abs=1e-12)
    along = np.array(along)
    for k in range(count - 1):
        first_order = np.abs(first_joint_gradient(GEOMETRY, postures[k]) @ step)
        assert np.all(np.abs(along[k + 1] - along[k]) <= 2 * first_order + float(step @ step))
    # all but the path to alpha_z = -90 deg take some leg's q1 past 180 deg, where atan2 wraps
    wrapped = np.remainder(along - 0.3 + Q1_NEUTRAL + math.pi, 2 * math.pi) - math.pi
    assert np.any(np.abs(np.diff(wrapped, axis=0)) > math.pi) == (end[1] != -90 * DEG)


def test_previous_command_keeps_the_motors_turn():
    """A controller whose motor A is one turn further keeps counting from there."""
    posture = np.radians([10.0, 50.0])
    plain = motor_references(GEOMETRY, posture, 0.2)
    turned = motor_references(GEOMETRY, posture, 0.2, previous=plain + np.array([2 * math.pi, 0.0, 0.0]))
    assert turned == pytest.approx(plain + np.array([2 * math.pi, 0.0, 0.0]), abs=1e-12)
    assert angle_near(3 * math.pi, 0.1) == pytest.approx(math.pi)


def test_limits_are_stated_and_named():
    for limit in MECHANISM_LIMITS.values():
        assert limit.bounds and any(word in limit.source for word in ("paper", "study", "geometry"))
    narrow = dataclasses.replace(GEOMETRY, tilt_limit_rad=60 * DEG)
    cases = [(GEOMETRY, (90 * DEG, 0.0), "parametrisation"), (narrow, tilted_posture(61 * DEG, 1.0), "tilt_limit")]
    for geometry, posture, key in cases:
        with pytest.raises(PostureLimitError, match=key.replace("_", ".")) as caught:
            inverse_kinematics(geometry, posture)
        assert caught.value.limit == key
    # a centre that stretches leg A (cos q2 = 1 in eq 10)
    reach = GEOMETRY.link_offset_mm * math.sin(GEOMETRY.link_twist_rad)
    with pytest.raises(PostureLimitError, match="leg singularity") as caught:
        leg_inverse(GEOMETRY, 0.0, (30.0, 0.0, -reach))
    assert caught.value.limit == "leg_singularity"


# -------------------------------------------------------------------------------- statics
def test_continuation_finds_the_equilibrium_a_direct_start_misses(wrist_study):
    wrist, payload = wrist_study.wrist, wrist_study.payload
    posture = np.radians([0.0, 80.0])
    motors = motor_references(wrist.geometry, posture, 0.5)
    with pytest.raises(DesignError, match="end stop"):
        wrist._newton(motors, payload, np.zeros(2))  # from the neutral posture the lever hits its stop
    continued = wrist.continuation(motors, payload, np.zeros(2))
    direct = wrist.equilibrium(motors, payload, start=posture)
    assert continued == pytest.approx(direct, abs=1e-8)
    assert wrist.equilibrium(motors, payload, start=np.zeros(2)) == pytest.approx(direct, abs=1e-8)
    elastic, external = wrist.generalized_forces(continued, motors, payload)
    assert np.max(np.abs(elastic - external)) < 1e-6


def test_unreachable_equilibria_name_the_limit(wrist_study):
    wrist = wrist_study.wrist
    posture = np.radians([11.46, 17.19])
    beyond_travel = motor_references(wrist.geometry, posture, 0.95)
    with pytest.raises(PostureLimitError, match="end stop") as caught:
        wrist.equilibrium(beyond_travel, None, start=posture)
    assert caught.value.limit == "lever_end_stop"
    pushed_out = motor_references(wrist.geometry, posture, 0.0) + np.array([0.9, -0.9, 0.0])
    with pytest.raises(PostureLimitError, match="tilt_limit") as caught:
        wrist.equilibrium(pushed_out, None, start=posture)
    assert caught.value.limit == "tilt_limit"
    state = posture_state(wrist, np.radians([0.0, 90.0]), 0.5)
    assert state["limit"] == "motor_torque"
    with pytest.raises(DesignError, match="past saturation"):
        stiffness_report(wrist, np.radians([0.0, 90.0]), 0.5)


def energy_hessian(wrist, posture, motors, h=2e-4):
    """Central differences of the spring energy (N*mm/rad); on the tilt boundary they step beyond it."""
    wide = dataclasses.replace(wrist, geometry=dataclasses.replace(wrist.geometry, tilt_limit_rad=2.0))
    energy = lambda v: wide.elastic_energy_Nmm(np.asarray(v), motors)
    out = np.zeros((2, 2))
    for i in range(2):
        for j in range(2):
            ei, ej = np.eye(2)[i] * h, np.eye(2)[j] * h
            out[i, j] = (energy(posture + ei + ej) - energy(posture + ei - ej) - energy(posture - ei + ej)
                         + energy(posture - ei - ej)) / (4 * h * h)
    return out


@pytest.mark.parametrize("step_deg", [45.0, pytest.param(10.0, marks=pytest.mark.slow)])
def test_workspace_reachable_postures_agree_with_wrist_stiffness(wrist_study, step_deg):
    wrist = wrist_study.wrist
    result = workspace_map(wrist_study, (0.0, 0.5), step_deg * DEG)
    axis = np.array(result["alpha_y_rad"])
    assert axis == pytest.approx(grid_axis(math.pi / 2, step_deg * DEG))
    reachable = 0
    for grid in result["maps"]:
        preload = grid["preload_rad"]
        for i, j in np.ndindex(axis.size, axis.size):
            posture = np.array([axis[i], axis[j]])
            limit = grid["limit"][i][j]
            if limit is None:
                reachable += 1
                report = stiffness_report(wrist, posture, preload, wrist_study.payload)
                unloaded, motors = np.array(report["unloaded_posture_rad"]), np.array(report["motor_angles_rad"])
                stiffness = np.array(report["stiffness_Nmm_per_rad"])
                # the map started from a neighbour: the same equilibrium to the solver's stall tolerance
                # (1e-8 of the joint torques, ~1e-7 rad), so K_u agrees to ~1e-6
                assert report["stiffness_eigenvalues_Nmm_per_rad"][0] == pytest.approx(
                    grid["stiffness_min_Nmm_per_rad"][i][j], rel=1e-5)
                assert np.max(np.abs(stiffness - energy_hessian(wrist, unloaded, motors))) \
                    <= 1e-4 * np.max(np.abs(stiffness))
                assert math.degrees(report["load_deflection_rad"]) < 90
            elif limit == "motor_torque":
                with pytest.raises(DesignError, match="past saturation"):
                    stiffness_report(wrist, posture, preload)
            else:
                assert limit in ("parametrisation", "tilt_limit")
                with pytest.raises(WorkspaceError):
                    stiffness_report(wrist, posture, preload)
    # the whole cap is reachable without preload; the stiff preload loses a few postures to the motors
    assert result["maps"][0]["counts"] == {"reachable": axis.size * (axis.size - 2), "parametrisation": 2 * axis.size}
    assert result["maps"][1]["counts"].get("motor_torque", 0) > 0
    assert reachable > axis.size**2


def test_the_issue_case_stiffness_at_45_5deg_finds_the_equilibrium(capsys):
    code, out, err = run(capsys, "wrist", "stiffness", WRIST, "--posture", "0", "45.5deg", "--preload", "0",
                         "--preload", "0.3rad")
    assert code == 0, err
    assert len(out.splitlines()) == 4


def test_workspace_cli_json_plot_and_errors(capsys, tmp_path):
    code, out, err = run(capsys, "wrist", "workspace", WRIST, "--step", "45deg", "--preload", "0.3rad",
                         "--json", "-", "--no-load")
    assert code == 0, err
    document = json.loads(out)
    grid = document["maps"][0]
    assert document["payload"] is False and grid["preload_rad"] == pytest.approx(0.3)
    assert grid["reachable"][2][2] and grid["limit"][0][2] == "parametrisation"
    assert grid["stiffness_min_Nmm_per_rad"][0][2] is None and grid["load_rotation_rad"][2][2] is None
    plot = tmp_path / "w.png"
    code, out, err = run(capsys, "wrist", "workspace", WRIST, "--step", "90deg", "--preload", "0", "--plot", str(plot))
    assert code == 0, err
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "3 of 9 postures reachable" in out and "    PPP\n    ...\n    PPP\n" in out
    for args, message in ((["--step", "0deg"], "step must be positive"),
                          (["--step", "0.01deg"], "use a larger step"),
                          (["--preload", "0.9rad"], "lever travel")):
        code, out, err = run(capsys, "wrist", "workspace", WRIST, *args)
        assert code == 2 and err.startswith("error: ") and message in err and len(err.splitlines()) == 1
        assert out == ""


# ------------------------------------------------------------------------------- control
def test_large_off_centre_circle_has_continuous_references_and_is_tracked(wrist_study):
    settings = dataclasses.replace(WristControlSettings().quick(), circle_radius_rad=40 * DEG,
                                   circle_center_rad=(0.0, 40 * DEG), encoder_resolution_rad=0.0,
                                   equalize_unloaded=False)
    preload = 0.3
    reference = circle_reference(wrist_study.wrist, preload, settings)
    times, postures, motors = reference.time_s, reference.posture_rad, reference.motor_rad[:, :3]
    assert postures[:, 1].max() > 75 * DEG  # well past alpha_z = 45 deg
    for k in range(len(postures) - 1):
        change = postures[k + 1] - postures[k]
        ramp = abs(settings.preload_reference(times[k + 1], preload) - settings.preload_reference(times[k], preload))
        first_order = np.abs(first_joint_gradient(wrist_study.geometry, postures[k]) @ change)
        assert np.all(np.abs(motors[k + 1] - motors[k]) <= 2 * first_order + ramp + float(change @ change))
    run = simulate_circle(wrist_study.wrist, None, reference, settings)
    assert run.metrics()["rms_deviation_deg"] < 12.0  # the motors' first-order lag on a 2 s, 40 deg circle
    # the motors never had to jump: their speed stayed under the limit
    largest_step = settings.speed_limit_rad_per_s / settings.sample_rate_Hz
    assert np.max(np.abs(np.diff(run.motor_rad[:, :3], axis=0))) <= largest_step + 1e-12


def test_a_circle_leaving_the_workspace_is_refused(wrist_study):
    settings = dataclasses.replace(WristControlSettings().quick(), circle_radius_rad=60 * DEG,
                                   circle_center_rad=(0.0, 40 * DEG))
    with pytest.raises(StudyError, match="leaves the workspace"):
        circle_reference(wrist_study.wrist, 0.0, settings)


def test_study_circle_centre_and_default_stiffness_sweep(capsys, tmp_path):
    text = (STUDIES / "wrist.toml").read_text()
    text = text.replace("circle_center_deg = [0.0, 0.0]", "circle_center_deg = [5.0, 30.0]")
    study = tmp_path / "off.toml"
    study.write_text(text)
    from ctedesign.study.wrist import load_wrist_study

    assert load_wrist_study(study).control.circle_center_rad == pytest.approx((5 * DEG, 30 * DEG))
    study.write_text(text.replace("circle_center_deg = [5.0, 30.0]", "circle_center_deg = 5.0"))
    with pytest.raises(StudyError, match="circle_center_deg must be"):
        load_wrist_study(study)
    # without --preload the sweep stops where this posture saturates the motors, and says so
    code, out, err = run(capsys, "wrist", "stiffness", WRIST, "--posture", "0", "45.5deg", "--no-load")
    assert code == 0, err
    assert len(out.splitlines()) == 2 + 6 and "warning: left out: preload 0.6000 rad is past saturation" in err


def test_an_inverted_payload_past_the_springs_is_named_unstable(wrist_study):
    """The wrist pointing up (gravity along -x) makes the payload an inverted pendulum: the neutral
    posture stays an equilibrium by symmetry, stable while K_u exceeds the payload's negative
    stiffness. With 1 kg at 78.2 mm it does not, and the map names the stability limit."""
    from ctedesign.wrist.statics import Payload

    wrist = wrist_study.wrist
    neutral, motors = np.zeros(2), motor_references(wrist.geometry, np.zeros(2), 0.0)
    for mass_kg, stable in ((0.64, True), (1.0, False)):
        payload = Payload(mass_t=mass_kg * 1e-3, arm_mm=78.2, gravity_direction=(-1.0, 0.0, 0.0))
        smallest = np.linalg.eigvalsh(wrist.stiffness(neutral, motors) - wrist.load_stiffness(neutral, payload))[0]
        assert (smallest > 0) == stable
        state = posture_state(wrist, neutral, 0.0, payload)
        assert state["limit"] is None  # unloaded it is reachable
        if stable:
            assert state["loaded_limit"] is None and state["load_rotation_rad"] < 1e-9
        else:
            assert state["loaded_limit"] == "stability" and "unstable" in state["loaded_message"]
