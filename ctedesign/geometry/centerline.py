"""Beam centre line: a natural cubic spline through polar control points.

Convention (DESIGN.md, reproduces seed 000 Table 2): control points ``(r_mm, phi_rad)`` are turned
into Cartesian x-y, the spline is parametrised by cumulative chord length ``u`` (mm) and is natural
(zero second derivative) at both ends. Arc length ``s`` (mm) is measured from the first point.
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

#: samples per chord-length unit used to tabulate arc length and curvature (1/mm)
_TABLE_SAMPLES_PER_MM = 40
_TABLE_MIN_SAMPLES = 2001
#: points per chord at which chordal_parameters measures the spline's deviation from the chord
_CHORD_PROBES = 15
#: a tiny slope added to the chordal measure, which keeps it strictly increasing where the curvature
#: is zero (a straight centre line is then one chord, not two copies of its end)
STRAIGHT_MEASURE = 1e-9


def polar_to_xy(points_polar) -> np.ndarray:
    """Convert ``[[r_mm, phi_rad], ...]`` into an ``(n, 2)`` array of x, y (mm)."""
    pts = np.asarray(points_polar, dtype=float)
    return np.column_stack((pts[:, 0] * np.cos(pts[:, 1]), pts[:, 0] * np.sin(pts[:, 1])))


def rotation_matrix(angle_rad: float) -> np.ndarray:
    """2x2 matrix turning vectors counter-clockwise by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


class NaturalCubicSpline:
    """Interpolating cubic spline with zero second derivative at both ends, through points ``y``
    (n, d) at increasing ``x`` (n,); what ``scipy.interpolate.CubicSpline(x, y, bc_type="natural")``
    gives (to round-off, see the tests), in numpy alone: scipy.interpolate costs more to import
    than a whole curve takes to compute. Outside [x0, xn] the end pieces are extended."""

    def __init__(self, x, y):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        h = np.diff(x)
        slope = np.diff(y, axis=0) / h[:, None]
        second = np.zeros_like(y)  # second derivative at the points; 0 at both ends
        if len(x) > 2:
            inner = len(x) - 2
            system = np.zeros((inner, inner))
            index = np.arange(inner)
            system[index, index] = 2.0 * (h[:-1] + h[1:])
            system[index[1:], index[:-1]] = h[1:-1]
            system[index[:-1], index[1:]] = h[1:-1]
            second[1:-1] = np.linalg.solve(system, 6.0 * np.diff(slope, axis=0))
        self.x = x
        # per piece, in powers of (x - x_i): y_i + b t + c t^2 + d t^3
        self._coefficients = np.stack((
            y[:-1],
            slope - h[:, None] * (2.0 * second[:-1] + second[1:]) / 6.0,
            0.5 * second[:-1],
            np.diff(second, axis=0) / (6.0 * h[:, None]),
        ))

    def __call__(self, x, nu: int = 0) -> np.ndarray:
        """Value (nu = 0) or derivative of order nu = 1, 2 at ``x``; shape x.shape + (d,)."""
        x = np.asarray(x, dtype=float)
        piece = np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, len(self.x) - 2)
        t = (x - self.x[piece])[..., None]
        a, b, c, d = np.take(self._coefficients, piece, axis=1)
        if nu == 0:
            return a + t * (b + t * (c + t * d))
        if nu == 1:
            return b + t * (2.0 * c + t * 3.0 * d)
        if nu == 2:
            return 2.0 * c + t * 6.0 * d
        raise ValueError(f"derivative order {nu} is not 0, 1 or 2")


