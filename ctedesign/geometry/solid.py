"""The printable solid: the CTE outline extruded by the beam width B, with validity checks.

A valid solid is one closed, consistently wound body whose genus is the number of holes in the
outline (bore, windows between beams, bolt holes) and whose volume is the outline area times B.
Anything else is an error that no option overrides.
"""

import math
from dataclasses import dataclass

import manifold3d
import numpy as np

from ..errors import DesignError
from .outline import CTEOutline
from .printability import describe_place

#: relative tolerance of mesh volume against outline area * B (both come from the same polygons,
#: so anything beyond round-off means a broken mesh)
VOLUME_RELATIVE_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """Vertices (n, 3) mm and triangles (m, 3) vertex indices, with the measures the solid's checks
    read (numpy only: export needs no mesh library)."""

    vertices: np.ndarray
    faces: np.ndarray

    @property
    def bounds(self) -> np.ndarray:
        """[[x, y, z] low, [x, y, z] high] (mm)."""
        return np.array([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    @property
    def volume(self) -> float:
        """Enclosed volume (mm^3) by the divergence theorem (positive for outward normals)."""
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)

    @property
    def face_normals(self) -> np.ndarray:
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        normal = np.cross(b - a, c - a)
        length = np.linalg.norm(normal, axis=1, keepdims=True)
        return np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)

    def _directed_edges(self) -> np.ndarray:
        f = self.faces
        return np.vstack((f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]))

    @property
    def euler_number(self) -> int:
        """V - E + F over the vertices the triangles use."""
        edges = np.unique(np.sort(self._directed_edges(), axis=1), axis=0)
        return int(len(np.unique(self.faces)) - len(edges) + len(self.faces))

    @property
    def is_watertight(self) -> bool:
        """Every edge shared by exactly two triangles."""
        _, counts = np.unique(np.sort(self._directed_edges(), axis=1), axis=0, return_counts=True)
        return bool(np.all(counts == 2))

    @property
    def is_winding_consistent(self) -> bool:
        """Each directed edge once, its reverse in the neighbouring triangle."""
        directed = self._directed_edges()
        unique = np.unique(directed, axis=0)
        if len(unique) != len(directed):
            return False
        reverse = {tuple(e) for e in unique[:, ::-1]}
        return all(tuple(e) in reverse for e in unique)

    @property
    def body_count(self) -> int:
        """Connected pieces of triangles sharing vertices (union-find)."""
        parent = np.arange(self.vertices.shape[0])

        def root(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for a, b in self._directed_edges()[: 2 * len(self.faces)]:
            ra, rb = root(a), root(b)
            if ra != rb:
                parent[ra] = rb
        return len({root(v) for v in np.unique(self.faces)})


@dataclass(frozen=True, eq=False)
class CTESolid:
    """Outline, its extrusion as a manifold3d Manifold and the same triangles as a TriangleMesh."""

    outline: CTEOutline
    manifold: manifold3d.Manifold
    mesh: TriangleMesh

    @property
    def volume_mm3(self) -> float:
        return float(self.mesh.volume)

    @property
    def genus(self) -> int:
        return int(round(1 - self.mesh.euler_number / 2))

    @property
    def triangles(self) -> int:
        return len(self.mesh.faces)


def extrude_outline(outline: CTEOutline) -> CTESolid:
    """Extrude ``outline`` by ``design.width_mm`` along +z; raises :class:`DesignError` unless the
    result is a valid solid of the expected topology."""
    design = outline.design
    _check_outline_topology(outline)
    solid = manifold3d.Manifold.extrude(outline.cross_section, design.width_mm)
    status = solid.status()
    if status != manifold3d.Error.NoError:
        raise DesignError(f"invalid solid: manifold3d reports {status.name}")
    raw = solid.to_mesh()
    mesh = TriangleMesh(np.asarray(raw.vert_properties, dtype=float)[:, :3], np.asarray(raw.tri_verts, dtype=np.int64))
    result = CTESolid(outline, solid, mesh)
    problems = solid_problems(mesh, outline.expected_holes, outline.area_mm2 * design.width_mm)
    if problems:
        raise DesignError(f"invalid solid: {problems[0]}")
    return result


def solid_problems(mesh: TriangleMesh, expected_genus: int, expected_volume_mm3: float) -> list[str]:
    """What makes ``mesh`` not the expected solid (empty list: it is valid)."""
    if len(mesh.faces) == 0:
        return ["the mesh is empty"]
    problems = []
    if not mesh.is_watertight:
        problems.append("the mesh is not watertight")
    if not mesh.is_winding_consistent:
        problems.append("the triangles are not consistently wound")
    bodies = mesh.body_count
    if bodies != 1:
        problems.append(f"the mesh has {bodies} separate bodies, expected one")
    genus = int(round(1 - mesh.euler_number / 2))
    if genus != expected_genus:
        problems.append(f"the mesh has genus {genus}, expected {expected_genus}")
    volume = float(mesh.volume)
    if not math.isclose(volume, expected_volume_mm3, rel_tol=VOLUME_RELATIVE_TOLERANCE):
        problems.append(f"the mesh volume {volume:.3f} mm^3 differs from outline area * B = "
                        f"{expected_volume_mm3:.3f} mm^3")
    return problems


def _check_outline_topology(outline: CTEOutline):
    """One part with the expected holes, else say where the outline went wrong."""
    design = outline.design
    parts = outline.cross_section.decompose()
    if not parts:
        raise DesignError("invalid solid: the outline is empty")
    if len(parts) > 1:
        smallest = min(parts, key=lambda part: part.area())
        low, high = np.asarray(smallest.bounds()[:2]), np.asarray(smallest.bounds()[2:])
        raise DesignError(f"invalid solid: the outline falls into {len(parts)} parts; a loose one is at "
                          f"{describe_place(0.5 * (low + high), design)}")
    holes = [c for c in outline.contours if _signed_area(c) < 0]
    expected = outline.expected_holes
    if len(holes) != expected:
        detail = ("a beam touches a ring or another beam, splitting a window" if len(holes) > expected
                  else "a window between beams or a hole is closed")
        raise DesignError(f"invalid solid: the outline has {len(holes)} holes, expected {expected} "
                          f"(bore, {design.beams} windows, bolt holes): {detail}")


def _signed_area(contour: np.ndarray) -> float:
    x, y = contour[:, 0], contour[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
