"""Property-based fuzz of the cheap commands (issues 12 and 25): mutated bundled studies, hostile
option values, rig CSVs for calibrate, wrist workspace options and tampered sweep stores, with output
paths that may name an input. Whatever the input, a command ends with exit 0, 1 or 2, never a
traceback; a failure is one `error:` line; an exit-0 output holds no NaN or inf and every direction it
was asked for; no input (study, rig CSV, sweep store) is ever replaced by an output.

Seeded (FUZZ_SEED, or the environment's CTEDESIGN_FUZZ_SEED to explore further): the same examples
every run. The default run is bounded to DEFAULT_EXAMPLES examples (about 30 s); ``-m fuzz`` runs
FUZZ_EXAMPLES (CTEDESIGN_FUZZ_EXAMPLES to run more; pytest -m fuzz -s prints the count, the exit codes
and the families seen).

Tests here count output lines: the counts hold because the session runs with progress lines off
(tests/conftest.py)."""

import contextlib
import hashlib
import io
import os
import json
import math
import re
import shutil
import signal
import sqlite3
import time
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
FUZZ_EXAMPLES = int(os.environ.get("CTEDESIGN_FUZZ_EXAMPLES", "1000"))
#: the fuzz lowers the curve work bound (elements x angles) so that every example stays cheap (the
#: bound, not a wall-clock limit that a loaded machine would break, keeps a command short); the
#: bound itself is tested in test_hostile.py
FUZZ_CURVE_WORK = 4000
#: wall time (s) after which a command counts as hung (a blocking read, an unbounded loop): far beyond
#: any run on a machine shared by many processes, so that only a hang reaches it
MAX_WALL_SECONDS_PER_COMMAND = 600


class Hung(Exception):
    """A command ran past MAX_WALL_SECONDS_PER_COMMAND."""


def _hung(signum, frame):
    raise Hung(f"no end after {MAX_WALL_SECONDS_PER_COMMAND} s")

#: the CTE studies on a coarse mesh (10 elements, 5 deg steps)
CTE_TEXTS = {name: (STUDIES / f"{name}.toml").read_text().replace("step_deg = 1.0", "step_deg = 5.0")
             .replace("elements = 40", "elements = 10") for name in ("elbow_abs", "elbow_tpu")}
WRIST_TEXT = (STUDIES / "wrist.toml").read_text()
#: the TPU study of the calibration fuzz: a coarse static curve, no hysteresis run beyond 2 cycles
CALIBRATION_TEXT = CTE_TEXTS["elbow_tpu"].replace("steps_per_cycle = 200", "steps_per_cycle = 40").replace(
    "elements = 40", "elements = 8")

HOSTILE_NUMBERS = [0, -1, 1, 0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e-12, 1e-9, 1e-6, 0.1, 1e6, 1e12, 1e13, 1e300,
                   1e308, -1e308, math.inf, -math.inf, math.nan, 2**63 - 1, 2**63, -2**64, 10**400]
HOSTILE_VALUES = HOSTILE_NUMBERS + ["", "ten", "1e3", True, False, [], [1.0], [[1.0, 2.0]], {}, {"a": 1.0},
                                    [[[[[[[[[1.0]]]]]]]]]]
SCALES = [-1.0, 1e-12, 1e-9, 1e-3, 0.5, 0.9, 0.99, 1.01, 1.1, 2.0, 1e3, 1e9, 1e15]

RUNS = Counter()
FAMILIES = Counter()
FAMILY_SECONDS = Counter()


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


CSV_HEADERS = ["angle_deg,torque_Nmm", "angle_deg,torque_Nmm", "angle_rad,torque_Nmm", "torque_Nmm,angle_deg",
               "time_s,angle_deg,torque_Nmm", "angle,torque", "angle_deg", "", "\ufeffangle_deg,torque_Nmm",
               "angle_deg,torque_Nmm,angle_deg", "angle_deg,torque_Nmm,extra", "# comment only"]


