"""Reading a study file (a CTE or a wrist study): its TOML text within the bounds of a study (size,
nesting, numbers) and the checked values of its keys (numbers, angles, pairs, whole numbers, tables).
"""

import codecs
import dataclasses
import math
import tomllib
from pathlib import Path

from ..errors import CtedesignError, StudyError
from ..fileio import read_regular_file
from ..units import check_magnitude

#: hard bounds on a study file, named in their errors
MAX_STUDY_BYTES = 1_000_000
MAX_NESTING_DEPTH = 8  # tables and arrays inside one another (control_points is 3 deep)
_INT64 = 2**63


def _read_toml(path: Path) -> tuple[str, dict]:
    """The file's text and its parsed tables, every number in it checked by :func:`check_numbers`;
    errors name the file. Only a regular file of at most MAX_STUDY_BYTES is read; a UTF-8 byte-order
    mark (a Windows editor's) is skipped."""
    raw = read_regular_file(path, MAX_STUDY_BYTES, "a study", "a study is a TOML text file")
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8):]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise StudyError(f"{path}: not a text (UTF-8) study file") from None
    return text, parse_toml(text, str(path))


def parse_toml(text: str, where: str = "study") -> dict:
    """``tomllib.loads`` with its failures (malformed text, too deep nesting, integers of thousands
    of digits) as one-line StudyErrors, then :func:`check_numbers`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise StudyError(f"{where}: malformed TOML: {error}") from None
    except RecursionError:
        raise StudyError(f"{where}: tables or arrays nested deeper than {MAX_NESTING_DEPTH} levels") from None
    except ValueError:  # int() refuses more than sys.get_int_max_str_digits() digits
        raise StudyError(f"{where}: malformed TOML: an integer with thousands of digits "
                         "(TOML integers are 64-bit)") from None
    check_numbers(data, where)
    return data


def check_numbers(data: dict, where: str = "study"):
    """Refuse, naming the key, nesting deeper than MAX_NESTING_DEPTH, integers beyond TOML's 64-bit
    range, inf and NaN, and numbers other than 0 outside units.NUMBER_MAGNITUDE (keys named ``seed`` are
    exempt from the magnitude): every loader can then convert any number to a float safely."""
    stack = [("", data, 1)]
    while stack:
        name, value, depth = stack.pop()
        if isinstance(value, (dict, list)):
            if depth > MAX_NESTING_DEPTH:
                raise StudyError(f"{where}: {name or 'the file'} nests tables or arrays deeper than "
                                 f"{MAX_NESTING_DEPTH} levels")
            if isinstance(value, dict):
                stack.extend((f"{name}.{key}" if name else key, item, depth + 1) for key, item in value.items())
            else:
                stack.extend((f"{name}[{i}]", item, depth + 1) for i, item in enumerate(value))
            continue
        if not _is_number(value):
            continue
        if isinstance(value, int) and not -_INT64 <= value < _INT64:
            raise StudyError(f"{where}: {name} is an integer of {len(str(abs(value)))} digits, beyond the "
                             "64-bit range of TOML integers")
        problem = check_magnitude(float(value))
        if problem and not (name.rsplit(".", 1)[-1] == "seed" and math.isfinite(value)):
            raise StudyError(f"{where}: {name} {problem}")


def load_file(path: str | Path, build):
    """``build(tables, default_name=stem)`` of a TOML file, keeping its text in ``source_text``;
    every error is prefixed with the file's path."""
    path = Path(path)
    text, data = _read_toml(path)
    try:
        return dataclasses.replace(build(data, default_name=path.stem), source_text=text)
    except CtedesignError as error:
        raise type(error)(f"{path}: {error}") from None


def _table(data: dict, name: str, required: bool = True) -> dict:
    if name not in data:
        if required:
            raise StudyError(f"missing table [{name}]")
        return {}
    table = data[name]
    if not isinstance(table, dict):
        raise StudyError(f"[{name}] must be a table")
    return table


def _reject_unknown(table: dict, known: tuple[str, ...], prefix: str):
    for key in table:
        if key not in known:
            what = "table" if not prefix else "key"
            raise StudyError(f"unknown {what} {prefix}{key} (known: {', '.join(known)})")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(table: dict, key: str, prefix: str, unit: str) -> float:
    value = table[key]
    if not (_is_number(value) and math.isfinite(value)):
        unit_text = f" in {unit}" if unit else ""
        raise StudyError(f"{prefix}{key} must be a finite number{unit_text}, got {value!r}")
    return float(value)


def _angle(table: dict, name: str, prefix: str):
    """Value of ``name_deg`` or ``name_rad`` in radians (None when absent); a list stays a list."""
    given = [u for u in ("deg", "rad") if f"{name}_{u}" in table]
    if len(given) == 2:
        raise StudyError(f"{prefix}: give {name}_deg or {name}_rad, not both")
    if not given:
        return None
    key = f"{name}_{given[0]}"
    value = table[key]
    values = value if isinstance(value, list) else [value]
    if not values or not all(_is_number(v) and math.isfinite(v) for v in values):
        raise StudyError(f"{prefix}.{key} must be a finite number or a list of them in {given[0]}")
    converted = [math.radians(v) if given[0] == "deg" else float(v) for v in values]
    return converted if isinstance(value, list) else converted[0]


def _pair(table: dict, key: str, prefix: str, unit: str):
    value = table[key]
    if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
        raise StudyError(f"{prefix}.{key} must be [low, high] in {unit}, got {value!r}")
    return float(value[0]), float(value[1])


def _angles(table: dict, names: tuple[str, ...], prefix: str) -> dict[str, float]:
    """Single angles given as ``NAME_deg`` or ``NAME_rad`` (not both), as ``NAME_rad`` in radians."""
    values = {}
    for angle in names:
        value = _angle(table, angle, prefix.rstrip("."))
        if isinstance(value, list):
            raise StudyError(f"{prefix}{angle}_deg must be one number")
        if value is not None:
            values[f"{angle}_rad"] = value
    return values


def _whole(table: dict, key: str, prefix: str) -> int:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise StudyError(f"{prefix}{key} must be a whole number, got {value!r}")
    return value


def _pairs(table: dict, key: str, what: str) -> tuple[tuple[float, float], ...]:
    value = table[key]
    if not (isinstance(value, list) and all(
            isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in value)):
        raise StudyError(f"elbow_control.{key} must be a list of {what} pairs")
    return tuple((float(a), float(b)) for a, b in value)

