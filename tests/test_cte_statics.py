"""Physics oracles of the Exudyn CTE beam model."""

import dataclasses
import math

import numpy as np
import pytest

from ctedesign.geometry import CTEDesign
from ctedesign.materials import Material
from ctedesign.mechanics import AnalysisSettings, BeamModel, BeamSection, torque_curve

from .conftest import DEG15, RINGS

ABS_LIKE = Material("test", E_MPa=1800.0, nu=0.35, stress_limit_MPa=42.5)


def radial_design(thickness_mm=1.0, phi=0.5):
    points = ((10.0, phi), (20.0, phi), (30.0, phi), (41.0, phi))
    return CTEDesign(beams=4, width_mm=10.0, thickness_mm=thickness_mm, control_points=points, **RINGS)


def clamped_guided_hub_stiffness(E, I, r1, length):
    """Hub stiffness of one straight radial Euler-Bernoulli beam clamped to a rigid hub of radius r1
    and to the outer ring, for small rotation (N*mm/rad)."""
    return 4 * E * I / length * (1 + 3 * r1 / length + 3 * r1**2 / length**2)


@pytest.mark.parametrize("elements, tolerance", [(20, 3e-3), (40, 1e-3)])
def test_straight_radial_beam_matches_closed_form_hub_stiffness(elements, tolerance):
    design = radial_design()
    angle = 1e-4
    curve = torque_curve(design, ABS_LIKE, AnalysisSettings(max_angle_rad=angle, step_rad=angle,
                                                            elements=elements, bend_refinement_mm=0.0,
                                                            root_model="rigid"),
                         shear_factor=1e4)  # shear made negligible: Euler-Bernoulli limit
    expected = clamped_guided_hub_stiffness(1800.0, 10.0 * 1.0**3 / 12, 10.0, 31.0)
    measured = curve.torque_per_beam_Nmm[curve.at(angle)] / angle
    assert measured == pytest.approx(expected, rel=tolerance)
    measured_cw = curve.torque_per_beam_Nmm[curve.at(-angle)] / -angle
    assert measured_cw == pytest.approx(expected, rel=tolerance)


def test_shear_flexibility_softens_a_thick_radial_beam():
    design = radial_design(thickness_mm=6.0)
    angle = 1e-4
    settings = AnalysisSettings(max_angle_rad=angle, step_rad=angle, elements=40, bend_refinement_mm=0.0,
                                root_model="rigid")
    timoshenko = torque_curve(design, ABS_LIKE, settings).torque_per_beam_Nmm[-1] / angle
    inertia, area = 10.0 * 6.0**3 / 12, 10.0 * 6.0
    bernoulli = clamped_guided_hub_stiffness(1800.0, inertia, 10.0, 31.0)
    # clamped-clamped Timoshenko correction: k_T = k_EB / (1 + Phi), Phi = 12 EI / (kappa G A L^2)
    phi = 12 * 1800.0 * inertia / (5 / 6 * ABS_LIKE.G_MPa * area * 31.0**2)
    assert timoshenko < bernoulli
    assert timoshenko == pytest.approx(bernoulli / (1 + phi), rel=0.03)


def test_torque_is_the_derivative_of_strain_energy(abs_study):
    model = BeamModel(abs_study.cte, BeamSection.of(abs_study.cte, abs_study.material), elements=40)
    model.reset()
    delta = 1e-3
    for angle in (-math.radians(12), math.radians(12)):
        minus = model.solve(angle - delta, math.radians(1)).strain_energy_Nmm
        plus = model.solve(angle + delta, math.radians(1)).strain_energy_Nmm
        torque = model.solve(angle, math.radians(1)).torque_Nmm
        assert (plus - minus) / (2 * delta) == pytest.approx(torque, rel=2e-4)
        model.reset()


def test_zero_torque_at_zero_angle_and_same_sign_as_angle(tpu_study):
    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    zero = curve.at(0.0)
    assert curve.angle_rad[zero] == 0.0
    assert abs(curve.torque_Nmm[zero]) < 1e-9 * abs(curve.torque_Nmm[zero + 1])
    others = np.arange(len(curve.angle_rad)) != zero
    assert np.all(curve.torque_Nmm[others] * curve.angle_rad[others] > 0)
    assert np.all(curve.stiffness_Nmm_per_rad > 0)


