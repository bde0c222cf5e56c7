"""A compiled Newton solver of exactly the discretisation ``ctedesign.mechanics.cte_statics`` builds in
Exudyn: the yardstick of benches/bench_core.py (what a curve costs when nothing but the physics runs).

Same nodes, same planar Reissner (Timoshenko) elements: per element of length L one Gauss point at the
midpoint, axis angle theta = chord angle + mean node rotation, strains gamma1 = e1(theta).r' - 1,
gamma2 = e2(theta).r', kappa = (phi1 - phi0) / L with r' the deformed chord over L; energy
L/2 (EA gamma1^2 + kGA gamma2^2 + EI kappa^2). The hub node's position turns with the hub, the outer
node's is fixed (with rigid roots their rotations too), everything else is unknown. Full Newton with
the analytic tangent (block tridiagonal, 3x3 blocks, solved by block elimination), secant predictor
from the last two converged angles as the product uses, stopped by the product's Newton tolerances (or at round-off). Rigid roots, or elastic
roots held by rotational springs (the product's default); a uniform section (torque_curve's
root_fillet_mm = 0: the fillets' per-element stiffness is not modelled here). Torque = dPi/dtheta =
f_hub . (-y_hub, x_hub, 1) from the hub element's internal forces (N*mm per beam).

Compiled with numba when it is installed (``pip install numba``); without it, or with the environment
variable NEWTON_BOUND_PLAIN_PYTHON set, the same functions run as plain Python (slow, the same
numbers; the test suite uses that).
"""

import math
import os

import numpy as np

try:
    if os.environ.get("NEWTON_BOUND_PLAIN_PYTHON"):
        raise ImportError("plain Python asked for")
    from numba import njit

    COMPILED = True
except ImportError:  # plain Python: correct, slow
    COMPILED = False

    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda function: function

#: Newton stops when the largest update is below this fraction of the beam's length scale
UPDATE_TOLERANCE = 1e-13
MAX_ITERATIONS = 40


@njit(cache=True)
def _inverse3(a):
    """Inverse of a 3x3 matrix (cofactors)."""
    inv = np.empty((3, 3))
    inv[0, 0] = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    inv[0, 1] = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    inv[0, 2] = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    inv[1, 0] = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    inv[1, 1] = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    inv[1, 2] = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    inv[2, 0] = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    inv[2, 1] = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    inv[2, 2] = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    det = a[0, 0] * inv[0, 0] + a[0, 1] * inv[1, 0] + a[0, 2] * inv[2, 0]
    return inv / det


@njit(cache=True)
def _element(q, ref, e, theta_ref, length, ea, ga, ei, force, tangent, d1, d2):
    """Internal force (6,) and tangent (6, 6) of element ``e`` (nodes e, e + 1) at coordinates q;
    d1, d2 (6,) are work space (the strains' gradients)."""
    L = length[e]
    rx = (ref[e + 1, 0] - ref[e, 0] + q[e + 1, 0] - q[e, 0]) / L
    ry = (ref[e + 1, 1] - ref[e, 1] + q[e + 1, 1] - q[e, 1]) / L
    theta = theta_ref[e] + 0.5 * (q[e, 2] + q[e + 1, 2])
    c, s = math.cos(theta), math.sin(theta)
    g1 = c * rx + s * ry - 1.0
    g2 = -s * rx + c * ry
    k = (q[e + 1, 2] - q[e, 2]) / L
    d1[0], d1[1], d1[2], d1[3], d1[4], d1[5] = -c / L, -s / L, 0.5 * g2, c / L, s / L, 0.5 * g2
    d2[0], d2[1], d2[3], d2[4] = s / L, -c / L, -s / L, c / L
    d2[2] = d2[5] = -0.5 * (g1 + 1.0)
    for i in range(6):
        force[i] = L * (ea * g1 * d1[i] + ga * g2 * d2[i])
    force[2] -= ei * k
    force[5] += ei * k
    for i in range(6):
        for j in range(6):
            tangent[i, j] = L * (ea * d1[i] * d1[j] + ga * d2[i] * d2[j])
    tangent[2, 2] += ei / L
    tangent[5, 5] += ei / L
    tangent[2, 5] -= ei / L
    tangent[5, 2] -= ei / L
    # second derivatives of the strains (only the theta rows and columns)
    h_phi = L * (-ea * g1 * 0.25 * (g1 + 1.0) - ga * g2 * 0.25 * g2)
    mixed_x = 0.5 * (ea * g1 * s + ga * g2 * c)  # L * d2(energy)/du0x dphi
    mixed_y = 0.5 * (-ea * g1 * c + ga * g2 * s)
    for a in (2, 5):
        for b in (2, 5):
            tangent[a, b] += h_phi
        tangent[0, a] += mixed_x
        tangent[a, 0] += mixed_x
        tangent[1, a] += mixed_y
        tangent[a, 1] += mixed_y
        tangent[3, a] -= mixed_x
        tangent[a, 3] -= mixed_x
        tangent[4, a] -= mixed_y
        tangent[a, 4] -= mixed_y


