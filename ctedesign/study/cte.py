"""Study files: TOML descriptions of a design, its material and what to compute.

A study has the tables ``[study]`` (name, description), ``[cte]``, ``[material]``, ``[analysis]``,
``[print]`` and ``[export]`` (what the printed part has besides the simulated rings and beams),
optionally ``[requirements]``, ``[optimize]``, ``[sweep]``, ``[hysteresis]``, ``[elbow]`` and
``[elbow_control]``. Keys carry their unit in the name (``thickness_mm``, ``max_angle_deg``); angles
may be given in ``_deg`` or ``_rad``. Unknown tables or keys are rejected so that a typo never passes
silently. Wrist studies have their own loader, :mod:`ctedesign.study.wrist`.
"""

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DesignError, StudyError
from ..elbow.control import ElbowDevice
from ..elbow.experiments import ElbowControlSettings
from ..geometry.cte import SIZE_RANGE_MM, CTEDesign, PrintLimits
from ..geometry.envelope import DesignEnvelope
from ..geometry.outline import OutlineOptions, root_fillet_radius_mm
from ..materials import Material, builtin_material
from ..mechanics.cte_dynamics import HysteresisSettings
from ..mechanics.beam_section import AnalysisSettings
from ..mechanics.cte_statics import torque_curve
from ..mechanics.curve import TorqueCurve
from ..mechanics.root_zone import CONTINUUM_ROOT_MODELS
from .optimize_settings import DESIGN_CHECKS, OBJECTIVES, OptimizeSettings
from .sweep_settings import MAX_SWEEP_POINTS, SweepParameter, SweepSettings
from ..elbow.validation import Requirements
from .reading import _angles, _is_number, _number, _pair, _reject_unknown, _table, _whole, load_file
from .tables import (_CTE_KEYS, _MATERIAL_KEYS, _PRINT_KEYS, _analysis, _cte, _elbow, _elbow_control, _export,
                     _hysteresis, _material, _requirements, optimize_bounds, optimize_solver_options)

KNOWN_TABLES = ("study", "cte", "material", "analysis", "print", "export", "requirements", "optimize",
                "sweep", "hysteresis", "elbow", "elbow_control")

_OPTIMIZE_KEYS = ("objective", "method", "variables", "design_deflection_deg", "design_deflection_rad",
                  "target_a1_Nmm_per_rad", "target_a2_Nmm_per_rad2", "target_a2_over_a1_per_rad",
                  "target_torque_Nmm", "seed", "max_iterations", "workers", "population", "design_checks",
                  "min_bend_radius_per_thickness", "root_zones", "samples", "starts", "polishes", "gradient_step",
                  "continuum_check", "continuum_mesh_mm")
#: sample designs (besides the study's own) of a reduced root zone model, and their Sobol seed
REDUCED_ZONE_SAMPLES = 16
REDUCED_ZONE_SEED = 0
_SWEEP_KEYS = ("method", "samples", "seed", "parameters", "root_zones")
_SWEEP_PARAMETER_KEYS = ("values", "range", "count", "bounds")
#: what a command's progress says while a continuum root model's zones are built (FE, seconds)
ROOT_ZONE_PROGRESS = {"continuum": "root zones: plane-stress FE of the hub and the outer ring",
                      "continuum_3d": "root zones: 3D FE of the hub and the outer ring"}
#: a design path such as ``cte.thickness_mm`` or ``cte.control_points[2][0]``
_PATH = re.compile(r"^(cte|material)\.([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\]\[(\d+)\])?$")


