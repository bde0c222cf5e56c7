"""A smooth reduced model of a study's continuum root zones, for sweeps and optimisations.

A root zone (:mod:`.root_zones`) costs seconds of FE a design (about 3 s in 3D), a hundred times a
rigid-root curve, and a re-meshed zone moves a little with every design (mesh noise in the
finite-difference gradients of an optimiser). Over a box of designs that differ only in the beam's
thickness and centre line (the ring, the width, the print options, the material held), each zone
depends on a few root parameters: the thickness H, the angle at which the centre line leaves the
ring (off radial), how much it turns over the first 2 H, and the fillet radius over H. The reduced
model condenses the zones of a seeded set of sample designs from the box, every cut at the same
multiple of H from its ring (a smooth cut, beyond every sample's clean section), and fits by least
squares a quadratic polynomial in those parameters to

- the zone's 3 x 3 stiffness, made dimensionless in the ring's local frame (radial, tangential at
  the root), so that E scales out and a turned root turns its zone;
- its peak stress: for each of a fixed lattice of directions of the cut's motion (uniform on the
  sphere of unit mean zone energy), the gradient, in the motion, of the von Mises stress at the
  point where that motion gives the largest one (the zone's peak is a convex function of the
  motion, and this gradient its tangent plane there). The peak for any motion is the mean of the
  tangent planes of the lattice directions, weighted by a narrow smooth kernel in the angle to the
  motion: within 2.5 % of the zone's own peak on the printable spring's zones (tests).

A new design then costs a polynomial evaluation, its zones are smooth in its design variables, and
the mesh noise of the sample zones (up to 1 % in stiffness and 15 % in peak stress between
neighbouring designs) is averaged out by the fit. The fit's error is measured by leave-one-out over
the samples (:attr:`ReducedRootZones.errors`).
"""

import dataclasses
import math

import numpy as np

from ..errors import DesignError
from ..geometry.centerline import rotation_matrix
from ..geometry.cte import CTEDesign
from ..geometry.outline import OutlineOptions, cte_outline, root_fillet_radius_mm
from ..mechanics.root_zone import ROOT_SIDES, RootZone, von_mises_MPa
from .root_zones import clean_section_arc_mm, root_zone_at

#: directions of the cut's motion whose critical points carry the reduced zone's stress
CRITICAL_DIRECTIONS = 1024
#: points of largest stress bound searched first for each direction's critical point
CANDIDATE_POINTS = 2000
#: the peak-stress kernel's width is the lattice spacing over the square root of this
KERNEL_SHARPNESS = 4.0
#: the common cut lies this factor beyond the farthest clean section of the samples (over H)
CUT_FACTOR = 1.1
#: samples whose clean section lies beyond this factor times the samples' median are left out
OUTLIER_CLEAN_ARC = 1.5
#: the root's turning is measured over this arc length from the ring, over H
TURNING_ARC_PER_THICKNESS = 2.0
#: von Mises stress squared as a quadratic form of the components, plane stress and 3D (RootZone's order)
_VON_MISES_FORMS = {3: np.array([[1.0, -0.5, 0.0], [-0.5, 1.0, 0.0], [0.0, 0.0, 3.0]]),
                    6: np.block([[1.5 * np.eye(3) - 0.5, np.zeros((3, 3))], [np.zeros((3, 3)), 3.0 * np.eye(3)]])}
#: root parameters whose spread over the samples is below this (relative to their size) are held
HELD_SPREAD = 1e-9


def root_parameters(design: CTEDesign, options: OutlineOptions, side: str) -> np.ndarray:
    """(H mm, root angle off radial rad, turning over the first 2 H rad, fillet radius over H) of
    beam 0's root on ``side``."""
    line = design.centerline
    H = design.thickness_mm
    length = line.length_mm
    reach = TURNING_ARC_PER_THICKNESS * H
    s0, s1 = (0.0, reach) if side == "hub" else (length, length - reach)
    u0, u1 = line.parameter_at_arc(s0), line.parameter_at_arc(s1)
    sense = 1.0 if side == "hub" else -1.0  # into the beam from its ring
    t0, t1 = sense * line.tangent(u0), sense * line.tangent(u1)
    point = line.point(u0)
    radial = sense * point / np.hypot(*point)  # away from the ring, into the annulus
    angle = math.atan2(radial[0] * t0[1] - radial[1] * t0[0], radial @ t0)
    turning = math.atan2(t0[0] * t1[1] - t0[1] * t1[0], t0 @ t1)
    return np.array([H, angle, turning, root_fillet_radius_mm(design, options) / H])


