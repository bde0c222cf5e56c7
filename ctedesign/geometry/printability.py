"""Printability of a CTE, judged on the outline that export builds: thinnest walls and narrowest
gaps measured on its polygons against the [print] limits, and the export features' own sizes.
:func:`check_printability` is the one rule every command applies (export, optimize, sweep,
validate).

Two boundary points ``p`` and ``q`` face each other across a wall (through the solid) or a gap
(through the void) when each lies in front of the other's boundary and they are farther apart along
the outline than ``FEATURE_ARC_FACTOR`` times their distance in the plane. The second condition
tells a wall or gap from a corner: in a corner of angle a the ratio is 1 / sin(a/2), so only corners
sharper than 60 deg (spikes, slivers, notches) count as thin. A wall's midpoint lies in the solid, a
gap's in the void: a pair whose normals say one and midpoint the other (probes on a root fillet,
whose normals turn) is neither.

A wall or gap passes its limit only by more than what the probes can overstate it: the distance
between probes PROBE_SPACING_MM apart exceeds the true one by up to spacing^2 / (8 size) (see
:func:`measurement_allowance_mm`), so a size within that of its limit fails.
"""

import collections
import functools
import math
import threading
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .centerline import rotation_matrix
from .cte import CTEDesign
from .outline import CTEOutline, OutlineOptions, cte_outline

#: boundary points closer along the outline than this factor times their distance belong to one
#: corner, not to two faces of a wall or a gap (2.0: corners sharper than 60 deg count)
FEATURE_ARC_FACTOR = 2.0
#: spacing (mm) of the probe points laid along every contour; the distance found exceeds the true
#: one by about spacing^2 / (8 * size), under 0.01 mm for sizes above 0.1 mm
PROBE_SPACING_MM = 0.1
#: walls and gaps are searched up to this factor times the largest wall the design is known to have
SEARCH_MARGIN = 1.1
#: a verdict-only search reaches this many times the larger [print] limit: a feature beyond it has a
#: margin (size / limit - 1) above the cap of 1 that Printability.margin applies
VERDICT_SEARCH_PER_LIMIT = 2.2
#: ... but rings wider than this (mm) do not widen the search (a wall or gap beyond it is not thin)
MAX_RING_SEARCH_MM = 10.0
#: most probe points: a larger outline is probed more coarsely (bounded time and memory)
MAX_PROBES = 50_000
#: most neighbour pairs held in memory at once
PAIRS_PER_CHUNK = 500_000
#: the search lists its pairs by a sparse distance matrix unless a sample of this many probes has,
#: on average, more than CROWDED_SHARE times the neighbours it keeps in reach (then by its k-nearest
#: query, cheaper there: a wide search, thin walls; the pairs are the same either way)
CROWDING_SAMPLE = 64
CROWDED_SHARE = 0.8


@dataclass(frozen=True)
class Feature:
    """A thinnest wall or narrowest gap: its size (mm), the midpoint (mm) and a readable place."""

    kind: str  # "wall" or "gap"
    size_mm: float
    point_mm: tuple[float, float]
    where: str


@dataclass(frozen=True)
class FeatureSizes:
    """Smallest wall and gap found (None: none up to ``searched_mm``)."""

    wall: Feature | None
    gap: Feature | None
    searched_mm: float


@dataclass(frozen=True)
class Printability:
    """What was measured on an outline and the limits it breaks (empty: printable)."""

    features: FeatureSizes
    problems: tuple[str, ...]

    @property
    def printable(self) -> bool:
        return not self.problems

    def margin(self, design: CTEDesign) -> float:
        """Smallest relative margin of the measured wall and gap, less their measurement allowance,
        to their limits (>= 0: printable walls and gaps, the rule of :func:`below_limit`), a
        continuous measure for an optimizer."""
        limits = design.print_limits
        margins = [1.0]
        for feature, limit in ((self.features.wall, limits.min_wall_mm), (self.features.gap, limits.min_gap_mm)):
            if feature is not None:
                margins.append((feature.size_mm - measurement_allowance_mm(feature.size_mm)) / limit - 1.0)
        return min(margins)


