"""Write the generated reference pages of the documentation from the code's own definitions.

    python tools/docs_reference.py           # (re)write docs/reference/commands/*.md and docs/reference/study.md
    python tools/docs_reference.py --check   # exit 1, naming the files, when a page differs from the code

Command pages: one per click command (mkdocs-click renders its --help at build time), and an index
with each command's one-line help. Study-file page: every table and key a study loader accepts (the
loaders' own lists of known keys, recorded while the shipped studies load), its unit (from the key's
name), its default (from the dataclass field the key fills) and its meaning (from that dataclass's
docstring); the bounds that the loaders check are listed where :data:`BOUNDS` names them.
"""

import argparse
import contextlib
import dataclasses
import math
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from ctedesign.elbow.control import ElbowDevice  # noqa: E402
from ctedesign.elbow.experiments import ElbowControlSettings  # noqa: E402
from ctedesign.elbow.validation import Requirements  # noqa: E402
from ctedesign.geometry.cte import SIZE_RANGE_MM, CTEDesign, PrintLimits  # noqa: E402
from ctedesign.geometry.outline import BoltCircle, OutlineOptions  # noqa: E402
from ctedesign.materials import Material  # noqa: E402
from ctedesign.mechanics.cte_dynamics import MAX_TIME_STEPS, HysteresisSettings  # noqa: E402
from ctedesign.mechanics.beam_section import MAX_CURVE_POINTS, MAX_ELEMENTS, AnalysisSettings  # noqa: E402
from ctedesign.study import cte as cte_loader  # noqa: E402
from ctedesign.study import wrist as wrist_loader  # noqa: E402
from ctedesign.study.optimize_settings import OptimizeSettings  # noqa: E402
from ctedesign.study.sweep_settings import MAX_SWEEP_POINTS, SweepSettings  # noqa: E402
from ctedesign.wrist.control import Calibration  # noqa: E402
from ctedesign.wrist.experiments import WristControlSettings  # noqa: E402
from ctedesign.wrist.kinematics import WristGeometry  # noqa: E402
from ctedesign.wrist.statics import Payload  # noqa: E402
from ctedesign.wrist.transmission import TransmissionDesign  # noqa: E402
from ctedesign.wrist.validation import WristRequirements  # noqa: E402
from tools.cli_commands import COMMANDS  # noqa: E402

DOCS = REPO / "docs"
COMMAND_DIR = DOCS / "reference" / "commands"
STUDY_PAGE = DOCS / "reference" / "study.md"
STUDIES = REPO / "studies"

#: (study kind, table) -> the dataclasses whose fields the table's keys fill
TABLE_CLASSES = {
    ("cte", "study"): (), ("cte", "cte"): (CTEDesign,), ("cte", "material"): (Material,),
    ("cte", "analysis"): (AnalysisSettings,), ("cte", "print"): (PrintLimits,),
    ("cte", "export"): (OutlineOptions, BoltCircle), ("cte", "requirements"): (Requirements,),
    ("cte", "optimize"): (OptimizeSettings,), ("cte", "sweep"): (SweepSettings,),
    ("cte", "sweep.parameters.PATH"): (), ("cte", "hysteresis"): (HysteresisSettings,),
    ("cte", "elbow"): (ElbowDevice,), ("cte", "elbow_control"): (ElbowControlSettings,),
    ("wrist", "study"): (), ("wrist", "transmission"): (TransmissionDesign,),
    ("wrist", "kinematics"): (WristGeometry,), ("wrist", "calibration"): (Calibration,),
    ("wrist", "load"): (Payload,), ("wrist", "analysis"): (), ("wrist", "wrist_control"): (WristControlSettings,),
    ("wrist", "requirements"): (WristRequirements,), ("wrist", "optimize"): (OptimizeSettings,),
}

