"""Continuum roots (`[analysis] root_model = "continuum"` / `"continuum_3d"`): each ring with its
root zones is the condensed plane-stress (or 3D) continuum of the printed part. Oracles: the full
continuum of the part (neo-Hookean, plane stress and 3D), energy consistency, the rigid-clamp limit,
mesh convergence of the zones, the plane-stress and plane-strain bounds of the 3D zones and their
thin-part limit."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from ctedesign.continuum import root_zones as zones_module
from ctedesign.spring.verify import verify_study
from ctedesign.mechanics.beam_section import AnalysisSettings
from ctedesign.mechanics.cte_statics import torque_curve
from ctedesign.mechanics.root_zone import RootZone
from ctedesign.study.cte import load_study

from .conftest import STUDIES

ANGLES = np.radians([-15.0, -7.5, 7.5, 15.0])


@pytest.fixture(scope="module")
def printable():
    return load_study(STUDIES / "elbow_tpu_printable.toml").replace_analysis(root_model="continuum")


@pytest.fixture(scope="module")
def zones(printable):
    return printable.root_zones()


def test_zone_stiffness_is_symmetric_positive_definite_and_mesh_converged(printable, zones, monkeypatch):
    for zone in zones:
        assert np.allclose(zone.stiffness, zone.stiffness.T)
        assert np.all(np.linalg.eigvalsh(zone.stiffness) > 0)
    monkeypatch.setattr(zones_module, "FINE_PER_THICKNESS", 1.0 / 6.0)
    zones_module._cached_root_zones.cache_clear()
    finer = zones_module.root_zones(printable.cte, printable.export, printable.material.E_MPa, printable.material.nu)
    zones_module._cached_root_zones.cache_clear()
    for coarse, fine in zip(zones, finer):
        assert fine.dofs > 1.5 * coarse.dofs
        assert np.abs(coarse.stiffness - fine.stiffness).max() <= 0.01 * np.abs(fine.stiffness).max()


def thin_study(beams: int = 5, width_mm: float = 8.0, thickness_mm: float = 1.59):
    """A thin TPU spring inside the validity domain with continuum roots: the printable spring's
    centre line with H = 1.59 mm (fillets H/2), 5 beams, B = 8 mm."""
    return load_study(STUDIES / "elbow_tpu_printable.toml").replace_cte(
        beams=beams, width_mm=width_mm, thickness_mm=thickness_mm).replace_analysis(root_model="continuum")


def zone_peaks_MPa(study, fine_per_thickness, monkeypatch) -> np.ndarray:
    """(side, motion) the largest von Mises stress of each ring's zone per unit cut motion, at
    element size ``fine_per_thickness`` H."""
    monkeypatch.setattr(zones_module, "FINE_PER_THICKNESS", fine_per_thickness)
    zones_module._cached_root_zones.cache_clear()
    zones = study.root_zones()
    zones_module._cached_root_zones.cache_clear()
    return np.array([[zone.peak_stress_MPa(np.eye(3)[m]) for m in range(3)] for zone in zones])


def test_zone_root_stress_is_mesh_converged_on_a_thin_filleted_spring(monkeypatch):
    """The zones' peak stress per unit motion at H/3 and H/6 within 2.5 % (measured: 1.8 %; at the
    study's 0.05 mm polygon with quadrature-point sampling the root stress of this spring's curve
    at -15 deg rose 5 % from H/3 to H/6 and 22 % to H/12): the fillet is meshed as a smooth arc and
    the stress is sampled on its surface."""
    study = thin_study()
    coarse, fine = (zone_peaks_MPa(study, f, monkeypatch) for f in (1.0 / 3.0, 1.0 / 6.0))
    assert np.all(np.abs(coarse / fine - 1.0) <= 0.025), coarse / fine - 1.0


def plane_strain_zones(study):
    """The plane-stress zones with the plane-strain substitution E / (1 - nu^2), nu / (1 - nu)."""
    E, nu = study.material.E_MPa, study.material.nu
    return zones_module.root_zones(study.cte, study.export, E / (1 - nu**2), nu / (1 - nu))


def assert_stiffer(stiff, soft, margin=0.0):
    """stiff - soft is positive semidefinite (to round-off), its smallest eigenvalue above margin
    times the largest entry of soft."""
    scale = np.abs(soft).max()
    assert np.linalg.eigvalsh(stiff - soft).min() >= margin * scale - 1e-9 * scale


def test_3d_zones_lie_between_their_plane_stress_and_plane_strain_bounds(printable, zones):
    """The plane-stress stress field is statically admissible in 3D (complementary energy: the 3D
    zone is at least as stiff); plane strain adds the constraint eps_zz = 0 (at least as stiff as 3D).
    At B = 2.9 H and nu = 0.45 the 3D zone is 4-8 % stiffer than plane stress (measured 4.0-7.6 %
    on the diagonal); that is what closes the printable spring's 3D gap."""
    solid = printable.root_zones("continuum_3d")
    for plane, three_d, strain in zip(zones, solid, plane_strain_zones(printable)):
        assert three_d.arc_mm == plane.arc_mm
        assert np.allclose(three_d.stiffness, three_d.stiffness.T)
        assert_stiffer(three_d.stiffness, plane.stiffness, margin=1e-3)
        assert_stiffer(strain.stiffness, three_d.stiffness, margin=1e-3)
        ratio = np.diag(three_d.stiffness) / np.diag(plane.stiffness)
        assert np.all((1.03 < ratio) & (ratio < 1.10)), ratio


