"""Antagonistic variable-stiffness joint of two identical CTEs (seed 000 Sect. 2, eqs 1-6).

Deflections e_alpha = theta_alpha - q and e_beta = theta_beta + q; joint torque
tau_j = psi(e_beta) - psi(e_alpha) (eq 3) and stiffness k = psi'(e_alpha) + psi'(e_beta). With a
symmetric preload theta_alpha = theta_beta = sigma and no load, both CTEs sit at e = sigma and
k = 2 psi'(sigma) (eq 6 for the quadratic). An external torque tau_e held with the motors fixed
shifts the link by d: e_beta = sigma + d, e_alpha = sigma - d with tau_j = tau_e.

A :class:`CTECharacteristic` is psi, psi' and the CTE's peak stress as functions of e, either
interpolated from the simulated curve or from a polynomial fit.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..mechanics.fitting import PolynomialFit, stiffening_direction, working_curve
from ..mechanics.curve import TorqueCurve

#: preload grid points used to map stiffness against preload
PRELOAD_GRID_POINTS = 301


@dataclass(frozen=True)
class CTECharacteristic:
    """psi(e) (N*mm), psi'(e) (N*mm/rad) and peak stress (MPa) on e in ``range_rad``."""

    torque: callable
    stiffness: callable
    stress: callable
    range_rad: tuple[float, float]
    source: str

    @classmethod
    def from_curve(cls, curve: TorqueCurve, direction: int | None = None) -> "CTECharacteristic":
        """Cubic interpolation of the simulated points (converged ones only)."""
        from scipy.interpolate import CubicSpline, PchipInterpolator  # scipy only where it is used

        direction = stiffening_direction(curve) if direction is None else direction
        e, psi = working_curve(curve, direction)
        ok = curve.converged
        stress_e = direction * curve.angle_rad[ok]
        order = np.argsort(stress_e)
        if len(e) < 4:
            raise DesignError("the torque curve has fewer than 4 converged points: cannot interpolate it")
        spline = CubicSpline(e, psi)
        # the peak stress has kinks (at 0, where its location jumps): monotone, no overshoot
        stress = PchipInterpolator(stress_e[order], curve.max_stress_MPa[ok][order])
        return cls(torque=spline, stiffness=spline.derivative(), stress=stress,
                   range_rad=(float(e[0]), float(e[-1])), source="simulated curve")

    @classmethod
    def from_fit(cls, fit: PolynomialFit, curve: TorqueCurve) -> "CTECharacteristic":
        """The polynomial fit for torque and stiffness; stress still from the simulated curve."""
        simulated = cls.from_curve(curve, fit.direction)
        lo = max(fit.range_rad[0], simulated.range_rad[0])
        hi = min(fit.range_rad[1], simulated.range_rad[1])
        if not lo < hi:
            raise DesignError("the fit's range does not overlap the simulated curve's range")
        return cls(torque=fit.torque_Nmm, stiffness=fit.stiffness_Nmm_per_rad, stress=simulated.stress,
                   range_rad=(lo, hi), source=f"degree-{fit.degree} fit")


@dataclass(frozen=True)
class LoadedState:
    """Joint at preload sigma holding an external torque: deflections (rad), CTE torques (N*mm),
    joint stiffness (N*mm/rad) and the larger CTE peak stress (MPa)."""

    preload_rad: float
    external_torque_Nmm: float
    link_deflection_rad: float
    deflection_alpha_rad: float
    deflection_beta_rad: float
    torque_alpha_Nmm: float
    torque_beta_Nmm: float
    stiffness_Nmm_per_rad: float
    max_stress_MPa: float


