"""Rig data of a measured spring (seed 000 Sect. 4.1): reading, writing and the rig's sine.

The rig turns the inner ring (a 15 deg, 1 Hz sine in the paper) while a load cell reads the torque.
A measurement is a CSV file whose header names each column with its unit: an angle (``angle_deg`` or
``angle_rad``), the torque ``torque_Nmm`` and optionally ``time_s``; sign convention as everywhere
(positive angle turns the inner ring counter-clockwise, the torque holds it there).
A dynamic run (with ``time_s``) is whole cycles of the rig's sine, whose drive (amplitude, frequency,
phase) is fitted to the measured angle.
Pure functions, no printing.
"""

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from ..errors import StudyError
from ..fileio import read_regular_file
from ..units import check_magnitude

#: CSV columns: name -> unit text of its error messages
COLUMNS = {"angle_deg": "deg", "angle_rad": "rad", "torque_Nmm": "N*mm", "time_s": "s"}


#: the measured angle must follow a sine this closely (RMS as a fraction of the amplitude) to be
#: read as the rig's dynamic run
SINE_TOLERANCE = 0.02
#: measured angles may leave the study's range by this much (rad)
RANGE_TOLERANCE_RAD = 1e-9


@dataclass(frozen=True)
class SineDrive:
    """angle = amplitude sin(2 pi f t + phase) fitted to the measured angle (rad, Hz)."""

    amplitude_rad: float
    frequency_Hz: float
    phase_rad: float
    residual_fraction: float

    def phase(self, time_s):
        """Drive phase in [0, 2 pi) at ``time_s``."""
        return np.mod(2 * math.pi * self.frequency_Hz * np.asarray(time_s) + self.phase_rad, 2 * math.pi)

    def rate_rad_per_s(self, time_s):
        omega = 2 * math.pi * self.frequency_Hz
        return self.amplitude_rad * omega * np.cos(omega * np.asarray(time_s) + self.phase_rad)


@dataclass(frozen=True)
class Measurement:
    """Rig data: hub angle (rad), holding torque (N*mm) and, for a dynamic run, time (s)."""

    angle_rad: np.ndarray
    torque_Nmm: np.ndarray
    time_s: np.ndarray | None = None
    source: str = "measurement"

    @property
    def dynamic(self) -> bool:
        return self.time_s is not None

    @property
    def points(self) -> int:
        return len(self.angle_rad)

    @property
    def peak_torque_Nmm(self) -> float:
        return float(np.max(np.abs(self.torque_Nmm)))

    def sine(self) -> SineDrive:
        """The rig's sine fitted to the angle; :class:`StudyError` when the run is not one."""
        return fit_sine(self)


#: largest rig CSV read (bytes): a day of 1 kHz samples of three columns is about 60 MB
MAX_MEASUREMENT_BYTES = 64_000_000
#: most data rows of a rig CSV (each one model evaluation per fit iteration)
MAX_MEASUREMENT_ROWS = 1_000_000


def read_measurement(path: str | Path) -> Measurement:
    """Read a rig CSV (see the module docstring); every error names the file, line and column."""
    path = Path(path)
    raw = read_regular_file(path, MAX_MEASUREMENT_BYTES, "a measurement", "rig data is a CSV text file")
    try:
        text = raw.decode("utf-8-sig")  # a spreadsheet's byte-order mark is no column name
    except UnicodeDecodeError:
        raise StudyError(f"{path}: not a text (UTF-8) CSV file") from None
    return parse_measurement(text, str(path))


