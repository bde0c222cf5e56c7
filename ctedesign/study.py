"""Study files: TOML descriptions of a design, its material and what to compute.

A study has the tables ``[study]`` (name, description), ``[cte]``, ``[material]``, ``[analysis]``
and ``[print]``, optionally ``[requirements]``, ``[optimize]`` and ``[sweep]``. Keys carry their
unit in the name (``thickness_mm``, ``max_angle_deg``); angles may be given in ``_deg`` or ``_rad``.
Unknown tables or keys are rejected so that a typo never passes silently.
"""

import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .errors import CtedesignError, StudyError
from .geometry.cte import CTEDesign, PrintLimits
from .materials import Material, builtin_material
from .mechanics.cte_statics import AnalysisSettings
from .optimize_settings import OBJECTIVES, OptimizeSettings
from .sweep_settings import SweepParameter, SweepSettings
from .validation import Requirements

KNOWN_TABLES = ("study", "cte", "material", "analysis", "print", "requirements", "optimize", "sweep")

_CTE_KEYS = ("beams", "width_mm", "thickness_mm", "control_points", "bore_radius_mm",
             "inner_ring_radius_mm", "outer_ring_inner_radius_mm", "outer_ring_radius_mm")
_MATERIAL_KEYS = ("name", "E_MPa", "nu", "stress_limit_MPa", "density_t_per_mm3", "damping_Ns_per_mm")
_ANALYSIS_ANGLES = ("max_angle", "min_angle", "step")
_ANALYSIS_KEYS = tuple(f"{a}_{u}" for a in _ANALYSIS_ANGLES for u in ("deg", "rad")) + (
    "elements", "bend_refinement_mm")
_PRINT_KEYS = ("nozzle_mm", "min_wall_mm", "min_gap_mm")
_REQUIREMENT_KEYS = ("stiffness_range_Nmm_per_rad", "external_torque_Nmm", "motor_torque_limit_Nmm",
                     "stress_safety_factor", "range_of_motion_deg", "range_of_motion_rad",
                     "motor_travel_deg", "motor_travel_rad")
_OPTIMIZE_KEYS = ("objective", "method", "variables", "design_deflection_deg", "design_deflection_rad",
                  "target_a1_Nmm_per_rad", "target_a2_Nmm_per_rad2", "target_a2_over_a1_per_rad",
                  "target_torque_Nmm", "seed", "max_iterations", "workers", "population")
_SWEEP_KEYS = ("method", "samples", "seed", "parameters")
_SWEEP_PARAMETER_KEYS = ("values", "range", "count", "bounds")
#: a design path such as ``cte.thickness_mm`` or ``cte.control_points[2][0]``
_PATH = re.compile(r"^(cte|material)\.([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\]\[(\d+)\])?$")


@dataclass(frozen=True)
class Study:
    """A validated study. Change one field with :meth:`replace_cte` and friends (re-validated)."""

    name: str
    cte: CTEDesign
    material: Material
    analysis: AnalysisSettings
    description: str = ""
    requirements: Requirements | None = None
    optimize: OptimizeSettings | None = None
    sweep: SweepSettings | None = None
    source_text: str = field(default="", repr=False, compare=False)

    def replace_cte(self, **changes) -> "Study":
        return dataclasses.replace(self, cte=dataclasses.replace(self.cte, **changes))

    def replace_analysis(self, **changes) -> "Study":
        return dataclasses.replace(self, analysis=dataclasses.replace(self.analysis, **changes))

    def value(self, path: str):
        """The value at a design path (see :func:`parse_path`)."""
        table, key, i, j = parse_path(path, self)
        if table == "material":
            return getattr(self.material, key)
        if key == "control_points":
            return self.cte.control_points[i][j]
        return getattr(self.cte, key)

    def with_values(self, values: dict) -> "Study":
        """A copy with several design paths changed at once, validated once."""
        cte_changes, material = {}, self.material
        points = [list(p) for p in self.cte.control_points]
        # a material name replaces the whole material: apply it before any field of it
        for path, value in sorted(values.items(), key=lambda item: item[0].strip() != "material.name"):
            table, key, i, j = parse_path(path, self)
            if table == "material":
                material = (builtin_material(value) if key == "name"
                            else dataclasses.replace(material, **{key: float(value)}))
            elif key == "control_points":
                points[i][j] = float(value)
                cte_changes["control_points"] = tuple(map(tuple, points))
            else:
                cte_changes[key] = int(value) if key == "beams" else float(value)
        cte = dataclasses.replace(self.cte, **cte_changes) if cte_changes else self.cte
        return dataclasses.replace(self, cte=cte, material=material)


