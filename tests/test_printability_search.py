"""The wall and gap search against its definition: the k nearest probes of every probe, within the
search radius, by a k-nearest query (the search's rule, written out here as the oracle). The
product finds the same pairs by a sparse distance matrix; the two must report the same features
to the bit: sizes, points and places, on the bundled springs, seeded variations, outlines with a
keyway and bolt holes (no symmetry) and polygons with exact ties and crowded probes."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from ctedesign.errors import DesignError
from ctedesign.geometry import printability
from ctedesign.geometry.outline import BoltCircle, cte_outline
from ctedesign.study.cte import load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def inside_by_matplotlib(points, contours) -> np.ndarray:
    """Whether each point lies in the solid: inside an odd number of the contours (matplotlib's
    point-in-polygon, independent of the product's)."""
    from matplotlib.path import Path as PolygonPath

    count = sum(PolygonPath(contour).contains_points(points).astype(int) for contour in contours)
    return count % 2 == 1


def reference_features(contours, design, symmetric=False, search_mm=None) -> printability.FeatureSizes:
    """The search by its definition: a k-nearest query of every probe, the pairs apart along the
    outline, facing each other and with their midpoint in the solid (a wall) or the void (a gap),
    the first of the smallest in (probe, nearest first) order."""
    total_length = sum(float(np.linalg.norm(np.diff(np.vstack((c, c[:1])), axis=0), axis=1).sum()) for c in contours)
    spacing = max(printability.PROBE_SPACING_MM, total_length / printability.MAX_PROBES)
    points, normals, arc, contour_id, lengths = printability._probes(contours, spacing)
    rings = max(design.inner_ring_radius_mm - design.bore_radius_mm,
                design.outer_ring_radius_mm - design.outer_ring_inner_radius_mm)
    search = (printability.SEARCH_MARGIN * max(design.thickness_mm, min(rings, printability.MAX_RING_SEARCH_MM))
              if search_mm is None else search_mm)
    neighbours = min(len(points), int(math.ceil(2.5 * search / spacing)) + 8)
    rows = np.arange(len(points))
    if symmetric and design.beams > 1:
        rows = np.flatnonzero(np.arctan2(points[:, 1], points[:, 0]) % (2 * math.pi) < 2 * math.pi / design.beams)
    distance, index = cKDTree(points).query(points[rows], k=neighbours, distance_upper_bound=search)
    best = {"wall": (math.inf, 0, 0), "gap": (math.inf, 0, 0)}
    found = np.isfinite(distance)
    p, q, d = np.repeat(rows, neighbours)[found.reshape(-1)], index[found], distance[found]  # row by row, nearest first
    along = np.abs(arc[q] - arc[p])
    along = np.minimum(along, lengths[contour_id[p]] - along)
    apart = (contour_id[q] != contour_id[p]) | (along > printability.FEATURE_ARC_FACTOR * d)
    p, q, d = p[apart], q[apart], d[apart]
    delta = points[q] - points[p]
    ahead_p = delta[:, 0] * normals[p, 0] + delta[:, 1] * normals[p, 1]
    ahead_q = -(delta[:, 0] * normals[q, 0] + delta[:, 1] * normals[q, 1])
    in_solid = inside_by_matplotlib(0.5 * (points[p] + points[q]), contours)
    for kind, facing in (("wall", (ahead_p > 0) & (ahead_q > 0) & in_solid),
                         ("gap", (ahead_p < 0) & (ahead_q < 0) & ~in_solid)):
        if facing.any():
            k = np.flatnonzero(facing)[int(np.argmin(d[facing]))]  # the first of the smallest
            best[kind] = (float(d[k]), int(p[k]), int(q[k]))
    features = {}
    for kind, (size, i, j) in best.items():
        features[kind] = None
        if np.isfinite(size):
            middle = 0.5 * (points[i] + points[j])
            where = (printability.describe_place(middle, design) if kind == "wall"
                     else printability._describe_gap(points[i], points[j], design))
            features[kind] = printability.Feature(kind, size, (float(middle[0]), float(middle[1])), where)
    return printability.FeatureSizes(features["wall"], features["gap"], search)


def _cases():
    tpu = load_study(STUDIES / "elbow_tpu.toml")
    designs = [load_study(STUDIES / f"{name}.toml") for name in ("elbow_tpu", "elbow_abs", "elbow_tpu_printable")]
    rng = np.random.default_rng(29)
    while len(designs) < 6:  # seeded variations, thin walls and tight gaps among them
        values = {"cte.thickness_mm": float(rng.uniform(1.0, 5.5))}
        for i in range(1, len(tpu.cte.control_points) - 1):
            values[f"cte.control_points[{i}][0]"] = tpu.cte.control_points[i][0] * float(rng.uniform(0.9, 1.1))
            values[f"cte.control_points[{i}][1]"] = tpu.cte.control_points[i][1] + float(rng.uniform(-0.08, 0.08))
        try:
            designs.append(tpu.with_values(values))
        except DesignError:
            continue
    return designs


@pytest.mark.parametrize("case", range(6))
def test_search_matches_its_definition_on_springs(case):
    study = _cases()[case]
    outline = cte_outline(study.cte, study.export)
    limits = study.cte.print_limits
    for symmetric, search in ((True, None), (True, printability.VERDICT_SEARCH_PER_LIMIT * limits.min_wall_mm),
                              (False, 1.5)):
        found = printability.measure_features(outline.contours, study.cte, symmetric, search)
        assert found == reference_features(outline.contours, study.cte, symmetric, search)


def test_search_matches_its_definition_without_symmetry():
    """A keyway and bolt holes: every probe searched, holes close to the bore and the ring edge."""
    study = load_study(STUDIES / "elbow_abs.toml")
    options = dataclasses.replace(study.export, keyway_width_mm=2.0, keyway_depth_mm=1.0,
                                  inner_bolts=BoltCircle(3, 1.2, angle_rad=0.3))
    outline = cte_outline(study.cte, options)
    found = printability.measure_features(outline.contours, study.cte)
    assert found == reference_features(outline.contours, study.cte)
    assert found.gap is not None and found.wall is not None


@pytest.mark.parametrize("search_mm", [0.35, 0.75, 2.0])
def test_search_matches_its_definition_on_axis_aligned_shapes(abs_design, search_mm):
    """Axis-aligned bars, a square and a slot: thin walls leave more probes in reach than the
    query keeps once the search is wide."""
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    bar = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 0.6], [0.0, 0.6]]) + [0.0, 2.3]
    slot = np.array([[0.0, 0.0], [0.0, 0.25], [3.0, 0.25], [3.0, 0.0]]) + [3.0, 0.5]  # a hole (clockwise)
    contours = [square, bar, np.array([[3.0, 0.0], [6.0, 0.0], [6.0, 1.2], [3.0, 1.2]]), slot]
    found = printability.measure_features(contours, abs_design, search_mm=search_mm)
    assert found == reference_features(contours, abs_design, search_mm=search_mm)
    assert found.wall is not None and found.gap is not None


