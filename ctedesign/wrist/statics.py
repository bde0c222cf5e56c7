"""Statics and stiffness of the VS-Wrist parallel manipulator (seed 001, Sect. 3.5, Appendix A, Sect. 8.5).

Rigid statics (Appendix A): each leg is opened at its coupling joint (joint 4, axis n = z_3) and the
coupling point P lies on that axis at r_e from O_e (eq A2). Wrenches are (force; moment) in {S_b}
(N, N*mm). Leg Jacobians J_p (eq A1), the grasp matrix G (eq A5, moment about O_e), the constraint
bases H (eq A7) and the equilibrium tau = J^T H^T w~, w_ext = -G H^T w~ (eq A9) give the actuated
torques tau_a = tau_p(w_ext) + lambda N0 (eqs 15-17), N0 spanning the internal (co-contraction)
torques. The mechanism is over-constrained (three 4R legs give mobility 2 only through their special
geometry), so the reaction wrenches w~ are not unique beyond lambda; the actuated torques are, up to
lambda N0, and that is what is computed: the null space of [G H^T; J_unactuated^T H^T] mapped
through J_actuated^T H^T has rank one.

Correction: eq A7 spans the moments normal to n with the rows (-n_y, n_x, 0) and (-n_z, 0, n_x),
which become dependent when n_x = 0 (it happens for the joint-4 axes of the neutral posture); an
orthonormal basis of the plane normal to n is used instead (same span whenever eq A7 has full rank).

Elastic statics: the motors are non-backdrivable, so for motor angles theta the elastic energy is
U(u) = sum_i U_i(q1_i(u) - q1_neutral - theta_i) (transmission q1 measured from the neutral posture);
an external wrench w_ext at O_e does the virtual work w_ext . E(u) du with E = d(v_Oe, omega)/du. The
equilibrium solves dU/du = E^T w_ext, and the coupler stiffness in the minimal parametrisation is the
Hessian K_u = d2U/du2 = sum_i K_i j_i j_i^T - tau_i d2q1_i/du2 (j_i = dq1_i/du), the second term
being the geometric stiffness of the preload torques.
"""

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import CtedesignError, DesignError, SolverError
from .control import motor_references
from .kinematics import (
    LEG_NAMES,
    PostureLimitError,
    WristGeometry,
    angle_near,
    unbounded,
    coupler_transform,
    first_joint_angles,
    inverse_kinematics,
    leg_frames,
)
from .transmission import TransmissionDesign, TransmissionLimitError

#: gravitational acceleration in mm/s^2 (mass in tonne gives N)
GRAVITY_MM_PER_S2 = 9810.0
#: finite-difference steps (rad) for first and second derivatives of the closed-form kinematics:
#: central differences of smooth maps, truncation ~h^2 and round-off ~1e-16/h (or /h^2)
FIRST_DERIVATIVE_STEP_RAD = 1e-6
SECOND_DERIVATIVE_STEP_RAD = 1e-4
#: equilibrium residual tolerance on dU/du - E^T w_ext, relative to the sum of the joint
#: torques and the payload moment (N*mm)
EQUILIBRIUM_TOLERANCE = 1e-10
#: when no Newton step lowers the residual any more, it has reached the round-off floor of the
#: central-difference gradients (~1e-16 / FIRST_DERIVATIVE_STEP_RAD relative); accepted below this
EQUILIBRIUM_STALL_TOLERANCE = 1e-8
MAX_NEWTON_ITERATIONS = 30
#: continuation gives up when its step in the motor/load homotopy falls below this (fraction of the way)
MIN_CONTINUATION_STEP = 1e-3
#: the three first joints are actuated, joints 2-4 of each leg are not
ACTUATED = np.array([0, 4, 8])
UNACTUATED = np.array([i for i in range(12) if i not in (0, 4, 8)])


def skew(v) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0.0]])


