"""Planar outline of a CTE, built from the same :class:`CTEDesign` the beam model uses.

The outline is the union of the outer ring, the hub and N beams, less the bore, as a manifold3d
``CrossSection``. A beam is the set of points within H/2 of its centre line (a round-join stroke of
the sampled spline), so a bend tighter than H/2, such as the Table 2 bend near p3, cannot fold the
way a normal offset would. Each centre line is extended straight along its end tangents into the
rings until the stroke's end caps are buried, which fills the root wedge between the clamped end
section and the ring circle (no notch, no sliver).

Every curve is polygonised with vertices on the exact curve, so the outline lies inside the exact
shape and deviates from it by at most ``tolerance_mm``.
"""

import math
from dataclasses import dataclass, field
from functools import cached_property

import manifold3d
import numpy as np

from ..errors import DesignError
from .cte import SIZE_RANGE_MM, CTEDesign

#: share of the chordal tolerance given to the centre-line polyline; the rest goes to the round
#: joins of the stroke (the two errors add on the beam faces)
CENTERLINE_TOLERANCE_SHARE = 0.5
#: half-width (mm) of the thin strip around the centre-line polyline that is inflated to H/2;
#: far below any radius of curvature, far above the clipper's 1e-8 mm grid
STRIP_HALF_WIDTH_MM = 1e-3
#: fewest segments of a polygonised circle
MIN_CIRCLE_SEGMENTS = 12
#: most protrusions or bolts on one ring
MAX_FEATURE_COUNT = 360
#: root fillet material is kept within H/2 + this many fillet radii of a beam's end point: covers
#: the tangent length r / tan(a/2) of wedges down to a = 28 deg, keeps away from mid-span bends
ROOT_FILLET_REACH = 4.0
#: width (mm) below which material added by the fillet closing is round-off, not fillet
SLIVER_MM = 1e-4
#: default root fillet radius as a fraction of the beam thickness H (about where the fillet's
#: stress-concentration factor levels off near 1.2), kept between the nozzle diameter and
#: DEFAULT_ROOT_FILLET_MAX_MM
DEFAULT_ROOT_FILLET_PER_THICKNESS = 0.5
DEFAULT_ROOT_FILLET_MAX_MM = 2.0
#: a root fillet is at most this fraction of the thinner ring wall (it must stay inside the ring)
ROOT_FILLET_PER_RING_WALL = 0.5
#: outline vertices closer than this (mm) to their neighbours' line are dropped at the end: the
#: clipper leaves vertex pairs 1e-8 mm apart where fillets meet the body, which a float32 STL merges
#: into non-manifold edges (far below the chordal tolerance, far above float32 resolution at 50 mm)
SIMPLIFY_MM = 1e-5
#: errors name option fields as keys of the study's [export] table
FIELD_PREFIX = "export."
#: chordal tolerance bounds (mm): finer meshes get huge, coarser ones visibly faceted
MIN_TOLERANCE_MM = 1e-3
MAX_TOLERANCE_MM = 0.5


@dataclass(frozen=True)
class BoltCircle:
    """``count`` round holes of ``diameter_mm`` on a circle of ``radius_mm`` (None: mid-ring), the
    first at ``angle_rad`` from +x."""

    count: int = 0
    diameter_mm: float = 0.0
    radius_mm: float | None = None
    angle_rad: float = 0.0