#: a wall whose thinnest place joins one probe, the peak (0, 0), to two at exactly equal distances,
#: (-0.5, 0.9) and (0.5, 0.9): which of the two is reported is the query's order of equal distances
TIED_WALL = np.array([(-4, -1.5), (-1, -1.5), (0, 0), (1, -1.5), (4, -1.5), (4, 2), (1.5, 2), (0.5, 0.9),
                      (0, 1.2), (-0.5, 0.9), (-1.5, 2), (-4, 2)], dtype=float)


@pytest.mark.parametrize("search_mm", [1.2, 2.0])
def test_equal_partners_follow_the_query_order(abs_design, search_mm):
    found = printability.measure_features([TIED_WALL], abs_design, search_mm=search_mm)
    assert found == reference_features([TIED_WALL], abs_design, search_mm=search_mm)
    assert found.wall.size_mm == math.hypot(0.5, 0.9)
    assert abs(found.wall.point_mm[0]) == 0.25  # one of the two, the one the query lists first


GRID = np.array([(x, y) for x in range(20) for y in range(20)], dtype=float)  # equal distances everywhere


@pytest.mark.parametrize("points, rows, neighbours, search_mm, crowded", [
    (printability._probes([np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 0.6], [0.0, 0.6]])], 0.1)[0], None, 58, 2.0, True),
    (printability._probes([TIED_WALL], 0.1)[0], None, 58, 2.0, True),
    (GRID, np.arange(0, 400, 3), 10, 3.5, True),  # ties at the last neighbour the query keeps
    (GRID, np.arange(0, 400, 3), 30, 3.0, False),  # probes at the search radius itself (not kept)
])
@pytest.mark.parametrize("report_share", [1.0, 0.6])
def test_pairs_are_those_of_the_nearest_neighbour_query(points, rows, neighbours, search_mm, crowded, report_share):
    """Every (p, q, distance) of a k-nearest query closer than the report radius and no other, the
    crowded rows (more probes in reach than the query keeps) and ties at the last one kept included."""
    rows = np.arange(len(points)) if rows is None else rows
    tree = cKDTree(points)
    distance, index = tree.query(points[rows], k=neighbours, distance_upper_bound=search_mm)
    report = report_share * search_mm
    listed = distance < report
    expected = sorted(zip(np.repeat(rows, neighbours)[listed.reshape(-1)].tolist(), index[listed].tolist(),
                          distance[listed].tolist()))
    assert (tree.query_ball_point(points[rows], search_mm, return_length=True) > neighbours).any() == crowded

    def nearest(some):
        return tree.query(points[some], k=neighbours, distance_upper_bound=search_mm)

    everything = np.arange(len(points))
    p, q, size = printability._nearest_pairs(cKDTree(points, balanced_tree=False), everything, points, rows,
                                             neighbours, report, nearest)
    assert sorted(zip(p.tolist(), q.tolist(), size.tolist())) == expected


