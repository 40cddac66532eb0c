"""Contacts in any number, on any frame: the formulation over a list.

Two soles and a point contact of a hand on a wall (any normal): the
problem the core writes equals the one the handles define (the NumPy
oracle of ``reference_problem``), and its solution satisfies the
equation of motion with every contact's force and keeps each force in
its cone; contacts are added and removed by name, the sizes following.
"""

import numpy as np
import pinocchio as pin
import pytest
from biped_qp import BipedQp
from reference_problem import differences, reference_problem

from wbc.control import _assembly as core
from wbc.control.contacts import PointContact
from wbc.control.settings import QpConfig
from wbc.control.task_space_qp import TaskSpaceQp
from wbc.control.tasks import (
    ContactForceTask,
    LoadShareTask,
    WrenchRegularizationTask,
)
from wbc.exceptions import InvalidConfig
from wbc.model.robot import SIDES

HAND = "gripper_right_base_link"
#: A wall beside the robot, leaning (its normal not horizontal): the
#: hand's friction pyramid about it.
NORMAL = np.array([0.1, 0.95, 0.2])
MU = 0.6


def _hand_contact(talos, normal=NORMAL):
    return PointContact("right_hand", talos.model.getFrameId(HAND), normal,
                        MU, kp=0.0, kd=10.0)


def _standing(talos, qp, rng=None):
    q, v = talos.reference_state()
    if rng is not None:
        q = pin.integrate(talos.model, q, rng.normal(size=talos.nv) * 0.02)
        v = rng.normal(size=talos.nv) * 0.1
    qp.update_state(q, v)
    for s in SIDES:
        qp.biped.land(s, qp.frame_placement(talos.sole_frame_ids[s]))
    qp.biped.track_com(np.array([np.array(qp.tick.com), np.zeros(3),
                                 np.zeros(3)]))
    qp.biped.orient(np.eye(3))
    qp.biped.share_load(0.5)
    return q, v


def test_three_contacts_columns_and_sizes(talos):
    """x = [dv, w_left, w_right, f_hand]: the columns follow the order of
    addition; removing the hand by name restores the biped's sizes."""
    qp = BipedQp(talos)
    nv = talos.nv
    n, n_eq, n_in = qp.core.sizes()
    assert (n, n_eq) == (nv + 12, 18)
    hand = _hand_contact(talos)
    qp.add_contact(hand)
    assert list(qp.contacts) == ["left", "right", "right_hand"]
    assert [c.column for c in qp.contacts.values()] == [nv, nv + 6, nv + 12]
    assert qp.core.sizes() == (nv + 15, n_eq + 3, n_in + 4)
    assert qp.qp_problem.H.shape == (nv + 15, nv + 15)
    with pytest.raises(InvalidConfig, match="already in the QP"):
        qp.add_contact(_hand_contact(talos))
    with pytest.raises(InvalidConfig, match="add it with add_contact"):
        qp.add_constraint(_hand_contact(talos))
    qp.remove_contact("right_hand")
    assert hand.column == -1
    assert qp.core.sizes() == (n, n_eq, n_in)
    with pytest.raises(InvalidConfig, match="Unknown contact 'right_hand'"):
        qp.remove_contact("right_hand")
    # a contact of another QP is refused
    other = TaskSpaceQp(talos, QpConfig(), dt=1e-3, armature=0.0,
                        backend="proxqp")
    with pytest.raises(InvalidConfig, match="already belongs to a QP"):
        other.add_contact(qp.contacts["left"])


def test_point_contact_cone_is_the_friction_pyramid_about_its_normal(talos):
    """The pyramid rows of a point contact, world forces: the normal push
    and a force at the cone's edge pass, a force past it or pulling
    fails."""
    hand = _hand_contact(talos)
    n = NORMAL / np.linalg.norm(NORMAL)
    assert np.allclose(hand.normal, n)
    t = np.cross(n, [0.0, 0.0, 1.0])
    t /= np.linalg.norm(t)
    assert np.all(hand.force_in_cone(30.0 * n) < 0.0)
    assert np.all(hand.force_in_cone(30.0 * n + 0.99 * MU * 30.0 * t
                                     / np.sqrt(2.0)) <= 0.0)
    assert np.any(hand.force_in_cone(30.0 * n + 1.01 * MU * 30.0 * t) > 0.0)
    assert np.any(hand.force_in_cone(-30.0 * n) > 0.0)
    with pytest.raises(InvalidConfig, match="surface normal"):
        _hand_contact(talos, normal=np.zeros(3))


