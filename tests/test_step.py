"""STEP for CAD: the exact solid read back with OpenCascade is one closed solid with the fine
STL's volume (also by OpenCascade's own volume integration) and bounding box, its beam faces the H/2
offsets of the spline, its rings circles; a boolean on it in OpenCascade is exact."""

import builtins
import math

import numpy as np
import pytest

from ctedesign.spring.export import export_study
from ctedesign.geometry.outline import BoltCircle

from .test_cli import ABS, error_lines, run


#: the issue's bound on the STEP volume against the fine STL
VOLUME_RTOL = 1e-3
#: chordal tolerance of the fine STL (mm): its vertices lie on the exact curves, its chords inside
FINE_TOLERANCE_MM = 0.005
FEATURES = dict(keyway_width_mm=2.0, keyway_depth_mm=1.0,
                outer_bolts=BoltCircle(count=6, diameter_mm=2.0, angle_rad=math.radians(30)),
                protrusions=3, protrusion_width_mm=6.0, protrusion_height_mm=3.0)


def read_step(data: bytes, tmp_path):
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader

    path = tmp_path / "part.step"
    path.write_bytes(data)
    reader = STEPControl_Reader()
    assert reader.ReadFile(str(path)) == IFSelect_RetDone
    reader.TransferRoots()
    return reader.OneShape()


def subshapes(shape, kind):
    from ctedesign.geometry.step import _subshapes

    return _subshapes(shape, kind)


def faces_by_type(shape):
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    grouped = {}
    for face in subshapes(shape, "FACE"):
        grouped.setdefault(str(BRepAdaptor_Surface(face).GetType()).split("_")[-1], []).append(face)
    return grouped


def solid_volume_mm3(shape, precision=None) -> float:
    """OpenCascade's volume of ``shape``: BRepGProp.VolumeProperties at its default Gauss order
    (``precision`` None) or adaptive to ``precision``."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    properties = GProp_GProps()
    if precision is None:
        BRepGProp.VolumeProperties_s(shape, properties)
    else:
        BRepGProp.VolumeProperties_s(shape, properties, precision)
    return properties.Mass()


def check_step_against_fine_stl(study, tmp_path):
    """One valid closed solid; a prism of B (two planes at z = 0 and B, every other face vertical);
    volume (bottom area, adaptive integration, times B) and bounding box as the fine STL's; and the
    volume OpenCascade integrates over the solid (what OCC-based CAD shows as mass properties), at
    its default and at adaptive precision, as the fine STL's too."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepBndLib import BRepBndLib
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.Bnd import Bnd_Box
    from OCP.GProp import GProp_GProps

    result = export_study(study)
    shape = read_step(result.step(), tmp_path)
    solids, shells = subshapes(shape, "SOLID"), subshapes(shape, "SHELL")
    assert len(solids) == 1 and len(shells) == 1
    assert BRep_Tool.IsClosed_s(shells[0]) and BRepCheck_Analyzer(shape).IsValid()
    faces = faces_by_type(shape)
    width = study.cte.width_mm
    planes = [f for f in faces.pop("Plane")
              if abs(abs(BRepAdaptor_Surface(f).Plane().Axis().Direction().Z()) - 1.0) < 1e-12]
    heights = sorted(BRepAdaptor_Surface(f).Plane().Location().Z() for f in planes)
    assert heights == pytest.approx([0.0, width], abs=1e-9)  # the caps; other planes are vertical
    for kind, group in faces.items():  # cylinders and extrusions, all along z
        assert kind in ("Cylinder", "SurfaceOfExtrusion"), kind
        for face in group:
            surface = BRepAdaptor_Surface(face)
            axis = surface.Cylinder().Axis().Direction() if kind == "Cylinder" else surface.Direction()
            assert abs(abs(axis.Z()) - 1.0) < 1e-12
    bottom = next(f for f in planes if abs(BRepAdaptor_Surface(f).Plane().Location().Z()) < 1e-9)
    properties = GProp_GProps()
    BRepGProp.SurfaceProperties_s(bottom, properties, 1e-10)
    volume = properties.Mass() * width
    fine = export_study(study.replace_export(tolerance_mm=FINE_TOLERANCE_MM))
    assert volume == pytest.approx(fine.solid.volume_mm3, rel=VOLUME_RTOL)
    for precision in (None, 1e-9):
        assert solid_volume_mm3(shape, precision) == pytest.approx(fine.solid.volume_mm3, rel=VOLUME_RTOL), precision
    box = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, box, False, False)
    low, high = box.CornerMin(), box.CornerMax()
    stl_low, stl_high = fine.solid.mesh.bounds
    step_low = np.array([low.X(), low.Y(), low.Z()])
    step_high = np.array([high.X(), high.Y(), high.Z()])
    assert np.allclose(step_low, stl_low, atol=FINE_TOLERANCE_MM + 1e-6)
    assert np.allclose(step_high, stl_high, atol=FINE_TOLERANCE_MM + 1e-6)
    return shape, volume / fine.solid.volume_mm3 - 1


@pytest.mark.parametrize("name", ["elbow_abs", "elbow_tpu"])
def test_shipped_studies_read_back_as_the_fine_stl_solid(request, tmp_path, name):
    study = request.getfixturevalue(f"{name[6:]}_study")
    check_step_against_fine_stl(study, tmp_path)


