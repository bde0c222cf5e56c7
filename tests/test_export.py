"""The printable solid is exactly the simulated geometry: topology, volume, distance of the centre
line to the faces, response to design changes, options, refusals and file formats."""

import dataclasses
import io
import math
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest
import trimesh

from ctedesign.errors import DesignError
from ctedesign.spring.export import export_study
from ctedesign.geometry import CTEDesign, PrintLimits
from ctedesign.geometry.outline import BoltCircle, cte_outline
from ctedesign.geometry.printability import PROBE_SPACING_MM, measure_features
from ctedesign.study.cte import load_study

from .conftest import RINGS, STUDIES

#: mesh volume against outline area * B after the float32 STL round trip (the issue's 0.1 %)
VOLUME_RTOL = 1e-3
#: a centre-line point whose disk of radius H/2 comes closer than this to a ring radius is a root
#: point: ring material is nearer there than the beam faces
ROOT_CLEARANCE_MM = 0.5


def load_stl(result) -> trimesh.Trimesh:
    """The exported STL bytes read back as a trimesh (vertices merged, as a slicer sees them)."""
    return trimesh.load(io.BytesIO(result.stl()), file_type="stl")


def mid_plane_segments(mesh: trimesh.Trimesh, width_mm: float) -> np.ndarray:
    """Boundary of the solid's cross-section at half height, as 2D segments (n, 2, 2) mm."""
    segments = trimesh.intersections.mesh_plane(mesh, [0.0, 0.0, 1.0], [0.0, 0.0, width_mm / 2])
    return np.asarray(segments)[:, :, :2]


