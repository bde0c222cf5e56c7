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
