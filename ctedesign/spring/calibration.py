"""Calibration: fit a study's material and geometry to a spring measured on the rig (seed 000 Sect. 4.1).

The rig turns the inner ring (a 15 deg, 1 Hz sine in the paper) while a load cell reads the torque.
A measurement is a CSV file whose header names each column with its unit: an angle (``angle_deg`` or
``angle_rad``), the torque ``torque_Nmm`` and optionally ``time_s``; sign convention as everywhere
(positive angle turns the inner ring counter-clockwise, the torque holds it there).

- Static data (no ``time_s``): the chosen parameters (``E_MPa``, ``thickness_mm``) are fitted by
  bounded ``scipy.optimize.least_squares`` on the beam model itself; the model torque at a measured
  angle is the cubic spline through the study's simulated curve (its ``[analysis]`` grid).
- Dynamic data (with ``time_s``): whole cycles of the rig's sine. The drive (amplitude, frequency,
  phase) is fitted to the measured angle, the damped beam model is driven the same way
  (:func:`~ctedesign.mechanics.cte_dynamics.simulate_hysteresis`) and the model torque at each sample
  is its steady loop at the sample's phase; ``retardation_time_s`` (the Kelvin-Voigt damping) is
  fitted with the static parameters held or fitted together.

Uncertainty: the covariance s^2 (J^T J)^-1 from the Jacobian J at the solution, s^2 the residual
variance with m - p degrees of freedom (one standard error; about 68 % of repeated calibrations fall
within it when the model is right and the noise is independent). A direction of the parameters the
data do not change (a singular value of J below :data:`RANK_TOLERANCE` of the largest) has infinite
uncertainty, and so has every parameter along it. A pair of parameters whose estimates correlate
beyond :data:`IDENTIFIABLE_CORRELATION` is reported as not identifiable from the data; for E and H
the combination E*H^n the data does pin down is given (n = 3 for pure bending).

The fit is judged before it is used (:func:`judge_fit`): it is refused when a parameter ends at its
search bound, when a parameter is not determined at all, or when the residual is beyond
:data:`RESIDUAL_PEAK_LIMIT` of the peak torque or beyond :data:`RESIDUAL_SCATTER_FACTOR` times the
data's own scatter (a curve shape the study's spring cannot make). A refused fit is then tried
against the usual slips of a rig log (torque in another unit by a power of ten, a reversed sign,
radians under an ``angle_deg`` header) and the one the data fit is named.
Pure functions, no printing.
"""

import csv
import dataclasses
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

from ..errors import CtedesignError, DesignError, SolverError, StudyError
from ..fileio import read_regular_file
from ..units import check_magnitude

#: what may be fitted: name -> (design path, unit)
PARAMETERS = {
    "E_MPa": ("material.E_MPa", "MPa"),
    "thickness_mm": ("cte.thickness_mm", "mm"),
    "retardation_time_s": ("material.retardation_time_s", "s"),
}
#: CSV columns: name -> unit text of its error messages
COLUMNS = {"angle_deg": "deg", "angle_rad": "rad", "torque_Nmm": "N*mm", "time_s": "s"}
#: estimates correlating beyond this are not separately identifiable: the standard error of each is
#: then more than 1 / sqrt(1 - 0.99^2) = 7 times what it would be with the other one known
IDENTIFIABLE_CORRELATION = 0.99
#: E search bounds as factors of the study's value
E_BOUND_FACTORS = (0.05, 20.0)
#: thickness search bounds as factors of the study's value (then cut to designs that are valid)
THICKNESS_BOUND_FACTORS = (0.4, 2.0)
#: retardation time bounds (s) and the start when the material has none
RETARDATION_BOUNDS_S = (0.0, 2.0)
RETARDATION_START_S = 0.02
#: relative finite-difference step of the Jacobian: well above the solver's relative tolerance
#: (1e-8), small against the curvature of the torque in the parameters
DIFF_STEP = 1e-4
#: the measured angle must follow a sine this closely (RMS as a fraction of the amplitude) to be
#: read as the rig's dynamic run
SINE_TOLERANCE = 0.02
#: measured angles may leave the study's range by this much (rad)
RANGE_TOLERANCE_RAD = 1e-9
#: degree of the polynomial through the measured points for their stiffness (validate --measured)
MEASURED_DEGREE = 4
#: degree in the angle of the viscous coefficient of a measured loop (rate * angle^k terms)
VISCOUS_DEGREE = 2
#: a singular value of the (start-scaled) Jacobian below this fraction of the largest is a direction
#: the data do not determine: a finite-difference Jacobian is good to about DIFF_STEP, a determined
#: but correlated pair (E and H over a curve) sits near 1e-3
RANK_TOLERANCE = 1e-6
#: a residual RMS above this fraction of the peak torque refuses the fit whatever the data's scatter
RESIDUAL_PEAK_LIMIT = 0.10
#: a residual RMS above this many times the data's scatter (and above RESIDUAL_FLOOR of the peak)
#: is a curve shape the model cannot make: with the right model the ratio is 1 within about 20 %
RESIDUAL_SCATTER_FACTOR = 3.0
#: residuals below this fraction of the peak torque never refuse a fit (a mesh or model error of a
#: few tenths of a percent against noise-free data is not a wrong calibration)
RESIDUAL_FLOOR = 0.02
#: a calibration that scales the model's torque by more than this factor (either way) is checked
#: for a slip of the rig log: when a power of ten brings the scale within the factor, the fit is refused
PLAUSIBLE_SCALE = 3.0
#: torque slips tried on a refused fit: factor the logged torque must be multiplied by -> what it means
TORQUE_SLIPS = {1000.0: "the torque looks logged in N*m, not N*mm (x 1000)",
                10.0: "the torque looks logged in N*cm, not N*mm (x 10)",
                100.0: "the torque looks 100 times too small (x 100)",
                0.001: "the torque looks logged in mN*mm or N*um, not N*mm (x 1/1000)",
                0.1: "the torque looks 10 times too large (x 1/10)",
                0.01: "the torque looks 100 times too large (x 1/100)",
                -1.0: "the torque's sign looks reversed (the model's torque holds a positive angle with a positive "
                      "torque)"}