@dataclass(frozen=True)
class Study:
    """A validated study. Change one field with :meth:`replace_cte` and friends (re-validated).

    ``cte`` is None in a requirement (a study without thickness and centre line, which only
    ``optimize`` takes, see :func:`load_study`); ``requirement_envelope`` then holds its room."""

    name: str
    cte: CTEDesign | None
    material: Material
    analysis: AnalysisSettings
    description: str = ""
    requirements: Requirements | None = None
    optimize: OptimizeSettings | None = None
    hysteresis: HysteresisSettings | None = None
    elbow: ElbowDevice | None = None
    elbow_control: ElbowControlSettings | None = None
    sweep: SweepSettings | None = None
    source_text: str = field(default="", repr=False, compare=False)
    export: OutlineOptions = field(default_factory=OutlineOptions)
    requirement_envelope: DesignEnvelope | None = None

    @property
    def envelope(self) -> DesignEnvelope:
        """The rings, width, beam count and printer limits the design must fit."""
        return self.requirement_envelope if self.cte is None else DesignEnvelope.of(self.cte)

    @property
    def root_fillet_mm(self) -> float:
        """Radius (mm) of the printed root fillets: what export builds and the stress model sees."""
        return root_fillet_radius_mm(self.cte, self.export)

    def torque_curve(self, analysis: AnalysisSettings | None = None, progress=None) -> TorqueCurve:
        """The beam model's curve of this study (its analysis settings unless given), with the
        stress concentration of the printed root fillets. ``progress`` (a callback, see
        :func:`torque_curve`) also hears ``(text,)`` while continuum root zones are built."""
        analysis = analysis or self.analysis
        zones = None
        if analysis.root_model in CONTINUUM_ROOT_MODELS:  # seconds of FE before the curve: say so
            if progress:
                progress(ROOT_ZONE_PROGRESS[analysis.root_model])
            zones = self.root_zones(analysis.root_model)
            if progress:
                progress("")
        return torque_curve(self.cte, self.material, analysis, progress, root_fillet_mm=self.root_fillet_mm,
                            root_zones=zones)

    def root_zones(self, root_model: str | None = None):
        """The hub's and the outer ring's root zones of the printed part for a continuum root model
        (the study's unless given): the condensed plane-stress (``"continuum"``) or 3D
        (``"continuum_3d"``) continuum, cached per design."""
        from ..continuum.root_zones import root_zones  # gmsh and scikit-fem only when asked for

        solid = (root_model or self.analysis.root_model) == "continuum_3d"
        return root_zones(self.cte, self.export, self.material.E_MPa, self.material.nu, solid=solid)

    def reduced_root_zones(self, bounds: dict, progress=None):
        """A smooth reduced model (:mod:`ctedesign.continuum.reduced_zones`) of this study's
        continuum root zones over the box ``bounds`` (design path -> (low, high)), fitted to the
        zones of this design and REDUCED_ZONE_SAMPLES seeded Sobol designs of the box (the ones that
        can be built); None when the root model is not a continuum or a path changes more than H
        and the centre line. ``progress(done, total)`` after each sample's FE."""
        if self.analysis.root_model not in CONTINUUM_ROOT_MODELS or not all(
                parse_path(path, self)[:2] in (("cte", "thickness_mm"), ("cte", "control_points")) for path in bounds):
            return None
        from scipy.stats import qmc

        from ..continuum.reduced_zones import build_reduced_root_zones  # gmsh and scikit-fem only when asked for

        paths = list(bounds)
        low, high = np.array([bounds[p] for p in paths], dtype=float).T
        unit = qmc.Sobol(len(paths), scramble=True, rng=REDUCED_ZONE_SEED).random(REDUCED_ZONE_SAMPLES)
        designs = [self.cte]
        for row in qmc.scale(unit, low, high) if np.all(high > low) else ():
            try:
                designs.append(self.with_values(dict(zip(paths, row.tolist()))).cte)
            except (DesignError, StudyError):
                continue
        return build_reduced_root_zones(designs, self.export, self.material.E_MPa, self.material.nu,
                                        self.analysis.root_model == "continuum_3d", progress)

    def replace_cte(self, **changes) -> "Study":
        return dataclasses.replace(self, cte=dataclasses.replace(self.cte, **changes))

    def replace_analysis(self, **changes) -> "Study":
        return dataclasses.replace(self, analysis=dataclasses.replace(self.analysis, **changes))

    def replace_export(self, **changes) -> "Study":
        return dataclasses.replace(self, export=dataclasses.replace(self.export, **changes))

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


