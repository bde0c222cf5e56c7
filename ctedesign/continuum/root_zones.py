"""The root zones of a CTE from the continuum of its printed outline: plane stress, or 3D.

For each ring, the outline is cut at every beam's first clean section (see :func:`clean_section_arc_mm`)
and the part on the ring's side is meshed: the ring with the N root zones, fillets, oblique junctions,
keyways and bolt holes as printed. It is held where the part is held (the bore turns with the shaft,
the outer rim is clamped), and the N cut sections are loaded alike (cyclic symmetry) by the
Saint-Venant tractions of a beam section (uniform axial stress, parabolic shear, linear bending
stress) for each unit force and moment in turn. The work-conjugate motions of beam 0's cut give the
zone's flexibility, whose inverse is its 3 x 3 stiffness, and the solutions its stress field per
unit motion (:class:`ctedesign.mechanics.root_zone.RootZone`). Tractions, not a cut held as a rigid
line: a rigid line puts a stress peak in its corners that grows with the mesh.

Linear small strain, quadratic elements: plane stress on triangles (``root_model = "continuum"``,
about 0.15 s of CPU a design), or the zone's outline extruded through the width (``"continuum_3d"``:
half the width with a symmetry plane, P2 tetrahedra, tractions uniform through the width; about 7
s). Plane stress leaves the width free to contract; where a root's stress varies over lengths
shorter than the width B, the middle of the width is held close to plane strain, and the printed
ring is stiffer than its plane-stress model: 4-8 % in the three stiffness entries of a printable
TPU spring (B = 10 mm, H = 3.5 mm, nu = 0.45), which is most of what the 3D continuum of the whole
part adds over plane stress. The result is cached per design, outline options, material and model
(built under a lock: gmsh is one process-wide state).
"""

import contextlib
import dataclasses
import functools
import math
import threading

import manifold3d
import numpy as np
import scipy.sparse
from scipy.sparse.linalg import splu
from skfem import Basis, BilinearForm, FacetBasis, LinearForm, asm

from ..errors import DesignError
from ..geometry.centerline import rotation_matrix
from ..geometry.cte import CTEDesign
from ..geometry.outline import (MIN_TOLERANCE_MM, OutlineOptions, _circle, _stroke, circle_segments, cte_outline,
                                root_fillet_radius_mm)
from ..mechanics.root_zone import ROOT_SIDES, RootZone
from .mesher import MeshSize, mesh_polygons
from .plane_stress import PlaneStressModel
from .solid import SolidModel

#: element size in the zone over the beam thickness (the zone's stiffness changes by 0.1 % from
#: H/3 to H/6 on a 3.5 mm printable TPU spring). H/4, not H/3: each design meshes its zones anew, and
#: the peak stress of the 3D zones departs from a smooth function of H by 0.1 % at H/4, 0.4 % at H/3
#: (benches/bench_zone_noise.py), which an optimiser's steps must stay above
FINE_PER_THICKNESS = 0.25
#: coarse element size far from the roots over the fine size
COARSE_PER_FINE = 4.0
#: the cut lies this fraction of H beyond the last section wider than the beam
CUT_MARGIN_PER_THICKNESS = 0.1
#: step of the search for the clean section along the centre line, over H
SEARCH_STEP_PER_THICKNESS = 0.05
#: a section is clean when its measured width exceeds H by at most this plus twice the outline's
#: chordal tolerance (the polygonised edges)
WIDTH_ROUND_OFF_MM = 1e-3
#: chordal tolerance of the zone's outline over the root fillet radius: segments of 8 deg on the
#: fillet arc. The study's tolerance (0.05 mm) cuts a fillet of H/2 = 0.8 mm into 40 deg segments
#: whose corners the zone's peak stress resolves as it is refined (+22 % from H/3 to H/12); at
#: this tolerance it changes by 0.4 % (tests/test_root_zones.py)
CHORD_PER_FILLET_RADIUS = 0.0025
#: thickness of the probe strip that measures a section's width (mm)
PROBE_MM = 0.01
#: 3D zones: the largest layer of tetrahedra through the half width, over H (at least
#: MIN_SOLID_LAYERS; a 3.5 mm printable TPU spring's zone stiffness changes by 0.4 % from 2 to 4 layers)
SOLID_LAYER_PER_THICKNESS = 1.5
MIN_SOLID_LAYERS = 2