@njit(cache=True)
def _newton(q, ref, theta_ref, length, ea, ga, ei, root_k, angle, scale_mm, relative_tolerance, absolute_tolerance):
    """Equilibrium from the start q (nodes, 3; modified in place). The hub node's x, y and the outer
    node's x, y are held; their rotations too for rigid roots (root_k = 0), else each is held by a
    rotational spring of stiffness root_k (N*mm/rad) to the hub angle and to 0. Stops when the
    residual norm is below ``relative_tolerance`` times the first one or below
    ``absolute_tolerance`` (N), or the update is at round-off. Returns the solves made, -1 on failure."""
    nodes = q.shape[0]
    force = np.empty(6)
    tangent = np.empty((6, 6))
    d1, d2 = np.empty(6), np.empty(6)
    diag = np.empty((nodes, 3, 3))
    upper = np.empty((nodes - 1, 3, 3))
    rhs = np.empty((nodes, 3))
    inverse = np.empty((nodes, 3, 3))
    coupling = np.empty((3, 3))
    delta = np.empty((nodes, 3))
    work = np.empty(3)
    held = np.zeros((nodes, 3), dtype=np.bool_)
    held[0, 0] = held[0, 1] = held[-1, 0] = held[-1, 1] = True
    held[0, 2] = held[-1, 2] = root_k == 0.0
    for iteration in range(1, MAX_ITERATIONS + 1):
        diag[:] = 0.0
        upper[:] = 0.0
        rhs[:] = 0.0
        for e in range(nodes - 1):
            _element(q, ref, e, theta_ref, length, ea, ga, ei, force, tangent, d1, d2)
            rhs[e] -= force[:3]
            rhs[e + 1] -= force[3:]
            diag[e] += tangent[:3, :3]
            diag[e + 1] += tangent[3:, 3:]
            upper[e] += tangent[:3, 3:]
        if root_k != 0.0:
            rhs[0, 2] -= root_k * (q[0, 2] - angle)
            rhs[-1, 2] -= root_k * q[-1, 2]
            diag[0, 2, 2] += root_k
            diag[-1, 2, 2] += root_k
        for j in range(nodes):  # held coordinates: identity rows and columns, no residual
            for a in range(3):
                if held[j, a]:
                    rhs[j, a] = 0.0
                    for b in range(3):
                        diag[j, a, b] = diag[j, b, a] = 0.0
                        if j > 0:
                            upper[j - 1, b, a] = 0.0
                        if j < nodes - 1:
                            upper[j, a, b] = 0.0
                    diag[j, a, a] = 1.0
        residual = math.sqrt(np.sum(rhs * rhs))
        if iteration == 1:
            initial = max(residual, 2.0 * absolute_tolerance)
        elif residual <= absolute_tolerance or residual <= relative_tolerance * initial:
            return iteration - 1
        # block elimination of the symmetric block-tridiagonal system
        for j in range(nodes):
            if j > 0:
                u, w = upper[j - 1], inverse[j - 1]
                for a in range(3):
                    for b in range(3):
                        coupling[a, b] = u[0, a] * w[0, b] + u[1, a] * w[1, b] + u[2, a] * w[2, b]
                for a in range(3):
                    for b in range(3):
                        diag[j, a, b] -= coupling[a, 0] * u[0, b] + coupling[a, 1] * u[1, b] + coupling[a, 2] * u[2, b]
                    rhs[j, a] -= coupling[a, 0] * rhs[j - 1, 0] + coupling[a, 1] * rhs[j - 1, 1] + coupling[a, 2] * rhs[j - 1, 2]
            inverse[j] = _inverse3(diag[j])
        largest = 0.0
        for j in range(nodes - 1, -1, -1):
            work[:] = rhs[j]
            if j < nodes - 1:
                for a in range(3):
                    work[a] -= upper[j, a, 0] * delta[j + 1, 0] + upper[j, a, 1] * delta[j + 1, 1] + upper[j, a, 2] * delta[j + 1, 2]
            for a in range(3):
                delta[j, a] = inverse[j, a, 0] * work[0] + inverse[j, a, 1] * work[1] + inverse[j, a, 2] * work[2]
            for i in range(3):
                step = abs(delta[j, i]) * (scale_mm if i == 2 else 1.0)
                if not step < 1e300:
                    return -1
                largest = max(largest, step)
        q += delta
        if largest < UPDATE_TOLERANCE * scale_mm:
            return iteration
    return -1