# --------------------------------------------------------------------------------- measurement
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


def synthetic_measurement(study, values: dict, noise_fraction: float = 0.01, seed: int = 0, points: int = 61,
                          dynamic: bool = False) -> Measurement:
    """Rig data made by the model: ``study`` with ``values`` (parameter name -> value), torque plus
    Gaussian noise of ``noise_fraction`` of the peak torque (seeded). Static: ``points`` angles evenly
    over the analysis range; dynamic: the last cycle of the [hysteresis] run (time from its start)."""
    truth = _with(study, values)
    if dynamic:
        from ..mechanics.cte_dynamics import HysteresisSettings
        from .pipeline import study_hysteresis

        settings = truth.hysteresis or HysteresisSettings(elements=truth.analysis.elements)
        loop = study_hysteresis(truth, settings, direction=1)
        angle, torque, time = loop.angle_rad[loop.loop], loop.torque_Nmm[loop.loop], loop.time_s[loop.loop]
    else:
        angle = np.linspace(truth.analysis.min_angle_rad, truth.analysis.max_angle_rad, points)
        torque, time = static_model(truth)(angle), None
    rng = np.random.default_rng(seed)
    noisy = torque + rng.normal(0.0, noise_fraction * np.abs(torque).max(), len(torque))
    return Measurement(angle, noisy, time, source="synthetic")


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


# --------------------------------------------------------------------------------- the model
def _with(study, values: dict):
    """The study with calibration parameters (name -> value) applied, validated."""
    return study.with_values({PARAMETERS[name][0]: value for name, value in values.items()})


def model_torque_Nmm(study, measurement: Measurement, drive: SineDrive | None = None) -> np.ndarray:
    """The model's torque (N*mm) at each measured sample: the static curve at the angles, or, for a
    dynamic run, the steady loop of the damped model driven by ``drive`` at each sample's phase."""
    if drive is None:
        return static_model(study)(measurement.angle_rad)
    return loop_model(study, drive)(drive.phase(measurement.time_s))


def static_model(study) -> CubicSpline:
    """Cubic spline through the study's simulated torque curve (N*mm against rad)."""
    from .pipeline import static_curve

    curve = static_curve(study)
    return CubicSpline(curve.angle_rad, curve.torque_Nmm)


def loop_model(study, drive: SineDrive) -> CubicSpline:
    """Periodic spline of the damped model's last-cycle torque (N*mm) against drive phase (rad)."""
    from ..mechanics.cte_dynamics import HysteresisSettings
    from .pipeline import study_hysteresis

    settings = dataclasses.replace(study.hysteresis or HysteresisSettings(elements=study.analysis.elements),
                                   amplitude_rad=drive.amplitude_rad, frequency_Hz=drive.frequency_Hz)
    material = study.material
    if material.retardation_time_s is None:
        material = dataclasses.replace(material, retardation_time_s=0.0)
    loop = study_hysteresis(study, settings, direction=1, material=material)
    cycle = loop.loop
    phase = np.mod(2 * math.pi * settings.frequency_Hz * loop.time_s[cycle], 2 * math.pi)
    order = np.argsort(phase)
    phase, torque = phase[order], loop.torque_Nmm[cycle][order]
    return CubicSpline(np.append(phase, phase[0] + 2 * math.pi), np.append(torque, torque[0]), bc_type="periodic")


# --------------------------------------------------------------------------------- the fit
@dataclass(frozen=True)
class FittedParameter:
    """One calibrated parameter in its unit: the study's value, the fit, its standard error and bounds."""

    name: str
    unit: str
    initial: float
    value: float
    standard_error: float
    bounds: tuple[float, float]
    identifiable: bool = True

    @property
    def determined(self) -> bool:
        """Whether the data determine this parameter at all (a finite standard error)."""
        return math.isfinite(self.standard_error)

    @property
    def at_bound(self) -> bool:
        low, high = self.bounds
        return bool(np.isclose(self.value, low, rtol=1e-6, atol=1e-12) or np.isclose(self.value, high, rtol=1e-6))

    def to_dict(self) -> dict:
        return {"name": self.name, "unit": self.unit, "initial": self.initial, "value": self.value,
                "standard_error": _finite(self.standard_error), "relative_standard_error":
                    _finite(self.standard_error / abs(self.value)) if self.value else None,
                "bounds": list(self.bounds), "at_bound": self.at_bound, "identifiable": self.identifiable}


