"""Calibration: fit a study's material and geometry to a spring measured on the rig (seed 000 Sect. 4.1).

The rig data is a :class:`~ctedesign.spring.measurement.Measurement` (its CSV format is there).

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

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

from ..errors import CtedesignError, DesignError, SolverError, StudyError
from .measured import data_scatter_Nmm
from .measurement import RANGE_TOLERANCE_RAD, Measurement, SineDrive

#: what may be fitted: name -> (design path, unit)
PARAMETERS = {
    "E_MPa": ("material.E_MPa", "MPa"),
    "thickness_mm": ("cte.thickness_mm", "mm"),
    "retardation_time_s": ("material.retardation_time_s", "s"),
}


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

