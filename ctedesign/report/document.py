"""One Markdown report of the whole chain for a study, with its figures (``ctedesign report``).

A CTE study runs: torque curve, quadratic fit, validation against ``[requirements]`` (when given),
the hysteresis run and b1 (when the material has damping), the elbow controller experiments (when
``[elbow]`` is given) and, on request, the continuum check at the study's +-max angle. A wrist study
(a ``[transmission]`` table) runs: transmission curve, stiffness against preload and the Sect. 8.5
control experiment. Everything is computed before anything is returned: the caller writes the
Markdown and the PNG figures, so a failure leaves nothing half written. Pure: no printing.

The report's verdict (:attr:`ReportDocument.verdict`, first thing on the page) gathers the failures
and caveats of every section in the words of :mod:`ctedesign.checks`: the validation's failed rows
(on a mesh checked as ``validate`` checks it), a continuum that disagrees, and what the elbow
controller achieved: a stiffness that misses its setpoint by more than
:data:`CONTROL_STIFFNESS_TOLERANCE` (RMS over the run, against the RMS setpoint) fails in the
nominal full controller (case c) and is a caveat in the others, with the cause when the controller's
quadratic CTE model explains it.
"""

import base64
import dataclasses
import html
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..checks import verdict_line
from ..study.reading import _read_toml

#: quick mode: elbow experiments shortened to this (s), and the hysteresis discretisation
QUICK_ELBOW_DURATION_S = 4.0
QUICK_HYSTERESIS_ELEMENTS = 20
QUICK_HYSTERESIS_STEPS = 100
#: largest RMS stiffness error of a control run as a fraction of its RMS stiffness setpoint
CONTROL_STIFFNESS_TOLERANCE = 0.10
#: the run whose miss is a failure: the full controller (dynamic FL with damping) on the nominal model
JUDGED_CASE = "c"
#: every file a report may write into its folder (the document, its HTML form and the figures)
REPORT_FILES = ("report.md", "report.html", "curve.png", "hysteresis.png", "control_sine.png", "control_step.png",
                "measured.png", "transmission.png", "compliance.png", "wrist_circles.png", "wrist_series.png")
#: stiffness sweep of the wrist report (rad)
WRIST_REPORT_PRELOADS_RAD = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)


#: key numbers of the report: key -> (human label, unit, factor from the key's unit to the shown one)
KEY_LABELS = {
    "study": ("study", "", None),
    "kind": ("kind of study", "", None),
    "quick": ("quick mode", "", None),
    "peak_stress_MPa": ("peak stress over the simulated range", "MPa", 1.0),
    "stress_limit_MPa": ("material stress limit", "MPa", 1.0),
    "clockwise_end_torque_Nmm": ("spring torque at the clockwise end of the range", "N*mm", 1.0),
    "counterclockwise_end_torque_Nmm": ("spring torque at the counter-clockwise end of the range", "N*mm", 1.0),
    "a1_Nmm_per_rad": ("a1, linear coefficient of psi(e) (eq 4)", "N*mm/rad", 1.0),
    "a2_Nmm_per_rad2": ("a2, quadratic coefficient of psi(e) (eq 4)", "N*mm/rad^2", 1.0),
    "in_validity_domain": ("design inside the beam model's validity domain", "", None),
    "printable": ("printable as exported (the [print] limits)", "", None),
    "requirements_passed": ("joint meets the [requirements], validity and printability rows included", "", None),
    "b1_Nmms_per_rad": ("b1, viscous coefficient (eq 10)", "N*mm*s/rad", 1.0),
    "hysteresis_energy_error": ("energy per cycle of the eq 10 fit against the loop's, error", "%", 100.0),
    "continuum_agrees": ("beam model agrees with the plane-stress continuum", "", None),
    "saturation_preload_rad": ("saturation preload (motor limit, neutral posture)", "rad", 1.0),
    "packaging_width_mm": ("packaging width of one leg", "mm", 1.0),
    "neutral_stiffness_range_Nmm_per_rad": ("coupler stiffness range, neutral posture", "N*mm/rad", 1.0),
    "largest_stiffness_error": ("largest error of the eq 28 stiffness against the model (Frobenius)", "%", 100.0),
    "rms_load_deflection_deg": ("RMS payload deflection of each loaded run", "deg", 1.0),
    "elbow_stiffness_setpoints_held": ("stiffness setpoints reachable, and placed by the controller's model "
                                       "within 5 %", "", None),
}
#: unit suffixes of keys without an entry in KEY_LABELS (longest first)
KEY_UNIT_SUFFIXES = (("_Nmm_per_rad2", "N*mm/rad^2"), ("_Nmm_per_rad", "N*mm/rad"), ("_Nmms_per_rad", "N*mm*s/rad"),
                     ("_Nmm", "N*mm"), ("_MPa", "MPa"), ("_deg", "deg"), ("_rad", "rad"), ("_mm", "mm"),
                     ("_s", "s"))


