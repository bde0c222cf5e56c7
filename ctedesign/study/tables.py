"""The tables of a CTE study, each read into its dataclass: [cte], [material], [analysis], [print],
[export], [requirements], [hysteresis], [elbow] and [elbow_control]; the [optimize] solver options and
bounds (shared with the wrist study). Unknown keys are refused, naming the table.
"""

import dataclasses
import math

from ..errors import StudyError
from ..elbow.control import ElbowDevice
from ..elbow.experiments import ElbowControlSettings
from ..geometry.cte import CTEDesign, PrintLimits
from ..geometry.envelope import RING_RADII, DesignEnvelope
from ..geometry.outline import BoltCircle, OutlineOptions
from ..materials import Material, builtin_material
from ..mechanics.cte_dynamics import HysteresisSettings
from ..mechanics.beam_section import ROOT_MODELS, STRESS_MODELS, AnalysisSettings
from ..mechanics.wide_section import SECTION_MODELS
from ..elbow.validation import Requirements
from .reading import _angle, _angles, _is_number, _number, _pair, _pairs, _reject_unknown, _whole

_CTE_KEYS = ("beams", "width_mm", "thickness_mm", "control_points", "bore_radius_mm",
             "inner_ring_radius_mm", "outer_ring_inner_radius_mm", "outer_ring_radius_mm")
_MATERIAL_KEYS = ("name", "E_MPa", "nu", "stress_limit_MPa", "density_t_per_mm3", "damping_Ns_per_mm",
                  "retardation_time_s")
_ANALYSIS_ANGLES = ("max_angle", "min_angle", "step")
_ANALYSIS_KEYS = tuple(f"{a}_{u}" for a in _ANALYSIS_ANGLES for u in ("deg", "rad")) + (
    "elements", "bend_refinement_mm", "stress_model", "root_model", "section_model")
_PRINT_KEYS = ("nozzle_mm", "min_wall_mm", "min_gap_mm")
_REQUIREMENT_KEYS = ("stiffness_range_Nmm_per_rad", "external_torque_Nmm", "motor_torque_limit_Nmm",
                     "stress_safety_factor", "range_of_motion_deg", "range_of_motion_rad",
                     "motor_travel_deg", "motor_travel_rad")
_HYSTERESIS_KEYS = ("amplitude_deg", "amplitude_rad", "frequency_Hz", "ramp_cycles", "cycles", "steps_per_cycle",
                    "elements")
#: [elbow] key -> (ElbowDevice field, factor to internal units, unit)
_ELBOW_KEYS = {
    "forearm_mass_g": ("forearm_mass_t", 1e-6, "g"),
    "forearm_length_mm": ("forearm_length_mm", 1.0, "mm"),
    "payload_mass_g": ("payload_mass_t", 1e-6, "g"),
    "payload_arm_mm": ("payload_arm_mm", 1.0, "mm"),
    "motor_rotor_inertia_gcm2": ("motor_rotor_inertia_t_mm2", 1e-4, "g*cm^2"),
    "motor_rated_torque_mNm": ("motor_rated_torque_Nmm", 1.0, "mN*m"),
    "transmission_efficiency": ("transmission_efficiency", 1.0, ""),
    "link_damping_Nmms_per_rad": ("link_damping_Nmms_per_rad", 1.0, "N*mm*s/rad"),
    "gravity_mm_per_s2": ("gravity_mm_per_s2", 1.0, "mm/s^2"),
}
_ELBOW_RATIOS = ("gearbox_ratio", "bevel_ratio")
_ELBOW_CONTROL_NUMBERS = {
    "position_pole_rad_per_s": "rad/s", "stiffness_pole_rad_per_s": "rad/s", "step_s": "s", "duration_s": "s",
    "sine_frequency_Hz": "Hz", "sine_ramp_s": "s", "stiffness_initial_Nmm_per_rad": "N*mm/rad",
    "transition_s": "s", "velocity_noise_rad_per_s": "rad/s"}
_ELBOW_CONTROL_KEYS = tuple(_ELBOW_CONTROL_NUMBERS) + (
    "sample_rate_Hz", "sine_amplitude_deg", "sine_amplitude_rad", "position_steps_deg", "position_steps_rad",
    "stiffness_steps_Nmm_per_rad", "position_noise_deg", "position_noise_rad", "seed", "pole_placement")
_EXPORT_LENGTHS = ("tolerance_mm", "root_fillet_mm", "keyway_width_mm", "keyway_depth_mm",
                   "protrusion_width_mm", "protrusion_height_mm")
_EXPORT_ANGLES = ("keyway_angle", "protrusion_angle", "inner_bolt_angle", "outer_bolt_angle")
_EXPORT_BOLT_LENGTHS = tuple(f"{ring}_bolt_{what}_mm" for ring in ("inner", "outer")
                             for what in ("diameter", "radius"))
_EXPORT_KEYS = (_EXPORT_LENGTHS + ("protrusions", "inner_bolts", "outer_bolts") + _EXPORT_BOLT_LENGTHS
                + tuple(f"{a}_{u}" for a in _EXPORT_ANGLES for u in ("deg", "rad")))


