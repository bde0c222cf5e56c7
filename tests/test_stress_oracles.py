"""Stress oracles of issue 11: continuum specimens against closed forms, then the beam model's
curved-beam stress and root stress-concentration factor against the converged continuum.

Arcs: R/(H/2) = 1.5, 2, 3, 5, 10 between rigid ends, three end loads (pure moment; end B turned
about the arc centre; about end A's centroid: axial force, shear and moment together), both rotation
directions and both beam frames (kappa > 0 and kappa < 0): the formula's peak within 10 % of the
continuum's. Filleted roots r/H = 0.25 ... 1 under an end moment, an end force and tension, square to
the block and inclined as Table 2's inner root: Kt within 15 %.
A cheap subset runs by default; the rest is marked slow.
"""

import functools
import math

import numpy as np
import pytest

from ctedesign.errors import DesignError
from ctedesign.mechanics.section_stress import (fibre_stresses_MPa, root_stress_concentration,
                                                root_tension_concentration)

from .specimens import (ArcSpecimen, FilletSpecimen, StraightBarSpecimen, converge, curved_bar_end_force_MPa,
                        curved_bar_hoop_stress_MPa, curved_bar_pure_bending_MPa, solve_arc, solve_fillet,
                        solve_straight_bar)

H, B = 1.0, 2.0
ROTATION = 1e-3
CLOSED_FORM_TOLERANCE = 0.01
CURVED_BEAM_TOLERANCE = 0.10
FILLET_TOLERANCE = 0.15


@functools.lru_cache(maxsize=None)
def converged_arc(ratio, load, sign=1, tolerance=0.01):
    """Converged arc of R/(H/2) = ratio: load "moment", "pivot_centre" or "pivot_end_a"."""
    specimen = ArcSpecimen(ratio * H / 2, H, B)
    pivot = {"moment": None, "pivot_centre": (0.0, 0.0), "pivot_end_a": (specimen.radius_mm, 0.0)}[load]
    result = converge(lambda n: solve_arc(specimen, n, rotation_rad=sign * ROTATION, pivot_mm=pivot),
                      tolerance=tolerance)
    return specimen, result


@functools.lru_cache(maxsize=None)
def converged_fillet(ratio, load, inclination_deg=0.0):
    specimen = FilletSpecimen(H, ratio * H, B, inclination_rad=math.radians(inclination_deg))
    kwargs = {"moment": {"moment_Nmm": 10.0}, "force": {"force_N": 1.0}, "tension": {"axial_N": 5.0}}[load]
    return specimen, converge(lambda n: solve_fillet(specimen, n, **kwargs))


# ------------------------------------------------------------------- the specimens against closed forms

@pytest.mark.parametrize("ratio", [1.5, pytest.param(2.0, marks=pytest.mark.slow), 3.0,
                                   pytest.param(5.0, marks=pytest.mark.slow), 10.0])
def test_arc_in_pure_moment_matches_golovins_curved_bar(ratio):
    specimen, result = converged_arc(ratio, "moment", tolerance=0.003)
    solution = result.solution
    fx, fy, moment = solution.reaction
    # translation of end B free: the reaction is a pure couple
    assert math.hypot(fx, fy) * specimen.radius_mm < 1e-9 * abs(moment)
    a, b = specimen.inner_radius_mm, specimen.outer_radius_mm
    exact = curved_bar_pure_bending_MPa(a, b, B, moment, np.array([a, b]))
    assert solution.inner.peak_MPa == pytest.approx(exact[0], rel=CLOSED_FORM_TOLERANCE)
    assert solution.outer.peak_MPa == pytest.approx(exact[1], rel=CLOSED_FORM_TOLERANCE)
    # turning end B counter-clockwise closes the arc: compression inside, more than M c / I
    assert exact[0] < 0 < exact[1]
    assert abs(exact[0]) > 6 * abs(moment) / (B * H**2)


