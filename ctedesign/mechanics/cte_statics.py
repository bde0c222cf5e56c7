"""Large-deflection statics of the CTE with Exudyn geometrically exact 2D beams.

One beam is modelled (the N beams are identical up to a rotation and the rings are rigid, so the
spring torque is N times the beam torque). The centre line is split into straight Reissner
(Timoshenko) elements on ``NodeRigidBody2D`` nodes; with ``includeReferenceRotations=False`` and
zero node reference angles the polyline is stress-free in its reference state. The outer end is
clamped; the inner end is clamped to the hub, which turns by theta about the centre. Theta is
stepped from 0 outwards in each direction by continuation, halving the step when Newton fails.

Sign convention (DESIGN.md): theta > 0 turns the inner ring counter-clockwise seen from +z; the
torque is the one that must be applied to the inner ring to hold it there.

Section forces are recovered from statics, not from the one-point element quadrature: a beam without
distributed load carries a constant force resultant F, so the moment at a deformed node position x is
M(x) = M0 + (x - x0) x F from the hub reaction (F, M0). This is exact for the discrete model
(it reproduces the elements' own Gauss-point moments at their midpoints, see the tests) and gives the
peak stress at the nodes, where the clamped roots put it, instead of half an element inside.

The beam ends are clamped to the hub and the outer ring either rigidly or, by default (``[analysis]
root_model = "elastic"``), through a rotational spring for the compliance of the ring material
around the root (O'Donnell's closed form, see ROOT_STIFFNESS_FACTOR). With ``root_model =
"continuum"`` each ring with its root zones is the condensed plane-stress continuum of the printed
part (:mod:`.root_zone`; ``"continuum_3d"``: its 3D continuum through the width): the beam runs
between the two cut sections, each end held by its zone's 3 x 3 stiffness (an Exudyn ``GenericODE2``
between the end node and a node that turns with its ring), the hub torque is the moment about the
centre of the zone's force at the end node's position (the derivative of the total energy), and the
root stress is the zone's own peak.

The stress at a node is read from its section forces by one of two models (``[analysis]
stress_model``): ``"curved_beam"`` (default) uses Winkler-Bach for the stress-free centre line's
curvature at the node and, at the two roots, the stress-concentration factor of the printed root
fillet (:mod:`.section_stress`); ``"straight_beam"`` is |N|/A + |M|(H/2)/I everywhere, the 1D
reading of seed 000's optimisation. Each peak is tagged with where it sits: ``root``, ``bend`` (a
node whose curvature raises the curved-beam stress noticeably) or ``span``.
"""

import math
import threading
from typing import Callable

import numpy as np

import exudyn as exu

from ..errors import DesignError, SolverError
from ..geometry.centerline import rotation_matrix
from ..geometry.cte import CTEDesign
from ..materials import Material
from .beam_section import AnalysisSettings, BeamSection, filleted_stiffness_scale, root_rotational_stiffness_Nmm_per_rad
from .curve import BeamState, TorqueCurve, neighbour_gap_mm
from .root_zone import CONTINUUM_ROOT_MODELS, RootZone
from .section_stress import peak_fibre_stress_MPa, root_stress_concentration, root_tension_concentration
from .validity import beam_validity
from .wide_section import SECTION_MODELS, curved_bar_scale, neutral_axis_offset_mm, wide_strip_scale

exu.config.printToConsole = False


#: Newton relative tolerance of the static solver (residual relative to the first one)
NEWTON_RELATIVE_TOLERANCE = 1e-8
#: Newton absolute residual tolerance as a fraction of the axial stiffness EA (N): above the round-off
#: of the unloaded state (about 1e-13 EA), far below any force that matters
NEWTON_ABSOLUTE_TOLERANCE_PER_EA = 1e-10
#: a peak stress below this fraction of the limit counts as unstressed (no location reported)
UNSTRESSED_FRACTION = 1e-9
#: continuation gives up on an angle once its sub-step is this fraction of the nominal step
MIN_STEP_FRACTION = 1.0 / 64.0
#: a node is in a "bend" where |kappa| H/2 reaches this (the curved-beam inner-fibre stress is then
#: about 7 % above the straight-beam value)
BEND_CURVATURE = 0.1
#: a root without a fillet is a sharp inside corner; printed, its radius is about this fraction of
#: the nozzle diameter (the extrusion's own rounding), so the concentration factor is taken there
SHARP_ROOT_RADIUS_PER_NOZZLE = 0.5
#: continuum roots without fillets have re-entrant corners, whose stress grows as the mesh is refined
SHARP_CONTINUUM_ROOTS = ("continuum roots with sharp corners ([export] root_fillet_mm = 0): the root zones' peak "
                         "stress sits in a re-entrant corner and depends on their mesh; give the roots a fillet")