def _requirements(table: dict) -> Requirements:
    if not isinstance(table, dict):
        raise StudyError("[requirements] must be a table")
    _reject_unknown(table, _REQUIREMENT_KEYS, "requirements.")
    values = {}
    if "stiffness_range_Nmm_per_rad" in table:
        values["stiffness_range_Nmm_per_rad"] = _pair(table, "stiffness_range_Nmm_per_rad", "requirements", "N*mm/rad")
    for key, unit in (("external_torque_Nmm", "N*mm"), ("motor_torque_limit_Nmm", "N*mm"),
                      ("stress_safety_factor", "")):
        if key in table:
            values[key] = _number(table, key, "requirements.", unit)
    rom = _angle(table, "range_of_motion", "requirements")
    if rom is not None:
        if not (isinstance(rom, list) and len(rom) == 2):
            raise StudyError("requirements.range_of_motion_deg must be [low, high]")
        values["range_of_motion_rad"] = tuple(rom)
    travel = _angle(table, "motor_travel", "requirements")
    if travel is not None:
        if isinstance(travel, list):
            raise StudyError("requirements.motor_travel_deg must be one number")
        values["motor_travel_rad"] = travel
    return Requirements(**values)


def optimize_solver_options(table: dict) -> dict:
    """The solver keys of an ``[optimize]`` table (method, seed, max_iterations, workers,
    population), shared by CTE and wrist studies."""
    values = {}
    if "method" in table:
        values["method"] = table["method"]
    for key in ("seed", "max_iterations", "workers", "population"):
        if key in table:
            values[key] = _whole(table, key, "optimize.")
    return values


def optimize_bounds(variables, check_path) -> dict:
    """``[optimize.variables]`` as path -> (low, high); ``check_path(path)`` raises for a path that
    cannot be optimised."""
    if not isinstance(variables, dict) or not variables:
        raise StudyError("optimize.variables must be a table of design paths with [low, high] bounds, "
                         'e.g. "cte.thickness_mm" = [0.8, 10.0]')
    bounds = {}
    for path in variables:
        check_path(path)
        lo, hi = _pair(variables, path, "optimize.variables", "the path's unit")
        if not lo < hi:
            raise StudyError(f"optimize.variables.{path}: low must be below high, got [{lo}, {hi}]")
        bounds[path] = (lo, hi)
    return bounds


def _cte(table: dict, limits: PrintLimits) -> CTEDesign | DesignEnvelope:
    """The design, or without thickness_mm and control_points the envelope of a requirement."""
    _reject_unknown(table, _CTE_KEYS, "cte.")
    design_keys = ("thickness_mm", "control_points")
    if not any(key in table for key in design_keys):
        for key in ("beams", "width_mm") + RING_RADII:
            if key not in table:
                raise StudyError(f"missing key cte.{key}")
        return DesignEnvelope(beams=_whole(table, "beams", "cte."), print_limits=limits,
                              **{k: _number(table, k, "cte.", "mm") for k in ("width_mm",) + RING_RADII})
    for key in _CTE_KEYS:
        if key not in table:
            hint = (" (or leave out both thickness_mm and control_points: a requirement for optimize)"
                    if key in design_keys else "")
            raise StudyError(f"missing key cte.{key}{hint}")
    points = table["control_points"]
    if not isinstance(points, list) or not all(
        isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in points
    ):
        raise StudyError("cte.control_points must be a list of [r_mm, phi_rad] number pairs")
    beams = _whole(table, "beams", "cte.")
    values = {k: _number(table, k, "cte.", "mm") for k in _CTE_KEYS if k.endswith("_mm")}
    return CTEDesign(beams=beams, control_points=tuple(map(tuple, points)), print_limits=limits, **values)


def _material(table: dict) -> Material:
    _reject_unknown(table, _MATERIAL_KEYS, "material.")
    units = {"E_MPa": "MPa", "nu": "", "stress_limit_MPa": "MPa", "density_t_per_mm3": "t/mm^3",
             "damping_Ns_per_mm": "N*s/mm", "retardation_time_s": "s"}
    overrides = {k: _number(table, k, "material.", units[k]) for k in table if k != "name"}
    if "name" in table:
        base = builtin_material(table["name"])
        if not overrides:
            return base
        return dataclasses.replace(base, name=f"{base.name} (modified)", source="study file", **overrides)
    for key in ("E_MPa", "nu", "stress_limit_MPa"):
        if key not in overrides:
            raise StudyError(f"material: give a built-in name or {key} (missing key material.{key})")
    return Material(name="custom", source="study file", **overrides)


