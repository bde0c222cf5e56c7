"""Viscoelastic CTE dynamics: the torque-rotation hysteresis loop and its viscous coefficient b1.

The beam model of :mod:`.cte_statics` (same mesh, sections, root model) gets Kelvin-Voigt material damping
(bending tau_d EI, axial tau_d EA, shear tau_d kGA, see :class:`~ctedesign.materials.Material`) and mass,
and its hub is driven like the paper's rig (seed 000 Sect. 4.1): theta(t) = A w(t) sin(2 pi f t), the
envelope w rising smoothly from 0 to 1 over the first ``ramp_cycles`` cycles (a quintic smoothstep, so
the drive starts with zero velocity and acceleration). Exudyn's implicit generalized-alpha integrator
solves the dynamics; the hub torque is recovered from the hub clamp's Lagrange multipliers exactly as
in statics. The last cycle is the loop.

Identification (eq 10): in the working direction e (see :mod:`ctedesign.mechanics.fitting`) the CTE torque is
modelled as psi = a2 e^2 + a1 e + b1 de/dt (or a higher-degree elastic part) and fitted by linear least
squares over the loop. Over one cycle of a pure sine, de/dt is orthogonal to every power of e, so the
least-squares b1 equals the energy-equivalent one, W / integral (de/dt)^2 dt, where W is the energy the
drive puts in per cycle (the loop area). The identification reports both and the energy of the fitted
model over the simulated motion, which must match W.
"""

import math
from dataclasses import dataclass

import numpy as np

import exudyn as exu
from exudyn.itemInterface import SensorNode, SensorObject

from ..errors import DesignError, SolverError
from .fitting import stiffening_direction
from ..geometry.cte import CTEDesign
from ..materials import Material
from .beam_section import MAX_ELEMENTS, AnalysisSettings, BeamSection
from .cte_statics import BeamModel, hub_torque_Nmm

exu.config.printToConsole = False

#: generalized-alpha spectral radius at infinite frequency: damps the (unresolved) axial and shear
#: beam modes; the 1 Hz drive is far below them, so the numerical dissipation of the loop is small
#: (the zero-damping test bounds it)
SPECTRAL_RADIUS = 0.8
#: most time steps of one hysteresis run (ramp and cycles)
MAX_TIME_STEPS = 100_000
#: largest drive amplitude (rad): half a turn each way, far beyond any spring's range (15 deg in the paper)
MAX_AMPLITUDE_RAD = math.pi
NEWTON_RELATIVE_TOLERANCE = 1e-8
#: Exudyn 1.13.6 reports a CoordinateConstraint's force (Lagrange multiplier) after SolveDynamic with
#: the opposite sign to the one after SolveStatic, which the statics' torque formula is pinned to;
#: pinned here by tests/test_cte_dynamics.py (undamped loop = static curve)
DYNAMIC_MULTIPLIER_SIGN = -1.0