@dataclass(frozen=True)
class LoadedTable:
    """:meth:`AntagonisticJoint.loaded` at many preloads, as arrays (one entry per preload; rad,
    N*mm, N*mm/rad, MPa). ``scalar``: preloads the arrays do not hold (ask ``loaded``);
    ``found``: preloads whose equilibrium the arrays hold (the rest: None)."""

    joint: "AntagonisticJoint"
    external_torque_Nmm: float
    preload_rad: np.ndarray
    link_deflection_rad: np.ndarray
    deflection_alpha_rad: np.ndarray
    deflection_beta_rad: np.ndarray
    torque_alpha_Nmm: np.ndarray
    torque_beta_Nmm: np.ndarray
    stiffness_alpha_Nmm_per_rad: np.ndarray
    stiffness_beta_Nmm_per_rad: np.ndarray
    stress_alpha_MPa: np.ndarray
    stress_beta_MPa: np.ndarray
    scalar: np.ndarray
    found: np.ndarray

    @property
    def max_stress_MPa(self) -> np.ndarray:
        """The larger CTE peak stress, as LoadedState holds it (Python's max: the first unless the
        second is larger)."""
        return np.where(self.stress_beta_MPa > self.stress_alpha_MPa, self.stress_beta_MPa, self.stress_alpha_MPa)

    @property
    def max_motor_torque_Nmm(self) -> np.ndarray:
        """max(|torque_alpha|, |torque_beta|) as Python's max gives it for a LoadedState."""
        alpha, beta = np.abs(self.torque_alpha_Nmm), np.abs(self.torque_beta_Nmm)
        return np.where(beta > alpha, beta, alpha)

    def states(self, indices=None) -> list[LoadedState | None]:
        """The LoadedStates at ``indices`` (default: all), None where no equilibrium was found."""
        indices = range(len(self.preload_rad)) if indices is None else indices
        states = []
        for i in indices:
            preload = float(self.preload_rad[i])
            if self.scalar[i]:
                states.append(self.joint.loaded(preload, self.external_torque_Nmm))
            elif not self.found[i]:
                states.append(None)
            else:
                stress_alpha, stress_beta = float(self.stress_alpha_MPa[i]), float(self.stress_beta_MPa[i])
                states.append(LoadedState(
                    preload, self.external_torque_Nmm, float(self.link_deflection_rad[i]),
                    float(self.deflection_alpha_rad[i]), float(self.deflection_beta_rad[i]),
                    float(self.torque_alpha_Nmm[i]), float(self.torque_beta_Nmm[i]),
                    float(self.stiffness_alpha_Nmm_per_rad[i]) + float(self.stiffness_beta_Nmm_per_rad[i]),
                    max(stress_alpha, stress_beta)))
        return states


