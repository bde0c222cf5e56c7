"""Elastic beam roots (O'Donnell's root rotation) against the plane-stress continuum of radial bars
between the Table 1 rings, where rigid clamps are too stiff; energy consistency with the root springs."""

import math

import numpy as np
import pytest

from ctedesign.geometry import CTEDesign
from ctedesign.geometry.outline import OutlineOptions
from ctedesign.materials import builtin_material
from ctedesign.mechanics import AnalysisSettings, BeamModel, BeamSection, torque_curve
from ctedesign.study.cte import Study

from .conftest import RINGS

PROBE = math.radians(0.5)


def radial_bars(thickness_mm):
    return CTEDesign(beams=3, width_mm=10.0, thickness_mm=thickness_mm,
                     control_points=((10.0, 0.3), (25.0, 0.3), (41.0, 0.3)), **RINGS)


def hub_stiffness(design, root_model):
    """The beam model's small-strain hub stiffness with the plane-stress section (its referee here is
    the plane-stress continuum)."""
    settings = AnalysisSettings(max_angle_rad=PROBE, step_rad=PROBE, elements=40, root_model=root_model,
                                section_model="plane_stress")
    return torque_curve(design, builtin_material("ABS"), settings).torque_Nmm[-1] / PROBE


def continuum_hub_stiffness(design, fine_per_thickness):
    from ctedesign.spring.verify import build_model

    study = Study("radial", design, builtin_material("ABS"), AnalysisSettings(),
                  export=OutlineOptions(root_fillet_mm=0.0))
    return build_model(study, design.thickness_mm * fine_per_thickness).linear(PROBE).torque_Nmm / PROBE


@pytest.mark.parametrize("thickness_mm", [3.0, pytest.param(1.5, marks=pytest.mark.slow),
                                          pytest.param(1.0, marks=pytest.mark.slow)])
def test_elastic_roots_match_the_continuum_where_rigid_clamps_are_too_stiff(thickness_mm):
    design = radial_bars(thickness_mm)
    continuum = continuum_hub_stiffness(design, 1 / 6)
    elastic, rigid = hub_stiffness(design, "elastic"), hub_stiffness(design, "rigid")
    # measured: elastic/continuum 0.992, 1.005, 1.017 and rigid/continuum 1.22, 1.12, 1.10 for H = 3, 1.5, 1
    assert elastic == pytest.approx(continuum, rel=0.02)
    assert rigid > 1.08 * continuum


def test_root_springs_keep_torque_the_derivative_of_strain_energy(tpu_study):
    model = BeamModel(tpu_study.cte, BeamSection.of(tpu_study.cte, tpu_study.material), elements=40,
                      root_model="elastic")
    model.reset()
    delta = 1e-4
    for angle in (-math.radians(10), math.radians(10)):
        torque = model.solve(angle, math.radians(1)).torque_Nmm
        plus = model.solve(angle + delta, math.radians(1)).strain_energy_Nmm
        minus = model.solve(angle - delta, math.radians(1)).strain_energy_Nmm
        assert torque == pytest.approx((plus - minus) / (2 * delta), rel=2e-4)


def test_elastic_roots_soften_the_thick_tpu_spring_about_as_the_continuum_found(tpu_study):
    import dataclasses

    sharp = tpu_study.replace_export(root_fillet_mm=0.0)  # the outline CalculiX was run on
    rigid = sharp.torque_curve()
    assert tpu_study.analysis.root_model == "rigid"
    # the root compliance alone: the plane-stress section throughout
    elastic = sharp.torque_curve(dataclasses.replace(tpu_study.analysis, root_model="elastic",
                                                     section_model="plane_stress"))
    i = rigid.at(-math.radians(15))
    # CalculiX (issue 11): elastic rings make this spring 14-17 % softer than rigid ones
    assert 0.80 < elastic.torque_Nmm[i] / rigid.torque_Nmm[i] < 0.88
    # the default fillets (1.75 mm) stiffen the printed roots again
    filleted = tpu_study.torque_curve(dataclasses.replace(tpu_study.analysis, root_model="elastic",
                                                          section_model="plane_stress"))
    assert elastic.torque_Nmm[i] / rigid.torque_Nmm[i] < filleted.torque_Nmm[i] / rigid.torque_Nmm[i] < 1.0


def test_fillets_thicken_only_the_elements_at_the_roots(tpu_study):
    from ctedesign.mechanics.beam_section import fillet_profile_mm

    assert fillet_profile_mm(0.0, 1.5) == pytest.approx(1.5) and fillet_profile_mm(1.5, 1.5) == 0.0
    model = BeamModel(tpu_study.cte, BeamSection.of(tpu_study.cte, tpu_study.material), elements=40,
                      root_fillet_mm=1.75, root_model="elastic")
    scale = model.element_stiffness_scale
    near = (model.node_arc_mm[:-1] < 1.75) | (model.node_arc_mm[1:] > model.node_arc_mm[-1] - 1.75)
    assert np.all(scale["bending"][near] > 1.0) and np.all(scale["bending"][~near] == 1.0)
    assert np.all(scale["bending"] >= scale["axial"])  # H^3 grows faster than H
    rigid = BeamModel(tpu_study.cte, BeamSection.of(tpu_study.cte, tpu_study.material), elements=40,
                      root_fillet_mm=1.75, root_model="rigid")
    assert np.all(rigid.element_stiffness_scale["bending"] == 1.0)