def parse_path(path: str, study: "Study") -> tuple[str, str, int | None, int | None]:
    """Split ``cte.<field>``, ``cte.control_points[i][j]`` (j = 0 for r_mm, 1 for phi_rad) or
    ``material.<field>`` into its parts, checking that it names something that exists."""
    match = _PATH.match(path.strip())
    if not match:
        raise StudyError(f"unknown design path {path!r} (write e.g. cte.thickness_mm or cte.control_points[2][0])")
    table, key, i, j = match.group(1), match.group(2), match.group(3), match.group(4)
    if table == "cte":
        if key not in _CTE_KEYS:
            raise StudyError(f"unknown design path {path!r}: cte has {', '.join(_CTE_KEYS)}")
        if key == "control_points":
            if i is None:
                raise StudyError(f"design path {path!r} needs an index: cte.control_points[i][j]")
            i, j = int(i), int(j)
            if not (0 <= i < len(study.cte.control_points) and j in (0, 1)):
                raise StudyError(f"design path {path!r}: index out of range "
                                 f"(0..{len(study.cte.control_points) - 1}, then 0 for r_mm or 1 for phi_rad)")
            return table, key, i, j
    elif key not in _MATERIAL_KEYS:
        raise StudyError(f"unknown design path {path!r}: material has {', '.join(_MATERIAL_KEYS)}")
    if i is not None:
        raise StudyError(f"design path {path!r} takes no index")
    return table, key, None, None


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
        return dataclasses.replace(study_from_dict(data, default_name=path.stem), source_text=text)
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
    study = Study(
        name=str(meta.get("name", default_name)),
        description=str(meta.get("description", "")),
        cte=_cte(_table(data, "cte"), limits),
        material=_material(_table(data, "material")),
        analysis=_analysis(_table(data, "analysis", required=False)),
        requirements=_requirements(data["requirements"]) if "requirements" in data else None,
    )
    if "optimize" in data:
        study = dataclasses.replace(study, optimize=_optimize(_table(data, "optimize"), study))
    if "sweep" in data:
        study = dataclasses.replace(study, sweep=_sweep(_table(data, "sweep"), study))
    return study


def _angle(table: dict, name: str, prefix: str):
    """Value of ``name_deg`` or ``name_rad`` in radians (None when absent); a list stays a list."""
    given = [u for u in ("deg", "rad") if f"{name}_{u}" in table]
    if len(given) == 2:
        raise StudyError(f"{prefix}: give {name}_deg or {name}_rad, not both")
    if not given:
        return None
    key = f"{name}_{given[0]}"
    value = table[key]
    values = value if isinstance(value, list) else [value]
    if not values or not all(_is_number(v) for v in values):
        raise StudyError(f"{prefix}.{key} must be a number or a list of numbers in {given[0]}")
    converted = [math.radians(v) if given[0] == "deg" else float(v) for v in values]
    return converted if isinstance(value, list) else converted[0]


def _pair(table: dict, key: str, prefix: str, unit: str):
    value = table[key]
    if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
        raise StudyError(f"{prefix}.{key} must be [low, high] in {unit}, got {value!r}")
    return float(value[0]), float(value[1])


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


def _optimize(table: dict, study: Study) -> OptimizeSettings:
    _reject_unknown(table, _OPTIMIZE_KEYS, "optimize.")
    objective = table.get("objective", "max_torque")
    if objective not in OBJECTIVES:
        raise StudyError(f"optimize.objective: unknown {objective!r} (known: {', '.join(OBJECTIVES)})")
    variables = table.get("variables")
    if not isinstance(variables, dict) or not variables:
        raise StudyError("optimize.variables must be a table of design paths with [low, high] bounds, "
                         'e.g. "cte.thickness_mm" = [0.8, 10.0]')
    bounds = {}
    for path in variables:
        table_name, key, i, _ = parse_path(path, study)
        if table_name != "cte" or key not in ("thickness_mm", "width_mm", "control_points"):
            raise StudyError(f"optimize.variables: {path!r} cannot be optimised (thickness_mm, width_mm "
                             "or an interior cte.control_points[i][j])")
        if key == "control_points" and not 0 < i < len(study.cte.control_points) - 1:
            raise StudyError(f"optimize.variables: {path!r} is an end point, fixed on its ring")
        lo, hi = _pair(variables, path, "optimize.variables", "the path's unit")
        if not lo < hi:
            raise StudyError(f"optimize.variables.{path}: low must be below high, got [{lo}, {hi}]")
        bounds[path] = (lo, hi)
    values = {"objective": objective, "bounds": bounds}
    deflection = _angle(table, "design_deflection", "optimize")
    if deflection is not None:
        values["design_deflection_rad"] = deflection
    for key in ("target_a1_Nmm_per_rad", "target_a2_Nmm_per_rad2", "target_a2_over_a1_per_rad"):
        if key in table:
            values[key] = _number(table, key, "optimize.", key.split("_", 3)[-1])
    if "target_torque_Nmm" in table:
        curve = table["target_torque_Nmm"]
        if not (isinstance(curve, list) and len(curve) >= 2 and all(
                isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in curve)):
            raise StudyError("optimize.target_torque_Nmm must be a list of [angle_deg, torque_Nmm] pairs")
        values["target_torque_Nmm"] = tuple((math.radians(a), float(t)) for a, t in curve)
    if "method" in table:
        values["method"] = table["method"]
    for key in ("seed", "max_iterations", "workers", "population"):
        if key in table:
            if isinstance(table[key], bool) or not isinstance(table[key], int):
                raise StudyError(f"optimize.{key} must be a whole number, got {table[key]!r}")
            values[key] = table[key]
    return OptimizeSettings(**values)


