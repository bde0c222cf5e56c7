"""The wide-strip section model (ctedesign/mechanics/wide_section.py) against its oracles.

- Free curl over a strip on an elastic foundation: its limits (free strip, two edge layers).
- Curved bar: Golovin's plane-elasticity pure bending, and the plane-stress arcs between rigid ends
  (tests/specimens.py) with the end effects taken out (two sweeps).
- Root layer and bend restraint: the beams of a design between rigid rims, 3D (P2 tetrahedra, half
  the width, ctedesign/continuum/solid.py) against plane stress on the same plane mesh; the beam
  model's wide strip against its plane-stress section must show the same ratio.
- The paper studies keep the plane-stress section; the study key and the summary line.
"""

import math

import manifold3d
import numpy as np
import pytest

from ctedesign.continuum.mesher import MeshSize, mesh_polygons
from ctedesign.continuum.plane_stress import PlaneStressModel
from ctedesign.continuum.solid import SolidModel
from ctedesign.errors import CtedesignError
from ctedesign.geometry import CTEDesign
from ctedesign.geometry.outline import OutlineOptions, cte_outline
from ctedesign.materials import Material
from ctedesign.mechanics import AnalysisSettings, torque_curve
from ctedesign.mechanics.wide_section import (bend_free_fraction, curved_bar_bending_factor, free_curl_fraction,
                                              neutral_axis_offset_mm, wide_strip_scale)
from ctedesign.report.cte import curve_summary, summary_text
from ctedesign.study.cte import load_study

from .conftest import STUDIES
from .specimens import ArcSpecimen, default_sweep_rad, solve_arc

PROBE = 1e-3
#: a bent beam's rims lie this far inside the outline's ring polygons (twice their chordal tolerance)
RIM_INSET_MM = 0.1
ABS_LIKE = Material(name="E1000", E_MPa=1000.0, nu=0.35, stress_limit_MPa=100.0)


def test_free_curl_runs_from_the_free_strip_to_two_edge_layers():
    x = np.array([0.0, 1e-5, 0.3, 1.0, 2.0, 5.0, 29.999, 30.001, 100.0])
    psi = free_curl_fraction(x)
    assert psi[0] == psi[1] == pytest.approx(1.0, abs=1e-9)
    assert np.all(np.diff(psi[1:]) < 0)
    assert psi[6] == pytest.approx(psi[7], rel=1e-4)  # the closed form meets its wide limit 1 / x
    assert psi[-1] * x[-1] == pytest.approx(1.0)
    # Searle's parameter: a straight strip (R infinite) curls freely; B^2 / (R H) = 100 is held
    assert bend_free_fraction(0.0, 10.0, 1.0, 0.35) == 1.0
    assert bend_free_fraction(1.0, 10.0, 1.0, 0.35) < 0.2


def test_curved_bar_factor_is_golovins_pure_bending():
    t = np.array([0.02 * (1 - 1e-12), 0.02 * (1 + 1e-12), 0.1, 0.25, 1 / 1.5, 0.9])
    factor = curved_bar_bending_factor(2 * t, 1.0)
    assert factor[0] == pytest.approx(factor[1], abs=1e-11)  # series and closed form meet
    assert factor[2] == pytest.approx(1 - 2 * 0.01 / 15 - 1e-4 / 21, abs=1e-6)
    assert factor[4] == pytest.approx(0.92862, abs=1e-5)  # 7 % below EI at the domain's R = 1.5 H/2
    assert factor[5] == factor[4]  # beyond the domain: taken at its edge
    assert np.all(np.diff(factor[1:5]) < 0)


