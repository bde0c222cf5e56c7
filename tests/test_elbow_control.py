"""Elbow controllers: Lie derivatives against finite differences, exact linearisation, designed
error decay, and the Sect. 6 comparison of cases a, b and c on the simulated TPU elbow."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

from ctedesign.elbow.control import (ElbowController, ElbowPlant, QuadraticCTE, SimulationSettings, TabulatedCTE,
                                     simulate)
from ctedesign.elbow.experiments import (ElbowControlSettings, Uncertainty, device_plant, nominal_model,
                                                 run_elbow_experiments)
from ctedesign.elbow.model import TERM_NAMES, ModelParameters, derived_terms, lie_terms
from ctedesign.elbow.linear import closed_loop_matrix, hurwitz_gains
from ctedesign.references import MAX_ORDER, SmoothSine, SmoothSteps
from ctedesign.errors import StudyError
from ctedesign.mechanics.fitting import fit_curve
from ctedesign.elbow.joint import CTECharacteristic
from ctedesign.mechanics import torque_curve

#: b1 of the TPU spring as `ctedesign hysteresis studies/elbow_tpu.toml` identifies it (about
#: 254 N*mm*s/rad); the tests need a realistic value, not that exact one
TPU_B1 = 250.0
MODEL = ModelParameters(link_inertia_Nmms2=3.4, motor_inertia_Nmms2=3.9, link_damping_Nmms_per_rad=5.0,
                        b1_Nmms_per_rad=TPU_B1, a1_Nmm_per_rad=6276.0, a2_Nmm_per_rad2=4265.0, gravity_torque_Nmm=320.0)


def quadratic_plant(model: ModelParameters, limit=math.inf) -> ElbowPlant:
    """The controller's own model as the plant, written in motor coordinates (independent code)."""
    return ElbowPlant(QuadraticCTE(model.a1_Nmm_per_rad, model.a2_Nmm_per_rad2), model.b1_Nmms_per_rad,
                      model.link_inertia_Nmms2, model.motor_inertia_Nmms2, model.link_damping_Nmms_per_rad,
                      model.gravity_torque_Nmm, limit)


@pytest.mark.parametrize("b1", [TPU_B1, 0.05, 1e-5])
def test_lie_derivatives_match_finite_differences_along_the_plant(rng, b1):
    """d/dt L_f^i h(x(t)) along the plant's own trajectory (motor coordinates, eqs 7-10, not the
    sympy model) equals L_f^{i+1} h + L_g L_f^i h u, by central differences, at random states;
    also where the damping nearly vanishes (ABS's b1 scaled down 100x, and 1e-5)."""
    model = dataclasses.replace(MODEL, b1_Nmms_per_rad=b1)
    plant = quadratic_plant(model)
    controller = ElbowController("c", model, -30.0, -30.0)
    terms = lie_terms()
    p = model.vector
    names = {n: i for i, n in enumerate(TERM_NAMES)}
    h = 1e-5  # fourth-order central differences: error ~ h^4, far below 1e-6 relative here
    for _ in range(5):
        X = list(rng.normal(0, [0.3, 1.0, 0.3, 1.0, 0.3, 1.0]))
        tau, tau_k = rng.normal(0, 300.0, 2)
        tau_a, tau_b = 0.5 * (tau_k + tau), 0.5 * (tau_k - tau)

        def step(state, dt):  # RK4 with the inputs held
            k1 = plant.derivative(state, tau_a, tau_b)
            k2 = plant.derivative([s + 0.5 * dt * d for s, d in zip(state, k1)], tau_a, tau_b)
            k3 = plant.derivative([s + 0.5 * dt * d for s, d in zip(state, k2)], tau_a, tau_b)
            k4 = plant.derivative([s + dt * d for s, d in zip(state, k3)], tau_a, tau_b)
            return [s + dt / 6 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4)]

        now = terms(controller.model_state(X), p)
        at = {n: terms(controller.model_state(step(X, n * h)), p) for n in (-2, -1, 1, 2)}

        def rate_of(name):
            j = names[name]
            return (8 * (at[1][j] - at[-1][j]) - (at[2][j] - at[-2][j])) / (12 * h)

        for i in range(4):
            rate = rate_of(f"Lf{i}_hq")
            expected = now[names[f"Lf{i + 1}_hq"]]
            if i >= 2:
                expected += now[names[f"Lg_tau_Lf{i}_hq"]] * tau + now[names[f"Lg_tauk_Lf{i}_hq"]] * tau_k
            assert rate == pytest.approx(expected, rel=2e-6)
        for i in range(2):
            rate = rate_of(f"Lf{i}_hk")
            expected = now[names[f"Lf{i + 1}_hk"]]
            if i == 1:
                expected += now[names["Lg_tau_Lf1_hk"]] * tau + now[names["Lg_tauk_Lf1_hk"]] * tau_k
            assert rate == pytest.approx(expected, rel=2e-6)