@dataclass(frozen=True)
class CenterLine:
    """Cubic-spline centre line of one beam.

    Attributes:
        control_points: ``((r_mm, phi_rad), ...)``, first on the inner ring, last on the outer ring.
    """

    control_points: tuple[tuple[float, float], ...]

    @cached_property
    def control_xy(self) -> np.ndarray:
        """Control points in Cartesian coordinates, shape (n, 2), mm."""
        return polar_to_xy(self.control_points)

    @cached_property
    def knots(self) -> np.ndarray:
        """Cumulative chord length at each control point (mm)."""
        chords = np.linalg.norm(np.diff(self.control_xy, axis=0), axis=1)
        return np.concatenate(([0.0], np.cumsum(chords)))

    @cached_property
    def spline(self) -> NaturalCubicSpline:
        return NaturalCubicSpline(self.knots, self.control_xy)

    @property
    def parameter_length(self) -> float:
        """Total chord length of the control polygon (mm): the spline parameter runs 0..this."""
        return float(self.knots[-1])

    @cached_property
    def _table(self) -> dict[str, np.ndarray]:
        """Dense tabulation of parameter, arc length, signed curvature and turning angle."""
        count = max(_TABLE_MIN_SAMPLES, int(self.parameter_length * _TABLE_SAMPLES_PER_MM) + 1)
        u = np.linspace(0.0, self.parameter_length, count)
        d1 = self.spline(u, 1)
        d2 = self.spline(u, 2)
        speed = np.hypot(d1[:, 0], d1[:, 1])
        curvature = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
        du = np.diff(u)
        arc = np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * du)))
        turn_rate = np.abs(curvature) * speed
        turning = np.concatenate(([0.0], np.cumsum(0.5 * (turn_rate[1:] + turn_rate[:-1]) * du)))
        return {"u": u, "arc": arc, "curvature": curvature, "turning": turning}

    @property
    def length_mm(self) -> float:
        """Arc length of the centre line (mm)."""
        return float(self._table["arc"][-1])

    def point(self, u) -> np.ndarray:
        """Position (mm) at chord parameter ``u`` (mm); shape (..., 2)."""
        return self.spline(u)

    def tangent(self, u) -> np.ndarray:
        """Unit tangent at ``u``; shape (..., 2)."""
        d1 = self.spline(u, 1)
        return d1 / np.linalg.norm(d1, axis=-1, keepdims=True)

    def curvature(self, u) -> np.ndarray:
        """Signed curvature (1/mm) at ``u``; positive turns counter-clockwise."""
        d1 = self.spline(u, 1)
        d2 = self.spline(u, 2)
        return (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / np.linalg.norm(d1, axis=-1) ** 3

    def arc_length(self, u) -> np.ndarray:
        """Arc length (mm) from the start to parameter ``u``."""
        return np.interp(u, self._table["u"], self._table["arc"])

    def parameter_at_arc(self, s) -> np.ndarray:
        """Chord parameter ``u`` (mm) where the arc length equals ``s`` (mm)."""
        return np.interp(s, self._table["arc"], self._table["u"])

    def graded_parameters(self, elements: int, bend_weight_mm: float,
                          arc_range_mm: tuple[float, float] | None = None) -> np.ndarray:
        """Parameters of ``elements + 1`` nodes, equally spaced in ``s + bend_weight_mm * turning``,
        over the whole line or the arc-length range ``arc_range_mm`` (mm).

        With ``bend_weight_mm = 0`` the nodes are equally spaced in arc length; a positive weight
        puts more of them where the centre line turns fast (the tight bend near p3 of Table 2).
        """
        table = self._table
        measure = table["arc"] + bend_weight_mm * table["turning"]
        if arc_range_mm is None:
            start, end = 0.0, measure[-1]
        else:
            start, end = np.interp(arc_range_mm, table["arc"], measure)
        targets = np.linspace(start, end, elements + 1)
        return np.interp(targets, measure, table["u"])

    def chordal_parameters(self, tolerance_mm: float) -> np.ndarray:
        """Parameters ``u`` (mm) of polyline vertices whose chords stay within ``tolerance_mm`` (mm)
        of the spline. A chord of length l on a curve of curvature k deviates by about k l^2 / 8, so
        the vertices start equally spaced in the integral of sqrt(|k| / (8 tolerance)); chords that
        still deviate more (curvature varying along them) are halved until none does."""
        table = self._table
        density = np.sqrt(np.abs(table["curvature"]) / (8.0 * tolerance_mm))
        measure = np.concatenate(
            ([0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(table["arc"]))))
        # strictly increasing, so that a straight stretch (zero curvature) still maps back to u
        measure += STRAIGHT_MEASURE * table["arc"] / table["arc"][-1]
        count = max(1, int(np.ceil(measure[-1])))
        u = np.interp(np.linspace(0.0, measure[-1], count + 1), measure, table["u"])
        probe = np.linspace(0.0, 1.0, _CHORD_PROBES + 2)[1:-1]
        while True:
            start, end = self.point(u[:-1]), self.point(u[1:])
            inner = self.point(u[:-1, None] + probe * np.diff(u)[:, None])  # (chords, probes, 2)
            chord = end - start
            cross = chord[:, None, 0] * (inner[..., 1] - start[:, None, 1]) - chord[:, None, 1] * (
                inner[..., 0] - start[:, None, 0])
            deviation = np.abs(cross).max(axis=1) / np.linalg.norm(chord, axis=1)
            split = deviation > tolerance_mm
            if not np.any(split):
                return u
            u = np.sort(np.concatenate((u, 0.5 * (u[:-1] + u[1:])[split])))

    def samples(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``count`` points equally spaced in arc length: (points (count, 2) mm, arc lengths mm)."""
        s = np.linspace(0.0, self.length_mm, count)
        return self.point(self.parameter_at_arc(s)), s

    def min_bend_radius(self) -> tuple[float, float]:
        """Smallest radius of curvature (mm) and the arc length (mm) where it occurs."""
        table = self._table
        k = np.abs(table["curvature"])
        i = int(np.argmax(k))
        return (float(1.0 / k[i]) if k[i] > 0 else float("inf")), float(table["arc"][i])