def test_golovins_solution_carries_the_moment_and_no_force():
    """The closed form itself: zero hoop resultant, the moment about the centre it was given."""
    from scipy.integrate import quad

    a, b, M = 0.25, 1.25, 3.0
    force = quad(lambda r: curved_bar_pure_bending_MPa(a, b, B, M, r), a, b)[0] * B
    moment = quad(lambda r: curved_bar_pure_bending_MPa(a, b, B, M, r) * r, a, b)[0] * B
    assert abs(force) < 1e-9 * M and moment == pytest.approx(M, rel=1e-9)
    # and Timoshenko & Goodier's force through the centre: the given resultant, no moment about the centre
    N = 2.0
    force = quad(lambda r: curved_bar_end_force_MPa(a, b, B, N, r), a, b)[0] * B
    moment = quad(lambda r: curved_bar_end_force_MPa(a, b, B, N, r) * r, a, b)[0] * B
    assert force == pytest.approx(N, rel=1e-9) and abs(moment) < 1e-9 * N * b


@pytest.mark.parametrize("ratio", [1.5, pytest.param(3.0, marks=pytest.mark.slow)])
def test_arc_under_a_force_through_the_centre_matches_timoshenko_goodier(ratio):
    specimen = ArcSpecimen(ratio * H / 2, H, B)
    phi = specimen.sweep_rad
    load = (math.cos(phi), math.sin(phi), 0.0)  # radial at end B: its line passes through the centre
    solution = converge(lambda n: solve_arc(specimen, n, end_load=load), tolerance=0.003).solution
    assert solution.reaction[2] == pytest.approx(0.0, abs=1e-9)
    for fibre, r in ((solution.inner, specimen.inner_radius_mm), (solution.outer, specimen.outer_radius_mm)):
        N, _, _ = solution.section_forces(fibre.position)
        exact = curved_bar_end_force_MPa(specimen.inner_radius_mm, specimen.outer_radius_mm, B, N, r)
        assert np.abs(fibre.sigma_tt_MPa - exact).max() < CLOSED_FORM_TOLERANCE * np.abs(exact).max()


@pytest.mark.parametrize("ratio, load", [(2.0, "pivot_end_a"), pytest.param(1.5, "pivot_centre", marks=pytest.mark.slow),
                                         pytest.param(5.0, "pivot_end_a", marks=pytest.mark.slow)])
def test_arc_turned_about_a_pivot_matches_the_superposed_closed_forms(ratio, load):
    """Any end load is a force through the centre plus a couple: N, V and M together."""
    specimen, result = converged_arc(ratio, load)
    solution = result.solution
    a, b = specimen.inner_radius_mm, specimen.outer_radius_mm
    N, V, M = solution.section_forces(solution.inner.position)
    assert np.abs(N).max() > 0 and np.abs(V).max() > 0 and np.abs(M).max() > 0
    exact = np.concatenate((curved_bar_hoop_stress_MPa(a, b, B, N, M, a), curved_bar_hoop_stress_MPa(a, b, B, N, M, b)))
    continuum = np.concatenate((solution.inner.sigma_tt_MPa, solution.outer.sigma_tt_MPa))
    assert np.abs(continuum - exact).max() < CLOSED_FORM_TOLERANCE * np.abs(exact).max()


def test_section_forces_in_the_two_frames_differ_only_in_the_sign_of_m():
    """Reversing s flips the positive face and n: N and V stay, M flips with the sign of kappa."""
    specimen, result = converged_arc(2.0, "pivot_end_a")
    solution = result.solution
    angles = solution.inner.position
    ccw, cw = solution.section_forces(angles, True), solution.section_forces(angles, False)
    np.testing.assert_allclose(cw[0], ccw[0], rtol=1e-12)
    np.testing.assert_allclose(cw[1], ccw[1], rtol=1e-12)
    np.testing.assert_allclose(cw[2], -ccw[2], rtol=1e-12)
    # statics: dM/ds = -V along the ccw centre line (s = R theta), by central differences
    dM = np.gradient(ccw[2], angles * specimen.radius_mm)[1:-1]
    np.testing.assert_allclose(dM, -ccw[1][1:-1], atol=1e-3 * np.abs(ccw[1]).max())


