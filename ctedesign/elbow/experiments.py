"""The Sect. 6 experiments of seed 000 on the simulated elbow: cases a, b, c, exact and wrong models.

Two experiments (Figs. 13-18): ``sine``, a sinusoidal position reference with step changes of the
stiffness reference during the motion; ``step``, smoothed position steps with the same stiffness
steps. Each runs for every requested case and model-error scenario; the plant is always the
simulated CTE curve plus the identified b1, the controller's model the quadratic fit with b1,
a2 and the link inertia scaled by the scenario's errors.
"""

import math
import re
from dataclasses import dataclass

from ..errors import StudyError
from .control import CASES, ElbowController, ElbowDevice, ElbowPlant, ElbowRun, SimulationSettings, simulate
from .linear import equal_bandwidth_pole
from .model import ModelParameters
from ..references import SmoothSine, SmoothSteps

EXPERIMENTS = ("sine", "step")
POLE_PLACEMENTS = ("equal_poles", "equal_bandwidth")


@dataclass(frozen=True)
class Uncertainty:
    """Relative errors of the controller's model (0.2 = +20 %) on b1, a2 and the link inertia J_q."""

    b1: float = 0.0
    a2: float = 0.0
    J_q: float = 0.0

    def __post_init__(self):
        for name in ("b1", "a2", "J_q"):
            if not -1.0 < getattr(self, name) < 10.0:
                raise StudyError(f"uncertainty {name} must lie in (-100 %, 1000 %), got {getattr(self, name):+.0%}")

    @property
    def label(self) -> str:
        if not (self.b1 or self.a2 or self.J_q):
            return "exact"
        if self.b1 == self.a2 == self.J_q:
            return f"all {self.b1:+.0%}"
        return " ".join(f"{n} {getattr(self, n):+.0%}" for n in ("b1", "a2", "J_q") if getattr(self, n))

    @classmethod
    def parse(cls, text: str) -> "Uncertainty":
        """``exact``, ``all=+20%`` or a comma list such as ``b1=+20%,a2=-20%,J_q=+20%``."""
        text = text.strip()
        if text == "exact":
            return cls()
        values = {}
        for part in text.split(","):
            match = re.fullmatch(r"\s*(b1|a2|J_q|all)\s*=\s*([-+]?\d+(?:\.\d*)?)\s*%\s*", part)
            if not match:
                raise StudyError(f"--uncertainty: cannot read {part!r} (write exact, all=+20% or "
                                 "b1=+20%,a2=-20%,J_q=+20%)")
            names = ("b1", "a2", "J_q") if match.group(1) == "all" else (match.group(1),)
            for name in names:
                values[name] = float(match.group(2)) / 100.0
        return cls(**values)


DEFAULT_UNCERTAINTIES = (Uncertainty(), Uncertainty(0.2, 0.2, 0.2), Uncertainty(-0.2, -0.2, -0.2))