def load_study(path: str | Path, requirement: bool = False) -> Study:
    """Read and validate a study file; every error names the file and the offending key. A study
    without a design (no cte.thickness_mm and cte.control_points) is refused unless ``requirement``
    (the optimize command, which designs one)."""
    study = load_file(path, study_from_dict)
    if study.cte is None and not requirement:
        raise StudyError(f"{path}: cte.thickness_mm and cte.control_points are missing: this study is a "
                         f"requirement without a design; `ctedesign optimize {path}` designs one")
    return study


def study_from_dict(data: dict, default_name: str = "study") -> Study:
    """Build a :class:`Study` from the parsed TOML tables."""
    if "transmission" in data and "cte" not in data:
        raise StudyError("this is a wrist study ([transmission], no [cte]): use the `ctedesign wrist` commands, "
                         "`validate` or `optimize`")
    _reject_unknown(data, KNOWN_TABLES, "")
    meta = _table(data, "study", required=False)
    _reject_unknown(meta, ("name", "description"), "study.")
    print_table = _table(data, "print", required=False)
    _reject_unknown(print_table, _PRINT_KEYS, "print.")
    limits = PrintLimits(**{k: _number(print_table, k, "print.", "mm") for k in print_table})
    design = _cte(_table(data, "cte"), limits)
    if isinstance(design, DesignEnvelope) and "optimize" not in data:
        raise StudyError("missing key cte.thickness_mm (and cte.control_points): a [cte] without a design "
                         "is a requirement, which needs an [optimize] table to design it")
    if isinstance(design, DesignEnvelope) and "sweep" in data:
        raise StudyError("[sweep] needs a design: give cte.thickness_mm and cte.control_points")
    study = Study(
        name=str(meta.get("name", default_name)),
        description=str(meta.get("description", "")),
        cte=design if isinstance(design, CTEDesign) else None,
        requirement_envelope=design if isinstance(design, DesignEnvelope) else None,
        material=_material(_table(data, "material")),
        analysis=_analysis(_table(data, "analysis", required=False)),
        requirements=_requirements(data["requirements"]) if "requirements" in data else None,
        export=_export(_table(data, "export", required=False)),
        hysteresis=_hysteresis(_table(data, "hysteresis")) if "hysteresis" in data else None,
        elbow=_elbow(_table(data, "elbow")) if "elbow" in data else None,
        elbow_control=_elbow_control(_table(data, "elbow_control")) if "elbow_control" in data else None,
    )
    if "optimize" in data:
        study = dataclasses.replace(study, optimize=_optimize(_table(data, "optimize"), study))
    if "sweep" in data:
        study = dataclasses.replace(study, sweep=_sweep(_table(data, "sweep"), study))
    return study