def boundary_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance (mm) from each point to the nearest boundary segment."""
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    result = np.empty(len(points))
    for k, p in enumerate(points):
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
        result[k] = np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1))
    return result


def inside(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Even-odd test: a ray towards +x crosses the boundary an odd number of times."""
    a, b = segments[:, 0], segments[:, 1]
    result = np.empty(len(points), dtype=bool)
    for k, (x, y) in enumerate(points):
        straddle = (a[:, 1] > y) != (b[:, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            cross_x = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        result[k] = np.count_nonzero(straddle & (cross_x > x)) % 2 == 1
    return result


def free_span(design: CTEDesign, points: np.ndarray) -> np.ndarray:
    """Centre-line points whose nearest boundary is the beam's own faces (away from the rings)."""
    radius = np.hypot(points[:, 0], points[:, 1])
    half = design.thickness_mm / 2
    return ((radius - half > design.inner_ring_radius_mm + ROOT_CLEARANCE_MM)
            & (radius + half < design.outer_ring_inner_radius_mm - ROOT_CLEARANCE_MM))


def check_is_the_simulated_solid(study, samples_per_beam=120):
    """Watertight single body of genus 1 + N, volume = area * B, centre line inside at H/2.
    Returns the largest volume and distance errors found."""
    design = study.cte
    tol = study.export.tolerance_mm
    result = export_study(study)
    mesh = load_stl(result)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.body_count == 1
    assert 1 - mesh.euler_number // 2 == 1 + design.beams == result.solid.genus
    volume_error = abs(mesh.volume / (result.solid.outline.area_mm2 * design.width_mm) - 1)
    assert volume_error < VOLUME_RTOL
    segments = mid_plane_segments(mesh, design.width_mm)
    distance_error = 0.0
    for beam in range(design.beams):
        points = design.beam_points(beam, samples_per_beam)
        assert np.all(inside(points, segments)), f"beam {beam} centre line leaves the solid"
        distance = boundary_distance(points, segments)
        free = free_span(design, points)
        assert np.count_nonzero(free) > samples_per_beam // 2
        assert np.all(distance >= design.thickness_mm / 2 - tol)
        error = np.abs(distance[free] - design.thickness_mm / 2)
        assert np.all(error <= tol), f"beam {beam}: face {error.max():.4f} mm off H/2"
        distance_error = max(distance_error, float(error.max()))
    return volume_error, distance_error


@pytest.mark.parametrize("name", ["abs_study", "tpu_study"])
@pytest.mark.parametrize("tolerance_mm", [0.05, 0.01])
def test_shipped_studies_export_the_simulated_solid(request, name, tolerance_mm):
    study = request.getfixturevalue(name).replace_export(tolerance_mm=tolerance_mm)
    volume_error, distance_error = check_is_the_simulated_solid(study)
    assert distance_error > 0  # the check looked at polygonised faces, not a copy of the centre line


def random_design(rng, attempts=200) -> CTEDesign:
    """A valid CTE with random beam count, sizes and control points (seeded by the caller)."""
    for _ in range(attempts):
        beams = int(rng.integers(2, 6))
        thickness = float(rng.uniform(0.8, 3.0))
        start = float(rng.uniform(0, 2 * math.pi))
        interior = np.sort(rng.uniform(13.0, 38.0, size=int(rng.integers(2, 5))))
        points = [(10.0, start), (11.5, start + float(rng.uniform(-0.05, 0.05)))]
        phi = points[-1][1]
        for r in interior:
            phi += float(rng.uniform(-0.35, 0.35)) * 1.5 / beams
            points.append((float(r), phi))
        points.append((41.0, phi + float(rng.uniform(-0.05, 0.05))))
        try:
            return CTEDesign(beams=beams, width_mm=float(rng.uniform(3.0, 12.0)), thickness_mm=thickness,
                             control_points=tuple(points), **RINGS)
        except DesignError:
            continue
    raise AssertionError("no valid random design found")


def test_random_valid_designs_export_the_simulated_solid(tpu_study, rng):
    for _ in range(5):
        design = random_design(rng)
        study = dataclasses.replace(tpu_study, cte=design)
        check_is_the_simulated_solid(study, samples_per_beam=80)


def test_volume_scales_with_width_and_area_with_thickness(abs_study):
    base = export_study(abs_study)
    half_width = export_study(abs_study.replace_cte(width_mm=5.0))
    assert half_width.solid.volume_mm3 == pytest.approx(0.5 * base.solid.volume_mm3, rel=1e-9)
    assert half_width.solid.outline.area_mm2 == pytest.approx(base.solid.outline.area_mm2, rel=1e-12)
    # extra thickness dH adds a strip of dH * L per beam (ABS does not fold, so no overlap); the
    # default fillet grows with H, so hold it
    base = export_study(abs_study.replace_export(root_fillet_mm=0.5))
    thicker = export_study(abs_study.replace_cte(thickness_mm=1.214).replace_export(root_fillet_mm=0.5))
    design = abs_study.cte
    added = thicker.solid.outline.area_mm2 - base.solid.outline.area_mm2
    assert added == pytest.approx(design.beams * 0.2 * design.centerline.length_mm, rel=0.03)


def test_moving_a_control_point_moves_the_beam(abs_study):
    points = list(abs_study.cte.control_points)
    points[2] = (points[2][0], points[2][1] + 0.1)  # p2 turned by 0.1 rad: the beam 2.9 mm longer
    moved = abs_study.replace_cte(control_points=tuple(points))
    check_is_the_simulated_solid(moved, samples_per_beam=80)
    base, result = export_study(abs_study), export_study(moved)
    length_change = moved.cte.centerline.length_mm - abs_study.cte.centerline.length_mm
    added = result.solid.outline.area_mm2 - base.solid.outline.area_mm2
    assert length_change > 2.0
    assert added == pytest.approx(abs_study.cte.beams * abs_study.cte.thickness_mm * length_change, rel=0.01)


def test_the_tpu_bend_is_a_round_join_stroke_not_a_folded_offset(tpu_study):
    """Where the centre line bends tighter than H/2, a normal offset would fold and cross itself;
    the stroke stays one valid region whose faces keep H/2 from the centre line (checked above)
    and whose beam area is below H * L by the overlap of the fold."""
    design = tpu_study.cte
    outline = cte_outline(design, tpu_study.replace_export(root_fillet_mm=0.0).export)
    rings = math.pi * (design.outer_ring_radius_mm**2 - design.outer_ring_inner_radius_mm**2
                       + design.inner_ring_radius_mm**2 - design.bore_radius_mm**2)
    beams = outline.area_mm2 - rings
    strip = design.beams * design.thickness_mm * design.centerline.length_mm
    assert 0.8 * strip < beams < strip


def test_root_fillets_add_material_only_at_the_roots(abs_study):
    plain = export_study(abs_study.replace_export(root_fillet_mm=0.0))
    filleted = export_study(abs_study.replace_export(root_fillet_mm=1.0))
    added = filleted.solid.outline.area_mm2 - plain.solid.outline.area_mm2
    assert added == pytest.approx(filleted.solid.outline.fillet_area_mm2, rel=1e-3)
    # per root and side at most the corner area of a 1 mm fillet in a 60 deg wedge, r^2 (cot 30 - pi/3)
    assert 0 < added < abs_study.cte.beams * 4 * (1 / math.tan(math.radians(30)) - math.pi / 3)
    assert filleted.solid.genus == plain.solid.genus
    check_is_the_simulated_solid(abs_study.replace_export(root_fillet_mm=1.0), samples_per_beam=80)


def test_the_default_root_fillets_change_smoothly_with_the_thickness():
    """The printable TPU spring's Sobol start (H = 3.252 mm): in a scan of 301 thicknesses from 2 to
    3.5 mm, these 12 lost every fillet (area 0 against 10.45 mm^2) before the opening was done piece
    by piece, a jump of the part and of its continuum root zones (8 % in torque)."""
    study = load_study(STUDIES / "optimize_printable_tpu.toml")
    points = ((10.0, 1.27), (15.587, 1.494), (18.386, 1.654), (27.84, 1.78), (31.078, 1.75), (41.0, 1.73))
    thicknesses = np.array([2.045, 2.095, 2.315, 2.515, 2.88, 2.9, 2.985, 3.065, 3.135, 3.185, 3.24, 3.251,
                            3.252, 3.415])
    areas = np.array([cte_outline(study.replace_cte(thickness_mm=float(H), control_points=points).cte,
                                  study.export).fillet_area_mm2 for H in thicknesses])
    assert areas[list(thicknesses).index(3.252)] == pytest.approx(10.454, abs=1e-3)
    # the default radius is H/2: the area goes about as H^2 (within 7 % from 2 to 3.5 mm)
    scaled = areas / thicknesses**2
    assert scaled.min() > 0.9 * scaled.max()
    assert abs(areas[-3] - areas[-2]) < 0.01  # H = 3.251 and 3.252 mm


def test_bolt_holes_keyway_and_protrusions(abs_study):
    base = export_study(abs_study)
    design = abs_study.cte
    options = dict(keyway_width_mm=2.0, keyway_depth_mm=1.0,
                   outer_bolts=BoltCircle(count=6, diameter_mm=2.0, angle_rad=math.radians(10)),
                   protrusions=3, protrusion_width_mm=6.0, protrusion_height_mm=3.0)
    result = export_study(abs_study.replace_export(**options))
    mesh = load_stl(result)
    assert mesh.is_watertight and mesh.body_count == 1
    assert result.solid.genus == 1 + design.beams + 6
    change = result.solid.outline.area_mm2 - base.solid.outline.area_mm2
    # keyway 2 x 1 mm plus the bore's segment; six inscribed 12-gons of radius 1 mm; three 6 x 3 mm
    # tabs plus the segment between each tab's base and the outer circle; all polygon edges within
    # the tolerance of the exact curves
    segment = lambda radius, half_chord: half_chord**3 * 2 / (3 * radius)  # noqa: E731 (small-angle)
    keyway = 2.0 * 1.0 + segment(design.bore_radius_mm, 1.0)
    holes = 6 * 0.5 * 12 * math.sin(2 * math.pi / 12)
    tabs = 3 * (6.0 * 3.0 + segment(design.outer_ring_radius_mm, 3.0))
    changed_length = 2 * 1.0 + 2.0 + 6 * 2 * math.pi + 3 * (6.0 + 2 * 3.0)
    assert change == pytest.approx(tabs - keyway - holes, abs=abs_study.export.tolerance_mm * changed_length)


@pytest.mark.parametrize("options, message", [
    (dict(keyway_width_mm=2.0, keyway_depth_mm=3.5), "keyway_depth_mm = 3.5 mm cuts through the hub"),
    (dict(outer_bolts=BoltCircle(count=4, diameter_mm=6.0)), "outer_bolts: holes of 6.0 mm"),
    (dict(inner_bolts=BoltCircle(count=4, diameter_mm=2.0, angle_rad=1.27)), "cuts into the root of beam 0"),
    (dict(tolerance_mm=0.0), "tolerance_mm must lie in"),
    (dict(protrusions=2), "protrusions = 2 needs positive"),
])
def test_options_that_break_the_solid_are_errors(abs_study, options, message):
    with pytest.raises(DesignError, match=message):
        export_study(abs_study.replace_export(**options))


def test_a_root_that_cannot_be_buried_is_an_error():
    # the centre line leaves the hub almost tangentially
    points = ((10.0, 1.27), (12.0, 1.7), (23.19, 1.90), (35.36, 1.71), (41.0, 1.73))
    design = CTEDesign(beams=2, width_mm=10.0, thickness_mm=4.0, control_points=points, **RINGS)
    with pytest.raises(DesignError, match="beam 0 leaves the inner ring .* deg off radial"):
        cte_outline(design)


def test_thin_walls_are_printability_problems_naming_the_limit_and_place(abs_study):
    # 2.6 mm holes in the 3.5 mm hub wall leave 0.45 mm on either side
    bolts = BoltCircle(count=4, diameter_mm=2.6, angle_rad=1.27 + math.pi / 4)
    result = export_study(abs_study.replace_export(inner_bolts=bolts))
    assert not result.printable
    assert "below print.min_wall_mm = 0.8 mm" in result.problems[0] and "hub" in result.problems[0]
    assert result.features.wall.size_mm == pytest.approx(0.45, abs=0.05 + PROBE_SPACING_MM)


def test_measured_walls_and_gaps_of_the_shipped_studies(abs_study, tpu_study):
    abs_result = export_study(abs_study)
    tol = abs_study.export.tolerance_mm
    # ABS: the beams are the thinnest walls, H = 1.014 mm
    assert abs_result.features.wall.size_mm == pytest.approx(1.014, abs=tol)
    assert "beam" in abs_result.features.wall.where and abs_result.printable
    tpu_result = export_study(tpu_study)
    # TPU: the hub wall R1 - R_in = 3.5 mm (inscribed polygons: up to tol thinner); the fold of the
    # Table 2 bend leaves a slit narrower than the nozzle inside it
    assert tpu_result.features.wall.size_mm == pytest.approx(3.5, abs=tol + 0.01)
    assert "notch of beam" in tpu_result.features.gap.where
    assert tpu_result.features.gap.size_mm < tpu_study.cte.print_limits.min_gap_mm
    assert not tpu_result.printable and "print.min_gap_mm" in tpu_result.problems[0]


def test_feature_measure_on_known_shapes(abs_study):
    """Two squares 0.3 mm apart, one 5 x 0.6 mm bar: gap 0.3 mm, wall 0.6 mm."""
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    bar = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 0.6], [0.0, 0.6]]) + [0.0, 2.3]
    sizes = measure_features([square, bar], abs_study.cte)
    assert sizes.gap.size_mm == pytest.approx(0.3, abs=1e-9)
    assert sizes.wall.size_mm == pytest.approx(0.6, abs=1e-9)


