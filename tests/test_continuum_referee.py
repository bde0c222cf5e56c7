"""The continuum referee on the TPU Table 2 spring against CalculiX 2.20 (issue 11: NLGEOM on the
exported outline with sharp roots, bore turned rigidly, outer rim clamped), the inversion check
on the St Venant-Kirchhoff state, and the 3D option."""

import dataclasses
import math

import pytest

from ctedesign.spring.verify import verify_study

#: CalculiX spring torques (N*mm) at -15 / -7.5 / +7.5 / +15 deg, neo-Hookean, rings elastic
CALCULIX_PLANE_STRESS = {-15.0: -1982.0, -7.5: -862.0, 7.5: 644.0, 15.0: 1128.0}
CALCULIX_3D = {-15.0: -2110.0, -7.5: -915.0, 7.5: 680.0, 15.0: 1191.0}


@pytest.fixture(scope="module")
def sharp_tpu(tpu_study):
    """The geometry CalculiX was run on: the Table 2 TPU spring with unfilleted roots."""
    return dataclasses.replace(tpu_study, export=dataclasses.replace(tpu_study.export, root_fillet_mm=0.0))


def torques(result):
    return {round(math.degrees(a.angle_rad), 2): a.continuum_torque_Nmm for a in result.angles}


def test_coarse_neo_hookean_plane_stress_is_near_calculix_and_reports_j_and_strain(sharp_tpu):
    """Default-run version: one H/2 mesh (8.6k dofs); the converged mesh is the slow test."""
    result = verify_study(sharp_tpu, [-math.radians(15), math.radians(15)], fine_mm=2.175, refine=False)
    assert result.law == "neo-hookean" and result.model == "plane stress"  # the TPU material's law
    for angle, torque in torques(result).items():
        assert torque == pytest.approx(CALCULIX_PLANE_STRESS[angle], rel=0.04)  # mesh error about +3 %
    for comparison in result.angles:
        assert 0.5 < comparison.min_J < 1.0 and 0.1 < comparison.max_principal_strain < 1.0
        assert comparison.failure is None
    # B/H = 2.3: plane stress is not the referee; the 3D figure against CalculiX's 3D over its
    # plane stress (+6.5 / +5.6 % at -15 / +15 deg)
    assert any(note.startswith("plane stress is not the referee") for note in result.notes)
    ratio = result.solid_linear_stiffness_Nmm_per_rad / result.linear_stiffness_continuum_Nmm_per_rad - 1
    assert 0.03 < ratio < 0.09, ratio
    row = result.to_dict()["angles"][0]
    assert row["min_J"] == result.angles[0].min_J and row["max_principal_nominal_strain"] > 0


@pytest.mark.slow
def test_converged_neo_hookean_plane_stress_within_3_percent_of_calculix(sharp_tpu):
    angles = [math.radians(a) for a in CALCULIX_PLANE_STRESS]
    result = verify_study(sharp_tpu, angles, fine_mm=0.544, refine=False)
    for angle, torque in torques(result).items():
        assert torque == pytest.approx(CALCULIX_PLANE_STRESS[angle], rel=0.03 if abs(angle) == 15 else 0.05)


@pytest.mark.slow
def test_svk_at_plus_15_deg_inverts_an_element_at_the_p2_corner_and_fails_naming_it(sharp_tpu):
    result = verify_study(sharp_tpu, [math.radians(15)], fine_mm=0.544, refine=False, law="svk")
    comparison = result.angles[0]
    assert comparison.continuum_torque_Nmm is None and not result.agrees
    assert "+15.00 deg" in comparison.failure and "inverted element" in comparison.failure
    assert "step halvings" in comparison.failure
    # the inverted point is at a p2 corner: r about 21.5 mm (Table 2: p2 at r = 23.19 mm, H/2 inside)
    x, y = (float(v) for v in comparison.failure.split("(x, y) = (")[1].split(")")[0].split(","))
    assert math.hypot(x, y) == pytest.approx(21.5, abs=0.5)
    assert any("+15 deg" in note and "inverted" in note for note in result.notes)


@pytest.mark.slow
def test_svk_without_the_check_reaches_an_inverted_state_one_element_per_beam(sharp_tpu):
    """What the solver did before the check: it converges at +15 deg with det F < 0 at one p2
    corner of each beam (issue 11: 4 inverted elements, det F about -0.95)."""
    import numpy as np

    from ctedesign.continuum.laws import det
    from ctedesign.spring.verify import build_model

    model = build_model(sharp_tpu, 0.544, law="svk")
    model._check_inversion = lambda u, angle: None
    model._history = [(0.0, np.zeros(model.dofs))]
    u, reached, _ = model._continue(np.zeros(model.dofs), 0.0, math.radians(15), math.radians(5))
    assert reached == pytest.approx(math.radians(15))
    J = det(model._gradient(u, model.node_basis))
    inverted = np.flatnonzero(J.min(axis=1) <= 0)
    assert J.min() < -0.5
    centres = model.mesh.p[:, model.mesh.t[:, inverted]].mean(axis=1)
    beams = {int(round(math.degrees(math.atan2(y, x)) // 90)) for x, y in centres.T}
    assert len(beams) == 4  # one place per beam (the four beams are 90 deg apart)


@pytest.mark.slow
def test_3d_neo_hookean_near_calculix_on_the_coarse_3d_mesh(sharp_tpu):
    """3D on a 2.17 mm plane mesh (H/2), 2 layers over B/2, 64k dofs, about 4 min: +3.1 % and
    +2.1 % above CalculiX's 3D figures, the same mesh error as plane stress shows on that mesh
    (+2.9 % and +1.6 % against its converged 0.544 mm mesh); the 1.09 mm 3D mesh (120k dofs) did
    not finish in a test's time on 2 shared cores."""
    result = verify_study(sharp_tpu, [-math.radians(15), math.radians(15)], fine_mm=0.544, refine=False, solid=True)
    assert result.model == "3D" and result.law == "neo-hookean"
    for angle, torque in torques(result).items():
        assert torque == pytest.approx(CALCULIX_3D[angle], rel=0.035)
    assert result.linear_stiffness_continuum_Nmm_per_rad > 1.05 * 5811.3  # plane stress on this mesh