@pytest.mark.parametrize("case", range(6))
def test_verdict_without_margin_is_the_verdict(case):
    """margin=False: the problems of sizes=False, and its wall and gap wherever they are below the
    larger limit (the search reaching one beam's sector and the probes near it only)."""
    study = _cases()[case]
    limits = study.cte.print_limits
    full = printability.check_printability(study.cte, study.export, sizes=False)
    verdict = printability.check_printability(study.cte, study.export, sizes=False, margin=False)
    assert verdict.problems == full.problems
    larger = max(limits.min_wall_mm, limits.min_gap_mm)
    for kind in ("wall", "gap"):
        feature = getattr(full.features, kind)
        assert getattr(verdict.features, kind) == (feature if feature and feature.size_mm < larger else None)
    assert verdict.features.searched_mm == larger


@pytest.mark.parametrize("case", range(3))
def test_sector_probes_hold_every_partner(case):
    """Every probe within the reach of one in beam 0's sector is among those the search holds."""
    study = _cases()[case]
    points = printability._probes(cte_outline(study.cte, study.export).contours, printability.PROBE_SPACING_MM)[0]
    for reach in (0.8, 1.76, 5.0):
        queried, reached = printability._sector_probes(points, study.cte.beams, reach)
        close = cKDTree(points[queried]).query(points, distance_upper_bound=reach)[0] < reach
        assert set(np.flatnonzero(close)) <= set(reached) and len(reached) < len(points)


def test_sector_distance_against_brute_force():
    rng = np.random.default_rng(3)
    points = rng.uniform(-30, 30, (400, 2))
    for beams in (2, 3, 4, 7):
        angle = 2 * math.pi / beams
        rays = np.linspace(0, 50, 20001)[:, None] * np.array([[math.cos(0), math.sin(0)]]), \
            np.linspace(0, 50, 20001)[:, None] * np.array([[math.cos(angle), math.sin(angle)]])
        polar = np.arctan2(points[:, 1], points[:, 0]) % (2 * math.pi)
        brute = np.where(polar <= angle, 0.0, np.min([cKDTree(r).query(points)[0] for r in rays], axis=0))
        assert printability._sector_distance(points, angle, polar) == pytest.approx(brute, abs=3e-3)


