"""The command line's option types: angles, lengths and stiffnesses with their units, bounded numbers."""

import math

import click

from ..errors import CtedesignError
from ..units import QUANTITY_UNITS, check_magnitude, parse_angle, parse_quantity


def _field(param) -> str:
    """The option as the user wrote it (``--calibrated-at``, not its parameter name ``preload``)."""
    if param is None:
        return "value"
    return next((name for name in param.opts if name.startswith("--")), f"--{param.name.replace('_', '-')}")


class AngleType(click.ParamType):
    """An angle such as 15deg or 0.26rad (plain numbers are degrees), converted to radians.

    ``radian_like_below_deg``: for a range or a limit, a bare number below it reads like radians
    written without the unit; it is taken as degrees, with a warning that says so."""

    name = "angle"

    def __init__(self, radian_like_below_deg: float | None = None):
        self.radian_like_below_deg = radian_like_below_deg

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        try:
            angle = parse_angle(value, field=_field(param))
        except CtedesignError as error:
            self.fail(str(error), param, ctx)
        bare = str(value).strip().lstrip("+-").replace(".", "", 1).isdigit()
        if bare and self.radian_like_below_deg and 0 < abs(math.degrees(angle)) < self.radian_like_below_deg:
            click.echo(f"warning: {_field(param)} {value} is read as {value} deg (a bare number is deg); "
                       f"write {value}rad for radians", err=True)
        return angle


ANGLE = AngleType()
#: a range or limit angle: a bare number below 1.6 (pi/2 as radians) gets the warning of AngleType
LIMIT_ANGLE = AngleType(radian_like_below_deg=1.6)
#: said in the help of every angle option
ANGLE_UNIT_HELP = "A bare number is deg; or write e.g. 15deg, 0.26rad."


class QuantityType(click.ParamType):
    """A length, torque or stiffness with an optional unit (``3.5mm``, ``2N*m``, ``1.2N*m/rad``), in
    the library's unit (mm, N*mm, N*mm/rad); a bare number is in the library's unit."""

    def __init__(self, kind: str, positive: bool = False):
        self.kind, self.name, self.positive = kind, kind, positive

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        try:
            quantity = parse_quantity(value, self.kind, field=_field(param), check_range=False)
        except CtedesignError as error:
            self.fail(str(error), param, ctx)
        problem = check_magnitude(quantity)
        if problem:
            self.fail(problem, param, ctx)
        if self.positive and not quantity > 0:
            self.fail(f"must be positive, got {value}", param, ctx)
        return quantity

    def unit_help(self) -> str:
        """The help's sentence on units: what a bare number is, what else may be written."""
        units = list(QUANTITY_UNITS[self.kind])
        return f"A bare number is {units[0]}; or write a unit ({', '.join(units[1:])})."


LENGTH = QuantityType("length")
STIFFNESS = QuantityType("stiffness")


class NumberType(click.FloatRange):
    """A float option that is finite and 0 or within units.NUMBER_MAGNITUDE (and the given range)."""

    name = "number"

    def _describe_range(self) -> str:
        return "" if self.min is None and self.max is None else super()._describe_range()

    def convert(self, value, param, ctx):
        value = super().convert(value, param, ctx)
        problem = check_magnitude(value)
        if problem:
            self.fail(problem, param, ctx)
        return value


NUMBER = NumberType()


class WholeType(click.IntRange):
    """A whole-number option of at most MAX_WHOLE_DIGITS digits (and within the given range), so that
    no error repeats a number of hundreds of digits."""

    name = "integer"

    def _describe_range(self) -> str:
        return "" if self.min is None and self.max is None else super()._describe_range()

    def convert(self, value, param, ctx):
        if isinstance(value, str) and len(value.strip().lstrip("+-")) > MAX_WHOLE_DIGITS:
            self.fail(f"must be a whole number of at most {MAX_WHOLE_DIGITS} digits, got {len(value.strip())} "
                      "characters", param, ctx)
        return super().convert(value, param, ctx)


#: most digits of a whole-number option (a 64-bit seed has 20)
MAX_WHOLE_DIGITS = 20
WHOLE = WholeType()