@st.composite
def rig_csv(draw) -> str:
    """Rig CSV text: a header (good, misnamed, missing), rows of a plausible spring's curve with cells
    replaced by hostile numbers, text or nothing, rows too short or too long."""
    header = draw(st.sampled_from(CSV_HEADERS))
    names = [n.strip().lstrip("\ufeff") for n in header.split(",")]
    rows = []
    count = draw(st.sampled_from([0, 1, 2, 3, 5, 9, 13]))
    for i in range(count):
        angle = -15.0 + 30.0 * i / max(count - 1, 1)
        plausible = {"angle_deg": angle, "angle_rad": math.radians(angle), "torque_Nmm": 100.0 * angle,
                     "time_s": 0.025 * i}
        cells = [repr(plausible.get(name, 1.0)) for name in names]
        if cells and draw(st.integers(0, 3)) == 0:
            k = draw(st.integers(0, len(cells) - 1))
            cells[k] = draw(st.one_of(st.sampled_from(HOSTILE_NUMBERS).map(repr),
                                      st.sampled_from(["", "ten", "1,5", '"3"', "0x10", "1e3deg", "\x00"]),
                                      st.floats(allow_nan=True, allow_infinity=True).map(repr)))
        if draw(st.integers(0, 15)) == 0:
            cells = cells[:-1] if draw(st.booleans()) else cells + ["7"]
        rows.append(",".join(cells))
    return "\n".join([header, *rows]) + draw(st.sampled_from(["\n", "", "\n\n# end\n"]))


@st.composite
def calibrate_command(draw, folder) -> list[str]:
    """calibrate with --measured (a fuzzed CSV) or --joint-range, outputs that may name an input."""
    args = ["calibrate"]
    if draw(st.integers(0, 4)) == 0:
        low, high = draw(number()), draw(number())
        args += ["--joint-range", f"{low},{high}", "--json", draw(st.sampled_from(["-", str(folder / "study.toml")]))]
        return args
    args += ["--measured", str(folder / "rig.csv"), "--out",
             draw(st.sampled_from([str(folder / "cal.toml"), str(folder / "cal.toml"), str(folder / "rig.csv"),
                                   str(folder / "study.toml")])), "--json",
             draw(st.sampled_from(["-", "-", str(folder / "cal.json"), str(folder / "rig.csv")]))]
    parameters = draw(st.sampled_from([None, None, "E_MPa", "thickness_mm", "E_MPa,thickness_mm", "bogus", ""]))
    if parameters is not None:
        args += ["--parameters", parameters]
    return args


@st.composite
def workspace_command(draw, folder) -> list[str]:
    """wrist workspace with steps from plausible to hostile and up to 60 --preload options."""
    preloads = draw(st.sampled_from([1, 1, 2, 40]))
    if preloads == 40:  # refused by the bound over all preloads (14641 postures each), or per preload
        step = draw(st.sampled_from(["1.5deg", "0.5deg", "1e-9deg"]))
    else:  # 9 postures per preload, a single one, or refused
        step = draw(st.one_of(st.sampled_from(["60deg", "1.2rad", "2000deg", "1e12deg", "1e-9deg", "1e-300",
                                               "0", "-5deg", "inf", "nan"]), angle().filter(
                                                   lambda a: not re.match(r"^[-+]?(\d|[1-3]\d)(\.\d*)?(deg)?$", a))))
    args = ["wrist", "workspace", "--step", step, "--no-load",
            "--json", draw(st.sampled_from(["-", "-", str(folder / "study.toml")]))]
    for _ in range(preloads):
        args += ["--preload", draw(st.one_of(st.sampled_from(["0rad", "0.2rad", "0.5rad"]), angle()))]
    return args


#: tamperings of a sweep store: SQL run on it, or bytes written over its file
STORE_TAMPERINGS = [
    "UPDATE meta SET value = {json} WHERE key = '{key}'",
    "DELETE FROM meta WHERE key = '{key}'",
    "UPDATE points SET {column} = {value}",
    "UPDATE points SET {column} = {value} WHERE point_id = 1",
    "DELETE FROM points WHERE point_id = 0",
    "DROP TABLE points",
    "DROP TABLE meta",
    "ALTER TABLE points DROP COLUMN {column}",
    "INSERT INTO points (point_id, status) VALUES ({value}, 'ok')",
    "bytes",
]
META_KEYS = ["study_text", "study_name", "parameters", "point_count", "definition", "definition_sha256",
             "points_sha256", "store_format", "no_such_key"]