def zone_context(design: CTEDesign, options: OutlineOptions, nu: float, solid: bool) -> tuple:
    """What a reduced model holds fixed: the design without its thickness and centre line, the print
    options, Poisson's ratio and the zone model."""
    held = tuple((f.name, getattr(design, f.name)) for f in dataclasses.fields(design)
                 if f.name not in ("thickness_mm", "control_points"))
    return held, options, float(nu), bool(solid)


def _local_turn(design: CTEDesign, side: str) -> np.ndarray:
    """3 x 3 turn from the part's (x, y, rotation) to the root's local frame (radial, tangential):
    by minus the polar angle of the root's point on its ring."""
    point = design.control_points[0 if side == "hub" else -1]
    turn = np.eye(3)
    turn[:2, :2] = rotation_matrix(-point[1])
    return turn


def _motion_scale(H: float) -> np.ndarray:
    """Dimensionless cut motion (ux/H, uy/H, rotation) -> motion (mm, mm, rad)."""
    return np.array([H, H, 1.0])


def _unit_directions(count: int) -> np.ndarray:
    """(count, 3) unit vectors spread evenly over the half sphere z >= 0 (a Fibonacci lattice; the
    von Mises stress is even in the motion)."""
    k = np.arange(count) + 0.5
    z = k / count
    azimuth = math.pi * (3.0 - math.sqrt(5.0)) * k
    ring = np.sqrt(1.0 - z**2)
    return np.column_stack((ring * np.cos(azimuth), ring * np.sin(azimuth), z))


@dataclasses.dataclass(frozen=True, eq=False)
class ReducedRootZone(RootZone):
    """A reduced zone: its peak stress from the peak's gradients at the critical points of a lattice
    of motion directions, blended smoothly over the directions nearest a motion's.

    Attributes (besides RootZone's; stress_modes_MPa holds each gradient as a uniaxial stress):
        metric: 3 x 3, cut motion (mm, mm, rad) -> the lattice's normalised motion space.
        directions: (M, 3) unit lattice directions in that space.
        gradients: (M, 3) gradient of the peak von Mises stress in the cut motion at each
            direction's critical point (MPa per mm, mm, rad).
    """

    metric: np.ndarray = None
    directions: np.ndarray = None
    gradients: np.ndarray = None

    def peak_stress_MPa(self, motion: np.ndarray) -> np.ndarray:
        """Largest von Mises stress (MPa) for cut motions ``motion`` (..., 3): the tangent planes
        |g_k . m| of the lattice directions, weighted by a Gaussian kernel (about one lattice spacing
        wide) in the angle between direction k and the motion's."""
        motion = np.asarray(motion, dtype=float)
        normalised = motion @ self.metric.T
        size = np.linalg.norm(normalised, axis=-1, keepdims=True)
        cosine = np.abs(normalised @ self.directions.T) / np.where(size > 0, size, 1.0)
        sharpness = KERNEL_SHARPNESS * len(self.directions) / (2.0 * math.pi)  # over (lattice spacing)^2
        weight = np.exp(sharpness * (cosine - cosine.max(axis=-1, keepdims=True)))
        planes = np.abs(motion @ self.gradients.T)
        return np.sum(weight * planes, axis=-1) / np.sum(weight, axis=-1)


