"""Fits of a CTE torque-deflection curve for the joint model and the controllers (cvxpy).

The deflection ``e`` (rad) of seed 000 eqs 1-10 is measured in the CTE's working direction: with
``direction = -1`` (clockwise, the stiffening side of the Table 2 spring) ``e = -theta`` and the
CTE torque is ``psi(e) = -T(-e)``, so that psi and e have the same sign and psi' is the stiffness.

- :func:`fit_quadratic`: psi(e) = a2 e^2 + a1 e (eq 4), least squares with psi'(e) >= floor on the
  range (psi' is linear, so the two range ends bound it exactly).
- :func:`fit_monotone_polynomial`: psi(e) = sum_k c_k e^k, k = 1..degree, with psi'(e) >= floor
  enforced on a grid of the range, then checked on a finer one; where it dips, that point joins the
  constraints and the fit is solved again (cutting planes).
"""

import functools
import threading
from dataclasses import dataclass

import numpy as np

from ..errors import DesignError, SolverError
from .curve import TorqueCurve

#: points of the grid on which a polynomial fit's stiffness floor is first enforced
MONOTONE_GRID_POINTS = 201
#: points of the finer grid on which the floor is checked; dips there become new constraints
CHECK_GRID_POINTS = 4001
MAX_CUTTING_PLANE_ROUNDS = 20
#: the fitted slope may undershoot the floor by this fraction
FLOOR_TOLERANCE = 1e-6
#: default floor as a fraction of the mean simulated stiffness over the fit range
DEFAULT_FLOOR_FRACTION = 0.05
#: a floor above this multiple of the mean secant stiffness is refused (the fit would be the floor alone)
MAX_FLOOR_RATIO = 100.0


@dataclass(frozen=True)
class PolynomialFit:
    """psi(e) = sum_k coefficients[k-1] * e^k (N*mm, e in rad), trusted on ``range_rad``."""

    coefficients: tuple[float, ...]
    range_rad: tuple[float, float]
    stiffness_floor_Nmm_per_rad: float
    residual_rms_Nmm: float
    residual_max_Nmm: float
    floor_active: bool
    direction: int

    @property
    def degree(self) -> int:
        return len(self.coefficients)

    @property
    def a1_Nmm_per_rad(self) -> float:
        return self.coefficients[0]

    @property
    def a2_Nmm_per_rad2(self) -> float:
        return self.coefficients[1] if self.degree > 1 else 0.0

    def torque_Nmm(self, deflection_rad):
        e = np.asarray(deflection_rad, dtype=float)
        return sum(c * e ** (k + 1) for k, c in enumerate(self.coefficients))

    def stiffness_Nmm_per_rad(self, deflection_rad):
        e = np.asarray(deflection_rad, dtype=float)
        return sum((k + 1) * c * e**k for k, c in enumerate(self.coefficients))

    def to_dict(self) -> dict:
        out = {
            "degree": self.degree,
            "coefficients_Nmm_per_radk": list(self.coefficients),
            "range_rad": list(self.range_rad),
            "range_deg": [float(np.degrees(x)) for x in self.range_rad],
            "direction": "clockwise" if self.direction < 0 else "counterclockwise",
            "stiffness_floor_Nmm_per_rad": self.stiffness_floor_Nmm_per_rad,
            "floor_active": self.floor_active,
            "residual_rms_Nmm": self.residual_rms_Nmm,
            "residual_max_Nmm": self.residual_max_Nmm,
        }
        if self.degree == 2:
            out.update(a1_Nmm_per_rad=self.a1_Nmm_per_rad, a2_Nmm_per_rad2=self.a2_Nmm_per_rad2,
                       a2_over_a1_per_rad=self.a2_Nmm_per_rad2 / self.a1_Nmm_per_rad)
        return out


def stiffening_direction(curve: TorqueCurve) -> int:
    """-1 when the spring is stiffer clockwise (negative angles), +1 otherwise, comparing the
    stiffness at the largest rotation that both directions reached with a finite stiffness."""
    stiffness = curve.stiffness_Nmm_per_rad
    finite = np.isfinite(stiffness)
    clockwise = finite & (curve.angle_rad < 0)
    counterclockwise = finite & (curve.angle_rad > 0)
    if not (np.any(clockwise) and np.any(counterclockwise)):
        raise DesignError("the torque curve needs converged points in both directions to tell its stiffening "
                          "direction (give the direction explicitly)")
    reach = min(-curve.angle_rad[clockwise].min(), curve.angle_rad[counterclockwise].max())
    angles = curve.angle_rad[finite]
    values = stiffness[finite]
    return -1 if np.interp(-reach, angles, values) >= np.interp(reach, angles, values) else 1