@dataclass
class CalibrationResult:
    """The calibrated study and how well the data determine it.

    Attributes:
        study: the calibrated study (write it with :func:`calibrated_toml`).
        original: the study as given.
        measurement: the rig data.
        parameters: the fitted parameters, in the order asked.
        correlation: their correlation matrix (p x p).
        model_Nmm, initial_model_Nmm: calibrated and uncalibrated model torque at the samples (N*mm).
        drive: the sine fitted to a dynamic run (None for static data).
        not_identifiable: (name, name, correlation) of each pair beyond :data:`IDENTIFIABLE_CORRELATION`.
        combination: for E and H fitted together: the exponent n and the value and relative standard
            error of E*H^n, the combination the data pins down.
        evaluations: model evaluations used; status: the solver's message.
    """

    study: object
    original: object
    measurement: Measurement
    parameters: list[FittedParameter]
    correlation: np.ndarray
    model_Nmm: np.ndarray
    initial_model_Nmm: np.ndarray
    drive: SineDrive | None
    not_identifiable: list[tuple[str, str, float]] = field(default_factory=list)
    combination: dict | None = None
    evaluations: int = 0
    status: str = ""
    verdict: "FitVerdict | None" = None

    @property
    def residual_Nmm(self) -> np.ndarray:
        return self.model_Nmm - self.measurement.torque_Nmm

    @property
    def residual_rms_Nmm(self) -> float:
        return float(np.sqrt(np.mean(self.residual_Nmm**2)))

    @property
    def initial_residual_rms_Nmm(self) -> float:
        return float(np.sqrt(np.mean((self.initial_model_Nmm - self.measurement.torque_Nmm) ** 2)))

    @property
    def residual_fraction(self) -> float:
        """Residual RMS as a fraction of the peak measured torque."""
        return self.residual_rms_Nmm / self.measurement.peak_torque_Nmm

    @property
    def identifiable(self) -> bool:
        return not self.not_identifiable

    def value(self, name: str) -> float:
        return next(p.value for p in self.parameters if p.name == name)

    def to_dict(self) -> dict:
        names = [p.name for p in self.parameters]
        return {
            "measurement": self.measurement.source,
            "points": self.measurement.points,
            "kind": "dynamic" if self.drive else "static",
            "drive": None if self.drive is None else {
                "amplitude_deg": math.degrees(self.drive.amplitude_rad), "frequency_Hz": self.drive.frequency_Hz,
                "phase_rad": self.drive.phase_rad, "sine_residual_fraction": self.drive.residual_fraction},
            "parameters": [p.to_dict() for p in self.parameters],
            "correlation": {f"{a},{b}": _finite(self.correlation[i, j]) for i, a in enumerate(names)
                            for j, b in enumerate(names) if i < j},
            "identifiable": self.identifiable,
            "not_identifiable": [{"parameters": [a, b], "correlation": rho} for a, b, rho in self.not_identifiable],
            "combination": self.combination,
            "residual_rms_Nmm": self.residual_rms_Nmm,
            "residual_rms_fraction_of_peak": self.residual_fraction,
            "initial_residual_rms_Nmm": self.initial_residual_rms_Nmm,
            "peak_torque_Nmm": self.measurement.peak_torque_Nmm,
            "evaluations": self.evaluations,
            "status": self.status,
            "verdict": None if self.verdict is None else self.verdict.to_dict(),
        }


def default_parameters(measurement: Measurement) -> tuple[str, ...]:
    """E alone from a static curve; E and the retardation time from a loop."""
    return ("E_MPa", "retardation_time_s") if measurement.dynamic else ("E_MPa",)


def calibrate(study, measurement: Measurement, parameters=None, progress=None) -> CalibrationResult:
    """Fit ``parameters`` (names of :data:`PARAMETERS`; default :func:`default_parameters`) of
    ``study`` to ``measurement``. ``progress(evaluations)`` is called after each model evaluation.

    Raises :class:`StudyError` for a request the data cannot answer (unknown parameter, a retardation
    time from static data, too few points, angles outside the study's range) and
    :class:`SolverError` when the model fails at the start.
    """
    names = tuple(parameters or default_parameters(measurement))
    _check_request(study, measurement, names)
    drive = measurement.sine() if measurement.dynamic else None
    start = {name: _start(study, name) for name in names}
    bounds = {name: _bounds(study, name, start[name]) for name in names}
    scale = np.array([start[n] for n in names])
    count = [0]
    cache = {}

    def model(x):
        key = tuple(np.round(x, 14))
        if key not in cache:
            candidate = _with(study, dict(zip(names, x * scale)))
            cache[key] = model_torque_Nmm(candidate, measurement, drive)
            count[0] += 1
            if progress:
                progress(count[0])
        return cache[key]

    def residual(x):
        try:
            return model(x) - measurement.torque_Nmm
        except (DesignError, SolverError) as error:  # raise out of least_squares with the reason
            raise _Failed(x * scale, error) from None

    x0 = np.ones(len(names))
    initial = model(x0)
    low = np.array([bounds[n][0] for n in names]) / scale
    high = np.array([bounds[n][1] for n in names]) / scale
    try:
        solution = least_squares(residual, x0, bounds=(low, high), method="trf", diff_step=DIFF_STEP,
                                 x_scale=1.0, xtol=1e-10, ftol=1e-10, gtol=1e-10)
    except _Failed as failed:
        values = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, failed.values))
        raise SolverError(f"calibration: the model failed at {values}: {failed.error}") from None
    values = solution.x * scale
    dof = measurement.points - len(names)
    variance = float(np.sum(solution.fun**2)) / dof
    covariance, undetermined = _covariance(solution.jac, variance, float(np.linalg.norm(measurement.torque_Nmm)))
    covariance = covariance * np.outer(scale, scale)  # in the parameters' units
    errors = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    if not (np.all(np.isfinite(values)) and np.all(np.isfinite(solution.fun)) and np.all(np.isfinite(errors))):
        raise SolverError(f"calibration: the fit of {', '.join(names)} to {measurement.source} gave no finite result "
                          f"(residual RMS {math.sqrt(variance * dof / measurement.points) if math.isfinite(variance) else variance:.4g} N*mm); "
                          "check that torque_Nmm is in N*mm and the angles in the column's unit")
    errors[np.any(np.abs(undetermined) > 1e-9, axis=1)] = math.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance / np.outer(errors, errors)
    for i in range(len(names)):  # a pair along an undetermined direction moves together: +-1
        for j in range(len(names)):
            along = undetermined[i] * undetermined[j]
            if i != j and np.any(np.abs(along) > 1e-9):
                correlation[i, j] = float(np.sign(along[np.argmax(np.abs(along))]))
    np.fill_diagonal(correlation, 1.0)
    pairs = [(names[i], names[j], float(correlation[i, j])) for i in range(len(names)) for j in range(i + 1, len(names))
             if not abs(correlation[i, j]) < IDENTIFIABLE_CORRELATION]
    unidentified = {n for pair in pairs for n in pair[:2]}
    fitted = [FittedParameter(name, PARAMETERS[name][1], start[name], float(values[i]), float(errors[i]),
                              bounds[name], name not in unidentified) for i, name in enumerate(names)]
    calibrated = _with(study, dict(zip(names, values)))
    combination = None
    if "E_MPa" in names and "thickness_mm" in names:
        combination = _combination(names, values, covariance, undetermined * scale[:, None])
    result = CalibrationResult(study=calibrated, original=study, measurement=measurement, parameters=fitted,
                               correlation=correlation, model_Nmm=model(solution.x), initial_model_Nmm=initial,
                               drive=drive, not_identifiable=pairs, combination=combination,
                               evaluations=count[0], status=solution.message)
    result.verdict = judge_fit(result)
    return result