def test_straight_bar_in_pure_moment_carries_mc_over_i():
    specimen = StraightBarSpecimen(6 * H, H, B)
    solution = converge(lambda n: solve_straight_bar(specimen, n, ROTATION)).solution
    moment = solution.reaction[2] - specimen.length_mm * solution.reaction[1]  # about end B's centroid
    nominal = 6 * moment / (B * H**2)
    np.testing.assert_allclose(solution.outer.sigma_tt_MPa, -nominal, rtol=1e-3)  # y = +H/2 compressed
    np.testing.assert_allclose(solution.inner.sigma_tt_MPa, nominal, rtol=1e-3)
    # and the end rotation is that of a beam, M = E I theta / L, but for the rigid faces holding the
    # in-plane Poisson contraction near the ends (0.2 % stiffer at L = 6 H)
    beam = specimen.E_MPa * B * H**3 / 12 * ROTATION / specimen.length_mm
    assert beam < moment < 1.005 * beam


@pytest.mark.parametrize("load", ["moment", "force", pytest.param("tension", marks=pytest.mark.slow)])
@pytest.mark.parametrize("inclination_deg", [0.0, pytest.param(30.0, marks=pytest.mark.slow)])
def test_fillet_specimen_is_in_equilibrium_and_its_span_carries_mc_over_i(load, inclination_deg):
    specimen, result = converged_fillet(0.5, load, inclination_deg)
    solution = result.solution
    N, V, M = solution.root_forces
    psi = math.radians(inclination_deg)
    fx, fy = N * math.cos(psi) - V * math.sin(psi), N * math.sin(psi) + V * math.cos(psi)
    # the clamp holds what the tip carries: its moment about (-D, 0) balances the root moment about (0, 0)
    clamp_fx, clamp_fy, clamp_m = solution.clamp_reaction
    assert clamp_fx == pytest.approx(-fx, abs=1e-9) and clamp_fy == pytest.approx(-fy, abs=1e-9)
    assert clamp_m == pytest.approx(-(M + specimen.block_depth_mm * fy), rel=1e-9)
    axial, bending = N / (B * H), 6 * (M - solution.span_s_mm * V) / (B * H**2)
    top, bottom = solution.span_MPa
    assert top == pytest.approx(axial - bending, rel=CLOSED_FORM_TOLERANCE)
    assert bottom == pytest.approx(axial + bending, rel=CLOSED_FORM_TOLERANCE)
    assert solution.kt_local > 1.0


def test_convergence_reports_its_levels_and_stops_when_the_peak_settles():
    _, result = converged_fillet(0.5, "moment")
    assert len(result.levels) >= 2 and result.change < 0.01
    assert all(b[0] > a[0] for a, b in zip(result.levels, result.levels[1:]))


@pytest.mark.slow
@pytest.mark.parametrize("ratio", [0.25, 1.0])
def test_fillet_peak_at_the_one_percent_level_is_within_one_percent_of_a_much_finer_mesh(ratio):
    specimen, result = converged_fillet(ratio, "moment")
    fine = converge(lambda n: solve_fillet(specimen, n, moment_Nmm=10.0), tolerance=0.002, start=11.3)
    assert fine.levels[-1][0] > result.levels[-1][0]
    assert result.solution.kt == pytest.approx(fine.solution.kt, rel=0.015)


def test_specimens_reject_bad_geometry():
    with pytest.raises(DesignError, match="radius_mm"):
        ArcSpecimen(0.4, 1.0)
    with pytest.raises(DesignError, match="no middle region"):
        ArcSpecimen(5.0, 1.0, sweep_rad=0.5)
    with pytest.raises(DesignError, match="length_mm"):
        FilletSpecimen(1.0, 0.5, length_mm=1.2)
    with pytest.raises(DesignError, match="end_load"):
        solve_arc(ArcSpecimen(2.0, 1.0), 4)


# ----------------------------------------------------------------- the beam model against the continuum

