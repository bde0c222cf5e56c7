"""Smooth references with analytic time derivatives (orders 0..MAX_ORDER).

Every reference is a callable ``r(t) -> np.ndarray`` of shape (MAX_ORDER + 1,): the value and its
first MAX_ORDER derivatives at time t (s). The dynamic feedback linearisation needs the fourth
derivative of the position reference, so steps are blended with a degree-9 polynomial whose first
four derivatives vanish at both ends (C^4), and sines start from rest under the same blend.
"""

import math
from dataclasses import dataclass

import numpy as np

from .errors import StudyError

MAX_ORDER = 4
#: s(x) = 126 x^5 - 420 x^6 + 540 x^7 - 315 x^8 + 70 x^9: 0 -> 1 with derivatives 1..4 zero at both ends
_BLEND = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
_BLEND_DERIVATIVES = [_BLEND.deriv(n) for n in range(MAX_ORDER + 1)]


def blend(t: float, start_s: float, duration_s: float) -> np.ndarray:
    """The C^4 blend from 0 to 1 over [start, start + duration] and its derivatives (1/s^n)."""
    out = np.zeros(MAX_ORDER + 1)
    x = (t - start_s) / duration_s
    if x >= 1.0:
        out[0] = 1.0
    elif x > 0.0:
        out[:] = [p(x) / duration_s**n for n, p in enumerate(_BLEND_DERIVATIVES)]
    return out


@dataclass(frozen=True)
class SmoothSteps:
    """``initial`` then a step to each ``(time_s, value)`` of ``steps``, blended over ``transition_s``."""

    initial: float
    steps: tuple[tuple[float, float], ...] = ()
    transition_s: float = 0.5

    def __post_init__(self):
        if not self.transition_s > 0:
            raise StudyError(f"reference transition must be positive, got {self.transition_s} s")
        times = [t for t, _ in self.steps]
        if times != sorted(times) or any(b - a < self.transition_s for a, b in zip(times, times[1:])):
            raise StudyError("reference steps must be in time order and at least one transition apart")

    def __call__(self, t: float) -> np.ndarray:
        out = np.zeros(MAX_ORDER + 1)
        out[0] = self.initial
        previous = self.initial
        for start, value in self.steps:
            if t <= start:
                break
            out += (value - previous) * blend(t, start, self.transition_s)
            previous = value
        return out


@dataclass(frozen=True)
class SmoothSine:
    """offset + amplitude * w(t) * sin(2 pi f t): the envelope w blends from 0 to 1 over
    ``ramp_s`` starting at ``start_s``, so the motion starts from rest."""

    offset: float
    amplitude: float
    frequency_Hz: float
    start_s: float = 0.0
    ramp_s: float = 1.0

    def __post_init__(self):
        if not (self.frequency_Hz > 0 and self.ramp_s > 0):
            raise StudyError(f"sine reference needs frequency > 0 and ramp > 0, got {self.frequency_Hz} Hz, {self.ramp_s} s")

    def __call__(self, t: float) -> np.ndarray:
        omega = 2.0 * math.pi * self.frequency_Hz
        phase = omega * (t - self.start_s)
        sine = np.array([math.sin(phase + n * math.pi / 2) * omega**n for n in range(MAX_ORDER + 1)])
        envelope = blend(t, self.start_s, self.ramp_s)
        out = np.zeros(MAX_ORDER + 1)
        for n in range(MAX_ORDER + 1):  # Leibniz rule for the product envelope * sine
            out[n] = sum(math.comb(n, j) * envelope[j] * sine[n - j] for j in range(n + 1))
        out *= self.amplitude
        out[0] += self.offset
        return out