def _covariance(jacobian: np.ndarray, variance: float, data_norm_Nmm: float) -> tuple[np.ndarray, np.ndarray]:
    """Covariance ``variance`` (J^T J)^-1 over the directions the data determine, and the
    directions they do not (columns, unit length): singular values of J (torque per relative change
    of the parameters) below :data:`RANK_TOLERANCE` of the largest or of the data's norm (a model
    whose torque at the measured angles does not move, such as every angle at 0)."""
    _, singular, rows = np.linalg.svd(jacobian, full_matrices=True)
    singular = np.concatenate((singular, np.zeros(len(rows) - len(singular))))
    determined = singular > RANK_TOLERANCE * max(singular[0], data_norm_Nmm)
    basis = rows[determined].T
    covariance = variance * (basis / singular[determined] ** 2) @ basis.T
    return covariance, rows[~determined].T


@dataclass(frozen=True)
class FitVerdict:
    """Whether a calibration can be used: ``reasons`` why not (empty: it can), the data's scatter
    (N*mm, None when too few points tell it) and, for a refused fit, the slip of the rig log the data
    fit with (``slip``: what it means, ``slip_factor``: the torque factor or angle conversion,
    ``slip_residual_fraction``: the residual of the corrected data, a fraction of their peak,
    ``slip_E_MPa``: the E of the study that fits them)."""

    reasons: tuple[str, ...]
    scatter_Nmm: float | None
    slip: str | None = None
    slip_factor: float | None = None
    slip_residual_fraction: float | None = None
    slip_E_MPa: float | None = None

    @property
    def passed(self) -> bool:
        return not self.reasons

    def summary(self) -> str:
        """One line: why the fit is refused and, when found, the likely slip."""
        if self.passed:
            return "the fit is accepted"
        text = "; ".join(self.reasons)
        if self.slip:
            text = (f"{self.slip}: so corrected, the data fit the study within {100 * self.slip_residual_fraction:.2g} % "
                    f"of their peak torque at E_MPa = {self.slip_E_MPa:.4g}; as logged, {text}")
        return text

    def to_dict(self) -> dict:
        return {"passed": self.passed, "reasons": list(self.reasons), "scatter_Nmm": self.scatter_Nmm,
                "slip": self.slip, "slip_factor": self.slip_factor,
                "slip_residual_fraction": self.slip_residual_fraction, "slip_E_MPa": self.slip_E_MPa}


def judge_fit(result: CalibrationResult) -> FitVerdict:
    """The goodness-of-fit gate of a calibration (see the module docstring)."""
    m = result.measurement
    scatter = data_scatter_Nmm(m)
    reasons = [f"{p.name} is not determined by the data (infinite uncertainty)"
               + (f": every point is at {math.degrees(m.angle_rad[0]):+.3g} deg" if np.ptp(m.angle_rad) == 0 else "")
               for p in result.parameters if not p.determined]
    if result.combination and result.combination.get("exponent") is not None and reasons:
        reasons = [f"E_MPa and thickness_mm are not determined separately (infinite uncertainty; the data pin down "
                   f"only {result.combination['expression']}): fix one and fit the other"]
    for p in result.parameters:
        if p.at_bound and p.determined:
            edge = p.bounds[0] if np.isclose(p.value, p.bounds[0], rtol=1e-6, atol=1e-12) else p.bounds[1]
            reasons.append(f"{p.name} ran to its search bound {edge:.4g} {p.unit} (the study has {p.initial:.4g})")
    misfit = _misfit(result.residual_rms_Nmm, m.peak_torque_Nmm, scatter)
    if misfit:
        reasons.append(misfit)
    initial = result.initial_model_Nmm
    scale = float(initial @ result.model_Nmm) / float(initial @ initial) if initial @ initial > 0 else 1.0
    implausible = not 1 / PLAUSIBLE_SCALE <= scale <= PLAUSIBLE_SCALE
    if not reasons and not implausible:
        return FitVerdict((), scatter)
    if misfit or implausible or any(p.at_bound for p in result.parameters):
        slip = _slip(result, scatter)
        if not reasons:  # a good fit at an implausible scale: refused only when a slip explains it
            if slip[0] is None or not 1 / PLAUSIBLE_SCALE <= slip[3] / result.original.material.E_MPa <= PLAUSIBLE_SCALE:
                return FitVerdict((), scatter)
            reasons.append(f"the calibration scales the study's torque by {scale:.3g} "
                           f"({', '.join(f'{p.name} {p.initial:.4g} -> {p.value:.4g} {p.unit}' for p in result.parameters)})")
        return FitVerdict(tuple(reasons), scatter, *slip)
    return FitVerdict(tuple(reasons), scatter)


def _misfit(residual_Nmm: float, peak_Nmm: float, scatter_Nmm: float | None) -> str | None:
    """Why a residual RMS refuses a fit (None: it does not)."""
    fraction = residual_Nmm / peak_Nmm
    if fraction > RESIDUAL_PEAK_LIMIT:
        return (f"the calibrated model misses the data by {100 * fraction:.3g} % of the peak torque (residual RMS "
                f"{residual_Nmm:.4g} N*mm; at most {100 * RESIDUAL_PEAK_LIMIT:g} % is accepted)")
    if scatter_Nmm is not None and fraction > RESIDUAL_FLOOR and residual_Nmm > RESIDUAL_SCATTER_FACTOR * scatter_Nmm:
        return (f"the data's curve has a shape the study's spring cannot make: residual RMS {residual_Nmm:.4g} N*mm "
                f"({100 * fraction:.3g} % of the peak) is {residual_Nmm / scatter_Nmm:.3g} times the data's own "
                f"scatter {scatter_Nmm:.3g} N*mm")
    return None