def test_file_formats_read_back(abs_study):
    result = export_study(abs_study)
    contours = result.solid.outline.contours
    stl = result.stl()
    assert len(stl) == 84 + 50 * result.solid.triangles  # binary STL: header, count, 50 bytes each
    scene = trimesh.load(io.BytesIO(result.threemf()), file_type="3mf")
    assert scene.volume == pytest.approx(result.solid.volume_mm3, rel=1e-6)
    import ezdxf

    document = ezdxf.read(io.StringIO(result.outline(".dxf").decode()))
    polylines = document.modelspace().query("LWPOLYLINE")
    circles = document.modelspace().query("CIRCLE")  # outer ring and bore
    assert len(polylines) + len(circles) == len(contours) and len(circles) == 2
    assert all(p.closed for p in polylines)
    assert document.header["$INSUNITS"] == 4  # millimetres
    svg = ElementTree.fromstring(result.outline(".svg"))
    path = svg.find("{http://www.w3.org/2000/svg}path")
    assert path.get("fill-rule") == "evenodd" and path.get("d").count("Z") == len(contours)
    assert svg.get("width") == f"{92.0 + 2.0:.4f}mm"


def test_centre_line_polyline_meets_its_chordal_tolerance(tpu_study):
    line = tpu_study.cte.centerline
    for tolerance in (0.025, 0.005):
        polyline = line.point(line.chordal_parameters(tolerance))
        dense = line.point(np.linspace(0, line.parameter_length, 4000))
        segments = np.stack((polyline[:-1], polyline[1:]), axis=1)
        assert boundary_distance(dense, segments).max() <= tolerance


