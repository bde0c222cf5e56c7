"""The exported STEP's volume by every method a CAD user meets, against the fine STL's.

Each shipped study's STEP is read back with OpenCascade (STEPControl_Reader) and its volume taken as
(1) BRepGProp.VolumeProperties at its default (Gauss) precision, what OCC-based CAD such as FreeCAD
shows as mass properties; (2) VolumeProperties adaptive at precision 1e-9; (3) the bottom face's
area (adaptive SurfaceProperties, 1e-10) times B; (4) the volume of the part meshed by BRepMesh
(0.001 mm deflection). Each is printed beside the volume of the STL at 0.005 mm chordal tolerance,
whose vertices lie on the exact curves (the reference).

Run: python benches/bench_step_volume.py [studies/elbow_abs.toml ...]
"""

import argparse
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEFAULT_STUDIES = ["elbow_abs", "elbow_tpu", "elbow_tpu_printable"]
FINE_TOLERANCE_MM = 0.005
MESH_DEFLECTION_MM = 0.001


def read_step(data: bytes):
    from OCP.STEPControl import STEPControl_Reader

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "part.step"
        path.write_bytes(data)
        reader = STEPControl_Reader()
        reader.ReadFile(str(path))
        reader.TransferRoots()
        return reader.OneShape()


def volumes(shape, width_mm: float) -> dict:
    """The shape's volume (mm^3) by the four methods of the module docstring."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepGProp import BRepGProp
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.GProp import GProp_GProps
    from OCP.GeomAbs import GeomAbs_Plane

    from ctedesign.geometry.step import _subshapes

    found = {}
    properties = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, properties)
    found["OCC default"] = properties.Mass()
    properties = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, properties, 1e-9)
    found["OCC adaptive 1e-9"] = properties.Mass()
    bottom = next(face for face in _subshapes(shape, "FACE")
                  if BRepAdaptor_Surface(face).GetType() == GeomAbs_Plane
                  and abs(BRepAdaptor_Surface(face).Plane().Location().Z()) < 1e-9
                  and abs(abs(BRepAdaptor_Surface(face).Plane().Axis().Direction().Z()) - 1) < 1e-12)
    properties = GProp_GProps()
    BRepGProp.SurfaceProperties_s(bottom, properties, 1e-10)
    found["bottom area x B"] = properties.Mass() * width_mm
    BRepMesh_IncrementalMesh(shape, MESH_DEFLECTION_MM, False, 0.05, True)
    found["BRepMesh"] = _meshed_volume_mm3(shape)
    return found


def _meshed_volume_mm3(shape) -> float:
    """Volume enclosed by the faces' triangulations (divergence theorem, face orientation kept)."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_REVERSED
    from OCP.TopLoc import TopLoc_Location

    from ctedesign.geometry.step import _subshapes

    total = 0.0
    for face in _subshapes(shape, "FACE"):
        location = TopLoc_Location()
        triangulation = BRep_Tool.Triangulation_s(face, location)
        transform = location.Transformation()
        nodes = [triangulation.Node(i).Transformed(transform) for i in range(1, triangulation.NbNodes() + 1)]
        sign = -1.0 if face.Orientation() == TopAbs_REVERSED else 1.0
        for k in range(1, triangulation.NbTriangles() + 1):
            a, b, c = (nodes[i - 1] for i in triangulation.Triangle(k).Get())
            total += sign * (a.X() * (b.Y() * c.Z() - b.Z() * c.Y()) - a.Y() * (b.X() * c.Z() - b.Z() * c.X())
                             + a.Z() * (b.X() * c.Y() - b.Y() * c.X())) / 6.0
    return total


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("studies", nargs="*", default=[str(REPO / "studies" / f"{n}.toml") for n in DEFAULT_STUDIES])
    arguments = parser.parse_args()
    from ctedesign.spring.export import export_study
    from ctedesign.study.cte import load_study

    print(f"{'study':<22} {'method':<20} {'volume mm^3':>14} {'vs STL':>10}")
    for name in arguments.studies:
        study = load_study(name)
        reference = export_study(study.replace_export(tolerance_mm=FINE_TOLERANCE_MM)).solid.volume_mm3
        shape = read_step(export_study(study).step())
        print(f"{Path(name).stem:<22} {'STL 0.005 mm':<20} {reference:>14.3f} {'':>10}")
        for method, volume in volumes(shape, study.cte.width_mm).items():
            print(f"{'':<22} {method:<20} {volume:>14.3f} {100 * (volume / reference - 1):>+9.3f}%")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