@dataclass(frozen=True)
class OutlineOptions:
    """What the printed part has beyond the simulated rings and beams. Lengths mm, angles rad.

    Attributes:
        tolerance_mm: largest deviation of the polygonised outline from the exact one.
        root_fillet_mm: radius of fillets in the wedges where beams meet the rings (0: sharp roots;
            None: the default, see :func:`root_fillet_radius_mm`). The beam model takes them in: its
            elastic roots are thickened by them and its root stress concentrated by them.
        keyway_width_mm, keyway_depth_mm, keyway_angle_rad: a rectangular keyway cut into the bore
            (width 0: none); depth is measured from the bore radius.
        inner_bolts, outer_bolts: bolt holes through the hub and the outer ring.
        protrusions, protrusion_width_mm, protrusion_height_mm, protrusion_angle_rad: rectangular
            tabs on the outside of the outer ring (seed 000 Fig. 5); height beyond the outer radius.
    """

    tolerance_mm: float = 0.05
    root_fillet_mm: float | None = None
    keyway_width_mm: float = 0.0
    keyway_depth_mm: float = 0.0
    keyway_angle_rad: float = 0.0
    inner_bolts: BoltCircle = field(default_factory=BoltCircle)
    outer_bolts: BoltCircle = field(default_factory=BoltCircle)
    protrusions: int = 0
    protrusion_width_mm: float = 0.0
    protrusion_height_mm: float = 0.0
    protrusion_angle_rad: float = 0.0

    def __post_init__(self):
        p = FIELD_PREFIX
        if not (math.isfinite(self.tolerance_mm) and MIN_TOLERANCE_MM <= self.tolerance_mm <= MAX_TOLERANCE_MM):
            raise DesignError(f"{p}tolerance_mm must lie in [{MIN_TOLERANCE_MM}, {MAX_TOLERANCE_MM}] mm, "
                              f"got {self.tolerance_mm} mm")
        for name in ("root_fillet_mm", "keyway_width_mm", "keyway_depth_mm", "protrusion_width_mm",
                     "protrusion_height_mm"):
            value = getattr(self, name)
            if value is None and name == "root_fillet_mm":
                continue
            if not (math.isfinite(value) and 0 <= value <= SIZE_RANGE_MM[1]):
                raise DesignError(f"{p}{name} must lie in 0 .. {SIZE_RANGE_MM[1]:g} mm, got {value:.4g} mm")
        if (self.keyway_width_mm > 0) != (self.keyway_depth_mm > 0):
            raise DesignError(f"{p}keyway_width_mm and {p}keyway_depth_mm must both be positive for a "
                              f"keyway (got {self.keyway_width_mm} mm and {self.keyway_depth_mm} mm)")
        _check_count(self.protrusions, f"{p}protrusions")
        if self.protrusions and not (self.protrusion_width_mm > 0 and self.protrusion_height_mm > 0):
            raise DesignError(f"{p}protrusions = {self.protrusions} needs positive {p}protrusion_width_mm "
                              f"and {p}protrusion_height_mm")
        for ring, bolts in (("inner", self.inner_bolts), ("outer", self.outer_bolts)):
            _check_count(bolts.count, f"{p}{ring}_bolts")
            if bolts.count and not (math.isfinite(bolts.diameter_mm) and 0 < bolts.diameter_mm <= SIZE_RANGE_MM[1]):
                raise DesignError(f"{p}{ring}_bolts = {bolts.count} needs a positive "
                                  f"{p}{ring}_bolt_diameter_mm up to {SIZE_RANGE_MM[1]:g} mm, got {bolts.diameter_mm:.4g} mm")


@dataclass(frozen=True)
class BeamPath:
    """Centre-line polyline of one beam in the outline, extended into both rings (mm)."""

    points: np.ndarray  # (n, 2), first and last points are the buried extension ends
    root_points: np.ndarray  # (2, 2): the spline's first and last points (on the rings)


