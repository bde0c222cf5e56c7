"""The CTE in the optimizer: thickness, width and interior control points of a CTE study.

:class:`CTEProblem` simulates the torque curve of the candidate CTE over
the study's analysis range (both directions); its constraints:

- ``stress``: 1 - peak stress / allowed stress - CONSTRAINT_MARGIN (the allowed stress is
  the material limit, divided by the requirements' safety factor when the study has one), over the
  whole range;
- for ``stiffness_range`` also ``stiffness_low`` and ``stiffness_high`` (relative margins of the
  reachable joint stiffness against the required range), ``torque_held`` (the external torque is
  held at every needed setting) and ``motor_torque`` when a motor limit is required; the objective
  is the stress margin at the needed settings.
"""

import math

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import CtedesignError, StudyError
from ..mechanics.fitting import fit_curve, stiffening_direction
from ..elbow.joint import CTECharacteristic
from ..geometry.printability import check_printability
from ..mechanics.curve import TorqueCurve
from ..mechanics.validity import bend_margin
from ..study.cte import Study
from ..study.optimize_settings import REDUCED_ZONE_BOX
from ..elbow.validation import MESH_REFINEMENT, Requirements, validate_joint
from ..mechanics.beam_section import MAX_ELEMENTS
from .core import CONSTRAINT_MARGIN, FEASIBILITY_TOLERANCE, DesignProblem, Evaluation