def _slip(result: CalibrationResult, scatter: float | None):
    """(what, factor, residual fraction, E) of the rig-log slip whose correction the uncalibrated
    model fits within the gate with the torque scaled by a gain inside E's search bounds (the torque
    is proportional to E); of those that fit, the one whose E is nearest the study's (a power of ten
    in the torque is otherwise a power of ten in E); Nones when no slip fits. Torque slips use the model at the
    measured samples; radians under angle_deg (static data) the static curve at the corrected angles."""
    m = result.measurement
    candidates = [(None, 1.0, result.initial_model_Nmm, m.torque_Nmm)]  # as logged: no slip if it fits
    candidates += [(what, factor, result.initial_model_Nmm, factor * m.torque_Nmm)
                   for factor, what in TORQUE_SLIPS.items()]
    if not m.dynamic:
        low, high = result.original.analysis.min_angle_rad, result.original.analysis.max_angle_rad
        angle = np.degrees(m.angle_rad)  # the logged numbers were radians
        if np.ptp(angle) > 0 and angle.min() >= low - RANGE_TOLERANCE_RAD and angle.max() <= high + RANGE_TOLERANCE_RAD:
            candidates.append(("the angle looks logged in rad under an angle_deg header", math.degrees(1.0),
                               static_model(result.original)(angle), m.torque_Nmm))
    best, distance = (None, None, None, None), math.inf
    for what, factor, model, torque in candidates:
        size = float(model @ model)
        if not size > 0:
            continue
        gain = float(model @ torque) / size  # E factor that fits the corrected data best
        if not E_BOUND_FACTORS[0] < gain < E_BOUND_FACTORS[1]:
            continue
        residual = float(np.sqrt(np.mean((gain * model - torque) ** 2)))
        peak = float(np.max(np.abs(torque)))
        corrected_scatter = None if scatter is None else scatter * (1 if what and "angle" in what else abs(factor))
        if _misfit(residual, peak, corrected_scatter) is None and abs(math.log(gain)) < distance:
            best, distance = (what, factor, residual / peak, gain * result.original.material.E_MPa), abs(math.log(gain))
    return best if best[0] is not None else (None, None, None, None)


class _Failed(Exception):
    def __init__(self, values, error):
        super().__init__(str(error))
        self.values, self.error = values, error


def _combination(names, values, covariance, undetermined) -> dict:
    """E*H^n pinned by the data: n from the direction along which the fit is least determined
    (one the data do not determine at all, else the largest eigenvector of the covariance of
    ln E, ln H), its value and relative error."""
    i, j = names.index("E_MPa"), names.index("thickness_mm")
    block = covariance[np.ix_((i, j), (i, j))] / np.outer(values[[i, j]], values[[i, j]])
    loose = undetermined[[i, j]] / values[[i, j], None]  # the undetermined directions in ln E, ln H
    loose = loose[:, np.linalg.norm(loose, axis=0) > 1e-12]
    if loose.shape[1] > 1:
        return {"expression": "E_MPa * thickness_mm^n", "exponent": None, "value": None,
                "relative_standard_error": None}  # nothing of the pair is determined
    if loose.shape[1] == 1:
        sloppy = loose[:, 0] / np.linalg.norm(loose[:, 0])
    else:
        sloppy = np.linalg.eigh(block)[1][:, -1]
    if not abs(sloppy[1]) > 1e-12:  # the thickness is the determined one: E alone is loose
        return {"expression": "thickness_mm", "exponent": None, "value": float(values[j]),
                "relative_standard_error": _finite(math.sqrt(block[1, 1]))}
    exponent = float(-sloppy[0] / sloppy[1])
    gradient = np.array([1.0, exponent])
    relative = float(math.sqrt(max(gradient @ block @ gradient, 0.0)))
    return {"expression": f"E_MPa * thickness_mm^{exponent:.3g}", "exponent": exponent,
            "value": float(values[i] * values[j] ** exponent), "relative_standard_error": _finite(relative)}


def _check_request(study, measurement: Measurement, names):
    source = measurement.source
    for name in names:
        if name not in PARAMETERS:
            raise StudyError(f"--parameters: unknown parameter {name!r} (known: {', '.join(PARAMETERS)})")
    if len(set(names)) != len(names):
        raise StudyError(f"--parameters: a parameter is named twice in {','.join(names)}")
    if not names:
        raise StudyError("--parameters: name at least one parameter")
    if "retardation_time_s" in names and not measurement.dynamic:
        raise StudyError(f"{source}: retardation_time_s needs a dynamic run (a time_s column with the rig's "
                         "sinusoidal motion); static data determine E_MPa and thickness_mm only")
    if measurement.points <= len(names):
        raise StudyError(f"{source}: {measurement.points} points for {len(names)} parameter(s) ({', '.join(names)}): "
                         "need more points than parameters")
    low, high = study.analysis.min_angle_rad, study.analysis.max_angle_rad
    outside = np.flatnonzero((measurement.angle_rad < low - RANGE_TOLERANCE_RAD)
                             | (measurement.angle_rad > high + RANGE_TOLERANCE_RAD))
    if len(outside):
        k = int(outside[0])
        raise StudyError(f"{source}: angle {math.degrees(measurement.angle_rad[k]):.6g} deg (data row {k + 1}) lies "
                         f"outside the study's analysis range {math.degrees(low):g} .. {math.degrees(high):g} deg "
                         "(widen [analysis] min_angle_deg / max_angle_deg)")
    if not measurement.peak_torque_Nmm > 0:
        raise StudyError(f"{source}: every torque is zero: nothing to calibrate against")


