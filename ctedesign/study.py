"""Study files: TOML descriptions of a design, its material and what to compute.

A study has the tables ``[study]`` (name, description), ``[cte]``, ``[material]``, ``[analysis]``,
``[print]`` and ``[export]`` (what the printed part has besides the simulated rings and beams).
Keys carry their unit in the name (``thickness_mm``, ``max_angle_deg``); angles may be given in
``_deg`` or ``_rad``. Unknown tables or keys are rejected so that a typo never passes
silently.
"""

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .errors import CtedesignError, StudyError
from .geometry.cte import CTEDesign, PrintLimits
from .geometry.outline import BoltCircle, OutlineOptions
from .materials import Material, builtin_material
from .mechanics.cte_statics import AnalysisSettings

KNOWN_TABLES = ("study", "cte", "material", "analysis", "print", "export")

_CTE_KEYS = ("beams", "width_mm", "thickness_mm", "control_points", "bore_radius_mm",
             "inner_ring_radius_mm", "outer_ring_inner_radius_mm", "outer_ring_radius_mm")
_MATERIAL_KEYS = ("name", "E_MPa", "nu", "stress_limit_MPa", "density_t_per_mm3", "damping_Ns_per_mm")
_ANALYSIS_ANGLES = ("max_angle", "min_angle", "step")
_ANALYSIS_KEYS = tuple(f"{a}_{u}" for a in _ANALYSIS_ANGLES for u in ("deg", "rad")) + (
    "elements", "bend_refinement_mm")
_PRINT_KEYS = ("nozzle_mm", "min_wall_mm", "min_gap_mm")
_EXPORT_LENGTHS = ("tolerance_mm", "root_fillet_mm", "keyway_width_mm", "keyway_depth_mm",
                   "protrusion_width_mm", "protrusion_height_mm")
_EXPORT_ANGLES = ("keyway_angle", "protrusion_angle", "inner_bolt_angle", "outer_bolt_angle")
_EXPORT_BOLT_LENGTHS = tuple(f"{ring}_bolt_{what}_mm" for ring in ("inner", "outer")
                             for what in ("diameter", "radius"))
_EXPORT_KEYS = (_EXPORT_LENGTHS + ("protrusions", "inner_bolts", "outer_bolts") + _EXPORT_BOLT_LENGTHS
                + tuple(f"{a}_{u}" for a in _EXPORT_ANGLES for u in ("deg", "rad")))


@dataclass(frozen=True)
class Study:
    """A validated study. Change one field with :meth:`replace_cte` and friends (re-validated)."""

    name: str
    cte: CTEDesign
    material: Material
    analysis: AnalysisSettings
    description: str = ""
    export: OutlineOptions = field(default_factory=OutlineOptions)

    def replace_cte(self, **changes) -> "Study":
        return dataclasses.replace(self, cte=dataclasses.replace(self.cte, **changes))

    def replace_analysis(self, **changes) -> "Study":
        return dataclasses.replace(self, analysis=dataclasses.replace(self.analysis, **changes))

    def replace_export(self, **changes) -> "Study":
        return dataclasses.replace(self, export=dataclasses.replace(self.export, **changes))


def load_study(path: str | Path) -> Study:
    """Read and validate a study file; every error names the file and the offending key."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise StudyError(f"{path}: cannot read study file ({error.strerror or error})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise StudyError(f"{path}: malformed TOML: {error}") from None
    try:
        return study_from_dict(data, default_name=path.stem)
    except CtedesignError as error:
        raise type(error)(f"{path}: {error}") from None


def study_from_dict(data: dict, default_name: str = "study") -> Study:
    """Build a :class:`Study` from the parsed TOML tables."""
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
        export=_export(_table(data, "export", required=False)),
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
    values = {f"{name}_rad": value for name, value in _angles(table, _ANALYSIS_ANGLES, "analysis.").items()}
    if "elements" in table:
        values["elements"] = _whole(table, "elements", "analysis.")
    if "bend_refinement_mm" in table:
        values["bend_refinement_mm"] = _number(table, "bend_refinement_mm", "analysis.", "mm")
    return AnalysisSettings(**values)


def _export(table: dict) -> OutlineOptions:
    _reject_unknown(table, _EXPORT_KEYS, "export.")
    values = {k: _number(table, k, "export.", "mm") for k in _EXPORT_LENGTHS if k in table}
    angles = _angles(table, _EXPORT_ANGLES, "export.")
    for name in ("keyway_angle", "protrusion_angle"):
        if name in angles:
            values[f"{name}_rad"] = angles[name]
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
        if f"{ring}_bolt_angle" in angles:
            bolts["angle_rad"] = angles[f"{ring}_bolt_angle"]
        values[f"{ring}_bolts"] = BoltCircle(**bolts)
    return OutlineOptions(**values)


def _angles(table: dict, names: tuple[str, ...], prefix: str) -> dict[str, float]:
    """Angles given as ``NAME_deg`` or ``NAME_rad`` (not both), in radians."""
    values = {}
    for angle in names:
        given = [u for u in ("deg", "rad") if f"{angle}_{u}" in table]
        if len(given) == 2:
            raise StudyError(f"{prefix.rstrip('.')}: give {angle}_deg or {angle}_rad, not both")
        if given:
            value = _number(table, f"{angle}_{given[0]}", prefix, given[0])
            values[angle] = math.radians(value) if given[0] == "deg" else value
    return values


def _whole(table: dict, key: str, prefix: str) -> int:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise StudyError(f"{prefix}{key} must be a whole number, got {value!r}")
    return value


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