def check_printability(design: CTEDesign, options: OutlineOptions, outline: CTEOutline | None = None,
                       sizes: bool = True, margin: bool = True) -> Printability:
    """Printability of ``design`` printed with ``options`` (the outline is built unless given; the
    last CACHED_CHECKS results of this process without a given outline are kept, by design,
    options and search: a sweep over materials or loads meets each geometry many times).

    ``sizes=False`` searches walls and gaps only up to VERDICT_SEARCH_PER_LIMIT times the larger
    limit: the problems and :meth:`Printability.margin` are the same (a feature that far above its
    limit caps the margin anyway), the thinnest wall and narrowest gap beyond are not reported. The
    optimizer uses it (about 3 times less work a design). ``margin=False`` (with ``sizes=False``)
    reports walls and gaps only below the larger limit, found by the same rule: the problems, and
    the features that break a limit, are those of ``sizes=False``; the margin is not (the sweep:
    about a third less work again)."""
    if outline is None:
        key = (repr(design), repr(options), sizes, margin)  # (repr: 0.0 and -0.0 differ, as in the outline)
        with _cache_lock:
            found = _cache.get(key)
            if found is not None:
                _cache.move_to_end(key)
                return found
        found = check_printability(design, options, cte_outline(design, options), sizes, margin)
        with _cache_lock:
            _cache[key] = found
            while len(_cache) > CACHED_CHECKS:
                _cache.popitem(last=False)
        return found
    symmetric = not (options.keyway_width_mm or options.inner_bolts.count or options.outer_bolts.count
                     or options.protrusions)
    limits = design.print_limits
    larger = max(limits.min_wall_mm, limits.min_gap_mm)
    search = None if sizes else VERDICT_SEARCH_PER_LIMIT * larger
    features = measure_features(outline.contours, design, symmetric, search, None if sizes or margin else larger)
    return Printability(features, tuple(_problems(design, options, features)))


#: printability results kept per process (the least recently used dropped first), see :func:`check_printability`
CACHED_CHECKS = 64
_cache: "collections.OrderedDict[tuple, Printability]" = collections.OrderedDict()
_cache_lock = threading.Lock()


def clear_cache() -> None:
    """Forget the kept printability results and centre-line samples (benchmarks: to time a new
    design)."""
    with _cache_lock:
        _cache.clear()
    _beam_samples.cache_clear()


def measurement_allowance_mm(size_mm: float, spacing_mm: float = PROBE_SPACING_MM) -> float:
    """How much (mm) the probes may overstate a wall or gap of ``size_mm``: two probes
    ``spacing_mm`` apart along parallel faces are at most spacing / 2 off the nearest pair, so
    their distance exceeds the true one by at most spacing^2 / (8 size) (mm)."""
    return spacing_mm**2 / (8.0 * max(size_mm, spacing_mm))


def below_limit(size_mm: float, limit_mm: float) -> bool:
    """Whether a measured wall or gap of ``size_mm`` fails ``limit_mm``: it fails unless it passes
    by more than :func:`measurement_allowance_mm` (a conservative verdict)."""
    return size_mm - measurement_allowance_mm(size_mm) < limit_mm


