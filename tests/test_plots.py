"""Plots a designer reads at a glance: every run drawn, limits labelled on the plot, a closed
hysteresis loop, the sign convention on every rotation axis. The figure of each plot is caught
before it becomes PNG bytes."""

import dataclasses
import re

import numpy as np
import pytest

from ctedesign.report import cte as report, elbow_control
from ctedesign.elbow.experiments import DEFAULT_UNCERTAINTIES, ElbowControlSettings, run_elbow_experiments
from ctedesign.mechanics import torque_curve

from .test_elbow_control import tpu_elbow  # noqa: F401 (fixture)


@pytest.fixture
def figures(monkeypatch):
    """The matplotlib figures the report functions render, in order."""
    caught = []
    real = report._png

    def catch(figure, dpi=110):
        caught.append(figure)
        return real(figure, dpi)

    for module in (report, elbow_control):
        monkeypatch.setattr(module, "_png", catch)
    return caught


def texts(figure) -> list[str]:
    """Every text on the figure: labels, titles, annotations, legend entries."""
    found = [t.get_text() for t in figure.findobj(match=lambda a: hasattr(a, "get_text"))]
    return [t for t in found if t]


UNIT = re.compile(r"\[[^\]]+\]")


def check_axis_labels(figure):
    """Every labelled axis names its quantity and its unit in [ ]; no unit in ( )."""
    for ax in figure.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label and ax.get_label() != "<colorbar>":
                assert UNIT.search(label), label
                assert not re.search(r"\((?:N\*mm(?:/rad)?|deg|rad|MPa|s|mm|N/mm|mrad/\(N\*mm\))\)", label), label


def test_control_plot_draws_every_run_of_the_table_with_b_visible_under_c(tpu_elbow, figures):  # noqa: F811
    plant, model = tpu_elbow
    settings = dataclasses.replace(ElbowControlSettings(), duration_s=0.3)
    result = run_elbow_experiments(plant, model, settings, uncertainties=DEFAULT_UNCERTAINTIES, experiments=("sine",))
    elbow_control.elbow_control_plot_png(result, "sine")
    figure = figures[-1]
    legend = [t.get_text() for t in figure.legends[0].get_texts()]
    table = {f"case {row['case']}, {row['model']}" for row in result.table()}
    assert len(table) == 9 and set(legend) == table  # the -20 % runs too
    error_axes = figure.axes[3]
    widths = {line.get_label()[:6]: line.get_linewidth() for line in error_axes.get_lines()}
    assert widths["case b"] > 2 * widths["case c"]  # b drawn wide beneath c
    assert figure.legends[0].get_bbox_to_anchor() is not None and not any(ax.get_legend() for ax in figure.axes)
    check_axis_labels(figure)


def test_curve_and_verify_style_plots_label_the_stress_limit_and_the_sign(abs_study, figures):
    curve = torque_curve(abs_study.cte, abs_study.material, abs_study.analysis)
    report.curve_plot_png(curve)
    words = texts(figures[-1])
    assert "stress limit 42.5 MPa" in words
    assert report.HUB_ROTATION_LABEL in words and "counter-clockwise" in report.HUB_ROTATION_LABEL
    for ax in figures[-1].axes:
        legend = ax.get_legend()
        if legend is not None:  # outside the data: anchored right of the axes
            assert legend.get_bbox_to_anchor().x0 >= ax.get_window_extent().x1 - 1
    check_axis_labels(figures[-1])


def test_hysteresis_loop_is_closed_and_its_axis_states_the_sign(tpu_study, figures):
    from ctedesign.spring.pipeline import identify_cte

    identified = identify_cte(tpu_study)
    report.hysteresis_plot_png(identified)
    figure = figures[-1]
    loop = figure.axes[0].get_lines()[0]
    x, y = loop.get_xdata(), loop.get_ydata()
    span = np.ptp(y)
    assert abs(x[-1] - x[0]) < 1e-6 and abs(y[-1] - y[0]) < 0.01 * span  # no gap at e = 0
    assert "clockwise, the stiffening direction" in figure.axes[0].get_xlabel()
    assert "= -hub rotation" in figure.axes[0].get_xlabel()  # Table 2 TPU stiffens clockwise
    check_axis_labels(figure)


