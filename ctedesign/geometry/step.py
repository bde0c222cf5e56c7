"""The exact CTE solid for CAD, as STEP, through OpenCascade (the optional ``[cad]`` extra: OCP).

The same part as the printable mesh (:mod:`.outline`), built from exact curves instead of polygons:
each beam is the set of points within H/2 of its centre line, the natural cubic spline written as
an exact B-spline (extended straight along its end tangents into the rings, as in the outline),
offset by H/2 with round joins (OpenCascade's planar wire offset); rings, bore and bolt holes are
true circles; root fillets are circular arcs of ``root_fillet_mm`` tangent to beam and ring; keyway
and protrusions are rectangles. The face is extruded by the width B along +z. Lengths mm.
"""

import math
import os
import tempfile

import numpy as np

from ..errors import DesignError, MissingDependencyError
from ..processes import signals_deferred
from .cte import CTEDesign
from .outline import (ROOT_FILLET_REACH, OutlineOptions, root_fillet_radius_mm, _bolt_centers, _check_options_fit, _inner_bolt_radius, _outer_bolt_radius,
                      _beam_path)

#: the pip extra that provides OCP
CAD_EXTRA = "cad"
#: B-spline knot removal tolerance (mm): the spline is C2, so its Bezier form reduces exactly
KNOT_TOLERANCE_MM = 1e-9
#: largest distance (mm) of the written B-spline from the exact H/2 offset of the centre line
OFFSET_TOLERANCE_MM = 1e-6
#: vertex tolerance (mm) where the written curves meet
VERTEX_TOLERANCE_MM = 1e-5


def require_ocp():
    """Raise :class:`MissingDependencyError` naming the extra unless OCP imports. The import (seconds
    of native code loading every OpenCascade module) runs with the stop signals held back: one that
    arrives meanwhile is delivered after it, never lost or taken for a missing OpenCascade."""
    try:
        with signals_deferred():
            import OCP  # noqa: F401 (the check is the import)
    except ImportError:
        raise MissingDependencyError(
            f"STEP export needs OpenCascade (OCP): pip install 'ctedesign[{CAD_EXTRA}]'") from None


def _pnt(x, y):
    from OCP.gp import gp_Pnt

    return gp_Pnt(float(x), float(y), 0.0)


def centerline_bspline(design: CTEDesign, angle_rad: float):
    """The beam's natural cubic spline, turned by ``angle_rad``, as an exact Geom_BSplineCurve
    (each cubic piece in Bezier form, interior knots reduced to the spline's C2 continuity)."""
    from OCP.collections import Array1_double, Array1_gp_Pnt, Array1_int
    from OCP.Geom import Geom_BSplineCurve

    line = design.centerline
    knots = line.knots
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    turn = np.array([[c, -s], [s, c]])
    spline = line.spline
    poles = []
    for k in range(len(knots) - 1):
        u0, u1 = knots[k], knots[k + 1]
        h = u1 - u0
        p0, p3 = spline(u0), spline(u1)
        d0, d1 = spline(u0, 1), spline(u1, 1)
        piece = [p0, p0 + h * d0 / 3.0, p3 - h * d1 / 3.0, p3]
        poles.extend(piece if k == 0 else piece[1:])
    poles = np.asarray(poles) @ turn.T
    pole_array = Array1_gp_Pnt(1, len(poles))
    for i, (x, y) in enumerate(poles, start=1):
        pole_array.SetValue(i, _pnt(x, y))
    knot_array = Array1_double(1, len(knots))
    mult_array = Array1_int(1, len(knots))
    for i, u in enumerate(knots, start=1):
        knot_array.SetValue(i, float(u))
        mult_array.SetValue(i, 4 if i in (1, len(knots)) else 3)
    curve = Geom_BSplineCurve(pole_array, knot_array, mult_array, 3)
    for i in range(2, len(knots)):
        if not curve.RemoveKnot(i, 1, KNOT_TOLERANCE_MM):
            raise DesignError(f"cte.control_points: the centre line is not C2 at knot {i - 1}")
    return curve


def _wire(edges):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeWire

    maker = BRepBuilderAPI_MakeWire()
    for edge in edges:
        maker.Add(edge)
    return maker.Wire()