@pytest.fixture
def abs_design():
    return load_study(STUDIES / "elbow_abs.toml").cte


def test_kept_results_are_those_of_a_fresh_check_and_never_another_designs():
    """check_printability keeps its last results by design, options and search: each equals the
    result computed on the outline afresh, a design or option changed by a hair gets its own, and
    no more than CACHED_CHECKS are kept."""
    tpu = load_study(STUDIES / "elbow_tpu.toml")
    designs = [tpu.cte, tpu.with_values({"cte.thickness_mm": tpu.cte.thickness_mm + 1e-9}).cte,
               tpu.with_values({"cte.thickness_mm": 2.0}).cte]
    options = [tpu.export, dataclasses.replace(tpu.export, tolerance_mm=0.04)]
    printability.clear_cache()
    for _ in range(2):  # the second round from the cache
        for design in designs:
            for option in options:
                for sizes, margin in ((True, True), (False, True), (False, False)):
                    kept = printability.check_printability(design, option, sizes=sizes, margin=margin)
                    fresh = printability.check_printability(design, option, cte_outline(design, option), sizes, margin)
                    assert kept == fresh
    assert len(printability._cache) == len(designs) * len(options) * 3
    assert printability.check_printability(designs[2], options[0]) != printability.check_printability(
        designs[0], options[0])
    for k in range(printability.CACHED_CHECKS + 5):
        printability.check_printability(tpu.with_values({"cte.thickness_mm": 3.0 + 1e-3 * k}).cte, tpu.export,
                                        sizes=False, margin=False)
    assert len(printability._cache) == printability.CACHED_CHECKS


def test_beam_samples_kept_per_design_name_the_places_a_fresh_sampling_does():
    """The centre-line samples that name a wall's or gap's place are kept per design: each design's
    are those of a fresh sampling (beam 0's turned), and the place named on two designs in turn
    is the one a fresh sampling names."""
    from ctedesign.geometry.centerline import rotation_matrix

    tpu = load_study(STUDIES / "elbow_tpu.toml")
    designs = [tpu.cte, tpu.with_values({"cte.control_points[2][0]": tpu.cte.control_points[2][0] - 0.5}).cte]
    rng = np.random.default_rng(11)
    for _ in range(2):
        for design in designs:
            lines, arc = printability._beam_samples(design)
            line, fresh_arc = design.centerline.samples(max(200, int(design.centerline.length_mm / 0.1)))
            assert np.array_equal(arc, fresh_arc) and not arc.flags.writeable
            for beam, turned in enumerate(lines):
                assert np.array_equal(turned, line @ rotation_matrix(design.beam_angle(beam)).T)
            named = 0
            for point in line[rng.integers(1, len(line) - 1, 5)] @ rotation_matrix(design.beam_angle(1)).T + 0.01:
                distances = [np.linalg.norm(line @ rotation_matrix(design.beam_angle(b)).T - point, axis=1)
                             for b in range(design.beams)]
                beam = int(np.argmin([d.min() for d in distances]))
                found = printability._nearest_beam(point, design)
                if found[0] is not None:
                    assert found == (beam, float(fresh_arc[int(np.argmin(distances[beam]))]))
                    named += found[0] == 1
            assert named == 5
    assert printability._beam_samples(designs[0])[1] is not printability._beam_samples(designs[1])[1]


def test_the_product_point_in_outline_is_matplotlibs(rng):
    """inside_outline (even-odd ray casting) against matplotlib's polygon test on seeded points over
    the ABS outline (points on a boundary are measure-zero and not drawn)."""
    study = load_study(STUDIES / "elbow_abs.toml")
    contours = cte_outline(study.cte, study.export).contours
    points = rng.uniform(-47.0, 47.0, size=(4000, 2))
    inside = printability.inside_outline(points, contours)
    assert np.array_equal(inside, inside_by_matplotlib(points, contours)) and 0 < inside.sum() < len(points)
