"""VS-Wrist closed loop (seed 001, Sects. 6 and 8.5): motor P control, quasi-static coupler, PS unit.

Controller (Sect. 6). At every sample the references of the three leg motors are eq 22,
Theta_ref = IK_1(u_c) - q1_neutral + delta_ref (u_c with the study's eqs 25-26 calibration), and of
the pronation/supination (PS) motor theta_PS_ref; eq 23 (eq 24 for the PS motor) turns the error
between the reference and the encoder reading into the command Theta_cmd = K_P (Theta_ref - Theta).
The command is held between samples (zero-order hold at ``sample_rate_Hz``).

Motor model (stated, not from the paper). Theta_cmd is read as a speed command at the gearbox output
(K_P in 1/s), so a motor follows its reference as a first-order lag of time constant 1/K_P; the
default K_P = ln 9 / 0.15 s gives the measured 10-90 % rise time t_rise = 0.15 s of Sect. 8.2.
The speed is clipped to +-``speed_limit_rad_per_s`` (no-load speed at the output: the paper gives
none; about 10 000 rpm of the DCX19S over the ratio 420 is 2.5 rad/s). The worm gear is
non-backdrivable: the transmission torque never turns a motor, and a motor whose load torque has
reached the limit (the firmware current limit at tau_lim = 1351 N*mm, Sect. 5.1 and 8.4) stalls as
long as the command would load it further; unloading motions stay free. Motor inertia and electrical
time constants (milliseconds) are neglected against 1/K_P = 68 ms. Encoders quantise Theta to
``encoder_resolution_rad`` (AS5045, 12 bit: 0.0879 deg). No random noise.

Coupler (quasi-static). The paper gives no link or coupler inertia; with the Sect. 8.5 payload
(640 g at 78.2 mm, 3.9 N*mm*s^2) and K_u of about 600 N*mm/rad the slowest mode is near 2 Hz, well
above the circle frequencies used (0.25 Hz), so the coupler sits in its elastic equilibrium at
every sample: dU/du = E^T w_ext of :class:`ctedesign.wrist.statics.Wrist` with the motors held at
their current angles. Each transmission's torque comes from a cubic Hermite table of the closed form
(:class:`TabulatedTransmission`, exact values and slopes at the nodes) to keep a sample near 1 ms.

Experiment (Sect. 8.5). At each preload the wrist first co-contracts at the neutral posture (delta_ref
ramps in, as in Sect. 8.4), then spirals out onto a circle of posture references u = c + r (cos phi,
sin phi) (c = 0 in the paper; any circle inside the workspace) and tracks it, unloaded and with the
payload. The motor references of consecutive samples are on one IK branch (each sample's is the
branch nearest the last command), so they stay continuous past leg A's q1 = 180 deg (alpha_z = 45 deg). On the circle samples, eq 28 Delta w_u =
K_u Delta u, with Delta u the loaded minus the unloaded posture and Delta w_u = E^T w_ext at the
loaded one (the unloaded runs carry no external wrench), is solved by least squares for K_u and
compared with the model's K_u (:meth:`Wrist.stiffness`) averaged along the unloaded circle (the
paper's constant-stiffness assumption over a trial).
"""

import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ..errors import CtedesignError, SolverError, StudyError
from .control import motor_references, proportional_command
from .kinematics import PostureLimitError, coupler_transform, unbounded
from .statics import (FIRST_DERIVATIVE_STEP_RAD, GRAVITY_MM_PER_S2, Payload, Wrist, first_joint_gradient,
                             check_preload)
from .transmission import TransmissionDesign
from ..references import blend

#: node spacing of the transmission table (rad); see the tests for its error
TABLE_STEP_RAD = 0.005
#: one-sided slopes at a kink are taken this far inside the piece (rad)
KINK_OFFSET_RAD = 1e-9
#: equilibrium residual relative to the torques and the payload moment: well above the round-off of
#: the finite-difference gradients (about 1e-10 of the torques), far below anything measurable
EQUILIBRIUM_TOLERANCE = 1e-8
MAX_NEWTON_ITERATIONS = 25
#: a Newton step that shrinks the residual by less than this factor triggers a fresh Jacobian
JACOBIAN_REFRESH_RATIO = 0.2
#: rise time of the motor position loop measured in Sect. 8.2 (s)
PAPER_RISE_TIME_S = 0.15
PAPER_GAIN_PER_S = math.log(9.0) / PAPER_RISE_TIME_S
#: samples of the model K_u per circle (the mean along the unloaded circle)
MODEL_STIFFNESS_SAMPLES = 36
#: most controller samples (sample rate x duration) of one run: about 40 s of simulation
MAX_SAMPLES_PER_RUN = 20_000