def test_3d_zones_of_a_thin_part_are_its_plane_stress_zones(printable):
    """B = 1 mm (H / 3.5): the width no longer restrains the ring and 3D tends to plane stress
    (measured within 0.74 % on the diagonal, 1.5 % with the plane-strain bound 8-37 % above)."""
    thin = printable.replace_cte(width_mm=1.0)
    for plane, three_d in zip(thin.root_zones("continuum"), thin.root_zones("continuum_3d")):
        assert_stiffer(three_d.stiffness, plane.stiffness)
        assert np.abs(three_d.stiffness - plane.stiffness).max() <= 0.01 * np.abs(plane.stiffness).max()


def test_zone_stiffness_matrix_is_scikit_fems_linear_elasticity(printable, monkeypatch):
    """The zones' stiffness, assembled by direction pairs on the scalar basis, is scikit-fem's own
    linear-elasticity form on the vector basis to round-off, in plane stress and in 3D (a 1 mm wide
    part: small 3D meshes)."""
    from skfem import asm
    from skfem.models.elasticity import linear_elasticity

    models, condense = [], zones_module._CutLoads.condense

    def recorded(model):
        models.append(model)
        return condense(model)

    monkeypatch.setattr(zones_module._CutLoads, "condense", recorded)
    thin = printable.replace_cte(width_mm=1.0)
    for root_model in ("continuum", "continuum_3d"):
        zones_module._cached_root_zones.cache_clear()
        thin.root_zones(root_model)
    zones_module._cached_root_zones.cache_clear()
    assert sorted(type(model).__name__ for model in models) == ["_SolidZoneModel"] * 2 + ["_ZoneModel"] * 2
    for model in models:
        ours = model._linear_stiffness_matrix()
        reference = asm(linear_elasticity(model.lam, model.mu), model.basis) * model.scale
        assert ours.shape == reference.shape
        assert abs(ours - reference).max() <= 1e-13 * abs(reference).max()