def _normal_basis(n) -> np.ndarray:
    """Two orthonormal rows spanning the plane normal to the unit vector n."""
    helper = np.eye(3)[int(np.argmin(np.abs(n)))]
    first = np.cross(n, helper)
    first /= np.linalg.norm(first)
    return np.vstack([first, np.cross(n, first)])


# ---------------------------------------------------------------------------------- Appendix A
@dataclass(frozen=True)
class RigidStatics:
    """Appendix A matrices at one posture. Wrenches (N; N*mm), torques N*mm, lengths mm."""

    jacobians: tuple[np.ndarray, np.ndarray, np.ndarray]  # J_p per leg, 6 x 4 (eq A1)
    grasp: np.ndarray  # G, 6 x 18 (eq A5)
    constraints: np.ndarray  # H, 15 x 18 (eq A8)
    internal_torque_basis: np.ndarray  # N0, unit 3-vector of actuated torques (Sect. 3.5)
    coupling_points_mm: np.ndarray  # P of each leg, 3 x 3 (eq A2)

    def actuated_torques(self, wrench, internal: float = 0.0) -> np.ndarray:
        """tau_a (N*mm) of the three first joints holding the external wrench ``wrench`` = (f; m about
        O_e) on the coupler, plus ``internal`` * N0 (eqs 16-17)."""
        jt = _block_diag([j.T for j in self.jacobians])  # 12 x 18
        system = np.vstack([self.grasp @ self.constraints.T, (jt @ self.constraints.T)[UNACTUATED]])
        rhs = np.concatenate([-np.asarray(wrench, float), np.zeros(len(UNACTUATED))])
        reactions, *_ = np.linalg.lstsq(system, rhs, rcond=None)
        residual = np.linalg.norm(system @ reactions - rhs)
        if residual > 1e-8 * max(1.0, np.linalg.norm(rhs)):
            raise SolverError(f"the legs cannot balance this wrench (residual {residual:.3g}): singular posture")
        torques = (jt @ self.constraints.T @ reactions)[ACTUATED]
        torques -= self.internal_torque_basis * (self.internal_torque_basis @ torques)
        return torques + internal * self.internal_torque_basis


def rigid_statics(geometry: WristGeometry, joints) -> RigidStatics:
    """Jacobians, grasp matrix, constraint bases and N0 for the joint angles ``joints`` (3 x 4, rad)."""
    jacobians, points, grasps, bases = [], [], [], []
    for eta, q in zip(geometry.leg_angles_rad, joints):
        frames = leg_frames(geometry, eta, q)
        center = frames[4][:3, 3]
        point = (frames[3] @ np.array([0, 0, geometry.coupler_radius_mm, 1.0]))[:3]
        jacobian = np.zeros((6, 4))
        for i in range(4):
            axis, origin = frames[i][:3, 2], frames[i][:3, 3]
            jacobian[:3, i] = np.cross(axis, point - origin)
            jacobian[3:, i] = axis
        grasp = np.eye(6)
        grasp[3:, :3] = skew(point - center)
        basis = np.zeros((5, 6))
        basis[:3, :3] = np.eye(3)
        basis[3:, 3:] = _normal_basis(frames[3][:3, 2])
        jacobians.append(jacobian)
        points.append(point)
        grasps.append(grasp)
        bases.append(basis)
    grasp = np.hstack(grasps)
    constraints = _block_diag(bases)
    jt = _block_diag([j.T for j in jacobians])
    system = np.vstack([grasp @ constraints.T, (jt @ constraints.T)[UNACTUATED]])
    _, singular, vt = np.linalg.svd(system)
    rank = int(np.sum(singular > 1e-9 * singular[0]))
    null = vt[rank:].T
    internal = (jt @ constraints.T @ null)[ACTUATED]
    u, s, _ = np.linalg.svd(internal)
    if s.size == 0 or s[0] < 1e-9 or (s.size > 1 and s[1] > 1e-6 * s[0]):
        raise SolverError("the internal-force space of the actuated torques is not one-dimensional here "
                          "(singular posture)")
    n0 = u[:, 0] * np.sign(u[:, 0].sum() or 1.0)
    return RigidStatics(tuple(jacobians), grasp, constraints, n0, np.array(points))