def test_the_default_root_fillet_is_half_the_thickness_within_the_nozzle_and_the_ring_wall(abs_study, tpu_study):
    assert abs_study.export.root_fillet_mm is None
    assert abs_study.root_fillet_mm == pytest.approx(0.5 * abs_study.cte.thickness_mm)
    # TPU: 0.5 H = 2.175 mm is capped at half the 3.5 mm hub wall
    assert tpu_study.root_fillet_mm == pytest.approx(1.75)
    assert tpu_study.replace_export(root_fillet_mm=0.3).root_fillet_mm == pytest.approx(0.3)
    coarse_nozzle = abs_study.replace_cte(print_limits=PrintLimits(nozzle_mm=0.8))
    assert coarse_nozzle.root_fillet_mm == pytest.approx(0.8)
    summary = export_study(abs_study).summary()
    assert summary["root_fillet_mm"] == pytest.approx(0.507) and summary["fillet_area_mm2"] > 0


@pytest.mark.parametrize("name", ["elbow_abs", "elbow_tpu"])
def test_3mf_passes_the_strict_lib3mf_reader_with_the_same_mesh(request, name):
    """lib3mf (the 3MF consortium's reader) in strict mode: no warning, unit mm, one manifold mesh
    object with the exported triangles and the solid's volume, named after the study, its base
    material the study's."""
    import lib3mf

    result = export_study(request.getfixturevalue(f"{name[6:]}_study"))
    model = lib3mf.get_wrapper().CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    reader.ReadFromBuffer(result.threemf())
    assert reader.GetWarningCount() == 0
    assert model.GetUnit() == lib3mf.ModelUnit.MilliMeter
    objects = model.GetMeshObjects()
    assert objects.Count() == 1 and objects.MoveNext()
    mesh_object = objects.GetCurrentMeshObject()
    study = result.study
    assert mesh_object.GetName() == study.name
    group_id, property_id, has_property = mesh_object.GetObjectLevelProperty()
    assert has_property
    group = model.GetBaseMaterialGroupByID(group_id)
    assert group.GetCount() == 1 and group.GetName(property_id) == study.material.name
    assert mesh_object.IsManifoldAndOriented()
    assert mesh_object.GetTriangleCount() == result.solid.triangles
    vertices = np.array([vertex.Coordinates[:] for vertex in mesh_object.GetVertices()])
    faces = np.array([triangle.Indices[:] for triangle in mesh_object.GetTriangleIndices()])
    read_back = trimesh.Trimesh(vertices, faces, process=False)
    assert read_back.volume == pytest.approx(result.solid.volume_mm3, rel=1e-7)
    assert np.allclose(read_back.bounds, result.solid.mesh.bounds, atol=1e-6)


