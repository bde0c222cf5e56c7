"""The VS-Wrist over its whole workspace (seed 001, Fig. 5: +-90 deg about z_b): for each preload and
each posture of a grid in u = (alpha_y, alpha_z), whether the open-loop command of Sect. 6 (motors at
the eq 22 references) holds the coupler there, which limit stops it when not, and the stiffness,
motor torque, tendon and payload quantities where it does.

A grid posture is *reachable* at a preload when it lies inside the tilt cap and the parametrisation,
the unloaded equilibrium with the motors at eq 22 exists, is stable and inside every limit of
:data:`ctedesign.wrist.kinematics.MECHANISM_LIMITS` that stops (the motors can deliver its torques).
The grid is solved outwards from the neutral posture, each equilibrium started from that of a solved
reachable neighbour (:meth:`ctedesign.wrist.statics.Wrist.equilibrium` continues from there when a
direct Newton start fails), so the map is the continuation of the neutral posture's branch.
"""

import math

import numpy as np

from ..errors import CtedesignError, DesignError
from ..units import finite_or_none
from .control import motor_references
from .kinematics import MECHANISM_LIMITS, PostureLimitError, coupler_transform
from .statics import saturation_preload

#: most grid postures per preload (a guard against a mistyped step)
MAX_GRID_POINTS = 40_000
#: most postures of one workspace run, over all its preloads
MAX_WORKSPACE_POSTURES = 4 * MAX_GRID_POINTS
#: quantities of each map, with their units (None where the posture is not reachable)
QUANTITIES = {
    "stiffness_min_Nmm_per_rad": "smallest eigenvalue of K_u at the unloaded equilibrium",
    "stiffness_max_Nmm_per_rad": "largest eigenvalue of K_u",
    "motor_torque_margin_Nmm": "motor torque limit minus the largest transmission torque",
    "min_tendon_tension_N": "smallest tension of the six tendon branches",
    "tendon_slack_margin_rad": "deflection left before an antagonist branch goes slack",
    "drift_rad": "rotation of the coupler from the reference posture to the unloaded equilibrium",
    "load_deflection_rad": "payload deflection |u_loaded - u_unloaded| (as `wrist stiffness`)",
    "load_rotation_rad": "payload deflection as the angle of the coupler's rotation (coordinate-free)",
}


def grid_axis(limit_rad: float, step_rad: float) -> np.ndarray:
    """Symmetric grid -k step .. k step (rad) with k step <= ``limit_rad``, 0 included."""
    count = int(math.floor(limit_rad / step_rad + 1e-9))
    return step_rad * np.arange(-count, count + 1)


def posture_state(wrist, posture, preload: float, payload=None, start=None, previous_motors=None,
                  load_offset=None) -> dict:
    """Everything the map shows at one posture u (rad) and preload (rad): ``limit`` (None when
    reachable, else the key of the stopping limit) and ``message``, the motor references (rad), the
    unloaded equilibrium (rad), K_u eigenvalues (N*mm/rad), the limit margins of
    :meth:`~ctedesign.wrist.statics.Wrist.limit_margins` and, with ``payload``, the loaded
    equilibrium, its deflection (rad) and ``loaded_limit`` when the loaded coupler has none.
    ``start``, ``previous_motors``, ``load_offset``: the unloaded equilibrium's start (rad), the last
    motor references of a path (rad) and the guess of u_loaded - u_unloaded (rad), e.g. from a
    solved neighbour."""
    posture = np.asarray(posture, float)
    out = dict(posture_rad=posture.tolist(), preload_rad=float(preload), limit=None, message="")
    try:
        coupler_transform(wrist.geometry, posture)
        motors = motor_references(wrist.geometry, posture, preload, previous=previous_motors)
        unloaded = wrist.equilibrium(motors, None, start=posture if start is None else start)
    except PostureLimitError as error:
        return dict(out, limit=error.limit, message=str(error))
    margins = wrist.limit_margins(unloaded, motors)
    stiffness = wrist.stiffness(unloaded, motors)
    out.update(motor_angles_rad=motors.tolist(), unloaded_posture_rad=unloaded.tolist(),
               drift_rad=rotation_between(wrist.geometry, posture, unloaded),
               stiffness_eigenvalues_Nmm_per_rad=np.linalg.eigvalsh(stiffness).tolist(), **margins)
    limit = wrist.transmission.motor_torque_limit_Nmm
    if margins["motor_torque_margin_Nmm"] < -1e-9 * limit:  # the tolerance of `wrist stiffness`
        return dict(out, limit="motor_torque", message=(
            f"a motor needs {limit - margins['motor_torque_margin_Nmm']:.1f} N*mm, above the motor limit "
            f"{limit:g} N*mm"))
    if payload is not None and payload.mass_t > 0:
        try:
            guess = unloaded if load_offset is None else unloaded + np.asarray(load_offset, float)
            loaded = wrist.equilibrium(motors, payload, start=guess)
        except PostureLimitError as error:
            out.update(loaded_limit=error.limit, loaded_message=str(error))
        else:
            out.update(loaded_limit=None, loaded_posture_rad=loaded.tolist(),
                       load_deflection_rad=float(np.linalg.norm(loaded - unloaded)),
                       load_rotation_rad=rotation_between(wrist.geometry, unloaded, loaded),
                       loaded_motor_torque_margin_Nmm=wrist.limit_margins(loaded, motors)["motor_torque_margin_Nmm"])
    return out


def rotation_between(geometry, first, second) -> float:
    """Angle (rad) of the rotation taking the coupler at posture ``first`` to ``second`` (rad)."""
    relative = coupler_transform(geometry, first)[:3, :3].T @ coupler_transform(geometry, second)[:3, :3]
    return math.acos(max(-1.0, min(1.0, (np.trace(relative) - 1.0) / 2.0)))


