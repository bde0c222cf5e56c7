"""Study files: TOML descriptions of a design, its material and what to compute.

A CTE study has the tables ``[study]`` (name, description), ``[cte]``, ``[material]``, ``[analysis]``
and ``[print]``. Keys carry their unit in the name (``thickness_mm``, ``max_angle_deg``); angles may be
given in ``_deg`` or ``_rad``. Unknown tables or keys are rejected so that a typo never passes
silently.

A wrist study (:func:`load_wrist_study`) has ``[study]``, ``[transmission]`` and optionally
``[kinematics]``, ``[calibration]``, ``[load]`` and ``[analysis]`` (see ``studies/wrist.toml``).
"""

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .errors import CtedesignError, StudyError
from .geometry.cte import CTEDesign, PrintLimits
from .materials import Material, builtin_material
from .mechanics.cte_statics import AnalysisSettings

KNOWN_TABLES = ("study", "cte", "material", "analysis", "print")

_CTE_KEYS = ("beams", "width_mm", "thickness_mm", "control_points", "bore_radius_mm",
             "inner_ring_radius_mm", "outer_ring_inner_radius_mm", "outer_ring_radius_mm")
_MATERIAL_KEYS = ("name", "E_MPa", "nu", "stress_limit_MPa", "density_t_per_mm3", "damping_Ns_per_mm")
_ANALYSIS_ANGLES = ("max_angle", "min_angle", "step")
_ANALYSIS_KEYS = tuple(f"{a}_{u}" for a in _ANALYSIS_ANGLES for u in ("deg", "rad")) + (
    "elements", "bend_refinement_mm")
_PRINT_KEYS = ("nozzle_mm", "min_wall_mm", "min_gap_mm")


@dataclass(frozen=True)
class Study:
    """A validated study. Change one field with :meth:`replace_cte` and friends (re-validated)."""

    name: str
    cte: CTEDesign
    material: Material
    analysis: AnalysisSettings
    description: str = ""

    def replace_cte(self, **changes) -> "Study":
        return dataclasses.replace(self, cte=dataclasses.replace(self.cte, **changes))

    def replace_analysis(self, **changes) -> "Study":
        return dataclasses.replace(self, analysis=dataclasses.replace(self.analysis, **changes))


def load_study(path: str | Path) -> Study:
    """Read and validate a study file; every error names the file and the offending key."""
    path = Path(path)
    data = _read_toml(path)
    try:
        return study_from_dict(data, default_name=path.stem)
    except CtedesignError as error:
        raise type(error)(f"{path}: {error}") from None


def study_from_dict(data: dict, default_name: str = "study") -> Study:
    """Build a :class:`Study` from the parsed TOML tables."""
    if "transmission" in data and "cte" not in data:
        raise StudyError("this is a wrist study ([transmission], no [cte]): use the `ctedesign wrist` commands")
    _reject_unknown(data, KNOWN_TABLES, "")
    meta = _table(data, "study", required=False)
    _reject_unknown(meta, ("name", "description"), "study.")
    print_table = _table(data, "print", required=False)
    _reject_unknown(print_table, _PRINT_KEYS, "print.")
    limits = PrintLimits(**{k: _number(print_table, k, "print.", "mm") for k in print_table})
    return Study(
        name=str(meta.get("name", default_name)),
        description=str(meta.get("description", "")),
        cte=_cte(_table(data, "cte"), limits),
        material=_material(_table(data, "material")),
        analysis=_analysis(_table(data, "analysis", required=False)),
    )


def _cte(table: dict, limits: PrintLimits) -> CTEDesign:
    _reject_unknown(table, _CTE_KEYS, "cte.")
    for key in _CTE_KEYS:
        if key not in table:
            raise StudyError(f"missing key cte.{key}")
    points = table["control_points"]
    if not isinstance(points, list) or not all(
        isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in points
    ):
        raise StudyError("cte.control_points must be a list of [r_mm, phi_rad] number pairs")
    beams = table["beams"]
    if isinstance(beams, bool) or not isinstance(beams, int):
        raise StudyError(f"cte.beams must be a whole number, got {beams!r}")
    values = {k: _number(table, k, "cte.", "mm") for k in _CTE_KEYS if k.endswith("_mm")}
    return CTEDesign(beams=beams, control_points=tuple(map(tuple, points)), print_limits=limits, **values)


