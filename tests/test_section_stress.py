"""Curved-bar stress and root stress concentration against closed forms; the beam model's stress
reading (curved_beam against straight_beam) and where it puts the peak."""

import dataclasses
import math

import numpy as np
import pytest

from ctedesign.geometry import CTEDesign
from ctedesign.materials import Material
from ctedesign.mechanics import AnalysisSettings, torque_curve
from ctedesign.mechanics.section_stress import (SERIES_BELOW, fibre_stresses_MPa, root_stress_concentration,
                                                root_tension_concentration, section_stress_MPa)
from ctedesign.mechanics.validity import beam_validity

from .conftest import DEG15, RINGS, STUDIES

WIDTH, THICKNESS = 10.0, 1.0
HALF = THICKNESS / 2


def exact_curved_bar_in_pure_bending(moment_Nmm, inner_mm, outer_mm, width_mm):
    """Hoop stress at r = a and r = b of a curved bar a <= r <= b under pure bending, plane
    elasticity (Golovin; Timoshenko & Goodier, Theory of Elasticity, art. 29). Positive moment
    opens the bar (tension at the inner radius)."""
    a, b = inner_mm, outer_mm
    n = (b * b - a * a) ** 2 - 4 * a * a * b * b * math.log(b / a) ** 2

    def hoop(r):
        return -4 * moment_Nmm / (width_mm * n) * (
            -a * a * b * b / r**2 * math.log(b / a) + b * b * math.log(r / b) + a * a * math.log(a / r) + b * b - a * a)

    return hoop(a), hoop(b)


@pytest.mark.parametrize("radius_per_half", [1.5, 2.0, 3.0, 5.0, 10.0])
@pytest.mark.parametrize("turning", [1.0, -1.0])
@pytest.mark.parametrize("moment", [100.0, -100.0])
def test_curved_bar_stress_in_pure_bending_is_golovins_solution(radius_per_half, turning, moment):
    radius = radius_per_half * HALF
    # opening moment of the exact solution = a moment that decreases |kappa|: -sign(kappa) * M here
    inner, outer = exact_curved_bar_in_pure_bending(-turning * moment, radius - HALF, radius + HALF, WIDTH)
    plus, minus = fibre_stresses_MPa(0.0, moment, turning / radius, THICKNESS, WIDTH)
    # the +n fibre is the inner (concave) one when the centre line turns counter-clockwise
    beam_inner, beam_outer = (plus, minus) if turning > 0 else (minus, plus)
    # an independent coding of the closed form (Winkler-Bach, the hyperbolic law, is 1.2 % off at the
    # inner fibre and 7 % at the outer one at R/(H/2) = 1.5)
    assert beam_inner == pytest.approx(inner, rel=1e-9)
    assert beam_outer == pytest.approx(outer, rel=1e-9)


@pytest.mark.parametrize("kappa", [0.0, 1e-9, 0.5 * SERIES_BELOW / HALF, 2 * SERIES_BELOW / HALF, 0.5, 1.2, -1.6])
def test_hyperbolic_stress_carries_the_section_forces(kappa):
    axial, moment = 37.0, -55.0
    eta = np.linspace(-1.0, 1.0, 20001)
    stress = section_stress_MPa(axial, moment, kappa, THICKNESS, WIDTH, eta)
    y = eta * HALF
    area = np.trapezoid(stress, y) * WIDTH
    bending = -np.trapezoid(stress * y, y) * WIDTH
    assert area == pytest.approx(axial, rel=1e-6)
    assert bending == pytest.approx(moment, rel=1e-6)


def test_curved_stress_tends_to_the_straight_beam_value_and_is_continuous_at_the_series_switch():
    axial, moment = 12.0, 80.0
    straight_plus = axial / (WIDTH * THICKNESS) - moment * HALF / (WIDTH * THICKNESS**3 / 12)
    plus, _ = fibre_stresses_MPa(axial, moment, 1e-12, THICKNESS, WIDTH)
    assert plus == pytest.approx(straight_plus, rel=1e-9)
    below, _ = fibre_stresses_MPa(axial, moment, (1 - 1e-9) * SERIES_BELOW / HALF, THICKNESS, WIDTH)
    above, _ = fibre_stresses_MPa(axial, moment, (1 + 1e-9) * SERIES_BELOW / HALF, THICKNESS, WIDTH)
    assert below == pytest.approx(above, rel=1e-5)  # series truncation and closed-form round-off, both ~x^2


def test_root_stress_concentration_falls_with_the_fillet_radius_and_stays_above_one():
    radii = np.array([0.05, 0.1, 0.25, 0.5, 0.75, 1.0, 2.0])
    bending = [root_stress_concentration(r, THICKNESS) for r in radii]
    tension = [root_tension_concentration(r, THICKNESS) for r in radii]
    assert np.all(np.diff(bending) < 0) and np.all(np.diff(tension) < 0)
    assert min(bending) >= 1.0 and min(tension) >= 1.0
    # Roark / Peterson charts: a fillet of H/2 on a wide shoulder gives about 1.2 in bending
    assert root_stress_concentration(0.5, 1.0) == pytest.approx(1.22, abs=0.02)
    with pytest.raises(ValueError):
        root_stress_concentration(0.0, THICKNESS)


