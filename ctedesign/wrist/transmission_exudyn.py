"""An Exudyn static model of one leg's antagonistic transmission, independent of the closed form.

Built from parts, not from the congruence equation: each branch is a rigid lever (ObjectRigidBody2D)
on a revolute joint at its pivot, a linear spring-damper from the frame to the tip of its horizontal
arm, and a tendon (ObjectConnectorReevingSystemSprings, a stiff rope) from a guide point over the
motor pulley, the mobile pulley on the lever and the joint pulley to a second guide point. The guide
points are placed on the tangents at the tendon clamps, so the rope between them is the wound tendon
of the closed form; the pulley rotations theta_m and q1 wind it through the reeving system's
coordinate markers (added length R_p theta_m - R_p q1 for the right branch, the opposite for the
mirrored left one). theta_m and q1 are prescribed coordinates (CoordinateConstraint offsets); the
joint torque is the reaction that holds q1, and the static solver finds the lever angles. The
deflection is stepped from 0 outwards by continuation.

Sign: the reaction is the torque the constraint applies to the q1 coordinate; the transmission's
torque on the joint is its negative (checked in the tests: the right branch resists delta > 0).
"""

import math

import numpy as np

import exudyn as exu
from exudyn.itemInterface import (
    CoordinateConstraint,
    MarkerBodyPosition,
    MarkerBodyRigid,
    MarkerNodeCoordinate,
    NodeGenericODE2,
    NodePointGround,
    NodeRigidBody2D,
    ObjectConnectorReevingSystemSprings,
    ObjectConnectorSpringDamper,
    ObjectGenericODE2,
    ObjectGround,
    ObjectJointRevolute2D,
    ObjectRigidBody2D,
)

from ..errors import SolverError
from .transmission import TransmissionDesign

exu.config.printToConsole = False

#: axial stiffness of the tendon (N); 1e7 N stretches it about 1e-3 mm at 170 N over 150 mm, which
#: shifts delta by about 1e-4 rad: negligible against the 2 % cross-check
TENDON_AXIAL_STIFFNESS_N = 1.0e7
#: tendon stiffness continuation for the first solve (N), ending at TENDON_AXIAL_STIFFNESS_N
TENDON_STIFFNESS_RAMP_N = (1.0e2, 1.0e3, 1.0e4, 1.0e5, 1.0e6, TENDON_AXIAL_STIFFNESS_N)
#: length of the straight tendon between a guide point and its clamp tangent point (mm)
GUIDE_DISTANCE_MM = 10.0
#: lever mass (t) and inertia (t*mm^2): irrelevant in statics, non-zero for a regular mass matrix
LEVER_MASS_T = 1e-5
LEVER_INERTIA = 1e-3
NEWTON_RELATIVE_TOLERANCE = 1e-10
#: Newton residual (N, N*mm) below which a state counts as converged: about 1e-9 of the forces
NEWTON_ABSOLUTE_TOLERANCE = 1e-7


