"""`ctedesign export` end to end: files, summary, refusals with one-line errors and no files.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import io
import math

import pytest
import trimesh

from ctedesign.study.cte import load_study

from .conftest import STUDIES
from .test_cli import run

ABS = str(STUDIES / "elbow_abs.toml")
TPU = str(STUDIES / "elbow_tpu.toml")


def test_export_writes_stl_3mf_and_outline_and_prints_the_summary(capsys, tmp_path):
    stl, threemf, svg = tmp_path / "cte.stl", tmp_path / "cte.3mf", tmp_path / "cte.svg"
    code, out, err = run(capsys, "export", ABS, "--stl", str(stl), "--3mf", str(threemf), "--outline", str(svg))
    assert code == 0, err
    for label in ("volume", "mass", "bounding box", "min wall", "min gap", "printable: yes"):
        assert label in out
    mesh = trimesh.load(io.BytesIO(stl.read_bytes()), file_type="stl")
    assert mesh.is_watertight and mesh.body_count == 1
    assert f"{mesh.volume:.1f} mm^3" in out
    assert threemf.read_bytes()[:2] == b"PK" and svg.read_text().startswith("<?xml")
    assert not list(tmp_path.glob(".*part"))


def test_tolerance_and_fillet_options_change_the_mesh(capsys, tmp_path):
    coarse, fine = tmp_path / "coarse.stl", tmp_path / "fine.stl"
    assert run(capsys, "export", ABS, "--stl", str(coarse), "--root-fillet", "0")[0] == 0
    code, out, _ = run(capsys, "export", ABS, "--stl", str(fine), "--tolerance", "0.01", "--root-fillet", "0.5",
                       "--outline", str(tmp_path / "cte.dxf"))
    assert code == 0 and "root fillets" in out and "tolerance 0.01 mm" in out
    assert fine.stat().st_size > 2 * coarse.stat().st_size


def test_unprintable_design_is_refused_without_force_and_written_with_it(capsys, tmp_path):
    stl = tmp_path / "tpu.stl"
    code, out, err = run(capsys, "export", TPU, "--stl", str(stl))
    assert code == 2
    error = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(error) == 1 and err.count("\n") == 2  # the beam-model warning, then the one error line
    assert "print.min_gap_mm = 0.5 mm" in error[0] and "notch of beam" in error[0] and "--force" in error[0]
    assert "printable: NO" in out
    assert not stl.exists() and not list(tmp_path.iterdir())
    code, out, err = run(capsys, "export", TPU, "--stl", str(stl), "--force")
    assert code == 0 and stl.exists()


def _study(tmp_path, extra: str) -> str:
    path = tmp_path / "study.toml"
    path.write_text(open(ABS).read() + "\n" + extra)
    return str(path)


@pytest.mark.parametrize("extra, message", [
    ("[export]\ntolerence_mm = 0.05", "unknown key export.tolerence_mm"),
    ("[export]\nkeyway_width_mm = 2.0\nkeyway_depth_mm = 4.0", "keyway_depth_mm = 4.0 mm cuts through the hub"),
    ("[export]\nouter_bolts = 4", "outer_bolts = 4 needs a positive export.outer_bolt_diameter_mm"),
    ("[export]\nprotrusions = 2.5", "export.protrusions must be a whole number"),
    ("[export]\nkeyway_angle_deg = 1\nkeyway_angle_rad = 1", "give keyway_angle_deg or keyway_angle_rad"),
])
def test_bad_export_tables_give_one_line_errors_and_no_file(capsys, tmp_path, extra, message):
    stl = tmp_path / "out.stl"
    code, _, err = run(capsys, "export", _study(tmp_path, extra), "--stl", str(stl))
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not stl.exists()


def test_bad_options_give_one_line_errors_and_no_file(capsys, tmp_path):
    stl = tmp_path / "out.stl"
    for args, message in ((["--tolerance", "0"], "export.tolerance_mm must lie in"),
                          (["--outline", str(tmp_path / "x.png")], "must end in .dxf or .svg"),
                          (["--3mf", str(tmp_path / "missing" / "x.3mf")], "no such folder"),
                          (["--thickness", "0.5"], "below the printable minimum wall")):
        code, _, err = run(capsys, "export", ABS, "--stl", str(stl), *args)
        assert code == 2 and err.count("\n") == 1 and message in err, (args, err)
        assert not stl.exists()


def test_export_table_is_read_with_units(tmp_path):
    study = load_study(_study(tmp_path, "[export]\ntolerance_mm = 0.02\nroot_fillet_mm = 0.5\n"
                                         "outer_bolts = 6\nouter_bolt_diameter_mm = 3.2\n"
                                         "outer_bolt_angle_deg = 15\n"
                                         "protrusions = 3\nprotrusion_width_mm = 8\nprotrusion_height_mm = 2\n"
                                         "protrusion_angle_rad = 0.5\n"))
    options = study.export
    assert options.tolerance_mm == 0.02 and options.root_fillet_mm == 0.5
    assert options.outer_bolts.count == 6 and options.outer_bolts.diameter_mm == 3.2
    assert options.outer_bolts.angle_rad == pytest.approx(math.radians(15))
    assert options.outer_bolts.radius_mm is None and options.inner_bolts.count == 0
    assert options.protrusions == 3 and options.protrusion_angle_rad == 0.5


def test_export_of_a_design_outside_the_validity_domain_says_so_beside_printable(capsys, tmp_path):
    """The ABS study prints (exit 0, files written) but its bend is outside the beam model's domain:
    the summary says both, and the JSON-like summary carries the verdict."""
    stl = tmp_path / "a.stl"
    code, out, err = run(capsys, "export", ABS, "--stl", str(stl))
    assert code == 0 and stl.exists()
    lines = out.splitlines()
    assert any(line.strip() == "printable: yes for a 0.4 mm nozzle" for line in lines)
    model = [line.strip() for line in lines if line.strip().startswith("beam model:")]
    assert model == [next(line.strip() for line in lines if "OUTSIDE the beam model's validity domain" in line)]
    assert any("note: printable, but the simulated torque and stress of this part are unconfirmed" in line
               for line in lines)