def key_label(key: str) -> tuple[str, str, float | None]:
    """Human label, unit and factor of a key number (derived from the key's unit suffix when the
    key has no entry in KEY_LABELS)."""
    if key in KEY_LABELS:
        return KEY_LABELS[key]
    for suffix, unit in KEY_UNIT_SUFFIXES:
        if key.endswith(suffix):
            return key[: -len(suffix)].replace("_", " "), unit, 1.0
    return key.replace("_", " "), "", None


@dataclass
class ReportDocument:
    """The report's Markdown text, its figures (file name -> PNG bytes), its key numbers and the
    same report as one self-contained HTML page (figures inline)."""

    markdown: str
    figures: dict[str, bytes] = field(default_factory=dict)
    key_numbers: dict = field(default_factory=dict)
    html: str = ""
    failures: list[str] | None = None  # None: a report without a verdict (a wrist study)
    caveats: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.failures

    @property
    def verdict(self) -> str:
        """The report's verdict line (see :func:`ctedesign.checks.verdict_line`)."""
        return verdict_line(self.failures or [], self.caveats)


def is_wrist_study(path: str | Path) -> bool:
    """True for a wrist study file (it has a ``[transmission]`` table)."""
    _, data = _read_toml(Path(path))
    return "transmission" in data


def build_report(path: str | Path, quick: bool = False, verify: bool = False, progress=None,
                 measured: str | Path | None = None) -> ReportDocument:
    """The report of the study file ``path``; ``progress(text)`` names each stage as it starts;
    ``measured``: a rig CSV shown beside the model (CTE studies)."""
    if is_wrist_study(path):
        from ..study.wrist import load_wrist_study

        if verify:
            from ..errors import StudyError

            raise StudyError(f"{path}: --verify checks a CTE against the continuum; a wrist study has no CTE")
        if measured:
            from ..errors import StudyError

            raise StudyError(f"{path}: --measured compares a CTE with its rig data; a wrist study has no CTE")
        return wrist_report(load_wrist_study(path), quick, progress)
    from ..spring.measurement import read_measurement
    from ..study.cte import load_study

    return cte_report(load_study(path), quick, verify, progress,
                      read_measurement(measured) if measured else None)