def working_curve(curve: TorqueCurve, direction: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Converged points as (deflection e rad ascending, psi N*mm) in the working direction."""
    direction = stiffening_direction(curve) if direction is None else direction
    ok = curve.converged
    e = direction * curve.angle_rad[ok]
    psi = direction * curve.torque_Nmm[ok]
    order = np.argsort(e)
    return e[order], psi[order]


def fit_quadratic(deflection_rad, torque_Nmm, stiffness_floor_Nmm_per_rad=None, range_rad=None,
                  direction: int = 1) -> PolynomialFit:
    """The paper's psi = a2 e^2 + a1 e by constrained least squares (see module docstring)."""
    return fit_monotone_polynomial(deflection_rad, torque_Nmm, 2, stiffness_floor_Nmm_per_rad,
                                   range_rad, direction)


def fit_monotone_polynomial(deflection_rad, torque_Nmm, degree: int, stiffness_floor_Nmm_per_rad=None,
                            range_rad=None, direction: int = 1) -> PolynomialFit:
    """Least-squares polynomial without constant term whose slope stays >= the floor on the range.

    ``range_rad`` (lo, hi) selects the points used and the range where the fit is trusted; by
    default all points. The default floor is DEFAULT_FLOOR_FRACTION of the mean secant stiffness.
    """
    if isinstance(degree, bool) or not isinstance(degree, int) or degree < 1:
        raise DesignError(f"fit degree must be a whole number >= 1, got {degree!r}")
    e = np.asarray(deflection_rad, dtype=float)
    psi = np.asarray(torque_Nmm, dtype=float)
    lo, hi = (float(e.min()), float(e.max())) if range_rad is None else map(float, range_rad)
    if not lo < hi:
        raise DesignError(f"fit range must have lo < hi, got {np.degrees(lo):g}..{np.degrees(hi):g} deg")
    if lo < e.min() - 1e-9 or hi > e.max() + 1e-9:
        raise DesignError(f"fit range {np.degrees(lo):.4g} .. {np.degrees(hi):.4g} deg reaches beyond the simulated "
                          f"deflections {np.degrees(e.min()):.4g} .. {np.degrees(e.max()):.4g} deg (widen the "
                          "analysis range, e.g. --max-angle, or narrow the fit range)")
    inside = (e >= lo - 1e-12) & (e <= hi + 1e-12)
    if np.count_nonzero(inside) < degree + 1:
        raise DesignError(f"fit range {np.degrees(lo):g}..{np.degrees(hi):g} deg holds "
                          f"{np.count_nonzero(inside)} points; a degree-{degree} fit needs {degree + 1}")
    e, psi = e[inside], psi[inside]
    scale_e = max(abs(lo), abs(hi))
    nonzero = np.abs(e) > 1e-12
    secant = float(np.mean(psi[nonzero] / e[nonzero])) if np.any(nonzero) else 1.0
    scale_psi = max(float(np.abs(psi).max()), 1e-300)
    floor = DEFAULT_FLOOR_FRACTION * abs(secant) if stiffness_floor_Nmm_per_rad is None else float(
        stiffness_floor_Nmm_per_rad)
    if not (np.isfinite(floor) and floor > 0):
        raise DesignError(f"stiffness floor must be positive and finite, got {floor:.4g} N*mm/rad")
    if floor > MAX_FLOOR_RATIO * abs(secant):
        raise DesignError(f"stiffness floor {floor:.4g} N*mm/rad is more than {MAX_FLOOR_RATIO:g} times the mean "
                          f"secant stiffness {abs(secant):.4g} N*mm/rad of the curve")

    # scaled unknowns: psi/scale_psi = sum_k b_k (e/scale_e)^k, so b_k = c_k scale_e^k / scale_psi
    powers = np.arange(1, degree + 1)
    basis = (e[:, None] / scale_e) ** powers
    floor_scaled = floor * scale_e / scale_psi
    check, check_slopes = _check_grid(lo, hi, scale_e, degree)
    # a convex problem whose unconstrained minimiser is feasible has it as its solution: plain least
    # squares then, and cvxpy (about 5 ms of set-up per fit, most of a sweep point's fit) only when
    # the floor binds
    b = np.linalg.lstsq(basis, psi / scale_psi, rcond=None)[0]
    active = bool(np.min(check_slopes @ b) < floor_scaled)
    if active:
        grid = np.linspace(lo, hi, 2 if degree <= 2 else MONOTONE_GRID_POINTS) / scale_e
        b, active = _cutting_planes(basis, psi / scale_psi, powers, grid, check, check_slopes, floor_scaled,
                                    floor)
    coefficients = b * scale_psi / scale_e**powers
    residual = basis @ b * scale_psi - psi
    return PolynomialFit(
        coefficients=tuple(float(c) for c in coefficients),
        range_rad=(lo, hi),
        stiffness_floor_Nmm_per_rad=floor,
        residual_rms_Nmm=float(np.sqrt(np.mean(residual**2))),
        residual_max_Nmm=float(np.abs(residual).max()),
        floor_active=active,
        direction=direction,
    )


def _cutting_planes(basis, target, powers, grid, check, check_slopes, floor_scaled, floor):
    """Least squares with the slope floor on ``grid``, the grid grown where the slope dips below
    the floor on the finer ``check`` grid (``check_slopes``: its slope rows); (scaled coefficients,
    floor active)."""
    for _ in range(MAX_CUTTING_PLANE_ROUNDS):
        b, problem = _solve_floored_least_squares(basis, target, _slope_basis(grid, powers), floor_scaled)
        slope = check_slopes @ b
        worst = int(np.argmin(slope))
        if slope[worst] >= floor_scaled * (1 - FLOOR_TOLERANCE):
            return b, bool(np.any(problem.constraints[0].dual_value > 1e-9))
        grid = np.append(grid, check[worst])  # cutting plane: enforce the floor where it dipped
    raise SolverError(f"torque fit cannot keep psi' above the floor {floor:g} N*mm/rad on its range")


@functools.lru_cache(maxsize=16)
def _check_grid(lo: float, hi: float, scale_e: float, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """The check grid of a fit over lo..hi (rad), scaled by ``scale_e``, and its slope rows (read
    only): the same for every curve of a sweep or an optimisation, so computed once."""
    check = np.linspace(lo, hi, CHECK_GRID_POINTS) / scale_e
    slopes = _slope_basis(check, np.arange(1, degree + 1))
    check.flags.writeable = slopes.flags.writeable = False
    return check, slopes


def _slope_basis(points, powers):
    """Rows of d(sum_k b_k x^k)/dx at ``points``."""
    return powers * points[:, None] ** (powers - 1)


def _solve_floored_least_squares(basis, target, slope_rows, floor):
    """min |basis b - target|^2 with slope_rows b >= floor by Clarabel through cvxpy; (b, problem).

    The problem of each size is compiled once (cvxpy parameters) and the solver handed the same data
    as a problem built from these numbers: the zeros the parameters leave in the matrices are
    dropped, as cvxpy drops zero constants. cvxpy's own setting of the parameters into that data
    (most of a fit's time) runs once per size: the data's layout is read off it (:class:`_Layout`)
    and filled with the numbers of later fits, the same data to the bit (checked on that first fit;
    a size whose data the layout does not reproduce keeps cvxpy's way)."""
    import cvxpy as cp  # here, not at the top: 0.7 s of import that most fits and commands never need

    problem, parameters, b, state = _floored_problem(*basis.shape, len(slope_rows))
    values = (basis, target, slope_rows, floor)
    options = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}
    try:
        if state.get("layout"):
            data = state["layout"].data(values)
        else:
            data = _cvxpy_data(problem, parameters, values, options, state)
        for parameter, value in zip(parameters, values):
            parameter.value = value
        problem.unpack_results(chain_solve(state, problem, data, options), state["chain"], state["inverse"])
    except cp.SolverError as error:
        raise SolverError(f"torque fit failed: {error}") from None
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or b.value is None:
        raise SolverError(f"torque fit failed: solver status {problem.status}")
    return b.value, problem


def chain_solve(state: dict, problem, data: dict, options: dict):
    """Clarabel's result for ``data`` through the problem's cvxpy solving chain."""
    return state["chain"].solve_via_data(problem, data, False, False, options)


def _cvxpy_data(problem, parameters, values, options: dict, state: dict) -> dict:
    """The solver data cvxpy builds for ``values``, zeros dropped; on a size's first fit also the
    layout that reproduces it (kept in ``state`` when it does, to the bit)."""
    import cvxpy as cp

    def build(numbers):
        for parameter, value in zip(parameters, numbers):
            parameter.value = value
        data, chain, inverse = problem.get_problem_data(cp.CLARABEL, solver_opts=options)
        state["chain"], state["inverse"] = chain, inverse
        return data

    first = "layout" not in state
    layout = _Layout.of(build(_Layout.sentinels(values))) if first else None
    data = build(values)
    for key in ("A", "P"):
        data[key] = data[key].copy()
        data[key].eliminate_zeros()
    if first:
        state["layout"] = layout if layout is not None and layout.reproduces(values, data) else False
    return data


class _Layout:
    """Where each number of the solver data of one problem size comes from: a parameter entry
    (times +1 or -1) or a constant, read off the data cvxpy builds for sentinel parameter values
    (all distinct, none a constant or another's negative)."""

    KEYS = ("P", "c", "A", "b")

    def __init__(self, template: dict, sources: dict):
        self.template, self.sources = template, sources

    @staticmethod
    def sentinels(values) -> list:
        sizes = [np.size(v) for v in values]
        numbers = 1.0 + 2.0**-20 * np.arange(1, sum(sizes) + 1)
        parts = np.split(numbers, np.cumsum(sizes)[:-1])
        return [part.reshape(np.shape(v)) if np.ndim(v) else float(part[0]) for part, v in zip(parts, values)]

    @classmethod
    def of(cls, data: dict) -> "_Layout | None":
        sources = {}
        for key in cls.KEYS:
            numbers = data[key].data if key in ("A", "P") else data[key]
            flat = np.asarray(numbers, dtype=float)
            index = np.rint((np.abs(flat) - 1.0) * 2.0**20).astype(np.int64) - 1
            is_parameter = (np.abs(flat) > 1.0) & (np.abs(flat) < 2.0) & np.isclose(
                np.abs(flat), 1.0 + 2.0**-20 * (index + 1), rtol=0, atol=2.0**-30)
            sources[key] = (is_parameter, np.where(is_parameter, index, 0), np.sign(flat), flat.copy())
        return cls(data, sources)

    def _fill(self, values) -> dict:
        numbers = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in values])
        filled = {}
        for key in self.KEYS:
            is_parameter, index, sign, constant = self.sources[key]
            entries = np.where(is_parameter, 0.0 + sign * numbers[index], constant)
            if key in ("A", "P"):
                matrix = self.template[key].copy()
                matrix.data = entries
                filled[key] = matrix
            else:
                filled[key] = entries
        return filled

    def reproduces(self, values, data: dict) -> bool:
        """Whether the layout gives cvxpy's ``data`` (zeros dropped: their signs do not reach the
        solver) for ``values``, bit for bit."""
        filled = self.data(values)
        for key in self.KEYS:
            mine, theirs = filled[key], data[key]
            if key in ("A", "P"):
                if not (np.array_equal(mine.indptr, theirs.indptr) and np.array_equal(mine.indices, theirs.indices)):
                    return False
                mine, theirs = mine.data, theirs.data
            if np.asarray(mine).tobytes() != np.asarray(theirs, dtype=float).tobytes():
                return False
        return True

    def data(self, values) -> dict:
        """The solver data for ``values``, zeros dropped (what :func:`_cvxpy_data` returns)."""
        data = dict(self.template)
        data.update(self._fill(values))
        for key in ("A", "P"):
            data[key].eliminate_zeros()
        return data