def _beam_formula(N, M, kappa):
    return fibre_stresses_MPa(N, M, kappa, H, B)


ARC_RATIOS = [1.5, 2.0, 3.0, 5.0, 10.0]
ARC_LOADS = ["moment", "pivot_centre", "pivot_end_a"]
DEFAULT_ARC_CASES = {(1.5, "moment"), (3.0, "pivot_centre"), (10.0, "pivot_end_a")}


@pytest.mark.parametrize("ratio, load", [
    pytest.param(ratio, load, marks=() if (ratio, load) in DEFAULT_ARC_CASES else pytest.mark.slow)
    for ratio in ARC_RATIOS for load in ARC_LOADS])
def test_curved_beam_stress_within_10_percent_of_the_continuum_peak(ratio, load):
    for sign in (1, -1):  # bent both ways
        _, result = converged_arc(ratio, load, sign)
        for counter_clockwise in (True, False):  # kappa > 0 and kappa < 0
            comparison = result.solution.compare(_beam_formula, counter_clockwise)
            # the formula peaks with the continuum's sign where the continuum peaks
            assert comparison.formula_at_continuum_peak_MPa * comparison.continuum_MPa > 0
            assert abs(comparison.error) < CURVED_BEAM_TOLERANCE, (
                f"R/c = {ratio}, {load}, sign {sign}: continuum {comparison.continuum_MPa:.5g} MPa "
                f"({comparison.fibre} fibre), formula {comparison.formula_MPa:.5g} MPa")


FILLET_RATIOS = [0.25, 0.5, 0.75, 1.0]
DEFAULT_FILLET_CASES = {(0.5, "moment"), (0.5, "force")}


@pytest.mark.parametrize("ratio, load", [
    pytest.param(ratio, load, marks=() if (ratio, load) in DEFAULT_FILLET_CASES else pytest.mark.slow)
    for ratio in FILLET_RATIOS for load in ("moment", "force")])
def test_root_stress_concentration_within_15_percent_of_the_continuum(ratio, load):
    """Kt against the peak over the nominal stress of the section through it (under an end force the
    moment at the root section is larger: Kt times the root stress is then conservative)."""
    _, result = converged_fillet(ratio, load)
    solution = result.solution
    kt = root_stress_concentration(ratio * H, H)
    assert kt == pytest.approx(solution.kt_local, rel=FILLET_TOLERANCE)
    assert kt * solution.nominal_MPa >= solution.peak_von_mises_MPa * (1 - FILLET_TOLERANCE)


@pytest.mark.parametrize("ratio", [pytest.param(r, marks=() if r == 0.5 else pytest.mark.slow) for r in FILLET_RATIOS])
def test_root_tension_concentration_within_15_percent_of_the_continuum(ratio):
    _, result = converged_fillet(ratio, "tension")
    kt = root_tension_concentration(ratio * H, H)
    assert kt == pytest.approx(result.solution.kt, rel=FILLET_TOLERANCE)


#: Table 2's inner beam root meets the hub 24.8 deg off its normal
TABLE2_ROOT_INCLINATION_DEG = 25.0


@pytest.mark.parametrize("ratio", [pytest.param(r, marks=() if r == 0.5 else pytest.mark.slow) for r in FILLET_RATIOS])
def test_root_stress_concentration_of_an_inclined_root_within_15_percent_of_the_continuum(ratio):
    """The acute-side fillet of a root inclined as Table 2's inner one concentrates more (the chart
    is for a square shoulder): the formula stays within the bar, on the low side."""
    _, square = converged_fillet(ratio, "moment")
    _, inclined = converged_fillet(ratio, "moment", TABLE2_ROOT_INCLINATION_DEG)
    assert inclined.solution.kt > square.solution.kt
    x, y = inclined.solution.peak_location_mm
    assert y > 0  # on the acute side
    kt = root_stress_concentration(ratio * H, H)
    assert kt == pytest.approx(inclined.solution.kt, rel=FILLET_TOLERANCE)
