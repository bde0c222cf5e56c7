"""Pole placement for the chains of integrators left by feedback linearisation (eqs 41-42, 63)."""

import numpy as np

from ..errors import StudyError


def hurwitz_gains(poles) -> np.ndarray:
    """Gains K_0..K_{n-1} with lambda^n + K_{n-1} lambda^{n-1} + ... + K_0 = prod(lambda - p_i).

    ``poles`` (rad/s) must have negative real parts and come in conjugate pairs.
    """
    poles = np.atleast_1d(np.asarray(poles, dtype=complex))
    if poles.size == 0 or not np.all(poles.real < 0):
        raise StudyError(f"controller poles must have negative real parts, got {poles.tolist()}")
    coefficients = np.poly(poles)  # highest power first, leading 1
    if np.abs(coefficients.imag).max() > 1e-9 * np.abs(coefficients).max():
        raise StudyError("complex controller poles must come in conjugate pairs")
    return coefficients.real[:0:-1].copy()


def closed_loop_matrix(gains) -> np.ndarray:
    """Companion matrix of the error e of a chain of n integrators under v = -K e: de/dt = M e."""
    gains = np.asarray(gains, dtype=float)
    n = len(gains)
    matrix = np.eye(n, k=1)
    matrix[-1, :] = -gains
    return matrix


def chain_bandwidth_factor(order: int) -> float:
    """-3 dB bandwidth of n poles at -w, (w / (s + w))^n, as a fraction of w: sqrt(2^(1/n) - 1)."""
    if isinstance(order, bool) or not isinstance(order, int) or order < 1:
        raise StudyError(f"a chain's order must be a whole number >= 1, got {order!r}")
    return float(np.sqrt(2.0 ** (1.0 / order) - 1.0))


def equal_bandwidth_pole(pole_rad_per_s: float, order: int, reference_order: int) -> float:
    """The repeated pole (rad/s) that gives a chain of ``order`` integrators the -3 dB bandwidth of
    ``reference_order`` poles at ``pole_rad_per_s``: the order-4 chain of cases a and c needs
    poles 1.172x further out than the order-3 chain of case b."""
    return pole_rad_per_s * chain_bandwidth_factor(reference_order) / chain_bandwidth_factor(order)