@pytest.mark.parametrize("half_thicknesses", [1.5, 2.27, pytest.param(4.0, marks=pytest.mark.slow)])
def test_plane_stress_arcs_bend_as_golovins_curved_bar_not_as_winkler(half_thicknesses):
    """Pure end moment on arcs of two sweeps between rigid ends: the compliance per radian of sweep
    (the end effects cancel) against the section factor."""
    H = 1.0
    radius = half_thicknesses * H / 2
    compliance = []
    sweeps = (default_sweep_rad(radius, H), 1.75 * math.pi)
    for sweep in sweeps:
        arc = ArcSpecimen(radius_mm=radius, thickness_mm=H, width_mm=1.0, sweep_rad=sweep, E_MPa=1000.0, nu=0.35)
        compliance.append(PROBE / solve_arc(arc, 6, rotation_rad=PROBE).reaction[2])
    per_length = (sweeps[1] - sweeps[0]) * radius / (compliance[1] - compliance[0])  # M per curvature
    EI = 1000.0 * H**3 / 12
    factor = float(curved_bar_bending_factor(1 / radius, H))
    # measured: 0.9297, 0.9729, 0.9917 EI; Golovin 0.9286, 0.9721, 0.9915; Winkler's A e R 1.158, 1.058, 1.017
    assert per_length / EI == pytest.approx(factor, rel=2e-3)
    assert per_length < EI


def beams_between_rims(design: CTEDesign, fine_mm: float):
    """Plane mesh of the design's beams alone, cut at the inner ring radius and the outer ring's
    inner radius (sharp roots): the rims the 3D and plane-stress models turn and clamp rigidly. A
    radial beam (its first control point's angle throughout) is the strip between two arcs."""
    (r1, phi), *_ = design.control_points
    if all(p[1] == phi for p in design.control_points):
        r2, half = design.outer_ring_inner_radius_mm, design.thickness_mm / 2

        def end(radius, order):
            spread = math.asin(half / radius)
            angles = np.linspace(phi - spread, phi + spread, 9)[::order]
            return np.column_stack((radius * np.cos(angles), radius * np.sin(angles)))

        return mesh_polygons([np.vstack((end(r2, 1), end(r1, -1)))], MeshSize(fine_mm, fine_mm, 2 * half))
    outline = cte_outline(design, OutlineOptions(root_fillet_mm=0.0))
    body = manifold3d.CrossSection([np.asarray(c, dtype=float) for c in outline.contours])
    t = np.linspace(0.0, 2 * math.pi, 4000, endpoint=False)

    def circle(radius):
        return np.column_stack((radius * np.cos(t), radius * np.sin(t)))

    inner, outer = rim_radii(design)
    annulus = manifold3d.CrossSection([circle(outer), circle(inner)[::-1]])
    contours = [np.asarray(c) for c in (body ^ annulus).to_polygons()]
    return mesh_polygons(contours, MeshSize(fine_mm, fine_mm, design.thickness_mm))


def rim_radii(design: CTEDesign) -> tuple[float, float]:
    """The rims: the ring faces, just inside the outline's polygonal rings for a bent beam (mm)."""
    radial = all(p[1] == design.control_points[0][1] for p in design.control_points)
    inset = 0.0 if radial else RIM_INSET_MM
    return design.inner_ring_radius_mm + inset, design.outer_ring_inner_radius_mm - inset


def continuum_ratio(design: CTEDesign, per_thickness: float, layers: int,
                    material: Material = ABS_LIKE) -> tuple[float, float]:
    """Small-strain hub stiffness of the beams between rigid rims: plane stress and 3D (N*mm/rad)."""
    points, triangles = beams_between_rims(design, design.thickness_mm / per_thickness)
    inner, outer = rim_radii(design)
    rims = dict(hub_radius_mm=inner, clamp_radius_mm=outer, rim_tolerance_mm=1e-3)
    plane = PlaneStressModel(points, triangles, material.E_MPa, material.nu, design.width_mm, order=2, law="svk",
                             **rims)
    solid = SolidModel(points, triangles, design.width_mm / 2, layers, material.E_MPa, material.nu, law="svk", **rims)
    return plane.linear(PROBE).torque_Nmm / PROBE, solid.linear(PROBE).torque_Nmm / PROBE


def beam_stiffness(design: CTEDesign, section_model: str, material: Material = ABS_LIKE) -> float:
    settings = AnalysisSettings(max_angle_rad=PROBE, step_rad=PROBE, elements=80, root_model="rigid",
                                section_model=section_model)
    return torque_curve(design, material, settings).torque_Nmm[-1] / PROBE


