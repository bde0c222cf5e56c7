"""Unit helpers. The library works in mm, N, MPa, N*mm, rad, s; text input may say `15deg`."""

import math
import re

from .errors import StudyError

_ANGLE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(deg|rad|°)?\s*$")


def parse_angle(text: str, *, default_unit: str = "deg", field: str = "angle") -> float:
    """Parse an angle such as ``15deg``, ``0.26rad`` or ``15`` (default unit) into radians."""
    match = _ANGLE.match(str(text))
    if not match:
        raise StudyError(f"{field}: cannot read {text!r} as an angle (write e.g. 15deg or 0.26rad)")
    value = float(match.group(1))
    unit = match.group(2) or default_unit
    return value if unit == "rad" else math.radians(value)


def finite_or_none(value) -> float | None:
    """``value`` as a float, or None when it is missing, NaN or infinite (JSON has no NaN)."""
    return float(value) if value is not None and math.isfinite(value) else None