def test_wrist_plots_label_motor_limits_and_use_brackets_for_units(monkeypatch):
    """The transmission's motor-limit lines carry their value on the plot; axis units in [ ]."""
    from ctedesign.report import wrist as wrist_report
    from ctedesign.wrist.analysis import transmission_curve
    from ctedesign.study.wrist import load_wrist_study

    from .conftest import STUDIES

    study = load_wrist_study(STUDIES / "wrist.toml")
    curve = transmission_curve(study.transmission, 0.6, 0.05, False)
    captured = []
    real = wrist_report._png
    monkeypatch.setattr(wrist_report, "_png", lambda fig: (captured.append(fig), real(fig))[1])
    wrist_report.transmission_plot_png(curve, "t")
    limit = curve["motor_torque_limit_Nmm"]
    words = texts(captured[0])
    assert f"motor limit +{limit:g} N*mm" in words and f"motor limit -{limit:g} N*mm" in words
    check_axis_labels(captured[0])


def test_curve_plot_shows_a_stress_above_the_limit(abs_study, figures):
    """The ABS study at +-15 deg peaks at 42.64 MPa against 42.5 MPa: the plot says so in words, circles
    the points above the limit and shades the band above it; within the limit (+-10 deg) none of it."""
    curve = abs_study.torque_curve()
    report.curve_plot_png(curve, "abs")
    found = texts(figures[-1])
    assert "ABOVE LIMIT: 42.64 MPa at -15.0 deg" in found and "above the limit" in found
    check_axis_labels(figures[-1])
    inside = abs_study.replace_analysis(max_angle_rad=np.radians(10), min_angle_rad=np.radians(-10)).torque_curve()
    report.curve_plot_png(inside, "abs")
    assert not any("ABOVE LIMIT" in t or t == "above the limit" for t in texts(figures[-1]))


@pytest.fixture
def wrist_figures(monkeypatch):
    from ctedesign.report import wrist

    caught = []
    real = wrist._png
    monkeypatch.setattr(wrist, "_png", lambda figure: (caught.append(figure), real(figure))[1])
    return caught


def boxes_overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_workspace_plot_titles_and_colour_bars_clear_their_neighbours(wrist_study, wrist_figures):
    """The wrist workspace maps: every axis label in [ ] units, every colour bar labelled with its
    unit; no panel's title or colour bar overlaps another panel; a map that is one value everywhere
    (the motor torque margin and the tendon tension at zero preload) says its value instead of a
    colour scale over round-off."""
    from ctedesign.report.wrist import workspace_plot_png
    from ctedesign.wrist.workspace import workspace_map

    result = workspace_map(wrist_study, (0.0, 0.5), np.radians(30.0), with_payload=True)
    workspace_plot_png(result, "wrist")
    figure = wrist_figures[-1]
    check_axis_labels(figure)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    panels = [ax for ax in figure.axes if ax.get_label() != "<colorbar>" and ax.axison]
    bars = [ax for ax in figure.axes if ax.get_label() == "<colorbar>"]
    assert bars and all(UNIT.fullmatch(bar.get_ylabel()) for bar in bars)
    for ax in panels:
        title = ax.title.get_window_extent(renderer)
        for other in panels + bars:
            if other is not ax:
                assert not boxes_overlap(title, other.get_tightbbox(renderer)), ax.get_title()
    for bar in bars:
        ticks = bar.get_tightbbox(renderer)
        assert not any(boxes_overlap(ticks, ax.get_window_extent(renderer)) for ax in panels), bar.get_ylabel()
    from matplotlib.text import Text

    words = [t.get_text() for t in figure.findobj(Text) if t.get_text()]  # (contour sets have no text)
    flat = [t for t in words if t.endswith("at every posture")]
    assert "1351 [N*mm]\nat every posture" in flat and len(flat) == 2
    assert not any("(deg)" in t or "(N*mm" in t for t in words)
