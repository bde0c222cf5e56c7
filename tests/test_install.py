"""What a plain install meets: system libraries gmsh needs, and a README whose code renders.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import builtins
import ctypes
import re
from pathlib import Path

import pytest

from ctedesign.continuum import mesher
from ctedesign.errors import MissingDependencyError

from .test_cli import ABS, error_lines, run

README = Path(__file__).resolve().parent.parent / "README.md"


@pytest.fixture
def without_libglu(monkeypatch):
    """gmsh's import fails as on a system without libGLU (the loader's OSError), and ctypes cannot
    open libGLU.so.1 either; every other library loads."""
    real_import, real_cdll = builtins.__import__, ctypes.CDLL

    def fake_import(name, *args, **kwargs):
        if name == "gmsh":
            raise OSError("libGLU.so.1: cannot open shared object file: No such file or directory")
        return real_import(name, *args, **kwargs)

    def fake_cdll(name, *args, **kwargs):
        if name == "libGLU.so.1":
            raise OSError(f"{name}: cannot open shared object file")
        return real_cdll(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    monkeypatch.setattr(ctypes, "CDLL", fake_cdll)


def test_every_gmsh_system_library_loads_here():
    for library in mesher.GMSH_SYSTEM_LIBRARIES:
        ctypes.CDLL(library)


def test_missing_libglu_names_the_library_and_the_debian_package(without_libglu):
    with pytest.raises(MissingDependencyError) as raised:
        mesher._import_gmsh()
    message = str(raised.value)
    assert "libGLU.so.1" in message and "apt-get install libglu1-mesa" in message
    assert "libGL.so.1" not in message and "\n" not in message


def test_verify_without_libglu_is_one_line_and_exit_2(capsys, without_libglu):
    code, out, err = run(capsys, "verify", ABS, "--angles", "-15deg", "--no-refine", "--mesh-size", "2")
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith("error: gmsh (the continuum mesher) needs") and "libglu1-mesa" in lines[0]


def test_readme_code_fences_are_balanced_and_alone_on_their_line():
    """Every ``` opens or closes a block at the start of its own line, and they pair up."""
    text = README.read_text(encoding="utf-8")
    fences = [line for line in text.splitlines() if line.lstrip().startswith("```")]
    assert all(re.fullmatch(r"```[a-z]*", line.strip()) for line in fences), fences
    assert text.count("```") == len(fences)  # no fence inside a line of text
    assert len(fences) % 2 == 0
    closers = fences[1::2]
    assert all(line.strip() == "```" for line in closers)  # a closer carries no language


def test_readme_lists_gmsh_system_packages_next_to_the_install():
    text = README.read_text(encoding="utf-8")
    assert "## Install" in text and "## The main job" in text
    install = text.split("## Install")[1].split("## The main job")[0]
    for package in set(mesher.GMSH_SYSTEM_LIBRARIES.values()) - {"libgomp1"}:
        assert package in install