def test_statics_recovery_matches_exudyn_gauss_point_section_forces(tpu_study):
    model = BeamModel(tpu_study.cte, BeamSection.of(tpu_study.cte, tpu_study.material), elements=40)
    model.reset()
    state = model.solve(-DEG15, math.radians(1))
    exudyn = model.element_section_forces()
    midpoint_moment = 0.5 * (state.node_moment_Nmm[1:] + state.node_moment_Nmm[:-1])
    scale = np.abs(exudyn[:, 2]).max()
    np.testing.assert_allclose(midpoint_moment, exudyn[:, 2], atol=1e-6 * scale)
    # nodal axial force uses the spline tangent, the element its chord: equal up to the mesh size
    axial = exudyn[:, 0]
    midpoint_axial = 0.5 * (state.node_axial_force_N[1:] + state.node_axial_force_N[:-1])
    np.testing.assert_allclose(midpoint_axial, axial, atol=0.03 * np.abs(axial).max())


@pytest.mark.parametrize("study_name", ["abs_study", "tpu_study"])
def test_doubling_the_default_mesh_changes_torque_and_stress_by_under_half_a_percent(study_name, request):
    study = request.getfixturevalue(study_name)
    default = torque_curve(study.cte, study.material, study.analysis)
    doubled = torque_curve(study.cte, study.material,
                           dataclasses.replace(study.analysis, elements=2 * study.analysis.elements))
    for angle in (-DEG15, DEG15):
        i, j = default.at(angle), doubled.at(angle)
        assert default.torque_Nmm[i] == pytest.approx(doubled.torque_Nmm[j], rel=5e-3)
        assert default.max_stress_MPa[i] == pytest.approx(doubled.max_stress_MPa[j], rel=5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("study_name", ["abs_study", "tpu_study"])
def test_default_mesh_is_within_half_a_percent_of_the_converged_curve(study_name, request):
    study = request.getfixturevalue(study_name)
    default = torque_curve(study.cte, study.material, study.analysis)
    fine = torque_curve(study.cte, study.material, dataclasses.replace(study.analysis, elements=320))
    ok = default.angle_rad != 0
    np.testing.assert_allclose(default.torque_Nmm[ok], fine.torque_Nmm[ok], rtol=5e-3)
    np.testing.assert_allclose(default.max_stress_MPa[ok], fine.max_stress_MPa[ok], rtol=5e-3)
    # second-order convergence of the torque: halving h cuts the error about fourfold
    errors = []
    for elements in (20, 40, 80):
        coarse = torque_curve(study.cte, study.material, dataclasses.replace(study.analysis, elements=elements))
        errors.append(abs(coarse.torque_Nmm[0] / fine.torque_Nmm[0] - 1))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 1.6)


def test_table2_abs_reproduces_the_paper(abs_study):
    curve = torque_curve(abs_study.cte, abs_study.material, abs_study.analysis)
    i = curve.at(-DEG15)  # clockwise: the stiffening direction
    assert -curve.torque_per_beam_Nmm[i] == pytest.approx(162.86, rel=0.01)
    assert -curve.torque_Nmm[i] == pytest.approx(651.44, rel=0.01)
    assert curve.max_stress_MPa[i] == pytest.approx(42.5, rel=0.02)


def test_table2_tpu_reproduces_the_paper(tpu_study):
    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    i = curve.at(-DEG15)
    assert -curve.torque_per_beam_Nmm[i] == pytest.approx(500.0, rel=0.04)
    assert -curve.torque_Nmm[i] == pytest.approx(2000.0, rel=0.04)
    assert curve.max_stress_MPa[i] == pytest.approx(8.0, rel=0.03)


def test_stiffness_matches_a_fine_central_difference(abs_study):
    curve = torque_curve(abs_study.cte, abs_study.material, abs_study.analysis)
    model = BeamModel(abs_study.cte, BeamSection.of(abs_study.cte, abs_study.material), elements=40,
                      root_model=abs_study.analysis.root_model)
    model.reset()
    angle, delta = -math.radians(10), 1e-4
    plus = model.solve(angle + delta, math.radians(1)).torque_Nmm
    minus = model.solve(angle - delta, math.radians(1)).torque_Nmm
    fine = abs_study.cte.beams * (plus - minus) / (2 * delta)
    assert curve.stiffness_Nmm_per_rad[curve.at(angle)] == pytest.approx(fine, rel=2e-3)


def _richardson_stiffness(study, angle_rad, h=2e-3):
    """dT/dtheta of the spring from four independent solves at angle -+ h, -+ 2h (error O(h^4))."""
    model = BeamModel(study.cte, BeamSection.of(study.cte, study.material), elements=study.analysis.elements,
                      root_model=study.analysis.root_model)
    model.reset()
    torque = {k: model.solve(angle_rad + k * h, math.radians(1)).torque_Nmm for k in (-2, -1, 1, 2)}
    return study.cte.beams * (8 * (torque[1] - torque[-1]) - (torque[2] - torque[-2])) / (12 * h)


