"""The biped's task set on a task-space QP.

The QP alone has no task; the task set adds its named tasks in the order
of the objective's sum, keeps each sole task on exactly while its contact
is off, and is the one way the controller sets targets and weights.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.control.biped_tasks import BipedTasks
from wbc.control.settings import QpConfig
from wbc.control.task_space_qp import TaskSpaceQp
from wbc.model.robot import SIDES


@pytest.fixture()
def qp(talos):
    return TaskSpaceQp(talos, QpConfig(), dt=1e-3, armature=0.0,
                       backend="proxqp")


def test_the_qp_has_no_task_of_its_own_and_the_set_adds_them_in_order(
        talos, qp):
    assert qp.tasks == ()
    tasks = BipedTasks(qp)
    assert qp.tasks == (tasks.com, tasks.soles["left"], tasks.soles["right"],
                        tasks.torso, tasks.base, tasks.angular_momentum,
                        tasks.posture, tasks.wrench, tasks.load_share,
                        tasks.inertial_torque)
    cfg = qp.config
    assert (tasks.com.weight, tasks.torso.weight, tasks.base.weight,
            tasks.soles["left"].weight) == (cfg.w_com, cfg.w_torso,
                                            cfg.w_base, cfg.w_swing)
    # no contact yet: both soles are held by their tasks
    assert all(tasks.soles[s].active for s in SIDES)


def test_without_unloaded_joints_weight_no_inertial_torque_task(talos):
    tasks = BipedTasks(TaskSpaceQp(
        talos, QpConfig(w_inertial_torque=0.0), dt=1e-3, armature=0.0,
        backend="proxqp"))
    assert tasks.inertial_torque not in tasks._qp.tasks


def test_a_sole_is_held_by_its_contact_or_by_its_task(talos, qp):
    tasks = BipedTasks(qp)
    q, v = talos.reference_state()
    qp.update_state(q, v)
    poses = {s: qp.frame_placement(talos.sole_frame_ids[s]) for s in SIDES}
    for s in SIDES:
        tasks.land(s, poses[s])
    assert qp.stance == {"left": True, "right": True}
    assert not any(tasks.soles[s].active for s in SIDES)
    tasks.lift("right")
    assert qp.stance == {"left": True, "right": False}
    assert tasks.soles["right"].active
    tasks.track_swing("right", poses["right"], np.ones(6), np.zeros(6))
    assert tasks.soles["right"].transform.isApprox(poses["right"])
    np.testing.assert_array_equal(tasks.soles["right"].velocity, np.ones(6))
    tasks.land("right", poses["right"])
    assert tasks.soles["right"].transform is None  # the target cleared


def test_targets_and_weights_reach_the_tasks(talos, qp):
    tasks = BipedTasks(qp)
    target = np.arange(9.0).reshape(3, 3)
    tasks.track_com(target)
    np.testing.assert_array_equal(tasks.com.position, target[0])
    np.testing.assert_array_equal(tasks.com.velocity, target[1])
    np.testing.assert_array_equal(tasks.com.acceleration, target[2])
    R = pin.rpy.rpyToMatrix(0.0, 0.0, 0.3)
    tasks.orient(R)
    np.testing.assert_allclose(tasks.torso.rotation, R)
    np.testing.assert_allclose(tasks.base.rotation, R)
    # the same array again is not set again (one target per contact
    # state): a change in place shows it
    R[:] = np.eye(3)
    tasks.orient(R)
    assert not np.allclose(tasks.torso.rotation, np.eye(3))
    tasks.orient(np.eye(3))
    np.testing.assert_allclose(tasks.torso.rotation, np.eye(3))
    tasks.weigh_orientation(500.0, 400.0)
    assert (tasks.torso.weight, tasks.base.weight) == (500.0, 400.0)
    tasks.share_load(0.25)
    assert tasks.load_share.share == 0.25
    tasks.share_load(None)
    assert tasks.load_share.share is None
