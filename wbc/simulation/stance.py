"""A standing configuration on terrain: each sole flat on the surface under it.

:func:`stance_on_terrain` moves the soles of a configuration (e.g. the
robot's reference state) onto the terrain by inverse kinematics: each
sole's centre goes to the surface under it and its sole plane onto that
surface (the foot pitched with an incline), its yaw kept; the base keeps its
orientation and horizontal position, its height and the joints move. It
is how a test or a walk starts a robot standing on stairs or a slope; a
walk on terrain that starts on the floor needs none (the gait's first
footholds are on the floor).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidState
from ..model.robot import SIDES, RobotModel
from ..terrain import FLOOR, Terrain

#: Pose residual below which the soles count as resting, in [m] and [rad].
STANCE_TOLERANCE = 1e-9


def soles_on_floor(robot: RobotModel, q: npt.ArrayLike,
                   terrain: Terrain) -> bool:
    """Whether both soles' centres at ``q`` lie over the bare floor."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, float))
    centre = robot.description.sole_center_in_sole
    return all(terrain.surface_at(
        data.oMf[robot.sole_frame_ids[s]].act(centre)[:2]) is FLOOR
        for s in SIDES)


def start_state(robot: RobotModel, terrain: Terrain
                ) -> tuple[np.ndarray, np.ndarray]:
    """The robot's reference state at rest, standing on the terrain.

    The reference state itself when both soles are over the floor (a
    walk that starts before the stairs: unchanged from flat ground),
    else :func:`stance_on_terrain` of it.

    Returns:
        ``(q, v)``, shapes (nq,) and (nv,).
    """
    q, v = robot.reference_state()
    if terrain.flat or soles_on_floor(robot, q, terrain):
        return q, v
    return stance_on_terrain(robot, q, terrain), v


def sole_targets(robot: RobotModel, q: npt.ArrayLike, terrain: Terrain,
                 ground_height: float = 0.0) -> dict[str, pin.SE3]:
    """Where each sole rests on the terrain, starting from ``q``.

    The sole centre's horizontal position is kept and put on the surface
    under it; the sole's z axis becomes the surface normal, its heading
    (yaw) kept.

    Args:
        robot: The robot.
        q: Configuration, shape (nq,).
        terrain: The ground.
        ground_height: Offset of the whole terrain, in [m].

    Returns:
        The world placement of each side's sole frame.
    """
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, float))
    centre = robot.description.sole_center_in_sole
    out = {}
    for side in SIDES:
        oMf = data.oMf[robot.sole_frame_ids[side]]
        c = oMf.act(centre)
        s = terrain.surface_at(c[:2])
        n = s.normal
        x = oMf.rotation[:, 0].copy()
        x[2] = 0.0
        x /= np.linalg.norm(x)
        x = x - n * (n @ x)
        x /= np.linalg.norm(x)
        rot = np.column_stack([x, np.cross(n, x), n])
        target_c = np.array([c[0], c[1], float(s.z(c[0])) + ground_height])
        out[side] = pin.SE3(rot, target_c - rot @ centre)
    return out


def stance_on_terrain(robot: RobotModel, q_start: npt.ArrayLike,
                      terrain: Terrain, *, ground_height: float = 0.0,
                      iterations: int = 50) -> np.ndarray:
    """``q`` with both soles resting flat on the terrain under them.

    Damped Gauss-Newton on the two soles' placement errors (12
    residuals) over the base height and the joints, the base orientation
    and horizontal position fixed. A configuration whose soles already
    rest (e.g. the reference state on the floor) is returned unchanged.

    Args:
        robot: The robot.
        q_start: Start configuration, shape (nq,).
        terrain: The ground.
        ground_height: Offset of the whole terrain, in [m].
        iterations: Iteration budget.

    Returns:
        The configuration, shape (nq,).

    Raises:
        InvalidState: The soles cannot reach their surfaces (residual over
            1 mm after the iterations, e.g. a rise beyond the legs).
    """
    model, data = robot.model, robot.model.createData()
    q: np.ndarray = np.array(q_start, dtype=float)
    targets = sole_targets(robot, q, terrain, ground_height)
    frames = [robot.sole_frame_ids[s] for s in SIDES]
    free = np.r_[2, np.arange(6, model.nv)]
    for _ in range(iterations):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        res, rows = [], []
        for side, fid in zip(SIDES, frames):
            err = targets[side].actInv(data.oMf[fid])
            res.append(pin.log6(err).vector)
            jlog = pin.Jlog6(err)
            rows.append(jlog @ pin.getFrameJacobian(model, data, fid,
                                                    pin.LOCAL))
        r = np.concatenate(res)
        if np.max(np.abs(r)) < STANCE_TOLERANCE:
            return q
        jac = np.vstack(rows)[:, free]
        dq = np.zeros(model.nv)
        dq[free] = -np.linalg.solve(jac.T @ jac + 1e-8 * np.eye(len(free)),
                                    jac.T @ r)
        q = np.asarray(pin.integrate(model, q, dq))
    if np.max(np.abs(r)) > 1e-3:
        raise InvalidState(
            f"Robot '{robot.name}': the soles cannot rest on the terrain "
            f"under them (pose residual {np.max(np.abs(r)):.3g} after "
            f"{iterations} iterations)")
    return q
