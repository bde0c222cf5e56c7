"""Continuum specimens that referee the beam model's stress: curved bars and filleted roots.

Linear plane-stress elasticity on quadratic (P2) triangles with curved (isoparametric) edges, meshed
by gmsh with the arcs exact and solved with scikit-fem. End faces are tied to rigid bodies by a
master-dof transformation: every dof of a tied face follows u = U + theta z x (X - C) of its master
(U_x, U_y, theta about the reference point C); each master component is either prescribed or free
under a given generalised load (F_x, F_y, moment about C). Strains are evaluated at the element
nodes and averaged over the elements sharing a node; on a traction-free boundary the only stress is
sigma_tt = E eps_tt, the peak stress there.

- :func:`solve_arc`: a circular-arc bar (centre line radius R, in-plane thickness H, out-of-plane
  width B) centred on the origin, end A on the +x axis clamped, end B at the sweep angle turned
  rigidly: a pure end moment (B's translation free) or a rotation about a fixed pivot (axial force,
  shear and moment together), or B free under a given load. Hoop stress on the inner and outer fibre
  away from the ends.
- :func:`solve_straight_bar`: the same for a straight bar between rigid ends (the M c / I check).
- :func:`solve_fillet`: a straight beam joined to a wide elastic block through fillets of radius r,
  the block's far edge clamped, the beam's free end loaded by a moment or a transverse force. Peak von
  Mises and principal stress in the fillets and the section forces at the root.
- :func:`curved_bar_hoop_stress_MPa` and its two parts: the plane-elasticity closed forms of a curved
  bar of rectangular section (pure bending; a force through the centre), the arcs' oracles.
- :func:`converge`: refines any of them until the peak changes by less than a tolerance.

Section forces follow the beam model's frame: unit tangent t along increasing arc length, normal
n = t turned +90 deg, fibre offset y along n; N tension positive, M the z-moment of the tractions on
the face whose outward normal is +t (so sigma = N/A - M y / I for a straight beam).
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.linalg import spsolve
from scipy.spatial import cKDTree
from skfem import Basis, BilinearForm, ElementTriP2, ElementVector, MeshTri2, asm
from skfem.helpers import ddot, sym_grad, trace, eye

from ctedesign.errors import DesignError, SolverError
from ctedesign.processes import signal_handlers_kept

#: end-effect margin excluded from the "middle" of a bar, along its centre line (in units of H): the
#: rigid tie's self-equilibrated disturbance of the hoop stress is 7 % at 0.45 H from the end of an
#: R = 1.5 H/2 arc, 2 % at 1 H and below 0.3 % beyond 1.5 H
END_MARGIN_PER_THICKNESS = 1.5
#: length of the middle region of an arc of default sweep, along its centre line (in units of H)
MIDDLE_PER_THICKNESS = 0.5
#: tolerance for matching a dof location to a boundary node (relative to the specimen size)
MATCH_TOLERANCE = 1e-9
#: fibre stresses are sampled at this many evenly spaced points of the middle region (interpolated
#: linearly between the boundary nodes, so that the peak does not jump with the node positions)
FIBRE_SAMPLES = 61
#: largest inclination of a filleted beam to the block-face normal (rad)
MAX_INCLINATION_RAD = math.radians(60.0)
#: element size grows by this much per mm of distance from the fillets (mm/mm)
FILLET_SIZE_GRADING = 0.3


# --------------------------------------------------------------------------------------- specimens

@dataclass(frozen=True)
class ArcSpecimen:
    """Circular-arc bar: centre-line radius and in-plane thickness H (mm), out-of-plane width B (mm),
    sweep angle (rad; default long enough for a middle region clear of both ends), E (MPa), nu."""

    radius_mm: float
    thickness_mm: float
    width_mm: float = 1.0
    sweep_rad: float | None = None
    E_MPa: float = 1000.0
    nu: float = 0.3

    def __post_init__(self):
        _positive(self, "radius_mm", "thickness_mm", "width_mm", "E_MPa")
        _poisson(self)
        if not self.radius_mm > self.thickness_mm / 2:
            raise DesignError(f"arc radius_mm ({self.radius_mm} mm) must exceed thickness_mm / 2 "
                              f"({self.thickness_mm / 2} mm)")
        if self.sweep_rad is None:
            object.__setattr__(self, "sweep_rad", default_sweep_rad(self.radius_mm, self.thickness_mm))
        if not 0 < self.sweep_rad < 1.8 * math.pi:
            raise DesignError(f"arc sweep_rad must lie in (0, 1.8 pi), got {self.sweep_rad} rad")
        if self.margin_rad >= self.sweep_rad / 2:
            raise DesignError(f"arc sweep {math.degrees(self.sweep_rad):.1f} deg leaves no middle region "
                              f"clear of the ends ({END_MARGIN_PER_THICKNESS} H each)")

    @property
    def inner_radius_mm(self) -> float:
        return self.radius_mm - self.thickness_mm / 2

    @property
    def outer_radius_mm(self) -> float:
        return self.radius_mm + self.thickness_mm / 2

    @property
    def margin_rad(self) -> float:
        """Angle of the end margin excluded from the middle region (rad)."""
        return END_MARGIN_PER_THICKNESS * self.thickness_mm / self.radius_mm


def default_sweep_rad(radius_mm: float, thickness_mm: float) -> float:
    """90 deg, or more for tight arcs: a middle region between the end margins (rad)."""
    return max(math.pi / 2, (2 * END_MARGIN_PER_THICKNESS + MIDDLE_PER_THICKNESS) * thickness_mm / radius_mm)


@dataclass(frozen=True)
class StraightBarSpecimen:
    """Straight bar along +x from x = 0 to length_mm, y in [-H/2, H/2]; B, E, nu as for the arc."""

    length_mm: float
    thickness_mm: float
    width_mm: float = 1.0
    E_MPa: float = 1000.0
    nu: float = 0.3

    def __post_init__(self):
        _positive(self, "length_mm", "thickness_mm", "width_mm", "E_MPa")
        _poisson(self)
        if self.length_mm <= (2 * END_MARGIN_PER_THICKNESS) * self.thickness_mm:
            raise DesignError(f"bar length_mm ({self.length_mm} mm) leaves no middle region clear of the ends")


@dataclass(frozen=True)
class FilletSpecimen:
    """Straight beam (thickness H, length L along its axis from the block face, mm) on a wide block
    through fillets of radius r (mm) on both sides. The block face is x = 0; the beam's axis leaves the
    origin at ``inclination_rad`` to the face normal +x (counter-clockwise positive: the fillet above
    the beam then sits in the acute corner). Defaults: L = r + 4 H, block half-height 5 H beyond the
    fillets, depth 5 H."""

    thickness_mm: float
    fillet_radius_mm: float
    width_mm: float = 1.0
    length_mm: float | None = None
    block_half_height_mm: float | None = None
    block_depth_mm: float | None = None
    inclination_rad: float = 0.0
    E_MPa: float = 1000.0
    nu: float = 0.3

    def __post_init__(self):
        H, r = self.thickness_mm, self.fillet_radius_mm
        _positive(self, "thickness_mm", "fillet_radius_mm", "width_mm", "E_MPa")
        _poisson(self)
        if not abs(self.inclination_rad) <= MAX_INCLINATION_RAD:
            raise DesignError(f"inclination_rad must lie within +-{MAX_INCLINATION_RAD:.3f} rad, "
                              f"got {self.inclination_rad}")
        defaults = {"length_mm": r + 4 * H, "block_half_height_mm": self.fillet_reach_mm + 5 * H,
                    "block_depth_mm": 5 * H}
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        _positive(self, *defaults)
        if self.length_mm <= r + H:
            raise DesignError(f"beam length_mm ({self.length_mm} mm) must exceed fillet radius + H ({r + H} mm)")
        if self.block_half_height_mm <= self.fillet_reach_mm:
            raise DesignError(f"block_half_height_mm ({self.block_half_height_mm} mm) must exceed the "
                              f"fillets' reach on the block face ({self.fillet_reach_mm} mm)")

    def fillet_centres_mm(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Centres (x, y mm) of the fillet above (+n side) and below the beam: each is r from the
        block face and H/2 + r from the beam's axis."""
        r, c, psi = self.fillet_radius_mm, self.thickness_mm / 2, self.inclination_rad
        above = (r, (c + r + r * math.sin(psi)) / math.cos(psi))
        below = (r, (r * math.sin(psi) - c - r) / math.cos(psi))
        return above, below

    @property
    def fillet_reach_mm(self) -> float:
        """Largest |y| (mm) where a fillet meets the block face."""
        return max(abs(y) for _, y in self.fillet_centres_mm())