# ------------------------------------------------------------------------------------ settings
@dataclass(frozen=True)
class WristControlSettings:
    """Controller, motors and the Sect. 8.5 experiment (study table ``[wrist_control]``; rad, s).

    Attributes:
        sample_rate_Hz: rate of the P law (the paper's Simulink loop ran at up to 200 Hz).
        motor_gain_per_s: K_P of eq 23 (1/s), a speed command per rad of error.
        ps_gain_per_s: K_PS of eq 24 (1/s).
        speed_limit_rad_per_s: largest motor speed at the gearbox output (rad/s).
        encoder_resolution_rad: quantum of the motor encoders (rad); 0 for exact readings.
        preloads_rad: delta_ref of the four stiffness levels S1..S4 (rad).
        circle_radius_rad: radius r of the posture circle in (alpha_y, alpha_z) (rad).
        circle_center_rad: its centre c in (alpha_y, alpha_z) (rad); the circle must stay inside the
            workspace (kinematics.tilt_limit), checked when the references are built.
        circle_period_s: time of one circle (s).
        circles: full circles tracked after the approach (the measured part).
        preload_ramp_s: co-contraction at the neutral posture before the motion (s).
        approach_s: spiral from the neutral posture out to the circle (s).
        ps_amplitude_rad: amplitude of the PS reference, one sine period per circle (rad).
        equalize_unloaded: shift the posture references so that the model's unloaded circles are the
            same at every preload (Sect. 8.5); False: eq 22 with the study's eqs 25-26 calibration.
    """

    sample_rate_Hz: float = 200.0
    motor_gain_per_s: float = PAPER_GAIN_PER_S
    ps_gain_per_s: float = PAPER_GAIN_PER_S
    speed_limit_rad_per_s: float = 2.5
    encoder_resolution_rad: float = 2.0 * math.pi / 4096
    preloads_rad: tuple[float, ...] = (0.0, 0.2, 0.35, 0.5)
    circle_radius_rad: float = math.radians(15.0)
    circle_center_rad: tuple[float, float] = (0.0, 0.0)
    circle_period_s: float = 4.0
    circles: int = 1
    preload_ramp_s: float = 1.0
    approach_s: float = 1.0
    ps_amplitude_rad: float = math.radians(45.0)
    equalize_unloaded: bool = True

    def __post_init__(self):
        for name, unit in (("sample_rate_Hz", "Hz"), ("motor_gain_per_s", "1/s"), ("ps_gain_per_s", "1/s"),
                           ("speed_limit_rad_per_s", "rad/s"), ("circle_radius_rad", "rad"),
                           ("circle_period_s", "s"), ("preload_ramp_s", "s"), ("approach_s", "s")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise StudyError(f"wrist_control.{name} must be positive, got {value} {unit}")
        for name in ("encoder_resolution_rad", "ps_amplitude_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise StudyError(f"wrist_control.{name} must be zero or positive, got {value} rad")
        center = tuple(float(c) for c in self.circle_center_rad)
        if len(center) != 2 or not all(math.isfinite(c) for c in center):
            raise StudyError(f"wrist_control.circle_center must be two finite angles (alpha_y, alpha_z), got {center!r}")
        object.__setattr__(self, "circle_center_rad", center)
        if not isinstance(self.equalize_unloaded, bool):
            raise StudyError(f"wrist_control.equalize_unloaded must be true or false, got {self.equalize_unloaded!r}")
        if isinstance(self.circles, bool) or not isinstance(self.circles, int) or self.circles < 1:
            raise StudyError(f"wrist_control.circles must be a whole number >= 1, got {self.circles!r}")
        preloads = tuple(float(p) for p in self.preloads_rad)
        if not preloads or not all(math.isfinite(p) and p >= 0 for p in preloads):
            raise StudyError(f"wrist_control.preloads must be zero or positive angles, got {preloads!r}")
        object.__setattr__(self, "preloads_rad", preloads)
        samples = self.sample_rate_Hz * self.duration_s
        if samples > MAX_SAMPLES_PER_RUN:
            raise StudyError(f"wrist_control: sample rate x duration = {self.sample_rate_Hz:.4g} Hz x {self.duration_s:.4g} s "
                             f"= {samples:.3g} samples per run, at most {MAX_SAMPLES_PER_RUN} (lower --sample-rate)")
        for name, gain in (("motor_gain_per_s", self.motor_gain_per_s), ("ps_gain_per_s", self.ps_gain_per_s)):
            if gain / self.sample_rate_Hz >= 1.0:
                raise StudyError(f"wrist_control.{name} = {gain:g} 1/s with a {self.sample_rate_Hz:g} Hz loop: "
                                 "K_P / rate must stay below 1 for a smooth sampled P loop")

    def quick(self) -> "WristControlSettings":
        """A coarse version for smoke runs and quick reports: 50 Hz, a 2 s circle, 0.5 s ramps."""
        return dataclasses.replace(self, sample_rate_Hz=min(self.sample_rate_Hz, 50.0), circle_period_s=2.0,
                                   circles=1, preload_ramp_s=0.5, approach_s=0.5)

    @property
    def circle_start_s(self) -> float:
        return self.preload_ramp_s + self.approach_s

    @property
    def duration_s(self) -> float:
        return self.circle_start_s + self.circles * self.circle_period_s

    def posture_reference(self, t: float) -> np.ndarray:
        """u_ref = w(t) (c + r (cos phi, sin phi)), phi = 2 pi (t - ramp) / period: from the neutral
        posture the path spirals out onto the circle of centre c over the approach (rad)."""
        phase = 2.0 * math.pi * (t - self.preload_ramp_s) / self.circle_period_s
        weight = blend(t, self.preload_ramp_s, self.approach_s)[0]
        return weight * (np.array(self.circle_center_rad)
                         + self.circle_radius_rad * np.array([math.cos(phase), math.sin(phase)]))

    def preload_reference(self, t: float, preload: float) -> float:
        """delta_ref blending from 0 to ``preload`` over the preload ramp (rad)."""
        return preload * blend(t, 0.0, self.preload_ramp_s)[0]

    def ps_reference(self, t: float) -> float:
        """theta_PS_ref: one sine period per circle from the start of the approach (rad)."""
        phase = 2.0 * math.pi * (t - self.preload_ramp_s) / self.circle_period_s
        return self.ps_amplitude_rad * blend(t, self.preload_ramp_s, self.approach_s)[0] * math.sin(phase)


# ------------------------------------------------------------------------------ transmission
class TabulatedTransmission:
    """Torque and stiffness of a :class:`TransmissionDesign` from a cubic Hermite table over its lever
    travel (exact closed-form values and slopes at nodes every TABLE_STEP_RAD, plus the slack points
    where the stiffness has a kink); the interface :class:`Wrist` uses (N*mm, N*mm/rad, rad)."""

    def __init__(self, design: TransmissionDesign, step_rad: float = TABLE_STEP_RAD):
        travel = design.deflection_range_rad
        self.deflection_range_rad = travel
        self.motor_torque_limit_Nmm = design.motor_torque_limit_Nmm
        from scipy.interpolate import CubicHermiteSpline, PPoly  # not on the import path of the loaders

        slack = design.slack_deflection_rad
        edges = [-travel] + [k for k in (-slack, slack) if abs(k) < travel] + [travel]
        breaks, coefficients = [edges[0]], []
        for low, high in zip(edges, edges[1:]):
            # the stiffness jumps where a branch goes slack: each piece takes its one-sided slopes
            nodes = np.linspace(low, high, max(2, int(math.ceil((high - low) / step_rad)) + 1))
            inside = np.clip(nodes, low + KINK_OFFSET_RAD, high - KINK_OFFSET_RAD)
            torque = [design.torque_Nmm(d) for d in nodes]
            slope = [-design.stiffness_Nmm_per_rad(d) for d in inside]
            piece = CubicHermiteSpline(nodes, torque, slope)
            breaks.extend(piece.x[1:])
            coefficients.append(piece.c)
        self._torque = PPoly(np.hstack(coefficients), np.array(breaks))
        self._stiffness = self._torque.derivative()

    def _check(self, delta):
        if np.any(np.abs(delta) > self.deflection_range_rad):
            worst = float(np.max(np.abs(delta)))
            raise SolverError(f"a transmission deflects {worst:.4f} rad, beyond its lever travel "
                              f"{self.deflection_range_rad:.4f} rad (end stop)")

    def torque_Nmm(self, delta):
        self._check(delta)
        return float(self._torque(delta)) if np.ndim(delta) == 0 else self._torque(delta)

    def stiffness_Nmm_per_rad(self, delta):
        self._check(delta)
        value = -self._stiffness(delta)
        return float(value) if np.ndim(delta) == 0 else value

    def joint_state(self, delta: float) -> dict:
        return dict(torque_Nmm=self.torque_Nmm(delta), stiffness_Nmm_per_rad=self.stiffness_Nmm_per_rad(delta))


@lru_cache(maxsize=8)
def tabulated_transmission(design: TransmissionDesign) -> TabulatedTransmission:
    """One table per transmission design (it takes a few hundred closed-form solves)."""
    return TabulatedTransmission(design)


# --------------------------------------------------------------------------------- the plant
class QuasiStaticCoupler:
    """The coupler in elastic equilibrium for given motor angles, with or without the payload.

    Quasi-Newton on dU/du - E^T w_ext = 0 from a linear prediction of the last solutions: the
    Jacobian K_u - d(E^T w_ext)/du is computed when needed, updated by Broyden's rule after each
    good step, and recomputed when a step shrinks the residual by less than JACOBIAN_REFRESH_RATIO.
    """

    def __init__(self, wrist: Wrist, payload: Payload | None):
        self.wrist = Wrist(wrist.geometry, tabulated_transmission(wrist.transmission))
        self.payload = payload if payload is not None and payload.mass_t > 0 else None
        self._jacobian = None

    def residual(self, posture, motors) -> np.ndarray:
        """dU/du - E^T w_ext (N*mm)."""
        elastic, external = self.wrist.generalized_forces(posture, motors, self.payload)
        return elastic - external

    def _scale(self, posture, motors) -> float:
        """What the residual tolerance is relative to: 1 N*mm + the joint torques + the payload's
        largest moment (N*mm)."""
        torques = self.wrist.transmission.torque_Nmm(self.wrist.deflections(posture, motors))
        moment = 0.0 if self.payload is None else self.payload.mass_t * GRAVITY_MM_PER_S2 * abs(self.payload.arm_mm)
        return 1.0 + float(np.sum(np.abs(torques))) + moment

    def _refresh_jacobian(self, posture, motors):
        jacobian = self.wrist.stiffness(posture, motors)
        if self.payload is not None:
            h = 10 * FIRST_DERIVATIVE_STEP_RAD
            external = [self.wrist.generalized_forces(posture + h * e, motors, self.payload)[1]
                        - self.wrist.generalized_forces(posture - h * e, motors, self.payload)[1] for e in np.eye(2)]
            jacobian = jacobian - np.column_stack(external) / (2 * h)
        self._jacobian = np.linalg.inv(jacobian)

    def _broyden_update(self, step, change):
        """Good Broyden update of the inverse Jacobian from a step (rad) and its residual change (N*mm)."""
        inverse = self._jacobian
        projected = step @ inverse @ change
        if abs(projected) > 1e-300:
            self._jacobian = inverse + np.outer(step - inverse @ change, step @ inverse) / projected

    def solve(self, motors, guess) -> np.ndarray:
        """Equilibrium posture u (rad) for the motor angles ``motors`` (rad, zero at the neutral posture)."""
        posture = np.array(guess, float)
        residual = self.residual(posture, motors)
        tolerance = EQUILIBRIUM_TOLERANCE * self._scale(posture, motors)
        if self._jacobian is None:
            self._refresh_jacobian(posture, motors)
        for _ in range(MAX_NEWTON_ITERATIONS):
            size = float(np.max(np.abs(residual)))
            if size <= tolerance:
                return posture
            trial = posture - self._jacobian @ residual
            try:
                trial_residual = self.residual(trial, motors)
                trial_size = float(np.max(np.abs(trial_residual)))
            except CtedesignError:
                trial_residual, trial_size = None, math.inf
            if trial_size > JACOBIAN_REFRESH_RATIO * size:
                self._refresh_jacobian(posture, motors)
                if trial_size >= size:
                    continue  # retry from the same posture with the fresh Jacobian
            else:
                self._broyden_update(trial - posture, trial_residual - residual)
            posture, residual = trial, trial_residual
        raise SolverError(f"the coupler found no elastic equilibrium near u = {np.degrees(guess).round(2).tolist()} deg "
                          f"(residual {float(np.max(np.abs(residual))):.3g} N*mm)")


# ------------------------------------------------------------------------------------ motors
def motor_speeds(settings: WristControlSettings, commands, load_torques, torque_limit_Nmm: float) -> np.ndarray:
    """Speeds (rad/s) the motors run at for the eq 23/24 commands ``commands`` (rad/s) under the
    transmission torques ``load_torques`` on their shafts (N*mm; 0 for the PS motor): clipped to the
    speed limit, zero while a motor at the torque limit would be loaded further (the load torque
    opposes a motion of the same sign as -load)."""
    speeds = np.clip(np.asarray(commands, float), -settings.speed_limit_rad_per_s, settings.speed_limit_rad_per_s)
    loads = np.asarray(load_torques, float)
    stalled = (np.abs(loads) >= torque_limit_Nmm) & (speeds * loads < 0)
    speeds[stalled] = 0.0
    return speeds


def quantized(angles, resolution_rad: float) -> np.ndarray:
    """Encoder reading of ``angles`` (rad)."""
    angles = np.asarray(angles, float)
    return angles if resolution_rad == 0 else np.round(angles / resolution_rad) * resolution_rad


# ------------------------------------------------------------------------------------- a run
@dataclass
class WristRun:
    """Time series of one circle run (rad, N*mm, s); rows are samples at the controller rate."""

    preload_rad: float
    loaded: bool
    time_s: np.ndarray
    posture_reference_rad: np.ndarray  # n x 2
    posture_rad: np.ndarray  # n x 2, the coupler's equilibrium
    motor_reference_rad: np.ndarray  # n x 4: legs A, B, C and PS
    motor_rad: np.ndarray  # n x 4
    joint_torque_Nmm: np.ndarray  # n x 3, transmission torque on each first joint
    stalled: np.ndarray  # n x 3, motor held by the torque limit
    circle: np.ndarray = field(repr=False, default=None)  # mask of the measured circle samples

    def metrics(self) -> dict:
        """Deviation from the posture reference and motor tracking over the measured circle (deg)."""
        c = self.circle
        deviation = np.degrees(np.linalg.norm(self.posture_rad[c] - self.posture_reference_rad[c], axis=1))
        radius = np.degrees(np.linalg.norm(self.posture_rad[c], axis=1))
        motor_error = np.degrees(self.motor_reference_rad[c, :3] - self.motor_rad[c, :3])
        ps_error = np.degrees(self.motor_reference_rad[c, 3] - self.motor_rad[c, 3])
        return dict(
            preload_rad=self.preload_rad, loaded=self.loaded,
            rms_deviation_deg=float(np.sqrt(np.mean(deviation**2))), peak_deviation_deg=float(deviation.max()),
            mean_radius_deg=float(radius.mean()),
            rms_motor_error_deg=float(np.sqrt(np.mean(motor_error**2))),
            rms_ps_error_deg=float(np.sqrt(np.mean(ps_error**2))),
            peak_motor_torque_Nmm=float(np.abs(self.joint_torque_Nmm).max()),
            stalled_fraction=float(self.stalled.any(axis=1).mean()),
        )


@dataclass(frozen=True)
class CircleReference:
    """The references of one preload's runs at the controller samples (s, rad)."""

    preload_rad: float
    time_s: np.ndarray
    posture_rad: np.ndarray  # n x 2, u_ref
    motor_rad: np.ndarray  # n x 4, Theta_ref of legs A, B, C (eq 22) and theta_PS_ref


def circle_reference(wrist: Wrist, preload: float, settings: WristControlSettings, calibration=None) -> CircleReference:
    """Sampled references of a circle run at ``preload`` (rad).

    With ``settings.equalize_unloaded`` the posture fed to eq 22 is, at every sample, the u_c whose
    motor references put the model's unloaded equilibrium exactly on u_ref (so every preload tracks
    the same unloaded circle, the Sect. 8.5 protocol); else it is eq 25-26 with ``calibration``.
    """
    geometry = wrist.geometry
    count = int(round(settings.duration_s * settings.sample_rate_Hz)) + 1
    times = np.arange(count) / settings.sample_rate_Hz
    postures, motors = np.zeros((count, 2)), np.zeros((count, 4))
    fast = Wrist(geometry, tabulated_transmission(wrist.transmission))
    shift, previous = np.zeros(2), None
    for k, t in enumerate(times):
        u_ref, delta_ref = settings.posture_reference(t), settings.preload_reference(t, preload)
        try:
            coupler_transform(geometry, u_ref)
        except PostureLimitError as error:
            raise StudyError(f"wrist_control.circle_radius / circle_center: the path leaves the workspace at "
                             f"t = {t:.3f} s: {error}") from None
        try:
            if settings.equalize_unloaded:
                # u_ref + shift only computes motor angles: it may lie past the tilt limit, not past the legs
                shift = equalizing_shift(fast, u_ref, delta_ref, shift)
                legs = motor_references(unbounded(geometry), u_ref + shift, delta_ref, previous=previous)
            else:
                legs = motor_references(geometry, u_ref, delta_ref, calibration, previous=previous)
        except PostureLimitError as error:
            raise StudyError(f"no motor references hold the coupler at u_ref = {np.degrees(u_ref).round(2).tolist()} "
                             f"deg (t = {t:.3f} s, preload {delta_ref:.3f} rad): {error}") from None
        postures[k], motors[k], previous = u_ref, np.append(legs, settings.ps_reference(t)), legs
    return CircleReference(preload_rad=float(preload), time_s=times, posture_rad=postures, motor_rad=motors)


def equalizing_shift(wrist: Wrist, posture, preload: float, guess) -> np.ndarray:
    """s (rad) such that the motors at eq 22 for u + s hold the unloaded coupler in equilibrium at u.

    Solves dU/du(u; Theta(u + s)) = 0 by Newton's method; dU/du changes with s through the
    deflections, d(dU/du)/ds = -J^T diag(K) J_s with J, J_s the first-joint gradients at u, u + s.
    """
    shift = np.array(guess, float)
    gradient = first_joint_gradient(wrist.geometry, posture)
    transmission = wrist.transmission
    command_geometry = unbounded(wrist.geometry)
    for _ in range(MAX_NEWTON_ITERATIONS):
        motors = motor_references(command_geometry, posture + shift, preload)
        deflections = wrist.deflections(posture, motors)
        torques = transmission.torque_Nmm(deflections)
        residual = -gradient.T @ torques
        if float(np.max(np.abs(residual))) <= EQUILIBRIUM_TOLERANCE * (1.0 + float(np.sum(np.abs(torques)))):
            return shift
        stiffness = transmission.stiffness_Nmm_per_rad(deflections)
        jacobian = -gradient.T @ (stiffness[:, None] * first_joint_gradient(wrist.geometry, posture + shift))
        shift = shift - np.linalg.solve(jacobian, residual)
    raise SolverError(f"no posture reference holds the unloaded coupler at u = {np.degrees(posture).round(2).tolist()} "
                      f"deg with preload {preload:.3f} rad")


def simulate_circle(wrist: Wrist, payload: Payload | None, reference: CircleReference,
                    settings: WristControlSettings) -> WristRun:
    """One Sect. 8.5 run tracking ``reference``, with ``payload`` hanging from the coupler or None."""
    coupler = QuasiStaticCoupler(wrist, payload)
    limit = wrist.transmission.motor_torque_limit_Nmm
    period = 1.0 / settings.sample_rate_Hz
    count = len(reference.time_s)
    postures, motors = np.zeros((count, 2)), np.zeros((count, 4))
    torques, stalled = np.zeros((count, 3)), np.zeros((count, 3), bool)
    theta = np.zeros(4)
    posture = previous = np.zeros(2)
    for k in range(count):
        guess = 2 * posture - previous if k > 1 else posture
        previous, posture = posture, coupler.solve(theta[:3], guess)
        joint = coupler.wrist.transmission.torque_Nmm(wrist.deflections(posture, theta[:3]))
        measured = quantized(theta, settings.encoder_resolution_rad)
        target = reference.motor_rad[k]
        commands = np.append(proportional_command(settings.motor_gain_per_s, target[:3], measured[:3]),
                             proportional_command(settings.ps_gain_per_s, target[3], measured[3]))
        # the transmission acts on the motor shaft with -tau_joint (eq 20); the PS motor carries no load here
        speeds = motor_speeds(settings, commands, np.append(-joint, 0.0), limit)
        postures[k], motors[k], torques[k] = posture, theta, joint
        stalled[k] = (speeds[:3] == 0.0) & (commands[:3] != 0.0)
        theta = theta + period * speeds
    circle = reference.time_s >= settings.circle_start_s - 1e-12
    return WristRun(preload_rad=reference.preload_rad, loaded=coupler.payload is not None, time_s=reference.time_s,
                    posture_reference_rad=reference.posture_rad, posture_rad=postures,
                    motor_reference_rad=reference.motor_rad, motor_rad=motors, joint_torque_Nmm=torques,
                    stalled=stalled, circle=circle)


# ------------------------------------------------------------------------- identification
@dataclass
class StiffnessIdentification:
    """Eq 28 at one preload: K_u fitted to the loaded/unloaded difference, beside the model's."""

    preload_rad: float
    identified_Nmm_per_rad: np.ndarray  # 2 x 2
    model_Nmm_per_rad: np.ndarray  # 2 x 2, mean along the unloaded circle
    model_spread: float  # largest relative deviation of the model K_u along the circle from its mean
    rms_load_deflection_deg: float
    peak_load_deflection_deg: float
    samples: int

    @property
    def relative_error(self) -> float:
        """||K_identified - K_model||_F / ||K_model||_F."""
        return float(np.linalg.norm(self.identified_Nmm_per_rad - self.model_Nmm_per_rad)
                     / np.linalg.norm(self.model_Nmm_per_rad))

    def to_dict(self) -> dict:
        return dict(preload_rad=self.preload_rad, identified_stiffness_Nmm_per_rad=self.identified_Nmm_per_rad.tolist(),
                    model_stiffness_Nmm_per_rad=self.model_Nmm_per_rad.tolist(),
                    identified_eigenvalues_Nmm_per_rad=np.linalg.eigvalsh(
                        0.5 * (self.identified_Nmm_per_rad + self.identified_Nmm_per_rad.T)).tolist(),
                    model_eigenvalues_Nmm_per_rad=np.linalg.eigvalsh(self.model_Nmm_per_rad).tolist(),
                    relative_error=self.relative_error, model_spread=self.model_spread,
                    rms_load_deflection_deg=self.rms_load_deflection_deg,
                    peak_load_deflection_deg=self.peak_load_deflection_deg, samples=self.samples)


def identify_stiffness(wrist: Wrist, payload: Payload, unloaded: WristRun, loaded: WristRun) -> StiffnessIdentification:
    """Solve eq 28, Delta w_u = K_u Delta u, by least squares over the circle samples."""
    c = unloaded.circle
    delta_u = (loaded.posture_rad[c] - unloaded.posture_rad[c]).T  # 2 x N
    fast = Wrist(wrist.geometry, tabulated_transmission(wrist.transmission))
    delta_w = np.array([fast.generalized_forces(u, m, payload)[1]
                        for u, m in zip(loaded.posture_rad[c], loaded.motor_rad[c, :3])]).T  # 2 x N
    if np.linalg.matrix_rank(delta_u) < 2:
        raise SolverError("eq 28 needs load deflections in two independent directions along the circle; "
                          "enlarge wrist_control.circle_radius")
    identified = np.linalg.solve(delta_u @ delta_u.T, delta_u @ delta_w.T).T
    picks = np.linspace(0, int(c.sum()) - 1, MODEL_STIFFNESS_SAMPLES).round().astype(int)
    postures, motors = unloaded.posture_rad[c][picks], unloaded.motor_rad[c][picks, :3]
    models = np.array([wrist.stiffness(u, m) for u, m in zip(postures, motors)])
    mean = models.mean(axis=0)
    spread = float(max(np.linalg.norm(k - mean) for k in models) / np.linalg.norm(mean))
    deflection = np.degrees(np.linalg.norm(delta_u, axis=0))
    return StiffnessIdentification(preload_rad=unloaded.preload_rad, identified_Nmm_per_rad=identified,
                                   model_Nmm_per_rad=mean, model_spread=spread,
                                   rms_load_deflection_deg=float(np.sqrt(np.mean(deflection**2))),
                                   peak_load_deflection_deg=float(deflection.max()), samples=int(c.sum()))


# ---------------------------------------------------------------------------- the experiment
@dataclass
class WristControlResult:
    """Every run of :func:`run_wrist_experiment` (unloaded then loaded per preload) and eq 28 per preload."""

    study: str
    settings: WristControlSettings
    runs: list[WristRun]
    identifications: list[StiffnessIdentification]

    def run(self, preload: float, loaded: bool) -> WristRun:
        return next(r for r in self.runs if r.preload_rad == preload and r.loaded == loaded)

    def table(self) -> list[dict]:
        """One row per preload: deviations unloaded and loaded (deg), identified and model K_u."""
        rows = []
        for ident in self.identifications:
            unloaded = self.run(ident.preload_rad, False).metrics()
            loaded = self.run(ident.preload_rad, True).metrics()
            rows.append(dict(
                unloaded_rms_deviation_deg=unloaded["rms_deviation_deg"],
                unloaded_peak_deviation_deg=unloaded["peak_deviation_deg"],
                loaded_rms_deviation_deg=loaded["rms_deviation_deg"],
                loaded_peak_deviation_deg=loaded["peak_deviation_deg"],
                unloaded_mean_radius_deg=unloaded["mean_radius_deg"], loaded_mean_radius_deg=loaded["mean_radius_deg"],
                rms_motor_error_deg=unloaded["rms_motor_error_deg"], rms_ps_error_deg=unloaded["rms_ps_error_deg"],
                peak_motor_torque_Nmm=max(unloaded["peak_motor_torque_Nmm"], loaded["peak_motor_torque_Nmm"]),
                stalled_fraction=max(unloaded["stalled_fraction"], loaded["stalled_fraction"]),
                **ident.to_dict()))
        return rows


def run_wrist_experiment(study, settings: WristControlSettings | None = None, preloads=None,
                         progress=None) -> WristControlResult:
    """The Sect. 8.5 experiment of a :class:`ctedesign.study.wrist.WristStudy`: for each preload
    (rad; default the settings' four) an unloaded and a loaded circle run and eq 28;
    ``progress(done, total)`` after each run."""
    settings = settings or getattr(study, "control", None) or WristControlSettings()
    preloads = tuple(settings.preloads_rad if preloads is None else preloads)
    if study.payload.mass_t <= 0:
        raise StudyError("the experiment needs a payload: [load] mass_kg must be positive")
    for preload in preloads:
        check_preload(study.transmission, preload, StudyError)
    runs, identifications = [], []
    for preload in preloads:
        pair = []
        reference = circle_reference(study.wrist, preload, settings, study.calibration)
        for payload in (None, study.payload):
            pair.append(simulate_circle(study.wrist, payload, reference, settings))
            runs.append(pair[-1])
            if progress:
                progress(len(runs), 2 * len(preloads))
        identifications.append(identify_stiffness(study.wrist, study.payload, *pair))
    return WristControlResult(study=study.name, settings=settings, runs=runs, identifications=identifications)