def workspace_map(study, preloads, step_rad: float, with_payload: bool = True, progress=None) -> dict:
    """Maps over the grid of u = (alpha_y, alpha_z) in [-tilt_limit, tilt_limit]^2 (step ``step_rad``)
    for each preload (rad): per posture the limit that stops it (None if reachable) and the
    :data:`QUANTITIES` (None where unreachable; arrays indexed [alpha_y][alpha_z]), per preload the
    counts of each limit. ``progress(done, total)`` after each posture."""
    wrist = study.wrist
    if not (math.isfinite(step_rad) and step_rad > 0):
        raise DesignError(f"the workspace grid step must be positive (an angle), got {step_rad!r} rad")
    per_axis = 2 * math.floor(wrist.geometry.tilt_limit_rad / step_rad + 1e-9) + 1  # before allocating it
    if per_axis**2 > MAX_GRID_POINTS:
        raise DesignError(f"the workspace step {math.degrees(step_rad):g} deg gives {per_axis**2} postures per "
                          f"preload; at most {MAX_GRID_POINTS} (use a larger step)")
    if per_axis**2 * len(preloads) > MAX_WORKSPACE_POSTURES:
        raise DesignError(f"{len(preloads)} preloads of {per_axis**2} postures each are {per_axis**2 * len(preloads)} "
                          f"postures; at most {MAX_WORKSPACE_POSTURES} in one run (fewer preloads or a larger step)")
    axis = grid_axis(wrist.geometry.tilt_limit_rad, step_rad)
    highest = wrist.transmission.deflection_range_rad
    for preload in preloads:
        if not (math.isfinite(preload) and 0 <= preload <= highest):
            raise DesignError(f"preload {preload!r} rad must lie in [0, {highest:.4f}] rad (the lever travel)")
    payload = study.payload if with_payload and study.payload.mass_t > 0 else None
    center = axis.size // 2
    order = sorted(np.ndindex(axis.size, axis.size), key=lambda ij: ((ij[0] - center)**2 + (ij[1] - center)**2, ij))
    total, done = len(order) * len(preloads), 0
    maps = []
    for preload in preloads:
        states = {}
        for i, j in order:
            posture = np.array([axis[i], axis[j]])
            start, motors, offset = posture, None, None
            neighbour = _solved_neighbour(states, i, j, center)
            if neighbour is not None:
                start = np.asarray(neighbour["unloaded_posture_rad"]) + posture - np.asarray(neighbour["posture_rad"])
                motors = neighbour["motor_angles_rad"]
                if "loaded_posture_rad" in neighbour:
                    offset = np.subtract(neighbour["loaded_posture_rad"], neighbour["unloaded_posture_rad"])
            try:
                states[i, j] = posture_state(wrist, posture, preload, payload, start, motors, offset)
            except CtedesignError as error:  # a solver failure not attributable to a limit
                states[i, j] = dict(posture_rad=posture.tolist(), preload_rad=float(preload), limit="solver",
                                    message=str(error))
            done += 1
            if progress:
                progress(done, total)
        maps.append(_grid_of(states, axis.size, preload))
    return dict(alpha_y_rad=axis.tolist(), alpha_z_rad=axis.tolist(), step_rad=float(step_rad),
                tilt_limit_rad=wrist.geometry.tilt_limit_rad, payload=payload is not None,
                saturation_preload_rad=saturation_preload(wrist.transmission),
                limits={key: dict(bounds=limit.bounds, source=limit.source, stops=limit.stops)
                        for key, limit in MECHANISM_LIMITS.items()},
                maps=maps)


def _solved_neighbour(states, i, j, center):
    """The reachable solved grid neighbour of (i, j) nearest the neutral posture, or None."""
    candidates = [(abs(i + di - center) + abs(j + dj - center), states[i + di, j + dj])
                  for di in (-1, 0, 1) for dj in (-1, 0, 1)
                  if (di or dj) and (i + di, j + dj) in states and states[i + di, j + dj]["limit"] is None]
    return min(candidates, key=lambda c: c[0])[1] if candidates else None


def _grid_of(states, size, preload) -> dict:
    limits = [[states[i, j]["limit"] for j in range(size)] for i in range(size)]
    grid = dict(preload_rad=float(preload), limit=limits,
                reachable=[[limit is None for limit in row] for row in limits],
                loaded_limit=[[states[i, j].get("loaded_limit") for j in range(size)] for i in range(size)])
    for name in QUANTITIES:
        grid[name] = [[_quantity(states[i, j], name) for j in range(size)] for i in range(size)]
    counts = {}
    for row in limits:
        for limit in row:
            counts[limit or "reachable"] = counts.get(limit or "reachable", 0) + 1
    grid["counts"] = counts
    grid["examples"] = {}
    for key in sorted(states):  # one message per limit, the posture nearest the neutral one
        state = states[key]
        if state["limit"] and (state["limit"] not in grid["examples"]
                               or _radius(state) < _radius(grid["examples"][state["limit"]])):
            grid["examples"][state["limit"]] = dict(posture_rad=state["posture_rad"], message=state["message"])
    return grid


def _radius(state) -> float:
    return float(np.hypot(*state["posture_rad"]))


def _quantity(state, name):
    """One map value, None where the posture is not reachable (JSON has no NaN)."""
    if state["limit"] is not None:
        return None
    if name == "stiffness_min_Nmm_per_rad":
        return state["stiffness_eigenvalues_Nmm_per_rad"][0]
    if name == "stiffness_max_Nmm_per_rad":
        return state["stiffness_eigenvalues_Nmm_per_rad"][1]
    return finite_or_none(state.get(name))
