"""The documentation cannot drift from the code: the reference pages are what tools/docs_reference.py
generates from the click commands and the study loaders, every command has its page, and the README
stays a short guide."""

import importlib.util
import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"


def _tool(name: str):
    spec = importlib.util.spec_from_file_location(f"docs_tool_{name}", REPO / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_reference_pages_are_what_the_code_generates(capsys):
    assert _tool("docs_reference").main(["--check"]) == 0, capsys.readouterr().err


def test_every_command_and_subcommand_has_its_reference_page():
    reference = _tool("docs_reference")
    pages = reference.command_pages()
    for name, command in reference.COMMANDS.items():
        page = pages[reference.COMMAND_DIR / f"{name}.md"]
        assert f":command: {name.replace('-', '_')}" in page and ":list_subcommands: true" in page
        assert f"[`{name}`]({name}.md)" in pages[reference.COMMAND_DIR / "index.md"]


def test_the_study_reference_lists_every_key_of_every_table_with_its_unit():
    reference = _tool("docs_reference")
    page = reference.study_page()
    recorded = reference.recorded_keys()
    assert {table for kind, table in recorded if kind == "cte"} >= set(reference.cte_loader.KNOWN_TABLES)
    for (kind, table), keys in recorded.items():
        for key in keys if table else ():  # table "": the tables themselves
            assert f"`{key}`" in page, (kind, table, key)
    assert "| `thickness_mm` | mm | required | 0.1 .. 1000 mm |" in page
    assert "| `max_angle_deg` or `max_angle_rad` | deg (or rad) | `15` |" in page  # the default in deg
    assert "| `min_wall_mm` | mm | `0.8` | 0.01 .. 100 mm |" in page


def test_the_unit_of_a_key_is_read_from_its_name():
    unit_of = _tool("docs_reference").unit_of
    assert [unit_of(k) for k in ("stiffness_range_Nmm_per_rad", "target_a2_Nmm_per_rad2", "E_MPa",
                                 "motor_gain_per_s", "beams", "sine_frequency_Hz", "mass_kg")] == [
        "N*mm/rad", "N*mm/rad^2", "MPa", "1/s", "", "Hz", "kg"]


def test_the_readme_is_a_short_guide_with_links_into_the_site():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 300
    for page in re.findall(r"\]\((docs/[^)#]+)", text):
        assert (REPO / page).exists(), page


def test_the_readme_gives_install_main_job_and_tests_as_one_command_each():
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```sh\n(.*?)```", text, re.S)
    assert 'python3 -m venv .venv && .venv/bin/pip install -e ".[test,cad]"\n' in blocks
    assert ".venv/bin/ctedesign validate studies/elbow_tpu_printable.toml\n" in blocks
    assert '.venv/bin/python -m pytest -m "not slow"\n' in blocks
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8")
    assert 'pip install --quiet -e ".[test,cad]"' in ci and '.venv/bin/python -m pytest -m "not slow"' in ci
