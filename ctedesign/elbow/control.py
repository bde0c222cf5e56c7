"""Elbow VSA: plant (seed 000 eqs 7-10), controllers of Sect. 5.1 and the experiments of Sect. 6.

Plant. Link q and motors theta_a, theta_b (rad, at the CTE inner rings) coupled by two CTEs whose
torque is psi(e) + b1 de/dt with e_a = theta_a - q, e_b = theta_b + q: psi is the *simulated* static
curve (cubic interpolation, :class:`TabulatedCTE`) or, for the exact-model checks, the quadratic of
eq 4 (:class:`QuadraticCTE`); b1 is the identified viscous coefficient. Gravity tau_e = -G sin q.

    J_q q'' = psi_a - psi_b - b_q q' + tau_e,   J_m theta_a'' = tau_a - psi_a,   J_m theta_b'' = tau_b - psi_b

Controllers (on the quadratic model of :mod:`.elbow_model`, with possibly wrong parameters):

- case ``a``: static feedback linearisation neglecting the CTE damping (b1 = 0 in the model): q has
  relative degree 4 and k - k0 degree 2, so the law is a full static linearisation
  u = D^-1 (v - [L_f^4 h_q, L_f^2 h_k]) with D = [[L_g L_f^3 h_q], [L_g L_f h_k]].
- case ``b``: static feedback linearisation with damping (eqs 25-46): q has relative degree 3 through
  b_theta, u = Q^-1 (v - [L_f^3 h_q, L_f^2 h_k]), outer loop on (q, q', q'', k - k0, k').
- case ``c``: dynamic feedback linearisation (eqs 47-63): tau = u_q becomes a controller state and
  its rate the new input; q'''' = L_f^4 h_q + L_g L_f^3 h_q u + q1 du_q/dt. The linear coordinate
  z4 = q''' is L_f^3 h_q + q1 u_q (eq 53 prints only L_f^3 h_q, which is q''' only when u_q = 0).
  With x held, eq 54 relaxes u_q exponentially to a target at the rate r1/q1 + K3, about
  k/b_theta: stiff when the damping is small (about 40 000 1/s for ABS damping scaled down 100x,
  against the 2000 1/s that explicit Euler at 1 kHz can follow). So each sample integrates it
  exactly (:class:`HeldLaw`), which needs no division by b_theta; as b_theta -> 0 the target is
  case a's law and the relaxation immediate, eq 50's limit.

Outer loops v = v_d + K (z_d - z) with gains from pole placement (:mod:`.linear`). Motor torques
tau_a = (tau_k + tau)/2, tau_b = (tau_k - tau)/2 are clipped to the motor limit. The controller runs
at a sample rate (zero-order hold; case c moves tau as its compensator does with x held) or, with
``sample_rate_Hz=None``, continuously (evaluated at every integrator stage; case c only while its
relaxation is slow enough for the step).
The plant is integrated with fixed-step RK4.
"""

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ..errors import SolverError, StudyError
from .model import ModelParameters, lie_terms
from .linear import hurwitz_gains

#: most integration steps or samples (duration x rate) of one closed-loop run
MAX_STEPS_PER_RUN = 200_000
CASES = ("a", "b", "c")
#: largest lambda h at which RK4 integrates dy/dt = -lambda y stably
RK4_STABLE_STEP = 2.78
CASE_TITLES = {"a": "static FL, damping neglected", "b": "static FL with damping",
               "c": "dynamic FL with damping"}


# --------------------------------------------------------------------------------------- device