def _circle_face(radius_mm: float, center=(0.0, 0.0)):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace
    from OCP.gp import gp_Ax2, gp_Circ, gp_Dir

    circle = gp_Circ(gp_Ax2(_pnt(*center), gp_Dir(0, 0, 1)), float(radius_mm))
    return BRepBuilderAPI_MakeFace(_wire([BRepBuilderAPI_MakeEdge(circle).Edge()])).Face()


def _polygon_face(corners):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakePolygon

    polygon = BRepBuilderAPI_MakePolygon()
    for x, y in corners:
        polygon.Add(_pnt(x, y))
    polygon.Close()
    return BRepBuilderAPI_MakeFace(polygon.Wire()).Face()


def _rectangle_face(x0_mm, x1_mm, width_mm, angle_rad):
    w = width_mm / 2.0
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    corners = [(x0_mm, -w), (x1_mm, -w), (x1_mm, w), (x0_mm, w)]
    return _polygon_face([(c * x - s * y, s * x + c * y) for x, y in corners])


def side_ranges(design: CTEDesign, sign: int) -> list[tuple[float, float]]:
    """Spline parameter ranges (mm) whose offset by ``sign * H/2`` (+1: to the left of the
    direction of travel) bounds the beam: the whole spline, less each swallowtail loop that the
    offset makes where it bends tighter than H/2 towards that side, cut at the offset's own
    crossing (found on a dense polyline, refined by Newton to round-off)."""
    line = design.centerline
    half = design.thickness_mm / 2.0
    length = line.parameter_length
    u = np.linspace(0.0, length, 4001)
    tight = sign * line.curvature(u) * half > 1.0
    ranges, start = [], 0.0
    k = 0
    while k < len(u):
        if not tight[k]:
            k += 1
            continue
        end = k
        while end + 1 < len(u) and tight[end + 1]:
            end += 1
        u1, u2 = _offset_crossing(line, sign * half, u[k], u[end])
        ranges.append((start, u1))
        start, k = u2, end + 1
    ranges.append((start, length))
    return ranges


def _offset_point(line, distance_mm, u):
    tangent = line.tangent(u)
    return line.point(u) + distance_mm * np.stack((-tangent[..., 1], tangent[..., 0]), axis=-1)