def dxf_region_area(document) -> float:
    """Signed area (mm^2) of the DXF outline: circles, and closed polylines with their bulge arcs."""
    total = 0.0
    for entity in document.modelspace():
        if entity.dxftype() == "CIRCLE":
            # a circle is the outer boundary when it is the largest, else a hole
            sign = 1.0 if entity.dxf.radius == max(c.dxf.radius for c in document.modelspace().query("CIRCLE")) else -1.0
            total += sign * math.pi * entity.dxf.radius**2
            continue
        points = np.array([p[:2] for p in entity.get_points("xyb")])
        bulges = np.array([p[2] for p in entity.get_points("xyb")])
        x, y = points[:, 0], points[:, 1]
        total += 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        chord = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
        angle = 4 * np.arctan(bulges)
        with np.errstate(divide="ignore", invalid="ignore"):
            radius = np.where(bulges != 0, chord / (2 * np.abs(np.sin(angle / 2))), 0.0)
        total += float(np.sum(0.5 * radius**2 * (angle - np.sin(angle))))
    return total


def test_dxf_writes_rings_bore_and_bolts_as_true_circles_and_arcs(abs_study):
    """Whole circles are CIRCLEs; the windows' runs along the rings are one bulge arc each, of the
    ring radius; the region they bound is the exact one to far below the polygon's error."""
    import ezdxf

    design = abs_study.cte
    # sharp roots: the fillets are polygons in the DXF too, only circles and ring runs become arcs
    study = abs_study.replace_export(root_fillet_mm=0.0,
                                     outer_bolts=BoltCircle(count=6, diameter_mm=2.0, angle_rad=math.radians(30)))
    result = export_study(study)
    document = ezdxf.read(io.StringIO(result.outline(".dxf").decode()))
    space = document.modelspace()
    radii = sorted(round(c.dxf.radius, 12) for c in space.query("CIRCLE"))
    assert radii == [1.0] * 6 + [design.bore_radius_mm, design.outer_ring_radius_mm]
    windows = space.query("LWPOLYLINE")
    assert len(windows) == design.beams and all(w.closed for w in windows)
    for window in windows:
        points = list(window.get_points("xyb"))
        arcs = [(points[k], points[(k + 1) % len(points)]) for k in range(len(points)) if points[k][2]]
        radius = [math.dist(a[:2], b[:2]) / (2 * abs(math.sin(2 * math.atan(a[2])))) for a, b in arcs]
        assert sorted(radius) == pytest.approx([design.inner_ring_radius_mm, design.outer_ring_inner_radius_mm],
                                               rel=1e-9)
    exact = export_study(study.replace_export(tolerance_mm=0.001)).solid.outline.area_mm2
    polygon_error = abs(result.solid.outline.area_mm2 - exact)
    assert abs(dxf_region_area(document) - exact) < polygon_error / 5


