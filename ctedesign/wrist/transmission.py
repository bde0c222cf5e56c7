"""The spring-lever-tendon elastic transmission of one VS-Wrist leg (seed 001, Sect. 4, Appendix B).

Geometry, in the plane of the transmission (mm; x across the forearm, y along it towards the wrist,
angles counter-clockwise from +x). The motor pulley (centre ``O_m``) and the joint pulley on the first
joint of the leg (centre ``O_p``) have the same radius ``R_p``. Each of the two antagonistic branches
has a lever turning about ``O_t`` with a "horizontal" arm ``l_n`` (along +x at lever angle
gamma = 0) whose tip pulls a linear extension spring anchored ``d_0`` below it (eqs 18-19), and an
oblique arm ``b`` at the interior angle ``alpha_0`` carrying the mobile pulley (centre ``O_G``,
radius ``r_G``, eq 12). The tendon of the right branch is clamped on the motor pulley, winds
counter-clockwise over it, runs on an open tangent to the mobile pulley (segment BC, eq 13), round it,
on an open tangent to the joint pulley (DE, eq 16), and is clamped on the joint pulley. The left
branch is the mirror image (x -> -x), so it sees the deflection with the opposite sign.

Congruence (eq 18): the tendon length between its clamps is constant, so for the right branch

    L_t = R_p (w_m(gamma) + w_p(gamma) + delta) + BC + r_G beta_G + DE,

where w_m, w_p are the wraps on the motor and joint pulleys at delta = 0 (from the clamp angles) and
delta = q1 - theta_m is the deflection (q1 measured from the neutral posture). It is solved in closed
form for delta(gamma) and numerically (bracketed root) for gamma(delta). The torque on the joint is
tau = -dU/ddelta = -U'(gamma) / delta'(gamma) (eq 20) and the stiffness K = -dtau/ddelta (eq 21);
both derivatives are exact: delta'(gamma) = -(t_BC - t_DE) . dO_G/dgamma / R_p (first variation of a
wrapped tendon path) and delta'' from the derivative of the tangent directions.

Corrections to Appendix B as printed (all checked by the tests):
- eqs 14 and 17 locate the tangent points through acos/asin of a ratio and an absolute value |beta_l|;
  they lose the quadrant when a tangent point crosses the horizontal. The open tangent is computed
  here directly: t = (O_2 - O_1) / (l + i (r_2 - r_1)) in complex notation, l = sqrt(|O_2 - O_1|^2 -
  (r_2 - r_1)^2) (eq 13 and 16 for the length, unchanged).
- the constants pi and 157.5 deg in beta_m and beta_p are the clamp angles of the paper's prototype
  (157.5 deg = pi - alpha/2 is the first-joint angle of the neutral posture in the DH chain of
  Table 1); here they are the parameters ``motor_clamp_rad`` and ``joint_clamp_rad``.
- a branch can only pull: when the congruence asks for gamma < 0 the lever rests on its stop at
  gamma = 0, the tendon is slack and the branch gives no torque.
- eq 20 (Appendix B) gives tau_joint = tau_r + tau_l; with tau = -dU/ddelta of each branch this is
  the torque the transmission applies to the joint, and the motor receives -tau_joint.
"""

import dataclasses
import math
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from ..errors import DesignError

#: the root of the congruence equation is found to this lever-angle tolerance (rad)
GAMMA_TOLERANCE_RAD = 1e-13
#: tendon wraps on the motor and joint pulleys must stay above this (rad), else the clamp reaches
#: the tangent point and the tendon unwinds
MIN_WRAP_RAD = math.radians(10.0)
#: stands for "no limit" in :meth:`TransmissionDesign.without_limits` (mm or N*mm)
UNLIMITED = 1e12


class TransmissionLimitError(DesignError):
    """A deflection past the lever's end stop or the spring's extension; ``limit`` is the key of
    :data:`ctedesign.wrist.kinematics.MECHANISM_LIMITS` ("lever_end_stop" or "spring_extension")."""

    def __init__(self, message: str, limit: str):
        super().__init__(message)
        self.limit = limit