# ----------------------------------------------------------------------------------------- results

@dataclass(frozen=True)
class FibreStress:
    """Hoop stress sigma_tt (MPa) along one fibre at FIBRE_SAMPLES evenly spaced points of the middle
    region (``position`` is the polar angle in rad on an arc, x in mm on a straight bar)."""

    position: np.ndarray
    sigma_tt_MPa: np.ndarray

    @property
    def peak_MPa(self) -> float:
        """Signed sigma_tt of largest magnitude (MPa)."""
        return float(self.sigma_tt_MPa[np.argmax(np.abs(self.sigma_tt_MPa))])


@dataclass(frozen=True)
class BarSolution:
    """One mesh level of an arc or straight bar: fibre stresses and the reaction at end B.

    ``reaction`` is what the rigid body at B applies to the bar: (F_x N, F_y N, moment N*mm about the
    arc centre, or about the origin for a straight bar). Inner fibre: r = R - H/2 (y = -H/2 on a
    straight bar); outer: r = R + H/2 (y = +H/2)."""

    inner: FibreStress
    outer: FibreStress
    reaction: tuple[float, float, float]
    elements_per_thickness: float
    dofs: int

    @property
    def peak_MPa(self) -> float:
        """Largest |sigma_tt| on either fibre (MPa): the quantity that convergence is judged on."""
        return max(abs(self.inner.peak_MPa), abs(self.outer.peak_MPa))