def parse_measurement(text: str, source: str = "measurement") -> Measurement:
    """A :class:`Measurement` from CSV text; lines starting with ``#`` and blank lines are skipped."""
    rows = [(number, row) for number, row in enumerate(csv.reader(io.StringIO(text)), start=1)
            if row and any(cell.strip() for cell in row) and not row[0].lstrip().startswith("#")]
    if not rows:
        raise StudyError(f"{source}: empty file (expected a header such as angle_deg,torque_Nmm and one row per point)")
    header_line, header = rows[0]
    names = [cell.strip() for cell in header]
    for name in names:
        if name in COLUMNS:
            continue
        base = name.split("_")[0].lower()
        suggestion = {"angle": "angle_deg or angle_rad", "torque": "torque_Nmm", "time": "time_s"}.get(base)
        if suggestion and "_" not in name:
            raise StudyError(f"{source}: column {name!r} has no unit in the header (write {suggestion})")
        raise StudyError(f"{source}: unknown column {name!r} (known: {', '.join(COLUMNS)})")
    duplicated = [n for n in dict.fromkeys(names) if names.count(n) > 1]
    if duplicated:
        raise StudyError(f"{source}: column {duplicated[0]!r} appears twice in the header")
    angles = [n for n in names if n.startswith("angle_")]
    if len(angles) == 2:
        raise StudyError(f"{source}: give angle_deg or angle_rad, not both")
    if not angles:
        raise StudyError(f"{source}: no angle column (angle_deg or angle_rad) in the header")
    if "torque_Nmm" not in names:
        raise StudyError(f"{source}: no torque column (torque_Nmm) in the header")
    if len(rows) - 1 > MAX_MEASUREMENT_ROWS:
        raise StudyError(f"{source}: {len(rows) - 1} data rows, more than a measurement may have "
                         f"({MAX_MEASUREMENT_ROWS})")
    values = {name: [] for name in names}
    for number, row in rows[1:]:
        if len(row) != len(names):
            raise StudyError(f"{source} line {number}: {len(row)} values, the header has {len(names)} columns")
        for name, cell in zip(names, row):
            try:
                value = float(cell)
            except ValueError:
                raise StudyError(f"{source} line {number}, column {name}: {cell.strip()!r} is not a number "
                                 f"({COLUMNS[name]})") from None
            if not math.isfinite(value):
                raise StudyError(f"{source} line {number}, column {name}: {cell.strip()!r} is not a finite "
                                 f"number ({COLUMNS[name]})")
            problem = check_magnitude(value)
            if problem:
                raise StudyError(f"{source} line {number}, column {name}: {cell.strip()[:40]!r} {problem} "
                                 f"({COLUMNS[name]})")
            values[name].append(value)
    if not values["torque_Nmm"]:
        raise StudyError(f"{source}: a header (line {header_line}) but no data rows")
    angle = np.array(values[angles[0]])
    if angles[0] == "angle_deg":
        angle = np.radians(angle)
    time = np.array(values["time_s"]) if "time_s" in values else None
    if time is not None and not np.all(np.diff(time) > 0):
        bad = int(np.flatnonzero(np.diff(time) <= 0)[0])
        raise StudyError(f"{source}: time_s must increase from row to row; it does not after {time[bad]:g} s")
    return Measurement(angle_rad=angle, torque_Nmm=np.array(values["torque_Nmm"]), time_s=time, source=source)


def measurement_csv(measurement: Measurement) -> str:
    """CSV text of a measurement (angle in deg), readable by :func:`parse_measurement`."""
    lines = ["time_s,angle_deg,torque_Nmm" if measurement.dynamic else "angle_deg,torque_Nmm"]
    for k in range(measurement.points):
        cells = ([repr(float(measurement.time_s[k]))] if measurement.dynamic else []) + [
            repr(float(math.degrees(measurement.angle_rad[k]))), repr(float(measurement.torque_Nmm[k]))]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def fit_sine(measurement: Measurement) -> SineDrive:
    """angle(t) = A sin(2 pi f t + phase): frequency from the spectrum, refined by least squares."""
    t, angle, source = measurement.time_s, measurement.angle_rad, measurement.source
    if t is None:
        raise StudyError(f"{source}: no time_s column: a dynamic fit needs the rig's time history")
    if len(t) < 8:
        raise StudyError(f"{source}: {len(t)} samples are too few for a dynamic run (the loop needs at least 8)")
    span = t[-1] - t[0]
    # coarse frequency: the best linear sine fit over a grid of frequencies
    mean_step = span / (len(t) - 1)
    grid = np.linspace(0.5 / span, 0.5 / mean_step, 4 * len(t))

    def linear(f):
        columns = np.column_stack((np.sin(2 * math.pi * f * t), np.cos(2 * math.pi * f * t)))
        coefficients, *_ = np.linalg.lstsq(columns, angle, rcond=None)
        return coefficients, angle - columns @ coefficients

    f0 = grid[int(np.argmin([np.sum(linear(f)[1] ** 2) for f in grid]))]
    (a, b), _ = linear(f0)

    def residual(x):
        amplitude, frequency, phase = x
        return amplitude * np.sin(2 * math.pi * frequency * t + phase) - angle

    fitted = least_squares(residual, (math.hypot(a, b), f0, math.atan2(b, a)), method="lm")
    amplitude, frequency, phase = fitted.x
    if amplitude < 0:
        amplitude, phase = -amplitude, phase + math.pi
    fraction = float(np.sqrt(np.mean(fitted.fun**2)) / amplitude) if amplitude > 0 else math.inf
    cycles = span * frequency
    if not fraction <= SINE_TOLERANCE or cycles < 0.95:
        raise StudyError(f"{source}: time_s is given but the angle is not a steady sine over whole cycles (sine fit "
                         f"residual {100 * fraction:.3g} % of the amplitude, {cycles:.3g} cycles): a dynamic fit needs "
                         "the rig's sinusoidal run; drop the time_s column for a static fit")
    return SineDrive(float(amplitude), float(frequency), float(math.remainder(phase, 2 * math.pi)), fraction)

