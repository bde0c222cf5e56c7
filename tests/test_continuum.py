"""Plane-stress FE oracles: an annulus in shear and a slender radial beam."""

import math

import numpy as np
import pytest

from ctedesign.continuum.mesher import MeshSize, mesh_polygons
from ctedesign.continuum.plane_stress import PlaneStressModel


def circle(radius, count, clockwise=False):
    angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
    points = np.column_stack((radius * np.cos(angles), radius * np.sin(angles)))
    return points[::-1] if clockwise else points


def annulus_torque(G, thickness, a, b, angle):
    """Elasticity solution: u_phi = A r + B / r, tau = -2 G B / r^2, T = 4 pi G t a^2 b^2 / (b^2 - a^2)."""
    return 4 * math.pi * G * thickness * a**2 * b**2 / (b**2 - a**2) * angle


@pytest.mark.parametrize("nonlinear", [False, True])
def test_thick_ring_matches_the_annulus_shear_solution(nonlinear):
    a, b, E, nu, t = 10.0, 20.0, 1000.0, 0.3, 5.0
    points, triangles = mesh_polygons([circle(b, 200), circle(a, 100, clockwise=True)], MeshSize(2.0, 2.0, 1.0))
    model = PlaneStressModel(points, triangles, E, nu, t, hub_radius_mm=a, clamp_radius_mm=b)
    angle = 1e-3
    state = model.nonlinear([angle])[0] if nonlinear else model.linear(angle)
    assert state.torque_Nmm == pytest.approx(annulus_torque(E / (2 * (1 + nu)), t, a, b, angle), rel=1e-3)
    # shear stress peaks at the hub: von Mises = sqrt(3) * 2 G |B| / a^2
    B = a**2 * b**2 * angle / (b**2 - a**2)
    assert state.max_von_mises_MPa == pytest.approx(math.sqrt(3) * 2 * E / (2 * (1 + nu)) * B / a**2, rel=0.02)
    assert math.hypot(*state.max_location_mm) == pytest.approx(a, abs=1.0)


def radial_beam(r1, r2, H, arc_points=9):
    """A straight radial bar of width H whose ends are arcs of the hub and clamp circles."""
    inner = [(r1 * math.cos(p), r1 * math.sin(p)) for p in np.linspace(math.asin(H / 2 / r1), -math.asin(H / 2 / r1), arc_points)]
    outer = [(r2 * math.cos(p), r2 * math.sin(p)) for p in np.linspace(-math.asin(H / 2 / r2), math.asin(H / 2 / r2), arc_points)]
    return np.array(inner + outer)


def test_slender_radial_beam_matches_the_closed_form_hub_stiffness():
    r1, r2, H, B, E = 10.0, 41.0, 1.0, 10.0, 1800.0
    L = r2 - r1
    points, triangles = mesh_polygons([radial_beam(r1, r2, H)], MeshSize(0.5, 0.5, 1.0))
    model = PlaneStressModel(points, triangles, E, 0.35, B, hub_radius_mm=r1, clamp_radius_mm=r2)
    expected = 4 * E * (B * H**3 / 12) / L * (1 + 3 * r1 / L + 3 * r1**2 / L**2)
    assert model.linear(1e-4).torque_Nmm / 1e-4 == pytest.approx(expected, rel=0.02)


def test_nonlinear_solution_reduces_to_the_linear_one_at_small_angle_and_departs_at_large():
    r1, r2, H, B, E = 10.0, 41.0, 1.0, 10.0, 1800.0
    points, triangles = mesh_polygons([radial_beam(r1, r2, H)], MeshSize(0.5, 0.5, 1.0))
    model = PlaneStressModel(points, triangles, E, 0.35, B, hub_radius_mm=r1, clamp_radius_mm=r2)
    small, large = model.nonlinear([1e-4, math.radians(20)])
    linear_small, linear_large = model.linear(1e-4), model.linear(math.radians(20))
    assert small.torque_Nmm == pytest.approx(linear_small.torque_Nmm, rel=1e-3)
    # the clamped-clamped bar stretches as it bends: stiffening, as in the beam model
    assert large.torque_Nmm > 1.05 * linear_large.torque_Nmm
    negative = model.nonlinear([-math.radians(20)])[0]
    assert negative.torque_Nmm == pytest.approx(-large.torque_Nmm, rel=1e-4)  # symmetric bar (mesh nearly so)


def test_table2_abs_spring_continuum_torque_within_5_percent_of_the_beam_model(abs_study):
    from ctedesign.spring.verify import FINE_SIZE_PER_THICKNESS, verify_study

    # H/2 elements: the refinement study (ctedesign verify) shows < 0.3 % change beyond this size
    result = verify_study(abs_study, [-math.radians(15), math.radians(15)],
                          fine_mm=FINE_SIZE_PER_THICKNESS * abs_study.cte.thickness_mm, refine=False)
    assert result.agrees
    for comparison in result.angles:
        assert abs(comparison.torque_difference) < 0.05
        assert comparison.continuum_torque_Nmm * comparison.angle_rad > 0
    assert result.linear_stiffness_continuum_Nmm_per_rad == pytest.approx(
        result.linear_stiffness_beam_Nmm_per_rad, rel=0.05)


def test_refinement_stops_once_the_stiffness_settles():
    from ctedesign.spring.verify import MESH_TOLERANCE, verify_study
    from ctedesign.geometry import CTEDesign
    from ctedesign.materials import builtin_material
    from ctedesign.study.cte import Study
    from ctedesign.mechanics import AnalysisSettings

    radial = CTEDesign(beams=3, width_mm=10.0, thickness_mm=1.5, control_points=((10.0, 0.3), (25.0, 0.3), (41.0, 0.3)),
                       bore_radius_mm=6.5, inner_ring_radius_mm=10.0, outer_ring_inner_radius_mm=41.0,
                       outer_ring_radius_mm=46.0)
    study = Study("radial", radial, builtin_material("ABS"),
                  AnalysisSettings(max_angle_rad=math.radians(5), root_model="rigid"))
    result = verify_study(study, [math.radians(5)], fine_mm=1.5)
    assert result.converged_mesh
    changes = [step["relative_change"] for step in result.refinement[1:]]
    assert changes[-1] < MESH_TOLERANCE and all(c >= MESH_TOLERANCE for c in changes[:-1])
    sizes = [step["fine_size_mm"] for step in result.refinement]
    assert sizes == [1.5 / 2**i for i in range(len(sizes))]
    # the rings are elastic in the continuum: the roots give a little, the spring is softer than the
    # beam model's rigid clamps (about 14 % for this short, thick beam; elastic roots: see
    # tests/test_root_compliance.py)
    assert -0.25 < result.angles[0].torque_difference < 0
    assert result.angles[0].peak_feature.startswith("root, beam")


def test_verify_refuses_the_zero_angle(abs_study):
    from ctedesign.spring.verify import verify_study
    from ctedesign.errors import DesignError

    with pytest.raises(DesignError, match="non-zero angles"):
        verify_study(abs_study, [0.0, math.radians(15)])