class AntagonisticJoint:
    """Two identical CTEs between two motors and one link."""

    def __init__(self, cte: CTECharacteristic):
        self.cte = cte

    def joint_torque_Nmm(self, q_rad, theta_alpha_rad, theta_beta_rad):
        """tau_j = psi(theta_beta + q) - psi(theta_alpha - q) (eq 3)."""
        return self.cte.torque(np.add(theta_beta_rad, q_rad)) - self.cte.torque(np.subtract(theta_alpha_rad, q_rad))

    def joint_stiffness_Nmm_per_rad(self, q_rad, theta_alpha_rad, theta_beta_rad):
        """k = d tau_j / dq = psi'(e_alpha) + psi'(e_beta)."""
        return (self.cte.stiffness(np.add(theta_beta_rad, q_rad))
                + self.cte.stiffness(np.subtract(theta_alpha_rad, q_rad)))

    def unloaded_stiffness_Nmm_per_rad(self, preload_rad):
        """k(sigma) = 2 psi'(sigma) with both motors at the preload and no load."""
        return 2.0 * self.cte.stiffness(preload_rad)

    def preload_range_rad(self) -> tuple[float, float]:
        return self.cte.range_rad

    def reach_rad(self, preload_rad: float) -> float:
        """Largest link deflection (rad) that keeps both CTEs inside the characteristic's range at
        ``preload_rad`` (negative when the preload itself lies outside it)."""
        lo, hi = self.cte.range_rad
        return min(preload_rad - lo, hi - preload_rad)

    def loaded(self, preload_rad: float, external_torque_Nmm: float) -> LoadedState | None:
        """Equilibrium holding ``external_torque_Nmm`` at a preload, or None when it needs a
        deflection outside the characteristic's range."""
        from scipy.optimize import brentq

        reach = self.reach_rad(preload_rad)
        if reach < 0:
            return None

        def residual(d):
            # one spline call for both CTEs (about 10 us each, most of a validation's time)
            beta, alpha = self.cte.torque(np.array((preload_rad + d, preload_rad - d)))
            return float(beta - alpha) - external_torque_Nmm

        if external_torque_Nmm == 0:
            d = 0.0
        else:
            if reach == 0 or residual(reach) * residual(-reach) > 0:
                return None
            d = brentq(residual, -reach, reach, xtol=1e-12)
        e_alpha, e_beta = preload_rad - d, preload_rad + d
        both = np.array((e_alpha, e_beta))
        torque_alpha, torque_beta = self.cte.torque(both)
        stiffness_alpha, stiffness_beta = self.cte.stiffness(both)
        return LoadedState(
            preload_rad=float(preload_rad),
            external_torque_Nmm=float(external_torque_Nmm),
            link_deflection_rad=float(d),
            deflection_alpha_rad=float(e_alpha),
            deflection_beta_rad=float(e_beta),
            torque_alpha_Nmm=float(torque_alpha),
            torque_beta_Nmm=float(torque_beta),
            stiffness_Nmm_per_rad=float(stiffness_alpha + stiffness_beta),
            max_stress_MPa=float(max(self.cte.stress(both))),
        )

    def loaded_many(self, preloads_rad, external_torque_Nmm: float) -> list[LoadedState | None]:
        """:meth:`loaded` at each of ``preloads_rad``, the same states to the last bit (see
        :meth:`loaded_table`)."""
        return self.loaded_table(preloads_rad, external_torque_Nmm).states()

    def loaded_table(self, preloads_rad, external_torque_Nmm: float) -> "LoadedTable":
        """:meth:`loaded` at each of ``preloads_rad`` as arrays: one spline call per step for all
        preloads, the equilibria found by :func:`_brentq_each` (scipy's brentq step for step); a
        preload it cannot take (no convergence, NaN) goes through :meth:`loaded`."""
        preloads = np.asarray(preloads_rad, dtype=float).reshape(-1)
        lo, hi = self.cte.range_rad
        reach = np.minimum(preloads - lo, hi - preloads)
        d = np.zeros(len(preloads))
        if external_torque_Nmm == 0:
            solved = reach >= 0
            scalar = np.zeros(len(preloads), dtype=bool)
        else:
            def residual(rows, deflection):
                both = self.cte.torque(np.concatenate((preloads[rows] + deflection, preloads[rows] - deflection)))
                return (both[:len(rows)] - both[len(rows):]) - external_torque_Nmm

            rows = np.flatnonzero(reach > 0)
            with np.errstate(invalid="ignore", over="ignore"):
                product = residual(rows, reach[rows]) * residual(rows, -reach[rows])
            scalar = np.zeros(len(preloads), dtype=bool)
            scalar[rows[np.isnan(product)]] = True  # (never seen: loaded says what a NaN does)
            rows = rows[product <= 0]
            roots, converged = _brentq_each(lambda x, live: residual(rows[live], x), -reach[rows], reach[rows],
                                            xtol=1e-12)
            d[rows] = roots
            solved = np.zeros(len(preloads), dtype=bool)
            solved[rows[converged]] = True
            scalar[rows[~converged]] = True
        e_alpha, e_beta = preloads - d, preloads + d
        both = np.concatenate((e_alpha, e_beta))
        n = len(preloads)
        torque, stiffness, stress = self.cte.torque(both), self.cte.stiffness(both), self.cte.stress(both)
        return LoadedTable(self, float(external_torque_Nmm), preloads, d, e_alpha, e_beta, torque[:n], torque[n:],
                           stiffness[:n], stiffness[n:], stress[:n], stress[n:], scalar, solved)

    def preload_for_stiffness(self, stiffness_Nmm_per_rad: float) -> float | None:
        """Smallest preload (rad) whose unloaded stiffness equals the target, or None."""
        from scipy.optimize import brentq

        grid = np.linspace(*self.cte.range_rad, PRELOAD_GRID_POINTS)
        k = self.unloaded_stiffness_Nmm_per_rad(grid) - stiffness_Nmm_per_rad
        crossings = np.flatnonzero(np.sign(k[:-1]) * np.sign(k[1:]) <= 0)
        if len(crossings) == 0:
            return None
        i = crossings[0]
        if k[i] == 0:
            return float(grid[i])
        return float(brentq(lambda s: self.unloaded_stiffness_Nmm_per_rad(s) - stiffness_Nmm_per_rad,
                            grid[i], grid[i + 1], xtol=1e-12))