#: what a key means where no dataclass docstring says it
NOTES = {
    "study.name": "the study's name in every output (default: the file name)",
    "study.description": "one line describing the study",
    "material.name": "a built-in material (ABS, TPU, PLA; `ctedesign materials`); with other keys: overrides of it",
    "material.density_t_per_mm3": "density",
    "optimize.variables": "design path = [low, high] (CTE: `cte.<key>`, `cte.control_points[i][j]`; wrist: "
                          "`transmission.<field>`); without it a CTE study is a design from a requirement",
    "optimize.target_torque_Nmm": "[[angle_deg, torque_Nmm], ...] points of the target curve",
    "optimize.design_deflection_deg": "deflection where `max_torque` maximises the torque",
    "optimize.deflection_margin_deg": "deflection the link keeps beyond the saturation preload before a lever "
                                      "end stop (wrist)",
    "sweep.parameters": "design path = a list of values, `{ values = [...] }`, `{ range = [lo, hi], count = n }` "
                        "or `{ bounds = [lo, hi] }` (sampled methods)",
    "sweep.parameters.PATH.values": "the values, in the path's unit",
    "sweep.parameters.PATH.range": "[low, high], with `count` evenly spaced values",
    "sweep.parameters.PATH.count": "number of values of a range",
    "sweep.parameters.PATH.bounds": "[low, high] box of a sampled sweep",
    "elbow.gearbox_ratio": "motor gearbox ratio (multiplies with bevel_ratio)",
    "elbow.bevel_ratio": "bevel gear ratio (multiplies with gearbox_ratio)",
    "elbow.forearm_mass_g": "forearm mass", "elbow.payload_mass_g": "payload mass",
    "elbow.motor_rotor_inertia_gcm2": "rotor inertia of one motor", "elbow.motor_rated_torque_mNm":
        "rated torque of one motor",
    "load.mass_kg": "payload mass",
    "requirements.payload_mass_kg": "payload mass (overrides [load])",
    "analysis.max_deflection_deg": "largest transmission deflection of the curve (wrist)",
    "analysis.step_deg": "output angle step",
    "requirements.motor_travel_deg": "largest motor rotation either way; with a range of motion it bounds q + e",
    "print.nozzle_mm": "nozzle diameter of the printer",
    "print.min_wall_mm": "thinnest wall the part may have (H must be at least this)",
    "print.min_gap_mm": "narrowest gap between neighbouring beams or a beam and a ring",
    "export.inner_bolts": "number of bolt holes through the hub", "export.outer_bolts":
        "number of bolt holes through the outer ring",
    "export.inner_bolt_diameter_mm": "hub bolt hole diameter", "export.outer_bolt_diameter_mm":
        "outer-ring bolt hole diameter",
    "export.inner_bolt_radius_mm": "radius of the hub's bolt circle (default: middle of the hub wall)",
    "export.outer_bolt_radius_mm": "radius of the outer ring's bolt circle (default: middle of the ring wall)",
    "export.inner_bolt_angle_deg": "angle of the first hub bolt; the others at equal steps",
    "export.outer_bolt_angle_deg": "angle of the first outer-ring bolt; the others at equal steps",
    "optimize.target_a1_Nmm_per_rad": "target a1 of `target_coefficients`",
    "optimize.target_a2_Nmm_per_rad2": "target a2 of `target_coefficients`",
    "optimize.target_a2_over_a1_per_rad": "target a2/a1 of `target_coefficients`",
    "optimize.seed": "seed of differential evolution (`global`) and of a requirement's Sobol samples",
    "optimize.max_iterations": "iteration limit of SLSQP (per polish) or of differential evolution",
    "optimize.workers": "processes of `global` (-1: all cores)",
    "optimize.population": "population factor of `global`",
    "optimize.continuum_mesh_mm": "element size of that continuum check (default: the verify default)",
    "elbow_control.position_pole_rad_per_s": "every pole of the position chain (pole placement)",
    "elbow_control.stiffness_pole_rad_per_s": "every pole of the stiffness chain",
    "elbow_control.step_s": "integration step of the plant (RK4)",
    "elbow_control.duration_s": "length of each experiment",
    "elbow_control.sample_rate_Hz": "controller sample rate (0: continuous feedback)",
    "elbow_control.sine_amplitude_deg": "amplitude of the sine experiment's position reference (the product's choice)",
    "elbow_control.sine_frequency_Hz": "frequency of the sine experiment (the product's choice)",
    "elbow_control.sine_ramp_s": "smooth start of the sine",
    "elbow_control.stiffness_initial_Nmm_per_rad": "joint stiffness setpoint at the start",
    "elbow_control.stiffness_steps_Nmm_per_rad": "[[time_s, setpoint], ...] stiffness steps",
    "elbow_control.position_steps_deg": "[[time_s, angle], ...] position steps of the step experiment",
    "elbow_control.transition_s": "smoothing time of each step",
    "elbow_control.position_noise_deg": "standard deviation of the position measurement noise",
    "elbow_control.velocity_noise_rad_per_s": "standard deviation of the velocity measurement noise",
    "elbow_control.seed": "seed of the measurement noise",
    "elbow_control.pole_placement": '`"equal_poles"` or `"equal_bandwidth"` (order-4 chains at the -3 dB '
                                    "bandwidth of case b's order-3 chain)",
    "wrist.optimize.seed": "seed of differential evolution (`global`)",
}