def root_zones(design: CTEDesign, options: OutlineOptions, E_MPa: float, nu: float,
               solid: bool = False) -> tuple[RootZone, RootZone]:
    """The hub's and the outer ring's root zones of ``design`` printed with ``options`` in a
    material of Young's modulus ``E_MPa`` and Poisson's ratio ``nu``: plane stress, or with
    ``solid`` the 3D continuum over the width; from a reduced model in use
    (:func:`using_reduced_zones`) whose context covers the design."""
    for model in _REDUCED_IN_USE:
        if model.covers(design, options, nu, solid):
            return model.zones(design, options, float(E_MPa))
    return _cached_root_zones(design, options, float(E_MPa), float(nu), bool(solid))


#: reduced zone models (ctedesign.continuum.reduced_zones) that root_zones answers from
_REDUCED_IN_USE: list = []


@contextlib.contextmanager
def using_reduced_zones(model):
    """Within the block, :func:`root_zones` takes the zones of designs that ``model`` covers from it
    (``None``: no change)."""
    if model is None:
        yield
        return
    _REDUCED_IN_USE.insert(0, model)
    try:
        yield
    finally:
        _REDUCED_IN_USE.remove(model)


#: gmsh keeps one state per process: zones are built one at a time (sweep threads, dask workers)
_BUILD_LOCK = threading.Lock()


def zone_outline_options(design: CTEDesign, options: OutlineOptions) -> OutlineOptions:
    """The outline options the zones are meshed with: the study's, with the chordal tolerance
    brought down to CHORD_PER_FILLET_RADIUS of the root fillet radius (not below the outline's
    least), so that a fillet is a smooth arc on the zone's finest elements; sharp roots keep the
    study's tolerance."""
    radius = root_fillet_radius_mm(design, options)
    if radius <= 0:
        return options
    tolerance = min(options.tolerance_mm, max(MIN_TOLERANCE_MM, CHORD_PER_FILLET_RADIUS * radius))
    return dataclasses.replace(options, tolerance_mm=tolerance)


@functools.lru_cache(maxsize=16)
def _cached_root_zones(design, options, E_MPa, nu, solid):
    with _BUILD_LOCK:
        options = zone_outline_options(design, options)
        outline = cte_outline(design, options)
        return tuple(_root_zone(design, options, outline, side, E_MPa, nu, solid) for side in ROOT_SIDES)


def clean_section_arc_mm(design: CTEDesign, options: OutlineOptions, side: str, outline=None) -> float:
    """Arc length (mm, from the centre line's start) of the first section, walking from the ``side``
    ring along beam 0, whose width across the beam in the printed outline is back to H (the root's
    fillets and its oblique junction with the ring lie behind it), plus CUT_MARGIN_PER_THICKNESS H."""
    outline = outline or cte_outline(design, options)
    line = design.centerline
    H = design.thickness_mm
    length = line.length_mm
    clean = H + 2.0 * options.tolerance_mm + WIDTH_ROUND_OFF_MM
    reach = 1.5 * H + 2.0 * root_fillet_radius_mm(design, options)
    step = SEARCH_STEP_PER_THICKNESS * H
    for distance in np.arange(0.0, 0.5 * length, step):
        s = distance if side == "hub" else length - distance
        u = line.parameter_at_arc(s)
        if _section_width_mm(outline.cross_section, line.point(u), line.tangent(u), reach) <= clean:
            margin = CUT_MARGIN_PER_THICKNESS * H
            return float(s + margin if side == "hub" else s - margin)
    raise DesignError(f"analysis.root_model = \"continuum\": beam 0 has no section of width H (= {H:g} mm) within "
                      f"half its length from the {side} ring (the root zone would take the whole beam)")


def _section_width_mm(part: manifold3d.CrossSection, point, tangent, reach_mm: float) -> float:
    """Width (mm) of the material along the normal through ``point``: the piece of a thin probe
    strip across the beam that contains the point."""
    normal = np.array([-tangent[1], tangent[0]])
    half = 0.5 * PROBE_MM * tangent
    ends = (point - reach_mm * normal, point + reach_mm * normal)
    probe = _polygon(np.array([ends[0] - half, ends[0] + half, ends[1] + half, ends[1] - half]))
    for piece in (part ^ probe).decompose():
        low, high = np.asarray(piece.bounds()[:2]), np.asarray(piece.bounds()[2:])
        if np.all(low - 1e-9 <= point) and np.all(point <= high + 1e-9):
            return float(piece.area()) / PROBE_MM
    return 0.0