@dataclass(frozen=True)
class ArcSolution(BarSolution):
    """A :class:`BarSolution` of an arc of centre-line radius ``radius_mm`` (fibre positions are polar
    angles, rad)."""

    radius_mm: float = 0.0

    def section_forces(self, angle_rad, counter_clockwise: bool = True):
        """(N N, V N, M N*mm) arrays at the radial cuts ``angle_rad`` through the centre line, in the
        frame running counter-clockwise (A to B: kappa = +1/R, n towards the centre, y = +H/2 the inner
        fibre) or clockwise (B to A: kappa = -1/R, n outwards, y = +H/2 the outer fibre).

        The positive face of a cut (outward normal +t) carries the force of the downstream piece: the
        reaction at B when t runs towards B, its opposite when t runs from B; M is taken about the cut's
        centroid."""
        angle = np.asarray(angle_rad, dtype=float)
        px, py = self.radius_mm * np.cos(angle), self.radius_mm * np.sin(angle)
        s = 1.0 if counter_clockwise else -1.0
        tx, ty = -s * np.sin(angle), s * np.cos(angle)
        nx, ny = -ty, tx
        fx, fy, moment = self.reaction
        return s * (fx * tx + fy * ty), s * (fx * nx + fy * ny), s * (moment - (px * fy - py * fx))

    def compare(self, fibre_stresses, counter_clockwise: bool = True) -> "PeakComparison":
        """The continuum's peak hoop stress over both fibres of the middle region against a beam
        formula ``fibre_stresses(N, M, kappa_1_per_mm)`` -> (sigma at y = +H/2, sigma at y = -H/2)
        evaluated with this arc's section forces at the same cuts, in the chosen frame."""
        N, _, M = self.section_forces(self.inner.position, counter_clockwise)
        plus, minus = fibre_stresses(N, M, (1.0 if counter_clockwise else -1.0) / self.radius_mm)
        inner, outer = (plus, minus) if counter_clockwise else (minus, plus)
        continuum = np.concatenate((self.inner.sigma_tt_MPa, self.outer.sigma_tt_MPa))
        formula = np.concatenate((np.broadcast_to(inner, N.shape), np.broadcast_to(outer, N.shape)))
        at = int(np.argmax(np.abs(continuum)))
        fibre = "inner" if at < len(N) else "outer"
        return PeakComparison(float(continuum[at]), float(formula[np.argmax(np.abs(formula))]), float(formula[at]),
                              fibre)


@dataclass(frozen=True)
class PeakComparison:
    """Peak hoop stress (MPa, signed) of the continuum and of a formula over the same cuts: the
    formula's own peak and its value where the continuum peaks (on the ``fibre`` "inner" or "outer")."""

    continuum_MPa: float
    formula_MPa: float
    formula_at_continuum_peak_MPa: float
    fibre: str

    @property
    def error(self) -> float:
        """(|formula peak| - |continuum peak|) / |continuum peak|."""
        return abs(self.formula_MPa) / abs(self.continuum_MPa) - 1.0


@dataclass(frozen=True)
class FilletSolution:
    """One mesh level of a filleted root.

    Peaks over the boundary nodes of both fillet arcs (MPa) with their location (x, y mm). Section
    forces at the cut through the axis at s = 0 (where the axis meets the block face), in the beam's
    frame (t along the axis, n = t turned +90 deg): N (N), V (N), M (N*mm); ``nominal_MPa`` =
    |N|/A + 6|M|/(B H^2) there and ``kt`` = peak von Mises / nominal. Under a transverse force the
    moment falls along the beam: ``peak_section_nominal_MPa`` is the nominal stress at the cut s
    through the peak, ``kt_local`` the peak over it. ``span_MPa``: sigma_tt on the beam's +n and -n
    surfaces at mid-span s = ``span_s_mm``, far from both the root and the tip; ``clamp_reaction``:
    (F_x N, F_y N, moment N*mm about (-depth, 0)) the clamp applies to the block."""

    peak_von_mises_MPa: float
    peak_principal_MPa: float
    peak_location_mm: tuple[float, float]
    root_forces: tuple[float, float, float]
    nominal_MPa: float
    peak_section_nominal_MPa: float
    clamp_reaction: tuple[float, float, float]
    span_s_mm: float
    span_MPa: tuple[float, float]
    elements_per_thickness: float
    dofs: int

    @property
    def kt(self) -> float:
        return self.peak_von_mises_MPa / self.nominal_MPa

    @property
    def kt_local(self) -> float:
        return self.peak_von_mises_MPa / self.peak_section_nominal_MPa

    @property
    def peak_MPa(self) -> float:
        return self.peak_von_mises_MPa


@dataclass(frozen=True)
class Converged:
    """The finest solution of a refinement and the peak (MPa) at every level: (elements per H, peak)."""

    solution: object
    levels: list[tuple[float, float]]

    @property
    def change(self) -> float:
        """Relative change of the peak over the last refinement."""
        (_, coarse), (_, fine) = self.levels[-2:]
        return abs(fine - coarse) / abs(fine)


