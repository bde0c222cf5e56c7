"""Property-based fuzz of the cheap commands (issue 12): mutated bundled studies and hostile option
values. Whatever the input, a command ends with exit 0, 1 or 2, never a traceback; a failure is one
`error:` line; an exit-0 output holds no NaN or inf and every direction it was asked for.

Seeded (FUZZ_SEED, or the environment's CTEDESIGN_FUZZ_SEED to explore further): the same examples
every run. The default run is bounded to DEFAULT_EXAMPLES examples (about 30 s); ``-m fuzz`` runs
FUZZ_EXAMPLES (pytest -m fuzz -s prints the count and the exit codes seen).

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import contextlib
import io
import os
import json
import math
import re
import tomllib
import warnings
from collections import Counter

import pytest
import tomlkit
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from ctedesign.cli import main

from .conftest import STUDIES

FUZZ_SEED = int(os.environ.get("CTEDESIGN_FUZZ_SEED", "20261215"))
DEFAULT_EXAMPLES = 300
FUZZ_EXAMPLES = 1000
#: the fuzz lowers the curve work bound (elements x angles) so that every example stays cheap (the
#: bound, not a wall-clock limit that a loaded machine would break, keeps a command short); the
#: bound itself is tested in test_hostile.py
FUZZ_CURVE_WORK = 4000

#: the CTE studies on a coarse mesh (10 elements, 5 deg steps)
CTE_TEXTS = {name: (STUDIES / f"{name}.toml").read_text().replace("step_deg = 1.0", "step_deg = 5.0")
             .replace("elements = 40", "elements = 10") for name in ("elbow_abs", "elbow_tpu")}
WRIST_TEXT = (STUDIES / "wrist.toml").read_text()

HOSTILE_NUMBERS = [0, -1, 1, 0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e-12, 1e-9, 1e-6, 0.1, 1e6, 1e12, 1e13, 1e300,
                   1e308, -1e308, math.inf, -math.inf, math.nan, 2**63 - 1, 2**63, -2**64, 10**400]
HOSTILE_VALUES = HOSTILE_NUMBERS + ["", "ten", "1e3", True, False, [], [1.0], [[1.0, 2.0]], {}, {"a": 1.0},
                                    [[[[[[[[[1.0]]]]]]]]]]
SCALES = [-1.0, 1e-12, 1e-9, 1e-3, 0.5, 0.9, 0.99, 1.01, 1.1, 2.0, 1e3, 1e9, 1e15]

RUNS = Counter()


def _leaves(data, path=()):
    """(path, value) of every number, string and list of numbers in parsed TOML tables."""
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _leaves(value, path + (key,))
        else:
            yield path + (key,), value


def _set(data, path, value):
    for key in path[:-1]:
        data = data[key]
    if value is _DELETE:
        data.pop(path[-1], None)
    else:
        data[path[-1]] = value


_DELETE = object()


def _scaled(value, factor):
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        return type(value)(value * factor) if isinstance(value, float) or abs(value * factor) < 2**62 else value
    if isinstance(value, list):
        return [_scaled(v, factor) for v in value]
    return value


@st.composite
def mutated_study(draw, text):
    """A study text with up to three keys replaced, scaled, deleted, or an unknown key added."""
    data = tomllib.loads(text)
    leaves = list(_leaves(data))
    for _ in range(draw(st.sampled_from([0, 1, 1, 1, 2, 3]))):
        path, value = draw(st.sampled_from(leaves))
        kind = draw(st.sampled_from(["hostile", "scale", "float", "delete", "unknown"]))
        if kind == "hostile":
            new = draw(st.sampled_from(HOSTILE_VALUES))
        elif kind == "scale":
            new = _scaled(value, draw(st.sampled_from(SCALES)))
        elif kind == "float":
            new = draw(st.floats(allow_nan=True, allow_infinity=True))
        elif kind == "delete":
            new = _DELETE
        else:
            path, new = path[:-1] + ("no_such_key",), 1.0
        _set(data, path, new)
    return tomlkit.dumps(data)


def angle():
    """Angle option text: a plain, hostile or random number, in deg, rad or no unit."""
    plausible = st.floats(-30.0, 30.0, allow_subnormal=False)
    number = st.one_of(plausible, plausible, plausible, st.sampled_from(HOSTILE_NUMBERS[:-1]),
                       st.floats(allow_nan=True, allow_infinity=True))
    return st.builds(lambda value, unit: f"{value!r}{unit}", number, st.sampled_from(["", "deg", "rad"]))


def number():
    return st.one_of(st.sampled_from(HOSTILE_NUMBERS), st.floats(-1e3, 1e3),
                     st.floats(allow_nan=True, allow_infinity=True)).map(repr)


@st.composite
def cte_command(draw, out_folder):
    """(argv without the study path, requested directions) of curve, fit or export."""
    command = draw(st.sampled_from(["curve", "curve", "fit", "export", "validate"]))
    args = [command]
    if command in ("curve", "fit", "validate"):
        args += ["--json", "-"]
        for option, values in (("--step", angle()), ("--max-angle", angle()), ("--thickness", number()),
                               ("--elements", st.one_of(st.integers(2, 30), st.integers(-3, 10**22)).map(str))):
            if draw(st.booleans()):
                args += [option, draw(values)]
        if command == "fit":
            if draw(st.booleans()):
                args += ["--floor", draw(number())]
            if draw(st.booleans()):
                args += [f"--range={draw(angle())},{draw(angle())}"]
            args += ["--degree", str(draw(st.integers(1, 4)))]
    else:
        args += ["--outline", str(out_folder / draw(st.sampled_from(["o.svg", "o.dxf"]))), "--tolerance", "0.5"]
        for option in ("--root-fillet", "--thickness"):
            if draw(st.booleans()):
                args += [option, draw(number())]
    return args


@st.composite
def wrist_command(draw):
    command = draw(st.sampled_from(["transmission", "transmission", "ik", "fk", "stiffness"]))
    args = ["wrist", command]
    if command == "transmission":
        args += ["--json", "-"]
        for option in ("--max-deflection", "--step"):
            if draw(st.booleans()):
                args += [option, draw(angle())]
    elif command == "ik":
        args += ["--posture", draw(angle()), draw(angle()), "--preload", draw(angle()), "--json", "-"]
    elif command == "fk":
        args += ["--q1", draw(angle()), draw(angle()), "--json", "-"]
        if draw(st.booleans()):
            args += ["--calibrated-at", draw(angle())]
    else:
        args += ["--preload", draw(angle()), "--no-load", "--json", "-"]
    return args


def run_command(argv):
    """(exit code, stdout, stderr, warnings) of one in-process run; any exception but SystemExit fails."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        warnings.simplefilter("always")
        try:
            main(argv)
            code = 0
        except SystemExit as done:
            code = done.code or 0
    return code, out.getvalue(), err.getvalue(), [str(w.message) for w in caught]