@pytest.mark.parametrize("angle_deg", [-15.0, 0.0, 15.0])
def test_tangent_stiffness_is_the_derivative_of_the_torque(abs_study, angle_deg):
    # the stiffness at an output angle comes from the solved state, not from the output grid: at a
    # 5 deg step it matches the torque's derivative from independent solves to 1e-5 (the grid's own
    # central difference misses it by 1-3 % at the range ends)
    settings = dataclasses.replace(abs_study.analysis, step_rad=math.radians(5))
    curve = torque_curve(abs_study.cte, abs_study.material, settings)
    angle = math.radians(angle_deg)
    oracle = _richardson_stiffness(abs_study, angle)
    assert curve.stiffness_Nmm_per_rad[curve.at(angle)] == pytest.approx(oracle, rel=1e-5)
    grid = np.gradient(curve.torque_Nmm, curve.angle_rad, edge_order=2)[curve.at(angle)]
    assert abs(grid / oracle - 1) > (1e-3 if angle_deg == 0 else 5e-3)


def test_tangent_stiffness_is_the_same_for_every_output_step(tpu_study):
    # --step 0.5, 1, 5 deg and one past the range (only 0 and the two ends): the same stiffness
    # at -15, 0 and +15 deg to 1e-5; the torques at those angles are those of the same solves
    curves = [torque_curve(tpu_study.cte, tpu_study.material,
                           dataclasses.replace(tpu_study.analysis, step_rad=step))
              for step in (math.radians(0.5), math.radians(1), math.radians(5), 1.0)]
    for angle in (-DEG15, 0.0, DEG15):
        values = [c.stiffness_Nmm_per_rad[c.at(angle)] for c in curves]
        assert all(math.isclose(c.angle_rad[c.at(angle)], angle, abs_tol=1e-12) for c in curves)
        np.testing.assert_allclose(values, values[0], rtol=1e-5)
    assert np.all(np.isfinite(curves[-1].stiffness_Nmm_per_rad)) and len(curves[-1].angle_rad) == 3


def test_points_that_do_not_converge_are_reported_not_dropped(abs_study):
    settings = AnalysisSettings(max_angle_rad=math.radians(720), step_rad=math.radians(45))
    curve = torque_curve(abs_study.cte, abs_study.material, settings)
    assert len(curve.angle_rad) == 33
    assert not curve.all_converged and curve.failures
    assert "no static equilibrium" in curve.failures[0]
    failed = ~curve.converged
    assert np.all(np.isnan(curve.torque_Nmm[failed]))
    # failures are contiguous at the ends of each branch: the range was reached outward
    assert curve.converged[curve.at(0.0)]
    positive = curve.converged[curve.angle_rad >= 0]
    assert np.all(np.diff(positive.astype(int)) <= 0)


def test_work_of_the_torque_equals_strain_energy_at_large_rotation(tpu_study):
    """Path independence at 60 deg, far into the geometric non-linearity: U(theta) = int T dtheta."""
    from scipy.integrate import simpson

    settings = AnalysisSettings(max_angle_rad=math.radians(60), step_rad=math.radians(1))
    curve = torque_curve(tpu_study.cte, tpu_study.material, settings)
    assert curve.all_converged
    for side in (slice(None, curve.at(0.0) + 1), slice(curve.at(0.0), None)):
        angle, torque = curve.angle_rad[side], curve.torque_Nmm[side]
        work = simpson(torque, x=angle)
        energy = curve.strain_energy_Nmm[side]
        assert abs(work) == pytest.approx(abs(energy[-1] - energy[0]), rel=1e-4)


def test_a_reused_model_gives_the_numbers_of_a_new_one(abs_study, tpu_study):
    # torque_curve updates the last curve's model for the next design of the same mesh (sweeps,
    # optimisation): other nodes, lengths and section, bit for bit what a new model gives
    from ctedesign.mechanics import cte_statics

    settings = AnalysisSettings(max_angle_rad=math.radians(6), step_rad=math.radians(2), elements=12)
    designs = [(abs_study.cte, abs_study.material), (tpu_study.cte, tpu_study.material),
               (abs_study.cte, tpu_study.material), (tpu_study.cte, abs_study.material)]
    fresh = []
    for design, material in designs:
        cte_statics._last_model.model = None
        fresh.append(torque_curve(design, material, settings))
    first = cte_statics._last_model.model
    for (design, material), expected in zip(designs, fresh):
        curve = torque_curve(design, material, settings)
        assert cte_statics._last_model.model is first  # updated, not rebuilt
        for name in ("torque_per_beam_Nmm", "max_stress_MPa", "strain_energy_per_beam_Nmm"):
            np.testing.assert_array_equal(getattr(curve, name), getattr(expected, name))
