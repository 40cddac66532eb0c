"""The MuJoCo plant's slots rebuilt contact by contact, the tests' reference.

MuJoCo's own ``mj_contactForce`` for each contact of the last step,
rotated to the world by the contact frame (the force on the foot: negated
when the foot is the contact's ``geom[0]``), each contact given to the
nearest (horizontally) of its foot's slots, whose home points come from
Pinocchio's sole frames at ``q`` (the step's start configuration).
"""

import mujoco
import numpy as np
import pinocchio as pin

from wbc.model.robot import SIDES
from wbc.simulation.plant_base import sole_points


def slots_per_contact(plant, q, flat=True):
    """Slot forces and points of the plant's last step, (P, 3) each.

    A slot's point is its contacts' position weighted by their normal
    forces: the vertical ones (``flat``), else each contact's own normal
    force (a riser's is horizontal).
    """
    m, d, robot = plant.mj_model, plant.mj_data, plant.robot
    data = plant.model.createData()
    pin.framesForwardKinematics(plant.model, data, q)
    in_sole = sole_points(robot.description.sole_corners_in_sole,
                          plant.points_per_foot)
    oMf = [data.oMf[robot.sole_frame_ids[side]] for side in SIDES]
    homes = np.vstack([in_sole @ f.rotation.T + f.translation for f in oMf])
    n = plant.points_per_foot
    forces = np.zeros((plant.n_points, 3))
    fn = np.zeros(plant.n_points)
    moments = np.zeros((plant.n_points, 3))
    foot_of = {int(g): k for k, geoms in enumerate(plant._foot_geoms)
               for g in np.atleast_1d(geoms)}
    for i in range(d.ncon):
        c = d.contact[i]
        local = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, local)
        world = c.frame.reshape(3, 3).T @ local[:3]
        g0, g1 = int(c.geom[0]), int(c.geom[1])
        if g1 in foot_of:
            foot = foot_of[g1]
        else:
            foot, world = foot_of[g0], -world
        own = homes[foot * n:(foot + 1) * n]
        slot = foot * n + int(np.argmin(
            np.sum((own[:, :2] - c.pos[:2]) ** 2, axis=1)))
        normal = world[2] if flat else local[0]
        forces[slot] += world
        fn[slot] += normal
        moments[slot] += normal * c.pos
    points = homes.copy()
    loaded = fn > 0.0
    points[loaded] = moments[loaded] / fn[loaded, None]
    return forces, points
