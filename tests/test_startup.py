"""Start-up cost: what a command imports (the figures are in benches/bench_core.py, not here)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

STUDIES = Path(__file__).resolve().parent.parent / "studies"

PROBE = """
import contextlib, io, json, sys
sys.argv = ["ctedesign"] + json.loads(sys.argv[1])
from ctedesign.cli import main
try:
    with contextlib.redirect_stdout(io.StringIO()):
        main()
except SystemExit:
    pass
print(json.dumps(sorted({name.split(".")[0] for name in sys.modules})))
"""


def imported_packages(*arguments) -> set[str]:
    """Top-level packages imported by ``ctedesign ARGUMENTS`` in a fresh interpreter."""
    done = subprocess.run([sys.executable, "-c", PROBE, json.dumps(list(arguments))], capture_output=True,
                          text=True, check=True)
    return set(json.loads(done.stdout.splitlines()[-1]))


@pytest.mark.parametrize("arguments", [("--version",), ("--help",), ("curve", "--help")])
def test_version_and_help_import_neither_scipy_nor_exudyn(arguments):
    imported = imported_packages(*arguments)
    assert "click" in imported  # the probe did run the command line
    assert not imported & {"scipy", "exudyn", "numpy", "matplotlib"}


def test_a_curve_imports_exudyn_but_not_scipy():
    imported = imported_packages("curve", str(STUDIES / "elbow_abs.toml"), "--step", "5deg")
    assert "exudyn" in imported
    assert "scipy" not in imported


def test_validate_of_a_study_without_requirements_imports_no_scipy():
    """The wrist loaders' SciPy (interpolation, root finding) is imported where it is used: a CTE
    study's validate reaches its one-line error without it."""
    imported = imported_packages("validate", str(STUDIES / "elbow_abs.toml"))
    assert "click" in imported and "scipy" not in imported


def test_export_imports_no_mesh_library(tmp_path):
    """The solid's checks and the STL are numpy's: no trimesh, hence no networkx (scipy.spatial is
    printability's own neighbour search)."""
    imported = imported_packages("export", str(STUDIES / "elbow_tpu_printable.toml"), "--stl", str(tmp_path / "x.stl"))
    assert (tmp_path / "x.stl").stat().st_size > 84
    assert not imported & {"trimesh", "networkx"}
