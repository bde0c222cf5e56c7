"""cvxpy torque-curve fits: exact recovery and the stiffness floor."""

import numpy as np
import pytest

from ctedesign.errors import DesignError
from ctedesign.mechanics.fitting import fit_curve, fit_monotone_polynomial, fit_quadratic, working_curve
from ctedesign.mechanics import torque_curve


def test_exact_quadratic_is_recovered_to_1e_6():
    e = np.linspace(-0.26, 0.26, 31)
    fit = fit_quadratic(e, 4264.6 * e**2 + 6275.6 * e)
    assert fit.a1_Nmm_per_rad == pytest.approx(6275.6, rel=1e-6)
    assert fit.a2_Nmm_per_rad2 == pytest.approx(4264.6, rel=1e-6)
    assert fit.residual_max_Nmm < 1e-6 * 2000
    assert not fit.floor_active


def test_stiffness_floor_becomes_active_and_holds():
    e = np.linspace(-0.26, 0.26, 31)
    softening = -30000 * e**2 + 6000 * e  # unconstrained psi' = 6000 - 60000 e < 0 above e = 0.1
    unconstrained = np.polyfit(e, softening, 2)
    assert np.polyval(np.polyder(unconstrained), 0.26) < 0
    fit = fit_quadratic(e, softening, stiffness_floor_Nmm_per_rad=300.0)
    assert fit.floor_active
    slope = fit.stiffness_Nmm_per_rad(np.linspace(-0.26, 0.26, 101))
    assert slope.min() >= 300.0 * (1 - 1e-6)
    assert slope.min() == pytest.approx(300.0, rel=1e-4)  # the floor is where it binds


def test_monotone_polynomial_respects_floor_on_the_whole_range():
    e = np.linspace(-0.3, 0.3, 41)
    wavy = 5000 * e + 2000 * np.sin(12 * e)  # slope dips to 5000 - 24000 < 0
    fit = fit_monotone_polynomial(e, wavy, 5, stiffness_floor_Nmm_per_rad=100.0)
    assert fit.floor_active
    assert fit.stiffness_Nmm_per_rad(np.linspace(-0.3, 0.3, 1001)).min() >= 100.0 * (1 - 1e-3)


def test_exact_cubic_is_recovered_by_degree_3():
    e = np.linspace(-0.2, 0.3, 26)
    fit = fit_monotone_polynomial(e, 300 * e**3 + 4000 * e**2 + 6000 * e, 3)
    np.testing.assert_allclose(fit.coefficients, [6000, 4000, 300], rtol=1e-6)


def test_fit_of_the_tpu_spring_stiffens_in_its_working_direction(tpu_study):
    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    e, psi = working_curve(curve)
    assert np.all(np.diff(e) > 0) and np.all(psi * e >= 0)
    fit = fit_curve(curve)
    assert fit.direction == -1  # clockwise stiffens
    assert fit.a2_Nmm_per_rad2 > 0 and fit.a1_Nmm_per_rad > 0
    # a1 is about the zero-angle stiffness of one CTE
    assert fit.a1_Nmm_per_rad == pytest.approx(curve.stiffness_Nmm_per_rad[curve.at(0.0)], rel=0.02)
    assert fit.residual_rms_Nmm < 0.005 * np.abs(psi).max()


def test_bad_fit_requests_are_rejected():
    e = np.linspace(-0.2, 0.2, 5)
    with pytest.raises(DesignError, match="holds 2 points"):
        fit_quadratic(e, e, range_rad=(0.05, 0.2))
    with pytest.raises(DesignError, match="lo < hi"):
        fit_quadratic(e, e, range_rad=(0.2, 0.1))
    with pytest.raises(DesignError, match="floor must be positive"):
        fit_quadratic(e, e, stiffness_floor_Nmm_per_rad=-1)


def test_stiffening_direction_survives_a_failed_end_point(tpu_study):
    import dataclasses

    from ctedesign.mechanics.fitting import stiffening_direction

    curve = torque_curve(tpu_study.cte, tpu_study.material, tpu_study.analysis)
    assert stiffening_direction(curve) == -1
    converged = curve.converged.copy()
    converged[0] = False  # the -15 deg point failed
    torque = curve.torque_per_beam_Nmm.copy()
    torque[0] = np.nan
    broken = dataclasses.replace(curve, converged=converged, torque_per_beam_Nmm=torque)
    assert stiffening_direction(broken) == -1