@dataclass(frozen=True)
class HysteresisSettings:
    """The sinusoidal drive of the test rig and the discretisation.

    Attributes:
        amplitude_rad: drive amplitude A (rad), > 0; the paper's rig: 15 deg.
        frequency_Hz: drive frequency f (Hz), > 0; the rig: 1 Hz.
        ramp_cycles: cycles over which the amplitude rises smoothly from 0 (>= 1).
        cycles: full-amplitude cycles after the ramp (>= 1); the last one is the loop.
        steps_per_cycle: time steps per cycle (>= 40).
        elements: beam elements along the centre line (>= 2).
        bend_refinement_mm: mesh grading as in :class:`~.beam_section.AnalysisSettings` (mm/rad).
    """

    amplitude_rad: float = math.radians(15.0)
    frequency_Hz: float = 1.0
    ramp_cycles: int = 1
    cycles: int = 1
    steps_per_cycle: int = 200
    elements: int = 40
    bend_refinement_mm: float = 6.0

    def __post_init__(self):
        for name, unit in (("amplitude_rad", "rad"), ("frequency_Hz", "Hz")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise DesignError(f"hysteresis.{name} must be positive, got {value} {unit}")
        if self.amplitude_rad > MAX_AMPLITUDE_RAD:
            raise DesignError(f"hysteresis.amplitude is {math.degrees(self.amplitude_rad):.4g} deg, more than half a turn "
                              f"(at most {math.degrees(MAX_AMPLITUDE_RAD):g} deg)")
        for name, low in (("ramp_cycles", 1), ("cycles", 1), ("steps_per_cycle", 40), ("elements", 2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise DesignError(f"hysteresis.{name} must be a whole number >= {low}, got {value!r}")
        if self.elements > MAX_ELEMENTS:
            raise DesignError(f"hysteresis.elements must be at most {MAX_ELEMENTS}, got {self.elements}")
        steps = self.steps_per_cycle * (self.ramp_cycles + self.cycles)
        if steps > MAX_TIME_STEPS:
            raise DesignError(f"hysteresis: steps_per_cycle x (ramp_cycles + cycles) = {steps} time steps, "
                              f"at most {MAX_TIME_STEPS}")
        if not (math.isfinite(self.bend_refinement_mm) and self.bend_refinement_mm >= 0):
            raise DesignError(f"hysteresis.bend_refinement_mm must be >= 0, got {self.bend_refinement_mm} mm")

    @property
    def duration_s(self) -> float:
        return (self.ramp_cycles + self.cycles) / self.frequency_Hz

    def drive(self, t):
        """Hub angle (rad) and its rate (rad/s) at time t (s)."""
        omega = 2.0 * math.pi * self.frequency_Hz
        ramp = self.ramp_cycles / self.frequency_Hz
        x = min(max(t / ramp, 0.0), 1.0)
        w = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
        dw = 30.0 * x * x * (1.0 - x) ** 2 / ramp if x < 1.0 else 0.0
        sine, cosine = math.sin(omega * t), math.cos(omega * t)
        return (self.amplitude_rad * w * sine,
                self.amplitude_rad * (dw * sine + w * omega * cosine))


@dataclass
class HysteresisLoop:
    """Time histories of the whole run and the last-cycle loop, hub coordinates (theta > 0
    counter-clockwise) and, for the controllers, the working direction ``direction`` (e = direction *
    theta, psi = direction * torque)."""

    time_s: np.ndarray
    angle_rad: np.ndarray
    rate_rad_per_s: np.ndarray
    torque_Nmm: np.ndarray
    loop: slice
    settings: HysteresisSettings
    retardation_time_s: float
    direction: int
    material: str

    @property
    def dissipated_energy_Nmm(self) -> float:
        """Energy the drive puts into the spring over the loop cycle, the loop area (N*mm)."""
        return float(_cycle_integral(self.torque_Nmm[self.loop], self.angle_rad[self.loop]))

    def to_dict(self) -> dict:
        loop = self.loop
        return {
            "material": self.material,
            "retardation_time_s": self.retardation_time_s,
            "amplitude_deg": math.degrees(self.settings.amplitude_rad),
            "frequency_Hz": self.settings.frequency_Hz,
            "elements": self.settings.elements,
            "steps_per_cycle": self.settings.steps_per_cycle,
            "direction": "clockwise" if self.direction < 0 else "counterclockwise",
            "dissipated_energy_Nmm": self.dissipated_energy_Nmm,
            "loop": {
                "time_s": self.time_s[loop].tolist(),
                "angle_rad": self.angle_rad[loop].tolist(),
                "rate_rad_per_s": self.rate_rad_per_s[loop].tolist(),
                "torque_Nmm": self.torque_Nmm[loop].tolist(),
            },
        }


def _cycle_integral(torque, angle) -> float:
    """Closed trapezoidal integral of torque d(angle) over samples of one full cycle."""
    closed_t = np.append(torque, torque[0])
    closed_a = np.append(angle, angle[0])
    return float(np.sum(0.5 * (closed_t[1:] + closed_t[:-1]) * np.diff(closed_a)))


def simulate_hysteresis(design: CTEDesign, material: Material, settings: HysteresisSettings | None = None,
                        direction: int | None = None, root_model: str = "rigid", root_zones=None,
                        root_fillet_mm: float = 0.0, stress_model: str = "curved_beam",
                        section_model: str = "plane_stress") -> HysteresisLoop:
    """Drive the damped CTE sinusoidally in Exudyn and record the hub torque of the whole spring.

    ``direction`` is the working direction for :func:`identify_damping` (default: the stiffening one,
    from a quick static curve). ``root_model``, ``root_zones`` (the continuum models' zones),
    ``root_fillet_mm``, ``stress_model`` and ``section_model`` (see
    :attr:`AnalysisSettings.effective_section_model`) hold the beam's ends and give its sections as
    the statics does, so the loop's elastic part is the static curve's spring; the root material damps as the beam's does (its
    stiffness times the retardation time). Raises :class:`SolverError` when the time integration fails.
    """
    settings = settings or HysteresisSettings()
    if direction is None:
        from .cte_statics import torque_curve

        probe = torque_curve(design, material, AnalysisSettings(
            max_angle_rad=settings.amplitude_rad, step_rad=settings.amplitude_rad / 3, elements=settings.elements,
            bend_refinement_mm=settings.bend_refinement_mm, root_model="rigid"))
        direction = stiffening_direction(probe)
    section = BeamSection.of(design, material)
    model = BeamModel(design, section, settings.elements, settings.bend_refinement_mm, stress_model,
                      root_fillet_mm, root_model, root_zones, section_model)
    mbs = model.mbs
    hub = model.reference_mm[0]

    def offsets(t):
        angle, rate = settings.drive(t)
        c, s = math.cos(angle), math.sin(angle)
        position = (c * hub[0] - s * hub[1] - hub[0], s * hub[0] + c * hub[1] - hub[1], angle)
        velocity = ((-s * hub[0] - c * hub[1]) * rate, (c * hub[0] - s * hub[1]) * rate, rate)
        return position, velocity

    drives = _root_drives(model, section.retardation_time_s, settings)
    sensors = []
    for coordinate, constraint in enumerate(drives):
        mbs.SetObjectParameter(constraint, "offsetUserFunction",
                               lambda mbs_, t, item, offset, i=coordinate: offsets(t)[0][i])
        mbs.SetObjectParameter(constraint, "offsetUserFunction_t",
                               lambda mbs_, t, item, offset, i=coordinate: offsets(t)[1][i])
        sensors.append(mbs.AddSensor(SensorObject(objectNumber=constraint, storeInternal=True,
                                                  writeToFile=False,
                                                  outputVariableType=exu.OutputVariableType.Force)))
    # the torque's lever arm, as in statics: where the beam's hub end is (the hub's place but for
    # a continuum hub zone's deformation)
    hub_end = mbs.AddSensor(SensorNode(nodeNumber=model.hub_end_node, storeInternal=True, writeToFile=False,
                                       outputVariableType=exu.OutputVariableType.Displacement))
    mbs.Assemble()

    steps = settings.steps_per_cycle * (settings.ramp_cycles + settings.cycles)
    simulation = exu.SimulationSettings()
    simulation.timeIntegration.endTime = settings.duration_s
    simulation.timeIntegration.numberOfSteps = steps
    simulation.timeIntegration.verboseMode = 0
    simulation.timeIntegration.generalizedAlpha.spectralRadius = SPECTRAL_RADIUS
    simulation.timeIntegration.newton.relativeTolerance = NEWTON_RELATIVE_TOLERANCE
    simulation.timeIntegration.newton.absoluteTolerance = 1e-10 * section.axial_stiffness_N
    simulation.solution.file.write = False
    simulation.solution.sensors.writePeriod = settings.duration_s / steps
    simulation.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    try:
        mbs.SolveDynamic(simulation, solverType=exu.DynamicSolverType.GeneralizedAlpha, storeSolver=False)
    except exu.SolverError as error:
        raise SolverError(f"hysteresis time integration failed: {error}") from None
    fx, fy, moment = (mbs.GetSensorStoredData(sensor) for sensor in sensors)
    time = fx[:, 0]
    if len(time) < steps or not np.all(np.isfinite(fx[:, 1])):
        raise SolverError(f"hysteresis time integration stopped at t = {time[-1] if len(time) else 0:.4g} s")
    drive = np.array([settings.drive(t) for t in time])
    angle, rate = drive[:, 0], drive[:, 1]
    hubs = hub + mbs.GetSensorStoredData(hub_end)[:, 1:3]
    torque = DYNAMIC_MULTIPLIER_SIGN * design.beams * hub_torque_Nmm(hubs.T, fx[:, 1], fy[:, 1], moment[:, 1])
    loop_start = int(np.searchsorted(time, settings.duration_s - 1.0 / settings.frequency_Hz - 1e-9))
    # the loop's samples cover one period exactly once: drop the end point that repeats the start
    loop = slice(loop_start, loop_start + settings.steps_per_cycle)
    return HysteresisLoop(time_s=time, angle_rad=angle, rate_rad_per_s=rate, torque_Nmm=torque, loop=loop,
                          settings=settings, retardation_time_s=section.retardation_time_s,
                          direction=direction, material=material.name)


def _root_drives(model: BeamModel, retardation_time_s: float, settings: HysteresisSettings) -> list[int]:
    """The three constraints (hub x, y, phi) that turn the hub, after giving the model's elastic
    root supports their Kelvin-Voigt damping (tau_d times their stiffness).

    Rigid clamps and continuum zones: the hub constraints themselves (the hub zone's stiffness turns
    with the hub before each step). Elastic roots: the hub's root spring is re-attached between the
    beam end and a driven coordinate, so that it and its damper act on the end's rotation relative
    to the hub's; that coordinate's constraint is the third drive."""
    mbs = model.mbs
    supports = model.root_supports
    if supports is None:
        return list(model.hub_constraints)
    hub_support, outer_support = supports
    if model.root_zones is not None:
        outer = model.root_zones[1].stiffness
        mbs.SetObjectParameter(outer_support, "dampingMatrix", retardation_time_s * outer)
        step = 1.0 / (settings.frequency_Hz * settings.steps_per_cycle)

        def turn_hub_zone(mbs_, t):
            stiffness = model.hub_zone_stiffness(settings.drive(t + step)[0])  # the step's end: where it solves
            mbs_.SetObjectParameter(hub_support, "stiffnessMatrix", stiffness)
            mbs_.SetObjectParameter(hub_support, "dampingMatrix", retardation_time_s * stiffness)
            return True

        turn_hub_zone(mbs, -step)
        mbs.SetPreStepUserFunction(turn_hub_zone)
        return list(model.hub_constraints)
    stiffness = model.root_stiffness_Nmm_per_rad
    for spring in supports:
        mbs.SetObjectParameter(spring, "damping", retardation_time_s * stiffness)
    ground, beam_end = mbs.GetObject(hub_support)["markerNumbers"]
    driven = mbs.AddNode({"nodeType": "GenericODE2", "numberOfODE2Coordinates": 1, "referenceCoordinates": [0.0],
                          "initialCoordinates": [0.0], "initialCoordinates_t": [0.0]})
    driven_marker = mbs.AddMarker({"markerType": "NodeCoordinate", "nodeNumber": driven, "coordinate": 0})
    mbs.SetObjectParameter(hub_support, "markerNumbers", [driven_marker, beam_end])
    mbs.SetObjectParameter(hub_support, "offset", 0.0)
    drive = mbs.AddObject({"objectType": "ConnectorCoordinate", "markerNumbers": [ground, driven_marker]})
    return [*model.hub_constraints[:2], drive]


@dataclass(frozen=True)
class DampingIdentification:
    """psi = sum_k c_k e^k + b1 de/dt fitted on a loop (working direction; N*mm, rad, s).

    Attributes:
        b1_Nmms_per_rad: least-squares viscous coefficient b1 of eq 10 (N*mm*s/rad).
        b1_energy_Nmms_per_rad: energy-equivalent b1 = W / integral (de/dt)^2 dt (N*mm*s/rad).
        elastic_coefficients: c_1..c_degree (N*mm/rad^k); for degree 2, (a1, a2) of eq 10.
        dissipated_energy_Nmm: W, the simulated loop's area (N*mm per cycle).
        model_energy_Nmm: energy per cycle of the fitted model along the simulated motion (N*mm).
        residual_rms_Nmm: RMS of the fit residual over the loop (N*mm).
        loss_factor: W / (pi * psi_amplitude * e_amplitude) with the elastic amplitudes (-).
    """

    b1_Nmms_per_rad: float
    b1_energy_Nmms_per_rad: float
    elastic_coefficients: tuple[float, ...]
    dissipated_energy_Nmm: float
    model_energy_Nmm: float
    residual_rms_Nmm: float
    loss_factor: float

    @property
    def energy_error(self) -> float:
        """Relative error of the fitted model's energy per cycle against the simulated loop's."""
        return abs(self.model_energy_Nmm - self.dissipated_energy_Nmm) / abs(self.dissipated_energy_Nmm)

    def to_dict(self) -> dict:
        out = {
            "b1_Nmms_per_rad": self.b1_Nmms_per_rad,
            "b1_energy_Nmms_per_rad": self.b1_energy_Nmms_per_rad,
            "elastic_coefficients_Nmm_per_radk": list(self.elastic_coefficients),
            "dissipated_energy_Nmm": self.dissipated_energy_Nmm,
            "model_energy_Nmm": self.model_energy_Nmm,
            "energy_error": self.energy_error,
            "residual_rms_Nmm": self.residual_rms_Nmm,
            "loss_factor": self.loss_factor,
        }
        if len(self.elastic_coefficients) == 2:
            out.update(a1_Nmm_per_rad=self.elastic_coefficients[0], a2_Nmm_per_rad2=self.elastic_coefficients[1])
        return out


def identify_damping(loop: HysteresisLoop, degree: int = 2) -> DampingIdentification:
    """Least-squares fit of eq 10 (elastic polynomial of ``degree`` plus b1 de/dt) on the loop."""
    if isinstance(degree, bool) or not isinstance(degree, int) or degree < 1:
        raise DesignError(f"identification degree must be a whole number >= 1, got {degree!r}")
    cycle = loop.loop
    e = loop.direction * loop.angle_rad[cycle]
    rate = loop.direction * loop.rate_rad_per_s[cycle]
    psi = loop.direction * loop.torque_Nmm[cycle]
    powers = np.arange(1, degree + 1)
    columns = np.column_stack([e[:, None] ** powers, rate])
    scale = np.abs(columns).max(axis=0)
    solution, *_ = np.linalg.lstsq(columns / scale, psi, rcond=None)
    solution = solution / scale
    elastic, b1 = solution[:-1], float(solution[-1])
    model = columns @ solution
    dissipated = _cycle_integral(psi, e)
    if not dissipated > 0:
        raise SolverError(f"the loop dissipates no energy ({dissipated:.3g} N*mm per cycle): no damping to identify")
    rate_square = float(np.sum(rate**2) / loop.settings.steps_per_cycle / loop.settings.frequency_Hz)
    elastic_part = columns[:, :-1] @ elastic
    loss = dissipated / (math.pi * 0.5 * np.ptp(elastic_part) * 0.5 * np.ptp(e))
    return DampingIdentification(
        b1_Nmms_per_rad=b1,
        b1_energy_Nmms_per_rad=dissipated / rate_square,
        elastic_coefficients=tuple(float(c) for c in elastic),
        dissipated_energy_Nmm=dissipated,
        model_energy_Nmm=_cycle_integral(model, e),
        residual_rms_Nmm=float(np.sqrt(np.mean((model - psi) ** 2))),
        loss_factor=float(loss),
    )
