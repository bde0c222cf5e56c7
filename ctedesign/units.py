"""Unit helpers. The library works in mm, N, MPa, N*mm, rad, s; text input may say `15deg`, `3.5mm`,
`2N*m` or `1.2N*m/rad` (a bare number is in the quantity's default unit)."""

import math
import re

from .errors import StudyError

#: every number a user gives (a study key, a command-line option) is 0 or has a magnitude in this
#: range, so that no conversion overflows and no table prints a 300-digit number
NUMBER_MAGNITUDE = (1e-12, 1e12)

_ANGLE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(deg|rad|°)?\s*$")


def parse_angle(text: str, *, default_unit: str = "deg", field: str = "angle") -> float:
    """Parse an angle such as ``15deg``, ``0.26rad`` or ``15`` (default unit) into radians."""
    match = _ANGLE.match(str(text))
    if not match:
        raise StudyError(f"{field}: cannot read {text!r} as an angle (write e.g. 15deg or 0.26rad)")
    value = float(match.group(1))
    unit = match.group(2) or default_unit
    magnitude_error = check_magnitude(value)
    if magnitude_error:
        raise StudyError(f"{field} {magnitude_error}")
    return value if unit == "rad" else math.radians(value)


#: the units a command-line quantity may carry, each as its factor to the library's unit, by kind;
#: the first of each kind is the library's unit (what a bare number means)
QUANTITY_UNITS = {
    "length": {"mm": 1.0, "um": 1e-3, "cm": 10.0, "m": 1000.0},
    "torque": {"N*mm": 1.0, "Nmm": 1.0, "N*m": 1000.0, "Nm": 1000.0},
    "stiffness": {"N*mm/rad": 1.0, "Nmm/rad": 1.0, "N*m/rad": 1000.0, "Nm/rad": 1000.0,
                  "N*mm/deg": 180.0 / math.pi, "Nmm/deg": 180.0 / math.pi,
                  "N*m/deg": 180e3 / math.pi, "Nm/deg": 180e3 / math.pi},
}
_QUANTITY = re.compile(r"^\s*([-+]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan))\s*"
                       r"([^\s\d.+-][^\s]*)?\s*$", re.IGNORECASE)


def parse_quantity(text: str, kind: str, *, field: str, check_range: bool = True) -> float:
    """Parse a ``kind`` quantity (a key of QUANTITY_UNITS) such as ``3.5mm`` or ``3.5`` (the
    library's unit) into the library's unit (mm, N*mm, N*mm/rad); ``check_range`` False leaves the
    magnitude rule (:func:`check_magnitude`) to the caller."""
    units = QUANTITY_UNITS[kind]
    unit_names = ", ".join(units)
    match = _QUANTITY.match(str(text))
    if not match:
        raise StudyError(f"{field}: cannot read {text!r} as a {kind} (a number, or one with a unit: {unit_names})")
    value = float(match.group(1))
    unit = match.group(2) or next(iter(units))
    if unit not in units:
        raise StudyError(f"{field}: unknown {kind} unit {unit!r} in {text!r} (use {unit_names})")
    magnitude_error = check_magnitude(value) if check_range else None
    if magnitude_error:
        raise StudyError(f"{field} {magnitude_error}")
    return value * units[unit]


def finite_or_none(value) -> float | None:
    """``value`` as a float, or None when it is missing, NaN or infinite (JSON has no NaN)."""
    return float(value) if value is not None and math.isfinite(value) else None


def check_magnitude(value: float) -> str | None:
    """Why ``value`` is not a number a user may give (not finite, or outside NUMBER_MAGNITUDE), or None."""
    low, high = NUMBER_MAGNITUDE
    if not math.isfinite(value):
        return f"must be a finite number, got {value!r}"
    if value != 0 and not low <= abs(value) <= high:
        return f"lies outside the magnitudes ctedesign accepts (0 or {low:g} .. {high:g}), got {value:.3g}"
    return None