def _start(study, name: str) -> float:
    if name == "retardation_time_s":
        return study.material.retardation_time_s or RETARDATION_START_S
    return float(study.value(PARAMETERS[name][0]))


def _bounds(study, name: str, start: float) -> tuple[float, float]:
    if name == "E_MPa":
        return start * E_BOUND_FACTORS[0], start * E_BOUND_FACTORS[1]
    if name == "retardation_time_s":
        return RETARDATION_BOUNDS_S[0], max(RETARDATION_BOUNDS_S[1], 10 * start)
    low, high = start * THICKNESS_BOUND_FACTORS[0], start * THICKNESS_BOUND_FACTORS[1]
    return _valid_edge(study, start, max(low, study.cte.print_limits.min_wall_mm)), _valid_edge(study, start, high)


def _valid_edge(study, valid: float, target: float) -> float:
    """The thickness nearest ``target`` on the way from ``valid`` that still gives a valid design
    (bisection to 1e-4 of the value)."""
    def ok(h):
        try:
            study.replace_cte(thickness_mm=h)
        except CtedesignError:
            return False
        return True

    if ok(target):
        return target
    good, bad = valid, target
    while abs(bad - good) > 1e-4 * valid:
        middle = 0.5 * (good + bad)
        good, bad = (middle, bad) if ok(middle) else (good, middle)
    return good


def _finite(value):
    return float(value) if value is not None and math.isfinite(value) else None


# --------------------------------------------------------------------------------- output
def calibrated_toml(result: CalibrationResult, comment: str = "") -> str:
    """The calibrated study's TOML: the source text (comments kept) with the fitted [cte] and
    [material] values written in (see :func:`ctedesign.study.cte.study_to_toml`)."""
    import tomlkit

    from ..study.cte import study_to_toml

    document = tomlkit.parse(study_to_toml(result.study, comment))
    for parameter in result.parameters:
        table, key = PARAMETERS[parameter.name][0].split(".")
        item = tomlkit.item(parameter.value)
        item.comment(f"calibrated: {parameter.initial:.6g} -> {parameter.value:.6g} +- "
                     f"{parameter.standard_error:.3g} {parameter.unit}"
                     + ("" if parameter.identifiable else " (not identifiable: see the correlation)"))
        document[table][key] = item
    return tomlkit.dumps(document)


# --------------------------------------------------------------------------------- measured springs
def measured_characteristic(measurement: Measurement, curve, direction: int | None = None):
    """The measured spring as a :class:`~ctedesign.elbow.joint.CTECharacteristic`: a degree
    :data:`MEASURED_DEGREE` polynomial in the angle through the measured torque (with a constant
    for a load-cell offset and, for a dynamic run, viscous terms rate * (b0 + b1 angle + b2 angle^2)
    that take the loop's damping out), torque and stiffness from it; the stress, which the rig does not measure, from
    the simulated ``curve``. ``direction``: working direction (default the curve's stiffening one)."""
    from ..mechanics.fitting import stiffening_direction
    from ..elbow.joint import CTECharacteristic

    direction = stiffening_direction(curve) if direction is None else direction
    polynomial = measured_polynomial(measurement)
    slope = polynomial.deriv()
    simulated = CTECharacteristic.from_curve(curve, direction)
    ends = sorted(direction * np.array([measurement.angle_rad.min(), measurement.angle_rad.max()]))
    low, high = max(ends[0], simulated.range_rad[0]), min(ends[1], simulated.range_rad[1])
    if not low < high:
        raise StudyError(f"{measurement.source}: the measured angles do not overlap the simulated range")
    offset = polynomial(0.0)
    return CTECharacteristic(torque=lambda e: direction * (polynomial(direction * np.asarray(e)) - offset),
                             stiffness=lambda e: slope(direction * np.asarray(e)), stress=simulated.stress,
                             range_rad=(float(low), float(high)),
                             source=f"measured springs: degree-{MEASURED_DEGREE} fit of {Path(measurement.source).name}, "
                                    "stress from the model")


def measured_polynomial(measurement: Measurement) -> np.polynomial.Polynomial:
    """Elastic part of the measured torque (N*mm) as a polynomial in the angle (rad), see
    :func:`measured_characteristic`."""
    matrix = _smooth_columns(measurement)
    if measurement.points <= matrix.shape[1]:
        raise StudyError(f"{measurement.source}: {measurement.points} points are too few for the measured curve "
                         f"(a degree-{MEASURED_DEGREE} fit needs more than {matrix.shape[1]})")
    solution = _smooth_fit(matrix, measurement.torque_Nmm)[0]
    return np.polynomial.Polynomial(solution[:MEASURED_DEGREE + 1])


def data_scatter_Nmm(measurement: Measurement) -> float | None:
    """The data's own scatter (N*mm): RMS deviation from the smooth curve of :func:`measured_polynomial`
    (for a loop with its viscous terms), with the degrees of freedom it leaves; None when the points
    are too few to tell (at most twice the curve's coefficients)."""
    matrix = _smooth_columns(measurement)
    solution, rank = _smooth_fit(matrix, measurement.torque_Nmm)
    if measurement.points <= 2 * rank:
        return None
    deviation = measurement.torque_Nmm - matrix @ solution
    return float(math.sqrt(np.sum(deviation**2) / (measurement.points - rank)))


def _smooth_columns(measurement: Measurement) -> np.ndarray:
    """Columns angle^k (k <= MEASURED_DEGREE) and, for a loop, rate * angle^k (k <= VISCOUS_DEGREE)."""
    angle = measurement.angle_rad
    columns = [angle**k for k in range(MEASURED_DEGREE + 1)]
    if measurement.dynamic:  # Kelvin-Voigt: viscous torque ~ tau_d k(angle) rate, k varying with the angle
        rate = measurement.sine().rate_rad_per_s(measurement.time_s)
        columns += [rate * angle**k for k in range(VISCOUS_DEGREE + 1)]
    return np.column_stack(columns)