def test_lie_terms_tend_to_the_undamped_ones(rng):
    """Every term is continuous in b1 at 0 (eq 50's limit): at b1 = 1e-9 they equal the b1 = 0
    terms case a uses to 1e-6 of their scale, and q1 = L_g L_f^2 h_q vanishes with b1."""
    terms = lie_terms()
    names = {n: i for i, n in enumerate(TERM_NAMES)}
    undamped = MODEL.without_damping().vector
    for _ in range(5):
        x = tuple(rng.normal(0, [0.3, 1.0, 0.3, 1.0, 3000.0, 5000.0]) + [0, 0, 0, 0, 12000.0, 0])
        at_zero = terms(x, undamped)
        near_zero = terms(x, dataclasses.replace(MODEL, b1_Nmms_per_rad=1e-9).vector)
        scale = max(abs(v) for v in at_zero)
        assert near_zero == pytest.approx(at_zero, abs=1e-6 * scale)
        assert at_zero[names["Lg_tau_Lf2_hq"]] == 0.0


def test_printed_third_derivative_misses_the_stiffness_rate_term():
    """Seed 000's printed L_f^3 h_q (Sect. 5.1.1, with b_q, tau_e = 0) differs from the derived
    one by exactly -k'(q - theta)/J_q; the decoupling terms of eqs 17, 21, 33 and r1, q1 of eq 50
    agree with the derivation."""
    import sympy as sp

    terms = derived_terms()
    q, dq, th, dth, k, dk = sp.symbols("q dq theta dtheta k dk", real=True)
    J_q, J_m, b_q, b1, a1, a2, G = sp.symbols("J_q J_m b_q b1 a1 a2 G", positive=True)
    J_th, b_th, J_k = 2 * J_m, 2 * b1, J_m / (2 * a2)
    printed = ((b_th + b_q) * (b_th * (dq - dth) + b_q * dq + k * (q - th)) / J_q**2 - k * (dq - dth) / J_q
               - (b_th**2 * (dth - dq) + b_th * k * (th - q)) / (J_th * J_q))
    derived = terms["Lf3_hq"].subs(G, 0)
    assert sp.simplify(derived - printed + dk * (q - th) / J_q) == 0
    assert sp.simplify(terms["Lg_tau_Lf2_hq"] - b_th / (J_th * J_q)) == 0  # q1, eq 17
    r1 = -b_th * (b_th + b_q) / (J_q**2 * J_th) + k / (J_q * J_th) - b_th**2 / (J_q * J_th**2)
    assert sp.simplify(terms["Lg_tau_Lf3_hq"] - r1) == 0  # eq 50
    assert sp.simplify(terms["Lg_tauk_Lf1_hk"] - 1 / J_k) == 0  # eq 21
    assert sp.simplify(terms["Lg_tauk_Lf3_hq"] - (th - q) / (J_q * J_k)) == 0  # missing from eq 50