def _root_zone(design, options, outline, side, E_MPa, nu, solid) -> RootZone:
    return root_zone_at(design, options, outline, side, clean_section_arc_mm(design, options, side, outline),
                        E_MPa, nu, solid)


def root_zone_at(design: CTEDesign, options: OutlineOptions, outline, side: str, arc: float, E_MPa: float,
                 nu: float, solid: bool) -> RootZone:
    """The ``side`` ring's zone of ``design`` (printed ``outline``) cut at arc length ``arc`` (mm
    from the centre line's start; beyond the clean section), as :func:`root_zones` condenses it."""
    line = design.centerline
    H = design.thickness_mm
    u_cut = line.parameter_at_arc(arc)
    point, tangent = line.point(u_cut), line.tangent(u_cut)
    turns = [rotation_matrix(design.beam_angle(i)) for i in range(design.beams)]
    cuts = [(turn @ point, turn @ tangent) for turn in turns]
    part = _zone_outline(design, options, outline, side, arc, cuts)
    fine = FINE_PER_THICKNESS * H
    seeds = np.array([c for c, _ in cuts])
    wall = min(design.inner_ring_radius_mm - design.bore_radius_mm,
               design.outer_ring_radius_mm - design.outer_ring_inner_radius_mm)
    points, triangles = mesh_polygons([np.asarray(c, dtype=float) for c in part.to_polygons()],
                                      MeshSize(fine, max(fine, min(COARSE_PER_FINE * fine, wall)), 2.0 * H), seeds)
    held_radius = design.bore_radius_mm if side == "hub" else design.outer_ring_radius_mm
    arguments = (points, triangles, E_MPa, nu, design.width_mm, held_radius, 2.0 * options.tolerance_mm,
                 cuts, H, 1.0 if side == "hub" else -1.0)
    if solid:
        layers = max(MIN_SOLID_LAYERS, math.ceil(0.5 * design.width_mm / (SOLID_LAYER_PER_THICKNESS * H)))
        model = _SolidZoneModel(*arguments, layers=layers)
    else:
        model = _ZoneModel(*arguments)
    stiffness, modes = model.condense()
    return RootZone(side=side, arc_mm=arc, stiffness=stiffness, stress_points_mm=model.stress_points_mm.T,
                    stress_modes_MPa=modes, dofs=model.dofs)


def _zone_outline(design, options, outline, side, arc, cuts) -> manifold3d.CrossSection:
    """The printed outline on the ``side`` of every beam's cut (``cuts``: point and tangent per
    beam, beam 0 first, at arc length ``arc``): the other ring and the rest of each beam are cut away."""
    line = design.centerline
    H = design.thickness_mm
    middle = 0.5 * (design.inner_ring_radius_mm + design.outer_ring_inner_radius_mm)
    tolerance = options.tolerance_mm
    ring = manifold3d.CrossSection([_circle(middle, tolerance)])
    outside = design.outer_ring_radius_mm + options.protrusion_height_mm + 1.0  # beyond any tab
    keep = ring if side == "hub" else manifold3d.CrossSection([_circle(outside, tolerance)]) - ring
    # the rest of each beam: a stroke a little wider than the beam from the cut on, whose round cap
    # at the cut is trimmed off behind the cut line (so the cut is a straight section)
    width = 0.5 * H + min(0.5, 0.25 * H)
    s = np.linspace(arc, line.length_mm, 200) if side == "hub" else np.linspace(0.0, arc, 200)
    beam = line.point(line.parameter_at_arc(s))
    if side == "outer":
        beam = beam[::-1]
    rest = _stroke(beam, width, circle_segments(width, tolerance))
    c, t = cuts[0]
    direction = t if side == "hub" else -t  # from the cut towards the rest of the beam
    n = np.array([-direction[1], direction[0]])
    span = 2.0 * width
    behind = _polygon(np.array([c + span * n, c - span * n, c - span * n - span * direction,
                                c + span * n - span * direction]))
    rest = rest - behind
    cutters = [rest.rotate(math.degrees(design.beam_angle(i))) for i in range(design.beams)]
    return (outline.cross_section ^ keep) - manifold3d.CrossSection.batch_boolean(cutters, manifold3d.OpType.Add)