#: defaults the dataclasses cannot say (the loader decides them)
DEFAULTS = {"material.name": "", "material.E_MPa": "the named material's", "material.nu": "the named material's",
            "material.stress_limit_MPa": "the named material's", "material.density_t_per_mm3": "the named material's",
            "material.damping_Ns_per_mm": "the named material's", "material.retardation_time_s": "the named material's",
            "export.inner_bolts": "`0`", "export.outer_bolts": "`0`", "export.inner_bolt_angle_deg": "`0`",
            "export.outer_bolt_angle_deg": "`0`", "analysis.min_angle_deg": "-max_angle",
            "study.name": "the file name", "study.description": '`""`'}

#: the bounds the loaders check (where they are simple ranges), by key
_SIZE = f"{SIZE_RANGE_MM[0]:g} .. {SIZE_RANGE_MM[1]:g} mm"
BOUNDS = {
    **{f"cte.{key}": _SIZE for key in ("width_mm", "thickness_mm", "bore_radius_mm", "inner_ring_radius_mm",
                                       "outer_ring_inner_radius_mm", "outer_ring_radius_mm")},
    "cte.beams": ">= 1, neighbours may not overlap",
    "cte.control_points": "first on the inner ring, last on the outer ring, the spline inside the annulus",
    "material.E_MPa": "0.1 .. 1e6 MPa",
    **{f"print.{key}": "0.01 .. 100 mm" for key in ("nozzle_mm", "min_wall_mm", "min_gap_mm")},
    "analysis.elements": f"2 .. {MAX_ELEMENTS}",
    "analysis.step_deg": f"at most {MAX_CURVE_POINTS} points per curve",
    "requirements.stress_safety_factor": "1 .. 100",
    "hysteresis.elements": f"2 .. {MAX_ELEMENTS}",
    "hysteresis.amplitude_deg": "at most 180 deg",
    "hysteresis.steps_per_cycle": f"steps_per_cycle x (ramp_cycles + cycles) <= {MAX_TIME_STEPS}",
    "sweep.samples": f"points in all at most {MAX_SWEEP_POINTS}",
}

_UNITS = (("_Nmm_per_rad", "N*mm/rad"), ("_Nmms_per_rad", "N*mm*s/rad"), ("_Nmm_per_rad2", "N*mm/rad^2"),
          ("_per_rad", "1/rad"), ("_rad_per_s", "rad/s"), ("_N_per_mm", "N/mm"), ("_Ns_per_mm", "N*s/mm"),
          ("_t_per_mm3", "t/mm^3"), ("_mm_per_s2", "mm/s^2"), ("_per_s", "1/s"), ("_mNm", "mN*m"),
          ("_gcm2", "g*cm^2"), ("_Nmm", "N*mm"), ("_MPa", "MPa"), ("_mm", "mm"), ("_deg", "deg"),
          ("_rad", "rad"), ("_Hz", "Hz"), ("_kg", "kg"), ("_g", "g"), ("_s", "s"))


def unit_of(key: str) -> str:
    """The unit a key's name carries (``thickness_mm``: mm), or "" for a pure number or a word."""
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return ""


def recorded_keys() -> dict[tuple[str, str], tuple[str, ...]]:
    """(study kind, table) -> the keys its loader accepts: the loaders' own lists, recorded while
    every shipped study loads (a table no shipped study has is an error here)."""
    recorded, kind = {}, ["cte"]
    modules = [m for name, m in sorted(sys.modules.items())
               if name.startswith("ctedesign.study.") and hasattr(m, "_reject_unknown")]
    real = modules[0]._reject_unknown

    def reject_unknown(table, known, prefix):
        name = prefix.rstrip(".")
        if name.startswith("sweep.parameters."):
            name = "sweep.parameters.PATH"
        recorded.setdefault((kind[0], name), tuple(known))
        return real(table, known, prefix)

    with contextlib.ExitStack() as stack:
        for module in modules:  # every study module that checks keys, wherever the check is imported
            stack.callback(setattr, module, "_reject_unknown", module._reject_unknown)
            module._reject_unknown = reject_unknown
        for path in sorted(STUDIES.glob("*.toml")):
            kind[0] = "wrist" if wrist_loader.is_wrist_study(path) else "cte"
            if kind[0] == "wrist":
                wrist_loader.load_wrist_study(path)
            else:
                cte_loader.load_study(path, requirement=True)
    tables = {("cte", t) for t in cte_loader.KNOWN_TABLES} | {("wrist", t) for t in wrist_loader.WRIST_TABLES}
    missing = sorted(t for t in tables if t not in recorded)
    if missing:
        raise SystemExit(f"no shipped study has the table(s) {missing}: add one so that its keys are listed")
    return recorded