def converge(solve, tolerance: float = 0.01, start: float = 6.0, factor: float = math.sqrt(2),
             max_levels: int = 6) -> Converged:
    """Call ``solve(elements_per_thickness)`` on meshes refined by ``factor`` from ``start`` until the
    solution's ``peak_MPa`` changes by less than ``tolerance`` (relative); SolverError otherwise."""
    levels, previous, n = [], None, start
    for _ in range(max_levels):
        solution = solve(n)
        levels.append((n, solution.peak_MPa))
        if previous is not None and abs(solution.peak_MPa - previous) <= tolerance * abs(solution.peak_MPa):
            return Converged(solution, levels)
        previous, n = solution.peak_MPa, n * factor
    raise SolverError(f"peak stress did not settle to {tolerance:.1%} in {max_levels} mesh levels: "
                      + ", ".join(f"{p:.4g} MPa at {e:.3g}/H" for e, p in levels))


# -------------------------------------------------------------------------------------- the solves

def solve_arc(specimen: ArcSpecimen, elements_per_thickness: float, rotation_rad: float | None = None,
              pivot_mm: tuple[float, float] | None = None, end_load=None) -> ArcSolution:
    """End A clamped; end B turned by ``rotation_rad`` (counter-clockwise positive) with its translation
    free (a pure end moment), or turned rigidly about the fixed point ``pivot_mm`` (x, y mm), or free
    under ``end_load`` = (F_x N, F_y N, moment N*mm about B's face centroid)."""
    sp = specimen
    if (rotation_rad is None) == (end_load is None) or (pivot_mm is not None and rotation_rad is None):
        raise DesignError("the arc needs either rotation_rad (optionally with pivot_mm) or end_load")
    a, b, phi = sp.inner_radius_mm, sp.outer_radius_mm, sp.sweep_rad
    c, s = math.cos(phi), math.sin(phi)
    curves = {
        "end_a": ("line", (a, 0.0), (b, 0.0)),
        "outer": ("arc", (0.0, 0.0), b, 0.0, phi),
        "end_b": ("line", (b * c, b * s), (a * c, a * s)),
        "inner": ("arc", (0.0, 0.0), a, phi, 0.0),
    }
    # the hoop stress varies over a length of about min(H, r): tight arcs get finer elements inside
    n, H = elements_per_thickness, sp.thickness_mm
    mesh, nodes = _mesh(curves, lambda x, y: min(H, math.hypot(x, y)) / n)
    model = _LinearModel(mesh, sp.E_MPa, sp.nu, sp.width_mm)
    centroid_b = (sp.radius_mm * c, sp.radius_mm * s)
    if end_load is not None:
        end_b = model.rigid_end(nodes["end_b"], centroid_b, prescribed=(None, None, None), load=end_load)
    elif pivot_mm is None:
        end_b = model.rigid_end(nodes["end_b"], centroid_b, prescribed=(None, None, rotation_rad))
    else:
        px, py = pivot_mm
        # a rigid turn about the pivot is the same turn about the centroid plus the pivot's offset
        ux, uy = -rotation_rad * (centroid_b[1] - py), rotation_rad * (centroid_b[0] - px)
        end_b = model.rigid_end(nodes["end_b"], centroid_b, prescribed=(ux, uy, rotation_rad))
    end_a = model.rigid_end(nodes["end_a"], (sp.radius_mm, 0.0), prescribed=(0.0, 0.0, 0.0))
    u = model.solve([end_a, end_b])
    fx, fy, m_c = model.reaction(u, end_b)
    moment_origin = m_c + (centroid_b[0] * fy - centroid_b[1] * fx)
    strain = model.nodal_strain(u)
    samples = np.linspace(sp.margin_rad, phi - sp.margin_rad, FIBRE_SAMPLES)
    fibres = []
    for name in ("inner", "outer"):
        index = model.scalar_nodes(nodes[name])
        x, y = model.scalar_locations[:, index]
        angle = np.arctan2(y, x)
        angle = np.where(angle < -1e-9, angle + 2 * math.pi, angle)
        order = np.argsort(angle)
        t, index = angle[order], index[order]
        sigma = model.surface_stress(strain, index, np.vstack((-np.sin(t), np.cos(t))))
        fibres.append(FibreStress(samples, np.interp(samples, t, sigma)))
    return ArcSolution(fibres[0], fibres[1], (fx, fy, moment_origin), elements_per_thickness, model.dofs,
                       radius_mm=sp.radius_mm)


def solve_straight_bar(specimen: StraightBarSpecimen, elements_per_thickness: float,
                       rotation_rad: float) -> BarSolution:
    """Pure end moment on a straight bar: end x = 0 clamped, end x = L turned by ``rotation_rad``
    with its translation free."""
    sp = specimen
    L, c = sp.length_mm, sp.thickness_mm / 2
    curves = {
        "bottom": ("line", (0.0, -c), (L, -c)),
        "end_b": ("line", (L, -c), (L, c)),
        "top": ("line", (L, c), (0.0, c)),
        "end_a": ("line", (0.0, c), (0.0, -c)),
    }
    h = sp.thickness_mm / elements_per_thickness
    mesh, nodes = _mesh(curves, lambda x, y: h)
    model = _LinearModel(mesh, sp.E_MPa, sp.nu, sp.width_mm)
    end_a = model.rigid_end(nodes["end_a"], (0.0, 0.0), prescribed=(0.0, 0.0, 0.0))
    end_b = model.rigid_end(nodes["end_b"], (L, 0.0), prescribed=(None, None, rotation_rad))
    u = model.solve([end_a, end_b])
    fx, fy, m_c = model.reaction(u, end_b)
    strain = model.nodal_strain(u)
    margin = END_MARGIN_PER_THICKNESS * sp.thickness_mm
    samples = np.linspace(margin, L - margin, FIBRE_SAMPLES)
    fibres = []
    for name in ("bottom", "top"):
        fibres.append(FibreStress(samples, np.interp(samples, *model.surface_stress_along(strain, nodes[name], (1.0, 0.0)))))
    return BarSolution(fibres[0], fibres[1], (fx, fy, m_c + L * fy), elements_per_thickness, model.dofs)


