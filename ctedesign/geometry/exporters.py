"""File formats of the printable CTE. Pure functions returning bytes; writing is the caller's job
(see :func:`ctedesign.fileio.write_atomic`). Coordinates in mm."""

import io
import math
import zipfile
from xml.sax.saxutils import quoteattr

import numpy as np

#: 3MF core namespace; the model XML declares it once, on <model>, and nothing else
THREEMF_CORE_NS = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
_THREEMF_CONTENT_TYPES = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
    '<Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
    '<Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>'
    "</Types>\n"
)
_THREEMF_RELS = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">'
    '<Relationship Target="/3D/3dmodel.model" Id="rel0" '
    'Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>'
    "</Relationships>\n"
)


#: the 80-byte header of a binary STL (must not begin with "solid", the ASCII format's keyword)
STL_HEADER = b"ctedesign binary STL, mm".ljust(80, b" ")


def stl_bytes(mesh) -> bytes:
    """Binary STL of ``mesh`` (a :class:`ctedesign.geometry.solid.TriangleMesh`): header, count,
    then per triangle its unit normal, three vertices (float32) and a zero attribute."""
    record = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])
    data = np.zeros(len(mesh.faces), dtype=record)
    data["normal"] = mesh.face_normals
    data["vertices"] = mesh.vertices[mesh.faces]
    return STL_HEADER + np.uint32(len(mesh.faces)).tobytes() + data.tobytes()


#: display colour of the 3MF base material (sRGB with alpha): a neutral grey, the slicer's to change
THREEMF_DISPLAY_COLOR = "#808080FF"


def threemf_bytes(mesh, name: str = "CTE", material: str | None = None) -> bytes:
    """3MF package of ``mesh`` (a :class:`ctedesign.geometry.solid.TriangleMesh`): one mesh object
    called ``name`` and one build item, unit millimetre, core specification only (accepted by
    lib3mf's strict reader); ``material`` (e.g. "ABS") is the object's base material. Coordinates
    with 9 significant digits, so the file keeps the mesh to about 1e-7 mm."""
    vertices = "".join(f'<vertex x="{x:.9g}" y="{y:.9g}" z="{z:.9g}"/>' for x, y, z in mesh.vertices)
    triangles = "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in mesh.faces)
    materials, properties = "", ""
    if material is not None:
        materials = (f'<basematerials id="1"><base name={quoteattr(material)} '
                     f'displaycolor="{THREEMF_DISPLAY_COLOR}"/></basematerials>')
        properties = ' pid="1" pindex="0"'
    model = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<model unit="millimeter" xml:lang="en-US" xmlns="{THREEMF_CORE_NS}">'
        f'<resources>{materials}<object id="2" type="model" name={quoteattr(name)}{properties}><mesh>'
        f"<vertices>{vertices}</vertices><triangles>{triangles}</triangles>"
        '</mesh></object></resources><build><item objectid="2"/></build></model>\n'
    )
    stream = io.BytesIO()
    with zipfile.ZipFile(stream, "w", zipfile.ZIP_DEFLATED) as package:
        package.writestr("[Content_Types].xml", _THREEMF_CONTENT_TYPES)
        package.writestr("_rels/.rels", _THREEMF_RELS)
        package.writestr("3D/3dmodel.model", model)
    return stream.getvalue()


def dxf_bytes(contours: list[np.ndarray], circles=(), tolerance_mm: float = 0.05) -> bytes:
    """DXF (R2010, units mm) of the outline on layer OUTLINE: a CIRCLE for a contour that is one of
    ``circles`` ((x_mm, y_mm, radius_mm), the exact circles whose polygons have vertices on them,
    ``tolerance_mm`` their chordal tolerance), otherwise a closed LWPOLYLINE whose runs along such a
    circle are written as arcs (bulges)."""
    import ezdxf

    document = ezdxf.new("R2010", units=ezdxf.units.MM)
    document.layers.add("OUTLINE")
    space = document.modelspace()
    attributes = {"layer": "OUTLINE"}
    for contour in contours:
        whole = next((c for c in circles if _on_circle(contour, c).all()), None)
        if whole is not None:
            space.add_circle(whole[:2], whole[2], dxfattribs=attributes)
        else:
            space.add_lwpolyline(_bulged(contour, circles, tolerance_mm), format="xyb", close=True,
                                 dxfattribs=attributes)
    stream = io.StringIO()
    document.write(stream)
    return stream.getvalue().encode("utf-8")