def test_references_have_consistent_derivatives():
    h = 1e-5
    for reference in (SmoothSine(0.1, 0.5, 0.5, start_s=0.2, ramp_s=1.0),
                      SmoothSteps(1.0, ((0.5, 2.0), (1.3, -1.0)), transition_s=0.5)):
        for t in np.linspace(0.05, 1.95, 20):  # off the blend ends (0.2, 0.5, 1.0, ...): the 5th derivative jumps there
            ahead, behind, now = reference(t + h), reference(t - h), reference(t)
            for n in range(MAX_ORDER):
                assert (ahead[n] - behind[n]) / (2 * h) == pytest.approx(now[n + 1], rel=1e-5, abs=1e-5 * max(1, abs(now[n + 1])) + 1e-6)
    assert SmoothSteps(1.0, ((0.5, 2.0),), 0.5)(1.0)[0] == 2.0 and SmoothSine(0, 1, 1)(0.0)[1] == 0.0
    with pytest.raises(StudyError):
        SmoothSteps(0.0, ((1.0, 1.0), (1.2, 2.0)), transition_s=0.5)


def test_pole_placement_gives_the_hurwitz_coefficients():
    assert hurwitz_gains([-2.0, -2.0, -2.0]).tolist() == pytest.approx([8.0, 12.0, 6.0])
    eigenvalues = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(hurwitz_gains([-1 + 2j, -1 - 2j, -5]))))
    assert eigenvalues == pytest.approx(np.sort_complex(np.array([-5, -1 - 2j, -1 + 2j])), abs=1e-9)
    with pytest.raises(StudyError):
        hurwitz_gains([1.0, -2.0])


SINE = SmoothSine(0.0, math.radians(30.0), 0.5, ramp_s=0.5)
STIFFNESS_STEP = SmoothSteps(12000.0, ((0.3, 14000.0),), transition_s=0.5)
CONTINUOUS = SimulationSettings(duration_s=1.0, sample_rate_Hz=None, step_s=5e-4)


@pytest.mark.parametrize("case", ["b", "c"])
def test_exact_model_tracks_at_integration_level(case):
    """Plant = the controller's model, continuous feedback, a C^4 reference: the position and
    stiffness errors are RK4 truncation (they shrink ~h^4) and nothing else."""
    errors = []
    for step in (1e-3, 5e-4):
        run = simulate(quadratic_plant(MODEL), ElbowController(case, MODEL, -40.0, -40.0), SINE, STIFFNESS_STEP,
                       dataclasses.replace(CONTINUOUS, step_s=step))
        errors.append((np.abs(run.position_error_rad).max(), np.abs(run.stiffness_error_Nmm_per_rad).max()))
    (q_coarse, k_coarse), (q_fine, k_fine) = errors
    assert q_fine < 1e-8 and k_fine < 1e-4
    assert q_fine < q_coarse / 8 and k_fine < k_coarse / 8


def test_case_a_ignoring_damping_is_clearly_worse_on_an_exact_model():
    run_a = simulate(quadratic_plant(MODEL), ElbowController("a", MODEL, -40.0, -40.0), SINE, STIFFNESS_STEP, CONTINUOUS)
    assert np.abs(run_a.position_error_rad).max() > math.radians(0.05)


@pytest.mark.parametrize("case", ["b", "c"])
def test_linearised_error_decays_with_the_designed_poles(case):
    """From a wrong start the error of the linear coordinates follows e(t) = expm((A - BK) t) e(0)."""
    poles_q, poles_k = [-20.0, -30.0, -40.0, -50.0][: 3 if case == "b" else 4], [-25.0, -35.0]
    controller = ElbowController(case, MODEL, poles_q, poles_k)
    hold = SmoothSteps(0.2)
    run = simulate(quadratic_plant(MODEL), controller, hold, SmoothSteps(12000.0),
                   dataclasses.replace(CONTINUOUS, duration_s=0.4, step_s=2.5e-4, initial_position_offset_rad=0.05))
    n = controller.position_order
    e0 = run.linear_error[0]
    assert abs(e0[0]) == pytest.approx(0.05)
    position = closed_loop_matrix(hurwitz_gains(poles_q))
    for i in (40, 400, len(run.time_s) - 1):
        expected = expm(position * run.time_s[i]) @ e0[:n]
        assert run.linear_error[i, :n] == pytest.approx(expected, rel=1e-6, abs=1e-8)
    assert abs(run.linear_error[-1, 0]) < 0.01 * abs(e0[0])
    assert np.abs(run.linear_error[:, n:]).max() < 1e-6  # the stiffness loop is not disturbed