def _analysis(table: dict) -> AnalysisSettings:
    _reject_unknown(table, _ANALYSIS_KEYS, "analysis.")
    values = _angles(table, _ANALYSIS_ANGLES, "analysis.")
    if "elements" in table:
        values["elements"] = _whole(table, "elements", "analysis.")
    if "bend_refinement_mm" in table:
        values["bend_refinement_mm"] = _number(table, "bend_refinement_mm", "analysis.", "mm")
    for key, allowed in (("stress_model", STRESS_MODELS), ("root_model", ROOT_MODELS),
                         ("section_model", SECTION_MODELS)):
        if key in table:
            if table[key] not in allowed:
                raise StudyError(f"analysis.{key} must be one of {', '.join(repr(m) for m in allowed)}, "
                                 f"got {table[key]!r}")
            values[key] = table[key]
    return AnalysisSettings(**values)


def _export(table: dict) -> OutlineOptions:
    _reject_unknown(table, _EXPORT_KEYS, "export.")
    values = {k: _number(table, k, "export.", "mm") for k in _EXPORT_LENGTHS if k in table}
    angles = _angles(table, _EXPORT_ANGLES, "export.")
    for name in ("keyway_angle_rad", "protrusion_angle_rad"):
        if name in angles:
            values[name] = angles[name]
    if "protrusions" in table:
        values["protrusions"] = _whole(table, "protrusions", "export.")
    for ring in ("inner", "outer"):
        bolts = {}
        if f"{ring}_bolts" in table:
            bolts["count"] = _whole(table, f"{ring}_bolts", "export.")
        for what in ("diameter", "radius"):
            key = f"{ring}_bolt_{what}_mm"
            if key in table:
                bolts[f"{what}_mm"] = _number(table, key, "export.", "mm")
        if f"{ring}_bolt_angle_rad" in angles:
            bolts["angle_rad"] = angles[f"{ring}_bolt_angle_rad"]
        values[f"{ring}_bolts"] = BoltCircle(**bolts)
    return OutlineOptions(**values)


def _hysteresis(table: dict) -> HysteresisSettings:
    _reject_unknown(table, _HYSTERESIS_KEYS, "hysteresis.")
    values = {}
    amplitude = _angle(table, "amplitude", "hysteresis")
    if amplitude is not None:
        if isinstance(amplitude, list):
            raise StudyError("hysteresis.amplitude_deg must be one number")
        values["amplitude_rad"] = amplitude
    if "frequency_Hz" in table:
        values["frequency_Hz"] = _number(table, "frequency_Hz", "hysteresis.", "Hz")
    for key in ("ramp_cycles", "cycles", "steps_per_cycle", "elements"):
        if key in table:
            values[key] = _whole(table, key, "hysteresis.")
    return HysteresisSettings(**values)


def _elbow(table: dict) -> ElbowDevice:
    _reject_unknown(table, tuple(_ELBOW_KEYS) + _ELBOW_RATIOS, "elbow.")
    values = {}
    for key, (name, factor, unit) in _ELBOW_KEYS.items():
        if key in table:
            values[name] = _number(table, key, "elbow.", unit) * factor
    for key in ("forearm_mass_g", "forearm_length_mm", "motor_rotor_inertia_gcm2", "motor_rated_torque_mNm"):
        if key not in table:
            raise StudyError(f"missing key elbow.{key}")
    ratio = 1.0
    for key in _ELBOW_RATIOS:
        if key in table:
            ratio *= _number(table, key, "elbow.", "")
    return ElbowDevice(gear_ratio=ratio, **values)


def _elbow_control(table: dict) -> ElbowControlSettings:
    _reject_unknown(table, _ELBOW_CONTROL_KEYS, "elbow_control.")
    values = {key: _number(table, key, "elbow_control.", unit)
              for key, unit in _ELBOW_CONTROL_NUMBERS.items() if key in table}
    if "sample_rate_Hz" in table:
        rate = _number(table, "sample_rate_Hz", "elbow_control.", "Hz")
        values["sample_rate_Hz"] = None if rate == 0 else rate  # 0: continuous feedback
    for name in ("sine_amplitude", "position_noise"):
        value = _angle(table, name, "elbow_control")
        if isinstance(value, list):
            raise StudyError(f"elbow_control.{name}_deg must be one number")
        if value is not None:
            values[f"{name}_rad"] = value
    given = [u for u in ("deg", "rad") if f"position_steps_{u}" in table]
    if len(given) == 2:
        raise StudyError("elbow_control: give position_steps_deg or position_steps_rad, not both")
    if given:
        steps = _pairs(table, f"position_steps_{given[0]}", "[time_s, angle]")
        values["position_steps_rad"] = tuple((t, math.radians(a) if given[0] == "deg" else a) for t, a in steps)
    if "stiffness_steps_Nmm_per_rad" in table:
        values["stiffness_steps_Nmm_per_rad"] = _pairs(table, "stiffness_steps_Nmm_per_rad", "[time_s, N*mm/rad]")
    if "seed" in table:
        values["seed"] = _whole(table, "seed", "elbow_control.")
    if "pole_placement" in table:
        if not isinstance(table["pole_placement"], str):
            raise StudyError("elbow_control.pole_placement must be a string (equal_poles or equal_bandwidth)")
        values["pole_placement"] = table["pole_placement"]
    return ElbowControlSettings(**values)

