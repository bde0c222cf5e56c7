"""Measured springs beside the model: the measured torque as a smooth polynomial (with the viscous
terms of a loop taken out), the data's own scatter, and the joint that two measured springs make
(``validate --measured``). Pure functions, no printing.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import StudyError
from .measurement import RANGE_TOLERANCE_RAD, Measurement

#: degree of the polynomial through the measured points for their stiffness (validate --measured)
MEASURED_DEGREE = 4
#: degree in the angle of the viscous coefficient of a measured loop (rate * angle^k terms)
VISCOUS_DEGREE = 2


def measured_characteristic(measurement: Measurement, curve, direction: int | None = None):
    """The measured spring as a :class:`~ctedesign.elbow.joint.CTECharacteristic`: a degree
    :data:`MEASURED_DEGREE` polynomial in the angle through the measured torque (with a constant
    for a load-cell offset and, for a dynamic run, viscous terms rate * (b0 + b1 angle + b2 angle^2)
    that take the loop's damping out), torque and stiffness from it; the stress, which the rig does not measure, from
    the simulated ``curve``. ``direction``: working direction (default the curve's stiffening one)."""
    from ..mechanics.fitting import stiffening_direction
    from ..elbow.joint import CTECharacteristic

    direction = stiffening_direction(curve) if direction is None else direction
    polynomial = measured_polynomial(measurement)
    slope = polynomial.deriv()
    simulated = CTECharacteristic.from_curve(curve, direction)
    ends = sorted(direction * np.array([measurement.angle_rad.min(), measurement.angle_rad.max()]))
    low, high = max(ends[0], simulated.range_rad[0]), min(ends[1], simulated.range_rad[1])
    if not low < high:
        raise StudyError(f"{measurement.source}: the measured angles do not overlap the simulated range")
    offset = polynomial(0.0)
    return CTECharacteristic(torque=lambda e: direction * (polynomial(direction * np.asarray(e)) - offset),
                             stiffness=lambda e: slope(direction * np.asarray(e)), stress=simulated.stress,
                             range_rad=(float(low), float(high)),
                             source=f"measured springs: degree-{MEASURED_DEGREE} fit of {Path(measurement.source).name}, "
                                    "stress from the model")


def measured_polynomial(measurement: Measurement) -> np.polynomial.Polynomial:
    """Elastic part of the measured torque (N*mm) as a polynomial in the angle (rad), see
    :func:`measured_characteristic`."""
    matrix = _smooth_columns(measurement)
    if measurement.points <= matrix.shape[1]:
        raise StudyError(f"{measurement.source}: {measurement.points} points are too few for the measured curve "
                         f"(a degree-{MEASURED_DEGREE} fit needs more than {matrix.shape[1]})")
    solution = _smooth_fit(matrix, measurement.torque_Nmm)[0]
    return np.polynomial.Polynomial(solution[:MEASURED_DEGREE + 1])


def data_scatter_Nmm(measurement: Measurement) -> float | None:
    """The data's own scatter (N*mm): RMS deviation from the smooth curve of :func:`measured_polynomial`
    (for a loop with its viscous terms), with the degrees of freedom it leaves; None when the points
    are too few to tell (at most twice the curve's coefficients)."""
    matrix = _smooth_columns(measurement)
    solution, rank = _smooth_fit(matrix, measurement.torque_Nmm)
    if measurement.points <= 2 * rank:
        return None
    deviation = measurement.torque_Nmm - matrix @ solution
    return float(math.sqrt(np.sum(deviation**2) / (measurement.points - rank)))


def _smooth_columns(measurement: Measurement) -> np.ndarray:
    """Columns angle^k (k <= MEASURED_DEGREE) and, for a loop, rate * angle^k (k <= VISCOUS_DEGREE)."""
    angle = measurement.angle_rad
    columns = [angle**k for k in range(MEASURED_DEGREE + 1)]
    if measurement.dynamic:  # Kelvin-Voigt: viscous torque ~ tau_d k(angle) rate, k varying with the angle
        rate = measurement.sine().rate_rad_per_s(measurement.time_s)
        columns += [rate * angle**k for k in range(VISCOUS_DEGREE + 1)]
    return np.column_stack(columns)


def _smooth_fit(matrix: np.ndarray, torque: np.ndarray) -> tuple[np.ndarray, int]:
    """Least-squares coefficients of ``matrix``'s columns (scaled for conditioning) and their rank."""
    scale = np.abs(matrix).max(axis=0)
    scale[scale == 0] = 1.0
    solution, _, rank, _ = np.linalg.lstsq(matrix / scale, torque, rcond=None)
    return solution / scale, int(rank)


@dataclass
class MeasuredComparison:
    """The measured spring beside the model: torque differences at the measured angles and the
    joint stiffness range the measured springs give (``validation``, when the study has requirements)."""

    measurement: Measurement
    model_minus_measured_rms_Nmm: float
    characteristic: object
    unloaded_stiffness_range_Nmm_per_rad: tuple[float, float]
    validation: object | None

    @property
    def fraction_of_peak(self) -> float:
        return self.model_minus_measured_rms_Nmm / self.measurement.peak_torque_Nmm

    def to_dict(self) -> dict:
        m = self.measurement
        reachable = self.validation.reachable_stiffness_Nmm_per_rad if self.validation else None
        return {"measurement": m.source, "kind": "dynamic" if m.dynamic else "static", "points": m.points,
                "angle_range_deg": [math.degrees(m.angle_rad.min()), math.degrees(m.angle_rad.max())],
                "peak_torque_Nmm": m.peak_torque_Nmm,
                "model_minus_measured_rms_Nmm": self.model_minus_measured_rms_Nmm,
                "model_minus_measured_fraction_of_peak": self.fraction_of_peak,
                "unloaded_stiffness_range_Nmm_per_rad": list(self.unloaded_stiffness_range_Nmm_per_rad),
                "reachable_stiffness_Nmm_per_rad": None if reachable is None else list(reachable),
                "validation": None if self.validation is None else self.validation.to_dict()}


def compare_measured(study, curve, measurement: Measurement, direction: int | None = None) -> MeasuredComparison:
    """The model's ``curve`` against the measured spring (static data as measured, a loop through its
    elastic part) and the joint of two measured springs, checked like ``validate`` checks the model."""
    from ..elbow.joint import PRELOAD_GRID_POINTS
    from ..elbow.validation import validate_joint

    characteristic = measured_characteristic(measurement, curve, direction)
    angle = measurement.angle_rad
    low, high = study.analysis.min_angle_rad, study.analysis.max_angle_rad
    inside = (angle >= low - RANGE_TOLERANCE_RAD) & (angle <= high + RANGE_TOLERANCE_RAD)
    if not np.any(inside):
        raise StudyError(f"{measurement.source}: no measured angle inside the study's analysis range")
    measured = measured_polynomial(measurement)(angle) if measurement.dynamic else measurement.torque_Nmm
    model = CubicSpline(curve.angle_rad, curve.torque_Nmm)(angle[inside])
    rms = float(np.sqrt(np.mean((model - measured[inside]) ** 2)))
    grid = np.linspace(*characteristic.range_rad, PRELOAD_GRID_POINTS)
    stiffness = 2.0 * characteristic.stiffness(grid)
    validation = (validate_joint(characteristic, study.material, study.requirements)
                  if study.requirements is not None else None)
    return MeasuredComparison(measurement, rms, characteristic, (float(stiffness.min()), float(stiffness.max())),
                              validation)

