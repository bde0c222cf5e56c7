"""An independent solver of the same discretisation (benches/newton_bound.py, the yardstick of
benches/bench_core.py) against the Exudyn model: the same nodes and elements give the same torques."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from ctedesign.mechanics import AnalysisSettings, BeamModel, BeamSection, torque_curve

BOUND = Path(__file__).resolve().parent.parent / "benches" / "newton_bound.py"


@pytest.fixture(scope="module")
def bound():
    """The bound as plain Python (no numba compilation in the test run)."""
    patch = pytest.MonkeyPatch()
    patch.setenv("NEWTON_BOUND_PLAIN_PYTHON", "1")
    spec = importlib.util.spec_from_file_location("newton_bound_plain", BOUND)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    patch.undo()
    assert not module.COMPILED
    return module


@pytest.mark.parametrize("root_model", ["elastic", "rigid"])
def test_the_newton_bound_reproduces_the_exudyn_torques(tpu_study, bound, root_model):
    # the bound's beam has one section along its length: the plane-stress section (the wide strip's
    # factors vary along the beam)
    settings = AnalysisSettings(max_angle_rad=math.radians(6), step_rad=math.radians(1), elements=40,
                                root_model=root_model, section_model="plane_stress")
    section = BeamSection.of(tpu_study.cte, tpu_study.material)
    model = BeamModel(tpu_study.cte, section, settings.elements, settings.bend_refinement_mm, root_model=root_model,
                      section_model=settings.effective_section_model)
    root_k = model.root_stiffness_Nmm_per_rad
    curve = torque_curve(tpu_study.cte, tpu_study.material, settings)
    scale = np.abs(curve.torque_per_beam_Nmm).max()
    # at the product's Newton tolerances: the curves agree to what those tolerances leave
    torque, _ = bound.curve_torques(model.reference_mm, section, settings.angles(), root_stiffness_Nmm_per_rad=root_k)
    assert np.abs(torque - curve.torque_per_beam_Nmm).max() <= 1e-8 * scale
    # both solved to round-off (Exudyn by full Newton from each of its equilibria): the same model
    exact, _ = bound.curve_torques(model.reference_mm, section, settings.angles(), 0.0, 0.0, root_k)
    newton = model._settings.staticSolver.newton
    newton.useModifiedNewton, newton.relativeTolerance = False, 1e-30
    newton.absoluteTolerance = 1e-12 * section.axial_stiffness_N
    model.reset()
    polished = []
    for angle in settings.branch(settings.max_angle_rad)[1:]:
        model.advance(float(angle), settings.step_rad)
        coordinates, reaction = model.snapshot()
        polished.append(model.recover(coordinates[None], reaction[None])["torque_Nmm"][0])
    positive = settings.angles() > 0
    assert np.abs(exact[positive] - polished).max() <= 1e-10 * scale