@dataclass(frozen=True)
class ElbowControlSettings:
    """Controller and experiment settings (study table ``[elbow_control]``; rad, s, N*mm/rad).

    Poles: every pole of the position chain at -position_pole_rad_per_s, of the stiffness chain at
    -stiffness_pole_rad_per_s (eqs 41-42 and 63 by pole placement). ``pole_placement``
    "equal_poles" puts the position poles there whatever the chain's order; "equal_bandwidth"
    there for case b's order-3 chain and, for the order-4 chains of cases a and c, at the pole of
    the same -3 dB bandwidth (:func:`~.linear.equal_bandwidth_pole`, 1.172x further out).
    """

    position_pole_rad_per_s: float = 60.0
    stiffness_pole_rad_per_s: float = 40.0
    sample_rate_Hz: float | None = 1000.0
    step_s: float = 5e-4
    duration_s: float = 8.0
    sine_amplitude_rad: float = math.radians(30.0)
    sine_frequency_Hz: float = 0.5
    sine_ramp_s: float = 1.0
    position_steps_rad: tuple[tuple[float, float], ...] = (
        (1.0, math.radians(30.0)), (4.0, math.radians(-30.0)), (6.5, 0.0))
    stiffness_initial_Nmm_per_rad: float = 12000.0
    stiffness_steps_Nmm_per_rad: tuple[tuple[float, float], ...] = ((2.0, 14000.0), (5.0, 11000.0))
    transition_s: float = 0.5
    position_noise_rad: float = 0.0
    velocity_noise_rad_per_s: float = 0.0
    seed: int = 0
    pole_placement: str = "equal_poles"

    def __post_init__(self):
        if self.pole_placement not in POLE_PLACEMENTS:
            raise StudyError(f"elbow_control.pole_placement must be one of {', '.join(POLE_PLACEMENTS)}, "
                             f"got {self.pole_placement!r}")
        for name, unit in (("position_pole_rad_per_s", "rad/s"), ("stiffness_pole_rad_per_s", "rad/s"),
                           ("duration_s", "s"), ("sine_frequency_Hz", "Hz"), ("sine_ramp_s", "s"),
                           ("transition_s", "s"), ("stiffness_initial_Nmm_per_rad", "N*mm/rad")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise StudyError(f"elbow_control.{name} must be positive, got {value} {unit}")
        if any(not k > 0 for _, k in self.stiffness_steps_Nmm_per_rad):
            raise StudyError("elbow_control.stiffness_steps: every stiffness must be positive (N*mm/rad)")
        self.references("sine"), self.references("step")  # validates the step lists
        self.simulation()

    def position_pole_rad_per_s_of(self, case: str) -> float:
        """The repeated position pole of a case's chain (rad/s, positive: the pole is at minus it)."""
        if self.pole_placement == "equal_poles" or case == "b":
            return self.position_pole_rad_per_s
        return equal_bandwidth_pole(self.position_pole_rad_per_s, 4, 3)

    def simulation(self) -> SimulationSettings:
        return SimulationSettings(duration_s=self.duration_s, sample_rate_Hz=self.sample_rate_Hz, step_s=self.step_s,
                                  position_noise_rad=self.position_noise_rad,
                                  velocity_noise_rad_per_s=self.velocity_noise_rad_per_s, seed=self.seed)

    def references(self, experiment: str):
        """(position reference, stiffness reference) of an experiment."""
        stiffness = SmoothSteps(self.stiffness_initial_Nmm_per_rad, self.stiffness_steps_Nmm_per_rad, self.transition_s)
        if experiment == "sine":
            return SmoothSine(0.0, self.sine_amplitude_rad, self.sine_frequency_Hz, ramp_s=self.sine_ramp_s), stiffness
        if experiment == "step":
            return SmoothSteps(0.0, self.position_steps_rad, self.transition_s), stiffness
        raise StudyError(f"unknown experiment {experiment!r} (known: {', '.join(EXPERIMENTS)})")


@dataclass
class ElbowControlResult:
    """All runs of :func:`run_elbow_experiments` and the models they used."""

    runs: list[ElbowRun]
    model: ModelParameters
    plant: ElbowPlant
    settings: ElbowControlSettings
    setpoints: "StiffnessSetpoints | None" = None

    @property
    def warnings(self) -> list[str]:
        return self.setpoints.warnings if self.setpoints else []

    def table(self) -> list[dict]:
        return [{"experiment": r.experiment, "case": r.case, "model": r.label, **r.metrics()} for r in self.runs]


#: a setpoint whose stiffness the controller's quadratic model misses by more than this fraction is
#: reported (the stiffness loop then settles on the model's stiffness, not the spring's)
STIFFNESS_MODEL_TOLERANCE = 0.05


@dataclass(frozen=True)
class StiffnessSetpoints:
    """The stiffness setpoints of the experiments against the joint (N*mm/rad, N*mm, rad).

    Attributes:
        setpoints_Nmm_per_rad: every stiffness the references ask for (initial and steps).
        load_Nmm: the largest gravity torque the references' positions ask the joint to hold.
        reachable_Nmm_per_rad: (lowest, highest) joint stiffness of the simulated curve that holds
            every load from 0 to ``load_Nmm`` with both CTEs inside the curve's range.
        model_stiffness_Nmm_per_rad: per setpoint, the stiffness the spring has at the preload the
            controller's quadratic model picks for it, unloaded (k_d where the model is right);
            None where that preload lies outside the curve's range.
        fit_residual_rms_Nmm, fit_floor_active: the quadratic fit's RMS residual (N*mm) and whether
            its stiffness floor holds it up (None, False: not given).
    """

    setpoints_Nmm_per_rad: tuple[float, ...]
    load_Nmm: float
    reachable_Nmm_per_rad: tuple[float, float] | None
    model_stiffness_Nmm_per_rad: tuple[float | None, ...]
    fit_residual_rms_Nmm: float | None = None
    fit_floor_active: bool = False

    @property
    def unreachable(self) -> list[float]:
        lo, hi = self.reachable_Nmm_per_rad or (math.inf, -math.inf)
        return [k for k in self.setpoints_Nmm_per_rad if not lo <= k <= hi]

    @property
    def model_errors_Nmm_per_rad(self) -> list[float | None]:
        """Per setpoint, the spring's stiffness where the model puts it minus the setpoint."""
        return [None if k is None else k - d for k, d in zip(self.model_stiffness_Nmm_per_rad,
                                                            self.setpoints_Nmm_per_rad)]

    @property
    def reach_warning(self) -> str | None:
        """What the check says of setpoints outside the reachable range (None: all inside)."""
        if not self.unreachable:
            return None
        reach = ("no stiffness" if self.reachable_Nmm_per_rad is None else
                 "{:.0f}..{:.0f} N*mm/rad".format(*self.reachable_Nmm_per_rad))
        load = (f"under the references' gravity load up to {self.load_Nmm:.0f} N*mm" if self.load_Nmm > 0
                else "unloaded")
        return (f"stiffness setpoints {', '.join(f'{k:.0f}' for k in self.unreachable)} N*mm/rad lie outside "
                f"the joint's reachable range {reach} {load}")

    @property
    def model_warning(self) -> str | None:
        """What the check says of setpoints the quadratic model misplaces by over 5 % (None: none)."""
        missed = [(d, e) for d, e in zip(self.setpoints_Nmm_per_rad, self.model_errors_Nmm_per_rad)
                  if e is None or abs(e) > STIFFNESS_MODEL_TOLERANCE * d]
        if not missed:
            return None
        fit = ("" if self.fit_residual_rms_Nmm is None else
               f"; the quadratic fit misses the curve by {self.fit_residual_rms_Nmm:.0f} N*mm RMS"
               + (" and is held up by its stiffness floor" if self.fit_floor_active else ""))
        return ("the controller's quadratic model misplaces stiffness setpoints: at the preload it picks, the "
                "spring's stiffness is off by " + ", ".join(
                    f"(beyond the curve) for {d:.0f}" if e is None else f"{e:+.0f} for {d:.0f}" for d, e in missed)
                + " N*mm/rad, about where the stiffness loop settles" + fit)

    @property
    def warnings(self) -> list[str]:
        return [w for w in (self.reach_warning, self.model_warning) if w]

    def to_dict(self) -> dict:
        return {"setpoints_Nmm_per_rad": list(self.setpoints_Nmm_per_rad), "load_Nmm": self.load_Nmm,
                "reachable_Nmm_per_rad": list(self.reachable_Nmm_per_rad) if self.reachable_Nmm_per_rad else None,
                "model_stiffness_error_Nmm_per_rad": self.model_errors_Nmm_per_rad,
                "fit_residual_rms_Nmm": self.fit_residual_rms_Nmm, "fit_floor_active": self.fit_floor_active,
                "warnings": self.warnings}


def stiffness_setpoints(joint, model: ModelParameters, settings: ElbowControlSettings,
                        experiments=EXPERIMENTS, fit=None) -> StiffnessSetpoints:
    """The experiments' stiffness setpoints checked on ``joint`` (an
    :class:`~.joint.AntagonisticJoint` on the simulated curve) and against the controller's model
    (``fit``: the quadratic :class:`~ctedesign.mechanics.fitting.PolynomialFit` it came from)."""
    import numpy as np

    setpoints = (settings.stiffness_initial_Nmm_per_rad, *(k for _, k in settings.stiffness_steps_Nmm_per_rad))
    angles = [abs(settings.sine_amplitude_rad)] if "sine" in experiments else []
    if "step" in experiments:
        angles += [abs(a) for _, a in settings.position_steps_rad]
    load = model.gravity_torque_Nmm * max(math.sin(min(a, math.pi / 2)) for a in angles or [0.0])
    preloads = np.linspace(*joint.preload_range_rad(), 401)
    lows, highs = [], []
    for torque in np.linspace(0.0, load, 5) if load > 0 else [0.0]:
        table = joint.loaded_table(preloads, torque)
        held = np.array([s.stiffness_Nmm_per_rad for s in table.states() if s is not None])
        if not len(held):
            lows, highs = [math.inf], [-math.inf]
            break
        lows.append(held.min())
        highs.append(held.max())
    reach = (float(max(lows)), float(min(highs)))
    a1, a2 = model.a1_Nmm_per_rad, model.a2_Nmm_per_rad2
    lo, hi = joint.preload_range_rad()
    at_model_preload = []
    for k in setpoints:
        preload = (k / 2.0 - a1) / (2.0 * a2)  # the model's unloaded k = 2 (a1 + 2 a2 sigma)
        at_model_preload.append(float(joint.unloaded_stiffness_Nmm_per_rad(preload)) if lo <= preload <= hi else None)
    return StiffnessSetpoints(tuple(float(k) for k in setpoints), float(load),
                              reach if reach[0] <= reach[1] else None, tuple(at_model_preload),
                              None if fit is None else float(fit.residual_rms_Nmm),
                              bool(fit is not None and fit.floor_active))


def nominal_model(device: ElbowDevice, a1_Nmm_per_rad: float, a2_Nmm_per_rad2: float,
                  b1_Nmms_per_rad: float) -> ModelParameters:
    """The controller's model with the device's inertias and the identified CTE coefficients."""
    return ModelParameters(link_inertia_Nmms2=device.link_inertia_Nmms2, motor_inertia_Nmms2=device.motor_inertia_Nmms2,
                           link_damping_Nmms_per_rad=device.link_damping_Nmms_per_rad, b1_Nmms_per_rad=b1_Nmms_per_rad,
                           a1_Nmm_per_rad=a1_Nmm_per_rad, a2_Nmm_per_rad2=a2_Nmm_per_rad2,
                           gravity_torque_Nmm=device.gravity_torque_Nmm)


def device_plant(device: ElbowDevice, cte, b1_Nmms_per_rad: float) -> ElbowPlant:
    """The plant of the device with a CTE characteristic and its identified damping."""
    return ElbowPlant(cte=cte, b1_Nmms_per_rad=b1_Nmms_per_rad, link_inertia_Nmms2=device.link_inertia_Nmms2,
                      motor_inertia_Nmms2=device.motor_inertia_Nmms2,
                      link_damping_Nmms_per_rad=device.link_damping_Nmms_per_rad,
                      gravity_torque_Nmm=device.gravity_torque_Nmm,
                      motor_torque_limit_Nmm=device.motor_torque_limit_Nmm)


def run_elbow_experiments(plant: ElbowPlant, model: ModelParameters, settings: ElbowControlSettings,
                          cases=CASES, uncertainties=DEFAULT_UNCERTAINTIES, experiments=EXPERIMENTS,
                          progress=None) -> ElbowControlResult:
    """Every (experiment, uncertainty, case) run; ``progress(done, total)`` after each."""
    runs = []
    total = len(cases) * len(uncertainties) * len(experiments)
    for experiment in experiments:
        position, stiffness = settings.references(experiment)
        for uncertainty in uncertainties:
            wrong = model.perturbed(b1=uncertainty.b1, a2=uncertainty.a2, J_q=uncertainty.J_q)
            for case in cases:
                controller = ElbowController(case, wrong, -settings.position_pole_rad_per_s_of(case),
                                             -settings.stiffness_pole_rad_per_s)
                run = simulate(plant, controller, position, stiffness, settings.simulation())
                run.label, run.experiment = uncertainty.label, experiment
                runs.append(run)
                if progress:
                    progress(len(runs), total)
    return ElbowControlResult(runs=runs, model=model, plant=plant, settings=settings)