def solve_fillet(specimen: FilletSpecimen, elements_per_thickness: float, moment_Nmm: float = 0.0,
                 force_N: float = 0.0, axial_N: float = 0.0) -> FilletSolution:
    """The beam's free end (a rigid body at its face centroid, L along the axis) loaded by a moment
    (N*mm, counter-clockwise positive), a transverse force along the beam's normal n (N) and an axial
    force along its axis (N, tension); the block's far edge clamped. Section forces in the beam's
    frame (t along the axis, n = t turned +90 deg)."""
    sp = specimen
    H, r, L = sp.thickness_mm, sp.fillet_radius_mm, sp.length_mm
    W, D, c, psi = sp.block_half_height_mm, sp.block_depth_mm, sp.thickness_mm / 2, sp.inclination_rad
    if moment_Nmm == 0 and force_N == 0 and axial_N == 0:
        raise DesignError("the fillet specimen needs a non-zero moment_Nmm, force_N or axial_N")
    t = np.array([math.cos(psi), math.sin(psi)])
    n_ = np.array([-t[1], t[0]])
    (ax, ay), (bx, by) = sp.fillet_centres_mm()

    def beam_point(s_mm, q_mm):
        return tuple(float(v) for v in s_mm * t + q_mm * n_)

    s_above, s_below = float(np.dot((ax, ay), t)), float(np.dot((bx, by), t))  # fillets end on the sides
    # arcs run clockwise about their centres: above from the beam side (direction -n) to the face (-x),
    # below from the face to the beam side (direction +n)
    curves = {
        "block_bottom": ("line", (-D, -W), (0.0, -W)),
        "face_bottom": ("line", (0.0, -W), (0.0, by)),
        "fillet_bottom": ("arc", (bx, by), r, math.pi, 0.5 * math.pi + psi),
        "beam_bottom": ("line", beam_point(s_below, -c), beam_point(L, -c)),
        "tip": ("line", beam_point(L, -c), beam_point(L, c)),
        "beam_top": ("line", beam_point(L, c), beam_point(s_above, c)),
        "fillet_top": ("arc", (ax, ay), r, -0.5 * math.pi + psi, -math.pi),
        "face_top": ("line", (0.0, ay), (0.0, W)),
        "block_top": ("line", (0.0, W), (-D, W)),
        "clamp": ("line", (-D, W), (-D, -W)),
    }
    n = elements_per_thickness
    fine, beam, coarse = min(H, r) / n, H / n, H

    def size(x, y):
        d = min(_distance_to_arc(x, y, ax, ay, r, -math.pi, -0.5 * math.pi + psi),
                _distance_to_arc(x, y, bx, by, r, 0.5 * math.pi + psi, math.pi))
        h = min(fine + FILLET_SIZE_GRADING * d, coarse)
        if x > 0 and abs(-x * t[1] + y * t[0]) < c + r:  # in the beam
            h = min(h, beam)
        return h

    mesh, nodes = _mesh(curves, size)
    model = _LinearModel(mesh, sp.E_MPa, sp.nu, sp.width_mm)
    clamp = model.rigid_end(nodes["clamp"], (-D, 0.0), prescribed=(0.0, 0.0, 0.0))
    load = (*(axial_N * t + force_N * n_), moment_Nmm)
    tip = model.rigid_end(nodes["tip"], beam_point(L, 0.0), prescribed=(None, None, None), load=load)
    u = model.solve([clamp, tip])
    fx, fy, m_tip = model.reaction(u, tip)
    clamp_reaction = model.reaction(u, clamp)
    # the cut at s through the axis: its positive face (normal t) carries the tip load; M about s t
    N, V = fx * t[0] + fy * t[1], fx * n_[0] + fy * n_[1]

    def moment(s_mm):
        return m_tip + (L - s_mm) * V

    def nominal(s_mm):
        return abs(N) / (sp.width_mm * H) + 6 * abs(moment(s_mm)) / (sp.width_mm * H**2)

    strain = model.nodal_strain(u)
    sigma, where = [], []
    for name, (cx, cy) in (("fillet_bottom", (bx, by)), ("fillet_top", (ax, ay))):
        index = model.scalar_nodes(nodes[name])
        x, y = model.scalar_locations[:, index]
        radial = np.vstack((x - cx, y - cy)) / r
        sigma.append(model.surface_stress(strain, index, np.vstack((-radial[1], radial[0]))))
        where.append(model.scalar_locations[:, index])
    sigma, where = np.concatenate(sigma), np.hstack(where)
    # the fillet surface is traction-free: sigma_tt is the only stress there, so von Mises = |sigma_tt|
    # and the largest principal stress is the largest sigma_tt
    peak = int(np.argmax(np.abs(sigma)))
    x_peak, y_peak = float(where[0, peak]), float(where[1, peak])
    span_s = 0.5 * (max(s_above, s_below) + L)
    span = tuple(float(np.interp(span_s, *model.surface_stress_along(strain, nodes[name], t)))
                 for name in ("beam_top", "beam_bottom"))
    return FilletSolution(float(abs(sigma[peak])), float(sigma.max()), (x_peak, y_peak), (N, V, moment(0.0)),
                          nominal(0.0), nominal(float(np.dot((x_peak, y_peak), t))), clamp_reaction, span_s, span,
                          elements_per_thickness, model.dofs)