def _material(table: dict) -> Material:
    _reject_unknown(table, _MATERIAL_KEYS, "material.")
    units = {"E_MPa": "MPa", "nu": "", "stress_limit_MPa": "MPa", "density_t_per_mm3": "t/mm^3",
             "damping_Ns_per_mm": "N*s/mm"}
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
    values = {}
    for angle in _ANALYSIS_ANGLES:
        given = [u for u in ("deg", "rad") if f"{angle}_{u}" in table]
        if len(given) == 2:
            raise StudyError(f"analysis: give {angle}_deg or {angle}_rad, not both")
        if given:
            value = _number(table, f"{angle}_{given[0]}", "analysis.", given[0])
            values[f"{angle}_rad"] = math.radians(value) if given[0] == "deg" else value
    if "elements" in table:
        elements = table["elements"]
        if isinstance(elements, bool) or not isinstance(elements, int):
            raise StudyError(f"analysis.elements must be a whole number, got {elements!r}")
        values["elements"] = elements
    if "bend_refinement_mm" in table:
        values["bend_refinement_mm"] = _number(table, "bend_refinement_mm", "analysis.", "mm")
    return AnalysisSettings(**values)


def _table(data: dict, name: str, required: bool = True) -> dict:
    if name not in data:
        if required:
            raise StudyError(f"missing table [{name}]")
        return {}
    table = data[name]
    if not isinstance(table, dict):
        raise StudyError(f"[{name}] must be a table")
    return table


def _reject_unknown(table: dict, known: tuple[str, ...], prefix: str):
    for key in table:
        if key not in known:
            what = "table" if not prefix else "key"
            raise StudyError(f"unknown {what} {prefix}{key} (known: {', '.join(known)})")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(table: dict, key: str, prefix: str, unit: str) -> float:
    value = table[key]
    if not _is_number(value):
        unit_text = f" in {unit}" if unit else ""
        raise StudyError(f"{prefix}{key} must be a number{unit_text}, got {value!r}")
    return float(value)


# ------------------------------------------------------------------------------- wrist studies
WRIST_TABLES = ("study", "transmission", "kinematics", "calibration", "load", "analysis")

_TRANSMISSION_POINTS = ("motor_pulley_center_mm", "joint_pulley_center_mm", "lever_pivot_mm")
_TRANSMISSION_LENGTHS = ("pulley_radius_mm", "oblique_arm_mm", "horizontal_arm_mm", "mobile_pulley_radius_mm",
                         "spring_rate_N_per_mm", "spring_free_length_mm", "spring_rest_length_mm",
                         "spring_max_extension_mm", "tendon_length_mm", "motor_torque_limit_Nmm",
                         "frame_diameter_mm")
_TRANSMISSION_ANGLES = ("arm_angle", "motor_clamp", "joint_clamp", "lever_travel")
_KINEMATICS_LENGTHS = ("link_offset_mm", "coupler_radius_mm")
_KINEMATICS_ANGLES = ("link_twist", "tilt_limit")
_CALIBRATION_KEYS = ("posture_polynomial_y", "posture_polynomial_z", "ps_gain_per_rad", "ps_offset")
_LOAD_KEYS = ("mass_kg", "arm_mm", "gravity_direction")
_WRIST_ANALYSIS_ANGLES = ("max_deflection", "step")


@dataclass(frozen=True)
class WristStudy:
    """A validated wrist study: the 2-DoF joint, its calibration, the test payload and the curve range."""

    name: str
    wrist: "Wrist"
    calibration: "Calibration"
    payload: "Payload"
    max_deflection_rad: float
    step_rad: float
    description: str = ""

    @property
    def transmission(self):
        return self.wrist.transmission

    @property
    def geometry(self):
        return self.wrist.geometry

    def replace_transmission(self, **changes) -> "WristStudy":
        transmission = dataclasses.replace(self.wrist.transmission, **changes)
        return dataclasses.replace(self, wrist=dataclasses.replace(self.wrist, transmission=transmission))


def load_wrist_study(path: str | Path) -> WristStudy:
    """Read and validate a wrist study file (tables: study, transmission, kinematics, calibration,
    load, analysis); every error names the file and the offending key."""
    path = Path(path)
    data = _read_toml(path)
    try:
        return wrist_study_from_dict(data, default_name=path.stem)
    except CtedesignError as error:
        raise type(error)(f"{path}: {error}") from None