class CTEProblem(DesignProblem):
    """Candidate CTEs: torque curve, stress, fit and joint stiffness (module docstring)."""

    def __init__(self, study: Study):
        super().__init__(study)
        self.requirements = study.requirements or Requirements()
        if self.settings.objective == "stiffness_range" and self.requirements.stiffness_range_Nmm_per_rad is None:
            raise StudyError("optimize: objective stiffness_range needs requirements.stiffness_range_Nmm_per_rad")
        self.allowed_stress_MPa = study.material.stress_limit_MPa / self.requirements.stress_safety_factor
        self.zones = study.reduced_root_zones(self.reduced_zone_box()) if self.settings.root_zones == "reduced" else None
        initial = self.curve(study)
        self.direction = stiffening_direction(initial)
        deflection = self.settings.design_deflection_rad
        if deflection is None:
            deflection = study.analysis.min_angle_rad if self.direction < 0 else study.analysis.max_angle_rad
        self.design_deflection_rad = deflection
        self.torque_scale_Nmm = abs(initial.torque_Nmm[initial.at(deflection)]) or 1.0

    def reduced_zone_box(self) -> dict:
        """Design path -> (low, high): the bounds narrowed to the start plus or minus REDUCED_ZONE_BOX
        of their span, where root_zones = "reduced" fits its zones."""
        box = {}
        for path, start, low, high in zip(self.paths, self.lower + self.start * (self.upper - self.lower),
                                          self.lower, self.upper):
            reach = REDUCED_ZONE_BOX * (high - low)
            box[path] = (float(max(low, start - reach)), float(min(high, start + reach)))
        return box

    def curve(self, study: Study) -> TorqueCurve:
        if self.zones is None:
            return study.torque_curve()
        from ..continuum.root_zones import using_reduced_zones  # FE libraries only for continuum roots

        with using_reduced_zones(self.zones):
            return study.torque_curve()

    def score(self, values, candidate: Study) -> Evaluation:
        curve = self.curve(candidate)
        if not curve.all_converged:
            raise CtedesignError(curve.failures[0])
        peak = curve.peak_stress_MPa()
        torque = float(curve.torque_Nmm[curve.at(self.design_deflection_rad)])
        fit = fit_curve(curve, 2, direction=self.direction)
        metrics = {"torque_at_design_deflection_Nmm": torque, "torque_per_beam_at_design_deflection_Nmm":
                   torque / candidate.cte.beams, "peak_stress_MPa": peak,
                   "a1_Nmm_per_rad": fit.a1_Nmm_per_rad, "a2_Nmm_per_rad2": fit.a2_Nmm_per_rad2,
                   "a2_over_a1_per_rad": fit.a2_Nmm_per_rad2 / fit.a1_Nmm_per_rad}
        constraints = {"stress": 1.0 - peak / self.allowed_stress_MPa - CONSTRAINT_MARGIN}
        settings = self.settings
        constraints.update(self.design_constraints(candidate, curve))
        if settings.objective == "max_torque":
            objective = -abs(torque) / self.torque_scale_Nmm
        elif settings.objective == "target_coefficients":
            terms = [(metrics[key], target) for key, target in (
                ("a1_Nmm_per_rad", settings.target_a1_Nmm_per_rad),
                ("a2_Nmm_per_rad2", settings.target_a2_Nmm_per_rad2),
                ("a2_over_a1_per_rad", settings.target_a2_over_a1_per_rad)) if target is not None]
            objective = float(sum(((value - target) / target) ** 2 for value, target in terms))
            metrics["target_error"] = max(abs((value - target) / target) for value, target in terms)
        elif settings.objective == "target_curve":
            angles, targets = np.array(settings.target_torque_Nmm).T
            interpolated = CubicSpline(curve.angle_rad, curve.torque_Nmm)(angles)
            objective = float(np.sqrt(np.mean((interpolated - targets) ** 2)) / np.abs(targets).max())
            metrics["target_curve_rms_Nmm"] = objective * float(np.abs(targets).max())
            metrics["target_error"] = objective
        else:
            result = validate_joint(CTECharacteristic.from_curve(curve, self.direction), candidate.material,
                                    self.requirements)
            lo, hi = self.requirements.stiffness_range_Nmm_per_rad
            reach_lo, reach_hi = result.reachable_stiffness_Nmm_per_rad or (math.inf, -math.inf)
            constraints["stiffness_low"] = (lo - reach_lo) / lo if math.isfinite(reach_lo) else -1.0
            constraints["stiffness_high"] = (reach_hi - hi) / hi if math.isfinite(reach_hi) else -1.0
            rows = {c.name.split(" (")[0]: c for c in result.checks}
            # the same keys for every candidate (SLSQP fixes them at the start); a row that
            # validate_joint leaves out (no needed setting in reach) counts as violated
            held = rows.get("external torque held at every needed setting")
            if self.requirements.external_torque_Nmm > 0:
                constraints["torque_held"] = (held.margin / self.requirements.external_torque_Nmm
                                              if held is not None and math.isfinite(held.margin) else -1.0)
            motor = rows.get("motor torque")
            if self.requirements.motor_torque_limit_Nmm is not None:
                constraints["motor_torque"] = (motor.margin / self.requirements.motor_torque_limit_Nmm
                                               if motor is not None and math.isfinite(motor.margin) else -1.0)
            stress = rows.get("peak CTE stress")
            margin = stress.margin if stress is not None and math.isfinite(stress.margin) else -self.allowed_stress_MPa
            objective = -margin / self.allowed_stress_MPa
            metrics.update(reachable_stiffness_Nmm_per_rad=[reach_lo, reach_hi], stress_margin_MPa=margin)
        return Evaluation(values, objective, constraints, metrics)

    def design_constraints(self, candidate: Study, curve: TorqueCurve) -> dict:
        """The enforced [optimize] design_checks as constraints (>= 0 feasible, relative margins)."""
        checks, constraints = self.settings.design_checks, {}
        if "bend_radius" in checks:
            constraints["bend_radius"] = bend_margin(candidate.cte, 2.0 * self.settings.min_bend_radius_per_thickness)
        if "validity" in checks:
            others = [c.margin for c in curve.validity.checks if not c.name.startswith("tightest bend")]
            constraints["validity"] = min(others)
        if "printable" in checks:
            printability = check_printability(candidate.cte, candidate.export, sizes=False)
            margin = printability.margin(candidate.cte)
            constraints["printable"] = margin if printability.printable or margin < 0 else -1.0
        # kept a little inside the bounds, as the stress: the result must pass the strict checks
        return {name: value - CONSTRAINT_MARGIN for name, value in constraints.items()}

    def mesh_check(self, study: Study, best: Evaluation) -> dict:
        """The best design scored on MESH_REFINEMENT times its beam elements (a full curve: one
        evaluation's cost at the finer mesh); which constraints change between held and violated
        there (held: down to FEASIBILITY_TOLERANCE, as for the search)."""
        elements = study.analysis.elements
        refined_elements = min(MESH_REFINEMENT * elements, MAX_ELEMENTS)
        try:
            refined = self.score(best.values, study.replace_analysis(elements=refined_elements))
        except CtedesignError as error:
            return {"elements": elements, "refined_elements": refined_elements, "constraints": None,
                    "changed": [f"the curve ({error})"]}
        def held(margin):
            return margin >= -FEASIBILITY_TOLERANCE

        changed = [name for name, margin in best.constraints.items()
                   if held(margin) != held(refined.constraints.get(name, -1.0))]
        return {"elements": elements, "refined_elements": refined_elements, "constraints": refined.constraints,
                "changed": changed}

    def caveats(self, study: Study, curve: TorqueCurve) -> list[str]:
        """The beam model's validity failures (of its ``curve``) and the printability problems of ``study``."""
        found = [f"outside the beam model's validity domain: {c.text()}" for c in curve.validity.failed]
        found += [f"not printable: {p}" for p in check_printability(study.cte, study.export).problems]
        return found