# --------------------------------------------------------------------------------- closed forms

def curved_bar_pure_bending_MPa(inner_radius_mm: float, outer_radius_mm: float, width_mm: float,
                                moment_Nmm: float, radius_mm):
    """Hoop stress (MPa) of a curved bar a <= r <= b in pure bending (Golovin 1881; Timoshenko &
    Goodier, Theory of Elasticity, sec. 29): sigma = (4 M / (B N)) (-a^2 b^2/r^2 ln(b/a) + b^2 ln(r/b)
    + a^2 ln(a/r) + b^2 - a^2), N = (b^2 - a^2)^2 - 4 a^2 b^2 ln(b/a)^2, with ``moment_Nmm`` = M the
    z-moment about the centre of the hoop tractions on the face whose normal points counter-clockwise:
    positive closes the bar, compression at r = a (the sign checked against the continuum)."""
    a, b, r = inner_radius_mm, outer_radius_mm, np.asarray(radius_mm, dtype=float)
    log = math.log(b / a)
    N = (b**2 - a**2) ** 2 - 4 * a**2 * b**2 * log**2
    return (4 * moment_Nmm / (width_mm * N)) * (-a**2 * b**2 / r**2 * log + b**2 * np.log(r / b)
                                                + a**2 * np.log(a / r) + b**2 - a**2)


def curved_bar_end_force_MPa(inner_radius_mm: float, outer_radius_mm: float, width_mm: float,
                             axial_N, radius_mm):
    """Hoop stress (MPa) of a curved bar a <= r <= b loaded by a force whose line of action passes
    through the centre (Golovin; Timoshenko & Goodier, sec. 31): sigma = P/N (3 r - a^2 b^2 / r^3 -
    (a^2 + b^2)/r) sin(theta), written here through the section's axial force ``axial_N`` (the hoop
    resultant, N), which fixes P sin(theta) and the sign."""
    a, b, r = inner_radius_mm, outer_radius_mm, np.asarray(radius_mm, dtype=float)
    shape = 3 * r - a**2 * b**2 / r**3 - (a**2 + b**2) / r
    resultant = (b**2 - a**2) - (a**2 + b**2) * math.log(b / a)  # integral of the shape over [a, b]
    return axial_N * shape / (width_mm * resultant)


def curved_bar_hoop_stress_MPa(inner_radius_mm: float, outer_radius_mm: float, width_mm: float,
                               axial_N, moment_Nmm, radius_mm):
    """Hoop stress (MPa) at radius r of a section of a curved bar far from its ends that carries the
    axial force N (hoop resultant, tension positive) and the moment M about its centroid on the centre
    line R = (a + b)/2 (z-moment of the tractions on the face whose normal points counter-clockwise):
    any end load is a force through the centre plus a couple, so the section is the sum of
    :func:`curved_bar_end_force_MPa` (N) and :func:`curved_bar_pure_bending_MPa` (M + N R, the moment
    about the centre). The shear force does not enter the hoop stress."""
    a, b = inner_radius_mm, outer_radius_mm
    moment_about_centre = np.asarray(moment_Nmm, dtype=float) + np.asarray(axial_N, dtype=float) * 0.5 * (a + b)
    return (curved_bar_pure_bending_MPa(a, b, width_mm, moment_about_centre, radius_mm)
            + curved_bar_end_force_MPa(a, b, width_mm, axial_N, radius_mm))


# ------------------------------------------------------------------------------------ the machinery

@dataclass
class _RigidEnd:
    dofs: np.ndarray          # global dofs tied to the master
    transform: np.ndarray     # (len(dofs), 3): u_dof = transform @ (U_x, U_y, theta)
    prescribed: tuple         # value or None per master component
    load: tuple               # generalised load on the free master components (N, N, N*mm)