@dataclass(frozen=True, eq=False)
class CTEOutline:
    """The 2D part: a manifold3d CrossSection and how it was made."""

    design: CTEDesign
    options: OutlineOptions
    cross_section: manifold3d.CrossSection
    beam_paths: tuple[BeamPath, ...]
    fillet_area_mm2: float

    @property
    def area_mm2(self) -> float:
        return float(self.cross_section.area())

    @cached_property
    def contours(self) -> list[np.ndarray]:
        """Closed contours (each (n, 2) mm, not repeating the first point); solid on the left."""
        return [np.asarray(c, dtype=float) for c in self.cross_section.to_polygons()]

    @property
    def circles(self) -> list[tuple[float, float, float]]:
        """The exact circles the outline's arcs lie on, (x_mm, y_mm, radius_mm): rings, bore and bolt
        holes (the outline's vertices on them lie on the exact circle)."""
        design, options = self.design, self.options
        found = [(0.0, 0.0, r) for r in (design.outer_ring_radius_mm, design.outer_ring_inner_radius_mm,
                                         design.inner_ring_radius_mm, design.bore_radius_mm)]
        for bolts, radius in ((options.inner_bolts, _inner_bolt_radius(design, options)),
                              (options.outer_bolts, _outer_bolt_radius(design, options))):
            found.extend((float(x), float(y), bolts.diameter_mm / 2) for x, y in _bolt_centers(bolts, radius))
        return found

    @property
    def expected_holes(self) -> int:
        """Holes a valid outline has: the bore, the N windows between beams and the bolt holes."""
        return 1 + self.design.beams + self.options.inner_bolts.count + self.options.outer_bolts.count


def circle_segments(radius_mm: float, tolerance_mm: float) -> int:
    """Segments of a polygon inscribed in a circle whose chords deviate by at most the tolerance."""
    ratio = min(tolerance_mm / radius_mm, 1.0)
    half_angle = 2.0 * math.asin(math.sqrt(ratio / 2.0))  # acos(1 - ratio), exact for tiny ratios
    return max(MIN_CIRCLE_SEGMENTS, math.ceil(math.pi / half_angle))


def root_fillet_radius_mm(design: CTEDesign, options: OutlineOptions) -> float:
    """Radius (mm) of the root fillets the part is printed with: the option's value, or by default
    DEFAULT_ROOT_FILLET_PER_THICKNESS * H kept between the nozzle diameter and
    DEFAULT_ROOT_FILLET_MAX_MM; at most ROOT_FILLET_PER_RING_WALL of the thinner ring wall (the
    default is cut to it, a given radius beyond it is a :class:`DesignError`)."""
    wall = min(design.inner_ring_radius_mm - design.bore_radius_mm,
               design.outer_ring_radius_mm - design.outer_ring_inner_radius_mm)
    largest = ROOT_FILLET_PER_RING_WALL * wall
    radius = options.root_fillet_mm
    if radius is None:
        radius = min(max(DEFAULT_ROOT_FILLET_PER_THICKNESS * design.thickness_mm, design.print_limits.nozzle_mm),
                     DEFAULT_ROOT_FILLET_MAX_MM)
        return min(radius, largest)
    if radius > largest:
        raise DesignError(f"export.root_fillet_mm = {radius:g} mm is larger than the ring walls allow: at most "
                          f"{largest:.4g} mm ({ROOT_FILLET_PER_RING_WALL:g} of the thinner wall, {wall:.4g} mm)")
    return radius