RADIAL = CTEDesign(beams=4, width_mm=10.0, thickness_mm=1.0, control_points=((10.0, 0.0), (41.0, 0.0)), **RINGS)
ABS_LIKE = Material("ABS-like", E_MPa=1800.0, nu=0.35, stress_limit_MPa=42.5)


def test_straight_radial_beam_peaks_at_the_root_with_the_fillet_factor():
    # small angle: no membrane tension yet, the hub root is in pure bending plus shear
    settings = AnalysisSettings(max_angle_rad=math.radians(0.2), step_rad=math.radians(0.1), elements=20,
                                root_model="rigid")  # the stress reading alone: same clamps, same torque
    straight = torque_curve(RADIAL, ABS_LIKE, dataclasses.replace(settings, stress_model="straight_beam"))
    curved = torque_curve(RADIAL, ABS_LIKE, settings, root_fillet_mm=0.5)
    np.testing.assert_allclose(curved.torque_Nmm, straight.torque_Nmm)
    i = curved.at(math.radians(0.2))
    assert curved.max_stress_feature[i] == "root" and curved.max_stress_arc_mm[i] == 0.0
    ratio = curved.max_stress_MPa[i] / straight.max_stress_MPa[i]
    assert ratio == pytest.approx(root_stress_concentration(0.5, 1.0), rel=0.01)


def test_table2_abs_peaks_in_the_bend_at_p3_under_curved_beam_stress(abs_study):
    straight = abs_study.torque_curve()
    assert abs_study.analysis.stress_model == "straight_beam"
    curved = abs_study.torque_curve(dataclasses.replace(abs_study.analysis, stress_model="curved_beam"))
    i = curved.at(-DEG15)
    assert curved.max_stress_feature[i] == "bend"
    radius, where = abs_study.cte.centerline.min_bend_radius()
    assert curved.max_stress_arc_mm[i] == pytest.approx(where, abs=0.5)
    # a centre-line radius of 1.04 H/2 makes the inner fibre carry several times the straight value
    assert curved.max_stress_MPa[i] > 2.5 * straight.max_stress_MPa[i]
    assert straight.max_stress_MPa[i] == pytest.approx(42.64, abs=0.01)


def test_table2_springs_lie_outside_the_validity_domain_at_p3(abs_study, tpu_study):
    for study, ratio in ((abs_study, 1.04), (tpu_study, 0.242)):
        validity = beam_validity(study.cte)
        assert not validity.inside
        bend = validity.checks[0]
        assert bend.name.startswith("tightest bend") and not bend.passed
        assert bend.value == pytest.approx(ratio, abs=0.005)
        assert "s = 24.3 mm" in bend.detail
    # bend, slenderness (elastic roots), hub wall 0.8 H, root angle 24.8 deg (<= 25), H/R1 = 0.35
    assert [c.passed for c in beam_validity(tpu_study.cte).checks] == [False, True, False, True, False]
    assert beam_validity(RADIAL).inside
    assert beam_validity(tpu_study.cte, "continuum").checks[-1].name.startswith("ring wall")  # no root angle


def test_the_root_angle_bound_holds_the_closed_form_roots_only():
    """The printable spring's roots leave 30 deg (hub) and 11 deg (outer ring) off radial: outside
    the bound with elastic or rigid roots, inside with continuum roots, which take any angle."""
    from ctedesign.mechanics.validity import root_angles_deg
    from ctedesign.study.cte import load_study

    design = load_study(STUDIES / "elbow_tpu_printable.toml").cte
    hub, outer = root_angles_deg(design)
    assert hub == pytest.approx(30.0, abs=0.1) and outer == pytest.approx(11.1, abs=0.1)
    for model in ("elastic", "rigid"):
        angle = [c for c in beam_validity(design, model).checks if c.name.startswith("root angle")]
        assert len(angle) == 1 and not angle[0].passed and angle[0].value == pytest.approx(hub)
    assert beam_validity(design, "continuum").inside


def test_curved_beam_stress_converges_at_second_order_on_a_design_inside_the_domain():
    from ctedesign.study.cte import load_study

    # its start, a Sobol-scan design, with elastic roots (the curved-bar stress of the beam's nodes)
    study = load_study(STUDIES / "optimize_printable_tpu.toml").replace_analysis(root_model="elastic")
    assert study.analysis.stress_model == "curved_beam"
    peaks = []
    for elements in (40, 80, 160, 320):
        curve = study.torque_curve(dataclasses.replace(study.analysis, elements=elements))
        assert curve.validity.checks[0].passed  # the bend check (no fold, no notch)
        peaks.append([curve.max_stress_MPa[curve.at(a)] for a in (-DEG15, DEG15)])
    peaks = np.array(peaks)
    np.testing.assert_allclose(peaks[0], peaks[-1], rtol=5e-3)  # the default mesh
    order = np.log2(np.abs(peaks[1] - peaks[2]) / np.abs(peaks[2] - peaks[3]))
    assert np.all(order > 1.5)