class _LinearModel:
    """Linear plane-stress P2 model of a quadratic triangle mesh (out-of-plane thickness B, mm)."""

    def __init__(self, mesh: MeshTri2, E_MPa: float, nu: float, width_mm: float):
        self.mesh = mesh
        self.basis = Basis(mesh, ElementVector(ElementTriP2()), intorder=4)
        self.scalar = Basis(mesh, ElementTriP2(), intorder=4)
        self.E = E_MPa
        self.mu = E_MPa / (2 * (1 + nu))
        self.lam = E_MPa * nu / (1 - nu**2)  # plane-stress Lame parameter
        lam, mu = self.lam, self.mu

        @BilinearForm
        def stiffness(u, v, w):
            strain = sym_grad(u)
            return ddot(2 * mu * strain + lam * eye(trace(strain), 2), sym_grad(v))

        self.K = (asm(stiffness, self.basis) * width_mm).tocsr()
        self.locations = self.basis.doflocs
        self.component = np.zeros(self.basis.N, dtype=int)
        self.component[self.basis.get_dofs().all(["u^2"])] = 1
        self.scalar_locations = self.scalar.doflocs
        self._tolerance = MATCH_TOLERANCE * max(1.0, float(np.abs(self.locations).max()))
        self._tree = cKDTree(self.locations.T)
        self._scalar_tree = cKDTree(self.scalar_locations.T)

    @property
    def dofs(self) -> int:
        return int(self.basis.N)

    def _match(self, tree, points) -> np.ndarray:
        found = tree.query_ball_point(np.asarray(points), self._tolerance)
        index = np.unique(np.concatenate([np.asarray(f, dtype=int) for f in found]))
        if len(index) == 0:
            raise SolverError("no mesh node lies on a named boundary of the specimen")
        return index

    def scalar_nodes(self, points) -> np.ndarray:
        """Scalar P2 node indices at the given boundary node coordinates (k, 2)."""
        return self._match(self._scalar_tree, points)

    def rigid_end(self, points, reference_mm, prescribed, load=(0.0, 0.0, 0.0)) -> _RigidEnd:
        dofs = self._match(self._tree, points)
        x, y = self.locations[:, dofs]
        is_x = self.component[dofs] == 0
        transform = np.zeros((len(dofs), 3))
        transform[is_x, 0] = 1.0
        transform[~is_x, 1] = 1.0
        transform[:, 2] = np.where(is_x, -(y - reference_mm[1]), x - reference_mm[0])
        return _RigidEnd(dofs, transform, tuple(prescribed), tuple(load))

    def solve(self, ends: list[_RigidEnd]) -> np.ndarray:
        """Displacements with every end's face following its master."""
        tied = np.concatenate([end.dofs for end in ends])
        if len(np.unique(tied)) != len(tied):
            raise SolverError("two rigid ends share a node")
        free = np.setdiff1d(np.arange(self.dofs), tied)
        rows, cols, vals = [free], [np.arange(len(free))], [np.ones(len(free))]
        u_fixed = np.zeros(self.dofs)
        loads = []
        column = len(free)
        for end in ends:
            for k in range(3):
                if end.prescribed[k] is None:
                    rows.append(end.dofs)
                    cols.append(np.full(len(end.dofs), column))
                    vals.append(end.transform[:, k])
                    loads.append(end.load[k])
                    column += 1
                else:
                    u_fixed[end.dofs] += end.transform[:, k] * end.prescribed[k]
        P = csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(self.dofs, column))
        rhs = -(P.T @ (self.K @ u_fixed))
        rhs[len(free):] += np.asarray(loads, dtype=float)
        z = spsolve((P.T @ self.K @ P).tocsc(), rhs)
        if not np.all(np.isfinite(z)):
            raise SolverError("the specimen's linear system is singular (a rigid end left unrestrained?)")
        return P @ z + u_fixed

    def reaction(self, u, end: _RigidEnd) -> tuple[float, float, float]:
        """Generalised force the master applies to the part: (F_x N, F_y N, moment about its reference
        point N*mm)."""
        force = (self.K @ u)[end.dofs]
        return tuple(float(v) for v in end.transform.T @ force)

    def surface_stress(self, strain, index, tangent) -> np.ndarray:
        """sigma_tt (MPa) at the scalar nodes ``index`` of a traction-free boundary with unit tangents
        ``tangent`` (2, k): plane stress with sigma_nn = sigma_nt = 0 gives sigma_tt = E eps_tt, free of
        the normal derivative that the element strains resolve worst."""
        exx, eyy, exy = strain[:, index]
        tx, ty = tangent
        return self.E * (exx * tx**2 + 2 * exy * tx * ty + eyy * ty**2)

    def surface_stress_along(self, strain, points, direction) -> tuple[np.ndarray, np.ndarray]:
        """(position along ``direction`` mm, ascending; sigma_tt MPa) on a straight traction-free
        boundary through ``points`` running along the unit vector ``direction``."""
        index = self.scalar_nodes(points)
        position = np.asarray(direction) @ self.scalar_locations[:, index]
        order = np.argsort(position)
        tangent = np.repeat(np.asarray(direction, dtype=float)[:, None], len(index), axis=1)
        return position[order], self.surface_stress(strain, index[order], tangent)

    def nodal_strain(self, u) -> np.ndarray:
        """(eps_xx, eps_yy, eps_xy) at every scalar P2 node, averaged over the elements sharing it."""
        reference = ElementTriP2.doflocs.T
        at_nodes = Basis(self.mesh, ElementVector(ElementTriP2()), quadrature=(reference, np.ones(6) / 12))
        gradient = at_nodes.interpolate(u).grad  # (2, 2, elements, 6 nodes)
        exx, eyy = gradient[0, 0], gradient[1, 1]
        exy = 0.5 * (gradient[0, 1] + gradient[1, 0])
        nodes = self.scalar.element_dofs.T  # (elements, 6): local node order of ElementTriP2.doflocs
        total = np.zeros((3, self.scalar.N))
        count = np.zeros(self.scalar.N)
        for k, component in enumerate((exx, eyy, exy)):
            np.add.at(total[k], nodes, component)
        np.add.at(count, nodes, 1.0)
        return total / count