def _block_diag(blocks) -> np.ndarray:
    rows = sum(b.shape[0] for b in blocks)
    cols = sum(b.shape[1] for b in blocks)
    out = np.zeros((rows, cols))
    r = c = 0
    for b in blocks:
        out[r:r + b.shape[0], c:c + b.shape[1]] = b
        r += b.shape[0]
        c += b.shape[1]
    return out


# ------------------------------------------------------------------------- posture derivatives
@lru_cache(maxsize=4096)
def _joint_state(transmission, delta: float) -> dict:
    """transmission.joint_state(delta), remembered: a Newton iteration asks for the torque and the
    stiffness at the same deflections (read-only dict)."""
    return transmission.joint_state(delta)


def twist_jacobian(geometry: WristGeometry, posture) -> np.ndarray:
    """E(u) = d(v_Oe; omega)/du (6 x 2; mm/rad and -), central differences of the closed-form pose."""
    geometry = unbounded(geometry)
    h = FIRST_DERIVATIVE_STEP_RAD
    columns = []
    for i in range(2):
        step = np.zeros(2)
        step[i] = h
        plus, minus = coupler_transform(geometry, posture + step), coupler_transform(geometry, posture - step)
        velocity = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
        spin = (plus[:3, :3] - minus[:3, :3]) / (2 * h) @ coupler_transform(geometry, posture)[:3, :3].T
        columns.append(np.concatenate([velocity, [spin[2, 1], spin[0, 2], spin[1, 0]]]))
    return np.column_stack(columns)


def first_joint_gradient(geometry: WristGeometry, posture) -> np.ndarray:
    """dq1_i/du (3 x 2, rad/rad) by central differences."""
    geometry = unbounded(geometry)
    posture = np.asarray(posture, float)
    h = FIRST_DERIVATIVE_STEP_RAD
    return np.column_stack([(first_joint_angles(geometry, posture + h * e)
                             - first_joint_angles(geometry, posture - h * e)) / (2 * h) for e in np.eye(2)])


def first_joint_derivatives(geometry: WristGeometry, posture):
    """q1_i(u) (rad), their gradients (3 x 2) and Hessians (3 x 2 x 2) by central differences."""
    geometry = unbounded(geometry)
    posture = np.asarray(posture, float)
    q = first_joint_angles(geometry, posture)
    h2 = SECOND_DERIVATIVE_STEP_RAD
    eye = np.eye(2)
    gradient = first_joint_gradient(geometry, posture)
    hessian = np.zeros((3, 2, 2))
    for i in range(2):
        hessian[:, i, i] = (first_joint_angles(geometry, posture + h2 * eye[i]) - 2 * q
                            + first_joint_angles(geometry, posture - h2 * eye[i])) / h2**2
    cross = (first_joint_angles(geometry, posture + h2 * (eye[0] + eye[1]))
             - first_joint_angles(geometry, posture + h2 * (eye[0] - eye[1]))
             - first_joint_angles(geometry, posture - h2 * (eye[0] - eye[1]))
             + first_joint_angles(geometry, posture - h2 * (eye[0] + eye[1]))) / (4 * h2**2)
    hessian[:, 0, 1] = hessian[:, 1, 0] = cross
    return q, gradient, hessian