#: scipy.optimize.brentq's defaults: relative tolerance and most iterations
_BRENTQ_RTOL = 4 * np.finfo(float).eps
_BRENTQ_ITERATIONS = 100


def _brentq_each(f, xa, xb, xtol: float):
    """The root in each bracket [xa[i], xb[i]] by scipy's brentq, the same operations in the same
    order as its C code (so the same roots bit for bit), all brackets at once: ``f(x, live)`` gives
    the function at ``x`` of the brackets ``live`` (indices). Returns the roots and a mask of the
    brackets that converged (the others: no sign change, NaN, or out of iterations)."""
    xpre, xcur = np.array(xa, dtype=float), np.array(xb, dtype=float)
    n = len(xpre)
    everyone = np.arange(n)
    fpre, fcur = f(xpre, everyone), f(xcur, everyone)
    root = np.zeros(n)
    converged = np.zeros(n, dtype=bool)
    at_a, at_b = fpre == 0, (fpre != 0) & (fcur == 0)
    root[at_a], root[at_b] = xpre[at_a], xcur[at_b]
    converged |= at_a | at_b
    live = everyone[~converged & (np.signbit(fpre) != np.signbit(fcur)) & ~np.isnan(fpre) & ~np.isnan(fcur)]
    xpre, xcur, fpre, fcur = xpre[live], xcur[live], fpre[live], fcur[live]
    xblk, fblk, spre, scur = (np.zeros(len(live)) for _ in range(4))
    for _ in range(_BRENTQ_ITERATIONS):
        if not len(live):
            break
        flip = (fpre != 0) & (fcur != 0) & (np.signbit(fpre) != np.signbit(fcur))
        xblk, fblk = np.where(flip, xpre, xblk), np.where(flip, fpre, fblk)
        step = xcur - xpre
        spre, scur = np.where(flip, step, spre), np.where(flip, step, scur)
        swap = np.abs(fblk) < np.abs(fcur)
        xpre, xcur, xblk = np.where(swap, xcur, xpre), np.where(swap, xblk, xcur), np.where(swap, xcur, xblk)
        fpre, fcur, fblk = np.where(swap, fcur, fpre), np.where(swap, fblk, fcur), np.where(swap, fcur, fblk)
        delta = (xtol + _BRENTQ_RTOL * np.abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        done = (fcur == 0) | (np.abs(sbis) < delta)
        root[live[done]] = xcur[done]
        converged[live[done]] = True
        keep = ~done
        live, xpre, xcur, xblk, fpre, fcur, fblk, spre, scur, delta, sbis = (
            a[keep] for a in (live, xpre, xcur, xblk, fpre, fcur, fblk, spre, scur, delta, sbis))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            interpolated = -fcur * (xcur - xpre) / (fcur - fpre)
            dpre = (fpre - fcur) / (xpre - xcur)
            dblk = (fblk - fcur) / (xblk - xcur)
            extrapolated = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        stry = np.where(xpre == xblk, interpolated, extrapolated)
        a, b = np.abs(spre), 3 * np.abs(sbis) - delta
        short = (np.abs(spre) > delta) & (np.abs(fcur) < np.abs(fpre)) & (2 * np.abs(stry) < np.where(a < b, a, b))
        spre, scur = np.where(short, scur, sbis), np.where(short, stry, sbis)
        xpre, fpre = xcur, fcur
        xcur = np.where(np.abs(scur) > delta, xcur + scur, xcur + np.where(sbis > 0, delta, -delta))
        fcur = f(xcur, live)
        valid = ~np.isnan(fcur)
        if not valid.all():
            live, xpre, xcur, xblk, fpre, fcur, fblk, spre, scur = (
                a[valid] for a in (live, xpre, xcur, xblk, fpre, fcur, fblk, spre, scur))
    return root, converged