@dataclasses.dataclass(frozen=True, eq=False)
class _SideFit:
    """The fitted zone of one ring side: polynomial coefficients over normalised root parameters."""

    side: str
    cut_per_thickness: float   # the cut's arc length from the ring, over H
    centre: np.ndarray         # root parameters' centre and half span (the fitted ones)
    half_span: np.ndarray
    fitted: np.ndarray         # which root parameters vary over the samples
    stiffness: np.ndarray      # (terms, 3, 3) dimensionless local stiffness
    gradients: np.ndarray      # (terms, M, 3) dimensionless local peak-stress gradients at the critical points
    points: np.ndarray         # (terms, M, 2) critical points in the local frame (mm, over H)
    energy_factor: np.ndarray  # L^T of the samples' mean dimensionless stiffness L L^T
    directions: np.ndarray     # (M, 3) the lattice
    dofs: int
    components: int            # stress components of the zone model (3 plane stress, 6 in 3D)

    def features(self, parameters: np.ndarray) -> np.ndarray:
        """(n, terms) monomials of root parameters (n, 4)."""
        x = ((np.atleast_2d(parameters) - self.centre) / self.half_span)[:, self.fitted]
        return _quadratic_features(x)[:, :len(self.stiffness)]


def _quadratic_features(x: np.ndarray) -> np.ndarray:
    """(n, terms) the constant, linear and quadratic monomials of x (n, p)."""
    n, p = x.shape
    columns = [np.ones(n)] + [x[:, i] for i in range(p)]
    columns += [x[:, i] * x[:, j] for i in range(p) for j in range(i, p)]
    return np.column_stack(columns)


class ReducedRootZones:
    """The reduced zones of one context (:func:`zone_context`); see the module docstring. Build with
    :func:`build_reduced_root_zones`."""

    def __init__(self, context: tuple, fits: tuple[_SideFit, _SideFit], errors: dict, samples: int):
        self.context = context
        self._fits = fits
        self.errors = errors
        self.samples = samples

    def covers(self, design: CTEDesign, options: OutlineOptions, nu: float, solid: bool) -> bool:
        """Whether ``design`` is in this model's context (its ring, width, options, nu, zone model)."""
        return zone_context(design, options, nu, solid) == self.context

    def zones(self, design: CTEDesign, options: OutlineOptions, E_MPa: float) -> tuple[RootZone, RootZone]:
        """The hub's and the outer ring's reduced zones of ``design`` (in :meth:`covers`'s context)
        in a material of Young's modulus ``E_MPa``."""
        H, B = design.thickness_mm, design.width_mm
        scale = _motion_scale(H)
        zones = []
        for fit in self._fits:
            phi = fit.features(root_parameters(design, options, fit.side))[0]
            local = np.tensordot(phi, fit.stiffness, axes=1)
            local = 0.5 * (local + local.T) * (E_MPa * B * H**2) / np.outer(scale, scale)
            gradients = np.tensordot(phi, fit.gradients, axes=1) * (E_MPa / scale)  # (M, 3) MPa per mm, mm, rad
            turn = _local_turn(design, fit.side)
            stiffness = turn.T @ local @ turn
            part_gradients = gradients @ turn
            part_modes = np.zeros((3, fit.components, len(gradients)))
            part_modes[:, 0, :] = part_gradients.T  # a uniaxial stress: its von Mises is |g . m|
            points = np.tensordot(phi, fit.points, axes=1) * H @ turn[:2, :2]  # back to the part's axes
            length = design.centerline.length_mm
            arc = fit.cut_per_thickness * H
            zones.append(ReducedRootZone(
                side=fit.side, arc_mm=arc if fit.side == "hub" else length - arc,
                stiffness=0.5 * (stiffness + stiffness.T), stress_points_mm=points, stress_modes_MPa=part_modes,
                dofs=fit.dofs, metric=fit.energy_factor @ np.diag(1.0 / scale) @ turn, directions=fit.directions,
                gradients=part_gradients))
        return zones[0], zones[1]