# ------------------------------------------------------------------------------ external loads
@dataclass(frozen=True)
class Payload:
    """A mass hanging from the coupler (Sect. 8.5: 640 g at 78.2 mm, wrist hanging down).

    Attributes:
        mass_t: mass (tonne; 640 g = 6.4e-4 t).
        arm_mm: distance of its centre of mass from O_e along the coupler x axis (mm).
        gravity_direction: unit vector of gravity in {S_b}; (1, 0, 0) is the wrist hanging down.
    """

    mass_t: float = 0.0
    arm_mm: float = 0.0
    gravity_direction: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def __post_init__(self):
        if not (math.isfinite(self.mass_t) and self.mass_t >= 0):
            raise DesignError(f"load.mass must be zero or positive (kg in the study), got {self.mass_t!r} t")
        if not math.isfinite(self.arm_mm):
            raise DesignError(f"load.arm_mm must be finite (mm), got {self.arm_mm!r}")
        norm = math.sqrt(sum(v * v for v in self.gravity_direction))
        if len(self.gravity_direction) != 3 or not norm > 0:
            raise DesignError("load.gravity_direction must be a non-zero 3-vector")
        object.__setattr__(self, "gravity_direction", tuple(float(v) / norm for v in self.gravity_direction))

    def wrench(self, geometry: WristGeometry, posture) -> np.ndarray:
        """(f; m about O_e) of gravity on the payload at posture u (N, N*mm)."""
        force = self.mass_t * GRAVITY_MM_PER_S2 * np.array(self.gravity_direction)
        lever = self.arm_mm * coupler_transform(geometry, posture)[:3, 0]
        return np.concatenate([force, np.cross(lever, force)])