class _CutLoads:
    """The zone's N cut sections (points and centre-line tangents ``cuts``; ``outward`` +1 when the
    beam continues along the tangent, -1 against it) loaded by a beam's section tractions, and the
    condensation to beam 0's cut; mixed into the plane-stress and the 3D zone model."""

    def _init_cuts(self, cuts, thickness_mm: float, outward: float, width_mm: float):
        self._cuts = cuts
        self._thickness = thickness_mm
        self._outward = outward
        self._width = width_mm

    #: whether the zone's stress is the mean over the elements that share a node (the 3D zones)
    #: rather than each element's own value at its nodes (plane stress)
    averages_at_nodes = False

    @property
    def stress_points_mm(self) -> np.ndarray:
        """(2, P) in-plane coordinates (mm) of the nodes where :meth:`condense` samples the stress
        (:func:`node_stresses`; one point per mesh node where :attr:`averages_at_nodes`)."""
        nodal = _nodal_basis(self)
        points = nodal.mapping.F(nodal.X).reshape(self.dim, -1)[:2]
        if not self.averages_at_nodes:
            return points
        first, _, _ = self._shared_nodes
        return points[:, first]

    @functools.cached_property
    def _shared_nodes(self):
        """(first sample of each mesh node, mesh node of each element-node sample, samples per
        mesh node) over the samples of :func:`node_stresses` (element by element)."""
        nodes = self.basis.element_dofs[0::self.dim].T.ravel()  # each node's x dof names it
        _, first, inverse, counts = np.unique(nodes, return_index=True, return_inverse=True, return_counts=True)
        return first, inverse, counts

    def _sampled(self, components: np.ndarray) -> np.ndarray:
        """(C, P) stress components at :attr:`stress_points_mm` from their element-node values."""
        if not self.averages_at_nodes:
            return components
        _, inverse, counts = self._shared_nodes
        return np.stack([np.bincount(inverse, weights=c, minlength=len(counts)) for c in components]) / counts

    def _cut_facets(self, c, t) -> np.ndarray:
        return self.mesh.facets_satisfying(
            lambda x: (np.abs((x[0] - c[0]) * t[0] + (x[1] - c[1]) * t[1]) < 1e-6)
            & (np.hypot(x[0] - c[0], x[1] - c[1]) < self._thickness), boundaries_only=True)

    def _cut_basis(self, beam: int) -> FacetBasis:
        """The element basis on the facets of ``beam``'s cut, quadrature of order 4."""
        c, t = self._cuts[beam]
        return FacetBasis(self.mesh, self.basis.elem, facets=self._cut_facets(c, t), intorder=4)

    def _section_load(self, beam: int, case: int, facets: FacetBasis) -> np.ndarray:
        """Nodal forces (N) of the Saint-Venant tractions of a unit force x, force y (N) or moment
        (N*mm) (``case`` 0, 1, 2, in beam 0's axes turned to ``beam``) on that beam's cut
        (``facets``, its :meth:`_cut_basis`): uniform axial stress, parabolic shear, linear bending
        stress, uniform through the width."""
        c, t = self._cuts[beam]
        out = self._outward * np.asarray(t)
        n = np.array([-t[1], t[0]])
        H, B = self._thickness, self._width
        area, inertia = H * B, B * H**3 / 12.0
        force = np.zeros(2) if case == 2 else rotation_matrix(math.atan2(t[1], t[0]) - math.atan2(
            self._cuts[0][1][1], self._cuts[0][1][0])) @ np.eye(2)[case]
        sense = n[0] * out[1] - n[1] * out[0]  # (n x out)_z: the moment of a tension at +y

        def traction(v, w):
            y = (w.x[0] - c[0]) * n[0] + (w.x[1] - c[1]) * n[1]
            normal = force @ out / area + (sense * y / inertia if case == 2 else 0.0)
            shear = 1.5 * (force @ n) / area * (1.0 - (2.0 * y / H) ** 2)
            return (normal * out[0] + shear * n[0]) * v[0] + (normal * out[1] + shear * n[1]) * v[1]

        return asm(LinearForm(traction), facets) * self.scale

    def _linear_stiffness_matrix(self):
        """Hooke's law with the model's Lame parameters (plane-stress ones in plane stress), times
        the model's scale (N/mm), assembled by direction pairs: with G_ij the scalar form
        d_j u d_i v on the element's scalar basis, the block of directions (i, j) is
        lam G_ij + mu G_ji + mu delta_ij (G_11 + ... ), interleaved as the vector basis numbers its
        dofs. The same matrix as scikit-fem's linear elasticity form to round-off (tested), in a
        quarter to a third of its time on the 3D zones (its vector form evaluates a tensor product
        per pair of vector basis functions; benches/bench_root_zones.py)."""
        dim, vector = self.dim, self.basis
        scalar = Basis(self.mesh, vector.elem.elem, mapping=vector.mapping, quadrature=(vector.X, vector.W))
        gradients = {(i, j): asm(BilinearForm(lambda u, v, w, i=i, j=j: u.grad[j] * v.grad[i]), scalar)
                     for i in range(dim) for j in range(dim)}
        laplace = sum(gradients[i, i] for i in range(dim))
        blocks = [[self.lam * gradients[i, j] + self.mu * gradients[j, i] for j in range(dim)] for i in range(dim)]
        for i in range(dim):
            blocks[i][i] = blocks[i][i] + self.mu * laplace
        # vector dof of (scalar dof a, direction i): the vector element's local dof dim k + i is
        # direction i of the scalar element's local dof k
        order = np.empty(vector.N, dtype=np.int64)
        local = scalar.element_dofs
        for i in range(dim):
            order[vector.element_dofs[i::dim].ravel()] = i * scalar.N + local.ravel()
        return scipy.sparse.bmat(blocks, format="csr")[order][:, order] * self.scale

    def _held_factor(self, K):
        """(free dofs, sparse LU of K on them) with the zone held at zero displacement: symmetric
        positive definite there, so factorised without pivoting on the symmetric minimum-degree
        ordering, once for the three load cases."""
        held = np.concatenate((self.hub_dofs, self.extra_fixed))
        interior = np.setdiff1d(np.arange(K.shape[0]), held)
        return interior, splu(K[interior][:, interior].tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                              options={"SymmetricMode": True})

    def condense(self) -> tuple[np.ndarray, np.ndarray]:
        """(3 x 3 stiffness at beam 0's cut, (3, C, P) stress per unit motion of the cut).

        Every cut is loaded alike (cyclic symmetry) by each unit generalised force in turn; the
        cut's generalised motion is the one work-conjugate to it (the load vector of beam 0 times
        the displacements: mean displacement, rotation of the section), so the flexibility is
        symmetric and its inverse the stiffness."""
        K = self._linear_stiffness_matrix()
        cuts = [self._cut_basis(beam) for beam in range(len(self._cuts))]
        loads = [[self._section_load(beam, case, facets) for beam, facets in enumerate(cuts)] for case in range(3)]
        interior, factor = self._held_factor(K)
        solutions, fields = [], []
        nodal = _nodal_basis(self)
        for case in range(3):
            u = np.zeros(K.shape[0])
            u[interior] = factor.solve(sum(loads[case])[interior])
            solutions.append(u)
            fields.append(self._sampled(_stress_components(self, u, nodal)))
        # each beam's cut motion in its own turned axes; their mean keeps the zone's energy when a
        # feature (a keyway, bolts, tabs) is not N-fold symmetric
        beams = len(self._cuts)
        flexibility = np.array([[np.mean([loads[i][b] @ solutions[j] for b in range(beams)])
                                 for j in range(3)] for i in range(3)])
        stiffness = np.linalg.inv(0.5 * (flexibility + flexibility.T))
        modes = np.einsum("jcp,jm->mcp", np.stack(fields), stiffness)
        return 0.5 * (stiffness + stiffness.T), modes