class _Sections:
    """Markdown and the same HTML under construction."""

    def __init__(self, title: str):
        self.title = title
        self.lines = [f"# {title}", "", f"Generated by ctedesign {__version__}.", ""]
        self.html = [f"<h1>{html.escape(title)}</h1>", f"<p>Generated by ctedesign {html.escape(__version__)}.</p>"]
        self.figures = {}

    def bullets(self, items: list[str]):
        """A list: Markdown "- " lines, an HTML <ul>."""
        if items:
            self.lines += [f"- {item}" for item in items] + [""]
            self.html.append("<ul>" + "".join(f"<li>{_inline_html(item)}</li>" for item in items) + "</ul>")

    def heading(self, text: str):
        self.lines += [f"## {text}", ""]
        self.html.append(f"<h2>{html.escape(text)}</h2>")

    def text(self, *paragraphs: str):
        for paragraph in paragraphs:
            if paragraph:
                self.lines += [paragraph, ""]
                self.html.append(f"<p>{_inline_html(paragraph)}</p>")

    def block(self, text: str):
        self.lines += ["```", text.rstrip("\n"), "```", ""]
        self.html.append(f"<pre>{html.escape(text.rstrip())}</pre>")

    def figure(self, name: str, png: bytes, caption: str):
        assert name in REPORT_FILES, name  # the CLI checks these names against the inputs before the work
        self.figures[name] = png
        self.lines += [f"![{caption}]({name})", ""]
        source = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
        self.html.append(f'<figure><img src="{source}" alt="{html.escape(caption)}">'
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def table(self, rows: list[tuple[str, str, str]]):
        self.lines += ["| quantity | value | unit |", "|---|---:|---|"] + [f"| {a} | {b} | {c} |" for a, b, c in rows] + [""]
        body = "".join(f"<tr><td>{html.escape(a)}</td><td class=num>{html.escape(b)}</td><td>{html.escape(c)}</td></tr>"
                       for a, b, c in rows)
        self.html.append(f"<table><tr><th>quantity</th><th>value</th><th>unit</th></tr>{body}</table>")

    def key_table(self, key: dict):
        """The key numbers with human labels and units (nested tables are left to the sections)."""
        rows = []
        for name, value in key.items():
            if isinstance(value, dict):
                continue
            label, unit, factor = key_label(name)
            rows.append((label, _format(value, factor), unit))
        self.table(rows)

    def document(self, key_numbers: dict, failures: list[str] | None = None, caveats=()) -> ReportDocument:
        """The finished report; with ``failures`` (a list, empty for a pass) the verdict and the
        ``caveats`` go first, under the title (None: a report without a verdict)."""
        caveats = list(caveats)
        if failures is not None:
            line = verdict_line(failures, caveats)
            lines = [f"**{line}**", ""] + ([f"- {c}" for c in caveats] + [""] if caveats else [])
            self.lines[4:4] = lines
            self.html[2:2] = [f'<p class=verdict><strong>{html.escape(line)}</strong></p>'] + (
                ["<ul>" + "".join(f"<li>{html.escape(c)}</li>" for c in caveats) + "</ul>"] if caveats else [])
        page = ("<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8>"
                f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>\n"
                + "\n".join(self.html) + "\n</body></html>\n")
        return ReportDocument("\n".join(self.lines), self.figures, key_numbers, page,
                              None if failures is None else list(failures), caveats)


_CSS = ("body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em;color:#222}"
        "pre{background:#f4f4f4;padding:.8em;overflow-x:auto;font-size:.85em;white-space:pre-wrap;"
        "overflow-wrap:anywhere}"
        ".verdict{font-size:1.15em;padding:.5em .8em;background:#eef;border-left:.4em solid #447}"
        "img{max-width:100%}figure{margin:1em 0}figcaption{color:#555;font-size:.9em}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left}"
        "td.num{text-align:right;font-variant-numeric:tabular-nums}")


def _inline_html(text: str) -> str:
    """Escaped paragraph with the Markdown the report uses inline: **bold** and `code`."""
    escaped = html.escape(text)
    escaped = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", escaped)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", escaped)


def _stage(progress, text):
    if progress:
        progress(text)