class TransmissionModel:
    """Exudyn static model of both branches of ``design``; :meth:`torque_curve` solves it over delta."""

    def __init__(self, design: TransmissionDesign):
        self.design = design
        mbs = exu.SystemContainer().AddSystem()
        self._mbs = mbs
        ground = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
        ground_node = mbs.AddNode(NodePointGround())
        ground_coordinate = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))

        # prescribed motor and joint rotations (rad), shared by both branches
        angles = []
        self._prescribed = []
        for _ in range(2):
            node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0], initialCoordinates=[0.0],
                                               initialCoordinates_t=[0.0], numberOfODE2Coordinates=1))
            mbs.AddObject(ObjectGenericODE2(nodeNumbers=[node], massMatrix=np.eye(1) * LEVER_INERTIA,
                                            stiffnessMatrix=np.zeros((1, 1)), dampingMatrix=np.zeros((1, 1))))
            marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
            angles.append(marker)
            self._prescribed.append(mbs.AddObject(CoordinateConstraint(markerNumbers=[ground_coordinate, marker])))
        motor_angle, joint_angle = angles

        rp = design.pulley_radius_mm
        self._levers, self._ropes = [], []
        for mirror in (1.0, -1.0):
            def point(xy):
                return np.array([mirror * xy[0], xy[1], 0.0])

            def ground_marker(xy, rigid=False):
                kind = MarkerBodyRigid if rigid else MarkerBodyPosition
                return mbs.AddMarker(kind(bodyNumber=ground, localPosition=point(xy).tolist()))

            pivot = point(design.lever_pivot_mm)
            # the mirrored lever turns the other way: its node angle is -gamma
            node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[pivot[0], pivot[1], 0.0],
                                               initialVelocities=[0.0, 0.0, 0.0]))
            lever = mbs.AddObject(ObjectRigidBody2D(mass=LEVER_MASS_T, inertia=LEVER_INERTIA,
                                                    nodeNumber=node))
            lever_at = lambda local, rigid=False: mbs.AddMarker(
                (MarkerBodyRigid if rigid else MarkerBodyPosition)(bodyNumber=lever, localPosition=list(local)))
            mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[ground_marker(design.lever_pivot_mm),
                                                               lever_at([0.0, 0.0, 0.0])]))
            tip = [mirror * design.horizontal_arm_mm, 0.0, 0.0]
            anchor = (design.lever_pivot_mm[0] + design.horizontal_arm_mm,
                      design.lever_pivot_mm[1] - design.spring_rest_length_mm)
            mbs.AddObject(ObjectConnectorSpringDamper(markerNumbers=[ground_marker(anchor), lever_at(tip)],
                                                      stiffness=design.spring_rate_N_per_mm,
                                                      referenceLength=design.spring_free_length_mm))
            # tendon: guide -> motor pulley -> mobile pulley -> joint pulley -> guide
            a_m, a_p = design.motor_clamp_rad, design.joint_clamp_rad
            clamp_m = np.array(design.motor_pulley_center_mm) + rp * np.array([math.cos(a_m), math.sin(a_m)])
            clamp_p = np.array(design.joint_pulley_center_mm) + rp * np.array([math.cos(a_p), math.sin(a_p)])
            guide_m = clamp_m - GUIDE_DISTANCE_MM * np.array([-math.sin(a_m), math.cos(a_m)])
            guide_p = clamp_p + GUIDE_DISTANCE_MM * np.array([-math.sin(a_p), math.cos(a_p)])
            mobile = [mirror * design.oblique_arm_mm * math.cos(design.arm_angle_rad),
                      design.oblique_arm_mm * math.sin(design.arm_angle_rad), 0.0]
            sheaves = [ground_marker(guide_m, True), ground_marker(design.motor_pulley_center_mm, True),
                       lever_at(mobile, True), ground_marker(design.joint_pulley_center_mm, True),
                       ground_marker(guide_p, True)]
            axis = [0.0, 0.0, mirror]
            rope = mbs.AddObject(ObjectConnectorReevingSystemSprings(
                markerNumbers=sheaves + [motor_angle, joint_angle], hasCoordinateMarkers=True,
                coordinateFactors=[mirror * rp, -mirror * rp],
                stiffnessPerLength=TENDON_AXIAL_STIFFNESS_N, dampingPerLength=0.0,
                regularizationForce=-1.0,
                referenceLength=design.tendon_length_mm + 2 * GUIDE_DISTANCE_MM,
                sheavesAxes=exu.Vector3DList([axis] * 5),
                sheavesRadii=[0.0, rp, design.mobile_pulley_radius_mm, rp, 0.0],
                visualization={"show": False, "ropeRadius": 0.5, "color": [-1.0, -1.0, -1.0, -1.0]}))
            self._levers.append((node, mirror))
            self._ropes.append(rope)
        mbs.Assemble()
        settings = exu.SimulationSettings()
        settings.staticSolver.verboseMode = 0
        settings.staticSolver.newton.relativeTolerance = NEWTON_RELATIVE_TOLERANCE
        settings.staticSolver.newton.absoluteTolerance = NEWTON_ABSOLUTE_TOLERANCE
        settings.staticSolver.newton.maxIterations = 50
        self._settings = settings
        self._last = None

    def _solve(self, delta: float) -> dict:
        mbs = self._mbs
        mbs.SetObjectParameter(self._prescribed[0], "offset", 0.0)
        mbs.SetObjectParameter(self._prescribed[1], "offset", float(delta))
        data = mbs.systemData
        if self._last is not None:
            data.SetODE2Coordinates(self._last, configuration=exu.ConfigurationType.Initial)
        try:
            mbs.SolveStatic(self._settings, storeSolver=False)
        except exu.SolverError:
            raise SolverError(f"Exudyn transmission model: no static equilibrium at delta = {delta:.4f} rad") from None
        self._last = data.GetODE2Coordinates()
        reaction = mbs.GetObjectOutput(self._prescribed[1], exu.OutputVariableType.Force)
        gammas = [mirror * mbs.GetNodeOutput(node, exu.OutputVariableType.Coordinates)[2]
                  for node, mirror in self._levers]
        tensions = [float(mbs.GetObjectOutput(rope, exu.OutputVariableType.ForceLocal)) for rope in self._ropes]
        return dict(delta_rad=float(delta), torque_Nmm=-float(np.ravel(reaction)[0]), gamma_rad=gammas,
                    tension_N=tensions, coordinates=self._last)

    def _solve_rest(self) -> dict:
        """delta = 0 from the levers on their stops: the tendon stiffness is raised by decades from a
        soft rope, each solve starting from the last, so Newton never sees the full rope force at once."""
        self._last = None
        for stiffness in TENDON_STIFFNESS_RAMP_N:
            for rope in self._ropes:
                self._mbs.SetObjectParameter(rope, "stiffnessPerLength", stiffness)
            state = self._solve(0.0)
        return state

    def torque_curve(self, deltas) -> list[dict]:
        """Static states at the deflections ``deltas`` (rad), reached by continuation from delta = 0."""
        deltas = np.asarray(deltas, float)
        results = {}
        rest = self._solve_rest()
        for side in (deltas[deltas >= 0], deltas[deltas < 0][::-1]):
            self._last = rest["coordinates"]
            results[0.0] = rest
            previous = 0.0
            for delta in side:
                for sub in np.linspace(previous, delta, max(2, int(math.ceil(abs(delta - previous) / 0.05)) + 1))[1:]:
                    state = self._solve(sub)
                results[float(delta)] = state if delta != 0.0 else results[0.0]
                previous = delta
        return [results[float(d)] for d in deltas]