#: half step (rad) of the central difference that gives the tangent stiffness at each output angle:
#: its truncation error (d^2/6 times the torque's third derivative, about 1e-6 of k) and the Newton
#: tolerance's share (a residual of about 1e-10 EA over d) are far below what any output shows
TANGENT_STEP_RAD = 1e-4


class BeamModel:
    """Exudyn model of one CTE beam, clamped at both ends, the inner end turned about the centre.

    Build once, then call :meth:`solve` with angles reached by continuation from the last
    converged state. Not thread-safe; one instance per process.
    """

    def __init__(self, design: CTEDesign, section: BeamSection, elements: int,
                 bend_refinement_mm: float = 6.0, stress_model: str = "curved_beam",
                 root_fillet_mm: float = 0.0, root_model: str = "elastic",
                 root_zones: tuple[RootZone, RootZone] | None = None, section_model: str = "plane_stress"):
        self.elements = elements
        self.bend_refinement_mm = bend_refinement_mm
        self.root_model = root_model
        if (root_model in CONTINUUM_ROOT_MODELS) != (root_zones is not None):
            raise DesignError(f'analysis.root_model = "{root_model}": the continuum root models need the root '
                              "zones of the printed part (and only they take them)")
        self.root_zones = root_zones
        self._place_nodes(design, section, stress_model, root_fillet_mm, section_model)
        self._build()
        self.angle_rad = 0.0

    def _place_nodes(self, design: CTEDesign, section: BeamSection, stress_model: str, root_fillet_mm: float,
                     section_model: str):
        if section_model not in SECTION_MODELS:
            raise DesignError(f"section_model must be one of {', '.join(SECTION_MODELS)}, got {section_model!r}")
        self.design = design
        self.section = section
        line = design.centerline
        if self.root_zones is None:
            u = line.graded_parameters(self.elements, self.bend_refinement_mm)
        else:  # the beam runs between the cut sections of the two root zones
            u = line.graded_parameters(self.elements, self.bend_refinement_mm,
                                       (self.root_zones[0].arc_mm, self.root_zones[1].arc_mm))
        self.reference_tangent = line.tangent(u)
        self.node_arc_mm = line.arc_length(u)
        self.node_curvature_1_per_mm = line.curvature(u)
        # the beam's line: the centre line, or the curved bar's neutral axis (.wide_section), on the
        # centre line at both ends (the rings' and the root zones' reference points)
        self.node_offset_mm = np.zeros(len(u))
        if section_model != "plane_stress":
            self.node_offset_mm[1:-1] = neutral_axis_offset_mm(self.node_curvature_1_per_mm[1:-1], section.thickness_mm)
        self.reference_mm = line.point(u) + self.node_offset_mm[:, None] * _left_normals(self.reference_tangent)
        self.element_length_mm = np.linalg.norm(np.diff(self.reference_mm, axis=0), axis=1)
        self.stress_model = stress_model
        self.root_fillet_mm = root_fillet_mm
        self.node_feature = node_features(self.node_curvature_1_per_mm, section.thickness_mm)
        # printed roots: the fillets thicken the beam near the rings (elastic roots only; rigid
        # clamps are the paper's uniform beam between ideal clamps)
        fillet = root_fillet_mm if self.root_model == "elastic" else 0.0  # "continuum": in the zones
        self._geometry_scale = filleted_stiffness_scale(self.node_arc_mm, section.thickness_mm, fillet)
        scale = dict(self._geometry_scale, shear=self._geometry_scale["axial"])
        self.section_model = section_model
        root_factor = 1.0
        if section_model == "wide_strip":  # the part's width and its thick bends (.wide_section)
            nu = section.poisson_ratio
            wide = wide_strip_scale(self.node_arc_mm, self.node_curvature_1_per_mm, line.length_mm,
                                    section.width_mm, section.thickness_mm, nu)
            scale.update(bending=scale["bending"] * wide["bending"], axial=scale["axial"] * wide["axial"])
            root_factor = 1.0 / (1.0 - nu**2)  # the ring around a root: plane strain through the width
        elif section_model == "curved_bar":  # the curved bar's bending alone, plane stress through the width
            scale.update(bending=scale["bending"] * curved_bar_scale(self.node_curvature_1_per_mm, section.thickness_mm))
        self._stiffness_scale = scale
        self.root_stiffness_Nmm_per_rad = (
            root_factor * root_rotational_stiffness_Nmm_per_rad(section, section.thickness_mm + 2.0 * fillet)
            if self.root_model == "elastic" else None)

    def _element_parameters(self) -> list[dict]:
        """Per element, its ObjectBeamGeometricallyExact2D section parameters (mm, N, t, s): the
        section's, scaled by the fillets near the roots and the section model
        (:attr:`element_stiffness_scale`; the mass by the fillets alone)."""
        section, scale, geometry = self.section, self.element_stiffness_scale, self._geometry_scale
        return [{
            "massPerLength": section.density_t_per_mm3 * section.area_mm2 * area,
            "crossSectionInertia": section.density_t_per_mm3 * section.second_moment_mm4 * inertia,
            "bendingStiffness": section.bending_stiffness_Nmm2 * bending,
            "axialStiffness": section.axial_stiffness_N * axial,
            "shearStiffness": section.shear_stiffness_N * shear,
            "bendingDamping": section.bending_damping_Nmm2s * bending,
            "axialDamping": section.axial_damping_Ns * axial,
            "shearDamping": section.shear_damping_Ns * shear,
        } for bending, axial, shear, inertia, area in zip(
            scale["bending"].tolist(), scale["axial"].tolist(), scale["shear"].tolist(),
            geometry["bending"].tolist(), geometry["axial"].tolist())]

    def update(self, design: CTEDesign, section: BeamSection, stress_model: str = "curved_beam",
               root_fillet_mm: float = 0.0, root_zones: tuple[RootZone, RootZone] | None = None,
               section_model: str = "plane_stress"):
        """Turn this model into the one of another design and section with the same mesh and root
        model (continuum roots: and its ``root_zones``): node positions, element lengths, changed
        section parameters, root springs and zone stiffnesses are set in the built system (about
        half the cost of a build; the same numbers as a new model, see the tests). The state
        returns to the unloaded reference, not solved."""
        if (root_zones is not None) != (self.root_zones is not None):
            raise DesignError("a model with continuum roots updates to new zones only (and only it takes them)")
        self.root_zones = root_zones
        self._place_nodes(design, section, stress_model, root_fillet_mm, section_model)
        mbs, parameters = self._mbs, self._element_parameters()
        previous, self._beam_values = self._beam_values, []  # until every element has them
        for node, (x, y) in zip(self._nodes, self.reference_mm.tolist()):
            mbs.SetNodeParameter(node, "referenceCoordinates", [x, y, 0.0])
        for element, length, new, old in zip(self._elements, self.element_length_mm.tolist(), parameters,
                                             previous or [{}] * len(parameters)):
            mbs.SetObjectParameter(element, "length", length)
            for name, value in new.items():
                if old.get(name) != value:
                    mbs.SetObjectParameter(element, name, value)
        self._beam_values = parameters
        if self.root_stiffness_Nmm_per_rad is not None:
            for spring in (self._constraints[2], self._constraints[5]):
                mbs.SetObjectParameter(spring, "stiffness", self.root_stiffness_Nmm_per_rad)
        if root_zones is not None:  # the hub zone's stiffness is set with the hub angle (restart)
            x, y = self.reference_mm[0].tolist()
            mbs.SetNodeParameter(self._hub_node, "referenceCoordinates", [x, y, 0.0])
            mbs.SetObjectParameter(self._outer_zone, "stiffnessMatrix", root_zones[1].stiffness)
        mbs.Assemble()
        self._settings.staticSolver.newton.absoluteTolerance = (NEWTON_ABSOLUTE_TOLERANCE_PER_EA
                                                                * section.axial_stiffness_N)
        self.restart()

    def _build(self):
        section, ref = self.section, self.reference_mm
        self._system = exu.SystemContainer()
        mbs = self._system.AddSystem()
        # items are added as plain dicts (what the itemInterface classes turn into): a third of the time
        ground = mbs.AddNode({"nodeType": "PointGround", "referenceCoordinates": [0.0, 0.0, 0.0]})
        ground_marker = mbs.AddMarker({"markerType": "NodeCoordinate", "nodeNumber": ground, "coordinate": 0})
        nodes = [mbs.AddNode({"nodeType": "RigidBody2D", "referenceCoordinates": [x, y, 0.0]}) for x, y in ref]
        self._beam_values = self._element_parameters()
        self._nodes = nodes
        self._elements = [mbs.AddObject({"objectType": "BeamGeometricallyExact2D", **parameters,
                                         "includeReferenceRotations": False,
                                         "nodeNumbers": [nodes[i], nodes[i + 1]], "length": float(length)})
                          for i, (length, parameters) in enumerate(zip(self.element_length_mm, self._beam_values))]
        self._constraints = []
        if self.root_zones is not None:
            self._add_root_zones(mbs, ground_marker, nodes)
        for node in (nodes[0], nodes[-1]) if self.root_zones is None else ():
            for coordinate in range(3):
                marker = mbs.AddMarker({"markerType": "NodeCoordinate", "nodeNumber": node, "coordinate": coordinate})
                if coordinate == 2 and self.root_stiffness_Nmm_per_rad is not None:
                    # elastic root: the ring holds the end's rotation through a rotational spring
                    support = {"objectType": "ConnectorCoordinateSpringDamper",
                               "markerNumbers": [ground_marker, marker], "stiffness": self.root_stiffness_Nmm_per_rad}
                else:
                    support = {"objectType": "ConnectorCoordinate", "markerNumbers": [ground_marker, marker]}
                self._constraints.append(mbs.AddObject(support))
        mbs.Assemble()
        self._mbs = mbs
        self.ground_node = ground
        settings = exu.SimulationSettings()
        settings.staticSolver.verboseMode = 0
        # no solution/coordinatesSolution.txt in the working directory (rewritten by every solve,
        # by every sweep worker at once)
        settings.solution.file.write = False
        settings.staticSolver.newton.relativeTolerance = NEWTON_RELATIVE_TOLERANCE
        settings.staticSolver.newton.absoluteTolerance = NEWTON_ABSOLUTE_TOLERANCE_PER_EA * section.axial_stiffness_N
        settings.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        # every solve has the same sparsity pattern: one solver object analyses it once and factorises
        # each new Jacobian on it (a third of a curve's time otherwise; the same numbers bit for bit)
        settings.linearSolver.reuseAnalyzedPattern = True
        settings.staticSolver.newton.useModifiedNewton = True  # Jacobian kept while Newton contracts
        self._settings = settings
        self._solver = exu.MainSolverStatic()

    def _add_root_zones(self, mbs, ground_marker: int, nodes: list[int]):
        """The continuum roots: the hub zone's stiffness between the first beam node and a node that
        turns with the hub (its three coordinates driven like a rigid clamp's), the outer zone's
        between the last node and its unloaded place."""
        x, y = self.reference_mm[0]
        self._hub_node = mbs.AddNode({"nodeType": "RigidBody2D", "referenceCoordinates": [float(x), float(y), 0.0]})
        for coordinate in range(3):
            marker = mbs.AddMarker({"markerType": "NodeCoordinate", "nodeNumber": self._hub_node,
                                    "coordinate": coordinate})
            self._constraints.append(mbs.AddObject({"objectType": "ConnectorCoordinate",
                                                    "markerNumbers": [ground_marker, marker]}))
        none6, none3 = np.zeros((6, 6)), np.zeros((3, 3))
        self._hub_zone = mbs.AddObject({"objectType": "GenericODE2", "nodeNumbers": [self._hub_node, nodes[0]],
                                        "massMatrix": none6, "dampingMatrix": none6,
                                        "stiffnessMatrix": self._hub_zone_stiffness(0.0), "forceVector": [0.0] * 6})
        self._outer_zone = mbs.AddObject({"objectType": "GenericODE2", "nodeNumbers": [nodes[-1]],
                                          "massMatrix": none3, "dampingMatrix": none3,
                                          "stiffnessMatrix": self.root_zones[1].stiffness, "forceVector": [0.0] * 3})

    def _hub_zone_stiffness(self, angle_rad: float) -> np.ndarray:
        """6 x 6 stiffness on (hub node, first beam node) of the hub zone turned with the hub."""
        turn = np.eye(3)
        turn[:2, :2] = rotation_matrix(angle_rad)
        zone = turn @ self.root_zones[0].stiffness @ turn.T
        return np.block([[zone, -zone], [-zone, zone]])

    def _set_hub_angle(self, angle_rad: float):
        hub = self.reference_mm[0]
        offset = rotation_matrix(angle_rad) @ hub - hub
        for constraint, value in zip(self._constraints[:3], (offset[0], offset[1], angle_rad)):
            self._mbs.SetObjectParameter(constraint, "offset", float(value))
        if self.root_zones is not None:
            self._mbs.SetObjectParameter(self._hub_zone, "stiffnessMatrix", self._hub_zone_stiffness(angle_rad))

    def prediction(self, angle_rad: float) -> np.ndarray:
        """Newton's start at ``angle_rad``: the secant through the last two converged states
        (fewer Newton iterations than starting from the last one), or the last one alone."""
        guess = self._converged[-1][1]
        if len(self._converged) == 2:
            (angle0, q0), (angle1, q1) = self._converged
            guess = q1 + (q1 - q0) * ((angle_rad - angle1) / (angle1 - angle0))
        return guess

    def _try_solve(self, angle_rad: float) -> bool:
        """One static solve at ``angle_rad``, started from :meth:`prediction`."""
        self._set_hub_angle(angle_rad)
        data = self._mbs.systemData
        data.SetODE2Coordinates(self.prediction(angle_rad), configuration=exu.ConfigurationType.Initial)
        try:  # what mbs.SolveStatic does, on the one solver object kept for every solve of the model
            if not self._solver.SolveSystem(self._mbs, self._settings):
                return False  # no convergence
        except (exu.SolverError, exu.ExudynError):  # a singular Jacobian or a diverged (non-finite) step
            return False
        self._converged = (self._converged + [(angle_rad, data.GetODE2Coordinates())])[-2:]
        self.angle_rad = angle_rad
        return True

    def reset(self) -> BeamState:
        """Return to the reference configuration and solve it (a stress-free reference gives zero
        torque; the solve makes that a checked result, not an assumption)."""
        self._solve_reference()
        return self.state()

    def _solve_reference(self):
        """:meth:`reset` without the section forces (a curve recovers all its states at once)."""
        self.restart()
        if not self._try_solve(0.0):
            raise SolverError("the unloaded reference configuration has no static equilibrium")
        self._converged = self._converged[-1:]

    def restart(self):
        """Continue the next solve from the unloaded reference, without solving it again."""
        self._converged = [(0.0, np.zeros(self._mbs.systemData.ODE2Size()))]
        self._set_hub_angle(0.0)
        self.angle_rad = 0.0

    def solve(self, angle_rad: float, step_rad: float) -> BeamState:
        """Equilibrium at ``angle_rad`` (see :meth:`advance`) and its section forces."""
        self.advance(angle_rad, step_rad)
        return self.state()

    def advance(self, angle_rad: float, step_rad: float):
        """Reach equilibrium at ``angle_rad`` from the current state in sub-steps of at most
        ``step_rad``, halved when Newton fails. Raises :class:`SolverError` when the sub-step falls
        below ``MIN_STEP_FRACTION * step_rad``; the model then stays at its last converged angle."""
        sub_step = step_rad
        while self.angle_rad != angle_rad:
            remaining = angle_rad - self.angle_rad
            if abs(remaining) <= sub_step * (1 + 1e-9):
                target = angle_rad
            else:
                target = self.angle_rad + math.copysign(sub_step, remaining)
            if not self._try_solve(target):
                sub_step /= 2.0
                if sub_step < MIN_STEP_FRACTION * step_rad:
                    raise SolverError(
                        f"no static equilibrium found beyond {math.degrees(self.angle_rad):.2f} deg "
                        f"on the way to {math.degrees(angle_rad):.2f} deg (Newton failed with the "
                        f"angle step cut to {math.degrees(sub_step * 2):.3g} deg)"
                    )

    def tangent_snapshots(self, half_step_rad: float = TANGENT_STEP_RAD):
        """Snapshots (:meth:`snapshot`) of the equilibria at the current angle -+ ``half_step_rad``,
        whose torques give the tangent stiffness by central difference; None when Newton fails at
        either. The model returns to the current equilibrium's continuation afterwards (the next
        :meth:`advance` starts from the same prediction as without this call)."""
        saved = self._converged, self.angle_rad
        data = self._mbs.systemData
        state = {(kind, configuration): getter(configuration=configuration)
                 for kind, getter in (("ODE2", data.GetODE2Coordinates), ("AE", data.GetAECoordinates))
                 for configuration in (exu.ConfigurationType.Current, exu.ConfigurationType.Initial)}
        snapshots = []
        for offset in (-half_step_rad, half_step_rad):
            self._converged = saved[0]
            if not self._try_solve(saved[1] + offset):
                snapshots = None
                break
            snapshots.append(self.snapshot())
        self._converged, self.angle_rad = saved
        self._set_hub_angle(self.angle_rad)
        setters = {"ODE2": data.SetODE2Coordinates, "AE": data.SetAECoordinates}
        for (kind, configuration), values in state.items():  # the solver goes on from this equilibrium's state
            setters[kind](values, configuration=configuration)
        return snapshots

    def snapshot(self) -> tuple[np.ndarray, np.ndarray]:
        """Raw result of the current equilibrium: node coordinates (n, 3: x, y displacement mm,
        rotation rad; with continuum roots one more row, the node turning with the hub) and the hub
        clamp's constraint forces (fx N, fy N, moment N*mm)."""
        mbs = self._mbs
        coordinates = mbs.systemData.GetODE2Coordinates().reshape(-1, 3)
        reaction = np.array([mbs.GetObjectOutput(c, exu.OutputVariableType.Force) for c in self._constraints[:3]])
        if self.root_stiffness_Nmm_per_rad is not None:
            reaction[2] = -reaction[2]  # a spring reports its force on the node, a constraint its reaction
        return coordinates, reaction

    def state(self) -> BeamState:
        """Section forces, stress and energy of the current equilibrium (see module docstring)."""
        coordinates, reaction = self.snapshot()
        recovered = self.recover(coordinates[None], reaction[None])
        return BeamState(
            angle_rad=self.angle_rad,
            torque_Nmm=float(recovered["torque_Nmm"][0]),
            node_moment_Nmm=recovered["node_moment_Nmm"][0],
            node_axial_force_N=recovered["node_axial_force_N"][0],
            node_stress_MPa=recovered["node_stress_MPa"][0],
            strain_energy_Nmm=float(recovered["strain_energy_Nmm"][0]),
            node_positions_mm=self.reference_mm + coordinates[:len(self.reference_mm), :2],
        )

    def recover(self, coordinates: np.ndarray, reaction: np.ndarray) -> dict[str, np.ndarray]:
        """Section forces of k equilibria at once from their snapshots, coordinates (k, n, 3) and
        reactions (k, 3): hub torque (k,), nodal moment, axial force and peak stress (k, n), and the
        strain energy (k,) of the discrete model (one Gauss point per element at its midpoint,
        where the moment is the mean of the nodal ones and the section axes follow the element
        chord turned by the mean node rotation)."""
        section = self.section
        nodes = len(self.reference_mm)
        hub_node, coordinates = coordinates[:, nodes:], coordinates[:, :nodes]
        positions = self.reference_mm + coordinates[..., :2]
        rotation = coordinates[..., 2]
        fx, fy, moment = (reaction[:, i, None] for i in range(3))
        hub = positions[:, :1, :]
        lever = positions - hub
        node_moment = -moment + lever[..., 0] * fy - lever[..., 1] * fx
        t = self.reference_tangent
        cos, sin = np.cos(rotation), np.sin(rotation)
        node_axial = -((cos * t[:, 0] - sin * t[:, 1]) * fx + (sin * t[:, 0] + cos * t[:, 1]) * fy)
        chord = np.diff(self.reference_mm, axis=0) / self.element_length_mm[:, None]
        mean_rotation = 0.5 * (rotation[:, 1:] + rotation[:, :-1])
        cos, sin = np.cos(mean_rotation), np.sin(mean_rotation)
        axis_x, axis_y = cos * chord[:, 0] - sin * chord[:, 1], sin * chord[:, 0] + cos * chord[:, 1]
        axial = -(axis_x * fx + axis_y * fy)
        shear = -(-axis_y * fx + axis_x * fy)
        element_moment = 0.5 * (node_moment[:, 1:] + node_moment[:, :-1])
        scale = self.element_stiffness_scale
        density = (element_moment**2 / (section.bending_stiffness_Nmm2 * scale["bending"])
                   + axial**2 / (section.axial_stiffness_N * scale["axial"])
                   + shear**2 / (section.shear_stiffness_N * scale["shear"]))
        energy = 0.5 * np.sum(density * self.element_length_mm, axis=1)
        if self.root_stiffness_Nmm_per_rad is not None:  # the two root springs store M^2 / (2 k)
            energy = energy + 0.5 * (node_moment[:, 0] ** 2 + node_moment[:, -1] ** 2) / self.root_stiffness_Nmm_per_rad
        # the section's stress from its moment about the centroid, which lies node_offset_mm to the
        # right of the beam's line (the normal turned with the node)
        normal, cos, sin = _left_normals(t), np.cos(rotation), np.sin(rotation)
        centroid_x = positions[..., 0] - self.node_offset_mm * (cos * normal[:, 0] - sin * normal[:, 1])
        centroid_y = positions[..., 1] - self.node_offset_mm * (sin * normal[:, 0] + cos * normal[:, 1])
        centroid_moment = -moment + (centroid_x - hub[..., 0]) * fy - (centroid_y - hub[..., 1]) * fx
        stress = self.node_stress_MPa(node_axial, centroid_moment)
        if self.root_zones is not None:
            motions = self._root_zone_motions(coordinates, hub_node[:, 0])
            for zone, motion, node in zip(self.root_zones, motions, (0, -1)):
                energy = energy + zone.energy_Nmm(motion)
                stress[:, node] = np.maximum(stress[:, node], zone.peak_stress_MPa(motion))
        return {
            "torque_Nmm": hub_torque_Nmm(hub[:, 0, :].T, fx[:, 0], fy[:, 0], moment[:, 0]),
            "node_moment_Nmm": node_moment,
            "node_axial_force_N": node_axial,
            "node_stress_MPa": stress,
            "strain_energy_Nmm": energy,
            "node_positions_mm": positions,
        }

    def _root_zone_motions(self, coordinates: np.ndarray, hub_node: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Motions (k, 3) of the hub zone's and the outer zone's cut sections relative to their
        rings, in the zones' (unturned) frames: (mm, mm, rad)."""
        angle = hub_node[:, 2]
        cos, sin = np.cos(angle), np.sin(angle)
        x, y = (self.reference_mm[0] + coordinates[:, 0, :2]).T
        start = self.reference_mm[0]
        hub = np.column_stack((cos * x + sin * y - start[0], -sin * x + cos * y - start[1],
                               coordinates[:, 0, 2] - angle))
        return hub, coordinates[:, -1, :]

    @property
    def element_stiffness_scale(self) -> dict[str, np.ndarray]:
        """Per element, its bending, axial and shear stiffness over the uniform plane-stress beam's:
        the fillets' series (harmonic) mean of H(s)^3 and H(s) over the element (1 away from them),
        times the wide-strip factors with ``section_model = "wide_strip"`` (:mod:`.wide_section`)."""
        return self._stiffness_scale

    def node_stress_MPa(self, axial_N: np.ndarray, moment_Nmm: np.ndarray) -> np.ndarray:
        """Peak fibre stress (MPa) at the nodes from their axial force (N) and moment (N*mm), arrays
        (..., nodes), by the model's stress model (module docstring)."""
        section = self.section
        if self.stress_model == "straight_beam":
            return section.stress_MPa(axial_N, moment_Nmm)
        stress = peak_fibre_stress_MPa(axial_N, moment_Nmm, self.node_curvature_1_per_mm,
                                       section.thickness_mm, section.width_mm)
        if self.root_zones is not None:  # the roots' stress is the zones' (recover)
            return stress
        radius = self.root_fillet_mm if self.root_fillet_mm > 0 else (
            SHARP_ROOT_RADIUS_PER_NOZZLE * self.design.print_limits.nozzle_mm)
        bending = root_stress_concentration(radius, section.thickness_mm)
        tension = root_tension_concentration(radius, section.thickness_mm)
        for root in (0, -1):
            concentrated = (tension * np.abs(axial_N[..., root]) / section.area_mm2 + bending * np.abs(
                moment_Nmm[..., root]) * 0.5 * section.thickness_mm / section.second_moment_mm4)
            stress[..., root] = np.maximum(stress[..., root], concentrated)
        return stress

    @property
    def mbs(self):
        """The Exudyn system (assembled); the dynamics module adds its drive and sensors to it."""
        return self._mbs

    @property
    def hub_constraints(self) -> list[int]:
        """Object numbers of the hub's x, y and phi coordinate constraints."""
        return self._constraints[:3]

    @property
    def hub_end_node(self) -> int:
        """Node number of the beam's first node, at the hub (the torque's lever arm is its place)."""
        return self._nodes[0]

    @property
    def root_supports(self) -> tuple[int, int] | None:
        """Object numbers of the elastic supports of the beam's ends, (hub end, outer end): the
        rotational root springs (``"elastic"``), the zones' GenericODE2 (continuum root models);
        None for rigid clamps. The hub end's spring is the third of :attr:`hub_constraints`."""
        if self.root_zones is not None:
            return self._hub_zone, self._outer_zone
        if self.root_stiffness_Nmm_per_rad is not None:
            return self._constraints[2], self._constraints[5]
        return None

    def hub_zone_stiffness(self, angle_rad: float) -> np.ndarray:
        """The hub zone's 6 x 6 stiffness (on hub node, first beam node) with the hub at
        ``angle_rad`` (continuum root models only)."""
        return self._hub_zone_stiffness(angle_rad)

    def element_section_forces(self) -> np.ndarray:
        """Exudyn's own Gauss-point results per element: columns axial N (N), shear V (N),
        moment M (N*mm). Used to cross-check the statics-based recovery."""
        mbs = self._mbs
        out = []
        for element in range(self.elements):
            force = mbs.GetObjectOutputBody(element, exu.OutputVariableType.ForceLocal, [0.0, 0.0, 0.0])
            torque = mbs.GetObjectOutputBody(element, exu.OutputVariableType.TorqueLocal, [0.0, 0.0, 0.0])
            out.append((force[0], force[1], torque[2]))
        return np.array(out)


def hub_torque_Nmm(hub_mm, fx_N, fy_N, moment_Nmm):
    """Torque about the centre applied to the inner ring by the hub clamp, from the clamp's constraint
    forces (Lagrange multipliers) and the hub node position (sign pinned by the tests)."""
    return moment_Nmm + hub_mm[0] * fy_N - hub_mm[1] * fx_N


def _left_normals(tangents: np.ndarray) -> np.ndarray:
    """Unit normals (n, 2) to the left of tangents (n, 2)."""
    unit = tangents / np.linalg.norm(tangents, axis=1)[:, None]
    return np.column_stack((-unit[:, 1], unit[:, 0]))


def node_features(curvature_1_per_mm: np.ndarray, thickness_mm: float) -> np.ndarray:
    """Where each node sits: "root" (the two clamped ends), "bend" (|kappa| H/2 >= BEND_CURVATURE)
    or "span"."""
    feature = np.where(np.abs(curvature_1_per_mm) * 0.5 * thickness_mm >= BEND_CURVATURE, "bend", "span")
    feature = feature.astype(object)
    feature[0] = feature[-1] = "root"
    return feature


ProgressCallback = Callable[[int, int], None]

#: the last curve's model, per thread: the next curve of the same mesh updates it (sweeps, optimisation)
_last_model = threading.local()


def _reusable_model(design: CTEDesign, section: BeamSection, settings: AnalysisSettings,
                    root_fillet_mm: float, root_zones: tuple[RootZone, RootZone] | None = None) -> BeamModel:
    """This thread's model of the last curve updated to ``design``, or a new one for a new mesh or
    root model."""
    model = getattr(_last_model, "model", None)
    mesh = (settings.elements, settings.bend_refinement_mm, settings.root_model)
    if model is not None and (model.elements, model.bend_refinement_mm, model.root_model) == mesh:
        try:
            model.update(design, section, settings.stress_model, root_fillet_mm, root_zones,
                         settings.effective_section_model)
            return model
        except (exu.ExudynError, RuntimeError):  # not expected; a new model is always right
            pass
    _last_model.model = model = BeamModel(design, section, settings.elements, settings.bend_refinement_mm,
                                          settings.stress_model, root_fillet_mm, settings.root_model, root_zones,
                                          settings.effective_section_model)
    return model


def torque_curve(design: CTEDesign, material: Material, settings: AnalysisSettings | None = None,
                 progress: ProgressCallback | None = None, root_fillet_mm: float = 0.0,
                 root_zones: tuple[RootZone, RootZone] | None = None, **section_overrides) -> TorqueCurve:
    """Torque, stiffness and peak stress of ``design`` in ``material`` over the settings' range.

    Both directions are swept from 0 outwards by continuation. A point where Newton fails is kept
    with ``converged=False`` and every later point of its direction is marked as not reached.
    ``progress(done, total)`` is called after each output angle. ``root_fillet_mm`` is the radius of
    the printed root fillets (0: sharp roots) for the curved-beam stress model; ``root_zones`` the
    hub's and the outer ring's zones that the continuum root models need.
    """
    settings = settings or AnalysisSettings()
    section = BeamSection.of(design, material, **section_overrides)
    model = _reusable_model(design, section, settings, root_fillet_mm, root_zones)
    angles = settings.angles()
    count = len(angles)
    snapshots: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    tangents: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
    failures: list[str] = []
    done = 0
    for limit in (settings.max_angle_rad, settings.min_angle_rad):
        if limit == settings.max_angle_rad:
            model._solve_reference()  # its (zero) torque is a result, not an assumption
        else:
            model.restart()
        branch = settings.branch(limit)
        if limit == settings.min_angle_rad:
            branch = branch[1:]  # 0 belongs to the positive branch
        failed = False
        for angle, index in zip(branch.tolist(), np.abs(angles[None, :] - branch[:, None]).argmin(axis=1).tolist()):
            if not failed:
                try:
                    model.advance(angle, settings.step_rad)
                except SolverError as error:
                    failed = True
                    failures.append(str(error))
                else:
                    snapshots[index] = model.snapshot()
                    tangent = model.tangent_snapshots()
                    if tangent is not None:
                        tangents[index] = tangent
            done += 1
            if progress:
                progress(done, count)
    converged = np.zeros(count, dtype=bool)
    torque, stress, stress_arc, energy, axial_strain, tangent, gap = (np.full(count, np.nan) for _ in range(7))
    feature: list[str | None] = [None] * count
    if snapshots:
        solved = np.array(sorted(snapshots))
        recovered = model.recover(np.array([snapshots[i][0] for i in solved]),
                                  np.array([snapshots[i][1] for i in solved]))
        peak = np.argmax(recovered["node_stress_MPa"], axis=1)
        peak_stress = recovered["node_stress_MPa"][np.arange(len(solved)), peak]
        converged[solved] = True
        torque[solved] = recovered["torque_Nmm"]
        stress[solved] = peak_stress
        energy[solved] = recovered["strain_energy_Nmm"]
        axial_strain[solved] = np.abs(recovered["node_axial_force_N"]).max(axis=1) / section.axial_stiffness_N
        gap[solved] = neighbour_gap_mm(recovered["node_positions_mm"], design.beams, design.thickness_mm)
        stressed = peak_stress > UNSTRESSED_FRACTION * material.stress_limit_MPa
        stress_arc[solved[stressed]] = model.node_arc_mm[peak[stressed]]
        for index, node in zip(solved[stressed], peak[stressed]):
            feature[index] = str(model.node_feature[node])
    if tangents:
        differenced = np.array(sorted(tangents))
        behind, ahead = (model.recover(np.array([tangents[i][k][0] for i in differenced]),
                                       np.array([tangents[i][k][1] for i in differenced])) for k in (0, 1))
        tangent[differenced] = (ahead["torque_Nmm"] - behind["torque_Nmm"]) / (2.0 * TANGENT_STEP_RAD)
    return TorqueCurve(
        angle_rad=angles,
        torque_per_beam_Nmm=torque,
        max_stress_MPa=stress,
        max_stress_arc_mm=stress_arc,
        strain_energy_per_beam_Nmm=energy,
        converged=converged,
        beams=design.beams,
        stress_limit_MPa=material.stress_limit_MPa,
        elements=settings.elements,
        failures=failures,
        warnings=design.warnings() + ([SHARP_CONTINUUM_ROOTS] if root_zones is not None and root_fillet_mm <= 0 else []),
        max_stress_feature=feature,
        stress_model=settings.stress_model,
        root_model=settings.root_model,
        section_model=settings.effective_section_model,
        root_fillet_mm=root_fillet_mm,
        validity=beam_validity(design, settings.root_model,
                               float(np.nanmax(axial_strain)) if snapshots else None),
        max_axial_strain=axial_strain,
        tangent_stiffness_per_beam_Nmm_per_rad=tangent,
        neighbour_gap_mm=gap,
    )