@njit(cache=True)
def _branch(ref, theta_ref, length, ea, ga, ei, root_k, angles, relative_tolerance, absolute_tolerance, torque,
            positions):
    """Solve the angles 0 < |a1| < |a2| ... of one branch by continuation; torques into ``torque``.
    Returns the total Newton iterations, -1 when an angle does not converge."""
    nodes = ref.shape[0]
    scale = 0.0
    for e in range(nodes - 1):
        scale += length[e]
    q_old = np.zeros((nodes, 3))
    q = np.zeros((nodes, 3))
    angle_old = 0.0
    angle_last = 0.0
    have_two = False
    iterations = 0
    force = np.empty(6)
    tangent = np.empty((6, 6))
    d1, d2 = np.empty(6), np.empty(6)
    for k in range(angles.shape[0]):
        angle = angles[k]
        start = q.copy()
        if have_two:
            start = q + (q - q_old) * ((angle - angle_last) / (angle_last - angle_old))
        c, s = math.cos(angle), math.sin(angle)
        hx, hy = ref[0, 0], ref[0, 1]
        start[0, 0] = c * hx - s * hy - hx
        start[0, 1] = s * hx + c * hy - hy
        start[-1, 0] = start[-1, 1] = 0.0
        if root_k == 0.0:
            start[0, 2] = angle
            start[-1, 2] = 0.0
        done = _newton(start, ref, theta_ref, length, ea, ga, ei, root_k, angle, scale, relative_tolerance,
                       absolute_tolerance)
        if done < 0:
            return -1
        iterations += done
        q_old, q = q, start
        angle_old, angle_last = angle_last, angle
        have_two = True
        _element(q, ref, 0, theta_ref, length, ea, ga, ei, force, tangent, d1, d2)
        x, y = ref[0, 0] + q[0, 0], ref[0, 1] + q[0, 1]
        torque[k] = force[2] + x * force[1] - y * force[0]  # the hub's moment balance (both root models)
        positions[k] = ref + q[:, :2]
    return iterations


def curve_torques(reference_mm, section, angles_rad, relative_tolerance=1e-8, absolute_tolerance_per_EA=1e-10,
                  root_stiffness_Nmm_per_rad=None):
    """Torque per beam (N*mm) at ``angles_rad`` (ascending, containing 0) for nodes ``reference_mm``
    (n + 1, 2) and a :class:`ctedesign.mechanics.beam_section.BeamSection`; both branches from 0
    outwards. Roots rigid (None) or elastic, held by rotational springs of that stiffness. The
    default tolerances are the product's Newton tolerances (cte_statics); 0 and 0 converge to
    round-off. Returns (torque, Newton solves)."""
    ref = np.ascontiguousarray(reference_mm, dtype=float)
    chord = np.diff(ref, axis=0)
    length = np.linalg.norm(chord, axis=1)
    theta_ref = np.arctan2(chord[:, 1], chord[:, 0])
    angles = np.asarray(angles_rad, dtype=float)
    torque = np.zeros(len(angles))
    iterations = 0
    for branch in (np.flatnonzero(angles > 0), np.flatnonzero(angles < 0)[::-1]):
        out = np.zeros(len(branch))
        positions = np.zeros((len(branch), len(ref), 2))
        done = _branch(ref, theta_ref, length, section.axial_stiffness_N, section.shear_stiffness_N,
                       section.bending_stiffness_Nmm2, float(root_stiffness_Nmm_per_rad or 0.0), angles[branch],
                       relative_tolerance,
                       absolute_tolerance_per_EA * section.axial_stiffness_N, out, positions)
        if done < 0:
            raise RuntimeError("the Newton bound did not converge")
        torque[branch] = out
        iterations += done
    return torque, iterations