def cte_outline(design: CTEDesign, options: OutlineOptions | None = None) -> CTEOutline:
    """Build the outline of ``design``; raises :class:`DesignError` if the options do not fit it."""
    options = OutlineOptions() if options is None else options
    tol = options.tolerance_mm
    half = design.thickness_mm / 2.0
    beam_0 = _beam_0_path(design, tol * CENTERLINE_TOLERANCE_SHARE)  # every beam is beam 0 turned
    paths = tuple(_turned(*beam_0, design.beam_angle(i)) for i in range(design.beams))
    _check_options_fit(design, options, paths)
    join_segments = circle_segments(half, tol * (1.0 - CENTERLINE_TOLERANCE_SHARE))
    beams = [_stroke(path.points, half, join_segments) for path in paths]
    rings = manifold3d.CrossSection([
        _circle(design.outer_ring_radius_mm, tol), _circle(design.outer_ring_inner_radius_mm, tol)[::-1]])
    hub = manifold3d.CrossSection([_circle(design.inner_ring_radius_mm, tol)])
    body = manifold3d.CrossSection.batch_boolean([rings, hub, *beams], manifold3d.OpType.Add)
    fillet_area = 0.0
    fillet = root_fillet_radius_mm(design, options)
    if fillet > 0:
        fillets = _root_fillets(body, paths, half, fillet, tol)
        fillet_area = float(fillets.area())
        # a closing by SLIVER_MM seals the zero-width slits where fillets meet the body
        body = (body + fillets).offset(SLIVER_MM, manifold3d.JoinType.Miter).offset(
            -SLIVER_MM, manifold3d.JoinType.Miter)
    body = body ^ manifold3d.CrossSection([_circle(design.outer_ring_radius_mm, tol)])
    if options.protrusions:
        body = body + _protrusions(design, options)
    cuts = [manifold3d.CrossSection([_circle(design.bore_radius_mm, tol)])]
    if options.keyway_width_mm > 0:
        length = design.bore_radius_mm + options.keyway_depth_mm
        cuts.append(_rectangle(0.0, length, options.keyway_width_mm, options.keyway_angle_rad))
    for bolts, radius in ((options.inner_bolts, _inner_bolt_radius(design, options)),
                          (options.outer_bolts, _outer_bolt_radius(design, options))):
        for center in _bolt_centers(bolts, radius):
            cuts.append(manifold3d.CrossSection([_circle(bolts.diameter_mm / 2, tol) + center]))
    solid = manifold3d.CrossSection.batch_boolean([body, *cuts], manifold3d.OpType.Subtract).simplify(SIMPLIFY_MM)
    return CTEOutline(design, options, solid, paths, fillet_area)


def _check_count(value, name: str):
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_FEATURE_COUNT:
        raise DesignError(f"{name} must be a whole number from 0 to {MAX_FEATURE_COUNT}, got {value!r}")


def _circle(radius_mm: float, tolerance_mm: float) -> np.ndarray:
    count = circle_segments(radius_mm, tolerance_mm)
    angle = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    return np.column_stack((radius_mm * np.cos(angle), radius_mm * np.sin(angle)))


def _rectangle(x0_mm: float, x1_mm: float, width_mm: float, angle_rad: float) -> manifold3d.CrossSection:
    """Rectangle x0..x1 along the direction ``angle_rad``, ``width_mm`` across it."""
    w = width_mm / 2.0
    corners = np.array([[x0_mm, -w], [x1_mm, -w], [x1_mm, w], [x0_mm, w]])
    return manifold3d.CrossSection([corners]).rotate(math.degrees(angle_rad))


def _beam_path(design: CTEDesign, index: int, tolerance_mm: float) -> BeamPath:
    """Centre line of beam ``index`` as a polyline, extended along its end tangents into the rings
    so that the round caps of the stroke lie wholly inside the ring material (or the bore, which is
    cut away, or beyond the outer radius, which is clipped)."""
    return _turned(*_beam_0_path(design, tolerance_mm, index), design.beam_angle(index))


def _turned(extended: np.ndarray, roots: np.ndarray, angle_rad: float) -> BeamPath:
    turn = _rotation(angle_rad)
    return BeamPath(points=extended @ turn.T, root_points=roots @ turn.T)


