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

#: a start over the stress limit is re-sized to this share of the H that would meet it
STRESS_SIZING = 0.98
#: searched on reduced root zones, the best design's torque at the design deflection on its direct
#: zones must lie within this of the reduced zones' (they agree within 1.6 % on nearby designs)
DIRECT_ZONE_TORQUE_TOLERANCE = 0.03


class CTEProblem(DesignProblem):
    """Candidate CTEs: torque curve, stress, fit and joint stiffness (module docstring)."""

    def __init__(self, study: Study, progress=None):
        super().__init__(study)
        self.requirements = study.requirements or Requirements()
        if self.settings.objective == "stiffness_range" and self.requirements.stiffness_range_Nmm_per_rad is None:
            raise StudyError("optimize: objective stiffness_range needs requirements.stiffness_range_Nmm_per_rad")
        self.allowed_stress_MPa = study.material.stress_limit_MPa / self.requirements.stress_safety_factor
        #: the stress the search holds the peak under: the allowed stress less optimize.stress_margin
        self.search_stress_MPa = self.allowed_stress_MPa * (1.0 - self.settings.stress_margin)
        self.progress = progress
        self.check_lines: list[str] = []
        self.zone_box = self.reduced_zone_box(self.start) if self.settings.root_zones == "reduced" else None
        self.zones = None if self.zone_box is None else self._fit_zones(study, self.zone_box)
        initial = self.curve(study)
        self.direction = stiffening_direction(initial)
        deflection = self.settings.design_deflection_rad
        if deflection is None:
            deflection = study.analysis.min_angle_rad if self.direction < 0 else study.analysis.max_angle_rad
        self.design_deflection_rad = deflection
        self.torque_scale_Nmm = abs(initial.torque_Nmm[initial.at(deflection)]) or 1.0

    def reduced_zone_box(self, centre) -> dict:
        """Design path -> (low, high): the bounds narrowed to ``centre`` (a scaled point) plus or minus
        REDUCED_ZONE_BOX of their span, where root_zones = "reduced" fits its zones."""
        box = {}
        for path, middle, low, high in zip(self.paths, self.lower + np.asarray(centre) * (self.upper - self.lower),
                                           self.lower, self.upper):
            reach = REDUCED_ZONE_BOX * (high - low)
            box[path] = (float(max(low, middle - reach)), float(min(high, middle + reach)))
        return box

    def _fit_zones(self, study: Study, box: dict):
        """The reduced root zones of ``study`` over ``box``, saying so on the progress line."""
        progress = self.progress
        report = None if progress is None else (
            lambda done, total: progress(f"reduced root zones: the FE of {done} of {total} sample designs done"))
        if progress:
            progress("reduced root zones: FE of the sample designs")
        zones = study.reduced_root_zones(box, report)
        if progress:
            progress("")
        return zones

    def refit_about(self, values: dict) -> bool:
        """Reduced root zones fitted again about ``values`` when they lie outside the box of the
        present fit (see :meth:`DesignProblem.refit_about`)."""
        if self.zones is None or all(low <= values[p] <= high for p, (low, high) in self.zone_box.items()):
            return False
        self.zone_box = self.reduced_zone_box(self.scaled(values))
        self.zones = self._fit_zones(self.study.with_values(values), self.zone_box)
        self.model_round += 1
        return True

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
        constraints = {"stress": 1.0 - peak / self.search_stress_MPa - CONSTRAINT_MARGIN}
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

    def stress_sized(self, z, evaluation):
        """The scaled point of ``z`` with H scaled by the search's stress limit / peak stress (within
        its bounds) when ``evaluation`` breaks that limit and H is a variable, else None: the bending stress of a spring turned
        through a given angle grows about as H, so one more curve brings a start near the limit."""
        peak = evaluation.metrics.get("peak_stress_MPa")
        if evaluation.error is not None or peak is None or evaluation.constraints.get("stress", 0.0) >= 0:
            return None
        values = dict(evaluation.values)
        if "cte.thickness_mm" not in self.settings.bounds:
            return None
        low, high = self.settings.bounds["cte.thickness_mm"]
        values["cte.thickness_mm"] = min(max(values["cte.thickness_mm"] * STRESS_SIZING * self.search_stress_MPa / peak,
                                             low), high)
        return self.scaled(values)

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
        """The beam model's validity failures (of its ``curve``) and the printability problems of
        ``study``; searched on reduced root zones, also the design's curve on its direct zones (the
        model ``validate`` judges): its peak stress above the allowed stress, or its torque at the
        design deflection off the search's by more than DIRECT_ZONE_TORQUE_TOLERANCE (figures in
        :attr:`check_lines`)."""
        found = [f"outside the beam model's validity domain: {c.text()}" for c in curve.validity.failed]
        found += [f"not printable: {p}" for p in check_printability(study.cte, study.export).problems]
        self.check_lines = []
        if self.zones is None:
            return found
        direct = study.torque_curve()
        if not direct.all_converged:
            return found + [f"its curve on direct root zones does not converge: {direct.failures[0]}"]
        at = curve.at(self.design_deflection_rad)
        torque, searched = float(direct.torque_Nmm[at]), float(curve.torque_Nmm[at])
        difference = torque / searched - 1.0
        peak = direct.peak_stress_MPa()
        self.check_lines.append(
            f"direct root zones (the model validate judges): torque {torque:.5g} N*mm at "
            f"{math.degrees(self.design_deflection_rad):+g} deg ({difference:+.1%} against the reduced zones), "
            f"peak stress {peak:.3g} MPa over the range (allowed {self.allowed_stress_MPa:.3g} MPa; the search "
            f"held {curve.peak_stress_MPa():.3g} MPa under {self.search_stress_MPa:.3g})")
        if peak > self.allowed_stress_MPa:
            found.append(f"on its direct root zones the peak stress is {peak:.3g} MPa, above the allowed "
                         f"{self.allowed_stress_MPa:.3g} MPa (raise optimize.stress_margin)")
        if abs(difference) > DIRECT_ZONE_TORQUE_TOLERANCE:
            found.append(f"on its direct root zones the torque differs by {difference:+.1%} from the reduced "
                         f"zones' (tolerance {DIRECT_ZONE_TORQUE_TOLERANCE:.0%})")
        return found