def _problems(design: CTEDesign, options: OutlineOptions, features: FeatureSizes) -> list[str]:
    limits = design.print_limits
    problems = []
    for feature, limit, name in ((features.wall, limits.min_wall_mm, "min_wall_mm"),
                                 (features.gap, limits.min_gap_mm, "min_gap_mm")):
        if feature is None or not below_limit(feature.size_mm, limit):
            continue
        size = f"{feature.size_mm:.2f}" if round(feature.size_mm, 2) != limit else f"{feature.size_mm:.5f}"
        place = f"at {feature.where}" if feature.kind == "wall" else feature.where
        allowance = (f" by less than the measurement's {measurement_allowance_mm(feature.size_mm) * 1000:.1f} um"
                     if feature.size_mm >= limit else "")
        problems.append(f"{feature.kind} of {size} mm {place} is below print.{name} = {limit} mm{allowance}")
    for ring in ("inner", "outer"):
        bolts = getattr(options, f"{ring}_bolts")
        if bolts.count and bolts.diameter_mm < limits.min_gap_mm:
            problems.append(f"export.{ring}_bolt_diameter_mm = {bolts.diameter_mm} mm is below "
                            f"print.min_gap_mm = {limits.min_gap_mm} mm")
    if 0 < options.keyway_width_mm < limits.min_gap_mm:
        problems.append(f"export.keyway_width_mm = {options.keyway_width_mm} mm is below "
                        f"print.min_gap_mm = {limits.min_gap_mm} mm")
    return problems