def test_three_contacts_problem_equals_its_definition(talos):
    """With the hand's point contact on and off, a force task on it and a
    regularisation over all three contacts, the core's QP equals the
    handles' definition evaluated in NumPy."""
    rng = np.random.default_rng(3)
    qp = BipedQp(talos)
    hand = _hand_contact(talos)
    qp.add_contact(hand)
    force = ContactForceTask(hand, 1e-2)
    force.set_target(25.0 * hand.normal)
    qp.add_task(force)
    reg = WrenchRegularizationTask(
        [qp.contacts["left"], hand],
        [qp.biped.wrench.metrics[0], np.diag([1.0, 2.0, 3.0])], 1e-4)
    qp.add_task(reg)
    share = LoadShareTask(qp.contacts["right"], hand, 1e-3)
    share.set_target(0.8)
    qp.add_task(share)
    for on in (False, True):
        _standing(talos, qp, rng)
        if on:
            qp.activate_contact("right_hand",
                                qp.frame_placement(hand.frame_id))
        else:
            qp.deactivate_contact("right_hand")
        assert force.engaged() == on and share.engaged() == on
        qp.assemble()
        diff = differences(qp.problem(), reference_problem(qp))
        assert max(diff.values()) < 1e-9, (on, diff)


def test_three_contacts_solution_dynamics_and_cones(talos):
    """Standing with a hand pushing 30 N on a wall: the solution satisfies
    the whole equation of motion with the three contacts' forces, the
    soles' wrenches are in their cones, the hand's force is in its
    pyramid and near its target, and the weight is carried."""
    qp = BipedQp(talos)
    hand = _hand_contact(talos)
    qp.add_contact(hand)
    # weighed against the soles' corner-force regularisation (a push
    # loads the corners): 1e-2 leaves 2 N of the target to it, 1 leaves
    # a hundredth of that
    force = ContactForceTask(hand, 1.0)
    target = 30.0 * hand.normal
    force.set_target(target)
    qp.add_task(force)
    q, v = _standing(talos, qp)
    qp.biped.share_load(None)
    qp.activate_contact("right_hand", qp.frame_placement(hand.frame_id))
    sol = qp.solve()
    assert sol.status == 0
    assert set(sol.forces) == {"left", "right", "right_hand"}
    assert sol.forces["right_hand"].shape == (3,)
    m = qp.model
    d = m.createData()
    M = pin.crba(m, d, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(m, d, q, v)
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacements(m, d)
    JT = sum(pin.getFrameJacobian(m, d, c.frame_id,
                                  pin.LOCAL_WORLD_ALIGNED)[:c.dim].T
             @ sol.forces[name] for name, c in qp.contacts.items())
    np.testing.assert_allclose(M @ sol.dv + h,
                               np.r_[np.zeros(6), sol.tau] + JT, atol=1e-4)
    for side in SIDES:
        R = d.oMf[talos.sole_frame_ids[side]].rotation
        w = sol.forces[side]
        local = np.r_[R.T @ w[:3], R.T @ w[3:]]
        assert np.all(qp.contacts[side].wrench_cone @ local <= 1e-6)
    f = sol.forces["right_hand"]
    assert np.all(hand.force_in_cone(f) <= 1e-6)
    np.testing.assert_allclose(f, target, atol=0.1)
    fz = sum(sol.forces[n][2] for n in qp.contacts)
    assert fz == pytest.approx(talos.mass * 9.81, rel=1e-3)
    # the hand's point does not accelerate
    a = (pin.getFrameJacobian(m, d, hand.frame_id,
                              pin.LOCAL_WORLD_ALIGNED)[:3] @ sol.dv)
    pin.forwardKinematics(m, d, q, v, 0 * v)
    drift = pin.getFrameClassicalAcceleration(
        m, d, hand.frame_id, pin.LOCAL_WORLD_ALIGNED).linear
    v_hand = pin.getFrameVelocity(m, d, hand.frame_id,
                                  pin.LOCAL_WORLD_ALIGNED).linear
    np.testing.assert_allclose(a + drift, -hand.kd * v_hand, atol=1e-5)


def test_wrench_task_on_a_contact_of_no_qp_is_refused(talos):
    """A force task on a contact not in the QP fails with the contact's
    name, before anything is written out of bounds."""
    qp = BipedQp(talos)
    hand = _hand_contact(talos)
    task = ContactForceTask(hand, 1.0)
    qp.add_task(task)
    qp.add_contact(hand)
    _standing(talos, qp)
    qp.activate_contact("right_hand", qp.frame_placement(hand.frame_id))
    qp.solve()
    qp.remove_contact("right_hand")
    hand._add(np.eye(3), np.zeros(3))  # on, though in no QP
    with pytest.raises(InvalidConfig, match="'right_hand', which is in no QP"):
        qp.assemble()
    assert isinstance(hand, core.Contact)


def test_three_contacts_fallback_keeps_dynamics_and_cones(talos):
    """The reduced QP relaxes every added contact's rows, the hand's
    included: its solution still satisfies the floating-base dynamics
    and keeps the three forces in their cones."""
    qp = BipedQp(talos)
    hand = _hand_contact(talos)
    qp.add_contact(hand)
    _standing(talos, qp, np.random.default_rng(5))
    qp.activate_contact("right_hand", qp.frame_placement(hand.frame_id))
    qp.assemble()
    prob, _ = qp.fallback_problem()
    assert prob.A.shape[0] == qp.n_eq - 6 - 6 - 3  # the contacts' rows
    sol = qp.solve_fallback()
    x = np.r_[sol.dv, sol.w]
    assert prob.violation(x) < 1e-3
    assert np.all(hand.force_in_cone(sol.forces["right_hand"]) <= 1e-6)