def wrist_study_from_dict(data: dict, default_name: str = "wrist") -> WristStudy:
    """Build a :class:`WristStudy` from the parsed TOML tables."""
    from .wrist.control import Calibration
    from .wrist.kinematics import WristGeometry
    from .wrist.statics import Payload, Wrist
    from .wrist.transmission import TransmissionDesign

    _reject_unknown(data, WRIST_TABLES, "")
    if "transmission" not in data:
        raise StudyError("missing table [transmission] (a wrist study describes its elastic transmission)")
    meta = _table(data, "study", required=False)
    _reject_unknown(meta, ("name", "description"), "study.")

    table = _table(data, "transmission")
    known = _TRANSMISSION_POINTS + _TRANSMISSION_LENGTHS + _angle_keys(_TRANSMISSION_ANGLES)
    _reject_unknown(table, known, "transmission.")
    values = {k: _point(table, k, "transmission.") for k in _TRANSMISSION_POINTS if k in table}
    values.update({k: _number(table, k, "transmission.", _unit_of(k)) for k in _TRANSMISSION_LENGTHS if k in table})
    values.update(_angles(table, _TRANSMISSION_ANGLES, "transmission."))
    missing = [k for k in _TRANSMISSION_POINTS + _TRANSMISSION_LENGTHS[:-2] if k not in values]
    missing += [f"{a}_deg" for a in _TRANSMISSION_ANGLES if f"{a}_rad" not in values]
    if missing:
        raise StudyError(f"missing key transmission.{missing[0]}")
    transmission = TransmissionDesign(**values)

    table = _table(data, "kinematics", required=False)
    _reject_unknown(table, _KINEMATICS_LENGTHS + _angle_keys(_KINEMATICS_ANGLES), "kinematics.")
    values = {k: _number(table, k, "kinematics.", "mm") for k in _KINEMATICS_LENGTHS if k in table}
    values.update(_angles(table, _KINEMATICS_ANGLES, "kinematics."))
    geometry = WristGeometry(**values)

    table = _table(data, "calibration", required=False)
    _reject_unknown(table, _CALIBRATION_KEYS, "calibration.")
    values = {}
    for key, size in (("posture_polynomial_y", None), ("posture_polynomial_z", None), ("ps_gain_per_rad", 4),
                      ("ps_offset", 4)):
        if key in table:
            values[key] = _numbers(table, key, "calibration.", size)
    calibration = Calibration(**values)

    table = _table(data, "load", required=False)
    _reject_unknown(table, _LOAD_KEYS, "load.")
    values = {}
    if "mass_kg" in table:
        values["mass_t"] = _number(table, "mass_kg", "load.", "kg") * 1e-3
    if "arm_mm" in table:
        values["arm_mm"] = _number(table, "arm_mm", "load.", "mm")
    if "gravity_direction" in table:
        values["gravity_direction"] = _numbers(table, "gravity_direction", "load.", 3)
    payload = Payload(**values)

    table = _table(data, "analysis", required=False)
    _reject_unknown(table, _angle_keys(_WRIST_ANALYSIS_ANGLES), "analysis.")
    analysis = _angles(table, _WRIST_ANALYSIS_ANGLES, "analysis.")
    max_deflection = analysis.get("max_deflection_rad", 0.6)
    step = analysis.get("step_rad", 0.05)
    if not (max_deflection > 0 and step > 0):
        raise StudyError("analysis.max_deflection and analysis.step must be positive")
    return WristStudy(name=str(meta.get("name", default_name)), description=str(meta.get("description", "")),
                      wrist=Wrist(geometry, transmission), calibration=calibration, payload=payload,
                      max_deflection_rad=max_deflection, step_rad=step)


def _read_toml(path: Path) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise StudyError(f"{path}: cannot read study file ({error.strerror or error})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise StudyError(f"{path}: malformed TOML: {error}") from None


def _angle_keys(names) -> tuple[str, ...]:
    return tuple(f"{a}_{u}" for a in names for u in ("deg", "rad"))


def _angles(table: dict, names, prefix: str) -> dict:
    """``{name}_deg`` or ``{name}_rad`` keys as ``{name}_rad`` values in radians."""
    values = {}
    for angle in names:
        given = [u for u in ("deg", "rad") if f"{angle}_{u}" in table]
        if len(given) == 2:
            raise StudyError(f"{prefix.rstrip('.')}: give {angle}_deg or {angle}_rad, not both")
        if given:
            value = _number(table, f"{angle}_{given[0]}", prefix, given[0])
            values[f"{angle}_rad"] = math.radians(value) if given[0] == "deg" else value
    return values


def _point(table: dict, key: str, prefix: str) -> tuple[float, float]:
    value = table[key]
    if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
        raise StudyError(f"{prefix}{key} must be [x_mm, y_mm], got {value!r}")
    return float(value[0]), float(value[1])


def _numbers(table: dict, key: str, prefix: str, size: int | None) -> tuple[float, ...]:
    value = table[key]
    if not (isinstance(value, list) and all(_is_number(v) for v in value) and (size is None or len(value) == size)):
        count = f"{size} " if size else ""
        raise StudyError(f"{prefix}{key} must be a list of {count}numbers, got {value!r}")
    return tuple(float(v) for v in value)


def _unit_of(key: str) -> str:
    for suffix, unit in (("_N_per_mm", "N/mm"), ("_Nmm", "N*mm"), ("_mm", "mm")):
        if key.endswith(suffix):
            return unit
    return ""