def test_torque_limit_is_respected():
    plant = quadratic_plant(MODEL, limit=600.0)
    run = simulate(plant, ElbowController("b", MODEL, -40.0, -40.0), SINE, STIFFNESS_STEP,
                   SimulationSettings(duration_s=1.0))
    assert np.abs(run.motor_torque_Nmm).max() <= 600.0 + 1e-9
    assert run.saturated_fraction > 0


def test_noise_is_seeded():
    settings = SimulationSettings(duration_s=0.3, position_noise_rad=1e-4, velocity_noise_rad_per_s=1e-3, seed=3)
    runs = [simulate(quadratic_plant(MODEL), ElbowController("b", MODEL, -40.0, -40.0), SINE, STIFFNESS_STEP, s)
            for s in (settings, settings, dataclasses.replace(settings, seed=4))]
    assert np.array_equal(runs[0].position_rad, runs[1].position_rad)
    assert not np.array_equal(runs[0].position_rad, runs[2].position_rad)
    with pytest.raises(StudyError, match="sample rate"):
        SimulationSettings(duration_s=1.0, sample_rate_Hz=None, position_noise_rad=1e-4)


def test_uncertainty_parsing():
    assert Uncertainty.parse("exact") == Uncertainty()
    assert Uncertainty.parse("all=+20%") == Uncertainty(0.2, 0.2, 0.2)
    assert Uncertainty.parse("b1=-20%, J_q=10%") == Uncertainty(b1=-0.2, J_q=0.1)
    with pytest.raises(StudyError, match="cannot read"):
        Uncertainty.parse("mass=20%")


@pytest.fixture(scope="module")
def tpu_elbow(tpu_study):
    """The TPU elbow of the study: simulated-curve plant, quadratic-fit model."""
    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    fit = fit_curve(curve)
    cte = TabulatedCTE.from_characteristic(CTECharacteristic.from_curve(curve))
    device = tpu_study.elbow
    return (device_plant(device, cte, TPU_B1),
            nominal_model(device, fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2, TPU_B1))


def test_tabulated_plant_uses_the_simulated_curve(tpu_study, tpu_elbow):
    plant, _ = tpu_elbow
    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    i = curve.at(-math.radians(10.0))
    psi, stiffness = plant.cte.torque_and_stiffness(math.radians(10.0))
    assert psi == pytest.approx(-curve.torque_Nmm[i], rel=1e-9)
    assert stiffness == pytest.approx(curve.stiffness_Nmm_per_rad[i], rel=0.01)


def test_sine_experiment_case_a_clearly_worse_than_b_and_c(tpu_elbow):
    """Figs. 17-18: with TPU damping, neglecting it (case a) costs position accuracy, with the
    exact model and with +-20 % errors on b1, a2 and J_q."""
    plant, model = tpu_elbow
    settings = dataclasses.replace(ElbowControlSettings(), duration_s=4.0)
    result = run_elbow_experiments(plant, model, settings, experiments=("sine",))
    rows = {(r["model"], r["case"]): r for r in result.table()}
    assert len(rows) == 9
    for label in ("exact", "all +20%", "all -20%"):
        a = rows[(label, "a")]["rms_position_error_deg"]
        for case in "bc":
            assert a > 3 * rows[(label, case)]["rms_position_error_deg"]
        assert all(rows[(label, c)]["within_cte_range"] for c in "abc")