def measure_features(contours: list[np.ndarray], design: CTEDesign, symmetric: bool = False,
                     search_mm: float | None = None, report_mm: float | None = None) -> FeatureSizes:
    """Thinnest wall and narrowest gap of the outline ``contours`` (solid on the left of each).

    ``symmetric``: the outline repeats with the beams (no keyway, bolt holes or tabs), so only the
    probes of one beam's sector need a search (every feature has a copy there). ``search_mm``: how
    far to search (default: a little beyond the largest wall the design has). ``report_mm`` (at most
    ``search_mm``): walls and gaps from this size up are left out; those below are the same as
    without it (the search's neighbours and order are those of ``search_mm``)."""
    total_length = sum(float(np.linalg.norm(np.diff(np.vstack((c, c[:1])), axis=0), axis=1).sum()) for c in contours)
    spacing = max(PROBE_SPACING_MM, total_length / MAX_PROBES)
    points, normals, arc, contour_id, lengths = _probes(contours, spacing)
    rings = max(design.inner_ring_radius_mm - design.bore_radius_mm,
                design.outer_ring_radius_mm - design.outer_ring_inner_radius_mm)
    search = SEARCH_MARGIN * max(design.thickness_mm, min(rings, MAX_RING_SEARCH_MM)) if search_mm is None else search_mm
    report = search if report_mm is None else min(report_mm, search)
    neighbours = min(len(points), int(math.ceil(2.5 * search / spacing)) + 8)
    queried, reached = np.arange(len(points)), np.arange(len(points))
    if symmetric and design.beams > 1:
        queried, reached = _sector_probes(points, design.beams, report)

    @functools.cache
    def ordered_tree():  # the tree whose k-nearest query orders equal distances as the search's rule
        return cKDTree(points)

    def order(row: int) -> np.ndarray:
        return ordered_tree().query(points[row], k=neighbours, distance_upper_bound=search)[1]

    def nearest(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # the search's own k-nearest query
        return ordered_tree().query(points[rows], k=neighbours, distance_upper_bound=search)

    tree = cKDTree(points[reached], balanced_tree=False)  # every probe a queried one can pair with
    sample = queried[::max(1, len(queried) // CROWDING_SAMPLE)]
    crowded = tree.query_ball_point(points[sample], report, return_length=True).mean() > CROWDED_SHARE * neighbours
    best = {"wall": (math.inf, 0, 0), "gap": (math.inf, 0, 0)}
    chunk = max(1, PAIRS_PER_CHUNK // neighbours)
    for start in range(0, len(queried), chunk):
        rows = queried[start:start + chunk]
        if crowded:  # most probes have more neighbours in reach than the search keeps: the query itself
            distance, index = nearest(rows)
            # (a neighbour not found has index len(points) and distance inf: the padded arrays give it
            # contour -1, the mask below drops it)
            along = np.abs(np.append(arc, 0.0)[index] - arc[rows][:, None])
            along = np.minimum(along, lengths[contour_id[rows]][:, None] - along)
            apart = ((np.append(contour_id, -1)[index] != contour_id[rows][:, None])
                     | (along > FEATURE_ARC_FACTOR * distance))
            apart = np.flatnonzero(apart & (distance < report))
            p, q, size = rows[apart // neighbours], index.reshape(-1)[apart], distance.reshape(-1)[apart]
        else:
            p, q, size = _nearest_pairs(tree, reached, points, rows, neighbours, report, nearest)
            along = np.abs(arc[q] - arc[p])
            along = np.minimum(along, lengths[contour_id[p]] - along)
            apart = np.flatnonzero((contour_id[q] != contour_id[p]) | (along > FEATURE_ARC_FACTOR * size))
            p, q, size = p[apart], q[apart], size[apart]
        delta = points[q] - points[p]
        ahead_p = delta[:, 0] * normals[p, 0] + delta[:, 1] * normals[p, 1]  # > 0: q lies inside from p
        ahead_q = -(delta[:, 0] * normals[q, 0] + delta[:, 1] * normals[q, 1])  # > 0: p lies inside from q
        for kind, facing in (("wall", (ahead_p > 0) & (ahead_q > 0)), ("gap", (ahead_p < 0) & (ahead_q < 0))):
            facing = np.flatnonzero(facing & (size < best[kind][0]))
            facing = _through(kind, facing[np.argsort(size[facing], kind="stable")], p, q, size, points, contours)
            if len(facing):
                best[kind] = _first_smallest(p[facing], q[facing], size[facing], order)
    features = {}
    for kind, (size, i, j) in best.items():
        if not np.isfinite(size):
            features[kind] = None
            continue
        p, q = points[i], points[j]
        middle = 0.5 * (p + q)
        where = describe_place(middle, design) if kind == "wall" else _describe_gap(p, q, design)
        features[kind] = Feature(kind, size, (float(middle[0]), float(middle[1])), where)
    return FeatureSizes(features["wall"], features["gap"], report)


#: candidate pairs whose midpoints are tested at once, see :func:`_through`
MIDPOINT_BATCH = 64


def _through(kind: str, candidates: np.ndarray, p: np.ndarray, q: np.ndarray, size: np.ndarray,
             points: np.ndarray, contours: list[np.ndarray]) -> np.ndarray:
    """Of the ``candidates`` (pair indices, smallest first), those of the smallest size whose
    midpoint lies in the solid (``kind`` "wall") or in the void ("gap")."""
    def through(pairs):
        inside = inside_outline(0.5 * (points[p[pairs]] + points[q[pairs]]), contours)
        return pairs[inside if kind == "wall" else ~inside]

    for start in range(0, len(candidates), MIDPOINT_BATCH):
        found = through(candidates[start:start + MIDPOINT_BATCH])
        if len(found):
            return through(candidates[size[candidates] == size[found].min()])  # with its ties past the batch
    return candidates[:0]


def inside_outline(points: np.ndarray, contours: list[np.ndarray]) -> np.ndarray:
    """Whether each point (k, 2) lies in the solid the closed ``contours`` bound (even-odd rule:
    the outer contour and its holes)."""
    crossings = np.zeros(len(points), dtype=int)
    x, y = points[:, 0:1], points[:, 1:2]
    for contour in contours:
        start, end = contour, np.roll(contour, -1, axis=0)
        straddle = (start[None, :, 1] > y) != (end[None, :, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            cross_x = start[None, :, 0] + (y - start[None, :, 1]) * (end[None, :, 0] - start[None, :, 0]) / (
                end[None, :, 1] - start[None, :, 1])
        crossings += np.count_nonzero(straddle & (cross_x > x), axis=1)
    return crossings % 2 == 1


def _sector_probes(points: np.ndarray, beams: int, reach_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """The probes of beam 0's sector (polar angle below 2 pi / beams) and those that lie closer than
    ``reach_mm`` to it (indices)."""
    angle = 2.0 * math.pi / beams
    polar = np.arctan2(points[:, 1], points[:, 0]) % (2.0 * math.pi)
    return np.flatnonzero(polar < angle), np.flatnonzero(_sector_distance(points, angle, polar) < reach_mm + 1e-6)


def _sector_distance(points: np.ndarray, angle_rad: float, polar: np.ndarray) -> np.ndarray:
    """Distance (mm) of each point (polar angle ``polar``, 0..2 pi) to the sector between polar
    angles 0 and ``angle_rad`` (<= pi): 0 inside, else to the nearer of its two bounding rays."""
    x, y = points[:, 0], points[:, 1]
    radius = np.hypot(x, y)
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    to_first = np.where(x > 0, np.abs(y), radius)
    to_second = np.where(x * c + y * s > 0, np.abs(y * c - x * s), radius)
    return np.where(polar <= angle_rad, 0.0, np.minimum(to_first, to_second))


def _nearest_pairs(tree: cKDTree, reached: np.ndarray, points: np.ndarray, rows: np.ndarray, neighbours: int,
                   report_mm: float, nearest) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p, q, distance) of every probe q among the ``neighbours`` nearest to each probe p of ``rows``
    (itself included) and closer than ``report_mm``: the pairs that the search's k-nearest query
    ``nearest(rows)`` lists that close, the same distances to the bit, in no particular order.
    ``tree`` holds the probes ``reached`` (all that lie that close to a row). One sparse distance
    matrix finds them (the k-nearest query costs a few times more: it orders every neighbour, most
    of which lie on p's own contour and are dropped); a row with more than ``neighbours`` probes
    that close keeps its nearest, and asks the query only if a tie decides which."""
    found = tree.sparse_distance_matrix(cKDTree(points[rows], balanced_tree=False), report_mm,
                                        output_type="ndarray")
    size = found["v"]
    close = size < report_mm  # (the query keeps distances below its bound)
    q, row, size = reached[found["i"][close]], found["j"][close], size[close]
    crowded = np.flatnonzero(np.bincount(row, minlength=len(rows)) > neighbours)
    if len(crowded):
        keep = ~np.isin(row, crowded)
        extra = np.flatnonzero(~keep)
        extra = extra[np.lexsort((size[extra], row[extra]))]  # by row, nearest first
        first = np.searchsorted(row[extra], crowded)
        rank = np.arange(len(extra)) - np.repeat(first, np.diff(np.append(first, len(extra))))
        ties = crowded[size[extra[first + neighbours - 1]] == size[extra[first + neighbours]]]
        keep[extra[(rank < neighbours) & ~np.isin(row[extra], ties)]] = True
        q, row, size = q[keep], row[keep], size[keep]
        if len(ties):
            distance, index = nearest(rows[ties])
            listed = distance < report_mm
            q, size = np.concatenate((q, index[listed])), np.concatenate((size, distance[listed]))
            row = np.concatenate((row, np.repeat(ties, neighbours)[listed.reshape(-1)]))
    return rows[row], q, size


def _first_smallest(p: np.ndarray, q: np.ndarray, size: np.ndarray, order) -> tuple[float, int, int]:
    """(size, p, q) of the smallest of the pairs: among equal sizes the first row's (the lowest p),
    and in that row the first in the order ``order(row)`` (a k-nearest query) lists equal distances."""
    smallest = size.min()
    tied = np.flatnonzero(size == smallest)
    row = p[tied].min()
    partners = q[tied][p[tied] == row]
    if len(partners) > 1:
        index = order(row)
        partners = index[np.isin(index, partners)]
    return float(smallest), int(row), int(partners[0])


def describe_place(point: np.ndarray, design: CTEDesign) -> str:
    """Where ``point`` (mm) is, in the designer's terms: a beam and its arc length, or a ring."""
    beam, arc = _nearest_beam(point, design)
    radius = float(np.hypot(*point))
    angle = math.degrees(math.atan2(point[1], point[0])) % 360.0
    polar = f"r = {radius:.2f} mm, {angle:.1f} deg"
    if beam is not None:
        return f"beam {beam} at s = {arc:.1f} mm ({polar})"
    middle_radius = 0.5 * (design.inner_ring_radius_mm + design.outer_ring_inner_radius_mm)
    ring = "hub" if radius < middle_radius else "outer ring"
    return f"{ring} ({polar})"


def _describe_gap(p: np.ndarray, q: np.ndarray, design: CTEDesign) -> str:
    beam_p, arc_p = _nearest_beam(p, design)
    beam_q, arc_q = _nearest_beam(q, design)
    if beam_p is not None and beam_p == beam_q:
        low, high = sorted((arc_p, arc_q))
        middle = 0.5 * (p + q)
        angle = math.degrees(math.atan2(middle[1], middle[0])) % 360.0
        return (f"in a notch of beam {beam_p} between s = {low:.1f} and {high:.1f} mm "
                f"(r = {np.hypot(*middle):.2f} mm, {angle:.1f} deg)")
    return f"between {describe_place(p, design)} and {describe_place(q, design)}"


def _nearest_beam(point: np.ndarray, design: CTEDesign) -> tuple[int | None, float]:
    """The beam whose face ``point`` lies on and the arc length (mm) there, or (None, nan)."""
    best = (math.inf, 0, 0.0)
    lines, arc = _beam_samples(design)
    for beam, line in enumerate(lines):
        distance = np.linalg.norm(line - point, axis=1)
        k = int(np.argmin(distance))
        if distance[k] < best[0]:
            best = (float(distance[k]), beam, float(arc[k]))
    if best[0] <= design.thickness_mm / 2 + PROBE_SPACING_MM and 0.0 < best[2] < design.centerline.length_mm:
        return best[1], best[2]
    return None, math.nan


@functools.lru_cache(maxsize=8)
def _beam_samples(design: CTEDesign) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Every beam's centre line sampled about every PROBE_SPACING_MM (design.beam_points: beam 0's
    samples turned), read only, and their arc lengths (mm): once per design, for the places of its
    wall and gap."""
    line, arc = design.centerline.samples(max(200, int(design.centerline.length_mm / PROBE_SPACING_MM)))
    lines = tuple(line @ rotation_matrix(design.beam_angle(beam)).T for beam in range(design.beams))
    for array in (*lines, arc):
        array.flags.writeable = False
    return lines, arc


def _probes(contours: list[np.ndarray], spacing_mm: float = PROBE_SPACING_MM):
    """Points every ``spacing_mm`` along each closed contour, with inward normals, arc length
    along the contour, contour index and contour lengths."""
    points, normals, arcs, ids, lengths = [], [], [], [], []
    for k, contour in enumerate(contours):
        closed = np.vstack((contour, contour[:1]))
        edge = np.diff(closed, axis=0)
        edge_length = np.linalg.norm(edge, axis=1)
        keep = edge_length > 0
        closed_start, edge, edge_length = closed[:-1][keep], edge[keep], edge_length[keep]
        count = np.maximum(1, np.ceil(edge_length / spacing_mm).astype(int))
        owner = np.repeat(np.arange(len(edge)), count)
        first = np.cumsum(count) - count  # each edge's first probe
        offset = (np.arange(len(owner)) - first[owner]) / count[owner]  # k / count on each edge
        start_arc = np.concatenate(([0.0], np.cumsum(edge_length)[:-1]))
        points.append(closed_start[owner] + offset[:, None] * edge[owner])
        unit = edge[owner] / edge_length[owner, None]
        normals.append(np.column_stack((-unit[:, 1], unit[:, 0])))
        arcs.append(start_arc[owner] + offset * edge_length[owner])
        ids.append(np.full(len(owner), k))
        lengths.append(float(edge_length.sum()))
    return (np.vstack(points), np.vstack(normals), np.concatenate(arcs), np.concatenate(ids),
            np.array(lengths))