# ------------------------------------------------------------------------------------- CTE
def cte_report(study, quick: bool = False, verify: bool = False, progress=None, measurement=None) -> ReportDocument:
    """Curve, fit, validation, hysteresis, elbow control and optionally the continuum check and the
    measured spring (a :class:`~ctedesign.spring.measurement.Measurement`)."""
    from ..mechanics.fitting import fit_curve
    from ..spring.pipeline import identify_cte, static_curve
    from .cte import curve_plot_png, curve_summary, curve_table, fit_text, hysteresis_plot_png, hysteresis_text, summary_text
    from .elbow_control import control_findings, elbow_control_plot_png, elbow_control_text
    from ..geometry.printability import check_printability
    from ..elbow.validation import validate_converged
    from ..checks import validation_table

    design, material = study.cte, study.material
    out = _Sections(f"{study.name}: CTE design report")
    out.text(study.description or "", f"{design.beams} beams, {material.name}, H = {design.thickness_mm:g} mm, "
             f"B = {design.width_mm:g} mm, rings R1 = {design.inner_ring_radius_mm:g} mm, "
             f"R2 = {design.outer_ring_inner_radius_mm:g} mm; {study.analysis.elements} beam elements"
             + ("; quick mode (coarser hysteresis and shorter control runs)" if quick else ""))
    key = {"study": study.name, "kind": "cte", "quick": quick}
    failures, findings = [], []

    _stage(progress, "torque curve")
    curve = static_curve(study)
    summary = curve_summary(curve)
    key["peak_stress_MPa"] = summary["peak_stress_MPa"]
    key["stress_limit_MPa"] = summary["stress_limit_MPa"]
    ends = {label: summary[label]["torque_Nmm"] for label in ("clockwise_end", "counterclockwise_end")}
    key.update({f"{label}_torque_Nmm": value for label, value in ends.items()})
    out.heading("Torque curve")
    out.block(curve_table(curve) + "\n\n" + summary_text(summary))
    out.figure("curve.png", curve_plot_png(curve, f"{study.name}: {material.name}"), "torque, stiffness, stress")

    _stage(progress, "printability")
    printability = check_printability(design, study.export)
    key["in_validity_domain"] = curve.validity.inside
    key["printable"] = printability.printable
    out.heading("Caveats: where the model holds and what prints")
    caveats = [f"warning: {w}" for w in curve.warnings]
    caveats.append(f"beam model: {curve.validity.summary()}")
    caveats.append(f"stress model: {curve.stress_model.replace('_', ' ')}"
                   + (f", root fillet {curve.root_fillet_mm:g} mm" if curve.stress_model == "curved_beam" else
                      " (tight bends and root fillets are not seen)"))
    roots = {"rigid": "rigid clamps", "elastic": "elastic (a root spring at a right-angled root)",
             "continuum": "continuum (the rings with their root zones, condensed from the printed part's "
                          "plane-stress continuum)",
             "continuum_3d": "continuum 3D (the rings with their root zones, condensed from the printed "
                             "part's 3D continuum through the width)"}[curve.root_model]
    caveats.append(f"roots: {roots}")
    caveats.append("printable as exported: " + ("yes" if printability.printable else
                                                 "NO, export refuses it: " + "; ".join(printability.problems)))
    out.bullets(caveats)

    check = None
    if verify:
        _stage(progress, "continuum check")
        from ..spring.verify import verify_study
        from .continuum import verification_text

        limit = max(abs(study.analysis.min_angle_rad), abs(study.analysis.max_angle_rad))
        check = verify_study(study, [-limit, limit])
        key["continuum_agrees"] = check.agrees
        if not check.agrees:
            failures.append(f"the beam model disagrees with the continuum beyond {100 * check.tolerance:g} %")
        out.heading("Continuum check")
        out.text(f"Beam model against an FE model of the printed outline at +-{math.degrees(limit):g} deg, "
                 f"tolerance {100 * check.tolerance:g} %: **{'agrees' if check.agrees else 'DISAGREES'}** "
                 f"({check.dofs} dofs, mesh {'converged' if check.converged_mesh else 'NOT converged'}).")
        out.block(verification_text(check))

    _stage(progress, "quadratic fit")
    fit = fit_curve(curve)
    key["a1_Nmm_per_rad"], key["a2_Nmm_per_rad2"] = fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2
    out.heading("Quadratic fit (eq 4)")
    out.block(fit_text(fit))

    if study.requirements is not None:
        _stage(progress, "validation")
        validation, judged, _, mesh = validate_converged(study, verification=check, curve=curve,
                                                         printability=printability)
        key["requirements_passed"] = validation.passed
        out.heading("Validation against [requirements]")
        failed = [c.name for c in validation.checks if not c.passed]
        if failed:
            failures.append(f"validation: {'; '.join(failed)}")
        if judged.analysis.elements != study.analysis.elements:
            findings.append(f"the validation is taken on {judged.analysis.elements} beam elements: on the study's "
                            f"{study.analysis.elements} a refined mesh changed its verdict")
        out.text(f"Joint of two CTEs, with the caveats above as rows: **{'PASS' if validation.passed else 'FAIL'}**"
                 + (f" ({'; '.join(failed)})." if failed else "."))
        out.block(validation_table(validation))

    if measurement is not None:
        _measured_section(out, study, curve, measurement, key)

    identified = None
    if material.retardation_time_s:
        _stage(progress, "hysteresis")
        hysteresis_study = study
        if quick:
            base = study.hysteresis or _default_hysteresis(study)
            hysteresis_study = dataclasses.replace(study, hysteresis=dataclasses.replace(
                base, elements=min(base.elements, QUICK_HYSTERESIS_ELEMENTS),
                steps_per_cycle=min(base.steps_per_cycle, QUICK_HYSTERESIS_STEPS)))
        identified = identify_cte(hysteresis_study, curve)
        key["b1_Nmms_per_rad"] = identified.damping.b1_Nmms_per_rad
        key["hysteresis_energy_error"] = identified.damping.energy_error
        out.heading("Hysteresis and damping (eq 10)")
        out.block(hysteresis_text(identified, study))
        out.figure("hysteresis.png", hysteresis_plot_png(identified, f"{study.name}: hysteresis loop"),
                   "hysteresis loop")

    if study.elbow is not None and identified is not None:
        _stage(progress, "elbow control")
        result = _elbow_control(study, identified, quick)
        out.heading("Elbow control (seed 000 Sect. 6)")
        out.block(elbow_control_text(result, identified))
        failed, cautions = control_findings(result, identified.curve, identified.fit.direction,
                                            CONTROL_STIFFNESS_TOLERANCE, JUDGED_CASE)
        failures.extend(failed)
        findings.extend(cautions)
        out.text(f"What the controller achieved: {verdict_line(failed, cautions).removeprefix('VERDICT: ')}; "
                 "the joint stiffness must follow "
                 f"its setpoint within {100 * CONTROL_STIFFNESS_TOLERANCE:g} % RMS in case {JUDGED_CASE} on the "
                 "nominal model.")
        out.bullets(failed + cautions)
        rows = result.table()
        key["elbow_rms_position_error_deg"] = {f"{r['experiment']} {r['case']} {r['model']}": r["rms_position_error_deg"]
                                               for r in rows}
        key["elbow_stiffness_setpoints_held"] = not result.warnings
        if result.setpoints.reach_warning:  # (a model misplacing them is the findings' cause above)
            out.text(f"- warning: {result.setpoints.reach_warning}")
        for experiment in dict.fromkeys(r["experiment"] for r in rows):
            out.figure(f"control_{experiment}.png", elbow_control_plot_png(result, experiment,
                                                                           f"{study.name}: {experiment} experiment"),
                       f"{experiment} experiment")
    elif study.elbow is not None:
        out.heading("Elbow control")
        out.text(f"Skipped: material {material.name} has no damping data to identify b1 from.")

    out.heading("Key numbers")
    out.key_table(key)
    return out.document(key, failures, findings)