def _field_docs(cls) -> dict[str, str]:
    """Field name -> its text in the class docstring's ``Attributes:`` section."""
    doc = cls.__doc__ or ""
    if "Attributes:" not in doc:
        return {}
    entries, names, text = {}, None, []
    for line in doc.split("Attributes:", 1)[1].splitlines():
        match = re.match(r"^\s{4,8}([A-Za-z_][\w, ]*):\s*(.*)$", line)
        if match and not line.startswith(" " * 12):
            if names:
                entries.update({n: " ".join(text) for n in names})
            names, text = [n.strip() for n in match.group(1).split(",")], [match.group(2).strip()]
        elif names and line.strip():
            text.append(line.strip())
    if names:
        entries.update({n: " ".join(text) for n in names})
    return entries


def _field_for(key: str, table: str) -> list[str]:
    """Field names a key may fill, in order of preference."""
    names = [key]
    for suffix, internal in (("_deg", "_rad"), ("_kg", "_t"), ("_g", "_t"), ("_gcm2", "_t_mm2"),
                             ("_mNm", "_Nmm")):
        if key.endswith(suffix):
            names.append(key[: -len(suffix)] + internal)
    if table == "export" and re.match(r"(inner|outer)_bolt", key):  # inner_bolt_diameter_mm -> diameter_mm
        names.append(re.sub(r"^(inner|outer)_bolts?_?", "", key) or "count")
        if key.endswith("_bolts"):
            names.append("count")
    return names


def _default_text(cls, name: str, key: str) -> str:
    for f in dataclasses.fields(cls):
        if f.name != name:
            continue
        if f.default is dataclasses.MISSING:
            return "required" if f.default_factory is dataclasses.MISSING else "see below"
        value = f.default
        if value is None:
            return "none"
        if isinstance(value, float) and key.endswith("_deg") and name.endswith("_rad"):
            value = round(math.degrees(value), 6)
        elif isinstance(value, float) and name.endswith("_t") and key.endswith(("_kg", "_g")):
            value = value * (1e3 if key.endswith("_kg") else 1e6)
        elif isinstance(value, float) and name.endswith("_t_mm2"):
            value = value * 1e4
        if isinstance(value, tuple) and value and key.endswith("_deg"):
            if all(isinstance(v, float) for v in value):
                value = tuple(round(math.degrees(v), 6) for v in value)
            elif all(isinstance(v, tuple) and len(v) == 2 for v in value):  # [time_s, angle] pairs
                value = tuple((t, round(math.degrees(a), 6)) for t, a in value)
        if isinstance(value, str):
            return f'`"{value}"`'
        if isinstance(value, bool):
            return f"`{str(value).lower()}`"
        return f"`{value:g}`" if isinstance(value, float) else f"`{value}`"
    return ""


def key_rows(kind: str, table: str, keys: tuple[str, ...]) -> list[tuple[str, str, str, str, str]]:
    """(key, unit, default, bounds, meaning) of every key of a table."""
    classes = TABLE_CLASSES[(kind, table)]
    docs = {}
    for cls in classes:
        for name, text in _field_docs(cls).items():
            docs.setdefault(name, (cls, text))
    rows = []
    for key in keys:
        meaning = NOTES.get(f"{kind}.{table}.{key}", NOTES.get(f"{table}.{key}", ""))
        default = ""
        for name in _field_for(key, table):
            owner = next((c for c in classes if any(f.name == name for f in dataclasses.fields(c))), None)
            if owner is not None:
                default = default or _default_text(owner, name, key)
            if name in docs and not meaning:
                meaning = docs[name][1]
        default = DEFAULTS.get(f"{table}.{key}", default)
        rows.append((key, unit_of(key), default, BOUNDS.get(f"{table}.{key}", ""), _markdown(meaning)))
    names = {row[0] for row in rows}
    folded = []
    for key, unit, default, bounds, meaning in rows:
        if key.endswith("_rad") and key[:-4] + "_deg" in names:
            continue  # shown with its _deg twin
        if key.endswith("_deg") and key[:-4] + "_rad" in names:
            folded.append((f"`{key}` or `{key[:-4]}_rad`", "deg (or rad)", default, bounds, meaning))
        else:
            folded.append((f"`{key}`", unit, default, bounds, meaning))
    return folded


def _markdown(text: str) -> str:
    """A docstring's reST as Markdown table text, the papers named as the documentation names them."""
    text = re.sub(r":(?:func|mod|class|attr|data):`~?\.?([^`]+)`", r"`\1`", text).replace("``", "`")
    text = text.replace("seed 000", "the elbow paper").replace("seed 001", "the wrist paper")
    return text.replace("|", "\\|")