@pytest.mark.slow
def test_3d_zones_converge_through_the_width(printable, monkeypatch):
    """2 layers of P2 tetrahedra over B/2 (the default for this spring) against 4: 0.1 % in torque
    and, with the stress averaged at the nodes, 0.2 % in root stress at -15 deg and under 0.1 %
    elsewhere (each element's own nodal value read 5.6 % higher with 2 layers than with 4 at
    -15 deg: the long tetrahedra through the width overshoot at their nodes)."""
    coarse = printable.replace_analysis(root_model="continuum_3d", step_rad=math.radians(5.0)).torque_curve()
    monkeypatch.setattr(zones_module, "MIN_SOLID_LAYERS", 4)
    zones_module._cached_root_zones.cache_clear()
    fine = printable.replace_analysis(root_model="continuum_3d", step_rad=math.radians(5.0)).torque_curve()
    zones_module._cached_root_zones.cache_clear()
    assert np.allclose(coarse.torque_Nmm, fine.torque_Nmm, rtol=2e-3, atol=1e-3)
    loaded = coarse.angle_rad != 0  # at 0 deg the stress is the solver's round-off
    assert np.allclose(coarse.max_stress_MPa[loaded], fine.max_stress_MPa[loaded], rtol=5e-3)


def test_the_cut_lies_past_the_oblique_filleted_root(printable, zones):
    """The roots leave their rings obliquely (31 deg at the hub, 29 deg at the outer ring): the
    acute-side edge and its fillet end about (H/2) tan(angle) + r beyond the centre line's root on a
    flat face, further on the outer ring's concave one (1.7 times)."""
    design = printable.cte
    half, fillet = design.thickness_mm / 2, printable.root_fillet_mm
    line = design.centerline
    for zone, u in zip(zones, (0.0, line.parameter_length)):
        point, tangent = line.point(u), line.tangent(u)
        off_radial = math.acos(abs(point @ tangent) / np.linalg.norm(point))
        reach = zone.arc_mm if zone.side == "hub" else line.length_mm - zone.arc_mm
        estimate = half * math.tan(off_radial) + fillet
        assert 0.7 * estimate <= reach <= 2.0 * estimate + 0.1 * design.thickness_mm, (zone.side, reach, estimate)


def test_stiff_zones_at_the_roots_converge_to_the_rigid_clamps(printable):
    """Zones of stiffness k cut at the centre line's ends are clamps as k grows: the rigid model's
    curve is approached as 1/k (the supports and the torque's lever; the frames: the next tests)."""
    design = printable.cte
    rigid = torque_curve(design, printable.material, AnalysisSettings(step_rad=math.radians(2.5), root_model="rigid"))
    errors = []
    for k in (1e6, 1e7):
        stiff = np.diag([k, k, 100 * k])  # N/mm, N/mm, N*mm/rad
        clamps = tuple(RootZone(side, arc, stiff, np.zeros((0, 2)), np.zeros((3, 3, 0)), 0)
                       for side, arc in (("hub", 0.0), ("outer", design.centerline.length_mm)))
        held = torque_curve(design, printable.material,
                            AnalysisSettings(step_rad=math.radians(2.5), root_model="continuum",
                                             section_model="plane_stress"), root_zones=clamps)
        errors.append(np.abs(held.torque_Nmm - rigid.torque_Nmm).max() / np.abs(rigid.torque_Nmm).max())
    assert errors[1] <= 2e-5
    assert 9.0 <= errors[0] / errors[1] <= 11.0


def test_a_turned_part_has_the_same_curve(printable):
    """The part turned by 0.3 rad (every control point's angle): the same zones in turned axes and the
    same curve (the zones' frames of beam 0 and of the other beams), up to the meshes: gmsh and the
    polygonised rings place their nodes differently on the turned part (1.4 % at +15 deg; a frame
    error is tens of per cent)."""
    points = tuple((r, phi + 0.3) for r, phi in printable.cte.control_points)
    turned = printable.replace_cte(control_points=points)
    settings = dict(step_rad=math.radians(5.0))
    curve, turned_curve = printable.replace_analysis(**settings).torque_curve(), turned.replace_analysis(**settings).torque_curve()
    assert np.allclose(turned_curve.torque_Nmm, curve.torque_Nmm, rtol=0.025, atol=1e-3 * np.abs(curve.torque_Nmm).max())
    assert np.allclose(turned_curve.max_stress_MPa, curve.max_stress_MPa, rtol=0.05)