def _measured_section(out: _Sections, study, curve, measurement, key: dict):
    """The measured spring beside the model and the joint stiffness range of two measured springs."""
    from ..spring.measured import compare_measured
    from .calibration import measured_plot_png, measured_text

    comparison = compare_measured(study, curve, measurement)
    key["measured_minus_model_rms_Nmm"] = comparison.model_minus_measured_rms_Nmm
    if comparison.validation and comparison.validation.reachable_stiffness_Nmm_per_rad:
        key["measured_reachable_stiffness_Nmm_per_rad"] = list(comparison.validation.reachable_stiffness_Nmm_per_rad)
    out.heading("Measured spring")
    out.block(measured_text(comparison))
    out.figure("measured.png", measured_plot_png(comparison, curve, f"{study.name}: measured against the model"),
               "measured spring and model")


def _default_hysteresis(study):
    from ..mechanics.cte_dynamics import HysteresisSettings

    return HysteresisSettings(elements=study.analysis.elements)


def _elbow_control(study, identified, quick: bool):
    from ..elbow.control import CASES, TabulatedCTE
    from ..elbow.experiments import (DEFAULT_UNCERTAINTIES, EXPERIMENTS, ElbowControlSettings,
                                            device_plant, nominal_model, run_elbow_experiments,
                                            stiffness_setpoints)
    from ..elbow.joint import AntagonisticJoint, CTECharacteristic

    fit, b1 = identified.fit, identified.damping.b1_Nmms_per_rad
    simulated = CTECharacteristic.from_curve(identified.curve, fit.direction)
    cte = TabulatedCTE.from_characteristic(simulated)
    settings = study.elbow_control or ElbowControlSettings()
    experiments, uncertainties = EXPERIMENTS, DEFAULT_UNCERTAINTIES
    if quick:
        settings = dataclasses.replace(settings, duration_s=min(settings.duration_s, QUICK_ELBOW_DURATION_S))
        experiments, uncertainties = ("sine",), DEFAULT_UNCERTAINTIES[:2]
    model = nominal_model(study.elbow, fit.a1_Nmm_per_rad, fit.a2_Nmm_per_rad2, b1)
    result = run_elbow_experiments(device_plant(study.elbow, cte, b1), model, settings, CASES, uncertainties,
                                   experiments)
    result.setpoints = stiffness_setpoints(AntagonisticJoint(simulated), model, settings, experiments, fit)
    return result