class _ZoneModel(_CutLoads, PlaneStressModel):
    """Linear plane-stress model of a root zone of width ``width_mm``, held on the circle
    ``held_radius_mm``, loaded on its cuts (:class:`_CutLoads`)."""

    def __init__(self, points, triangles, E_MPa, nu, width_mm, held_radius_mm, rim_tolerance_mm, cuts,
                 thickness_mm, outward):
        self._init_cuts(cuts, thickness_mm, outward, width_mm)
        super().__init__(points, triangles, E_MPa, nu, width_mm, hub_radius_mm=held_radius_mm,
                         clamp_radius_mm=held_radius_mm, order=2, rim_tolerance_mm=rim_tolerance_mm, law="svk")


class _SolidZoneModel(_CutLoads, SolidModel):
    """Linear 3D model of a root zone: its plane mesh extruded over half the width in ``layers``
    layers (symmetry plane z = 0; forces are those of the whole width), held on the cylinder
    ``held_radius_mm``, loaded on its cut faces (:class:`_CutLoads`).

    The stress is averaged at the nodes over the elements that share them. The extruded tetrahedra
    are long through the width (a layer is up to 1.5 H, the in-plane size H/4), and one element's
    own value at a node overshoots there: a 3.5 mm printable TPU spring's hub-root peak at -15 deg read
    9.44 MPa with 2 layers, 8.93 with 4 and 8.91 with 8; averaged, 8.83, 8.81 and 8.80."""

    averages_at_nodes = True

    def __init__(self, points, triangles, E_MPa, nu, width_mm, held_radius_mm, rim_tolerance_mm, cuts,
                 thickness_mm, outward, layers: int):
        self._init_cuts(cuts, thickness_mm, outward, width_mm)
        super().__init__(points, triangles, 0.5 * width_mm, layers, E_MPa, nu, held_radius_mm, held_radius_mm,
                         rim_tolerance_mm, law="svk")


