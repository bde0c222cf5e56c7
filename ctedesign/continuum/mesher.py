"""Triangle meshes of planar outlines with gmsh.

The outline is a list of closed polygons (mm, solid on the left: counter-clockwise outer boundary,
clockwise holes), as :class:`ctedesign.geometry.outline.CTEOutline` gives them. The element size is
``fine_mm`` within ``band_mm`` of the given refinement points (the beam centre lines) and grows
linearly to ``coarse_mm`` over another ``band_mm``.
"""

from dataclasses import dataclass

import numpy as np

from ..processes import signal_handlers_kept
from ..errors import DesignError, MissingDependencyError, SolverError

#: polygon vertices closer than this are merged before meshing (mm)
VERTEX_MERGE_MM = 1e-6

#: system libraries the gmsh wheel links against and the Debian packages that provide them
GMSH_SYSTEM_LIBRARIES = {
    "libGLU.so.1": "libglu1-mesa",
    "libGL.so.1": "libgl1",
    "libX11.so.6": "libx11-6",
    "libXrender.so.1": "libxrender1",
    "libXcursor.so.1": "libxcursor1",
    "libXfixes.so.3": "libxfixes3",
    "libXext.so.6": "libxext6",
    "libXft.so.2": "libxft2",
    "libfontconfig.so.1": "libfontconfig1",
    "libXinerama.so.1": "libxinerama1",
    "libgomp.so.1": "libgomp1",
}


def _import_gmsh():
    """The gmsh module; a system library it cannot load is a :class:`MissingDependencyError`
    naming every missing library and its Debian package."""
    try:
        import gmsh
    except OSError as error:
        import ctypes

        missing = []
        for library, package in GMSH_SYSTEM_LIBRARIES.items():
            try:
                ctypes.CDLL(library)
            except OSError:
                missing.append((library, package))
        if not missing:  # a library not in the list: name what the loader said
            raise MissingDependencyError(f"gmsh (the continuum mesher) cannot load: {error}") from None
        raise MissingDependencyError(
            "gmsh (the continuum mesher) needs system libraries that are missing: "
            + ", ".join(library for library, _ in missing)
            + " (Debian/Ubuntu: apt-get install " + " ".join(sorted({p for _, p in missing})) + ")"
        ) from None
    return gmsh


@dataclass(frozen=True)
class MeshSize:
    """Target element sizes (mm)."""

    fine_mm: float
    coarse_mm: float
    band_mm: float

    def __post_init__(self):
        for name in ("fine_mm", "coarse_mm", "band_mm"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise DesignError(f"mesh size {name} must be positive, got {value} mm")
        if self.coarse_mm < self.fine_mm:
            raise DesignError(f"mesh size coarse_mm ({self.coarse_mm} mm) must be >= fine_mm ({self.fine_mm} mm)")


def mesh_polygons(contours: list[np.ndarray], size: MeshSize, refine_points: np.ndarray | None = None):
    """Linear triangles of the region bounded by ``contours``: (points (n, 2) mm, triangles (m, 3))."""
    gmsh = _import_gmsh()

    if not contours:
        raise DesignError("the outline has no contour to mesh")
    with signal_handlers_kept():  # gmsh resets SIGTERM and SIGHUP; interruptible=False keeps Ctrl-C
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 0)
        gmsh.model.add("outline")
        geo = gmsh.model.geo
        loops, areas = [], []
        for contour in contours:
            contour = _clean(np.asarray(contour, dtype=float))
            tags = [geo.addPoint(x, y, 0.0) for x, y in contour]
            lines = [geo.addLine(tags[i], tags[(i + 1) % len(tags)]) for i in range(len(tags))]
            loops.append(geo.addCurveLoop(lines))
            areas.append(_signed_area(contour))
        outer = [loop for loop, area in zip(loops, areas) if area > 0]
        holes = [loop for loop, area in zip(loops, areas) if area <= 0]
        if len(outer) != 1:
            raise DesignError(f"the outline must be one connected region, found {len(outer)} outer contours")
        geo.addPlaneSurface(outer + holes)
        field = gmsh.model.mesh.field
        if refine_points is not None and len(refine_points):
            seeds = [geo.addPoint(x, y, 0.0) for x, y in refine_points]
            geo.synchronize()
            distance = field.add("Distance")
            field.setNumbers(distance, "PointsList", seeds)
            threshold = field.add("Threshold")
            field.setNumber(threshold, "InField", distance)
            field.setNumber(threshold, "SizeMin", size.fine_mm)
            field.setNumber(threshold, "SizeMax", size.coarse_mm)
            field.setNumber(threshold, "DistMin", size.band_mm)
            field.setNumber(threshold, "DistMax", 2 * size.band_mm)
            field.setAsBackgroundMesh(threshold)
        else:
            geo.synchronize()
            gmsh.option.setNumber("Mesh.MeshSizeMin", size.fine_mm)
            gmsh.option.setNumber("Mesh.MeshSizeMax", size.fine_mm)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
        gmsh.model.mesh.generate(2)
        node_tags, coordinates, _ = gmsh.model.mesh.getNodes()
        element_types, _, element_nodes = gmsh.model.mesh.getElements(dim=2)
    except Exception as error:  # gmsh raises bare Exceptions with its log message
        if isinstance(error, DesignError):
            raise
        raise SolverError(f"gmsh could not mesh the outline: {error}") from None
    finally:
        gmsh.finalize()
    triangles = [nodes for kind, nodes in zip(element_types, element_nodes) if kind == 2]
    if not triangles:
        raise SolverError("gmsh produced no triangles for the outline")
    index = np.full(int(node_tags.max()) + 1, -1)
    index[node_tags.astype(int)] = np.arange(len(node_tags))
    points = coordinates.reshape(-1, 3)[:, :2]
    cells = index[np.concatenate(triangles).astype(int).reshape(-1, 3)]
    used = np.unique(cells)
    renumber = np.full(len(points), -1)
    renumber[used] = np.arange(len(used))
    return points[used], renumber[cells]


def _clean(contour: np.ndarray) -> np.ndarray:
    keep = np.linalg.norm(contour - np.roll(contour, -1, axis=0), axis=1) > VERTEX_MERGE_MM
    contour = contour[keep]
    if len(contour) < 3:
        raise DesignError("an outline contour has fewer than 3 distinct vertices")
    return contour


def _signed_area(contour: np.ndarray) -> float:
    x, y = contour[:, 0], contour[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