_NON_FINITE = re.compile(r"\b(nan|inf|infinity)\b", re.IGNORECASE)


def check_run(argv, study, code, out, err, caught):
    """The properties every run must have."""
    assert code in (0, 1, 2), (argv, code, err)
    assert "Traceback" not in err, (argv, err)
    assert not caught, (argv, caught)  # a warning the CLI would print beside its own lines
    lines = [line for line in err.splitlines() if line and not line.startswith("warning: ")]
    if code == 0:
        assert lines == [], (argv, err)
        assert not _NON_FINITE.search(out), (argv, out)
    elif code == 1 and argv[0] == "validate" and not lines:  # a FAIL verdict, not an error
        assert json.loads(out)["passed"] is False, (argv, out)
    else:
        assert len(lines) == 1 and lines[0].startswith("error: "), (argv, err)
        assert not re.search(r"\d{30}", lines[0]), lines[0]  # no 300-digit numbers
    if code == 0 and "--json" in argv:
        document = json.loads(out, parse_constant=lambda name: pytest.fail(f"{argv}: {name} in the JSON"))
        check_directions(argv, study, document)


def check_directions(argv, study, document):
    """Every direction the run was asked for is in its output, out to the end of its range."""
    from ctedesign.study.cte import load_study
    from ctedesign.units import parse_angle

    if argv[0] == "curve":
        if "--max-angle" in argv:
            limit = abs(parse_angle(argv[argv.index("--max-angle") + 1]))
            low, high = -limit, limit
        else:
            analysis = load_study(study).analysis
            low, high = analysis.min_angle_rad, analysis.max_angle_rad
        angles = document["angle_rad"]
        for end in (low, high):
            if end != 0:
                assert any(a * end > 0 for a in angles) and min(abs(a - end) for a in angles) < 1e-9, (argv, angles)
    elif argv[:2] == ["wrist", "transmission"]:
        deltas = document["delta_rad"]
        assert min(deltas) < 0 < max(deltas), (argv, deltas)


def fuzz_settings(examples: int):
    return settings(max_examples=examples, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.data_too_large, HealthCheck.filter_too_much])


def _fuzz(data, out_folder):
    family = data.draw(st.sampled_from(["cte", "cte", "wrist"]), label="family")
    if family == "cte":
        name = data.draw(st.sampled_from(sorted(CTE_TEXTS)), label="study")
        text = data.draw(mutated_study(CTE_TEXTS[name]), label="study text")
        argv = data.draw(cte_command(out_folder), label="command")
    else:
        text = data.draw(mutated_study(WRIST_TEXT), label="study text")
        argv = data.draw(wrist_command(), label="command")
    study = out_folder / "study.toml"
    study.write_text(text)
    position = 2 if argv[0] in ("wrist", "control") else 1
    argv = argv[:position] + [str(study)] + argv[position:]
    code, out, err, caught = run_command(argv)
    RUNS[code] += 1
    check_run(argv[:position] + argv[position + 1:], study, code, out, err, caught)


@pytest.fixture
def cheap_curves(monkeypatch):
    from ctedesign.mechanics import cte_statics

    monkeypatch.setattr(cte_statics, "MAX_CURVE_WORK", FUZZ_CURVE_WORK)


def _report(examples):
    total = sum(RUNS.values())
    print(f"\nfuzz: {total} examples run (max {examples}); exit codes {dict(sorted(RUNS.items()))}")
    return total


def test_fuzz_cheap_commands_default(tmp_path, cheap_curves):
    RUNS.clear()

    @seed(FUZZ_SEED)
    @fuzz_settings(DEFAULT_EXAMPLES)
    @given(st.data())
    def fuzz(data):
        _fuzz(data, tmp_path)

    fuzz()
    total = _report(DEFAULT_EXAMPLES)
    assert total >= DEFAULT_EXAMPLES // 2 and set(RUNS) >= {0, 2}  # both outcomes were exercised


@pytest.mark.fuzz
def test_fuzz_cheap_commands_long(request, tmp_path, cheap_curves):
    if "fuzz" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("the long fuzz runs with -m fuzz")
    RUNS.clear()

    @seed(FUZZ_SEED)
    @fuzz_settings(FUZZ_EXAMPLES)
    @given(st.data())
    def fuzz(data):
        _fuzz(data, tmp_path)

    fuzz()
    _report(FUZZ_EXAMPLES)