def strip(thickness_mm, width_mm, length_mm):
    """One radial strip from r = 10 mm, rigid ends."""
    return CTEDesign(beams=1, width_mm=width_mm, thickness_mm=thickness_mm,
                     control_points=((10.0, 0.3), (10.0 + length_mm / 2, 0.3), (10.0 + length_mm, 0.3)),
                     bore_radius_mm=7.0, inner_ring_radius_mm=10.0, outer_ring_inner_radius_mm=10.0 + length_mm,
                     outer_ring_radius_mm=15.0 + length_mm)


def bent_strip(thickness_mm, width_mm, bend_angle_rad):
    """One beam between rigid rims r = 10 and 41 mm with a tight bend (Table 2's p3 turned)."""
    return CTEDesign(beams=1, width_mm=width_mm, thickness_mm=thickness_mm,
                     control_points=((10.0, 1.27), (11.33, 1.33), (23.19, 1.70), (25.50, bend_angle_rad),
                                     (35.36, 1.71), (41.0, 1.73)),
                     bore_radius_mm=6.5, inner_ring_radius_mm=10.0, outer_ring_inner_radius_mm=41.0,
                     outer_ring_radius_mm=46.0)


def check_ratio(design, per_thickness, layers, tolerance, material=ABS_LIKE):
    plane, solid = continuum_ratio(design, per_thickness, layers, material)
    wide, flat = beam_stiffness(design, "wide_strip", material), beam_stiffness(design, "plane_stress", material)
    assert flat == pytest.approx(plane, rel=0.02)  # the plane-stress beam and continuum agree
    assert solid / plane > 1.0
    assert wide / flat == pytest.approx(solid / plane, abs=tolerance)
    return solid / plane, wide / flat


def test_a_wide_strip_between_rigid_ends_is_stiffer_in_3d_as_the_root_layers_say():
    # quick, coarse: B/H = 4, L/B = 2 (3D/plane stress measured 1.046 at 2 elements per H, 2 layers)
    check_ratio(strip(1.5, 6.0, 12.0), 2, 2, 0.01)


@pytest.mark.slow
@pytest.mark.parametrize("width_mm, length_mm", [(10.0, 15.0), (10.0, 31.0), (10.0, 60.0), (5.0, 31.0), (3.0, 31.0)])
def test_wide_strips_over_b_over_h_and_l_over_b(width_mm, length_mm):
    """H = 1 mm, 3 P2 triangles per H, 4 layers over B/2 (4 per H and 6 layers: 1.0629 against 1.0634
    at L/B 3.1). Measured 3D/plane stress, the wide strip's ratio less it: L/B 1.5, 3.1, 6.0 at B/H
    10: 1.0975, -0.0011; 1.0634, +0.0002; 1.0363, -0.0001; B/H 5 and 3 at L = 31 mm: 1.0309, +0.0015;
    1.0163, +0.0009 (plane stress would be 6-10 % off; the plane-strain bound is 1.14)."""
    check_ratio(strip(1.0, width_mm, length_mm), 3, 4, 0.003)


@pytest.mark.slow
@pytest.mark.parametrize("thickness_mm, length_mm", [(3.5, 33.7), (1.0, 31.0)])
def test_wide_strips_of_an_elastomer(thickness_mm, length_mm):
    """nu = 0.45, B = 10 mm; H = 3.5 mm, L = 33.7 mm: the printable TPU spring's B/H 2.86. Measured
    3D/plane stress 1.0779 (the wide strip 1.0743) and, at B/H 10, 1.1112 (1.1123)."""
    check_ratio(strip(thickness_mm, 10.0, length_mm), 3, 4, 0.005,
                Material(name="E26", E_MPa=26.0, nu=0.45, stress_limit_MPa=8.0))


@pytest.mark.slow
def test_a_wide_bent_strip_is_held_in_its_bend_as_the_shell_strip_says():
    """A wide ABS beam (the Table 2 line with p3 at 1.50 rad, H 1.014 mm: R/(H/2) = 2.27, B/H 9.9)
    between rigid rims. Measured: 3D/plane
    stress 1.0705, the wide strip 1.0625, without its bend restraint (psi_bend = 1) 1.0230."""
    check_ratio(bent_strip(1.014, 10.0, 1.50), 3, 4, 0.01)