def _mesh(curves: dict, size, order: int = 2):
    """Quadratic triangles of the region bounded by the closed, counter-clockwise chain ``curves``
    (name -> ("line", p0, p1) or ("arc", centre, radius, start angle, end angle), angles in rad, the
    arc running from start to end); element size ``size(x, y)`` (mm).
    Returns (MeshTri2, {name: boundary node coordinates (k, 2) including the end points})."""
    import gmsh

    with signal_handlers_kept():  # gmsh resets SIGTERM and SIGHUP; interruptible=False keeps Ctrl-C
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 0)
        gmsh.model.add("specimen")
        geo = gmsh.model.geo
        point_tags: dict[tuple[float, float], int] = {}

        def point(p):
            key = (round(p[0], 12), round(p[1], 12))
            if key not in point_tags:
                point_tags[key] = geo.addPoint(p[0], p[1], 0.0)
            return point_tags[key]

        curve_tags: dict[str, list[int]] = {}
        for name, (kind, *args) in curves.items():
            if kind == "line":
                curve_tags[name] = [geo.addLine(point(args[0]), point(args[1]))]
                continue
            (cx, cy), radius, start, end = args
            centre = geo.addPoint(cx, cy, 0.0)
            pieces = max(1, math.ceil(abs(end - start) / (0.5 * math.pi) - 1e-9))  # gmsh arcs < pi
            ends = [point((cx + radius * math.cos(t), cy + radius * math.sin(t)))
                    for t in np.linspace(start, end, pieces + 1)]
            curve_tags[name] = [geo.addCircleArc(p, centre, q) for p, q in zip(ends[:-1], ends[1:])]
        loop = geo.addCurveLoop([tag for tags in curve_tags.values() for tag in tags])
        geo.addPlaneSurface([loop])
        geo.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
        gmsh.model.mesh.setSizeCallback(lambda dim, tag, x, y, z, lc: size(x, y))
        gmsh.model.mesh.generate(2)
        gmsh.model.mesh.setOrder(order)
        node_tags, coordinates, _ = gmsh.model.mesh.getNodes()
        kinds, _, element_nodes = gmsh.model.mesh.getElements(dim=2)
        boundary = {}
        for name, tags in curve_tags.items():
            boundary[name] = np.concatenate([gmsh.model.mesh.getNodes(1, tag, includeBoundary=True)[1]
                                             .reshape(-1, 3)[:, :2] for tag in tags])
    except Exception as error:  # gmsh raises bare Exceptions with its log message
        raise SolverError(f"gmsh could not mesh the specimen: {error}") from None
    finally:
        gmsh.finalize()
    triangles = [nodes for kind, nodes in zip(kinds, element_nodes) if kind == 9]  # 6-node triangles
    if not triangles:
        raise SolverError("gmsh produced no quadratic triangles for the specimen")
    index = np.full(int(node_tags.max()) + 1, -1)
    index[node_tags.astype(int)] = np.arange(len(node_tags))
    points = coordinates.reshape(-1, 3)[:, :2]
    cells = index[np.concatenate(triangles).astype(int).reshape(-1, 6)]
    used = np.unique(cells)
    renumber = np.full(len(points), -1)
    renumber[used] = np.arange(len(used))
    mesh = MeshTri2(np.ascontiguousarray(points[used].T), np.ascontiguousarray(renumber[cells].T))
    return mesh, boundary


def _distance_to_arc(x, y, cx, cy, radius, start_rad, end_rad) -> float:
    """Distance (mm) from (x, y) to the circular arc about (cx, cy) between two polar angles."""
    angle = math.atan2(y - cy, x - cx)
    low, high = min(start_rad, end_rad), max(start_rad, end_rad)
    if low <= angle <= high:
        return abs(math.hypot(x - cx, y - cy) - radius)
    ends = [(cx + radius * math.cos(t), cy + radius * math.sin(t)) for t in (start_rad, end_rad)]
    return min(math.hypot(x - ex, y - ey) for ex, ey in ends)


def _poisson(obj):
    if not -1 < obj.nu < 0.5:
        raise DesignError(f"{type(obj).__name__} Poisson ratio nu must lie in (-1, 0.5), got {obj.nu}")


def _positive(obj, *names):
    for name in names:
        value = getattr(obj, name)
        if not (value is not None and np.isfinite(value) and value > 0):
            raise DesignError(f"{type(obj).__name__} {name} must be positive, got {value}")