def _optimize(table: dict, study: Study) -> OptimizeSettings:
    _reject_unknown(table, _OPTIMIZE_KEYS, "optimize.")
    objective = table.get("objective", "max_torque")
    if not isinstance(objective, str) or objective not in OBJECTIVES:
        raise StudyError(f"optimize.objective: unknown {objective!r} (known: {', '.join(OBJECTIVES)})")

    def check_path(path):
        table_name, key, i, _ = parse_path(path, study)
        if table_name != "cte" or key not in ("thickness_mm", "width_mm", "control_points"):
            raise StudyError(f"optimize.variables: {path!r} cannot be optimised (thickness_mm, width_mm "
                             "or an interior cte.control_points[i][j])")
        if key == "control_points" and not 0 < i < len(study.cte.control_points) - 1:
            raise StudyError(f"optimize.variables: {path!r} is an end point, fixed on its ring")

    if "variables" not in table:  # a design from the requirement: variables and bounds of the envelope
        values = {"objective": objective}
    elif study.cte is None:
        raise StudyError("optimize.variables: a study without a design (no cte.thickness_mm and "
                         "cte.control_points) has its variables chosen by optimize; leave them out")
    else:
        values = {"objective": objective, "bounds": optimize_bounds(table.get("variables"), check_path)}
    cte = study.cte
    for path, (low, high) in values.get("bounds", {}).items():
        _, key, _, j = parse_path(path, study)
        allowed = {("control_points", 0): (cte.inner_ring_radius_mm, cte.outer_ring_inner_radius_mm, "mm"),
                   ("control_points", 1): (-2 * math.pi, 2 * math.pi, "rad")}.get((key, j), SIZE_RANGE_MM + ("mm",))
        if not allowed[0] <= low < high <= allowed[1]:
            raise StudyError(f"optimize.variables.{path}: bounds [{low:.4g}, {high:.4g}] reach outside "
                             f"{allowed[0]:.4g} .. {allowed[1]:.4g} {allowed[2]} (the values the design may take)")
    values.update(_angles(table, ("design_deflection",), "optimize."))
    for key, unit in (("target_a1_Nmm_per_rad", "N*mm/rad"), ("target_a2_Nmm_per_rad2", "N*mm/rad^2"),
                      ("target_a2_over_a1_per_rad", "1/rad")):
        if key in table:
            values[key] = _number(table, key, "optimize.", unit)
    if "target_torque_Nmm" in table:
        curve = table["target_torque_Nmm"]
        if not (isinstance(curve, list) and len(curve) >= 2 and all(
                isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in curve)):
            raise StudyError("optimize.target_torque_Nmm must be a list of [angle_deg, torque_Nmm] pairs")
        values["target_torque_Nmm"] = tuple((math.radians(a), float(t)) for a, t in curve)
    values.update(optimize_solver_options(table))
    if "design_checks" in table:
        checks = table["design_checks"]
        if not (isinstance(checks, list) and all(isinstance(c, str) for c in checks)):
            raise StudyError(f"optimize.design_checks must be a list of names ({', '.join(DESIGN_CHECKS)})")
        values["design_checks"] = tuple(checks)
    if "min_bend_radius_per_thickness" in table:
        values["min_bend_radius_per_thickness"] = _number(table, "min_bend_radius_per_thickness", "optimize.", "")
    for key in ("samples", "starts", "polishes"):
        if key in table:
            values[key] = _whole(table, key, "optimize.")
    if "gradient_step" in table:
        values["gradient_step"] = _number(table, "gradient_step", "optimize.", "")
    if "continuum_check" in table:
        if not isinstance(table["continuum_check"], bool):
            raise StudyError(f"optimize.continuum_check must be true or false, got {table['continuum_check']!r}")
        values["continuum_check"] = table["continuum_check"]
    if "continuum_mesh_mm" in table:
        values["continuum_mesh_mm"] = _number(table, "continuum_mesh_mm", "optimize.", "mm")
    if "root_zones" in table:
        values["root_zones"] = table["root_zones"]
    low, high = study.analysis.min_angle_rad, study.analysis.max_angle_rad
    angles = [values.get("design_deflection_rad")] + [a for a, _ in values.get("target_torque_Nmm", ())]
    outside = [a for a in angles if a is not None and not low - 1e-12 <= a <= high + 1e-12]
    if outside:
        raise StudyError(f"optimize: the angle {math.degrees(outside[0]):g} deg lies outside the analysis range "
                         f"{math.degrees(low):g} .. {math.degrees(high):g} deg (widen [analysis])")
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
                         method=method, samples=table.get("samples"), seed=table.get("seed", 0),
                         root_zones=table.get("root_zones", "direct"))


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
        if count > MAX_SWEEP_POINTS:
            raise StudyError(f"{prefix}.count is {count}, more than a sweep may have ({MAX_SWEEP_POINTS} points)")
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

