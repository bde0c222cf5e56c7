"""Plane-stress finite elements (scikit-fem) of a planar part whose hub rim is turned rigidly.

The part lies in the x-y plane with out-of-plane thickness ``thickness_mm`` (the CTE's width B).
Boundary facets on the circle r = ``hub_radius_mm`` are turned rigidly by theta about the origin;
facets on r = ``clamp_radius_mm`` are clamped. Quadratic (P2) triangles by default.

- :meth:`PlaneStressModel.linear`: small-strain linear elasticity (the initial stiffness).
- :meth:`PlaneStressModel.nonlinear`: total Lagrangian, St Venant-Kirchhoff, Newton with load steps
  and step halving; the hub rim follows the exact rotation R(theta) X - X.

The hub torque is the moment about the origin of the reaction forces on the hub dofs (at their
deformed positions): the torque that must be applied to hold the hub at theta, same sign as theta
for a positive stiffness (the beam model's convention). Von Mises stress is evaluated at the
quadrature points (plane stress: sqrt(sxx^2 - sxx syy + syy^2 + 3 sxy^2), Cauchy stress).
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import spsolve
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector, LinearForm, MeshTri, asm, condense
from skfem.helpers import ddot, grad, identity, mul, trace, transpose

from ..errors import DesignError, SolverError

#: a boundary facet belongs to a rim when its points lie within this fraction of the rim radius
RIM_TOLERANCE = 1e-3
#: Newton converges when the free residual falls below this fraction of the internal-force scale
NEWTON_TOLERANCE = 1e-9
NEWTON_MAX_ITERATIONS = 25
#: load-step halvings before an angle counts as not converged
MAX_STEP_HALVINGS = 6


@dataclass(frozen=True)
class ContinuumState:
    """Result at one hub angle: torque (N*mm), peak von Mises stress (MPa) and where (x, y mm)."""

    angle_rad: float
    torque_Nmm: float
    max_von_mises_MPa: float
    max_location_mm: tuple[float, float]
    newton_iterations: int = 0


class PlaneStressModel:
    """Plane-stress model of a meshed part (points (n, 2) mm, triangles (m, 3))."""

    def __init__(self, points, triangles, E_MPa: float, nu: float, thickness_mm: float,
                 hub_radius_mm: float, clamp_radius_mm: float, order: int = 2,
                 rim_tolerance_mm: float = 0.0):
        if order not in (1, 2):
            raise DesignError(f"element order must be 1 or 2, got {order}")
        self.mesh = MeshTri(np.ascontiguousarray(np.asarray(points, dtype=float).T),
                            np.ascontiguousarray(np.asarray(triangles).T))
        element = ElementVector(ElementTriP2() if order == 2 else ElementTriP1())
        self.basis = Basis(self.mesh, element, intorder=2 * order)
        self.thickness_mm = thickness_mm
        self.mu = E_MPa / (2 * (1 + nu))
        self.lam = E_MPa * nu / (1 - nu**2)  # plane-stress Lame parameter
        self.hub_dofs = self._rim_dofs(hub_radius_mm, rim_tolerance_mm, "hub")
        self.clamp_dofs = self._rim_dofs(clamp_radius_mm, rim_tolerance_mm, "clamped")
        self.fixed = np.concatenate((self.hub_dofs, self.clamp_dofs))
        self.locations = self.basis.doflocs  # (2, ndofs)
        self.component = np.zeros(self.basis.N, dtype=int)
        self.component[self.basis.get_dofs().all(["u^2"])] = 1
        self._linear_stiffness = None

    @property
    def dofs(self) -> int:
        return int(self.basis.N)

    def _rim_dofs(self, radius_mm: float, tolerance_mm: float, label: str) -> np.ndarray:
        """Dofs on boundary facets within max(RIM_TOLERANCE * r, tolerance_mm) of the circle r:
        a polygonal rim's chords dip inside the circle by up to its chordal tolerance."""
        tolerance = max(RIM_TOLERANCE * radius_mm, tolerance_mm)
        facets = self.mesh.facets_satisfying(
            lambda x: np.abs(np.hypot(x[0], x[1]) - radius_mm) < tolerance, boundaries_only=True)
        if len(facets) == 0:
            raise DesignError(f"no boundary of the part lies on the {label} rim r = {radius_mm} mm")
        return self.basis.get_dofs(facets).all()

    def _hub_displacement(self, angle_rad: float, exact: bool) -> np.ndarray:
        x, y = self.locations[:, self.hub_dofs]
        if exact:
            c, s = math.cos(angle_rad), math.sin(angle_rad)
            moved = np.where(self.component[self.hub_dofs] == 0, c * x - s * y - x, s * x + c * y - y)
        else:
            moved = np.where(self.component[self.hub_dofs] == 0, -angle_rad * y, angle_rad * x)
        return moved

    def _torque(self, force: np.ndarray, displacement: np.ndarray) -> float:
        """Moment about the origin of the hub dofs' forces at their displaced positions (N*mm)."""
        hub = self.hub_dofs
        x = self.locations[0, hub] + self._nodal_component(displacement, hub, 0)
        y = self.locations[1, hub] + self._nodal_component(displacement, hub, 1)
        is_x = self.component[hub] == 0
        return float(np.sum(np.where(is_x, -y * force[hub], x * force[hub])))

    def _nodal_component(self, displacement: np.ndarray, dofs: np.ndarray, component: int) -> np.ndarray:
        """Displacement component at the location of each dof: skfem interleaves a node's x and y
        dofs, so the partner of an x dof is the next index and of a y dof the previous one."""
        partner = np.where(self.component[dofs] == component, dofs,
                           dofs + (1 if component == 1 else -1))
        return displacement[partner]

    def _linear_stiffness_matrix(self):
        if self._linear_stiffness is None:
            lam, mu = self.lam, self.mu

            @BilinearForm
            def stiffness(u, v, w):
                strain_u = 0.5 * (grad(u) + transpose(grad(u)))
                stress = 2 * mu * strain_u + lam * trace(strain_u) * identity(strain_u)
                return ddot(stress, 0.5 * (grad(v) + transpose(grad(v))))

            self._linear_stiffness = asm(stiffness, self.basis) * self.thickness_mm
        return self._linear_stiffness

    def linear(self, angle_rad: float) -> ContinuumState:
        """Small-strain solution for a hub rotation ``angle_rad``."""
        u = self._linear_displacement(angle_rad)
        torque = self._torque(self._linear_stiffness_matrix() @ u, np.zeros(self.dofs))
        vm, where = self._von_mises(u, nonlinear=False)
        return ContinuumState(angle_rad, torque, vm, where)

    def nonlinear(self, angles_rad, step_rad: float = math.radians(1.0), progress=None) -> list[ContinuumState | None]:
        """Large-deflection solutions at ``angles_rad`` (each sign swept from 0 outwards)."""
        angles = np.asarray(angles_rad, dtype=float)
        states: list[ContinuumState | None] = [None] * len(angles)
        for sign in (1, -1):
            branch = sorted((i for i in range(len(angles)) if sign * angles[i] > 0), key=lambda i: abs(angles[i]))
            u, current = np.zeros(self.dofs), 0.0
            self._history = [(0.0, u)]
            failed = False
            for i in branch:
                if failed:
                    continue
                try:
                    u, current, iterations = self._continue(u, current, float(angles[i]), step_rad)
                except SolverError:
                    failed = True
                    continue
                force = self._internal_force(u)
                vm, where = self._von_mises(u, nonlinear=True)
                states[i] = ContinuumState(float(angles[i]), self._torque(force, u), vm, where, iterations)
                if progress:
                    progress()
        for i in np.flatnonzero(angles == 0):
            states[i] = ContinuumState(0.0, 0.0, 0.0, (math.nan, math.nan))
        return states

    def _continue(self, u, current, target, step_rad):
        """Newton load steps from ``current`` to ``target``; returns (u, angle, iterations)."""
        step = step_rad
        iterations_total = 0
        while current != target:
            remaining = target - current
            next_angle = target if abs(remaining) <= step * (1 + 1e-9) else current + math.copysign(step, remaining)
            try:
                u_next, iterations = self._newton(self._predict(u, current, next_angle), current, next_angle)
            except SolverError:
                step /= 2
                if step < step_rad / 2**MAX_STEP_HALVINGS:
                    raise
                continue
            self._history = (self._history + [(next_angle, u_next)])[-2:]
            u, current = u_next, next_angle
            iterations_total += iterations
        return u, current, iterations_total

    def _predict(self, u, current, target) -> np.ndarray:
        """Start of Newton at ``target``: secant through the last two converged states of this
        branch, or the small-strain solution when leaving the rest state."""
        history = [h for h in self._history if h[0] * target > 0 or h[0] == 0]
        if current == 0 or len(history) < 2:
            guess = self._linear_displacement(target)
        else:
            (a0, u0), (a1, u1) = history
            guess = u1 + (u1 - u0) * ((target - a1) / (a1 - a0))
        guess[self.hub_dofs] = self._hub_displacement(target, exact=True)
        guess[self.clamp_dofs] = 0.0
        return guess

    def _linear_displacement(self, angle_rad: float) -> np.ndarray:
        K = self._linear_stiffness_matrix()
        u = np.zeros(self.dofs)
        u[self.hub_dofs] = self._hub_displacement(angle_rad, exact=False)
        return _solve(*condense(K, np.zeros(self.dofs), x=u, D=self.fixed))

    def _newton(self, guess, angle_from, angle_to):
        u = guess.copy()
        free = np.setdiff1d(np.arange(self.dofs), self.fixed)
        scale = None
        for iteration in range(1, NEWTON_MAX_ITERATIONS + 1):
            residual = self._internal_force(u)
            norm = np.linalg.norm(residual[free])
            if scale is None:
                scale = max(np.abs(residual).max(), 1e-12)
            if norm <= NEWTON_TOLERANCE * scale and iteration > 1:
                return u, iteration - 1
            if not np.isfinite(norm):
                break
            tangent = self._tangent(u)
            du = np.zeros(self.dofs)
            du[free] = _solve(tangent[free][:, free], -residual[free])
            u = u + du
            if np.linalg.norm(du[free]) <= 1e-12 * max(1.0, np.linalg.norm(u)):
                return u, iteration
        raise SolverError(f"plane-stress Newton did not converge from {math.degrees(angle_from):.3f} to "
                          f"{math.degrees(angle_to):.3f} deg")

    def _deformation(self, u) -> tuple[np.ndarray, np.ndarray]:
        """Deformation gradient F and second Piola-Kirchhoff stress S (St Venant-Kirchhoff) at the
        quadrature points, shape (2, 2, elements, points); computed once per assembly."""
        F = np.eye(2)[:, :, None, None] + self.basis.interpolate(u).grad
        E = 0.5 * (np.einsum("kiep,kjep->ijep", F, F) - np.eye(2)[:, :, None, None])
        S = self.lam * (E[0, 0] + E[1, 1]) * np.eye(2)[:, :, None, None] + 2 * self.mu * E
        return F, S

    def _internal_force(self, u) -> np.ndarray:
        @LinearForm
        def internal(v, w):
            return ddot(mul(w["F"], w["S"]), grad(v))

        F, S = self._deformation(u)
        return asm(internal, self.basis, F=F, S=S) * self.thickness_mm

    def _tangent(self, u):
        lam, mu = self.lam, self.mu

        @BilinearForm
        def tangent(du, v, w):
            F, S = w["F"], w["S"]
            dF = grad(du)
            dE = 0.5 * (mul(transpose(dF), F) + mul(transpose(F), dF))
            dS = lam * trace(dE) * identity(F) + 2 * mu * dE
            return ddot(mul(dF, S) + mul(F, dS), grad(v))

        F, S = self._deformation(u)
        return asm(tangent, self.basis, F=F, S=S).tocsr() * self.thickness_mm

    def _von_mises(self, u, nonlinear: bool):
        eye = np.eye(2)[:, :, None, None]
        if nonlinear:
            F, S = self._deformation(u)
            J = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
            sigma = np.einsum("ikep,klep,jlep->ijep", F, S, F) / J
        else:
            gradient = self.basis.interpolate(u).grad  # (2, 2, elements, points)
            strain = 0.5 * (gradient + gradient.transpose(1, 0, 2, 3))
            sigma = self.lam * (strain[0, 0] + strain[1, 1]) * eye + 2 * self.mu * strain
        sxx, syy, sxy = sigma[0, 0], sigma[1, 1], sigma[0, 1]
        vm = np.sqrt(sxx**2 - sxx * syy + syy**2 + 3 * sxy**2)
        element, point = np.unravel_index(np.argmax(vm), vm.shape)
        x = self.basis.mapping.F(self.basis.X)[:, element, point]
        return float(vm[element, point]), (float(x[0]), float(x[1]))


def _solve(matrix, rhs_or_tuple, *rest):
    """Sparse direct solve; accepts skfem's condense() tuple (A, b, x, I) too."""
    if rest:
        A, b, x, interior = (matrix, rhs_or_tuple, *rest)
        out = x.copy()
        out[interior] = spsolve(A.tocsc(), b)
        return out
    return spsolve(matrix.tocsc(), rhs_or_tuple)