def build_reduced_root_zones(designs: list[CTEDesign], options: OutlineOptions, E_MPa: float, nu: float,
                             solid: bool, progress=None) -> ReducedRootZones:
    """Condense the zones of the sample ``designs`` (one context, :func:`zone_context`; designs
    whose outline or zone cannot be built are left out) and fit the reduced model to them.
    ``progress(done, total)`` is called after each sample."""
    contexts = {zone_context(d, options, nu, solid) for d in designs}
    if len(contexts) != 1:
        raise ValueError("the sample designs of a reduced zone model must differ only in H and the centre line")
    usable, outlines, clean = [], [], {side: [] for side in ROOT_SIDES}
    for design in designs:
        try:
            outline = cte_outline(design, options)
            arcs = [clean_section_arc_mm(design, options, side, outline) for side in ROOT_SIDES]
        except DesignError:
            continue
        usable.append(design)
        outlines.append(outline)
        clean["hub"].append(arcs[0] / design.thickness_mm)
        clean["outer"].append((design.centerline.length_mm - arcs[1]) / design.thickness_mm)
    # a sample whose root bends so tightly that its clean section lies far beyond the others' would
    # draw every cut into the beam: left out
    typical = {side: np.median(values) for side, values in clean.items()}
    kept = [i for i in range(len(usable)) if all(clean[side][i] <= OUTLIER_CLEAN_ARC * typical[side] for side in ROOT_SIDES)]
    cut = {side: CUT_FACTOR * max(clean[side][i] for i in kept) for side in ROOT_SIDES}
    usable, outlines = [usable[i] for i in kept], [outlines[i] for i in kept]
    samples = {side: [] for side in ROOT_SIDES}
    built = []
    for index, (design, outline) in enumerate(zip(usable, outlines)):
        H = design.thickness_mm
        length = design.centerline.length_mm
        try:
            pair = [root_zone_at(design, options, outline, side,
                                 cut[side] * H if side == "hub" else length - cut[side] * H, E_MPa, nu, solid)
                    for side in ROOT_SIDES]
        except DesignError:
            pair = None
        if pair is not None:
            built.append(design)
            for side, zone in zip(ROOT_SIDES, pair):
                samples[side].append(zone)
        if progress:
            progress(index + 1, len(usable))
    if len(built) < 2:
        raise DesignError("a reduced root zone model needs at least 2 sample designs whose zones can be built")
    directions = _unit_directions(CRITICAL_DIRECTIONS)
    fits, errors = [], {}
    for side in ROOT_SIDES:
        fit, side_errors = _fit_side(side, built, samples[side], options, E_MPa, cut[side], directions)
        fits.append(fit)
        errors.update({f"{side} {name}": value for name, value in side_errors.items()})
    return ReducedRootZones(zone_context(built[0], options, nu, solid), tuple(fits), errors, len(built))