@pytest.mark.parametrize("name", ["elbow_abs", "elbow_tpu", "elbow_tpu_printable"])
def test_the_verdict_only_printability_search_judges_as_the_full_one(name):
    from ctedesign.geometry.printability import check_printability

    study = load_study(STUDIES / f"{name}.toml")
    for thickness in (study.cte.thickness_mm, 0.8 * study.cte.thickness_mm):
        candidate = study.replace_cte(thickness_mm=thickness)
        full = check_printability(candidate.cte, candidate.export)
        quick = check_printability(candidate.cte, candidate.export, sizes=False)
        assert quick.problems == full.problems
        assert quick.margin(candidate.cte) == pytest.approx(full.margin(candidate.cte), abs=1e-12)


@pytest.mark.parametrize("name, thickness", [("elbow_abs", 0.9), ("elbow_tpu", 1.2), ("elbow_tpu_printable", 0.9)])
def test_on_thin_designs_the_narrowest_gap_is_a_gap_not_the_beam(request, name, thickness):
    """On thin beams the probes on a root fillet face the beam's other face with normals that turn:
    that pair (about H, its midpoint on the centre line) was reported as the narrowest gap. A gap's
    midpoint lies in the void, off every beam (farther than H/2 from each centre line), and the
    thinnest wall is the beam, H."""
    from matplotlib.path import Path as PolygonPath

    from ctedesign.geometry.printability import _beam_samples

    study = load_study(STUDIES / f"{name}.toml").replace_cte(thickness_mm=thickness)
    result = export_study(study)
    gap, wall = result.features.gap, result.features.wall
    contours = result.solid.outline.contours
    middle = np.array([gap.point_mm])
    assert sum(PolygonPath(c).contains_points(middle)[0] for c in contours) % 2 == 0  # in the void
    lines, _ = _beam_samples(study.cte)
    assert min(np.linalg.norm(line - middle, axis=1).min() for line in lines) > thickness / 2
    assert "between s = 0.9 and 0.9" not in gap.where
    assert wall.size_mm == pytest.approx(thickness, abs=0.01)


@pytest.mark.parametrize("thickness, printable", [(0.80105, False), (0.8012, False), (0.803, True)])
def test_a_wall_within_the_measurement_allowance_of_the_limit_does_not_pass(abs_study, thickness, printable):
    """The probes overstate a wall of 0.8 mm by up to 0.1^2 / (8 * 0.8) = 1.6 um: a beam of H 0.80105
    mm (wall measured 0.8010 mm) passed by micrometres, and now fails with the reason; 3 um above the
    limit passes. The verdict is export's (and the optimizer's margin agrees with it)."""
    from ctedesign.geometry.printability import measurement_allowance_mm

    result = export_study(abs_study.replace_cte(thickness_mm=thickness))
    wall = result.features.wall
    assert wall.size_mm == pytest.approx(thickness, abs=1e-4)
    assert measurement_allowance_mm(0.8) == pytest.approx(PROBE_SPACING_MM**2 / 6.4)
    assert result.printable is printable
    design = result.study.cte
    from ctedesign.geometry.printability import check_printability

    assert (check_printability(design, result.study.export).margin(design) >= 0) is printable
    if not printable:
        assert result.problems[0].startswith(f"wall of {wall.size_mm:.5f} mm at beam ")
        assert result.problems[0].endswith("is below print.min_wall_mm = 0.8 mm by less than the measurement's 1.6 um")
