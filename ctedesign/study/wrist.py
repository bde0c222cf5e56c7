"""Wrist study files (seed 001): ``[study]``, ``[transmission]`` and optionally ``[kinematics]``,
``[calibration]``, ``[load]``, ``[analysis]``, ``[requirements]`` and ``[optimize]`` (see
``studies/wrist.toml`` and ``studies/optimize_wrist.toml``). Same rules as CTE studies: units in the
key names, angles in ``_deg`` or ``_rad``, unknown tables or keys rejected. A study file is a wrist
study when it has a ``[transmission]`` table (:func:`is_wrist_study`).

Design paths (``[optimize.variables]``) are ``transmission.<field>`` with a field of
:class:`~ctedesign.wrist.transmission.TransmissionDesign` in its own unit (angles ``_rad``), or
``transmission.<point>[i]`` for the x (0) or y (1) coordinate of a pulley centre or the lever pivot.
"""

import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..errors import StudyError
from .optimize_settings import OptimizeSettings
from .reading import _angle, _angles, _is_number, _number, _pair, _read_toml, _reject_unknown, _table, _whole, load_file
from .tables import optimize_bounds, optimize_solver_options
from ..wrist.experiments import WristControlSettings
from ..wrist.control import Calibration
from ..wrist.kinematics import WristGeometry
from ..wrist.statics import Payload, Wrist
from ..wrist.transmission import TransmissionDesign
from ..wrist.validation import WristRequirements

WRIST_TABLES = ("study", "transmission", "kinematics", "calibration", "load", "analysis", "wrist_control",
                "requirements", "optimize")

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
_CONTROL_NUMBERS = {"sample_rate_Hz": "Hz", "motor_gain_per_s": "1/s", "ps_gain_per_s": "1/s",
                    "speed_limit_rad_per_s": "rad/s", "circle_period_s": "s", "preload_ramp_s": "s",
                    "approach_s": "s"}
_CONTROL_ANGLES = ("encoder_resolution", "circle_radius", "ps_amplitude")
_REQUIREMENT_KEYS = ("stiffness_range_Nmm_per_rad", "tilt_range_deg", "tilt_range_rad", "payload_mass_kg",
                     "payload_arm_mm", "payload_deflection_max_deg", "payload_deflection_max_rad",
                     "motor_torque_limit_Nmm")
_OPTIMIZE_KEYS = ("objective", "method", "variables", "seed", "max_iterations", "workers", "population",
                  "deflection_margin_deg", "deflection_margin_rad")
