"""File formats of the printable CTE. Pure functions returning bytes; writing is the caller's job
(see :func:`ctedesign.fileio.write_atomic`). Coordinates in mm."""

import io

import numpy as np
import trimesh


def stl_bytes(mesh: trimesh.Trimesh) -> bytes:
    """Binary STL of ``mesh``."""
    return trimesh.exchange.stl.export_stl(mesh)


def threemf_bytes(mesh: trimesh.Trimesh) -> bytes:
    """3MF package of ``mesh`` (units: millimetre, the 3MF default)."""
    return trimesh.exchange.threemf.export_3MF(mesh)


def dxf_bytes(contours: list[np.ndarray]) -> bytes:
    """DXF (R2010, units mm) with one closed LWPOLYLINE per contour on layer OUTLINE."""
    import ezdxf

    document = ezdxf.new("R2010", units=ezdxf.units.MM)
    document.layers.add("OUTLINE")
    space = document.modelspace()
    for contour in contours:
        space.add_lwpolyline(contour.tolist(), close=True, dxfattribs={"layer": "OUTLINE"})
    stream = io.StringIO()
    document.write(stream)
    return stream.getvalue().encode("utf-8")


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