@dataclass(frozen=True)
class ElbowDevice:
    """Physical data of the elbow (study table ``[elbow]``), internal units (t, mm, s, N*mm).

    Attributes:
        forearm_mass_t, forearm_length_mm: forearm (link) mass (t) and length (mm), a uniform bar
            turning about one end (J = m L^2 / 3, weight at L/2).
        payload_mass_t, payload_arm_mm: point mass (t) at a distance (mm) from the joint axis.
        motor_rotor_inertia_t_mm2: rotor inertia of one motor (t*mm^2 = N*mm*s^2).
        gear_ratio: motor turns per CTE inner-ring turn (gearbox times bevel gears).
        motor_rated_torque_Nmm: motor continuous torque at the motor shaft (N*mm).
        transmission_efficiency: of the gear train (-), for the torque limit at the CTE.
        link_damping_Nmms_per_rad: joint viscous friction b_q (N*mm*s/rad).
        gravity_mm_per_s2: gravity acting in the plane of motion (mm/s^2; 0 for a horizontal joint).
    """

    forearm_mass_t: float
    forearm_length_mm: float
    motor_rotor_inertia_t_mm2: float
    gear_ratio: float
    motor_rated_torque_Nmm: float
    payload_mass_t: float = 0.0
    payload_arm_mm: float = 0.0
    transmission_efficiency: float = 1.0
    link_damping_Nmms_per_rad: float = 0.0
    gravity_mm_per_s2: float = 9810.0

    def __post_init__(self):
        for name, unit in (("forearm_mass_t", "t"), ("forearm_length_mm", "mm"),
                           ("motor_rotor_inertia_t_mm2", "t*mm^2"), ("gear_ratio", "-"),
                           ("motor_rated_torque_Nmm", "N*mm")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise StudyError(f"elbow.{name} must be positive, got {value} {unit}")
        for name, unit in (("payload_mass_t", "t"), ("payload_arm_mm", "mm"),
                           ("link_damping_Nmms_per_rad", "N*mm*s/rad"), ("gravity_mm_per_s2", "mm/s^2")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise StudyError(f"elbow.{name} must be >= 0, got {value} {unit}")
        if not 0 < self.transmission_efficiency <= 1:
            raise StudyError(f"elbow.transmission_efficiency must lie in (0, 1], got {self.transmission_efficiency}")

    @property
    def link_inertia_Nmms2(self) -> float:
        """J_q = m_f L^2 / 3 + m_p l_p^2 (N*mm*s^2)."""
        return self.forearm_mass_t * self.forearm_length_mm**2 / 3.0 + self.payload_mass_t * self.payload_arm_mm**2

    @property
    def motor_inertia_Nmms2(self) -> float:
        """J_m: rotor inertia reflected through the gear ratio squared (N*mm*s^2)."""
        return self.motor_rotor_inertia_t_mm2 * self.gear_ratio**2

    @property
    def gravity_torque_Nmm(self) -> float:
        """G of tau_e = -G sin q: weight times lever of forearm and payload (N*mm)."""
        return self.gravity_mm_per_s2 * (self.forearm_mass_t * 0.5 * self.forearm_length_mm
                                         + self.payload_mass_t * self.payload_arm_mm)

    @property
    def motor_torque_limit_Nmm(self) -> float:
        """Largest torque one motor puts on its CTE inner ring (N*mm)."""
        return self.motor_rated_torque_Nmm * self.gear_ratio * self.transmission_efficiency

    def to_dict(self) -> dict:
        return {"link_inertia_Nmms2": self.link_inertia_Nmms2, "motor_inertia_Nmms2": self.motor_inertia_Nmms2,
                "gravity_torque_Nmm": self.gravity_torque_Nmm, "motor_torque_limit_Nmm": self.motor_torque_limit_Nmm,
                "link_damping_Nmms_per_rad": self.link_damping_Nmms_per_rad}


# ------------------------------------------------------------------------------------ CTE models

class TabulatedCTE:
    """psi(e) and psi'(e) from a cubic spline through the simulated static curve (scalar, fast).

    Outside the simulated range the torque continues linearly with the end stiffness; the plant
    records how far the deflections went so that results beyond the range are flagged.
    """

    def __init__(self, spline, source: str = "simulated curve"):
        self._x = [float(v) for v in spline.x]
        self._c = np.asarray(spline.c, dtype=float).T.tolist()  # per interval: cubic .. constant
        self.range_rad = (self._x[0], self._x[-1])
        self.source = source
        self._ends = [self._evaluate(0, self._x[0]), self._evaluate(len(self._c) - 1, self._x[-1])]

    @classmethod
    def from_characteristic(cls, characteristic) -> "TabulatedCTE":
        """From :meth:`ctedesign.elbow.joint.CTECharacteristic.from_curve` (its torque is a CubicSpline)."""
        return cls(characteristic.torque, characteristic.source)

    def _evaluate(self, i, e):
        c3, c2, c1, c0 = self._c[i]
        d = e - self._x[i]
        return ((c3 * d + c2) * d + c1) * d + c0, (3.0 * c3 * d + 2.0 * c2) * d + c1

    def torque_and_stiffness(self, e: float) -> tuple[float, float]:
        """(psi N*mm, psi' N*mm/rad) at deflection e (rad)."""
        lo, hi = self.range_rad
        if e < lo:
            psi, k = self._ends[0]
            return psi + k * (e - lo), k
        if e > hi:
            psi, k = self._ends[1]
            return psi + k * (e - hi), k
        i = min(bisect.bisect_right(self._x, e) - 1, len(self._c) - 1)
        return self._evaluate(i, e)


@dataclass(frozen=True)
class QuadraticCTE:
    """psi = a2 e^2 + a1 e of eq 4 (the controller's own model: the exact-model plant)."""

    a1_Nmm_per_rad: float
    a2_Nmm_per_rad2: float
    range_rad: tuple[float, float] = (-math.inf, math.inf)
    source: str = "quadratic fit"

    def torque_and_stiffness(self, e: float) -> tuple[float, float]:
        return (self.a2_Nmm_per_rad2 * e + self.a1_Nmm_per_rad) * e, 2.0 * self.a2_Nmm_per_rad2 * e + self.a1_Nmm_per_rad


# ------------------------------------------------------------------------------------------ plant

@dataclass(frozen=True)
class ElbowPlant:
    """Eqs 7-10 with a CTE characteristic; state X = (q, q', theta_a, theta_a', theta_b, theta_b')."""

    cte: object
    b1_Nmms_per_rad: float
    link_inertia_Nmms2: float
    motor_inertia_Nmms2: float
    link_damping_Nmms_per_rad: float = 0.0
    gravity_torque_Nmm: float = 0.0
    motor_torque_limit_Nmm: float = math.inf

    def __post_init__(self):
        for name in ("link_inertia_Nmms2", "motor_inertia_Nmms2", "motor_torque_limit_Nmm"):
            if not getattr(self, name) > 0:
                raise StudyError(f"plant.{name} must be positive, got {getattr(self, name)}")
        if not (self.b1_Nmms_per_rad >= 0 and self.link_damping_Nmms_per_rad >= 0 and self.gravity_torque_Nmm >= 0):
            raise StudyError("plant damping and gravity torque must be >= 0")

    def cte_torques(self, X) -> tuple[float, float]:
        """(psi_a, psi_b) including the damping b1 de/dt (N*mm)."""
        q, dq, ta, dta, tb, dtb = X
        b1 = self.b1_Nmms_per_rad
        psi_a = self.cte.torque_and_stiffness(ta - q)[0] + b1 * (dta - dq)
        psi_b = self.cte.torque_and_stiffness(tb + q)[0] + b1 * (dtb + dq)
        return psi_a, psi_b

    def derivative(self, X, tau_a: float, tau_b: float) -> tuple:
        """dX/dt for motor torques tau_a, tau_b at the CTE inner rings (N*mm), already limited."""
        q, dq, ta, dta, tb, dtb = X
        psi_a, psi_b = self.cte_torques(X)
        ddq = (psi_a - psi_b - self.link_damping_Nmms_per_rad * dq
               - self.gravity_torque_Nmm * math.sin(q)) / self.link_inertia_Nmms2
        return (dq, ddq, dta, (tau_a - psi_a) / self.motor_inertia_Nmms2,
                dtb, (tau_b - psi_b) / self.motor_inertia_Nmms2)

    def stiffness_Nmm_per_rad(self, X) -> float:
        """True joint stiffness psi'(e_a) + psi'(e_b) (N*mm/rad)."""
        q, _, ta, _, tb, _ = X
        return self.cte.torque_and_stiffness(ta - q)[1] + self.cte.torque_and_stiffness(tb + q)[1]

    def limit(self, tau: float, tau_k: float) -> tuple[float, float, bool]:
        """Motor torques (tau_a, tau_b) from (tau, tau_k), clipped; and whether either was clipped."""
        limit = self.motor_torque_limit_Nmm
        tau_a, tau_b = 0.5 * (tau_k + tau), 0.5 * (tau_k - tau)
        clipped_a, clipped_b = min(max(tau_a, -limit), limit), min(max(tau_b, -limit), limit)
        return clipped_a, clipped_b, (clipped_a != tau_a or clipped_b != tau_b)

    def rest_state(self, position_rad: float, stiffness_Nmm_per_rad: float) -> tuple:
        """The equilibrium at rest with the link at ``position_rad`` and joint stiffness as given:
        psi_a - psi_b = G sin q and psi'_a + psi'_b = k (motor positions from a Newton solve)."""
        torque = self.gravity_torque_Nmm * math.sin(position_rad)

        def residual(e):
            (psi_a, k_a), (psi_b, k_b) = (self.cte.torque_and_stiffness(v) for v in e)
            return [(psi_a - psi_b - torque) / stiffness_Nmm_per_rad, (k_a + k_b) / stiffness_Nmm_per_rad - 1.0]

        from scipy.optimize import fsolve  # here, not at import: scipy.optimize costs more than a curve

        solution, _, _, message = fsolve(residual, [0.0, 0.0], full_output=True)
        if max(abs(r) for r in residual(solution)) > 1e-9:
            raise SolverError(f"no rest state with stiffness {stiffness_Nmm_per_rad:.0f} N*mm/rad at "
                              f"{math.degrees(position_rad):.1f} deg: {message}")
        e_a, e_b = (float(v) for v in solution)
        return (position_rad, 0.0, e_a + position_rad, 0.0, e_b - position_rad, 0.0)


# ------------------------------------------------------------------------------------ controllers

class ElbowController:
    """Feedback linearisation of case ``a``, ``b`` or ``c`` on a (possibly wrong) quadratic model."""

    def __init__(self, case: str, model: ModelParameters, position_poles, stiffness_poles):
        if case not in CASES:
            raise StudyError(f"unknown controller case {case!r} (known: {', '.join(CASES)})")
        self.case = case
        self.model = model.without_damping() if case == "a" else model
        self.position_order = 3 if case == "b" else 4
        self.position_gains = _gains(position_poles, self.position_order, "position")
        self.stiffness_gains = _gains(stiffness_poles, 2, "stiffness")
        self.states = 1 if case == "c" else 0
        self._p = self.model.vector
        self._terms = lie_terms()

    def model_state(self, X) -> tuple:
        """x = (q, q', theta, theta', k, k') of the model from the plant coordinates (the model's
        own k(s) = 2 (a2 s + a1): the controller only knows its quadratic)."""
        q, dq, ta, dta, tb, dtb = X
        a1, a2 = self.model.a1_Nmm_per_rad, self.model.a2_Nmm_per_rad2
        return (q, dq, 0.5 * (ta - tb), 0.5 * (dta - dtb), 2.0 * (a2 * (ta + tb) + a1), 2.0 * a2 * (dta + dtb))

    def initial_state(self, X) -> list[float]:
        """Case c: u_q = k (theta - q) + b_theta (theta' - q'), the torque that holds the model's
        motor coordinate unaccelerated; at the model's rest it makes z4 = 0, and it needs no
        division by q1 (solving z4 = q_d(3) for u_q does)."""
        if not self.states:
            return []
        q, dq, theta, dtheta, k, _ = self.model_state(X)
        return [k * (theta - q) + 2.0 * self.model.b1_Nmms_per_rad * (dtheta - dq)]

    def linear_coordinates(self, X, controller_state) -> tuple[list[float], list[float]]:
        """(z_q, z_k): (q, q', q''[, q''']) and (k - k0, k') of the linearised system."""
        t = self._terms(self.model_state(X), self._p)
        z_q = [t[0], t[1], t[2]]
        if self.case == "a":
            z_q.append(t[3])
        elif self.case == "c":
            z_q.append(t[3] + t[5] * controller_state[0])
        return z_q, [t[9], t[10]]

    def control(self, X, controller_state, position_reference, stiffness_reference):
        """(tau, tau_k, dtau/dt): inputs in N*mm and, for case c, the rate of its state (N*mm/s),
        eq 54; the continuous-feedback form (it divides by q1, i.e. by b_theta)."""
        law = self.held_law(X, controller_state, position_reference, stiffness_reference)
        return law.start_Nmm, law.stiffness_input_Nmm, law.rate_Nmm_per_s

    def held_law(self, X, controller_state, position_reference, stiffness_reference) -> "HeldLaw":
        """The inputs of one sample: tau_k held, tau as case c's compensator moves it while x is held.

        Case c (eq 54 with v_q's own dependence on u_q through z4 = L_f^3 h_q + q1 u_q) reads
        q1 du/dt = w - (r1 + K3 q1) u (w: v_q without that term, less L_f^4 h_q and the tau_k term):
        with x held, u relaxes exponentially to the target u* = w / (r1 + K3 q1) at the rate
        lambda = r1 / q1 + K3. Neither u* nor exp(-lambda t) needs a division by b_theta that can
        blow up: as b_theta -> 0, q1 -> 0, u* becomes the undamped static law of case a and the
        relaxation is immediate (eq 50's limit)."""
        t = self._terms(self.model_state(X), self._p)
        n = self.position_order
        k0 = 2.0 * self.model.a1_Nmm_per_rad
        v_k = (stiffness_reference[2] + self.stiffness_gains[0] * (stiffness_reference[0] - k0 - t[9])
               + self.stiffness_gains[1] * (stiffness_reference[1] - t[10]))
        # the k row: L_g L_f h_k = (0, 1/J_k), so tau_k follows alone
        tau_k = (v_k - t[11]) / t[13]
        # v_q without case c's u_q term (z4's q1 u_q part)
        z_q = (t[0], t[1], t[2], t[3])[:n]
        v_q = position_reference[n] + sum(g * (position_reference[i] - z_q[i])
                                          for i, g in enumerate(self.position_gains))
        if self.case == "b":
            tau = (v_q - t[3] - t[6] * tau_k) / t[5]
            return HeldLaw(tau, tau, 0.0, tau_k)
        if self.case == "a":
            tau = (v_q - t[4] - t[8] * tau_k) / t[7]
            return HeldLaw(tau, tau, 0.0, tau_k)
        u = controller_state[0]
        q1, r1, gain = t[5], t[7], self.position_gains[3]
        drive = v_q - t[4] - t[8] * tau_k
        target = drive / (r1 + gain * q1)
        rate = (drive - (r1 + gain * q1) * u) / q1 if q1 > 0 else math.inf
        return HeldLaw(u, target, (r1 + gain * q1) / q1 if q1 > 0 else math.inf, tau_k, rate)


@dataclass(frozen=True)
class HeldLaw:
    """One sample of a controller: tau(s) = target + (start - target) exp(-relaxation s) for s (s)
    after the sample (N*mm; cases a, b: constant) and tau_k held (N*mm). ``rate_Nmm_per_s``: dtau/dt
    at s = 0 (case c's eq 54; infinite when b_theta = 0)."""

    start_Nmm: float
    target_Nmm: float
    relaxation_per_s: float
    stiffness_input_Nmm: float
    rate_Nmm_per_s: float = 0.0

    def torque_Nmm(self, after_s: float) -> float:
        """tau at ``after_s`` seconds after the sample (N*mm)."""
        if self.relaxation_per_s == 0.0:
            return self.start_Nmm
        if self.relaxation_per_s == math.inf:  # b_theta = 0: the undamped static law at once
            return self.target_Nmm
        return self.target_Nmm + (self.start_Nmm - self.target_Nmm) * math.exp(-self.relaxation_per_s * after_s)

    def mean_torque_Nmm(self, start_s: float, end_s: float) -> float:
        """The mean of tau over [start_s, end_s] after the sample (N*mm): tends to the target as
        the relaxation grows (at b_theta -> 0), where tau's value at the sample does not."""
        rate = self.relaxation_per_s
        if rate == 0.0:
            return self.start_Nmm
        if rate == math.inf:
            return self.target_Nmm
        decay = math.exp(-rate * start_s) * -math.expm1(-rate * (end_s - start_s)) / (rate * (end_s - start_s))
        return self.target_Nmm + (self.start_Nmm - self.target_Nmm) * decay


def _gains(poles, order: int, what: str):
    poles = np.atleast_1d(np.asarray(poles, dtype=complex))
    if poles.size == 1:
        poles = np.repeat(poles, order)
    if poles.size != order:
        raise StudyError(f"{what} loop of order {order} needs 1 or {order} poles, got {poles.size}")
    return [float(g) for g in hurwitz_gains(poles)]


# ----------------------------------------------------------------------------------- simulation

@dataclass(frozen=True)
class SimulationSettings:
    """Closed-loop run settings.

    Attributes:
        duration_s: simulated time (s).
        sample_rate_Hz: controller rate (Hz); None for continuous feedback (every RK4 stage).
        step_s: RK4 step (s); with a sample rate it is rounded so that a sample holds whole steps.
        position_noise_rad, velocity_noise_rad_per_s: standard deviations of the white noise added
            to the measured positions (q, theta_a, theta_b) and velocities at each sample.
        seed: of the noise generator.
        initial_position_offset_rad: the plant starts this far from the position reference.
    """

    duration_s: float
    sample_rate_Hz: float | None = 1000.0
    step_s: float = 5e-4
    position_noise_rad: float = 0.0
    velocity_noise_rad_per_s: float = 0.0
    seed: int = 0
    initial_position_offset_rad: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise StudyError(f"duration must be positive, got {self.duration_s} s")
        if self.sample_rate_Hz is not None and not (math.isfinite(self.sample_rate_Hz) and self.sample_rate_Hz > 0):
            raise StudyError(f"sample_rate_Hz must be positive, got {self.sample_rate_Hz} Hz")
        if not (math.isfinite(self.step_s) and self.step_s > 0):
            raise StudyError(f"integration step must be positive, got {self.step_s} s")
        rate = max(1.0 / self.step_s, self.sample_rate_Hz or 0.0)
        if self.duration_s * rate > MAX_STEPS_PER_RUN:
            raise StudyError(f"duration x rate (the sample rate or 1/step) = {self.duration_s:.4g} s x {rate:.4g} Hz = "
                             f"{self.duration_s * rate:.3g} steps per run, at most {MAX_STEPS_PER_RUN}")
        if min(self.position_noise_rad, self.velocity_noise_rad_per_s) < 0:
            raise StudyError("noise standard deviations must be >= 0")
        if (self.position_noise_rad or self.velocity_noise_rad_per_s) and self.sample_rate_Hz is None:
            raise StudyError("measurement noise needs a sample rate (sample_rate_Hz)")


@dataclass
class ElbowRun:
    """One closed-loop run; arrays per recorded instant (every sample or every continuous step)."""

    case: str
    time_s: np.ndarray
    position_rad: np.ndarray
    position_reference_rad: np.ndarray
    stiffness_Nmm_per_rad: np.ndarray
    stiffness_reference_Nmm_per_rad: np.ndarray
    motor_torque_Nmm: np.ndarray  # columns tau_a, tau_b (applied, after the limit)
    linear_error: np.ndarray  # z_d - z, columns of z_q then z_k
    saturated_fraction: float
    deflection_range_rad: tuple[float, float]
    cte_range_rad: tuple[float, float]
    label: str = ""
    experiment: str = ""

    @property
    def position_error_rad(self) -> np.ndarray:
        return self.position_rad - self.position_reference_rad

    @property
    def stiffness_error_Nmm_per_rad(self) -> np.ndarray:
        return self.stiffness_Nmm_per_rad - self.stiffness_reference_Nmm_per_rad

    @property
    def within_cte_range(self) -> bool:
        return bool(self.deflection_range_rad[0] >= self.cte_range_rad[0] - 1e-12
                and self.deflection_range_rad[1] <= self.cte_range_rad[1] + 1e-12)

    def metrics(self) -> dict:
        position = np.degrees(self.position_error_rad)
        stiffness = self.stiffness_error_Nmm_per_rad
        return {
            "rms_position_error_deg": float(np.sqrt(np.mean(position**2))),
            "peak_position_error_deg": float(np.abs(position).max()),
            "rms_stiffness_error_Nmm_per_rad": float(np.sqrt(np.mean(stiffness**2))),
            "peak_stiffness_error_Nmm_per_rad": float(np.abs(stiffness).max()),
            "peak_motor_torque_Nmm": float(np.abs(self.motor_torque_Nmm).max()),
            "saturated_fraction": self.saturated_fraction,
            "deflection_range_deg": [math.degrees(v) for v in self.deflection_range_rad],
            "within_cte_range": self.within_cte_range,
        }


def simulate(plant: ElbowPlant, controller: ElbowController, position_reference, stiffness_reference,
             settings: SimulationSettings) -> ElbowRun:
    """Run the closed loop from rest on the reference (plus the initial offset)."""
    r_q0, r_k0 = position_reference(0.0), stiffness_reference(0.0)
    X = list(plant.rest_state(r_q0[0] + settings.initial_position_offset_rad, r_k0[0]))
    xc = controller.initial_state(X)
    rng = np.random.default_rng(settings.seed)
    if settings.sample_rate_Hz is None:
        substeps, step = 1, settings.step_s
        relaxation = controller.held_law(X, xc, r_q0, r_k0).relaxation_per_s
        if relaxation * step > RK4_STABLE_STEP:
            raise StudyError(f"case {controller.case}: its compensator relaxes at {relaxation:.3g} 1/s, too fast for "
                             f"continuous feedback with a {step:g} s step; give a sample rate")
        samples = math.ceil(settings.duration_s / step - 1e-9)
    else:
        period = 1.0 / settings.sample_rate_Hz
        substeps = max(1, round(period / settings.step_s))
        step = period / substeps
        samples = math.ceil(settings.duration_s * settings.sample_rate_Hz - 1e-9)
    record = _Recorder()
    saturated = 0
    deflection = [math.inf, -math.inf]
    clipped = False

    def derivative(state, tau, tau_k):
        nonlocal clipped
        tau_a, tau_b, was_clipped = plant.limit(tau, tau_k)
        clipped = clipped or was_clipped
        return plant.derivative(state, tau_a, tau_b)

    for n in range(samples + 1):
        t = n * step * substeps
        r_q, r_k = position_reference(t), stiffness_reference(t)
        measured = X
        if settings.position_noise_rad or settings.velocity_noise_rad_per_s:
            noise = rng.standard_normal(6) * np.tile([settings.position_noise_rad, settings.velocity_noise_rad_per_s], 3)
            measured = [a + b for a, b in zip(X, noise)]
        law = controller.held_law(measured, xc, r_q, r_k)
        record.add(t, X, xc, r_q, r_k, plant.limit(law.mean_torque_Nmm(0.0, step), law.stiffness_input_Nmm)[:2], plant,
                   controller)
        q, _, ta, _, tb, _ = X
        deflection = [min(deflection[0], ta - q, tb + q), max(deflection[1], ta - q, tb + q)]
        if n == samples:
            break
        clipped = False
        if settings.sample_rate_Hz is None:
            X, xc = _rk4_continuous(X, xc, t, step, controller, position_reference, stiffness_reference, derivative)
        else:
            for i in range(substeps):
                X = _rk4_held(X, i * step, step, law, derivative)
            if xc:
                xc = [law.torque_Nmm(step * substeps)]
        saturated += clipped
        if not all(math.isfinite(v) for v in X):
            raise SolverError(f"case {controller.case}: the closed loop diverged at t = {t:.3f} s")
    return record.result(controller.case, saturated / max(samples, 1), tuple(deflection), plant.cte.range_rad)


def _rk4_held(X, offset, h, law, derivative):
    """One RK4 step with the sample's law: tau_k held, tau its mean over the step (a compensator
    that relaxes within the step acts through that mean)."""
    tau, tau_k = law.mean_torque_Nmm(offset, offset + h), law.stiffness_input_Nmm
    k1 = derivative(X, tau, tau_k)
    k2 = derivative([x + 0.5 * h * d for x, d in zip(X, k1)], tau, tau_k)
    k3 = derivative([x + 0.5 * h * d for x, d in zip(X, k2)], tau, tau_k)
    k4 = derivative([x + h * d for x, d in zip(X, k3)], tau, tau_k)
    return [x + h / 6.0 * (a + 2 * b + 2 * c + d) for x, a, b, c, d in zip(X, k1, k2, k3, k4)]


def _rk4_continuous(X, xc, t, h, controller, position_reference, stiffness_reference, derivative):
    """One RK4 step of plant and controller state with the law evaluated at every stage."""

    def full(state, controller_state, time):
        tau, tau_k, rate = controller.control(state, controller_state, position_reference(time),
                                              stiffness_reference(time))
        return list(derivative(state, tau, tau_k)) + ([rate] if controller_state else [])

    Y = list(X) + list(xc)
    n = len(X)
    k1 = full(Y[:n], Y[n:], t)
    Y2 = [y + 0.5 * h * d for y, d in zip(Y, k1)]
    k2 = full(Y2[:n], Y2[n:], t + 0.5 * h)
    Y3 = [y + 0.5 * h * d for y, d in zip(Y, k2)]
    k3 = full(Y3[:n], Y3[n:], t + 0.5 * h)
    Y4 = [y + h * d for y, d in zip(Y, k3)]
    k4 = full(Y4[:n], Y4[n:], t + h)
    Y = [y + h / 6.0 * (a + 2 * b + 2 * c + d) for y, a, b, c, d in zip(Y, k1, k2, k3, k4)]
    return Y[:n], Y[n:]


class _Recorder:
    """Rows of time, position, stiffness, applied motor torques and linear-coordinate errors."""

    def __init__(self):
        self.rows = []

    def add(self, t, X, xc, r_q, r_k, motor_torques, plant, controller):
        z_q, z_k = controller.linear_coordinates(X, xc)
        k0 = 2.0 * controller.model.a1_Nmm_per_rad
        error = [r - z for r, z in zip(r_q, z_q)] + [r_k[0] - k0 - z_k[0], r_k[1] - z_k[1]]
        self.rows.append((t, X[0], r_q[0], plant.stiffness_Nmm_per_rad(X), r_k[0], *motor_torques, *error))

    def result(self, case, saturated_fraction, deflection, cte_range) -> ElbowRun:
        data = np.array(self.rows)
        return ElbowRun(case=case, time_s=data[:, 0], position_rad=data[:, 1], position_reference_rad=data[:, 2],
                        stiffness_Nmm_per_rad=data[:, 3], stiffness_reference_Nmm_per_rad=data[:, 4],
                        motor_torque_Nmm=data[:, 5:7], linear_error=data[:, 7:],
                        saturated_fraction=float(saturated_fraction), deflection_range_rad=deflection,
                        cte_range_rad=tuple(cte_range))
