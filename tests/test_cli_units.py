"""Units on the command line: every length, angle, stiffness and torque option takes a unit suffix
as a study's text does, a bare number's unit is in its help, a bare angle that reads like radians
is warned about; the curve says where the deformed beams touch their neighbours.

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import math

import numpy as np
import pytest

from ctedesign.cli import cli
from ctedesign.cli.types import ANGLE_UNIT_HELP, AngleType, QuantityType
from ctedesign.errors import StudyError
from ctedesign.mechanics.curve import neighbour_gap_mm
from ctedesign.units import parse_quantity

from .conftest import STUDIES
from .test_cli import ABS, error_lines, run


def all_options():
    """(command path, option) of every option of every command."""
    def walk(command, path):
        for param in command.params:
            yield path, param
        for name, sub in getattr(command, "commands", {}).items():
            yield from walk(sub, path + (name,))
    return list(walk(cli, ()))


@pytest.mark.parametrize("text, kind, expected", [
    ("3.5", "length", 3.5), ("3.5mm", "length", 3.5), ("0.35 cm", "length", 3.5), ("3500um", "length", 3.5),
    ("2N*m", "torque", 2000.0), ("2000Nmm", "torque", 2000.0),
    ("1.2N*m/rad", "stiffness", 1200.0), ("1200", "stiffness", 1200.0),
    ("1N*mm/deg", "stiffness", 180.0 / math.pi),
])
def test_quantities_read_with_or_without_a_unit(text, kind, expected):
    assert parse_quantity(text, kind, field="--x") == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("text, message", [
    ("3.5in", "--thickness: unknown length unit 'in' in '3.5in' (use mm, um, cm, m)"),
    ("mm", "--thickness: cannot read 'mm' as a length"),
    ("3.5mmm", "unknown length unit 'mmm'"),
])
def test_a_wrong_unit_is_refused_naming_the_option_and_the_units(text, message):
    with pytest.raises(StudyError, match=message.replace("(", r"\(").replace(")", r"\)").replace("*", r"\*")):
        parse_quantity(text, "length", field="--thickness")


def test_every_angle_and_quantity_option_says_what_a_bare_number_is():
    """Each angle option's help says deg, each length/torque/stiffness option's help its unit; no
    option has a number type without its range or shows click's '[x<=None]'."""
    checked = 0
    for path, option in all_options():
        if isinstance(option.type, AngleType):
            assert ANGLE_UNIT_HELP in option.help, (path, option.name)
            checked += 1
        elif isinstance(option.type, QuantityType):
            assert option.type.unit_help() in option.help, (path, option.name)
            checked += 1
        elif option.metavar in ("MM", "N*mm", "N*mm/rad"):
            pytest.fail(f"{path} --{option.name}: a {option.metavar} option without a unit type")
    assert checked >= 30
    for command in (("optimize",), ("control", "elbow"), ("curve",)):
        code, out, _ = run_help(command)
        assert code == 0 and "None]" not in out


def run_help(command):
    from click.testing import CliRunner

    result = CliRunner().invoke(cli, [*command, "--help"])
    return result.exit_code, result.output, None


def test_thickness_with_a_unit_is_the_bare_number(capsys, tmp_path):
    code, with_unit, _ = run(capsys, "curve", ABS, "--thickness", "1.1mm", "--step", "5deg", "--elements", "8")
    code_bare, bare, _ = run(capsys, "curve", ABS, "--thickness", "1.1", "--step", "5deg", "--elements", "8")
    code_cm, in_cm, _ = run(capsys, "curve", ABS, "--thickness", "0.11cm", "--step", "5deg", "--elements", "8")
    assert code == code_bare == code_cm == 0 and with_unit == bare == in_cm and "H = 1.1 mm" in bare


def test_a_bare_max_angle_that_reads_like_radians_is_warned_about(capsys):
    code, out, err = run(capsys, "curve", ABS, "--max-angle", "0.26", "--step", "0.13deg", "--elements", "8")
    assert code == 0 and "+0.26 deg" in out
    assert ("warning: --max-angle 0.26 is read as 0.26 deg (a bare number is deg); write 0.26rad for radians"
            in err.splitlines())
    code, out, err = run(capsys, "curve", ABS, "--max-angle", "15", "--step", "5deg", "--elements", "8")
    assert code == 0 and "--max-angle" not in err


