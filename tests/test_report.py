"""`ctedesign report`: the whole chain of a study as one Markdown report with its figures.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import re

import pytest

from .conftest import STUDIES
from .test_cli import error_lines, run

TPU = str(STUDIES / "elbow_tpu.toml")
WRIST = str(STUDIES / "wrist.toml")
PNG = b"\x89PNG\r\n\x1a\n"


def _figures_linked(markdown: str) -> list[str]:
    return re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown)


@pytest.mark.slow
def test_cte_report_quick(capsys, tmp_path):
    out = tmp_path / "tpu"
    code, text, err = run(capsys, "report", TPU, "--out", str(out), "--quick")
    assert code == 1, err  # the verdict, as validate's: Table 2's spring is outside the domain, not printable
    assert "wrote" in text and "report.md" in text
    assert "VERDICT: FAIL (validation: beam model validity: tightest bend R/(H/2); printable:" in text
    markdown = (out / "report.md").read_text()
    linked = _figures_linked(markdown)
    assert linked == ["curve.png", "hysteresis.png", "control_sine.png"]
    assert sorted(p.name for p in out.iterdir()) == sorted(linked + ["report.md"])
    for name in linked:
        assert (out / name).read_bytes()[:8] == PNG
    for section in ("## Torque curve", "## Quadratic fit", "## Validation against [requirements]",
                    "## Hysteresis and damping", "## Elbow control", "## Key numbers"):
        assert section in markdown
    assert "Joint of two CTEs, with the caveats above as rows: **FAIL**" in markdown
    # key numbers: the TPU spring's torque at -15 deg (DESIGN.md: about 2000 N*mm), b1 and a1
    torque = float(re.search(r"\| spring torque at the clockwise end of the range \| (-?[\d.]+) \| N\*mm \|",
                             markdown).group(1))
    assert -2100 < torque < -1850
    b1 = float(re.search(r"\| b1, viscous coefficient \(eq 10\) \| ([\d.]+) \| N\*mm\*s/rad \|", markdown).group(1))
    assert 100 < b1 < 1000
    assert re.search(r"sine +b +exact +0\.00", markdown)  # case b tracks at integration level


@pytest.mark.slow
def test_wrist_report_quick(capsys, tmp_path):
    out = tmp_path / "wrist"
    code, text, err = run(capsys, "report", WRIST, "--out", str(out), "--quick")
    assert code == 0, err
    markdown = (out / "report.md").read_text()
    linked = _figures_linked(markdown)
    assert linked == ["transmission.png", "compliance.png", "wrist_circles.png", "wrist_series.png"]
    assert sorted(p.name for p in out.iterdir()) == sorted(linked + ["report.md"])
    assert all((out / name).read_bytes()[:8] == PNG for name in linked)
    assert "## Control experiment (seed 001 Sect. 8.5, eq 28)" in markdown
    assert "| saturation preload (motor limit, neutral posture) | 0.6" in markdown
    error = float(re.search(r"\| largest error of the eq 28 stiffness against the model \(Frobenius\) \| ([\d.e-]+) \| % \|",
                            markdown).group(1))
    assert error < 10.0


@pytest.mark.parametrize("args, message", [
    ((str(STUDIES / "missing.toml"),), "cannot read study file"),
    ((WRIST, "--verify"), "a wrist study has no CTE"),
    ((TPU, "--material", "PLA"), "No such option"),
])
def test_bad_input_is_one_line_exit_2_and_leaves_no_folder(capsys, tmp_path, args, message):
    out = tmp_path / "report"
    code, _, err = run(capsys, "report", *args, "--out", str(out))
    assert code == 2 and message in err and len(error_lines(err)) == 1
    assert not out.exists()


def test_bad_study_content_leaves_an_existing_folder_untouched(capsys, tmp_path):
    study = tmp_path / "bad.toml"
    study.write_text((STUDIES / "elbow_tpu.toml").read_text().replace("thickness_mm = 4.35", "thickness_mm = -1"))
    out = tmp_path / "existing"
    out.mkdir()
    code, _, err = run(capsys, "report", str(study), "--out", str(out), "--quick")
    assert code == 2 and len(error_lines(err)) == 1 and "thickness" in err
    assert list(out.iterdir()) == []


def test_out_must_be_a_folder(capsys, tmp_path):
    target = tmp_path / "file.md"
    target.write_text("x")
    code, _, err = run(capsys, "report", TPU, "--out", str(target))
    assert code == 2 and "is not a folder" in err and target.read_text() == "x"


@pytest.mark.slow
def test_cte_report_with_the_continuum_check(capsys, tmp_path):
    out = tmp_path / "abs"
    code, text, err = run(capsys, "report", str(STUDIES / "elbow_abs.toml"), "--out", str(out), "--quick", "--verify")
    assert code == 0, err
    markdown = (out / "report.md").read_text()
    assert "## Continuum check" in markdown and "**agrees**" in markdown
    assert "VERDICT: AGREE" in markdown
    assert "| beam model agrees with the plane-stress continuum | yes |  |" in markdown


def test_report_of_the_table2_tpu_spring_shows_every_caveat_before_its_verdict(tpu_study):
    import dataclasses

    from ctedesign.report.document import cte_report

    # no damping and no elbow: the report stops after curve, caveats, fit and validation
    elastic = dataclasses.replace(tpu_study, material=dataclasses.replace(tpu_study.material, retardation_time_s=None),
                                  elbow=None)
    markdown = cte_report(elastic).markdown
    caveats = markdown.index("## Caveats")
    bend = markdown.index("warning: cte.control_points: the centre line bends with radius 0.53 mm", caveats)
    validity = markdown.index("beam model: OUTSIDE the beam model's validity domain: tightest bend R/(H/2) 0.242",
                              caveats)
    refusal = markdown.index("printable as exported: NO, export refuses it: gap of 0.08 mm", caveats)
    roots = markdown.index("- roots: rigid clamps\n", caveats)
    verdict = markdown.index("Joint of two CTEs, with the caveats above as rows: **FAIL**")
    row = markdown.index("beam model validity: tightest bend R/(H/2)", verdict)
    assert caveats < bend < verdict and caveats < validity < verdict and caveats < refusal < verdict < row
    assert caveats < roots < verdict
    assert "PASS**" not in markdown


def _html_report(capsys, tmp_path):
    out = tmp_path / "tpu"
    code, text, err = run(capsys, "report", TPU, "--out", str(out), "--quick", "--html")
    assert code == 1, err  # a FAIL verdict; the report is written all the same
    assert f"wrote {out / 'report.html'}" in text.splitlines()
    return out / "report.html"


def test_html_report_is_self_contained_with_the_figures_inline(capsys, tmp_path):
    import base64

    page = _html_report(capsys, tmp_path).read_text(encoding="utf-8")
    sources = re.findall(r'<img src="([^"]+)"', page)
    assert len(sources) == 3 and all(s.startswith("data:image/png;base64,") for s in sources)
    assert all(base64.b64decode(s.split(",", 1)[1])[:8] == PNG for s in sources)
    assert not re.search(r'(href|src)="(?!data:)', page) and "<link" not in page  # nothing fetched
    assert "<h2>Key numbers</h2>" in page and "<td>b1, viscous coefficient (eq 10)</td>" in page
    assert "<strong>FAIL</strong>" in page and page.count("<pre>") >= 4  # Table 2: outside the domain


def test_key_numbers_have_human_labels_and_units():
    from ctedesign.report.document import KEY_LABELS, key_label

    for key, (label, unit, factor) in KEY_LABELS.items():
        assert "_" not in label and (unit == "") == (factor is None), key
    assert key_label("tip_deflection_deg") == ("tip deflection", "deg", 1.0)  # a new key still reads


@pytest.mark.slow
def test_html_report_renders_in_headless_chromium(capsys, tmp_path):
    """Chromium from Debian renders the page: a screenshot that is not blank and shows the plots'
    colours (the inline PNGs decoded)."""
    import shutil
    import subprocess

    import numpy as np
    from matplotlib.image import imread

    browser = shutil.which("chromium")
    assert browser, "chromium (Debian package) is installed by .ci/run"
    page = _html_report(capsys, tmp_path)
    shot = tmp_path / "shot.png"
    command = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run",
               f"--user-data-dir={tmp_path / 'profile'}", "--hide-scrollbars", "--window-size=1100,2600",
               f"--screenshot={shot}", page.as_uri()]
    subprocess.run(command, check=True, timeout=120, capture_output=True)
    image = imread(shot)[:, :, :3]
    assert image.shape[:2] == (2600, 1100)
    assert image.std() > 0.1  # not a blank page
    red, green, blue = image[..., 0], image[..., 1], image[..., 2]
    coloured = (np.abs(red - blue) > 0.3) | (np.abs(green - blue) > 0.3)
    assert coloured.mean() > 1e-3  # plot lines: the figures were decoded and drawn