#: this thread's compiled floored problems by size (a problem holds the data it was last given)
_floored_problems = threading.local()
#: most sizes kept per thread (the cutting planes add a row at a time)
MAX_COMPILED_FITS = 32


def _floored_problem(points: int, unknowns: int, floors: int):
    """This thread's floored least-squares problem of one size, its parameters (basis, target,
    slope rows, floor), its unknowns and what the solver needs of it (chain, layout)."""
    import cvxpy as cp

    compiled = getattr(_floored_problems, "by_size", None)
    if compiled is None or len(compiled) >= MAX_COMPILED_FITS:
        compiled = _floored_problems.by_size = {}
    size = (points, unknowns, floors)
    if size not in compiled:
        basis, target = cp.Parameter((points, unknowns)), cp.Parameter(points)
        slope_rows, floor = cp.Parameter((floors, unknowns)), cp.Parameter()
        b = cp.Variable(unknowns)
        problem = cp.Problem(cp.Minimize(cp.sum_squares(basis @ b - target)), [slope_rows @ b >= floor])
        compiled[size] = problem, (basis, target, slope_rows, floor), b, {}
    return compiled[size]


def fit_curve(curve: TorqueCurve, degree: int = 2, stiffness_floor_Nmm_per_rad=None, range_rad=None,
              direction: int | None = None) -> PolynomialFit:
    """Fit a simulated curve in its working direction (default: the stiffening one)."""
    direction = stiffening_direction(curve) if direction is None else direction
    e, psi = working_curve(curve, direction)
    return fit_monotone_polynomial(e, psi, degree, stiffness_floor_Nmm_per_rad, range_rad, direction)