def test_neighbour_gap_of_straight_radial_beams_is_the_chord_between_their_roots():
    """Oracle: beam 0 a straight radial line from r1 to r2, N beams: the nearest points are the
    inner ends, 2 r1 sin(pi / N) apart; less H. Turned rigidly, the figure does not change."""
    r1, r2, thickness = 10.0, 40.0, 1.5
    line = np.column_stack((np.linspace(r1, r2, 31), np.zeros(31)))
    for beams in (2, 3, 4, 6):
        expected = 2 * r1 * math.sin(math.pi / beams) - thickness
        turned = line @ np.array([[math.cos(0.3), -math.sin(0.3)], [math.sin(0.3), math.cos(0.3)]]).T
        gaps = neighbour_gap_mm(np.stack((line, turned)), beams, thickness)
        assert gaps == pytest.approx([expected, expected], abs=1e-12)
    assert neighbour_gap_mm(line[None], 1, thickness)[0] == math.inf


def test_the_curve_at_rest_has_the_designs_neighbour_gap(abs_study):
    """At 0 deg the deformed beams are the design's: the gap is the one the design reports at rest
    (there over the dense centre line, here over the 40 beam nodes: within their chords' sag)."""
    from ctedesign.geometry.centerline import rotation_matrix
    from ctedesign.geometry.cte import _nearest_pair

    design = abs_study.cte
    curve = abs_study.replace_analysis(max_angle_rad=math.radians(5), min_angle_rad=math.radians(-5),
                                       step_rad=math.radians(5)).torque_curve()
    points = design.centerline.point(np.linspace(0, design.centerline.parameter_length, 4001))
    _, _, closest = _nearest_pair(points, points @ rotation_matrix(design.beam_angle(1)).T)
    assert curve.neighbour_gap_mm[curve.at(0.0)] == pytest.approx(closest - design.thickness_mm, abs=0.05)
    assert curve.touching_angles_rad() == (None, None)


def test_a_range_past_where_the_beams_touch_says_where(capsys):
    """--max-angle 15rad: the curve says at which angles the beams touch their neighbours (the model
    has no contact); exit 0 for the computed curve, exit 1 with --check."""
    args = ("curve", ABS, "--max-angle", "3rad", "--step", "4deg", "--elements", "12")
    code, out, err = run(capsys, *args)
    touch = [line for line in out.splitlines() if line.strip().startswith("beams touch:")]
    assert len(touch) == 1 and "BEAMS TOUCH their neighbours at -" in touch[0] and "deg and +" in touch[0]
    angles = [float(word) for word in touch[0].replace("+", " ").split() if word.lstrip("-").replace(".", "").isdigit()]
    assert all(30 < abs(angle) < 172 for angle in angles)
    code, out, err = run(capsys, *args, "--check")
    assert code == 1 and error_lines(err)[-1].startswith("error: curve check: FAIL (") and "beams touch at" in err


def test_curve_check_exits_1_on_the_stress_limit_and_0_on_a_passing_curve(capsys):
    """The ABS study at +-15 deg is above its stress limit (42.6 against 42.5 MPa): without --check
    exit 0 and the summary says FAIL; with --check exit 1; the printable TPU spring over +-10 deg
    passes."""
    code, out, err = run(capsys, "curve", ABS)
    assert code == 0 and "check: FAIL (peak stress 42.636 MPa above the 42.5 MPa limit" in out
    code, out, err = run(capsys, "curve", ABS, "--check")
    assert code == 1 and error_lines(err) == [
        "error: curve check: FAIL (peak stress 42.636 MPa above the 42.5 MPa limit; beam model outside its "
        "validity domain)"]
    code, out, err = run(capsys, "curve", str(STUDIES / "elbow_tpu_printable.toml"), "--step", "5deg",
                         "--max-angle", "10deg", "--check")
    assert code == 0 and "check: PASS (stress within limit, inside the validity domain, beams clear)" in out
