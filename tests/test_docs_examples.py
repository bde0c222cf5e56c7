"""Every command output the documentation shows is what the command prints today: each example of
tools/docs_examples.py is run again on the shipped studies and compared byte for byte with its file
in docs/examples/ (timings masked; no progress lines). The slow examples run in the slow suite."""

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("docs_examples", REPO / "tools" / "docs_examples.py")
docs_examples = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(docs_examples)


def _params():
    for example in docs_examples.EXAMPLES:
        marks = [pytest.mark.slow] if example.slow else []
        yield pytest.param(example, id=example.name, marks=marks)


@pytest.mark.parametrize("example", list(_params()))
def test_the_shown_output_is_what_the_command_prints(example):
    shown = (docs_examples.EXAMPLES_DIR / f"{example.name}.txt").read_text(encoding="utf-8")
    assert docs_examples.run(example) == shown, (
        f"docs/examples/{example.name}.txt differs from the command's output: "
        f"python tools/docs_examples.py --only {example.name}")


def test_every_example_file_is_an_example_and_included_by_a_page():
    names = {example.name for example in docs_examples.EXAMPLES}
    files = {path.stem for path in docs_examples.EXAMPLES_DIR.glob("*.txt")}
    assert files == names
    pages = "".join(path.read_text(encoding="utf-8") for path in (REPO / "docs").rglob("*.md"))
    for name in names:
        assert f"--8<-- \"{name}.txt" in pages, name


def test_masking_keeps_the_numbers_and_hides_the_machine(tmp_path):
    text = (f"results in {tmp_path}/sweep/sweep.sqlite at 0.03 points/s, 259.4 s of CPU\n"
            f"{docs_examples.REPO}/studies/x.toml: retardation time 0.04 s; 57.5 s\n")
    assert docs_examples.mask(text, tmp_path) == (
        "results in sweep/sweep.sqlite at <rate> points/s, <time> s of CPU\n"
        "<repo>/studies/x.toml: retardation time 0.04 s; <time> s\n")
