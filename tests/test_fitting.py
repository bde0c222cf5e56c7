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


def test_the_compiled_floored_fit_is_cvxpys_fresh_problem_bit_for_bit(rng):
    """The floored least squares reuses one compiled cvxpy problem per size: the same solution and
    duals as a problem built from the numbers (zeros in the data included: a grid point at e = 0)."""
    import cvxpy as cp

    from ctedesign.mechanics.fitting import _slope_basis, _solve_floored_least_squares

    for degree, points, floors in ((2, 31, 3), (2, 31, 5), (3, 16, 201)):
        e = np.linspace(-1.0, 1.0, points)
        powers = np.arange(1, degree + 1)
        basis = e[:, None] ** powers
        target = 2 * e + 0.3 * e**2 + rng.normal(scale=0.05, size=points)
        slope_rows = _slope_basis(np.linspace(-1.0, 1.0, floors), powers)
        floor = 1.9
        b = cp.Variable(degree)
        fresh = cp.Problem(cp.Minimize(cp.sum_squares(basis @ b - target)), [slope_rows @ b >= floor])
        fresh.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
        for _ in range(2):  # the second solve reuses the compiled problem
            solution, problem = _solve_floored_least_squares(basis, target, slope_rows, floor)
            assert np.array_equal(solution, b.value)
            assert np.array_equal(problem.constraints[0].dual_value, fresh.constraints[0].dual_value)
        assert np.max(fresh.constraints[0].dual_value) > 1e-6  # the floor binds


def test_each_thread_fits_on_its_own_compiled_problem():
    """A compiled problem holds the data it was last given: threads (a dask worker's) must not share one."""
    import threading

    from ctedesign.mechanics.fitting import _floored_problem

    mine = _floored_problem(31, 2, 3)
    assert _floored_problem(31, 2, 3) is mine
    theirs = []
    thread = threading.Thread(target=lambda: theirs.append(_floored_problem(31, 2, 3)))
    thread.start()
    thread.join()
    assert theirs[0] is not mine and theirs[0][0] is not mine[0]


def test_cached_check_grid_gives_the_fits_of_a_fresh_one():
    """The check grid is computed once per range: fits in a row (ranges, degrees, the floor binding
    or not) equal those computed with the cache emptied before each, and no grid serves another range."""
    from ctedesign.mechanics import fitting

    e = np.linspace(-0.26, 0.26, 31)
    cases = [(e, 4264.6 * e**2 + 6275.6 * e, 2, None), (e, -30000 * e**2 + 6000 * e, 2, 300.0),
             (e[10:], (4264.6 * e**2 + 6275.6 * e)[10:], 3, None), (e, -30000 * e**2 + 6000 * e, 3, 300.0),
             (e * 0.5, (-30000 * e**2 + 6000 * e) * 0.5, 2, 300.0)]
    warm = [fit_monotone_polynomial(x, y, degree, floor) for x, y, degree, floor in cases + cases]
    fresh = []
    for x, y, degree, floor in cases + cases:
        fitting._check_grid.cache_clear()
        fresh.append(fit_monotone_polynomial(x, y, degree, floor))
    assert warm == fresh
    assert any(f.floor_active for f in fresh) and not all(f.floor_active for f in fresh)
    check, slopes = fitting._check_grid(-0.1, 0.2, 0.2, 2)
    assert check[0] == -0.5 and check[-1] == 1.0 and not slopes.flags.writeable


def test_solver_data_from_the_layout_is_cvxpys_to_the_bit(rng):
    """After a size's first fit the floored problem's solver data comes from its layout, not from
    cvxpy: the same coefficients, duals and status to the bit as cvxpy's own data, on random
    problems of several sizes with zeros of both signs where a curve has them (e = 0, psi = -0)."""
    from ctedesign.mechanics import fitting

    adopted = 0
    for trial in range(24):
        points, unknowns, floors = int(rng.integers(5, 40)), int(rng.integers(1, 4)), int(rng.integers(1, 4))
        basis, target = rng.normal(size=(points, unknowns)), rng.normal(size=points)
        slope_rows, floor = np.abs(rng.normal(size=(floors, unknowns))), float(rng.normal())
        basis[0], target[0], target[1] = 0.0, -0.0, 0.0
        if trial % 2:
            basis[1, 0], slope_rows[0, 0], floor = -0.0, -0.0, [0.0, -0.0][trial % 4 // 2]

        def solve():
            try:
                b, problem = fitting._solve_floored_least_squares(basis, target, slope_rows, floor)
                return b.tobytes(), problem.constraints[0].dual_value.tobytes(), problem.status
            except fitting.SolverError as error:
                return str(error)

        first, again = solve(), solve()  # cvxpy's data, then (the layout taken) the layout's
        state = fitting._floored_problem(points, unknowns, floors)[3]
        adopted += bool(state["layout"])
        kept, state["layout"] = state["layout"], False
        try:
            assert first == again == solve()  # and cvxpy's data once more
        finally:
            state["layout"] = kept
    assert adopted == 24