def study_page() -> str:
    recorded = recorded_keys()
    lines = [
        "# Study files",
        "",
        "<!-- generated by `python tools/docs_reference.py` from the study loaders; do not edit -->",
        "",
        "A study is a TOML file. Keys carry their unit in the name (`thickness_mm`, `max_angle_deg`); an "
        "angle may be given as `NAME_deg` or `NAME_rad` (not both). Unknown tables and keys are errors, "
        "so a typo never passes silently; every error is one line naming the key and its unit, exit 2. "
        "Every number must be finite and 0 or of magnitude 1e-12 .. 1e12 (keys named `seed` excepted); "
        "a study file is a regular file of at most 1 MB, nested at most 8 deep.",
        "",
        "Below, every key each loader accepts: its unit, its default (*required* where the loader asks "
        "for it; empty where the default depends on other keys, see the meaning) and the bounds the "
        "loader checks where they are a simple range. The design itself is checked as a whole when it "
        "loads (ring radii in order, the spline inside the annulus, neighbouring beams apart by "
        "`print.min_gap_mm`, H at least `print.min_wall_mm`).",
        "",
        "A CTE study whose `[cte]` has neither `thickness_mm` nor `control_points` and whose `[optimize]` "
        "has no `variables` is a *requirement*: `optimize` designs both (see the [tutorial](../tutorial.md)). "
        "A study with a `[transmission]` table is a *wrist study*.",
        "",
    ]
    for kind, title in (("cte", "CTE studies"), ("wrist", "Wrist studies")):
        lines += [f"## {title}", ""]
        tables = [t for (k, t) in recorded if k == kind and t]
        order = cte_loader.KNOWN_TABLES + ("sweep.parameters.PATH",) if kind == "cte" else wrist_loader.WRIST_TABLES
        for table in sorted(tables, key=order.index):
            heading = "[sweep.parameters] entries" if table == "sweep.parameters.PATH" else f"[{table}]"
            lines += [f"### {heading} ({'CTE' if kind == 'cte' else 'wrist'}) {{#{kind}-{table.replace('.', '-').lower()}}}", "",
                      "| key | unit | default | bounds | meaning |", "| --- | --- | --- | --- | --- |"]
            lines += [f"| {' | '.join(row)} |" for row in key_rows(kind, table, recorded[(kind, table)])]
            lines.append("")
    return "\n".join(lines)


def command_pages() -> dict[Path, str]:
    """One page per command and the index."""
    pages = {}
    index = ["# Commands", "",
             "<!-- generated by `python tools/docs_reference.py` from the click commands; do not edit -->", "",
             "Each page is the command's own `--help`, rendered when the site is built. `ctedesign COMMAND -h` "
             "prints the same (the help names the papers by their sources' names: seed 000 is the elbow "
             "paper, seed 001 the wrist paper, see [papers](../../papers.md)). Exit codes: "
             "[one table](../exit-codes.md).", "",
             "| command | what it does |", "| --- | --- |"]
    for name, command in COMMANDS.items():
        attribute = name.replace("-", "_")
        pages[COMMAND_DIR / f"{name}.md"] = "\n".join([
            "<!-- generated by `python tools/docs_reference.py`; do not edit -->", "",
            "::: mkdocs-click",
            "    :module: tools.cli_commands",
            f"    :command: {attribute}",
            f"    :prog_name: ctedesign {name}",
            "    :depth: 0",
            "    :style: plain",
            "    :list_subcommands: true",
            ""])
        summary = (command.get_short_help_str(limit=200) or "").replace("|", "\\|")
        index.append(f"| [`{name}`]({name}.md) | {summary} |")
    pages[COMMAND_DIR / "index.md"] = "\n".join(index) + "\n"
    return pages


def generated() -> dict[Path, str]:
    pages = command_pages()
    pages[STUDY_PAGE] = study_page()
    return pages


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing; exit 1 on a difference")
    args = parser.parse_args(argv)
    pages = generated()
    stale = sorted(p for p in COMMAND_DIR.glob("*.md") if p not in pages)
    if args.check:
        differ = [p for p, text in pages.items() if not p.exists() or p.read_text(encoding="utf-8") != text]
        for path in differ + stale:
            print(f"out of date: {path.relative_to(REPO)} (run python tools/docs_reference.py)", file=sys.stderr)
        return 1 if differ or stale else 0
    for path in stale:
        path.unlink()
    for path, text in pages.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