def _smooth_fit(matrix: np.ndarray, torque: np.ndarray) -> tuple[np.ndarray, int]:
    """Least-squares coefficients of ``matrix``'s columns (scaled for conditioning) and their rank."""
    scale = np.abs(matrix).max(axis=0)
    scale[scale == 0] = 1.0
    solution, _, rank, _ = np.linalg.lstsq(matrix / scale, torque, rcond=None)
    return solution / scale, int(rank)


@dataclass
class MeasuredComparison:
    """The measured spring beside the model: torque differences at the measured angles and the
    joint stiffness range the measured springs give (``validation``, when the study has requirements)."""

    measurement: Measurement
    model_minus_measured_rms_Nmm: float
    characteristic: object
    unloaded_stiffness_range_Nmm_per_rad: tuple[float, float]
    validation: object | None

    @property
    def fraction_of_peak(self) -> float:
        return self.model_minus_measured_rms_Nmm / self.measurement.peak_torque_Nmm

    def to_dict(self) -> dict:
        m = self.measurement
        reachable = self.validation.reachable_stiffness_Nmm_per_rad if self.validation else None
        return {"measurement": m.source, "kind": "dynamic" if m.dynamic else "static", "points": m.points,
                "angle_range_deg": [math.degrees(m.angle_rad.min()), math.degrees(m.angle_rad.max())],
                "peak_torque_Nmm": m.peak_torque_Nmm,
                "model_minus_measured_rms_Nmm": self.model_minus_measured_rms_Nmm,
                "model_minus_measured_fraction_of_peak": self.fraction_of_peak,
                "unloaded_stiffness_range_Nmm_per_rad": list(self.unloaded_stiffness_range_Nmm_per_rad),
                "reachable_stiffness_Nmm_per_rad": None if reachable is None else list(reachable),
                "validation": None if self.validation is None else self.validation.to_dict()}


def compare_measured(study, curve, measurement: Measurement, direction: int | None = None) -> MeasuredComparison:
    """The model's ``curve`` against the measured spring (static data as measured, a loop through its
    elastic part) and the joint of two measured springs, checked like ``validate`` checks the model."""
    from ..elbow.joint import PRELOAD_GRID_POINTS
    from ..elbow.validation import validate_joint

    characteristic = measured_characteristic(measurement, curve, direction)
    angle = measurement.angle_rad
    low, high = study.analysis.min_angle_rad, study.analysis.max_angle_rad
    inside = (angle >= low - RANGE_TOLERANCE_RAD) & (angle <= high + RANGE_TOLERANCE_RAD)
    if not np.any(inside):
        raise StudyError(f"{measurement.source}: no measured angle inside the study's analysis range")
    measured = measured_polynomial(measurement)(angle) if measurement.dynamic else measurement.torque_Nmm
    model = CubicSpline(curve.angle_rad, curve.torque_Nmm)(angle[inside])
    rms = float(np.sqrt(np.mean((model - measured[inside]) ** 2)))
    grid = np.linspace(*characteristic.range_rad, PRELOAD_GRID_POINTS)
    stiffness = 2.0 * characteristic.stiffness(grid)
    validation = (validate_joint(characteristic, study.material, study.requirements)
                  if study.requirements is not None else None)
    return MeasuredComparison(measurement, rms, characteristic, (float(stiffness.min()), float(stiffness.max())),
                              validation)


# --------------------------------------------------------------------------------- joint range (Table 1)
#: the measured joint stiffness range of seed 000 Table 1 (N*mm/rad)
TABLE1_STIFFNESS_RANGE_NMM_PER_RAD = (2417.0, 15830.0)
#: the CTE curve of a joint check is simulated out to +-this (deg): wide enough that the motors,
#: not the simulated range, bound the preload of a soft spring
JOINT_SPAN_DEG = 60.0
#: E factors and thickness points scanned for a single-parameter calibration of the joint range
JOINT_E_FACTORS = tuple(np.geomspace(0.1, 2.0, 25))
JOINT_THICKNESS_POINTS = 13


@dataclass(frozen=True)
class JointReach:
    """Unloaded joint stiffness k = 2 psi'(sigma) over the symmetric preloads sigma the motors can set
    (|psi(sigma)| <= motor limit; with ``stress_limited`` also peak stress <= limit); N*mm/rad, deg."""

    values: dict
    low_Nmm_per_rad: float
    high_Nmm_per_rad: float
    preload_deg: tuple[float, float]
    span_deg: tuple[float, float]
    stress_limited: bool

    @property
    def ratio(self) -> float:
        return self.high_Nmm_per_rad / self.low_Nmm_per_rad

    def to_dict(self) -> dict:
        """Plain values; None where no preload is allowed."""
        return {"values": self.values,
                "stiffness_Nmm_per_rad": [_finite(self.low_Nmm_per_rad), _finite(self.high_Nmm_per_rad)],
                "ratio": _finite(self.ratio), "preload_deg": [_finite(v) for v in self.preload_deg],
                "simulated_span_deg": list(self.span_deg), "stress_limited": self.stress_limited}


def motor_limit_Nmm(study) -> tuple[float, str]:
    """Torque one motor can hold on its CTE (N*mm): the [elbow] motors through their gears, else
    requirements.motor_torque_limit_Nmm."""
    if study.elbow is not None:
        return study.elbow.motor_torque_limit_Nmm, "[elbow] motor rated torque x gear ratio x efficiency"
    if study.requirements is not None and study.requirements.motor_torque_limit_Nmm is not None:
        return study.requirements.motor_torque_limit_Nmm, "requirements.motor_torque_limit_Nmm"
    raise StudyError("the joint check needs the motors' torque: an [elbow] table or "
                     "requirements.motor_torque_limit_Nmm")


