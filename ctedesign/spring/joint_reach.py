"""The joint's reach: the unloaded stiffness range the motors can set on two CTEs of a study, and
whether a single calibration parameter brings it to the measured range of seed 000 Table 1
(``calibrate --joint-range``). Pure functions, no printing.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import StudyError
from .calibration import _bounds, _finite, _with

#: the measured joint stiffness range of seed 000 Table 1 (N*mm/rad)
TABLE1_STIFFNESS_RANGE_NMM_PER_RAD = (2417.0, 15830.0)
#: the CTE curve of a joint check is simulated out to +-this (deg): wide enough that the motors,
#: not the simulated range, bound the preload of a soft spring
JOINT_SPAN_DEG = 60.0
#: E factors and thickness points scanned for a single-parameter calibration of the joint range
JOINT_E_FACTORS = tuple(np.geomspace(0.1, 2.0, 25))
JOINT_THICKNESS_POINTS = 13


@dataclass(frozen=True)
class JointReach:
    """Unloaded joint stiffness k = 2 psi'(sigma) over the symmetric preloads sigma the motors can set
    (|psi(sigma)| <= motor limit; with ``stress_limited`` also peak stress <= limit); N*mm/rad, deg."""

    values: dict
    low_Nmm_per_rad: float
    high_Nmm_per_rad: float
    preload_deg: tuple[float, float]
    span_deg: tuple[float, float]
    stress_limited: bool

    @property
    def ratio(self) -> float:
        return self.high_Nmm_per_rad / self.low_Nmm_per_rad

    def to_dict(self) -> dict:
        """Plain values; None where no preload is allowed."""
        return {"values": self.values,
                "stiffness_Nmm_per_rad": [_finite(self.low_Nmm_per_rad), _finite(self.high_Nmm_per_rad)],
                "ratio": _finite(self.ratio), "preload_deg": [_finite(v) for v in self.preload_deg],
                "simulated_span_deg": list(self.span_deg), "stress_limited": self.stress_limited}


def motor_limit_Nmm(study) -> tuple[float, str]:
    """Torque one motor can hold on its CTE (N*mm): the [elbow] motors through their gears, else
    requirements.motor_torque_limit_Nmm."""
    if study.elbow is not None:
        return study.elbow.motor_torque_limit_Nmm, "[elbow] motor rated torque x gear ratio x efficiency"
    if study.requirements is not None and study.requirements.motor_torque_limit_Nmm is not None:
        return study.requirements.motor_torque_limit_Nmm, "requirements.motor_torque_limit_Nmm"
    raise StudyError("the joint check needs the motors' torque: an [elbow] table or "
                     "requirements.motor_torque_limit_Nmm")


def joint_reach(study, values: dict | None = None, span_deg: float = JOINT_SPAN_DEG,
                limit_Nmm: float | None = None) -> tuple[JointReach, JointReach]:
    """(motors only, motors and stress limit) reach of the joint of two CTEs of ``study`` with the
    calibration ``values`` (parameter name -> value) applied; the curve is simulated to +-``span_deg``.
    ``limit_Nmm``: the motor torque limit (default :func:`motor_limit_Nmm`; ``math.inf``: none)."""
    from ..elbow.joint import PRELOAD_GRID_POINTS, CTECharacteristic

    values = dict(values or {})
    candidate = _with(study, values).replace_analysis(max_angle_rad=math.radians(span_deg),
                                                      min_angle_rad=-math.radians(span_deg))
    limit = motor_limit_Nmm(study)[0] if limit_Nmm is None else limit_Nmm
    factor = study.requirements.stress_safety_factor if study.requirements is not None else 1.0
    allowed_stress = candidate.material.stress_limit_MPa / factor
    curve = candidate.torque_curve()
    cte = CTECharacteristic.from_curve(curve)
    # the converged run around 0 only (a failed far end leaves the rest usable)
    preload = np.linspace(*cte.range_rad, 4 * PRELOAD_GRID_POINTS)
    stiffness = 2.0 * cte.stiffness(preload)
    motors = np.abs(cte.torque(preload)) <= limit
    out = []
    for stress_limited in (False, True):
        ok = motors & (cte.stress(preload) <= allowed_stress) if stress_limited else motors
        ok &= _contiguous_around_zero(ok, preload)
        if not np.any(ok):
            out.append(JointReach(values, math.nan, math.nan, (math.nan, math.nan),
                                  tuple(math.degrees(v) for v in cte.range_rad), stress_limited))
            continue
        out.append(JointReach(values, float(stiffness[ok].min()), float(stiffness[ok].max()),
                              (float(math.degrees(preload[ok].min())), float(math.degrees(preload[ok].max()))),
                              tuple(float(math.degrees(v)) for v in cte.range_rad), stress_limited))
    return out[0], out[1]


def _contiguous_around_zero(ok: np.ndarray, preload: np.ndarray) -> np.ndarray:
    """The run of allowed preloads that contains (or starts nearest) zero: a motor reaches a preload
    by turning through every smaller one."""
    zero = int(np.argmin(np.abs(preload)))
    keep = np.zeros_like(ok)
    if not ok[zero]:
        return keep
    low = zero
    while low > 0 and ok[low - 1]:
        low -= 1
    high = zero
    while high < len(ok) - 1 and ok[high + 1]:
        high += 1
    keep[low:high + 1] = True
    return keep


def table1_check(study, target=TABLE1_STIFFNESS_RANGE_NMM_PER_RAD, progress=None, e_factors=JOINT_E_FACTORS,
                 thickness_points: int = JOINT_THICKNESS_POINTS) -> dict:
    """Can a single calibration parameter bring the joint's reach to the measured ``target`` range?

    For E (scaled 0.1 to 2 times) and the thickness (its valid range), the reach over the preloads the
    motors can set, motors only and with the stress limit; the value that matches each end of the
    target and the other end there; the largest max/min ratio any value reaches against the target's."""
    limit, limit_source = motor_limit_Nmm(study)
    simulated = joint_reach(study)
    unlimited = joint_reach(study, limit_Nmm=math.inf)
    scans = {}
    h0 = study.cte.thickness_mm
    h_low, h_high = _bounds(study, "thickness_mm", h0)
    grids = {"E_MPa": [study.material.E_MPa * f for f in e_factors],
             "thickness_mm": list(np.linspace(h_low, h_high, thickness_points))}
    done = 0
    for name, grid in grids.items():
        rows = []
        for value in grid:
            rows.append(joint_reach(study, {name: float(value)}))
            done += 1
            if progress:
                progress(done)
        scans[name] = rows
    labels = ("motors only", "motors and stress limit")
    findings = {}
    for name, rows in scans.items():
        grid = grids[name]
        finding = {"scan": [{"value": float(v), **{label: r[i].to_dict() for i, label in enumerate(labels)}}
                            for v, r in zip(grid, rows)]}
        for i, label in enumerate(labels):
            reach = [r[i] for r in rows]
            finding[label] = {
                "largest_ratio": max((r.ratio for r in reach if math.isfinite(r.ratio)), default=None),
                "covers_target": [float(v) for v, r in zip(grid, reach)
                                  if r.low_Nmm_per_rad <= target[0] and r.high_Nmm_per_rad >= target[1]],
                "nearest_low_end": _nearest(grid, reach, "low_Nmm_per_rad", target[0]),
                "nearest_high_end": _nearest(grid, reach, "high_Nmm_per_rad", target[1]),
            }
        findings[name] = finding
    return {"target_Nmm_per_rad": list(target), "target_ratio": target[1] / target[0],
            "motor_limit_Nmm": limit, "motor_limit_source": limit_source, "span_deg": JOINT_SPAN_DEG,
            "study_values": {"E_MPa": study.material.E_MPa, "thickness_mm": h0},
            "simulated": {"motors only": simulated[0].to_dict(), "motors and stress limit": simulated[1].to_dict(),
                          "no motor limit": unlimited[0].to_dict()},
            "parameters": findings,
            "single_parameter_can": any(f[label]["covers_target"] for f in findings.values() for label in labels)}


def _nearest(grid, reach: list[JointReach], end: str, target: float) -> float | None:
    """The scanned value whose reach has its ``end`` nearest ``target`` (log distance)."""
    finite = [(v, r) for v, r in zip(grid, reach) if math.isfinite(getattr(r, end)) and getattr(r, end) > 0]
    if not finite:
        return None
    return float(min(finite, key=lambda item: abs(math.log(getattr(item[1], end) / target)))[0])

