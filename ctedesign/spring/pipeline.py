"""The chain from a study to its controller simulation: static curve, quadratic fit, hysteresis and
b1, then the elbow experiments. Pure functions of the study (no printing)."""

from dataclasses import dataclass

from ..errors import SolverError, StudyError
from ..mechanics.fitting import PolynomialFit, fit_curve, stiffening_direction
from ..elbow.joint import CTECharacteristic
from ..mechanics.cte_dynamics import (DampingIdentification, HysteresisLoop, HysteresisSettings, identify_damping,
                                     simulate_hysteresis)
from ..mechanics.curve import TorqueCurve
from ..mechanics.root_zone import CONTINUUM_ROOT_MODELS
from ..study.cte import Study


@dataclass
class CTEIdentification:
    """The static curve, its quadratic fit (a1, a2) and the hysteresis loop with its b1."""

    curve: TorqueCurve
    fit: PolynomialFit
    loop: HysteresisLoop
    damping: DampingIdentification


def static_curve(study: Study) -> TorqueCurve:
    """The study's torque curve; a failed point is an error for everything built on it."""
    curve = study.torque_curve()
    if not curve.all_converged:
        raise SolverError(f"{curve.failures[0]} (run `ctedesign curve` to see which points)")
    return curve


def study_hysteresis(study: Study, settings: HysteresisSettings, direction: int | None = None,
                     material=None) -> HysteresisLoop:
    """The hysteresis run of the study's spring (its material unless given) with its beam ends held
    by the study's root model, as its static curve's are."""
    analysis = study.analysis
    zones = study.root_zones() if analysis.root_model in CONTINUUM_ROOT_MODELS else None
    return simulate_hysteresis(study.cte, material or study.material, settings, direction=direction,
                               root_model=analysis.root_model, root_zones=zones, root_fillet_mm=study.root_fillet_mm,
                               stress_model=analysis.stress_model, section_model=analysis.effective_section_model)


def identify_cte(study: Study, curve: TorqueCurve | None = None, progress=None) -> CTEIdentification:
    """Fit a1, a2 on the static curve and identify b1 from the study's hysteresis run, whose beam
    ends are held by the study's root model as the curve's are; ``progress(text)`` names each
    stage as it starts."""
    if not study.material.retardation_time_s:
        raise StudyError(f"material {study.material.name} has no retardation_time_s: no damping to simulate")
    if progress:
        progress("static curve")
    curve = curve or static_curve(study)
    fit = fit_curve(curve)
    settings = study.hysteresis or HysteresisSettings(elements=study.analysis.elements)
    if progress:
        progress(f"hysteresis loop, {settings.ramp_cycles + settings.cycles} cycles")
    loop = study_hysteresis(study, settings, direction=stiffening_direction(curve))
    return CTEIdentification(curve=curve, fit=fit, loop=loop, damping=identify_damping(loop))


def elbow_control_study(study: Study, cases, uncertainties, plant_model: str = "curve", progress=None,
                        experiments=("sine", "step")):
    """(ElbowControlResult, CTEIdentification): the Sect. 6 experiments of the study's elbow.

    ``plant_model`` "curve" (the simulated CTE curve, the default) or "quadratic" (the fit: the
    controller's own model, for checking that an exact model tracks exactly).
    """
    from ..elbow.control import QuadraticCTE, TabulatedCTE
    from ..elbow.experiments import (ElbowControlSettings, device_plant, nominal_model,
                                            run_elbow_experiments, stiffness_setpoints)
    from ..elbow.joint import AntagonisticJoint

    if study.elbow is None:
        raise StudyError("the study has no [elbow] table (device inertias, motors and gears)")
    identified = identify_cte(study)
    b1 = identified.damping.b1_Nmms_per_rad
    fit = identified.fit
    simulated = CTECharacteristic.from_curve(identified.curve, fit.direction)
    if plant_model == "curve":
        cte = TabulatedCTE.from_characteristic(simulated)
    elif plant_model == "quadratic":
        cte = QuadraticCTE(fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2, fit.range_rad)
    else:
        raise StudyError(f"unknown plant model {plant_model!r} (curve or quadratic)")
    model = nominal_model(study.elbow, fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2, b1)
    plant = device_plant(study.elbow, cte, b1)
    settings = study.elbow_control or ElbowControlSettings()
    result = run_elbow_experiments(plant, model, settings, cases, uncertainties, experiments, progress)
    result.setpoints = stiffness_setpoints(AntagonisticJoint(simulated), model, settings, experiments, fit)
    return result, identified
