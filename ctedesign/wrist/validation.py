"""Pre-fabrication check of a VS-Wrist study against its ``[requirements]`` (seed 001, Sects. 6, 8.4-8.5).

The coupler stiffness is the smallest eigenvalue of K_u (N*mm/rad, the weakest direction of the
2 x 2 stiffness in u = (alpha_y, alpha_z)) at the unloaded equilibrium with the motors at the eq 22
references for a preload delta_ref (:func:`ctedesign.wrist.statics.stiffness_report`). The preload
command range is 0 .. the saturation preload, where the motor torque reaches its limit in the
neutral posture (Sect. 8.4; the lever end stop when that comes first). The checked postures are the
neutral one and, with ``tilt_range``, :data:`TILT_DIRECTIONS` postures on the circle of that tilt.

At each posture the "needed preloads" are those whose stiffness is the required low and high end:
delta_lo (0 when the zero-preload stiffness is already above the low end) and delta_hi (None when
the command range does not reach the high end there). Rows:
- lowest / highest coupler stiffness in the neutral posture at zero / saturation preload;
- lowest coupler stiffness over the tilt range (zero preload, the stiffest posture counts);
- motor torque at delta_hi over all postures (the torque at the saturation preload, and FAIL, where
  the high end is not reached);
- payload deflection at delta_lo (the softest needed setting) over all postures, when a limit is given;
- spring extension at delta_hi over all postures.
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import StudyError
from ..checks import Check, ValidationResult
from .kinematics import tilted_posture
from .statics import Wrist, saturation_preload, stiffness_report

#: postures checked on the circle of the required tilt (evenly spaced azimuths)
TILT_DIRECTIONS = 12
#: the preload reaching a required stiffness is found to this tolerance (rad)
PRELOAD_TOLERANCE_RAD = 1e-4


@dataclass(frozen=True)
class WristRequirements:
    """What the wrist must do. Stiffness N*mm/rad (smallest eigenvalue of K_u), angles rad, mass t.

    Attributes:
        stiffness_range_Nmm_per_rad: (low, high) coupler stiffness the preload must reach.
        tilt_range_rad: the checks hold for every posture tilted up to this from neutral (0: neutral only).
        payload_mass_t, payload_arm_mm: override the ``[load]`` payload (None: keep it).
        payload_deflection_max_rad: largest posture change under the payload at the softest needed
            setting, or None (no payload check).
        motor_torque_limit_Nmm: None: the transmission's limit.
    """

    stiffness_range_Nmm_per_rad: tuple[float, float] | None = None
    tilt_range_rad: float = 0.0
    payload_mass_t: float | None = None
    payload_arm_mm: float | None = None
    payload_deflection_max_rad: float | None = None
    motor_torque_limit_Nmm: float | None = None

    def __post_init__(self):
        if self.stiffness_range_Nmm_per_rad is None:
            raise StudyError("missing key requirements.stiffness_range_Nmm_per_rad (the coupler stiffness range "
                             "a wrist must reach, N*mm/rad)")
        lo, hi = self.stiffness_range_Nmm_per_rad
        if not 0 < lo <= hi:
            raise StudyError(f"requirements.stiffness_range_Nmm_per_rad must be 0 < low <= high, got [{lo}, {hi}] "
                             "N*mm/rad")
        if not 0 <= self.tilt_range_rad < math.pi / 2:
            raise StudyError(f"requirements.tilt_range must lie in [0, 90) deg, got "
                             f"{math.degrees(self.tilt_range_rad):g} deg")
        if self.payload_mass_t is not None and not self.payload_mass_t >= 0:
            raise StudyError(f"requirements.payload_mass_kg must be >= 0, got {self.payload_mass_t * 1e3:g} kg")
        if self.payload_deflection_max_rad is not None and not self.payload_deflection_max_rad > 0:
            raise StudyError("requirements.payload_deflection_max_deg must be positive")
        if self.motor_torque_limit_Nmm is not None and not self.motor_torque_limit_Nmm > 0:
            raise StudyError(f"requirements.motor_torque_limit_Nmm must be positive, got "
                             f"{self.motor_torque_limit_Nmm} N*mm")


def checked_postures(tilt_rad: float) -> list[np.ndarray]:
    """The neutral posture and, for a tilt > 0, TILT_DIRECTIONS postures at that tilt (rad)."""
    postures = [np.zeros(2)]
    if tilt_rad > 0:
        postures += [tilted_posture(tilt_rad, 2 * math.pi * i / TILT_DIRECTIONS) for i in range(TILT_DIRECTIONS)]
    return postures


def validate_wrist(study) -> ValidationResult:
    """Check a :class:`~ctedesign.study.wrist.WristStudy` against its requirements (module docstring)."""
    requirements = study.requirements
    if requirements is None:
        raise StudyError("no [requirements] table to validate against")
    transmission = study.transmission
    limit = requirements.motor_torque_limit_Nmm or transmission.motor_torque_limit_Nmm
    saturation = saturation_preload(dataclasses.replace(transmission.without_limits(), motor_torque_limit_Nmm=limit))
    free = Wrist(study.geometry, transmission.without_limits(motor=True))
    payload = dataclasses.replace(study.payload, **{k: v for k, v in (
        ("mass_t", requirements.payload_mass_t), ("arm_mm", requirements.payload_arm_mm)) if v is not None})
    lo, hi = requirements.stiffness_range_Nmm_per_rad

    cache = {}

    def stiffness(posture, preload):
        key = (*np.round(posture, 12), preload)
        if key not in cache:
            cache[key] = stiffness_report(free, posture, preload)["stiffness_eigenvalues_Nmm_per_rad"][0]
        return cache[key]

    def needed_preload(posture, target, at_zero):
        """Smallest preload in 0..saturation whose stiffness at ``posture`` is ``target`` (None: not reached)."""
        if at_zero >= target:
            return 0.0
        if stiffness(posture, saturation) < target:
            return None
        from scipy.optimize import brentq  # not on the import path of the loaders

        return brentq(lambda p: stiffness(posture, p) - target, 0.0, saturation, xtol=PRELOAD_TOLERANCE_RAD)

    neutral_low, neutral_high = stiffness(np.zeros(2), 0.0), stiffness(np.zeros(2), saturation)
    zero_preload, torques, extensions, deflections, unreached, notes = [], [], [], [], [], []
    postures = checked_postures(requirements.tilt_range_rad)
    for posture in postures:
        at_zero = stiffness(posture, 0.0)
        zero_preload.append(at_zero)
        high_preload = needed_preload(posture, hi, at_zero)
        state = stiffness_report(free, posture, saturation if high_preload is None else high_preload)
        torques.append(max(abs(t) for t in state["motor_torques_Nmm"]))
        extensions.append(max(transmission.spring_extension_mm(d) for d in state["deflections_rad"]))
        if high_preload is None:
            unreached.append(posture)
        if requirements.payload_deflection_max_rad is not None and payload.mass_t > 0:
            low_preload = needed_preload(posture, lo, at_zero)
            loaded = stiffness_report(free, posture, saturation if low_preload is None else low_preload, payload)
            deflections.append(loaded["load_deflection_rad"])
    reached_everywhere = not unreached
    if unreached:
        notes.append(f"the high stiffness {hi:g} N*mm/rad is not reached within the preload command range "
                     f"0..{saturation:.4f} rad at {len(unreached)} of {len(postures)} postures, e.g. "
                     f"({_degrees(unreached[0])}) deg")
    tilt = math.degrees(requirements.tilt_range_rad)
    checks = [
        Check("lowest coupler stiffness, neutral, zero preload", f"<= {lo:g}", neutral_low, lo - neutral_low,
              "N*mm/rad", neutral_low <= lo),
        Check("highest coupler stiffness, neutral, saturation", f">= {hi:g}", neutral_high, neutral_high - hi,
              "N*mm/rad", neutral_high >= hi),
    ]
    if requirements.tilt_range_rad > 0:
        worst = max(zero_preload)
        checks.append(Check(f"lowest coupler stiffness, tilt <= {tilt:g} deg", f"<= {lo:g}", worst, lo - worst,
                            "N*mm/rad", worst <= lo))
    where = f"tilt <= {tilt:g} deg" if requirements.tilt_range_rad > 0 else "neutral"
    torque = max(torques)
    # where the high end is not reached the torque shown is the one at saturation, and no margin
    checks.append(Check(f"motor torque at high stiffness, {where}", f"<= {limit:g}", torque,
                        limit - torque if reached_everywhere else math.nan, "N*mm",
                        reached_everywhere and torque <= limit))
    if requirements.payload_deflection_max_rad is not None:
        allowed = math.degrees(requirements.payload_deflection_max_rad)
        worst = math.degrees(max(deflections)) if deflections else 0.0
        checks.append(Check(f"payload deflection at low stiffness, {where}", f"<= {allowed:g}", worst,
                            allowed - worst, "deg", worst <= allowed))
        if payload.mass_t == 0:
            notes.append("the payload mass is zero: no payload deflection to check")
    extension = max(extensions)
    allowed = transmission.spring_max_extension_mm
    checks.append(Check(f"spring extension at high stiffness, {where}", f"<= {allowed:g}", extension,
                        allowed - extension, "mm", extension <= allowed))
    return ValidationResult(checks=checks, model="smallest eigenvalue of K_u, neutral posture",
                            preload_range_deg=(0.0, math.degrees(saturation)),
                            reachable_stiffness_Nmm_per_rad=(neutral_low, neutral_high), notes=notes,
                            subject="coupler")


def _degrees(posture) -> str:
    return ", ".join(f"{round(math.degrees(v), 2) + 0.0:.2f}" for v in posture)