# ----------------------------------------------------------------------------------- wrist
def wrist_report(study, quick: bool = False, progress=None) -> ReportDocument:
    """Transmission curve, stiffness against preload and the Sect. 8.5 control experiment."""
    from ..wrist.experiments import WristControlSettings, run_wrist_experiment
    from .wrist_control import wrist_circles_plot_png, wrist_control_text, wrist_series_plot_png
    from ..wrist.analysis import stiffness_sweep, transmission_curve
    from .wrist import ellipse_plot_png, stiffness_table, transmission_plot_png, transmission_table
    from ..wrist.statics import saturation_preload

    out = _Sections(f"{study.name}: VS-Wrist report")
    out.text(study.description or "", "quick mode (coarse control runs)" if quick else "")
    key = {"study": study.name, "kind": "wrist", "quick": quick}

    _stage(progress, "transmission")
    curve = transmission_curve(study.transmission, study.max_deflection_rad, study.step_rad)
    key["saturation_preload_rad"] = curve["saturation_preload_rad"]
    key["packaging_width_mm"] = curve["packaging"]["width_mm"]
    out.heading("Elastic transmission of one leg")
    out.block(transmission_table(curve))
    out.figure("transmission.png", transmission_plot_png(curve, f"{study.name}: transmission"), "torque and stiffness")

    _stage(progress, "stiffness")
    highest = saturation_preload(study.transmission)
    preloads = [p for p in WRIST_REPORT_PRELOADS_RAD if p <= highest]
    reports = stiffness_sweep(study, (0.0, 0.0), preloads)
    key["neutral_stiffness_range_Nmm_per_rad"] = [reports[0]["stiffness_eigenvalues_Nmm_per_rad"][0],
                                                  reports[-1]["stiffness_eigenvalues_Nmm_per_rad"][1]]
    out.heading("Coupler stiffness against preload (neutral posture)")
    out.block(stiffness_table(reports))
    out.figure("compliance.png", ellipse_plot_png(reports, f"{study.name}: compliance"), "compliance ellipses")

    _stage(progress, "control experiment")
    settings = study.control or WristControlSettings()
    if quick:
        settings = settings.quick()
    result = run_wrist_experiment(study, settings)
    rows = result.table()
    key["largest_stiffness_error"] = max(r["relative_error"] for r in rows)
    key["rms_load_deflection_deg"] = [r["rms_load_deflection_deg"] for r in rows]
    out.heading("Control experiment (seed 001 Sect. 8.5, eq 28)")
    out.text("Circles of posture references at each preload, unloaded and with the [load] payload; "
             "the stiffness identified from the difference (eq 28) beside the model's K_u.")
    out.block(wrist_control_text(result))
    out.figure("wrist_circles.png", wrist_circles_plot_png(result, study.geometry, f"{study.name}: Sect. 8.5"),
               "circles and compliance ellipses")
    out.figure("wrist_series.png", wrist_series_plot_png(result, f"{study.name}: stiffest preload"),
               "motor tracking and torques")
    out.heading("Key numbers")
    out.key_table(key)
    return out.document(key)


def _format(value, factor: float | None = None) -> str:
    """A key number as shown: yes/no, numbers times ``factor`` to 6 significant digits, lists
    joined."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if value is None:
        return "-"
    if isinstance(value, (int, float)):
        return f"{value * (factor or 1.0):.6g}"
    if isinstance(value, list):
        return ", ".join(_format(v, factor) for v in value)
    return str(value)