def test_the_factors_lie_between_plane_stress_and_plane_strain():
    arc = np.linspace(0.0, 40.0, 81)
    curvature = np.where((arc > 18) & (arc < 22), 1.0, 0.0)  # a bend of R = 1 mm
    scale = wide_strip_scale(arc, curvature, 40.0, 10.0, 1.0, 0.35)
    bound = 1 / (1 - 0.35**2)
    assert np.all(scale["axial"] >= 1.0) and np.all(scale["axial"] <= bound + 1e-12)
    assert np.all(scale["bending"] <= bound + 1e-12)
    middle = (arc[:-1] > 8) & (arc[1:] < 15)  # straight, far from both roots: curls freely
    assert np.allclose(scale["bending"][middle], 1.0, atol=0.01)
    assert scale["bending"][0] > 1.12 and scale["axial"][0] > 1.12  # held by the ring
    bend = (arc[:-1] > 19) & (arc[1:] < 21)
    assert np.all(scale["bending"][bend] > 1.05)  # held by the bend, 1.14 x 0.96 at most
    zero = wide_strip_scale(arc, curvature, 40.0, 10.0, 1.0, 0.0)  # nu = 0: no curl to hold
    assert np.allclose(zero["axial"], 1.0) and np.all(zero["bending"] <= 1.0)


def test_paper_studies_keep_the_plane_stress_section_and_printed_roots_take_the_wide_strip(abs_study, tpu_study):
    for study in (abs_study, tpu_study):
        assert study.analysis.root_model == "rigid"
        assert study.analysis.effective_section_model == "plane_stress"
    wide = load_study(STUDIES / "elbow_abs_wide.toml")
    assert wide.analysis.effective_section_model == "wide_strip"
    assert AnalysisSettings(root_model="continuum_3d").effective_section_model == "wide_strip"
    assert AnalysisSettings(root_model="rigid", section_model="wide_strip").effective_section_model == "wide_strip"


def test_section_model_is_a_study_key_and_the_summary_names_it(tmp_path):
    text = (STUDIES / "elbow_abs_wide.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(text.replace("elements = 40", 'elements = 20\nsection_model = "plane_stress"\nmax_angle_deg = 2.0',
                                 1).replace("max_angle_deg = 15.0\n", "").replace("min_angle_deg = -15.0\n", ""))
    study = load_study(path)
    assert study.analysis.section_model == "plane_stress"
    curve = study.torque_curve()
    assert curve.section_model == "plane_stress"
    assert "plane-stress section" in summary_text(curve_summary(curve))
    path.write_text(text.replace("elements = 40", 'elements = 40\nsection_model = "3d"', 1))
    with pytest.raises(CtedesignError, match="analysis.section_model must be one of 'wide_strip', 'curved_bar', 'plane_stress'"):
        load_study(path)


def test_the_neutral_axis_is_winkler_bachs_and_lies_towards_the_centre_of_curvature():
    # R = 7 mm, H = 3.5 mm: r_n = H / ln(8.75 / 5.25) = 6.85175 mm
    assert neutral_axis_offset_mm(np.array([1 / 7.0, -1 / 7.0]), 3.5) == pytest.approx(
        [7.0 - 3.5 / math.log(8.75 / 5.25), -(7.0 - 3.5 / math.log(8.75 / 5.25))], rel=1e-12)
    # the series meets the closed form at t = 0.02, and tends to H^2 / (12 R)
    H, t = 1.0, 0.02
    below, above = neutral_axis_offset_mm(np.array([2 * t / H * (1 - 1e-9), 2 * t / H]), H)
    assert below == pytest.approx(above, rel=1e-6)
    assert neutral_axis_offset_mm(np.array([1e-4]), 2.0)[0] == pytest.approx(4.0 * 1e-4 / 12.0, rel=1e-6)
    assert neutral_axis_offset_mm(np.array([0.0]), 2.0)[0] == 0.0
