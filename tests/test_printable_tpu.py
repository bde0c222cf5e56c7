"""The printable TPU elbow spring (studies/elbow_tpu_printable.toml): inside the beam model's
validity domain, within the stress limit with curved-bar and fillet stress, printable as exported,
passing `validate` with the elbow's requirements; against the Table 2 spring."""

import dataclasses
import math

import pytest

from ctedesign.spring.export import export_study
from ctedesign.optimize.core import optimize_study
from ctedesign.study.cte import load_study
from ctedesign.elbow.validation import validate_study

from .conftest import DEG15, STUDIES

PRINTABLE = STUDIES / "elbow_tpu_printable.toml"


@pytest.fixture(scope="module")
def printable():
    return load_study(PRINTABLE)


@pytest.fixture(scope="module")
def printable_curve(printable):
    return printable.torque_curve()


@pytest.fixture(scope="module")
def plane_section_curve(printable):
    """The curve with the plane-stress beam section instead of the default wide strip."""
    return printable.torque_curve(dataclasses.replace(printable.analysis, section_model="plane_stress"))


def stiffening(curve):
    """Stiffness at -15 deg over stiffness at 0 (the Table 2 spring stiffens clockwise)."""
    stiffness = curve.stiffness_Nmm_per_rad
    return stiffness[curve.at(-DEG15)] / stiffness[curve.at(0.0)]


def test_the_printable_spring_keeps_the_paper_envelope_and_the_product_models(printable, tpu_study):
    design, paper = printable.cte, tpu_study.cte
    assert (design.beams, design.width_mm) == (paper.beams, paper.width_mm) == (4, 10.0)
    for ring in ("bore_radius_mm", "inner_ring_radius_mm", "outer_ring_inner_radius_mm", "outer_ring_radius_mm"):
        assert getattr(design, ring) == getattr(paper, ring)
    assert printable.material.name == "TPU" and printable.material.stress_limit_MPa == 8.0
    assert printable.analysis.stress_model == "curved_beam" and printable.analysis.root_model == "continuum_3d"
    assert printable.root_fillet_mm > 0


def test_the_printable_spring_is_inside_the_domain_and_exports(printable, printable_curve):
    curve = printable_curve
    assert curve.all_converged and curve.validity.inside, curve.validity.summary()
    result = export_study(printable)
    assert result.printable, result.problems


def test_the_printable_spring_is_within_its_stress_limit(printable_curve):
    # the model it was optimised on: curved-bar stress, the wide-strip section, 3D root zones
    assert printable_curve.peak_stress_MPa() <= 8.0


def test_the_wide_strip_reads_the_printable_spring_stiffer_and_more_stressed(printable_curve, plane_section_curve):
    assert plane_section_curve.peak_stress_MPa() < printable_curve.peak_stress_MPa()
    i = printable_curve.at(math.radians(7.5))
    assert 1.02 < printable_curve.torque_Nmm[i] / plane_section_curve.torque_Nmm[i] < 1.045  # measured 1.031


def test_the_printable_spring_passes_validate_with_the_elbow_requirements(printable, printable_curve, tpu_study):
    assert printable.requirements == tpu_study.requirements
    result = validate_study(printable, curve=printable_curve)
    assert result.passed, [c.name for c in result.checks if not c.passed]


def test_the_printable_spring_beside_table2(printable_curve, tpu_study):
    table2 = tpu_study.torque_curve()
    # the paper's design torque (2000 N*mm per spring at 15 deg, stiffening side) and Table 2's stiffening
    assert abs(printable_curve.torque_Nmm[printable_curve.at(-DEG15)]) >= 2000.0
    assert stiffening(printable_curve) > stiffening(table2)


@pytest.mark.reproduce
def test_the_shipped_optimisation_produces_the_printable_spring(request, printable):
    """From the Sobol start, 204 evaluations with 3D root zones, about 25 min on one core: run with
    -m reproduce."""
    if "reproduce" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("the printable spring's optimisation runs with -m reproduce")
    result = optimize_study(load_study(STUDIES / "optimize_printable_tpu.toml"))
    assert result.verdict == "FEASIBLE"
    for path, value in result.best.values.items():
        assert value == pytest.approx(printable.value(path), rel=1e-6, abs=1e-9)