# ---------------------------------------------------------------------------- elastic statics
@dataclass(frozen=True)
class Wrist:
    """The 2-DoF variable-stiffness joint: manipulator geometry and the three identical transmissions."""

    geometry: WristGeometry
    transmission: TransmissionDesign

    def deflections(self, posture, motor_angles) -> np.ndarray:
        """delta_i = q1_i(u) - q1_neutral - theta_i (rad), as an angle difference in (-pi, pi]: the motor
        angles (from :func:`ctedesign.wrist.control.motor_references`) may count turns."""
        return angle_near(first_joint_angles(self.geometry, posture) - self.geometry.neutral_first_joint_rad
                          - np.asarray(motor_angles, float), np.zeros(3))

    def elastic_energy_Nmm(self, posture, motor_angles) -> float:
        """Total spring energy of the three transmissions at posture u (N*mm)."""
        return sum(_joint_state(self.transmission, d)["energy_Nmm"] for d in self.deflections(posture, motor_angles))

    def generalized_forces(self, posture, motor_angles, payload: Payload | None = None):
        """dU/du (N*mm) and the external generalised force E^T w_ext (N*mm) at posture u."""
        gradient = first_joint_gradient(self.geometry, posture)
        torques = np.array([_joint_state(self.transmission, d)["torque_Nmm"]
                            for d in self.deflections(posture, motor_angles)])
        elastic = -gradient.T @ torques
        external = np.zeros(2)
        if payload is not None and payload.mass_t > 0:
            external = twist_jacobian(self.geometry, posture).T @ payload.wrench(self.geometry, posture)
        return elastic, external

    def stiffness(self, posture, motor_angles) -> np.ndarray:
        """K_u = d2U/du2 at posture u (N*mm/rad), 2 x 2."""
        q, gradient, hessian = first_joint_derivatives(self.geometry, posture)
        delta = self.deflections(posture, motor_angles)
        out = np.zeros((2, 2))
        for i, d in enumerate(delta):
            state = _joint_state(self.transmission, d)
            out += state["stiffness_Nmm_per_rad"] * np.outer(gradient[i], gradient[i])
            out -= state["torque_Nmm"] * hessian[i]
        return 0.5 * (out + out.T)

    def load_stiffness(self, posture, payload: Payload | None) -> np.ndarray:
        """d(E^T w_ext)/du (N*mm/rad), central differences; zeros without a payload."""
        if payload is None or payload.mass_t <= 0:
            return np.zeros((2, 2))
        h = FIRST_DERIVATIVE_STEP_RAD * 10
        geometry = unbounded(self.geometry)
        external = lambda u: twist_jacobian(geometry, u).T @ payload.wrench(geometry, u)
        return np.column_stack([(external(posture + h * e) - external(posture - h * e)) / (2 * h) for e in np.eye(2)])

    def equilibrium(self, motor_angles, payload: Payload | None = None, start=(0.0, 0.0)) -> np.ndarray:
        """Stable posture u (rad) where the springs balance the payload with the motors held at
        ``motor_angles`` (rad).

        Newton's method from ``start`` (:meth:`_newton`). When that fails, continuation from a
        reachable neighbour: with the motors at eq 22 of ``start`` without preload and no load, u =
        ``start`` is an exact equilibrium; the motor angles and the load then move to their targets
        in steps (halved when Newton fails, grown when it succeeds), each solved from the previous
        solution. Raises PostureLimitError naming the limit that stops the path (tilt limit, leg
        singularity, lever end stop, spring extension, or stability: the equilibrium folds away).
        """
        motors = np.asarray(motor_angles, float)
        start = np.asarray(start, float)
        try:
            return self._newton(motors, payload, start)
        except CtedesignError:
            return self.continuation(motors, payload, start)

    def continuation(self, motor_angles, payload: Payload | None, start) -> np.ndarray:
        """The continuation of :meth:`equilibrium` alone (rad): from the exact equilibrium at ``start``
        with the motors at its eq 22 references without preload or load, to ``motor_angles`` with
        the full load."""
        motors = np.asarray(motor_angles, float)
        start = np.asarray(start, float)
        origin = angle_near(first_joint_angles(self.geometry, start) - self.geometry.neutral_first_joint_rad, motors)
        done, step, posture, previous = 0.0, 0.25, start, None
        while done < 1.0:
            trial = min(1.0, done + step)
            guess = posture if previous is None else posture + (posture - previous[1]) * (trial - done) / previous[0]
            try:
                solved = self._newton(origin + trial * (motors - origin), payload, guess, load_scale=trial)
            except CtedesignError as error:
                step /= 2
                if step < MIN_CONTINUATION_STEP:
                    raise _blocking_limit(error, motors, start, trial) from None
                continue
            previous, posture, done = (trial - done, posture), solved, trial
            step = min(2 * step, 0.5)
        return posture

    def _newton(self, motor_angles, payload, start, load_scale: float = 1.0) -> np.ndarray:
        """Newton's method on dU/du - s E^T w_ext = 0 (s = ``load_scale``) with the Jacobian K_u -
        s d(E^T w_ext)/du, halving the step while the residual does not shrink; a residual that no step
        can lower is accepted at EQUILIBRIUM_STALL_TOLERANCE (round-off floor). The solution must be
        stable (the Jacobian positive definite)."""
        def residual(u):
            elastic, external = self.generalized_forces(u, motor_angles, payload)
            return elastic - load_scale * external

        posture = np.asarray(start, float)
        current = residual(posture)
        scale = 1.0 + sum(abs(_joint_state(self.transmission, d)["torque_Nmm"])
                          for d in self.deflections(posture, motor_angles))
        if payload is not None:
            scale += float(np.linalg.norm(payload.wrench(self.geometry, posture)[3:]))
        blocked = None
        for _ in range(MAX_NEWTON_ITERATIONS):
            jacobian = self.stiffness(posture, motor_angles) - load_scale * self.load_stiffness(posture, payload)
            if np.max(np.abs(current)) <= EQUILIBRIUM_TOLERANCE * scale:
                return _stable(posture, jacobian)
            try:
                step = np.linalg.solve(jacobian, -current)
            except np.linalg.LinAlgError:
                raise SolverError(f"singular stiffness at u = {np.degrees(posture).round(2).tolist()} deg") from None
            for _ in range(20):
                trial = posture + step
                try:
                    trial_residual = residual(trial)
                except (PostureLimitError, TransmissionLimitError) as error:
                    trial_residual, blocked = None, error
                if trial_residual is not None and np.max(np.abs(trial_residual)) < np.max(np.abs(current)):
                    break
                if np.max(np.abs(current)) <= EQUILIBRIUM_STALL_TOLERANCE * scale:
                    return _stable(posture, jacobian)  # no step lowers it: the round-off floor
                step = step / 2
            else:
                break
            posture, current = trial, trial_residual
        if blocked is not None:
            raise blocked
        raise SolverError(f"no static equilibrium found near u = {np.degrees(start).round(2).tolist()} deg "
                          f"(residual {np.max(np.abs(current)):.3g} N*mm)")

    def limit_margins(self, posture, motor_angles) -> dict:
        """Margins of the state to the transmission's limits at posture u with the motors at
        ``motor_angles`` (rad): motor torque (N*mm), lever end stop and tendon slack (rad of
        deflection), spring extension (mm), the smallest tendon tension (N); negative = beyond."""
        delta = self.deflections(posture, motor_angles)
        transmission = self.transmission
        states = [_joint_state(transmission, d) for d in delta]
        worst = float(np.max(np.abs(delta)))
        extension = max(max(s["right"]["spring_extension_mm"], s["left"]["spring_extension_mm"]) for s in states)
        return dict(
            deflections_rad=delta.tolist(),
            joint_torques_Nmm=[s["torque_Nmm"] for s in states],
            motor_torque_margin_Nmm=transmission.motor_torque_limit_Nmm - max(abs(s["torque_Nmm"]) for s in states),
            lever_end_stop_margin_rad=transmission.deflection_range_rad - worst,
            spring_extension_margin_mm=transmission.spring_max_extension_mm - extension,
            tendon_slack_margin_rad=transmission.slack_deflection_rad - worst,
            min_tendon_tension_N=min(min(s["right"]["tension_N"], s["left"]["tension_N"]) for s in states),
        )