def joint_reach(study, values: dict | None = None, span_deg: float = JOINT_SPAN_DEG,
                limit_Nmm: float | None = None) -> tuple[JointReach, JointReach]:
    """(motors only, motors and stress limit) reach of the joint of two CTEs of ``study`` with the
    calibration ``values`` (parameter name -> value) applied; the curve is simulated to +-``span_deg``.
    ``limit_Nmm``: the motor torque limit (default :func:`motor_limit_Nmm`; ``math.inf``: none)."""
    from ..elbow.joint import PRELOAD_GRID_POINTS, CTECharacteristic

    values = dict(values or {})
    candidate = _with(study, values).replace_analysis(max_angle_rad=math.radians(span_deg),
                                                      min_angle_rad=-math.radians(span_deg))
    limit = motor_limit_Nmm(study)[0] if limit_Nmm is None else limit_Nmm
    factor = study.requirements.stress_safety_factor if study.requirements is not None else 1.0
    allowed_stress = candidate.material.stress_limit_MPa / factor
    curve = candidate.torque_curve()
    cte = CTECharacteristic.from_curve(curve)
    # the converged run around 0 only (a failed far end leaves the rest usable)
    preload = np.linspace(*cte.range_rad, 4 * PRELOAD_GRID_POINTS)
    stiffness = 2.0 * cte.stiffness(preload)
    motors = np.abs(cte.torque(preload)) <= limit
    out = []
    for stress_limited in (False, True):
        ok = motors & (cte.stress(preload) <= allowed_stress) if stress_limited else motors
        ok &= _contiguous_around_zero(ok, preload)
        if not np.any(ok):
            out.append(JointReach(values, math.nan, math.nan, (math.nan, math.nan),
                                  tuple(math.degrees(v) for v in cte.range_rad), stress_limited))
            continue
        out.append(JointReach(values, float(stiffness[ok].min()), float(stiffness[ok].max()),
                              (float(math.degrees(preload[ok].min())), float(math.degrees(preload[ok].max()))),
                              tuple(float(math.degrees(v)) for v in cte.range_rad), stress_limited))
    return out[0], out[1]


def _contiguous_around_zero(ok: np.ndarray, preload: np.ndarray) -> np.ndarray:
    """The run of allowed preloads that contains (or starts nearest) zero: a motor reaches a preload
    by turning through every smaller one."""
    zero = int(np.argmin(np.abs(preload)))
    keep = np.zeros_like(ok)
    if not ok[zero]:
        return keep
    low = zero
    while low > 0 and ok[low - 1]:
        low -= 1
    high = zero
    while high < len(ok) - 1 and ok[high + 1]:
        high += 1
    keep[low:high + 1] = True
    return keep


def table1_check(study, target=TABLE1_STIFFNESS_RANGE_NMM_PER_RAD, progress=None, e_factors=JOINT_E_FACTORS,
                 thickness_points: int = JOINT_THICKNESS_POINTS) -> dict:
    """Can a single calibration parameter bring the joint's reach to the measured ``target`` range?

    For E (scaled 0.1 to 2 times) and the thickness (its valid range), the reach over the preloads the
    motors can set, motors only and with the stress limit; the value that matches each end of the
    target and the other end there; the largest max/min ratio any value reaches against the target's."""
    limit, limit_source = motor_limit_Nmm(study)
    simulated = joint_reach(study)
    unlimited = joint_reach(study, limit_Nmm=math.inf)
    scans = {}
    h0 = study.cte.thickness_mm
    h_low, h_high = _bounds(study, "thickness_mm", h0)
    grids = {"E_MPa": [study.material.E_MPa * f for f in e_factors],
             "thickness_mm": list(np.linspace(h_low, h_high, thickness_points))}
    done = 0
    for name, grid in grids.items():
        rows = []
        for value in grid:
            rows.append(joint_reach(study, {name: float(value)}))
            done += 1
            if progress:
                progress(done)
        scans[name] = rows
    labels = ("motors only", "motors and stress limit")
    findings = {}
    for name, rows in scans.items():
        grid = grids[name]
        finding = {"scan": [{"value": float(v), **{label: r[i].to_dict() for i, label in enumerate(labels)}}
                            for v, r in zip(grid, rows)]}
        for i, label in enumerate(labels):
            reach = [r[i] for r in rows]
            finding[label] = {
                "largest_ratio": max((r.ratio for r in reach if math.isfinite(r.ratio)), default=None),
                "covers_target": [float(v) for v, r in zip(grid, reach)
                                  if r.low_Nmm_per_rad <= target[0] and r.high_Nmm_per_rad >= target[1]],
                "nearest_low_end": _nearest(grid, reach, "low_Nmm_per_rad", target[0]),
                "nearest_high_end": _nearest(grid, reach, "high_Nmm_per_rad", target[1]),
            }
        findings[name] = finding
    return {"target_Nmm_per_rad": list(target), "target_ratio": target[1] / target[0],
            "motor_limit_Nmm": limit, "motor_limit_source": limit_source, "span_deg": JOINT_SPAN_DEG,
            "study_values": {"E_MPa": study.material.E_MPa, "thickness_mm": h0},
            "simulated": {"motors only": simulated[0].to_dict(), "motors and stress limit": simulated[1].to_dict(),
                          "no motor limit": unlimited[0].to_dict()},
            "parameters": findings,
            "single_parameter_can": any(f[label]["covers_target"] for f in findings.values() for label in labels)}


def _nearest(grid, reach: list[JointReach], end: str, target: float) -> float | None:
    """The scanned value whose reach has its ``end`` nearest ``target`` (log distance)."""
    finite = [(v, r) for v, r in zip(grid, reach) if math.isfinite(getattr(r, end)) and getattr(r, end) > 0]
    if not finite:
        return None
    return float(min(finite, key=lambda item: abs(math.log(getattr(item[1], end) / target)))[0])