def _beam_0_path(design: CTEDesign, tolerance_mm: float, index: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The extended polyline of :func:`_beam_path` and its two root points before the turn to beam
    ``index`` (which names the beam in the error)."""
    line = design.centerline
    points = line.point(line.chordal_parameters(tolerance_mm))
    half = design.thickness_mm / 2.0
    start, end = points[0], points[-1]
    t_start, t_end = line.tangent(0.0), line.tangent(line.parameter_length)
    r1, r2 = design.inner_ring_radius_mm, design.outer_ring_inner_radius_mm
    # cap centre c = start - e t with |c| = r1 - H/2: e^2 - 2 e (p.t) + r1^2 - (r1 - H/2)^2 = 0
    along = float(start @ t_start)
    reach = r1**2 - max(r1 - half, 0.0) ** 2
    if along <= 0 or along**2 < reach or half >= r1:
        angle = math.degrees(math.acos(np.clip(along / r1, -1.0, 1.0)))
        limit = math.degrees(math.acos(math.sqrt(max(reach, 0.0)) / r1)) if half < r1 else 0.0
        raise DesignError(
            f"cte.control_points: beam {index} leaves the inner ring {angle:.1f} deg off radial; with "
            f"H = {design.thickness_mm} mm its root cannot be buried in the hub (at most {limit:.1f} deg)")
    e_start = along - math.sqrt(along**2 - reach)
    along = float(end @ t_end)
    e_end = -along + math.sqrt(along**2 + (r2 + half) ** 2 - r2**2)
    return np.vstack((start - e_start * t_start, points, end + e_end * t_end)), np.array([start, end])


def _rotation(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def _stroke(points: np.ndarray, half_width_mm: float, join_segments: int) -> manifold3d.CrossSection:
    """The points within ``half_width_mm`` of an open polyline: a thin strip around it inflated with
    round joins (the clipper unions the self-overlaps of the raw offset)."""
    direction = np.diff(points, axis=0)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    vertex_direction = np.zeros_like(points)
    vertex_direction[:-1] += direction
    vertex_direction[1:] += direction
    vertex_direction /= np.linalg.norm(vertex_direction, axis=1, keepdims=True)
    normal = np.column_stack((-vertex_direction[:, 1], vertex_direction[:, 0]))
    strip = np.vstack((points - STRIP_HALF_WIDTH_MM * normal, (points + STRIP_HALF_WIDTH_MM * normal)[::-1]))
    return manifold3d.CrossSection([strip]).offset(
        half_width_mm - STRIP_HALF_WIDTH_MM, manifold3d.JoinType.Round, 2.0, join_segments)


def _root_fillets(body, paths, half_width_mm: float, radius_mm: float, tolerance_mm: float):
    """Material a morphological closing of radius ``radius_mm`` adds near the beam roots."""
    segments = circle_segments(radius_mm, tolerance_mm)
    closed = body.offset(radius_mm, manifold3d.JoinType.Round, 2.0, segments).offset(
        -radius_mm, manifold3d.JoinType.Round, 2.0, segments)
    reach = half_width_mm + ROOT_FILLET_REACH * radius_mm
    zones = [manifold3d.CrossSection([_circle(reach, tolerance_mm) + root])
             for path in paths for root in path.root_points]
    added = (closed - body) ^ manifold3d.CrossSection.batch_boolean(zones, manifold3d.OpType.Add)
    # the closing reproduces the straight boundary only to round-off: an opening by SLIVER_MM drops
    # the slivers that leaves, so only the wedge fillets remain (opened after the cut to the root
    # zones: with the radius equal to H/2 the uncut slivers are degenerate and the opening loses all),
    # piece by piece: opened whole, a degenerate sliver among the pieces made the clipper drop every
    # fillet for about 4 % of the thicknesses of a design (a jump of the part, its root zones and torque)
    miter = manifold3d.JoinType.Miter
    opened = [piece.offset(-SLIVER_MM, miter).offset(SLIVER_MM, miter) for piece in added.decompose()]
    return manifold3d.CrossSection.batch_boolean(opened, manifold3d.OpType.Add) if opened else added


def _protrusions(design: CTEDesign, options: OutlineOptions) -> manifold3d.CrossSection:
    base = 0.5 * (design.outer_ring_inner_radius_mm + design.outer_ring_radius_mm)
    top = design.outer_ring_radius_mm + options.protrusion_height_mm
    tabs = [_rectangle(base, top, options.protrusion_width_mm,
                       options.protrusion_angle_rad + 2.0 * math.pi * k / options.protrusions)
            for k in range(options.protrusions)]
    return manifold3d.CrossSection.batch_boolean(tabs, manifold3d.OpType.Add)


def _inner_bolt_radius(design: CTEDesign, options: OutlineOptions) -> float:
    given = options.inner_bolts.radius_mm
    return 0.5 * (design.bore_radius_mm + design.inner_ring_radius_mm) if given is None else given


def _outer_bolt_radius(design: CTEDesign, options: OutlineOptions) -> float:
    given = options.outer_bolts.radius_mm
    return 0.5 * (design.outer_ring_inner_radius_mm + design.outer_ring_radius_mm) if given is None else given


def _bolt_centers(bolts: BoltCircle, radius_mm: float) -> np.ndarray:
    angle = bolts.angle_rad + 2.0 * math.pi * np.arange(bolts.count) / max(bolts.count, 1)
    return np.column_stack((radius_mm * np.cos(angle), radius_mm * np.sin(angle)))


def _check_options_fit(design: CTEDesign, options: OutlineOptions, paths: tuple[BeamPath, ...]):
    """Cuts and holes must stay inside their ring and off the beam roots, or the solid is not the
    simulated spring (these are errors, not printability warnings)."""
    p = FIELD_PREFIX
    if options.keyway_width_mm > 0:
        wall = design.inner_ring_radius_mm - design.bore_radius_mm
        if options.keyway_depth_mm >= wall:
            raise DesignError(f"{p}keyway_depth_mm = {options.keyway_depth_mm} mm cuts through the hub "
                              f"(ring wall {wall:g} mm)")
        if options.keyway_width_mm >= 2 * design.bore_radius_mm:
            raise DesignError(f"{p}keyway_width_mm = {options.keyway_width_mm} mm is wider than the bore "
                              f"({2 * design.bore_radius_mm:g} mm)")
    rings = {"inner": (design.bore_radius_mm, design.inner_ring_radius_mm, _inner_bolt_radius(design, options)),
             "outer": (design.outer_ring_inner_radius_mm, design.outer_ring_radius_mm,
                       _outer_bolt_radius(design, options))}
    for ring, bolts in (("inner", options.inner_bolts), ("outer", options.outer_bolts)):
        if not bolts.count:
            continue
        low, high, radius = rings[ring]
        hole = bolts.diameter_mm / 2.0
        if not low < radius - hole or not radius + hole < high:
            raise DesignError(
                f"{p}{ring}_bolts: holes of {bolts.diameter_mm} mm on radius {radius:g} mm leave the "
                f"{ring} ring ({low:g} to {high:g} mm)")
        centers = _bolt_centers(bolts, radius)
        if bolts.count > 1 and np.linalg.norm(centers[1] - centers[0]) <= bolts.diameter_mm:
            raise DesignError(f"{p}{ring}_bolts: {bolts.count} holes of {bolts.diameter_mm} mm on radius "
                              f"{radius:g} mm overlap each other")
        for k, center in enumerate(centers):
            for i, path in enumerate(paths):
                clearance = _polyline_distance(center, path.points) - design.thickness_mm / 2.0 - hole
                if clearance < 0:
                    raise DesignError(
                        f"{p}{ring}_bolts: hole {k} at {_degrees(center):.1f} deg "
                        f"cuts into the root of beam {i}; turn the pattern with {p}{ring}_bolt_angle_deg")


def _degrees(point: np.ndarray) -> float:
    """Polar angle of ``point`` in degrees, 0..360."""
    return math.degrees(math.atan2(point[1], point[0])) % 360.0


def _polyline_distance(point: np.ndarray, polyline: np.ndarray) -> float:
    """Distance (mm) from ``point`` to an open polyline."""
    start, delta = polyline[:-1], np.diff(polyline, axis=0)
    t = np.clip(np.einsum("ij,ij->i", point - start, delta) / np.einsum("ij,ij->i", delta, delta), 0.0, 1.0)
    return float(np.min(np.linalg.norm(start + t[:, None] * delta - point, axis=1)))