POINT_COLUMNS = ["status", "peak_stress_MPa", "stiffness_span_Nmm_per_rad", "passed", "\"cte.thickness_mm\"",
                 "error", "point_id"]
SQL_VALUES = ["NULL", "'text'", "X'00ff'", "1e308", "-1", "9223372036854775807", "0", "1", "'ok'", "1e999"]


@st.composite
def tampered_store(draw, store_folder) -> str:
    """One tampering of the store in ``store_folder`` (applied there); its description."""
    kind = draw(st.sampled_from(STORE_TAMPERINGS))
    path = store_folder / "sweep.sqlite"
    if kind == "bytes":
        data = bytearray(path.read_bytes())
        offset = draw(st.integers(0, len(data) - 1))
        data[offset:offset + 16] = draw(st.binary(min_size=1, max_size=16))
        path.write_bytes(bytes(data[:len(data) if draw(st.booleans()) else offset + 16]))
        return f"bytes at {offset}"
    text = draw(st.one_of(st.sampled_from(["[cte\nx", "a = " + "[" * 3000 + "]" * 3000, "x = 1e400", "",
                                           "[sweep]\n[sweep.parameters]\n\"cte.thickness_mm\" = [1.0]"]),
                          st.text(max_size=40)))
    document = draw(st.sampled_from([json.dumps(text), "12", "null", "[1, 2]", '{"a": 1}', "true",
                                     json.dumps(2**70), "1e300", "[" * 3000 + "]" * 3000]))
    sql = kind.format(json="'" + document.replace("'", "''") + "'", key=draw(st.sampled_from(META_KEYS)),
                      column=draw(st.sampled_from(POINT_COLUMNS)), value=draw(st.sampled_from(SQL_VALUES)))
    try:
        with contextlib.closing(sqlite3.connect(path)) as connection, connection:
            connection.execute(sql)
    except sqlite3.Error:
        pass  # a tampering SQLite itself refuses leaves the store as it was
    return sql[:200]


def _digest(path) -> str | None:
    try:
        return hashlib.sha256(open(path, "rb").read()).hexdigest()
    except OSError:
        return None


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


def _fuzz(data, out_folder, store=None):
    """One example of a family of commands (its share set by the sampled list); the inputs' bytes are
    compared before and after the run: no output may have replaced one."""
    families = ["cte", "cte", "wrist", "calibrate", "workspace"] + (["store", "store"] if store else [])
    family = data.draw(st.sampled_from(families), label="family")
    for leftover in ("cal.toml", "cal.json"):
        (out_folder / leftover).unlink(missing_ok=True)
    study = out_folder / "study.toml"
    inputs = [study]
    if family == "cte":
        name = data.draw(st.sampled_from(sorted(CTE_TEXTS)), label="study")
        text = data.draw(mutated_study(CTE_TEXTS[name]), label="study text")
        argv = data.draw(cte_command(out_folder), label="command")
    elif family == "wrist":
        text = data.draw(mutated_study(WRIST_TEXT), label="study text")
        argv = data.draw(wrist_command(), label="command")
    elif family == "calibrate":
        text = CALIBRATION_TEXT if data.draw(st.integers(0, 3), label="mutate") else data.draw(
            mutated_study(CALIBRATION_TEXT), label="study text")
        (out_folder / "rig.csv").write_text(data.draw(rig_csv(), label="rig CSV"))
        inputs.append(out_folder / "rig.csv")
        argv = data.draw(calibrate_command(out_folder), label="command")
    elif family == "workspace":
        text = WRIST_TEXT
        argv = data.draw(workspace_command(out_folder), label="command")
    else:
        folder = out_folder / "store"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(store, folder)
        text = (store.parent / "sweep.toml").read_text()
        data.draw(tampered_store(folder), label="tampering")
        if data.draw(st.booleans(), label="report"):  # its input is the store (the study is in it)
            argv = ["sweep-report", str(folder), "--csv",
                    data.draw(st.sampled_from(["-", str(folder / "sweep.sqlite"), str(study)]), label="csv")]
            inputs = [folder / "sweep.sqlite"]
        else:
            argv = ["sweep", str(study), "--out", str(folder), "--resume", "--jobs", "1", "--quiet"]
    study.write_text(text)
    position = 2 if argv[0] in ("wrist", "control") else 1
    if argv[0] != "sweep-report" and argv[0] != "sweep":
        argv = argv[:position] + [str(study)] + argv[position:]
    before = {path: _digest(path) for path in inputs}
    start = time.perf_counter()
    previous = signal.signal(signal.SIGALRM, _hung)
    signal.alarm(MAX_WALL_SECONDS_PER_COMMAND)
    try:
        code, out, err, caught = run_command(argv)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    RUNS[code] += 1
    FAMILIES[family] += 1
    FAMILY_SECONDS[family] += time.perf_counter() - start
    assert {path: _digest(path) for path in inputs} == before, (argv, "an output replaced an input")
    shown = argv if argv[0] in ("sweep-report", "sweep") else argv[:position] + argv[position + 1:]
    check_run(shown, study, code, out, err, caught)