def test_case_c_tends_to_case_a_as_the_damping_vanishes():
    """Eq 50's limit: with b_theta -> 0 (plant and model) case c's run approaches case a's, the
    gap shrinking in proportion to b1, and at b1 = 0 it is case a's run (1 kHz sampling)."""
    settings = SimulationSettings(duration_s=1.0)
    gaps = []
    for b1 in (1.0, 0.1, 0.01, 0.0):
        model = dataclasses.replace(MODEL, b1_Nmms_per_rad=b1)
        plant = quadratic_plant(model)
        run_a = simulate(plant, ElbowController("a", model, -40.0, -40.0), SINE, STIFFNESS_STEP, settings)
        run_c = simulate(plant, ElbowController("c", model, -40.0, -40.0), SINE, STIFFNESS_STEP, settings)
        gaps.append(np.abs(run_c.position_rad - run_a.position_rad).max())
        assert np.abs(run_c.position_error_rad).max() < math.radians(0.05)
    assert gaps[-1] == 0.0
    assert 0.08 < gaps[1] / gaps[0] < 0.12 and 0.08 < gaps[2] / gaps[1] < 0.12


#: b1 of the ABS spring with its retardation time scaled down 100x (2.5e-5 s), as `ctedesign
#: hysteresis` identifies it on studies/elbow_abs.toml so changed: 0.0503 N*mm*s/rad
ABS_VANISHING_B1 = 0.0503


def test_case_c_tracks_where_the_damping_vanishes(abs_study, tpu_study):
    """The ABS spring with damping scaled down 100x on the TPU study's elbow, stiffness setpoints
    in the ABS joint's range, sine experiment at 1 kHz on the simulated curve: case b (dividing
    by b_theta) saturates the motors, case c tracks (RMS position error < 0.05 deg, stiffness
    error < 150 N*mm/rad, no saturation)."""
    curve = torque_curve(abs_study.cte, abs_study.material, abs_study.analysis)
    fit = fit_curve(curve)
    plant = device_plant(tpu_study.elbow, TabulatedCTE.from_characteristic(CTECharacteristic.from_curve(curve)),
                         ABS_VANISHING_B1)
    model = nominal_model(tpu_study.elbow, fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2, ABS_VANISHING_B1)
    settings = dataclasses.replace(tpu_study.elbow_control, stiffness_initial_Nmm_per_rad=4000.0,
                                   stiffness_steps_Nmm_per_rad=((2.0, 5000.0), (5.0, 3500.0)))
    result = run_elbow_experiments(plant, model, settings, cases=("b", "c"), uncertainties=(Uncertainty(),),
                                   experiments=("sine",))
    b, c = result.table()
    assert b["saturated_fraction"] > 0.5
    assert c["rms_position_error_deg"] < 0.05 and c["rms_stiffness_error_Nmm_per_rad"] < 150.0
    assert c["saturated_fraction"] == 0.0 and c["within_cte_range"]


def _cubic_joint(c1=6000.0, c3=30000.0, limit=math.radians(15.0)):
    """A joint of two CTEs psi(e) = c1 e + c3 e^3 (no simulated curve: closed forms)."""
    from ctedesign.elbow.joint import AntagonisticJoint

    return AntagonisticJoint(CTECharacteristic(
        torque=lambda e: c1 * np.asarray(e) + c3 * np.asarray(e) ** 3,
        stiffness=lambda e: c1 + 3 * c3 * np.asarray(e) ** 2, stress=lambda e: 0 * np.asarray(e),
        range_rad=(-limit, limit), source="cubic"))