def _critical_points(motions: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """(M,) index of the point of largest von Mises stress for each motion (M, 3), of stress modes
    (3, C, P). Searched among the points of largest bound |sigma(m)| <= s_p |m| first (s_p: the
    square root of the largest eigenvalue of the point's 3 x 3 von Mises form in the motion); a
    motion whose peak there lies below the bound of the points left out is searched among all."""
    form = _VON_MISES_FORMS[modes.shape[1]]
    gram = np.einsum("icp,cd,jdp->pij", modes, form, modes)
    bound = np.sqrt(np.maximum(np.linalg.eigvalsh(gram)[:, -1], 0.0))
    order = np.argsort(bound)[::-1]
    candidates, rest = order[:CANDIDATE_POINTS], order[CANDIDATE_POINTS:]
    stress = von_mises_MPa(np.tensordot(motions, modes[:, :, candidates], axes=(1, 0)))  # (M, candidates)
    where = candidates[np.argmax(stress, axis=1)]
    peak = stress.max(axis=1)
    if len(rest):
        unsure = np.flatnonzero(bound[rest[0]] * np.linalg.norm(motions, axis=1) > peak)
        for chunk in np.array_split(unsure, max(1, len(unsure) // 16)) if len(unsure) else ():
            where[chunk] = np.argmax(von_mises_MPa(np.tensordot(motions[chunk], modes, axes=(1, 0))), axis=1)
    return where


def _fit_side(side, designs, zones, options, E_MPa, cut_per_thickness, directions):
    """The side's fit and its leave-one-out errors: the largest relative error of each stiffness
    diagonal entry, and of the peak stress over the critical directions."""
    parameters = np.array([root_parameters(d, options, side) for d in designs])
    centre = 0.5 * (parameters.max(axis=0) + parameters.min(axis=0))
    half_span = 0.5 * (parameters.max(axis=0) - parameters.min(axis=0))
    fitted = half_span > HELD_SPREAD * np.maximum(np.abs(centre), 1.0)
    half_span = np.where(fitted, half_span, 1.0)
    x = ((parameters - centre) / half_span)[:, fitted]
    features = _quadratic_features(x)
    if features.shape[1] > len(designs) - 1:  # too few samples for a quadratic: linear
        features = features[:, :1 + int(fitted.sum())]
    local_stiffness, local_modes, local_points = [], [], []
    for design, zone in zip(designs, zones):
        H, B = design.thickness_mm, design.width_mm
        turn = _local_turn(design, side)
        scale = _motion_scale(H)
        local = turn @ zone.stiffness @ turn.T
        local_stiffness.append(local * np.outer(scale, scale) / (E_MPa * B * H**2))
        # modes per unit local motion: the part's modes combined through the turn
        modes = np.einsum("icp,ji->jcp", zone.stress_modes_MPa, turn)
        local_modes.append((modes, H, zone.stress_points_mm @ turn[:2, :2].T / H))
    mean = np.mean(local_stiffness, axis=0)
    factor = np.linalg.cholesky(mean)
    motions = directions @ np.linalg.inv(factor)  # unit mean energy: m^T mean m = 1
    gradients, peaks = [], []
    for modes, H, points in local_modes:
        scaled = modes / (E_MPa / _motion_scale(H))[:, None, None]  # per dimensionless motion, over E
        where = _critical_points(motions, scaled)
        critical = scaled[:, :, where]  # (3, C, M)
        at = np.einsum("mi,icm->mc", motions, critical)  # the stress at each direction's critical point
        peak = von_mises_MPa(at[..., None])[:, 0]
        # the peak's gradient in the motion at the critical point: S_i^T V sigma / von Mises
        form = _VON_MISES_FORMS[critical.shape[1]]
        gradients.append(np.einsum("icm,cd,md->mi", critical, form, at) / peak[:, None])
        peaks.append(peak)
        local_points.append(points[where])
    targets = {"stiffness": np.array(local_stiffness), "gradients": np.array(gradients),
               "points": np.array(local_points)}
    coefficients, residual = {}, {}
    pseudo = np.linalg.pinv(features)
    hat = np.einsum("ij,ji->i", features, pseudo)
    for name, values in targets.items():
        flat = values.reshape(len(designs), -1)
        c = pseudo @ flat
        coefficients[name] = c.reshape((features.shape[1],) + values.shape[1:])
        loo = (flat - features @ c) / np.maximum(1.0 - hat, 1e-12)[:, None]
        residual[name] = (flat - loo).reshape(values.shape)  # the leave-one-out predictions
    errors = {}
    for i, name in enumerate(("stiffness x", "stiffness y", "stiffness rotation")):
        exact = targets["stiffness"][:, i, i]
        errors[name] = float(np.max(np.abs(residual["stiffness"][:, i, i] - exact) / np.abs(exact)))
    predicted_peak = np.abs(np.einsum("mi,jmi->jm", motions, residual["gradients"]))
    errors["peak stress"] = float(np.max(np.abs(predicted_peak - np.array(peaks)) / np.array(peaks)))
    fit = _SideFit(side=side, cut_per_thickness=cut_per_thickness, centre=centre, half_span=half_span,
                   fitted=fitted, stiffness=coefficients["stiffness"], gradients=coefficients["gradients"],
                   points=coefficients["points"], dofs=max(z.dofs for z in zones),
                   components=zones[0].stress_modes_MPa.shape[1], energy_factor=factor.T, directions=directions)
    return fit, errors