def _offset_crossing(line, distance_mm: float, low: float, high: float) -> tuple[float, float]:
    """Parameters u1 < low and u2 > high where the offset curve crosses itself around the loop
    it makes between ``low`` and ``high``."""
    reach = 4.0 * abs(distance_mm) + (high - low)
    before = np.linspace(max(low - reach, 0.0), low, 801)
    after = np.linspace(high, min(high + reach, line.parameter_length), 801)
    a, b = _offset_point(line, distance_mm, before), _offset_point(line, distance_mm, after)
    best = None
    for i in range(len(a) - 1):  # segment i of the part before against every segment after
        p, r = a[i], a[i + 1] - a[i]
        q, t = b[:-1], b[1:] - b[:-1]
        denominator = r[0] * t[:, 1] - r[1] * t[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            along_r = ((q[:, 0] - p[0]) * t[:, 1] - (q[:, 1] - p[1]) * t[:, 0]) / denominator
            along_t = ((q[:, 0] - p[0]) * r[1] - (q[:, 1] - p[1]) * r[0]) / denominator
        hits = np.flatnonzero((along_r >= 0) & (along_r <= 1) & (along_t >= 0) & (along_t <= 1))
        if len(hits):
            j = hits[0]
            best = (before[i] + along_r[j] * (before[i + 1] - before[i]), after[j] + along_t[j] * (after[j + 1] - after[j]))
    if best is None:
        raise DesignError("STEP: the offset of a tight bend does not cross itself; the beam overlaps its neighbours")
    u1, u2 = best
    for _ in range(20):  # Newton on o(u1) - o(u2) = 0, o'(u) = |p'| (1 - d k) t
        residual = _offset_point(line, distance_mm, u1) - _offset_point(line, distance_mm, u2)
        columns = []
        for value, factor in ((u1, 1.0), (u2, -1.0)):
            speed = np.linalg.norm(line.spline(value, 1))
            columns.append(factor * speed * (1.0 - distance_mm * line.curvature(value)) * line.tangent(value))
        step = np.linalg.solve(np.column_stack(columns), -residual)
        u1, u2 = u1 + step[0], u2 + step[1]
        if np.abs(step).max() < 1e-13:
            break
    return float(u1), float(u2)


def _bspline_offset(curve, distance_mm: float, u0: float, u1: float):
    """The offset of ``curve`` by ``distance_mm`` (left of the direction of travel in the x-y plane)
    between parameters ``u0`` and ``u1``, as a B-spline within OFFSET_TOLERANCE_MM of the exact
    offset curve (OpenCascade's STEP writer does not write offset curves)."""
    from OCP.Geom import Geom_OffsetCurve, Geom_TrimmedCurve
    from OCP.GeomAbs import GeomAbs_C2
    from OCP.GeomConvert import GeomConvert_ApproxCurve
    from OCP.gp import gp_Dir

    # Geom_OffsetCurve offsets along tangent x direction: with +z that is to the right
    offset = Geom_OffsetCurve(Geom_TrimmedCurve(curve, u0, u1), -distance_mm, gp_Dir(0.0, 0.0, 1.0))
    approx = GeomConvert_ApproxCurve(offset, OFFSET_TOLERANCE_MM, GeomAbs_C2, 1000, 7)
    if not approx.HasResult() or approx.MaxError() > OFFSET_TOLERANCE_MM:
        raise DesignError(f"STEP: the H/2 offset of the centre line could not be written within "
                          f"{OFFSET_TOLERANCE_MM} mm")
    return approx.Curve()


def _spans(curve) -> list:
    """``curve`` cut at its interior knots into single-span B-splines (one polynomial piece each).
    OpenCascade's volume integration (BRepGProp.VolumeProperties, CAD's mass properties) is exact
    on such edges and off by percents on one edge of many spans (1.2 % for a beam alone)."""
    spans = []
    for k in range(1, curve.NbKnots()):
        span = curve.Copy()
        span.Segment(curve.Knot(k), curve.Knot(k + 1))
        spans.append(span)
    return spans


def _loop_face(pieces, what: str):
    """Face bounded by a closed chain of pieces, each a Geom curve or a (start, end) pair of points
    for a straight edge; consecutive pieces share one vertex (gaps up to VERTEX_TOLERANCE_MM)."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeVertex

    def ends(piece):
        if isinstance(piece, tuple):
            return np.asarray(piece[0], float), np.asarray(piece[1], float)
        a, b = piece.StartPoint(), piece.EndPoint()
        return np.array([a.X(), a.Y()]), np.array([b.X(), b.Y()])

    builder = BRep_Builder()
    vertices = []
    for k, piece in enumerate(pieces):  # the vertex between piece k-1 and piece k
        point = ends(piece)[0]
        if np.linalg.norm(point - ends(pieces[k - 1])[1]) > VERTEX_TOLERANCE_MM:
            raise DesignError(f"STEP: {what}: the outline has a gap")
        vertex = BRepBuilderAPI_MakeVertex(_pnt(*point)).Vertex()
        builder.UpdateVertex(vertex, VERTEX_TOLERANCE_MM)
        vertices.append(vertex)
    edges = []
    for k, piece in enumerate(pieces):
        start, end = vertices[k], vertices[(k + 1) % len(pieces)]
        if isinstance(piece, tuple):
            edges.append(BRepBuilderAPI_MakeEdge(start, end).Edge())
        else:
            edges.append(BRepBuilderAPI_MakeEdge(piece, start, end).Edge())
    face = BRepBuilderAPI_MakeFace(_wire(edges), True)
    if not face.IsDone():
        raise DesignError(f"STEP: {what} does not bound a face")
    return face.Face()


def _beam_face(design: CTEDesign, index: int, ranges: dict):
    """Points within H/2 of beam ``index``'s centre line, extended straight into the rings: the
    face between its two offset curves, closed across both extension ends (the round end caps
    lie inside the ring material, so they change nothing)."""
    half = design.thickness_mm / 2.0
    angle = design.beam_angle(index)
    c, s = math.cos(angle), math.sin(angle)
    turn = np.array([[c, -s], [s, c]])
    path = _beam_path(design, index, 1.0)  # its extension end points
    line = design.centerline
    curve = centerline_bspline(design, angle)
    chains = {}
    for sign in (1, -1):
        first = _offset_point(line, sign * half, 0.0) @ turn.T
        last = _offset_point(line, sign * half, line.parameter_length) @ turn.T
        shift_first, shift_last = first - path.root_points[0], last - path.root_points[1]
        start, end = path.points[0] + shift_first, path.points[-1] + shift_last
        offsets = [span for u0, u1 in ranges[sign] for span in _spans(_bspline_offset(curve, sign * half, u0, u1))]
        chains[sign] = [(start, first), *offsets, (last, end)]
    # counter-clockwise: forward along the right side, back along the left
    back = [(piece[1], piece[0]) if isinstance(piece, tuple) else piece.Reversed() for piece in reversed(chains[1])]
    right = chains[-1]
    pieces = [*right, (right[-1][1], chains[1][-1][1]), *back, (chains[1][0][0], right[0][0])]
    return _loop_face(pieces, f"the H/2 offsets of beam {index}")


def _subshapes(shape, kind: str) -> list:
    """The distinct sub-shapes of ``shape`` of type ``kind`` ("WIRE", "FACE", "EDGE", "VERTEX")."""
    from OCP import TopAbs
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    cast = getattr(TopoDS, kind.capitalize())
    found = []
    explorer = TopExp_Explorer(shape, getattr(TopAbs, f"TopAbs_{kind}"))
    while explorer.More():
        item = cast(explorer.Current())
        if not any(item.IsSame(other) for other in found):
            found.append(item)
        explorer.Next()
    return found


def _boolean(operation, shape, tools):
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Common, BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse
    from OCP.collections import List_TopoDS_Shape

    maker = {"fuse": BRepAlgoAPI_Fuse, "cut": BRepAlgoAPI_Cut, "common": BRepAlgoAPI_Common}[operation]()
    arguments, tool_list = List_TopoDS_Shape(), List_TopoDS_Shape()
    arguments.Append(shape)
    for tool in tools:
        tool_list.Append(tool)
    maker.SetArguments(arguments)
    maker.SetTools(tool_list)
    maker.Build()
    if not maker.IsDone():
        raise DesignError(f"STEP: OpenCascade failed to {operation} the outline")
    return _unified(maker.Shape())


def _unified(shape):
    from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain

    unify = ShapeUpgrade_UnifySameDomain(shape, True, True, False)
    unify.Build()
    return unify.Shape()


def _single_face(shape):
    faces = _subshapes(shape, "FACE")
    if len(faces) != 1:
        raise DesignError(f"STEP: the outline falls into {len(faces)} faces, expected one")
    return faces[0]


def _offset_face(face, distance_mm: float):
    """``face`` grown (shrunk, for a negative distance) by ``distance_mm`` with round joins."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.BRepOffsetAPI import BRepOffsetAPI_MakeOffset
    from OCP.GeomAbs import GeomAbs_Arc

    offset = BRepOffsetAPI_MakeOffset(face, GeomAbs_Arc)
    offset.Perform(distance_mm)
    if not offset.IsDone():
        raise DesignError(f"STEP: OpenCascade could not offset a window by {distance_mm} mm")
    wires = _subshapes(offset.Shape(), "WIRE")
    faces = [BRepBuilderAPI_MakeFace(wire, True).Face() for wire in wires]
    return faces[0] if len(faces) == 1 else _boolean("fuse", faces[0], faces[1:])


def _root_fillets(face, design: CTEDesign, options: OutlineOptions):
    """Fillet material in the windows between the beams, as the outline makes it: what an opening
    of radius ``root_fillet_mm`` removes from each window (its corners, rounded), kept within
    H/2 + ROOT_FILLET_REACH radii of a beam's root points. Circular arcs tangent to beam and ring."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.BRepTools import BRepTools

    radius = root_fillet_radius_mm(design, options)
    outer = BRepTools.OuterWire_s(face)
    windows = []
    for wire in _subshapes(face, "WIRE"):
        if wire.IsSame(outer):
            continue
        window = BRepBuilderAPI_MakeFace(wire, True).Face()
        if _area(window) < 0:
            window = BRepBuilderAPI_MakeFace(wire.Reversed(), True).Face()
        opened = _offset_face(_offset_face(window, -radius), radius)
        windows.append(_boolean("cut", window, [opened]))
    reach = design.thickness_mm / 2.0 + ROOT_FILLET_REACH * radius
    zones = [_circle_face(reach, root) for i in range(design.beams) for root in _beam_path(design, i, 1.0).root_points]
    zone = _boolean("fuse", zones[0], zones[1:])
    return [_boolean("common", added, [zone]) for added in windows]


def _area(face) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    properties = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, properties, 1e-10)
    return properties.Mass()


def cte_face(design: CTEDesign, options: OutlineOptions | None = None):
    """The planar part (a TopoDS_Face in z = 0): rings, hub and beams with their fillets, clipped
    to the outer radius, with tabs, less bore, keyway and bolt holes."""
    require_ocp()
    options = OutlineOptions() if options is None else options
    paths = tuple(_beam_path(design, i, options.tolerance_mm / 2) for i in range(design.beams))
    _check_options_fit(design, options, paths)
    ring = _boolean("cut", _circle_face(design.outer_ring_radius_mm), [_circle_face(design.outer_ring_inner_radius_mm)])
    ranges = {sign: side_ranges(design, sign) for sign in (1, -1)}
    beams = [_beam_face(design, i, ranges) for i in range(design.beams)]
    body = _boolean("fuse", ring, [_circle_face(design.inner_ring_radius_mm), *beams])
    body = _boolean("common", body, [_circle_face(design.outer_ring_radius_mm)])
    face = _single_face(body)
    if root_fillet_radius_mm(design, options) > 0:
        face = _single_face(_boolean("fuse", face, _root_fillets(face, design, options)))
    shape = face
    if options.protrusions:
        base = 0.5 * (design.outer_ring_inner_radius_mm + design.outer_ring_radius_mm)
        top = design.outer_ring_radius_mm + options.protrusion_height_mm
        tabs = [_rectangle_face(base, top, options.protrusion_width_mm,
                                options.protrusion_angle_rad + 2.0 * math.pi * k / options.protrusions)
                for k in range(options.protrusions)]
        shape = _boolean("fuse", shape, tabs)
    cuts = [_circle_face(design.bore_radius_mm)]
    if options.keyway_width_mm > 0:
        cuts.append(_rectangle_face(0.0, design.bore_radius_mm + options.keyway_depth_mm, options.keyway_width_mm,
                                    options.keyway_angle_rad))
    for bolts, radius in ((options.inner_bolts, _inner_bolt_radius(design, options)),
                          (options.outer_bolts, _outer_bolt_radius(design, options))):
        cuts.extend(_circle_face(bolts.diameter_mm / 2.0, center) for center in _bolt_centers(bolts, radius))
    return _single_face(_boolean("cut", shape, cuts))


def cte_solid(design: CTEDesign, options: OutlineOptions | None = None):
    """The part as one OpenCascade solid: :func:`cte_face` extruded by B along +z."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Vec

    prism = BRepPrimAPI_MakePrism(cte_face(design, options), gp_Vec(0.0, 0.0, float(design.width_mm)))
    prism.Build()
    return prism.Shape()


def _silence_opencascade():
    """OpenCascade's translators print statistics to stdout; library code never prints."""
    from OCP.Message import Message, Message_Gravity

    for printer in Message.DefaultMessenger_s().Printers():
        printer.SetTraceLevel(Message_Gravity.Message_Fail)


def step_bytes(shape, name: str = "CTE") -> bytes:
    """AP214 STEP text of ``shape``, unit millimetre."""
    require_ocp()
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Interface import Interface_Static
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer

    _silence_opencascade()
    writer = STEPControl_Writer()
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    Interface_Static.SetCVal_s("write.step.product.name", name)
    if writer.Transfer(shape, STEPControl_AsIs) != IFSelect_RetDone:
        raise DesignError("STEP: OpenCascade could not translate the solid")
    descriptor, path = tempfile.mkstemp(suffix=".step")
    os.close(descriptor)
    try:
        if writer.Write(path) != IFSelect_RetDone:
            raise DesignError("STEP: OpenCascade could not write the file")
        with open(path, "rb") as handle:
            return handle.read()
    finally:
        os.unlink(path)