def test_stiffness_setpoints_against_the_joint_and_the_model():
    """Unloaded, the reachable range is 2 psi' over the preloads (closed form); a load narrows it;
    the spring's stiffness at the preload the quadratic model picks, sigma = (k_d / 2 - a1) / (2 a2),
    is 2 psi'(sigma) (closed form), and a miss over 5 % is a warning, as is a setpoint out of reach."""
    from ctedesign.elbow.experiments import stiffness_setpoints

    c1, c3, limit = 6000.0, 30000.0, math.radians(15.0)
    joint = _cubic_joint(c1, c3, limit)
    settings = dataclasses.replace(ElbowControlSettings(), stiffness_initial_Nmm_per_rad=12500.0,
                                   stiffness_steps_Nmm_per_rad=((2.0, 16000.0), (5.0, 26000.0)))
    model = dataclasses.replace(MODEL, a1_Nmm_per_rad=c1, a2_Nmm_per_rad2=8000.0, gravity_torque_Nmm=0.0)
    free = stiffness_setpoints(joint, model, settings)
    assert free.reachable_Nmm_per_rad == pytest.approx((2 * c1, 2 * (c1 + 3 * c3 * limit**2)), rel=1e-9)
    sigma = (16000.0 / 2 - c1) / (2 * 8000.0)
    assert free.model_errors_Nmm_per_rad[1] == pytest.approx(2 * (c1 + 3 * c3 * sigma**2) - 16000.0, rel=1e-9)
    assert free.unreachable == [26000.0]
    out_of_reach, missed = free.warnings
    assert "26000 N*mm/rad lie outside the joint's reachable range 12000..24337 N*mm/rad" in out_of_reach
    assert "-1188 for 16000" in missed and "(beyond the curve) for 26000" in missed
    assert "12500" not in missed  # within 5 %
    loaded = stiffness_setpoints(joint, dataclasses.replace(model, gravity_torque_Nmm=600.0), settings)
    assert loaded.load_Nmm == pytest.approx(300.0)  # G sin 30 deg, the sine's amplitude
    low, high = loaded.reachable_Nmm_per_rad
    assert low > free.reachable_Nmm_per_rad[0] + 100 and high < free.reachable_Nmm_per_rad[1] - 100


def test_continuous_feedback_refuses_a_compensator_too_fast_for_its_step():
    """Continuous feedback integrates case c's state by RK4 with the plant: at b1 = 0.05 it relaxes
    at about k / b_theta = 1.2e5 1/s, beyond RK4's reach at a 0.5 ms step: an error, not a blow-up."""
    model = dataclasses.replace(MODEL, b1_Nmms_per_rad=0.05)
    with pytest.raises(StudyError, match="too fast for continuous feedback"):
        simulate(quadratic_plant(model), ElbowController("c", model, -40.0, -40.0), SINE, STIFFNESS_STEP, CONTINUOUS)


def test_equal_bandwidth_poles_give_the_same_minus_3_db_frequency():
    """(w / (s + w))^n at -3 dB: case b's three poles at -60 rad/s and the order-4 chain at the
    equal-bandwidth pole (70.32 rad/s) cross 1/sqrt(2) at the same frequency (a bisection on the
    magnitude, not the closed form)."""
    from scipy.optimize import brentq

    from ctedesign.elbow.linear import equal_bandwidth_pole

    def bandwidth(pole, order):
        return brentq(lambda w: abs((pole / (1j * w + pole)) ** order) - 2 ** -0.5, 1e-3, 10 * pole)

    four = equal_bandwidth_pole(60.0, 4, 3)
    assert four == pytest.approx(70.324, abs=1e-3)
    assert bandwidth(four, 4) == pytest.approx(bandwidth(60.0, 3), rel=1e-9)
    settings = dataclasses.replace(ElbowControlSettings(), pole_placement="equal_bandwidth")
    assert [settings.position_pole_rad_per_s_of(c) for c in "abc"] == [four, 60.0, four]
    with pytest.raises(StudyError, match="pole_placement"):
        dataclasses.replace(settings, pole_placement="fastest")


def test_study_reads_the_pole_placement(tmp_path):
    from ctedesign.study.cte import load_study
    from tests.conftest import STUDIES

    text = (STUDIES / "elbow_tpu.toml").read_text()
    for value, expected in (('"equal_bandwidth"', None), ("3", "must be a string"), ('"wide"', "must be one of")):
        path = tmp_path / "s.toml"
        path.write_text(text.replace("[elbow_control]\n", f"[elbow_control]\npole_placement = {value}\n"))
        if expected is None:
            assert load_study(path).elbow_control.pole_placement == "equal_bandwidth"
        else:
            with pytest.raises(StudyError, match=f"elbow_control.pole_placement {expected}"):
                load_study(path)