#: a vertex lies on a circle when its distance from it is below this share of the radius
ON_CIRCLE_RELATIVE = 1e-7


def _on_circle(points: np.ndarray, circle) -> np.ndarray:
    x, y, radius = circle
    return np.abs(np.hypot(points[:, 0] - x, points[:, 1] - y) - radius) <= ON_CIRCLE_RELATIVE * max(radius, 1.0)


def _bulged(contour: np.ndarray, circles, tolerance_mm: float) -> list[tuple[float, float, float]]:
    """(x, y, bulge) vertices: a segment whose ends lie on the same circle and whose chord is no
    longer than that circle's polygon chord becomes an arc; consecutive arcs merge into one."""
    from .outline import circle_segments

    count = len(contour)
    arc_of = [None] * count  # circle index of the segment from vertex i to i + 1
    angle_of = np.zeros(count)
    for k, circle in enumerate(circles):
        on = _on_circle(contour, circle)
        x, y, radius = circle
        longest = 2.0 * math.pi / circle_segments(radius, tolerance_mm) * (1 + 1e-6)
        polar = np.arctan2(contour[:, 1] - y, contour[:, 0] - x)
        for i in np.flatnonzero(on & np.roll(on, -1)):
            step = (polar[(i + 1) % count] - polar[i] + math.pi) % (2 * math.pi) - math.pi
            if arc_of[i] is None and 0 < abs(step) <= longest:
                arc_of[i], angle_of[i] = k, step
    if all(a is not None for a in arc_of):  # one circle all round, handled by the caller
        arc_of[0] = None
    start = next(i for i in range(count) if arc_of[i] is None or arc_of[i - 1] != arc_of[i])
    vertices = []
    i = start
    while True:
        angle, j = 0.0, i
        if arc_of[i] is not None:  # merge the run of arcs on the same circle
            while True:
                angle += angle_of[j]
                j = (j + 1) % count
                if j == start or arc_of[j] != arc_of[i]:
                    break
        else:
            j = (i + 1) % count
        vertices.append((float(contour[i, 0]), float(contour[i, 1]), math.tan(angle / 4.0)))
        i = j
        if i == start:
            return vertices


def svg_bytes(contours: list[np.ndarray]) -> bytes:
    """SVG of the outline: one even-odd filled path, 1 user unit = 1 mm, y pointing up as in the
    design (the drawing is flipped into SVG's y-down frame)."""
    points = np.vstack(contours)
    low, high = points.min(axis=0), points.max(axis=0)
    margin = 1.0
    width, height = high - low + 2 * margin
    paths = []
    for contour in contours:
        x = contour[:, 0] - low[0] + margin
        y = high[1] - contour[:, 1] + margin
        paths.append("M " + " L ".join(f"{a:.5f},{b:.5f}" for a, b in zip(x, y)) + " Z")
    text = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.4f}mm" height="{height:.4f}mm" '
        f'viewBox="0 0 {width:.4f} {height:.4f}">\n'
        f'<path fill="#888" fill-rule="evenodd" stroke="black" stroke-width="0.05" d="{" ".join(paths)}"/>\n'
        "</svg>\n"
    )
    return text.encode("utf-8")


#: outline formats by file suffix
OUTLINE_FORMATS = {".dxf": dxf_bytes, ".svg": svg_bytes}