@pytest.fixture(scope="module")
def small_store(tmp_path_factory):
    """A finished 3-point sweep store of the coarse TPU study, made once: the store fuzz tampers copies."""
    folder = tmp_path_factory.mktemp("fuzz_store")
    base = CTE_TEXTS["elbow_tpu"].split("[requirements]")[0]
    (folder / "sweep.toml").write_text(base + '[sweep]\n[sweep.parameters]\n"cte.thickness_mm" = [3.6, 4.0, 4.4]\n')
    code, _, err, _ = run_command(["sweep", str(folder / "sweep.toml"), "--out", str(folder / "s"), "--jobs", "1",
                                   "--quiet"])
    assert code == 0, err
    return folder / "s"


@pytest.fixture
def cheap_curves(monkeypatch):
    from ctedesign.mechanics import beam_section

    monkeypatch.setattr(beam_section, "MAX_CURVE_WORK", FUZZ_CURVE_WORK)
    monkeypatch.setenv("CTEDESIGN_PROGRESS_INTERVAL_S", "1e9")  # no progress line, however slow a run


def _report(examples):
    total = sum(RUNS.values())
    print(f"\nfuzz: {total} examples run (max {examples}); exit codes {dict(sorted(RUNS.items()))}; "
          f"families {dict(sorted(FAMILIES.items()))}; seconds "
          f"{ {name: round(seconds) for name, seconds in sorted(FAMILY_SECONDS.items())} }")
    return total


def test_fuzz_cheap_commands_default(tmp_path, cheap_curves, small_store):
    RUNS.clear()
    FAMILIES.clear()
    FAMILY_SECONDS.clear()

    @seed(FUZZ_SEED)
    @fuzz_settings(DEFAULT_EXAMPLES)
    @given(st.data())
    def fuzz(data):
        _fuzz(data, tmp_path, small_store)

    fuzz()
    total = _report(DEFAULT_EXAMPLES)
    assert total >= DEFAULT_EXAMPLES // 2 and set(RUNS) >= {0, 2}  # both outcomes were exercised


@pytest.mark.fuzz
def test_fuzz_cheap_commands_long(request, tmp_path, cheap_curves, small_store):
    if "fuzz" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("the long fuzz runs with -m fuzz")
    RUNS.clear()
    FAMILIES.clear()
    FAMILY_SECONDS.clear()

    @seed(FUZZ_SEED)
    @fuzz_settings(FUZZ_EXAMPLES)
    @given(st.data())
    def fuzz(data):
        _fuzz(data, tmp_path, small_store)

    fuzz()
    _report(FUZZ_EXAMPLES)