def _stable(posture, jacobian) -> np.ndarray:
    """``posture`` if the equilibrium's Jacobian (K_u minus the load stiffness) is positive definite."""
    smallest = float(np.linalg.eigvalsh(0.5 * (jacobian + jacobian.T))[0])
    if smallest <= 0:
        raise PostureLimitError(f"the equilibrium at u = {np.degrees(posture).round(2).tolist()} deg is unstable "
                                f"(smallest eigenvalue of the stiffness {smallest:.3g} N*mm/rad)", "stability")
    return posture


def _blocking_limit(error, motors, start, fraction: float) -> Exception:
    """The error to raise when continuation stalls at ``fraction`` of the way: the limit that stopped
    it (its key in MECHANISM_LIMITS), else a fold of the equilibrium path (stability)."""
    where = (f"motors {np.degrees(motors).round(2).tolist()} deg from u = {np.degrees(start).round(2).tolist()} "
             f"deg, stopped {100 * fraction:.0f} % of the way")
    if isinstance(error, (PostureLimitError, TransmissionLimitError)):
        return PostureLimitError(f"no reachable equilibrium ({where}): {error}", error.limit)
    return PostureLimitError(f"no reachable equilibrium ({where}): the equilibrium folds away (stability)",
                             "stability")


def stiffness_report(wrist: Wrist, posture, preload: float, payload: Payload | None = None) -> dict:
    """Open-loop stiffness command of Sect. 6.1 at one posture: motors at IK_1(u) - q1_0 - delta_ref.

    Returns the motor torques (N*mm), the unloaded and loaded equilibria (rad), K_u (N*mm/rad) at the
    unloaded equilibrium, its eigenvalues, and the Cartesian compliance ellipse of the coupler
    rotation (semi-axes in rad/(N*mm), axis directions in {S_b}). Raises TransmissionLimitError (a
    DesignError, ``limit`` "motor_torque") when a motor would have to exceed its torque limit (preload
    past saturation) and PostureLimitError when no equilibrium is reachable (the limit named).
    """
    posture = np.asarray(posture, float)
    transmission = wrist.transmission
    check_preload(transmission, preload)
    joints = inverse_kinematics(wrist.geometry, posture)
    motors = motor_references(wrist.geometry, posture, preload)
    unloaded = wrist.equilibrium(motors, None, start=posture)
    delta = wrist.deflections(unloaded, motors)
    torques = np.array([transmission.torque_Nmm(d) for d in delta])
    limit = transmission.motor_torque_limit_Nmm
    worst = int(np.argmax(np.abs(torques)))
    if abs(torques[worst]) > limit * (1 + 1e-9):
        raise TransmissionLimitError(
            f"preload {preload:.4f} rad is past saturation: leg {LEG_NAMES[worst]} needs a motor torque of "
            f"{abs(torques[worst]):.1f} N*mm, above the motor limit {limit:g} N*mm "
            f"(saturation at {saturation_preload(transmission):.4f} rad in the neutral posture)", "motor_torque")
    stiffness = wrist.stiffness(unloaded, motors)
    eigenvalues = np.linalg.eigvalsh(stiffness)
    report = dict(
        posture_rad=posture.tolist(),
        preload_rad=float(preload),
        motor_angles_rad=motors.tolist(),
        joint_angles_rad=joints.tolist(),
        unloaded_posture_rad=unloaded.tolist(),
        deflections_rad=delta.tolist(),
        joint_torques_Nmm=torques.tolist(),
        motor_torques_Nmm=(-torques).tolist(),
        motor_torque_limit_Nmm=limit,
        stiffness_Nmm_per_rad=stiffness.tolist(),
        stiffness_eigenvalues_Nmm_per_rad=eigenvalues.tolist(),
        compliance_ellipse=compliance_ellipse(wrist.geometry, unloaded, stiffness),
    )
    if payload is not None and payload.mass_t > 0:
        loaded = wrist.equilibrium(motors, payload, start=unloaded)
        report["loaded_posture_rad"] = loaded.tolist()
        report["load_deflection_rad"] = float(np.linalg.norm(loaded - unloaded))
        report["load_wrench"] = payload.wrench(wrist.geometry, loaded).tolist()
    return report