def test_continuum_roots_keep_torque_the_derivative_of_strain_energy(printable):
    curve = printable.replace_analysis(step_rad=math.radians(0.5)).torque_curve()
    assert curve.all_converged
    derivative = np.gradient(curve.strain_energy_Nmm, curve.angle_rad, edge_order=2)
    assert np.abs(derivative - curve.torque_Nmm)[2:-2].max() <= 1e-3 * np.abs(curve.torque_Nmm).max()


def test_continuum_roots_agree_with_the_continuum_of_the_printed_spring(printable):
    """The beam model in plane stress (plane-stress continuum roots, the curved bar's section plane
    stress through the width) against the neo-Hookean plane-stress continuum of the whole printed
    part (fine size H/4) at +-7.5 and +-15 deg: within 3 % in torque (measured +0.69 / +0.72 / +2.44 /
    +1.36 %; 4.6 % at most with the beam on the centre line) and 8 % in peak stress (measured at most
    5.7 %; the issue's bounds: 5 and 15 %)."""
    plane = printable.replace_analysis(root_model="continuum", section_model="curved_bar")
    result = verify_study(plane, ANGLES, fine_mm=printable.cte.thickness_mm / 4, refine=False)
    for row in result.angles:
        assert abs(row.torque_difference) <= 0.03, (row.angle_rad, row.torque_difference)
        assert abs(row.continuum_von_mises_MPa / row.beam_stress_MPa - 1) <= 0.08, row.to_dict()
    assert result.agrees
    elastic = printable.replace_analysis(root_model="elastic").torque_curve()
    misses = [row.continuum_torque_Nmm / elastic.torque_Nmm[elastic.at(row.angle_rad)] - 1 for row in result.angles]
    assert max(np.abs(misses)) > 0.08, misses  # what elastic roots (outside their root-angle bound) miss


@pytest.mark.slow
def test_3d_roots_agree_with_the_3d_continuum_of_the_printed_spring():
    """The shipped spring (3D roots) against the neo-Hookean 3D continuum of the whole part, 2
    layers over B/2 on a 3.5 mm plane mesh (54k dofs, 4 min): within 5 % in torque at +-15 deg
    (the beam on the centre line: about +3.5 / +4.2 %). With plane-stress roots the same mesh misses
    by more: 3.5 / 5.7 % (the beam on the curved bar's neutral axis; 6.3 / 7.4 % on the centre line)."""
    study = load_study(STUDIES / "elbow_tpu_printable.toml")
    assert study.analysis.root_model == "continuum_3d"
    result = verify_study(study, [-math.radians(15), math.radians(15)], fine_mm=study.cte.thickness_mm / 4,
                          refine=False, solid=True)
    assert result.model == "3D" and result.law == "neo-hookean"
    for row in result.angles:
        assert 0.0 < row.torque_difference <= 0.05, (row.angle_rad, row.torque_difference)
    plane = study.replace_analysis(root_model="continuum").torque_curve()
    misses = [row.continuum_torque_Nmm / plane.torque_Nmm[plane.at(row.angle_rad)] - 1 for row in result.angles]
    assert min(misses) > 0.03, misses
    assert all(miss > row.torque_difference for miss, row in zip(misses, result.angles))


def test_sharp_continuum_roots_warn_that_their_corner_stress_depends_on_the_mesh(printable):
    from ctedesign.mechanics.cte_statics import SHARP_CONTINUUM_ROOTS

    sharp = printable.replace_export(root_fillet_mm=0.0).replace_analysis(step_rad=math.radians(5.0))
    assert SHARP_CONTINUUM_ROOTS in sharp.torque_curve().warnings
    assert SHARP_CONTINUUM_ROOTS not in printable.replace_analysis(step_rad=math.radians(5.0)).torque_curve().warnings