@dataclass(frozen=True)
class TransmissionDesign:
    """Every parameter of one leg's elastic transmission (mm, N, rad); both branches are mirror images.

    Attributes:
        pulley_radius_mm: R_p, radius of the motor and of the joint pulley.
        motor_pulley_center_mm: O_m (x, y).
        joint_pulley_center_mm: O_p (x, y).
        lever_pivot_mm: O_t (x, y) of the right branch's lever (the left one is mirrored).
        oblique_arm_mm: b, pivot to mobile pulley centre (paper: 18 mm).
        arm_angle_rad: alpha_0, interior angle between the two lever arms (paper: 70.56 deg).
        horizontal_arm_mm: l_n, pivot to spring attachment.
        mobile_pulley_radius_mm: r_G.
        spring_rate_N_per_mm: k of the extension spring.
        spring_free_length_mm: L_0.
        spring_rest_length_mm: d_0, spring length with the lever on its stop (gamma = 0), >= L_0.
        spring_max_extension_mm: largest allowed L - L_0 (spring data sheet).
        tendon_length_mm: L_t of one branch between its clamps.
        motor_clamp_rad: angle of the tendon clamp on the motor pulley at theta_m = 0.
        joint_clamp_rad: angle of the tendon clamp on the joint pulley at q1 = neutral.
        lever_travel_rad: largest lever angle gamma (end stop).
        motor_torque_limit_Nmm: continuous torque at the gearbox output (paper: 1351 N*mm).
        frame_diameter_mm: the forearm frame the transmission must fit (paper: 70 mm).
    """

    pulley_radius_mm: float
    motor_pulley_center_mm: tuple[float, float]
    joint_pulley_center_mm: tuple[float, float]
    lever_pivot_mm: tuple[float, float]
    oblique_arm_mm: float
    arm_angle_rad: float
    horizontal_arm_mm: float
    mobile_pulley_radius_mm: float
    spring_rate_N_per_mm: float
    spring_free_length_mm: float
    spring_rest_length_mm: float
    spring_max_extension_mm: float
    tendon_length_mm: float
    motor_clamp_rad: float
    joint_clamp_rad: float
    lever_travel_rad: float
    motor_torque_limit_Nmm: float = 1351.0
    frame_diameter_mm: float = 70.0

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_center_mm") or f.name == "lever_pivot_mm":
                if len(value) != 2 or not all(math.isfinite(v) for v in value):
                    raise DesignError(f"transmission.{f.name} must be two finite numbers (x, y) in mm")
                object.__setattr__(self, f.name, (float(value[0]), float(value[1])))
            elif not math.isfinite(value):
                raise DesignError(f"transmission.{f.name} must be finite, got {value!r}")
        positive = ("pulley_radius_mm", "oblique_arm_mm", "horizontal_arm_mm", "mobile_pulley_radius_mm",
                    "spring_rate_N_per_mm", "spring_free_length_mm", "spring_max_extension_mm",
                    "tendon_length_mm", "lever_travel_rad", "motor_torque_limit_Nmm", "frame_diameter_mm")
        for name in positive:
            if getattr(self, name) <= 0:
                raise DesignError(f"transmission.{name} must be positive ({_unit(name)}), got {getattr(self, name)!r}")
        if not 0.0 < self.arm_angle_rad < math.pi:
            raise DesignError(f"transmission.arm_angle must lie between 0 and 180 deg, got "
                              f"{math.degrees(self.arm_angle_rad):g} deg")
        if self.lever_travel_rad > math.pi / 2:
            raise DesignError("transmission.lever_travel must not exceed 90 deg (the spring length of eq 19 "
                              "stops growing there)")
        if self.spring_rest_length_mm < self.spring_free_length_mm:
            raise DesignError(f"transmission.spring_rest_length_mm ({self.spring_rest_length_mm:g} mm) must be at "
                              f"least spring_free_length_mm ({self.spring_free_length_mm:g} mm): an extension "
                              "spring cannot be compressed")
        for gamma in np.linspace(0.0, self.lever_travel_rad, 9):
            center = self.mobile_pulley_center(gamma)
            for label, other in (("motor", self.motor_pulley_center_mm), ("joint", self.joint_pulley_center_mm)):
                gap = abs(center - complex(*other)) - self.pulley_radius_mm - self.mobile_pulley_radius_mm
                if gap <= 0:
                    raise DesignError(f"transmission: the mobile pulley touches the {label} pulley at lever angle "
                                      f"{math.degrees(gamma):.1f} deg (gap {gap:.2f} mm)")

    # ----------------------------------------------------------------- lever and spring (eqs 12, 18, 19)
    def mobile_pulley_center(self, gamma):
        """O_G of the right branch at lever angle ``gamma`` (rad), as x + iy (mm), eq 12."""
        return complex(*self.lever_pivot_mm) + self.oblique_arm_mm * np.exp(1j * (gamma + self.arm_angle_rad))

    def spring_length_mm(self, gamma):
        """L(gamma) of eq 19 (mm)."""
        ln, d0 = self.horizontal_arm_mm, self.spring_rest_length_mm
        return np.hypot(ln * np.sin(gamma) + d0, ln * (1.0 - np.cos(gamma)))

    def spring_energy_Nmm(self, gamma):
        """U_s(gamma) of eq 18 (N*mm)."""
        return 0.5 * self.spring_rate_N_per_mm * (self.spring_length_mm(gamma) - self.spring_free_length_mm) ** 2

    def _spring_derivatives(self, gamma):
        """U'(gamma) (N*mm/rad) and U''(gamma) (N*mm/rad^2)."""
        ln, d0, k = self.horizontal_arm_mm, self.spring_rest_length_mm, self.spring_rate_N_per_mm
        length = self.spring_length_mm(gamma)
        g = ln * (d0 * np.cos(gamma) + ln * np.sin(gamma))  # = L L'
        dg = ln * (-d0 * np.sin(gamma) + ln * np.cos(gamma))
        dlength = g / length
        ddlength = (dg - dlength**2) / length
        stretch = length - self.spring_free_length_mm
        return k * stretch * dlength, k * (dlength**2 + stretch * ddlength)

    # ------------------------------------------------------------------------- tendon (eqs 13-18)
    def _tangents(self, gamma):
        """Open tangents motor->mobile and mobile->joint: lengths (mm), unit directions and their
        gamma-derivatives (complex), for the right branch."""
        rp, rg = self.pulley_radius_mm, self.mobile_pulley_radius_mm
        center = self.mobile_pulley_center(gamma)
        dcenter = 1j * (center - complex(*self.lever_pivot_mm))
        out = []
        for start, end, dstart, dend, dr in (
            (complex(*self.motor_pulley_center_mm), center, 0.0, dcenter, rg - rp),
            (center, complex(*self.joint_pulley_center_mm), dcenter, 0.0, rp - rg),
        ):
            gap = end - start
            squared = abs(gap) ** 2 - dr**2
            if squared <= 0:
                raise DesignError("transmission: pulleys overlap, the tendon has no open tangent")
            length = math.sqrt(squared)
            dgap = dend - dstart
            dlength = (gap.real * dgap.real + gap.imag * dgap.imag) / length
            base = length + 1j * dr
            direction = gap / base
            ddirection = (dgap * base - gap * dlength) / base**2
            out.append((length, direction, ddirection))
        return out, dcenter

    def _path(self, gamma):
        """Tendon pieces of the right branch at ``gamma``: (segment lengths, wrap on the mobile pulley,
        wraps on motor and joint pulleys at delta = 0) in mm and rad."""
        (bc, t_bc, _), (de, t_de, _) = self._tangents(gamma)[0]
        wrap_mobile = (np.angle(t_de) - np.angle(t_bc)) % (2 * math.pi)
        departure = np.angle(t_bc) - math.pi / 2  # radius angle of B on the motor pulley
        arrival = np.angle(t_de) - math.pi / 2  # radius angle of E on the joint pulley
        wrap_motor = (departure - self.motor_clamp_rad) % (2 * math.pi)
        wrap_joint = (self.joint_clamp_rad - arrival) % (2 * math.pi)
        return bc, de, wrap_mobile, wrap_motor, wrap_joint

    def deflection_of_lever(self, gamma) -> float:
        """delta(gamma) of the right branch from the congruence equation 18 (rad)."""
        bc, de, wrap_mobile, wrap_motor, wrap_joint = self._path(gamma)
        rp = self.pulley_radius_mm
        return ((self.tendon_length_mm - bc - de - self.mobile_pulley_radius_mm * wrap_mobile) / rp
                - wrap_motor - wrap_joint)

    def _deflection_derivatives(self, gamma):
        """delta'(gamma) (-) and delta''(gamma) (1/rad) of the right branch."""
        ((_, t_bc, dt_bc), (_, t_de, dt_de)), dcenter = self._tangents(gamma)
        ddcenter = 1j * dcenter
        pull = t_bc - t_de
        dpull = dt_bc - dt_de
        first = -(pull.real * dcenter.real + pull.imag * dcenter.imag) / self.pulley_radius_mm
        second = -(dpull.real * dcenter.real + dpull.imag * dcenter.imag
                   + pull.real * ddcenter.real + pull.imag * ddcenter.imag) / self.pulley_radius_mm
        return first, second

    # ------------------------------------------------------------------------ branch and joint
    @cached_property
    def _deflection_window(self) -> tuple[float, float]:
        """delta at which the right branch goes slack (lever on its stop) and at its end stop (rad)."""
        low, high = self.deflection_of_lever(0.0), self.deflection_of_lever(self.lever_travel_rad)
        gammas = np.linspace(0.0, self.lever_travel_rad, 65)
        slopes = np.array([self._deflection_derivatives(g)[0] for g in gammas])
        if np.any(slopes <= 0):
            bad = gammas[np.argmax(slopes <= 0)]
            raise DesignError(f"transmission: the tendon stops shortening at lever angle {math.degrees(bad):.1f} deg "
                              "(toggle inside the lever travel); reduce transmission.lever_travel or move the lever")
        if low > 0:
            raise DesignError(f"transmission: tendon too long, the branches are slack at delta = 0 "
                              f"(backlash of +-{low:.3f} rad); shorten transmission.tendon_length_mm")
        if high <= 0:
            raise DesignError("transmission: tendon too short to close: even at the lever's end stop "
                              f"({math.degrees(self.lever_travel_rad):g} deg) delta = 0 cannot be reached; "
                              "lengthen transmission.tendon_length_mm")
        return low, high

    def lever_angle(self, delta: float) -> float:
        """gamma of the right branch at deflection ``delta`` (rad); 0 when its tendon is slack."""
        low, high = self._deflection_window
        if delta <= low:
            return 0.0
        if delta > high:
            raise TransmissionLimitError(f"deflection {delta:.4g} rad is past the lever's end stop (largest "
                                         f"{high:.4f} rad with transmission.lever_travel = "
                                         f"{math.degrees(self.lever_travel_rad):g} deg)", "lever_end_stop")
        from scipy.optimize import brentq  # not on the import path of the loaders

        return brentq(lambda g: self.deflection_of_lever(g) - delta, 0.0, self.lever_travel_rad,
                      xtol=GAMMA_TOLERANCE_RAD, rtol=4 * np.finfo(float).eps)

    def branch_state(self, delta: float) -> dict:
        """Right branch at ``delta``: lever angle (rad), torque on the joint (N*mm), stiffness
        (N*mm/rad), energy (N*mm), tendon tension (N), spring extension (mm), pulley wraps (rad)."""
        gamma = self.lever_angle(delta)
        energy = float(self.spring_energy_Nmm(gamma))
        extension = float(self.spring_length_mm(gamma) - self.spring_free_length_mm)
        if extension > self.spring_max_extension_mm:
            raise TransmissionLimitError(f"deflection {delta:.4f} rad stretches the spring {extension:.2f} mm, beyond "
                                         f"transmission.spring_max_extension_mm = {self.spring_max_extension_mm:g} mm",
                                         "spring_extension")
        _, _, _, wrap_motor, wrap_joint = self._path(gamma)
        if gamma == 0.0:
            return dict(gamma_rad=0.0, torque_Nmm=0.0, stiffness_Nmm_per_rad=0.0, energy_Nmm=energy,
                        tension_N=0.0, spring_extension_mm=extension, wrap_motor_rad=wrap_motor,
                        wrap_joint_rad=wrap_joint + delta, slack=True)
        du, ddu = self._spring_derivatives(gamma)
        dd, ddd = self._deflection_derivatives(gamma)
        torque = -du / dd
        stiffness = (ddu * dd - du * ddd) / dd**3
        return dict(gamma_rad=gamma, torque_Nmm=float(torque), stiffness_Nmm_per_rad=float(stiffness),
                    energy_Nmm=energy, tension_N=float(-torque / self.pulley_radius_mm),
                    spring_extension_mm=extension, wrap_motor_rad=wrap_motor, wrap_joint_rad=wrap_joint + delta,
                    slack=False)

    def joint_state(self, delta: float) -> dict:
        """Both branches at ``delta`` (rad): torque on the joint tau_r + tau_l (N*mm), stiffness
        K = -dtau/ddelta (N*mm/rad), total spring energy (N*mm) and the branch states."""
        right = self.branch_state(delta)
        mirrored = self.branch_state(-delta)
        left = dict(mirrored, torque_Nmm=-mirrored["torque_Nmm"])
        return dict(
            delta_rad=float(delta),
            torque_Nmm=right["torque_Nmm"] + left["torque_Nmm"],
            stiffness_Nmm_per_rad=right["stiffness_Nmm_per_rad"] + left["stiffness_Nmm_per_rad"],
            energy_Nmm=right["energy_Nmm"] + left["energy_Nmm"],
            right=right,
            left=left,
        )

    def torque_Nmm(self, delta: float) -> float:
        """tau_joint(delta) (N*mm): torque the transmission applies to the first joint."""
        return self.joint_state(delta)["torque_Nmm"]

    def stiffness_Nmm_per_rad(self, delta: float) -> float:
        """K(delta) = -dtau/ddelta (N*mm/rad)."""
        return self.joint_state(delta)["stiffness_Nmm_per_rad"]

    def energy_Nmm(self, delta: float) -> float:
        """Elastic energy of both springs at ``delta`` (N*mm)."""
        return self.joint_state(delta)["energy_Nmm"]

    def spring_extension_mm(self, delta: float) -> float:
        """Extension L - L_0 of the more stretched spring at deflection ``delta`` (mm), without the
        spring_max_extension_mm check of :meth:`branch_state`."""
        gamma = max(self.lever_angle(delta), self.lever_angle(-delta))
        return float(self.spring_length_mm(gamma) - self.spring_free_length_mm)

    def without_limits(self, motor: bool = False) -> "TransmissionDesign":
        """A copy that never refuses a state for the spring's maximum extension (and, with
        ``motor``, for the motor torque limit), so that a check can measure by how much a state
        breaks them instead of failing on them."""
        changes = {"spring_max_extension_mm": UNLIMITED}
        if motor:
            changes["motor_torque_limit_Nmm"] = UNLIMITED
        return dataclasses.replace(self, **changes)

    @property
    def deflection_range_rad(self) -> float:
        """Largest |delta| the lever travel allows (rad)."""
        return self._deflection_window[1]

    @property
    def slack_deflection_rad(self) -> float:
        """|delta| beyond which the antagonist branch is slack (rad)."""
        return -self._deflection_window[0]

    # ------------------------------------------------------------------------------ packaging
    def outline_points_mm(self) -> np.ndarray:
        """Points (x, y) in mm on the outlines of the pulleys, the levers over their travel and the
        springs, both branches; their extent is what must fit the frame."""
        circle = np.exp(1j * np.linspace(0.0, 2 * math.pi, 73))
        points = [complex(*self.motor_pulley_center_mm) + self.pulley_radius_mm * circle,
                  complex(*self.joint_pulley_center_mm) + self.pulley_radius_mm * circle]
        pivot = complex(*self.lever_pivot_mm)
        for gamma in np.linspace(0.0, self.lever_travel_rad, 9):
            points.append(self.mobile_pulley_center(gamma) + self.mobile_pulley_radius_mm * circle)
            points.append(np.array([pivot, pivot + self.horizontal_arm_mm * np.exp(1j * gamma)]))
        tip = pivot + self.horizontal_arm_mm
        points.append(np.array([tip - 1j * self.spring_rest_length_mm]))
        right = np.concatenate(points)
        both = np.concatenate([right, -right.conjugate()])
        return np.column_stack([both.real, both.imag])

    def frame_width_mm(self) -> float:
        """Width available to one transmission: the side of the triangle inscribed in the frame circle
        (the three transmissions sit on the three flat sides of the forearm), D sin 60 deg (mm)."""
        return self.frame_diameter_mm * math.sin(math.pi / 3)

    def packaging(self) -> dict:
        """Extent of the transmission (mm) against the frame width."""
        points = self.outline_points_mm()
        width = float(np.ptp(points[:, 0]))
        return dict(width_mm=width, length_mm=float(np.ptp(points[:, 1])),
                    frame_width_mm=self.frame_width_mm(), fits=width <= self.frame_width_mm())


def _unit(name: str) -> str:
    for suffix, unit in (("_N_per_mm", "N/mm"), ("_Nmm", "N*mm"), ("_mm", "mm"), ("_rad", "rad")):
        if name.endswith(suffix):
            return unit
    return "-"