def _sweep(table: dict, study: Study) -> SweepSettings:
    _reject_unknown(table, _SWEEP_KEYS, "sweep.")
    parameters = table.get("parameters")
    if not isinstance(parameters, dict) or not parameters:
        raise StudyError('sweep.parameters must be a table of design paths, e.g. "cte.thickness_mm" = '
                         '{ range = [3.0, 6.0], count = 4 } or = [3.0, 4.5] or = { bounds = [3.0, 6.0] }')
    method = table.get("method", "grid")
    for key in ("samples", "seed"):
        if key in table and (isinstance(table[key], bool) or not isinstance(table[key], int)):
            raise StudyError(f"sweep.{key} must be a whole number, got {table[key]!r}")
    return SweepSettings(parameters=tuple(_sweep_parameter(path.strip(), spec, study)
                                          for path, spec in parameters.items()),
                         method=method, samples=table.get("samples"), seed=table.get("seed", 0))


def _sweep_parameter(path: str, spec, study: Study) -> SweepParameter:
    """One ``[sweep.parameters]`` entry: a list, ``{ values }``, ``{ range, count }`` or ``{ bounds }``."""
    prefix = f"sweep.parameters.{path}"
    _, key, _, _ = parse_path(path, study)
    if isinstance(spec, list):
        spec = {"values": spec}
    if not isinstance(spec, dict):
        raise StudyError(f"{prefix} must be a list of values or a table with values, range and count, or bounds")
    _reject_unknown(spec, _SWEEP_PARAMETER_KEYS, f"{prefix}.")
    given = [k for k in ("values", "range", "bounds") if k in spec]
    if len(given) != 1:
        raise StudyError(f"{prefix}: give one of values, range (with count) or bounds")
    if "count" in spec and given != ["range"]:
        raise StudyError(f"{prefix}.count goes with range")
    categorical = key in ("name", "beams")
    if categorical and given != ["values"]:
        raise StudyError(f"{prefix}: {'names' if key == 'name' else 'whole numbers'} cannot be ranged or sampled; "
                         "give a list of values")
    if "bounds" in spec:
        return SweepParameter(path, bounds=_pair(spec, "bounds", prefix, "the path's unit"))
    if "range" in spec:
        low, high = _pair(spec, "range", prefix, "the path's unit")
        count = spec.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or count < 2:
            raise StudyError(f"{prefix}.count must be a whole number >= 2 with range, got {count!r}")
        if not low < high:
            raise StudyError(f"{prefix}: empty range [{low}, {high}] (low must be below high)")
        step = (high - low) / (count - 1)
        # 12 significant digits: 3.5, not 3.5000000000000004, in the results and their column
        return SweepParameter(path, values=tuple(float(f"{low + i * step:.12g}") for i in range(count)))
    values = spec["values"]
    if not isinstance(values, list) or not values:
        raise StudyError(f"{prefix}: empty list of values")
    if key == "name":
        if not all(isinstance(v, str) for v in values):
            raise StudyError(f"{prefix} must list built-in material names, got {values!r}")
        for name in values:
            try:
                builtin_material(name)
            except StudyError as error:
                raise StudyError(f"{prefix}: {str(error).removeprefix('material.name: ')}") from None
        return SweepParameter(path, values=tuple(values))
    if key == "beams":
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
            raise StudyError(f"{prefix} must list whole numbers, got {values!r}")
        return SweepParameter(path, values=tuple(values))
    if not all(_is_number(v) and math.isfinite(v) for v in values):
        raise StudyError(f"{prefix} must list numbers in the path's unit, got {values!r}")
    return SweepParameter(path, values=tuple(float(v) for v in values))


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
        value = _angle(table, angle, "analysis")
        if isinstance(value, list):
            raise StudyError(f"analysis.{angle}_deg must be one number")
        if value is not None:
            values[f"{angle}_rad"] = value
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


def study_to_toml(study: Study, comment: str = "") -> str:
    """The study's source text with its [cte] values replaced by ``study.cte`` (comments kept)."""
    import tomlkit

    document = tomlkit.parse(study.source_text) if study.source_text else tomlkit.document()
    if "cte" not in document:
        document["cte"] = tomlkit.table()
    table = document["cte"]
    cte = study.cte
    for key in _CTE_KEYS:
        value = getattr(cte, key)
        if key == "control_points":
            new = tomlkit.array()
            new.multiline(True)
            for r, phi in value:
                new.append(tomlkit.array([r, phi]))
        else:
            new = tomlkit.item(value)
        if key in table and table[key].trivia.comment:
            new.comment(table[key].trivia.comment.lstrip("# "))
        table[key] = new
    text = tomlkit.dumps(document)
    return "".join(f"# {line}\n" for line in comment.splitlines()) + text if comment else text