def compliance_ellipse(geometry: WristGeometry, posture, stiffness) -> dict:
    """Cartesian compliance of the coupler rotation, C = E_w K_u^-1 E_w^T (rad/(N*mm)): its two
    non-zero singular values (semi-axes) and singular vectors (axes in {S_b}); Sect. 8.5."""
    spin = twist_jacobian(geometry, posture)[3:]
    compliance = spin @ np.linalg.inv(stiffness) @ spin.T
    u, s, _ = np.linalg.svd(0.5 * (compliance + compliance.T))
    return dict(compliance_rad_per_Nmm=compliance.tolist(), semi_axes_rad_per_Nmm=s[:2].tolist(),
                axes=u[:, :2].T.tolist())


def check_preload(transmission: TransmissionDesign, preload: float, error=DesignError):
    """Raise ``error`` unless 0 <= preload <= :func:`saturation_preload`: the one preload bound of
    every wrist command (ik, fk --calibrated-at, stiffness, control wrist)."""
    highest = saturation_preload(transmission)
    if not (math.isfinite(preload) and 0 <= preload <= highest):
        past = " is past saturation: it" if preload > highest else ""
        raise error(f"preload {preload:.4g} rad{past} must lie in [0, {highest:.4f}] rad (the motors saturate "
                    "beyond it in the neutral posture)")


def saturation_preload(transmission: TransmissionDesign) -> float:
    """delta at which one transmission's torque reaches the motor limit (rad); in the neutral posture
    every leg carries the preload, so this is the largest preload command (Sect. 8.4)."""
    limit = transmission.motor_torque_limit_Nmm
    high = transmission.deflection_range_rad
    excess = lambda d: abs(transmission.torque_Nmm(d)) - limit
    if excess(high) < 0:
        return high
    from scipy.optimize import brentq  # not on the import path of the loaders

    return brentq(excess, 0.0, high, xtol=1e-12)
