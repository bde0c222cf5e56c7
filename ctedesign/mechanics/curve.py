"""The beam model's results: one beam's equilibrium at one hub angle (:class:`BeamState`) and the torque,
stiffness and stress of a CTE against hub rotation (:class:`TorqueCurve`).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry.centerline import rotation_matrix
from .validity import BeamValidity


@dataclass(frozen=True)
class BeamState:
    """Equilibrium of one beam at one hub angle."""

    angle_rad: float
    torque_Nmm: float
    node_moment_Nmm: np.ndarray
    node_axial_force_N: np.ndarray
    node_stress_MPa: np.ndarray
    strain_energy_Nmm: float
    node_positions_mm: np.ndarray


@dataclass
class TorqueCurve:
    """Torque, stiffness and stress of a CTE against hub rotation; arrays ascending in angle.

    Failed points (no convergence) are kept with ``converged`` False and NaN values.
    ``tangent_stiffness_per_beam_Nmm_per_rad``: dT/dtheta of one beam at each output angle from the
    model itself (:meth:`BeamModel.tangent_snapshots`), NaN where it could not be solved.
    """

    angle_rad: np.ndarray
    torque_per_beam_Nmm: np.ndarray
    max_stress_MPa: np.ndarray
    max_stress_arc_mm: np.ndarray
    strain_energy_per_beam_Nmm: np.ndarray
    converged: np.ndarray
    beams: int
    stress_limit_MPa: float
    elements: int
    failures: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    #: where each angle's peak stress sits: "root", "bend", "span" (None: failed or unstressed)
    max_stress_feature: list[str | None] = field(default_factory=list)
    stress_model: str = "curved_beam"
    root_model: str = "elastic"
    section_model: str = "wide_strip"
    #: fillet radius (mm) of the roots the stress concentration was taken for (0: none given)
    root_fillet_mm: float = 0.0
    #: whether the design lies in the beam model's validity domain, with the numbers
    validity: BeamValidity | None = None
    #: largest axial (membrane) strain |N| / EA along the beam at each angle (NaN: failed)
    max_axial_strain: np.ndarray | None = None
    tangent_stiffness_per_beam_Nmm_per_rad: np.ndarray | None = None
    #: clearance (mm) between a deformed beam's faces and its neighbour's at each angle (negative:
    #: they overlap; NaN: failed; inf: one beam), see :func:`neighbour_gap_mm`
    neighbour_gap_mm: np.ndarray | None = None

    @property
    def torque_Nmm(self) -> np.ndarray:
        """Spring torque: N times the beam torque (N*mm)."""
        return self.beams * self.torque_per_beam_Nmm

    @property
    def strain_energy_Nmm(self) -> np.ndarray:
        """Spring strain energy (N*mm)."""
        return self.beams * self.strain_energy_per_beam_Nmm

    @property
    def stiffness_Nmm_per_rad(self) -> np.ndarray:
        """Tangent stiffness dT/dtheta of the spring (N*mm/rad) at each output angle: the model's own
        (a central difference of half step :data:`TANGENT_STEP_RAD` about the solved state, the same
        for any output step); where that is missing, second-order finite differences over the
        converged output points (NaN where a neighbour failed)."""
        stiffness = np.full_like(self.torque_per_beam_Nmm, np.nan)
        ok = np.flatnonzero(self.converged)
        if len(ok) >= 3:
            # contiguous converged runs only: a failed point must not be differenced across
            for run in np.split(ok, np.flatnonzero(np.diff(ok) > 1) + 1):
                if len(run) >= 3:
                    stiffness[run] = np.gradient(self.torque_Nmm[run], self.angle_rad[run], edge_order=2)
        if self.tangent_stiffness_per_beam_Nmm_per_rad is not None:
            tangent = self.beams * self.tangent_stiffness_per_beam_Nmm_per_rad
            stiffness = np.where(np.isfinite(tangent), tangent, stiffness)
        return stiffness

    @property
    def all_converged(self) -> bool:
        return bool(np.all(self.converged))

    def at(self, angle_rad: float) -> int:
        """Index of the output angle closest to ``angle_rad``."""
        return int(np.argmin(np.abs(self.angle_rad - angle_rad)))

    def touching_angles_rad(self) -> tuple[float | None, float | None]:
        """The hub angles (rad), clockwise and counterclockwise, nearest 0 at which the deformed
        beams touch their neighbours (None: not within the range). The model has no contact: past
        them the curve is not physical."""
        if self.neighbour_gap_mm is None:
            return None, None
        touching = np.flatnonzero(self.neighbour_gap_mm <= 0)
        below, above = touching[self.angle_rad[touching] < 0], touching[self.angle_rad[touching] >= 0]
        return (float(self.angle_rad[below.max()]) if len(below) else None,
                float(self.angle_rad[above.min()]) if len(above) else None)

    def peak_stress_MPa(self) -> float:
        """Largest peak stress over the converged range (MPa)."""
        return float(np.nanmax(self.max_stress_MPa)) if np.any(self.converged) else float("nan")

    def to_dict(self) -> dict:
        """Plain-Python view with unit-suffixed keys; NaN becomes None (JSON null)."""

        def clean(values):
            return [None if not np.isfinite(v) else float(v) for v in values]

        return {
            "angle_rad": clean(self.angle_rad),
            "angle_deg": clean(np.degrees(self.angle_rad)),
            "torque_Nmm": clean(self.torque_Nmm),
            "torque_per_beam_Nmm": clean(self.torque_per_beam_Nmm),
            "stiffness_Nmm_per_rad": clean(self.stiffness_Nmm_per_rad),
            "max_stress_MPa": clean(self.max_stress_MPa),
            "max_stress_arc_mm": clean(self.max_stress_arc_mm),
            "max_stress_feature": list(self.max_stress_feature),
            "strain_energy_Nmm": clean(self.strain_energy_Nmm),
            "converged": [bool(c) for c in self.converged],
            "stress_limit_MPa": self.stress_limit_MPa,
            "stress_model": self.stress_model,
            "root_model": self.root_model,
            "section_model": self.section_model,
            "root_fillet_mm": self.root_fillet_mm,
            "validity": None if self.validity is None else self.validity.to_dict(),
            "max_axial_strain": None if self.max_axial_strain is None else clean(self.max_axial_strain),
            "neighbour_gap_mm": None if self.neighbour_gap_mm is None else clean(self.neighbour_gap_mm),
            "beams": self.beams,
            "elements": self.elements,
            "failures": list(self.failures),
            "warnings": list(self.warnings),
        }


def neighbour_gap_mm(positions_mm: np.ndarray, beams: int, thickness_mm: float) -> np.ndarray:
    """Clearance (mm) between neighbouring deformed beams at k equilibria: the smallest distance
    between beam 0's centre-line polyline (k, n, 2) and the same turned by 2 pi / beams about the
    centre (every beam deforms alike), less H; negative where the faces overlap. The polyline runs
    through the beam nodes, so the figure is as fine as the beam mesh."""
    positions = np.asarray(positions_mm, float)
    if beams < 2:
        return np.full(len(positions), np.inf)
    neighbour = positions @ rotation_matrix(2.0 * math.pi / beams).T
    gaps = np.empty(len(positions))
    for k, (points, other) in enumerate(zip(positions, neighbour)):
        gaps[k] = min(_polyline_distance_mm(points, other), _polyline_distance_mm(other, points))
    return gaps - thickness_mm


def _polyline_distance_mm(points: np.ndarray, polyline: np.ndarray) -> float:
    """Smallest distance (mm) from ``points`` (n, 2) to the segments of ``polyline`` (m, 2)."""
    start, along = polyline[:-1], np.diff(polyline, axis=0)
    offset = points[:, None, :] - start[None, :, :]
    fraction = np.clip(np.sum(offset * along, axis=2) / np.maximum(np.sum(along**2, axis=1), 1e-300), 0.0, 1.0)
    return float(np.sqrt(np.min(np.sum((offset - fraction[..., None] * along) ** 2, axis=2))))

