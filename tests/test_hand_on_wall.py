"""Talos standing with one hand on a wall, in both plants.

The wall is a vertical plane of the terrain (:class:`~wbc.terrain.Wall`)
beside the robot; the plants' touch point is the right gripper's origin.
A position task brings the hand to the wall; when the plant measures the
touch, the hand's point contact (a 3-D force in its friction pyramid
about the wall's normal) is added to the QP and a force task asks for a
push of ``PUSH`` newtons. Judged on the plant's truth: the wall's measured
force inside its friction cone and near the push held for ``HOLD``
seconds, the QP's force matching the plant's, the robot standing (base
height, CoM over the support, soles not slipping).
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.control.biped_tasks import BipedTasks
from wbc.control.contacts import PointContact
from wbc.control.settings import ControllerConfig
from wbc.control.task_space_qp import TaskSpaceQp
from wbc.control.tasks import POSITION, ContactForceTask, FrameTask
from wbc.geometry import point_in_polygon, support_polygon
from wbc.model.robot import SIDES
from wbc.simulation.plant_base import PlantSettings, TouchPoint
from wbc.simulation.plants import make_plant
from wbc.terrain import Terrain, Wall

pytestmark = pytest.mark.slow

HAND = "gripper_right_base_link"
#: The wall's face: the plane y = WALL_Y, its normal +y (towards the robot).
WALL_Y = -0.50
#: Push asked of the hand on the wall, in [N]; ramp time, hold, in [s].
#: (30 N is beyond the reached arm: arm_right_2_joint, the shoulder's
#: roll, saturates at its 22 N.m with about 25 N on the wall.)
PUSH, RAMP, HOLD = 20.0, 0.3, 1.5
#: Time allowed for the hand to reach the wall, in [s].
REACH = 1.5
#: Plant friction coefficient (both plants).
MU_PLANT = 0.8


def _smooth(s):
    """Min-jerk profile on [0, 1] and its first two derivatives."""
    s = min(max(s, 0.0), 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3
            + 30 * s**4, 60 * s - 180 * s**2 + 120 * s**3)


def _stand_with_hand(talos, engine):
    """Run the scenario; per tick after the push is up: plant force, QP
    force; and the plant's truth of standing."""
    cfg = ControllerConfig.for_robot(talos)
    dt = 1e-3
    wall = Wall(x=0.1, y=WALL_Y, yaw=math.pi / 2, width=1.0, height=1.6)
    plant = make_plant(engine, talos, PlantSettings(
        dt=dt, mu=MU_PLANT, terrain=Terrain(walls=(wall,)),
        touch_points=(TouchPoint(HAND),)))
    qp = TaskSpaceQp(talos, cfg.qp, dt=dt, armature=cfg.armature,
                     backend=cfg.qp_backend)
    biped = BipedTasks(qp)
    fid = talos.model.getFrameId(HAND)
    hand = PointContact("right_hand", fid, wall.normal,
                        cfg.qp.mu / math.sqrt(2.0), cfg.qp.kp_contact,
                        cfg.qp.kd_contact)
    qp.add_contact(hand)
    push = ContactForceTask(hand, 1.0)
    qp.add_task(push)
    reach = FrameTask(fid, 100.0, 20.0, 1e3, POSITION, "right_hand")
    qp.add_task(reach)

    q, v = plant.q, plant.v
    qp.update_state(q, v)
    soles0 = {s: qp.frame_placement(talos.sole_frame_ids[s])
              for s in SIDES}
    for s in SIDES:
        biped.land(s, soles0[s])
    com0 = np.array(qp.tick.com)
    biped.track_com(np.array([com0, np.zeros(3), np.zeros(3)]))
    biped.orient(np.eye(3))
    biped.share_load(0.5)
    base0 = float(q[2])
    start = qp.frame_placement(fid)
    goal = start.translation.copy()
    goal[1] = WALL_Y - 0.01  # just behind the face: the hand touches
    t_touch = None
    held, truth = [], []
    t, tick = 0.0, 0
    while True:
        qp.update_state(q, v)
        if t_touch is None:
            s, ds, dds = _smooth(t / REACH)
            d = goal - start.translation
            reach.set_target(pin.SE3(start.rotation,
                                     start.translation + s * d),
                             np.r_[ds / REACH * d, np.zeros(3)],
                             np.r_[dds / REACH**2 * d, np.zeros(3)])
            touch = plant.touch_forces[0] @ wall.normal
            if touch > 1.0:
                t_touch = t
                reach.active = False
                biped.share_load(None)
                qp.activate_contact("right_hand", qp.frame_placement(fid))
            elif t > REACH + 0.5:
                raise AssertionError(
                    f"{engine}: the hand did not reach the wall in "
                    f"{t:.2f} s")
        if t_touch is not None:
            ramp = min((t - t_touch) / RAMP, 1.0)
            push.set_target(ramp * PUSH * wall.normal)
        sol = qp.solve()
        out = plant.step(sol.tau)
        q, v, t = out.q, out.v, out.t
        if t_touch is not None and t - t_touch > RAMP:
            held.append((plant.touch_forces[0].copy(),
                         sol.forces["right_hand"].copy()))
            if t - t_touch > RAMP + HOLD:
                break
        if tick % 20 == 0:
            truth.append(_truth(talos, q, soles0))
        tick += 1
    return wall, np.array(held), truth, base0, q


def _truth(talos, q, soles0):
    """Base height, whether the CoM is over the support polygon of the
    soles, and the soles' largest displacement, from the plant's q."""
    m = talos.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    com = pin.centerOfMass(m, d, q)
    soles = [d.oMf[talos.sole_frame_ids[s]] for s in SIDES]
    poly = support_polygon(soles, talos.description.sole_corners_in_sole)
    slip = max(float(np.linalg.norm(o.translation - soles0[s].translation))
               for o, s in zip(soles, SIDES))
    return float(q[2]), bool(point_in_polygon(com[:2], poly)), slip


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
def test_talos_stands_with_a_hand_on_a_wall(talos, engine):
    wall, held, truth, base0, q = _stand_with_hand(talos, engine)
    n = wall.normal
    f_plant, f_qp = held[:, 0], held[:, 1]
    normal = f_plant @ n
    tangent = np.linalg.norm(f_plant - normal[:, None] * n, axis=1)
    # the wall pushes, inside its friction cone, every tick of the hold
    assert np.all(normal > 0.0), normal.min()
    assert np.all(tangent <= MU_PLANT * normal), (tangent / normal).max()
    # a meaningful push, held: within 10 % of the asked one every tick
    assert np.all(np.abs(normal - PUSH) < 0.1 * PUSH), (normal.min(),
                                                         normal.max())
    # the QP's force is the plant's, within 15 % of the push every tick
    err = np.linalg.norm(f_qp - f_plant, axis=1)
    assert err.max() < 0.15 * PUSH, (err.mean(), err.max())
    # standing, on the plant's truth
    heights, over, slips = zip(*truth)
    assert min(heights) > base0 - 0.03 and all(over)
    assert max(slips) < 5e-3, max(slips)
    # the figures of docs/engines.md (shown with pytest -s)
    print(f"\n{engine}: wall force {normal.min():.2f}-{normal.max():.2f} N "
          f"along its normal, tangential/normal <= "
          f"{(tangent / normal).max():.3f}, |QP - plant| <= "
          f"{err.max():.3f} N (mean {err.mean():.3f}), base "
          f"{(base0 - min(heights)) * 1e3:.1f} mm lower, soles moved "
          f"<= {max(slips) * 1e3:.2f} mm")