def test_a_hole_cut_through_the_ring_in_opencascade_removes_its_cylinder(abs_study, tmp_path):
    """A CAD operation on the read-back STEP: a 2 mm hole drilled through the outer ring by
    BRepAlgoAPI_Cut gives one valid solid whose volume (default and adaptive integration) is the
    part's less the hole's pi r^2 B, to 1e-6 of the part."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt

    design = abs_study.cte
    shape = read_step(export_study(abs_study).step(), tmp_path)
    radius, width = 1.0, design.width_mm
    middle = 0.5 * (design.outer_ring_inner_radius_mm + design.outer_ring_radius_mm)
    drill = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(middle, 0.0, -1.0), gp_Dir(0, 0, 1)), radius, width + 2.0).Shape()
    cut = BRepAlgoAPI_Cut(shape, drill)
    cut.Build()
    assert cut.IsDone()
    drilled = cut.Shape()
    assert len(subshapes(drilled, "SOLID")) == 1 and BRepCheck_Analyzer(drilled).IsValid()
    hole = math.pi * radius**2 * width
    for precision in (None, 1e-9):
        before, after = solid_volume_mm3(shape, precision), solid_volume_mm3(drilled, precision)
        assert before - after == pytest.approx(hole, abs=1e-6 * before), precision


def test_bore_keyway_bolts_and_tabs_are_in_the_step(abs_study, tmp_path):
    study = abs_study.replace_export(**FEATURES)
    shape, _ = check_step_against_fine_stl(study, tmp_path)
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    radii = sorted(round(BRepAdaptor_Surface(f).Cylinder().Radius(), 9) for f in faces_by_type(shape)["Cylinder"])
    design = abs_study.cte
    assert radii.count(1.0) == 6  # bolt holes: whole true circles
    for ring in (design.outer_ring_radius_mm, design.outer_ring_inner_radius_mm, design.inner_ring_radius_mm,
                 design.bore_radius_mm):
        assert ring in radii


@pytest.mark.slow
@pytest.mark.parametrize("name", ["elbow_abs", "elbow_tpu"])
def test_root_fillets_are_in_the_step(request, tmp_path, name):
    study = request.getfixturevalue(f"{name[6:]}_study").replace_export(root_fillet_mm=1.0, **FEATURES)
    shape, _ = check_step_against_fine_stl(study, tmp_path)
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    radii = [BRepAdaptor_Surface(f).Cylinder().Radius() for f in faces_by_type(shape)["Cylinder"]]
    assert sum(math.isclose(r, 1.0, abs_tol=1e-9) for r in radii) == 6 + 4 * study.cte.beams  # bolts + fillets


@pytest.mark.parametrize("name", ["elbow_abs", "elbow_tpu"])
def test_beam_faces_are_the_h_half_offsets_of_the_spline(request, tmp_path, name):
    """Points on every B-spline edge of the read-back part lie H/2 from the centre line to 1e-5 mm,
    including the TPU's tight bend, where the inner offset's loop is cut at its crossing."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from scipy.spatial import cKDTree

    study = request.getfixturevalue(f"{name[6:]}_study")
    design = study.cte
    shape = read_step(export_study(study).step(), tmp_path)
    line = design.centerline
    u = np.linspace(0.0, line.parameter_length, 20001)
    dense = line.point(u)
    center_lines = [dense @ np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]).T
                    for a in (design.beam_angle(i) for i in range(design.beams))]
    splines = [e for e in subshapes(shape, "EDGE") if str(BRepAdaptor_Curve(e).GetType()).endswith("BSplineCurve")]
    assert len(splines) >= 4 * design.beams  # two sides, top and bottom, per beam
    tree = cKDTree(np.vstack(center_lines))
    points = []
    for edge in splines:
        curve = BRepAdaptor_Curve(edge)
        for t in np.linspace(curve.FirstParameter(), curve.LastParameter(), 60):
            p = curve.Value(t)
            points.append((p.X(), p.Y()))
    distance, _ = tree.query(np.array(points))
    worst = np.max(np.abs(distance - design.thickness_mm / 2))
    # the dense polyline's own chord error is below 1e-6 mm at this spacing
    assert worst < 1e-5


def test_step_without_the_cad_extra_is_one_line_naming_it(capsys, tmp_path, monkeypatch):
    real_import = builtins.__import__

    def no_ocp(name, *args, **kwargs):
        if name == "OCP" or name.startswith("OCP."):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ocp)
    target = tmp_path / "part.step"
    code, out, err = run(capsys, "export", ABS, "--step", str(target))
    assert code == 2 and not target.exists()
    assert error_lines(err) == ["error: STEP export needs OpenCascade (OCP): pip install 'ctedesign[cad]'"]


def test_export_cli_writes_step(capsys, tmp_path):
    target = tmp_path / "part.step"
    code, out, err = run(capsys, "export", ABS, "--step", str(target), "--force")
    assert code == 0 and f"wrote {target}" in out.splitlines()
    assert target.read_bytes().startswith(b"ISO-10303-21;") and "Statistics" not in out + err