def test_zones_build_from_several_threads_at_once(printable):
    """gmsh is one state per process: four threads building four designs' zones at once (as a sweep's
    threads do) get what one thread gets, one design after another."""
    from concurrent.futures import ThreadPoolExecutor

    designs = [printable.replace_cte(thickness_mm=h) for h in (3.1, 3.2, 3.3, 3.4)]
    zones_module._cached_root_zones.cache_clear()
    with ThreadPoolExecutor(4) as pool:
        parallel = list(pool.map(lambda study: study.root_zones(), designs))
    zones_module._cached_root_zones.cache_clear()
    for study, zones in zip(designs, parallel):
        for zone, alone in zip(zones, study.root_zones()):
            assert np.allclose(zone.stiffness, alone.stiffness, rtol=1e-9)


ROOT_STRESS_BENCH = Path(__file__).resolve().parent.parent / "benches" / "bench_root_stress.py"


@pytest.fixture(scope="module")
def root_stress():
    spec = importlib.util.spec_from_file_location("bench_root_stress_plain", ROOT_STRESS_BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def assert_root_stress_agrees(root_stress, study, levels):
    """Each ring's root stress of the beam model with continuum roots against the whole part's
    small-strain plane-stress peak within the zone's cut radius, at equal torque, within 10 %; the
    whole part converged between the levels within 2 %."""
    angle = math.radians(0.02)
    (*beam, torque), whole = root_stress.comparison(study, angle, levels)
    *fine, fine_torque, _ = whole[-1]
    for ours, theirs in zip(beam, fine):
        assert ours * fine_torque / (torque * theirs) == pytest.approx(1.0, abs=0.10)
    if len(whole) > 1:
        for coarse, finer in zip(whole[0][:2], fine):
            assert coarse == pytest.approx(finer, rel=0.02)


def test_zone_root_stress_agrees_with_the_whole_part_on_a_thin_spring(root_stress):
    """The thin 5-beam TPU spring, whole part at H/4 (measured at equal torque: hub +4.5 %, outer
    ring -6.0 %; the torques within 1.2 %)."""
    assert_root_stress_agrees(root_stress, root_stress.thin_studies()[1], (0.25,))


@pytest.mark.slow
def test_zone_root_stress_agrees_with_the_whole_part_over_thin_springs(root_stress):
    """Both thin TPU springs, whole part at H/4 and H/8 (6 beams, H/R1 0.141: hub -3.8 %, outer
    ring -9.3 %)."""
    for study in root_stress.thin_studies():
        assert_root_stress_agrees(root_stress, study, (0.25, 0.125))


@pytest.mark.slow
def test_verify_3d_referees_the_printed_spring_on_a_converged_mesh_at_four_angles():
    """`verify --3d` as the referee: its 3D mesh study converges (measured: 6644.2, 6564.4, 6535.3
    N*mm/rad on the 7, 3.5, 1.75 mm plane meshes), the shipped spring's torques at -15, -7.5, +7.5
    and +15 deg lie 0-7 % above the beam model (CalculiX's 3D with smooth fillets: -0.6 / -0.2 / +2.4 /
    +0.8 % on the beam on the curved bar's neutral axis; +3.5 to +5.3 % above the beam on the centre
    line), and the tangent stiffness is reported at 0 deg (3D 6535 against the beam's 6376 N*mm/rad)
    and at both range ends. Passed on this model in 1460 s."""
    study = load_study(STUDIES / "elbow_tpu_printable.toml")
    result = verify_study(study, np.radians([-15.0, -7.5, 7.5, 15.0]), solid=True)
    assert result.model == "3D" and result.converged_mesh and len(result.solid_refinement) >= 2
    assert result.solid_refinement[-1]["relative_change"] < 0.01
    for row in result.angles:
        assert 0.0 < row.torque_difference <= 0.07, (row.angle_rad, row.torque_difference)
    assert [round(row["angle_deg"], 6) for row in result.stiffness] == [0.0, -15.0, 15.0]
    assert 0.0 < result.stiffness[0]["difference"] <= 0.10
    assert all(math.isfinite(row["continuum_Nmm_per_rad"]) for row in result.stiffness)