#: transmission fields that are limits or givens, not design choices
FIXED_TRANSMISSION_FIELDS = ("spring_max_extension_mm", "motor_torque_limit_Nmm", "frame_diameter_mm")
_PATH = re.compile(r"^transmission\.([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


@dataclass(frozen=True)
class WristStudy:
    """A validated wrist study: the 2-DoF joint, its calibration, the test payload and the curve range."""

    name: str
    wrist: Wrist
    calibration: Calibration
    payload: Payload
    max_deflection_rad: float
    step_rad: float
    description: str = ""
    control: WristControlSettings | None = None
    requirements: WristRequirements | None = None
    optimize: OptimizeSettings | None = None
    source_text: str = field(default="", repr=False, compare=False)

    @property
    def transmission(self):
        return self.wrist.transmission

    @property
    def geometry(self):
        return self.wrist.geometry

    def replace_transmission(self, **changes) -> "WristStudy":
        transmission = dataclasses.replace(self.wrist.transmission, **changes)
        return dataclasses.replace(self, wrist=dataclasses.replace(self.wrist, transmission=transmission))

    def value(self, path: str) -> float:
        """The value at a design path ``transmission.<field>`` or ``transmission.<point>[i]``."""
        name, index = parse_wrist_path(path)
        value = getattr(self.transmission, name)
        return float(value if index is None else value[index])

    def with_values(self, values: dict) -> "WristStudy":
        """A copy with several design paths changed at once; the transmission is validated once."""
        changes = {}
        for path, value in values.items():
            name, index = parse_wrist_path(path)
            if index is None:
                changes[name] = float(value)
            else:
                point = list(changes.get(name, getattr(self.transmission, name)))
                point[index] = float(value)
                changes[name] = tuple(point)
        return self.replace_transmission(**changes)


def parse_wrist_path(path: str) -> tuple[str, int | None]:
    """Split ``transmission.<field>`` or ``transmission.<point>[i]`` (i = 0 for x, 1 for y) into the
    TransmissionDesign field and the index, checking that it names something that exists."""
    match = _PATH.match(path.strip())
    names = [f.name for f in fields(TransmissionDesign)]
    if not match:
        raise StudyError(f"unknown design path {path!r} (write e.g. transmission.spring_rate_N_per_mm or "
                         "transmission.lever_pivot_mm[0])")
    name, index = match.group(1), match.group(2)
    if name not in names:
        raise StudyError(f"unknown design path {path!r}: transmission has {', '.join(names)}")
    if name in _TRANSMISSION_POINTS:
        if index is None or int(index) not in (0, 1):
            raise StudyError(f"design path {path!r} needs an index: transmission.{name}[0] for x or [1] for y (mm)")
        return name, int(index)
    if index is not None:
        raise StudyError(f"design path {path!r} takes no index")
    return name, None


def is_wrist_study(path: str | Path) -> bool:
    """Whether the study file describes a wrist (it has a ``[transmission]`` table)."""
    _, data = _read_toml(Path(path))
    return "transmission" in data


def load_wrist_study(path: str | Path) -> WristStudy:
    """Read and validate a wrist study file (tables: study, transmission, kinematics, calibration,
    load, analysis); every error names the file and the offending key."""
    return load_file(path, wrist_study_from_dict)


def wrist_study_from_dict(data: dict, default_name: str = "wrist") -> WristStudy:
    """Build a :class:`WristStudy` from the parsed TOML tables."""
    if "cte" in data and "transmission" not in data:
        raise StudyError("this is a CTE study ([cte], no [transmission]): the `wrist` and `control wrist` "
                         "commands need a wrist study such as studies/wrist.toml")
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
    control = _control(_table(data, "wrist_control")) if "wrist_control" in data else None
    requirements = _requirements(_table(data, "requirements")) if "requirements" in data else None
    optimize = _optimize(_table(data, "optimize")) if "optimize" in data else None
    return WristStudy(name=str(meta.get("name", default_name)), description=str(meta.get("description", "")),
                      wrist=Wrist(geometry, transmission), calibration=calibration, payload=payload,
                      max_deflection_rad=max_deflection, step_rad=step, control=control,
                      requirements=requirements, optimize=optimize)


def _control(table: dict) -> WristControlSettings:
    """``[wrist_control]``: the controller, motors and the Sect. 8.5 experiment."""
    known = (tuple(_CONTROL_NUMBERS) + _angle_keys(_CONTROL_ANGLES) + _angle_keys(("preloads", "circle_center"))
             + ("circles", "equalize_unloaded"))
    _reject_unknown(table, known, "wrist_control.")
    values = {k: _number(table, k, "wrist_control.", unit) for k, unit in _CONTROL_NUMBERS.items() if k in table}
    values.update(_angles(table, _CONTROL_ANGLES, "wrist_control."))
    preloads = _angle(table, "preloads", "wrist_control")
    if preloads is not None:
        values["preloads_rad"] = tuple(preloads) if isinstance(preloads, list) else (preloads,)
    center = _angle(table, "circle_center", "wrist_control")
    if center is not None:
        if not (isinstance(center, list) and len(center) == 2):
            raise StudyError("wrist_control.circle_center_deg must be [alpha_y, alpha_z]")
        values["circle_center_rad"] = tuple(center)
    if "circles" in table:
        values["circles"] = _whole(table, "circles", "wrist_control.")
    if "equalize_unloaded" in table:
        values["equalize_unloaded"] = table["equalize_unloaded"]
    return WristControlSettings(**values)


def _requirements(table: dict) -> WristRequirements:
    _reject_unknown(table, _REQUIREMENT_KEYS, "requirements.")
    values = {}
    if "stiffness_range_Nmm_per_rad" in table:
        values["stiffness_range_Nmm_per_rad"] = _pair(table, "stiffness_range_Nmm_per_rad", "requirements",
                                                      "N*mm/rad")
    for name in ("tilt_range", "payload_deflection_max"):
        value = _angle(table, name, "requirements")
        if isinstance(value, list):
            raise StudyError(f"requirements.{name}_deg must be one number")
        if value is not None:
            values[f"{name}_rad"] = value
    for key, unit in (("payload_mass_kg", "kg"), ("payload_arm_mm", "mm"), ("motor_torque_limit_Nmm", "N*mm")):
        if key in table:
            values[key] = _number(table, key, "requirements.", unit)
    return WristRequirements(**values)


def _optimize(table: dict) -> OptimizeSettings:
    _reject_unknown(table, _OPTIMIZE_KEYS, "optimize.")

    def check_path(path):
        name, _ = parse_wrist_path(path)
        if name in FIXED_TRANSMISSION_FIELDS:
            raise StudyError(f"optimize.variables: {path!r} cannot be optimised (a limit, not a design choice; "
                             f"fixed: {', '.join(FIXED_TRANSMISSION_FIELDS)})")

    return OptimizeSettings(objective=table.get("objective", "stiffness_range"), problem="wrist",
                            bounds=optimize_bounds(table.get("variables"), check_path),
                            **_angles(table, ("deflection_margin",), "optimize."), **optimize_solver_options(table))


def wrist_study_to_toml(study: WristStudy, comment: str = "") -> str:
    """The study's source text with the ``[transmission]`` values that differ from it replaced by
    ``study.transmission`` (comments kept; angles written in the unit the file uses)."""
    import tomlkit

    document = tomlkit.parse(study.source_text) if study.source_text else tomlkit.document()
    original = wrist_study_from_dict(tomllib.loads(study.source_text)).transmission if study.source_text else None
    if "transmission" not in document:
        document["transmission"] = tomlkit.table()
    table = document["transmission"]
    for f in fields(TransmissionDesign):
        value = getattr(study.transmission, f.name)
        if original is not None and getattr(original, f.name) == value:
            continue
        key = f.name
        if f.name.endswith("_rad") and f"{f.name[:-4]}_deg" in table:
            key, value = f"{f.name[:-4]}_deg", math.degrees(value)
        new = tomlkit.item(list(value) if isinstance(value, tuple) else value)
        if key in table and table[key].trivia.comment:
            new.comment(table[key].trivia.comment.lstrip("# "))
        table[key] = new
    text = tomlkit.dumps(document)
    return "".join(f"# {line}\n" for line in comment.splitlines()) + text if comment else text


def _angle_keys(names) -> tuple[str, ...]:
    return tuple(f"{a}_{u}" for a in names for u in ("deg", "rad"))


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