def node_stresses(model, u) -> tuple[np.ndarray, np.ndarray]:
    """Linear stress of a displacement ``u`` of a plane-stress or 3D ``model`` at every element's
    own nodes (vertices and edge midpoints): ((dim, P) points mm, (C, P) components MPa, as
    :func:`_stress_components`). At the nodes the surface is sampled: quadrature points lie inside
    the elements, below a fillet's surface peak."""
    nodal = _nodal_basis(model)
    return nodal.mapping.F(nodal.X).reshape(model.dim, -1), _stress_components(model, u, nodal)


def von_mises_MPa(components: np.ndarray) -> np.ndarray:
    """von Mises stress (MPa) of (C, ...) stress components of :func:`node_stresses` (C = 3 plane
    stress, 6 in 3D)."""
    if components.shape[0] == 3:
        sxx, syy, sxy = components
        return np.sqrt(sxx**2 - sxx * syy + syy**2 + 3.0 * sxy**2)
    sxx, syy, szz, sxy, syz, szx = components
    return np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * (sxy**2 + syz**2 + szx**2))


def _nodal_basis(model) -> Basis:
    """The model's element basis evaluated at each element's own nodes (unit weights: for sampling
    only)."""
    element = model.basis.elem
    nodes = np.ascontiguousarray(element.elem.doflocs.T)
    return Basis(model.mesh, element, mapping=model.basis.mapping, quadrature=(nodes, np.ones(nodes.shape[1])))


def _stress_components(model, u, nodal: Basis) -> np.ndarray:
    """(C, P) linear stress of ``u`` at the points of ``nodal``: sigma_xx, sigma_yy, sigma_xy in
    plane stress, sigma_xx, yy, zz, xy, yz, zx in 3D (MPa), with the model's Lame parameters."""
    gradient = nodal.interpolate(u).grad
    strain = 0.5 * (gradient + gradient.transpose(1, 0, 2, 3))
    eye = np.eye(model.dim)[:, :, None, None]
    sigma = model.lam * np.einsum("ii...->...", strain) * eye + 2 * model.mu * strain
    pairs = ((0, 0), (1, 1), (0, 1)) if model.dim == 2 else ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (2, 0))
    return np.stack([sigma[i, j] for i, j in pairs]).reshape(len(pairs), -1)


def _polygon(corners: np.ndarray) -> manifold3d.CrossSection:
    """A cross section of one simple polygon given in either orientation."""
    x, y = corners[:, 0], corners[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return manifold3d.CrossSection([corners if area > 0 else corners[::-1]])
