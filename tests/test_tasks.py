"""Every task of the QP: Jacobian and drift against finite differences,
zero error at the target, targets copied, objective consistent.

The tasks are the compiled core's objects: the Jacobians, drifts and
references checked here are the ones the QP's loop writes. The cases
below build each task type from the biped's tasks on a QP (so with its
gains from ``QpConfig``); a new task class must be added to ``CASES``
(checked by ``test_every_task_class_is_covered``).
"""

import inspect
import math

import numpy as np
import pinocchio as pin
import pytest
from biped_qp import BipedQp

from wbc.control import _assembly as core
from wbc.control import tasks as tasks_module
from wbc.control.contacts import PointContact
from wbc.control.settings import QpConfig
from wbc.control.tasks import (
    POSITION,
    AngularMomentumTask,
    ComTask,
    ContactForceTask,
    FrameTask,
    InertialTorqueTask,
    LoadShareTask,
    OrientationTask,
    PostureTask,
    SoleTask,
    Task,
    WrenchRegularizationTask,
)
from wbc.control.tick import frame_placement, make_tick
from wbc.exceptions import InvalidConfig
from wbc.model.robot import SIDES

EPS = 1e-6


@pytest.fixture(scope="module")
def qp(talos):
    return BipedQp(talos)


def _state(talos, seed=42, scale=0.3):
    rng = np.random.default_rng(seed)
    q, _ = talos.reference_state()
    q = pin.integrate(talos.model, q, rng.normal(size=talos.nv) * 0.05)
    return q, rng.normal(size=talos.nv) * scale


def _at(model, q, v, wrenches=None):
    st = make_tick(model)
    st.update(q, v)
    if wrenches is not None:
        st.wrenches = wrenches
    return st


# Each case: (task from the qp, set its target to the state's own value
# -- zero error --, a mutable target to check copying or None)
def _com(qp, st):
    t = qp.biped.com
    t.set_target(st.com.copy(), st.vcom.copy())
    return t


def _sole(qp, st):
    t = qp.biped.soles["left"]
    t.set_target(frame_placement(st, t.frame_id))
    return t


def _torso(qp, st):
    t = qp.biped.torso
    t.set_target(st.frame_rotation(t.frame_id).copy())
    return t


def _base(qp, st):
    t = qp.biped.base
    t.set_target(st.frame_rotation(t.frame_id).copy())
    return t


def _hand(qp, st):
    """A frame task on any frame of the model: a hand's position."""
    fid = qp.model.getFrameId("arm_left_7_link")
    t = FrameTask(fid, 10.0, 5.0, 1.0, POSITION, "hand")
    t.set_target(frame_placement(st, fid))
    return t


def _momentum(qp, st):
    t = qp.biped.angular_momentum
    t.set_target(st.hg[3:].copy())
    return t


def _posture(qp, st):
    t = qp.biped.posture
    t.set_target(st.q.copy())
    return t


def _load_share(qp, st):
    for s in SIDES:
        qp.biped.land(s, pin.SE3.Identity())
    t = qp.biped.load_share
    t.set_target(0.3)
    w = np.zeros((2, 6))
    w[:, 2] = (0.3 * 800.0, 0.7 * 800.0)  # 30 % on the left
    st.wrenches = w
    return t


def _wrench(qp, st):
    st.wrenches = np.zeros((2, 6))  # the regularisation's target
    return qp.biped.wrench


def _inertial(qp, st):
    return qp.biped.inertial_torque


def _contact_force(qp, st):
    """A force task on a third contact: a hand's point on a wall."""
    fid = qp.model.getFrameId("arm_right_7_link")
    hand = qp.contacts.get("hand")  # the qp is the module's
    if hand is None:
        hand = PointContact("hand", fid, (0.0, 1.0, 0.0), 0.5, 0.0, 10.0)
        qp.add_contact(hand)
    qp.activate_contact("hand", frame_placement(st, fid))
    t = ContactForceTask(hand, 0.5)
    t.set_target((3.0, 25.0, -2.0))
    w = np.zeros(15)  # the two soles' wrenches, the hand's force
    w[12:] = t.target
    st.wrenches = w
    return t


CASES = {"com": _com, "sole": _sole, "torso": _torso, "base": _base,
         "hand": _hand, "angular_momentum": _momentum, "posture": _posture,
         "load_share": _load_share, "wrench_regularization": _wrench,
         "inertial_torque": _inertial, "contact_force": _contact_force}
# error of what: configuration (J = de/dq), velocity (J = de/dv) or the
# wrenches (J = de/dw)
ERROR_OF = {ComTask: "q", SoleTask: "q", OrientationTask: "q",
            FrameTask: "q", PostureTask: "q", AngularMomentumTask: "v",
            LoadShareTask: "wrenches", WrenchRegularizationTask: "wrenches",
            ContactForceTask: "wrenches", InertialTorqueTask: "dv"}


def test_every_task_class_is_covered(talos, qp):
    classes = {c for _, c in inspect.getmembers(tasks_module, inspect.isclass)
               if issubclass(c, core.Task) and c is not Task}
    assert classes == set(ERROR_OF)
    q, v = _state(talos)
    st = _at(qp.model, q, v)
    assert {type(make(qp, st)) for make in CASES.values()} == classes


@pytest.mark.parametrize("name", CASES)
def test_jacobian_against_finite_differences(talos, qp, name):
    """J times a direction equals the derivative of the error along it
    (central differences; at the target, where the orientation errors'
    derivative is exactly the angular velocity)."""
    rng = np.random.default_rng(7)
    model = qp.model
    q, v = _state(talos)
    st = _at(model, q, v)
    task = CASES[name](qp, st)
    J = task.compute_jacobian(st)
    kind = ERROR_OF[type(task)]
    if kind == "dv":  # an acceleration-level quantity, M_JJ dv_J / tau_max
        M = pin.crba(model, model.createData(), q)
        M = np.triu(M) + np.triu(M, 1).T
        cols = task.columns
        expected = np.zeros((task.dim, model.nv))
        expected[:, cols] = M[np.ix_(cols, cols)] / qp.tau_max[
            cols - 6][:, None]
        np.testing.assert_allclose(J, expected, atol=1e-10)
        return
    if kind == "q":
        d = rng.normal(size=model.nv)
        e_plus = task.compute_error(_at(model, pin.integrate(
            model, q, d * EPS), v))
        e_minus = task.compute_error(_at(model, pin.integrate(
            model, q, -d * EPS), v))
    elif kind == "v":
        d = rng.normal(size=model.nv)
        e_plus = task.compute_error(_at(model, q, v + d * EPS))
        e_minus = task.compute_error(_at(model, q, v - d * EPS))
    else:
        w = np.array(st.wrenches)
        d = rng.normal(size=len(w)) * 100.0
        e_plus = task.compute_error(_at(model, q, v, w + d * EPS))
        e_minus = task.compute_error(_at(model, q, v, w - d * EPS))
    assert J.shape == (task.dim, len(st.wrenches) if kind == "wrenches"
                       else model.nv)
    fd = (e_plus - e_minus) / (2 * EPS)
    np.testing.assert_allclose(J @ d, fd, atol=1e-5 * max(1.0, np.abs(
        fd).max()))


@pytest.mark.parametrize("name", CASES)
def test_drift_against_finite_differences(talos, qp, name):
    """J a + drift equals d/dt (J v) along (q + v dt, v + a dt)."""
    rng = np.random.default_rng(11)
    model = qp.model
    q, v = _state(talos)
    st = _at(model, q, v)
    task = CASES[name](qp, st)
    if task.kind == core.WRENCHES or ERROR_OF[type(task)] == "dv":
        return  # no motion term, or no velocity-level error
    drift = task.compute_drift(st)
    assert drift.shape == (task.dim,)
    a = rng.normal(size=model.nv)

    def jv(q, v):
        s = _at(model, q, v)
        return task.compute_jacobian(s) @ v

    fd = (jv(pin.integrate(model, q, v * EPS), v + a * EPS)
          - jv(pin.integrate(model, q, -v * EPS), v - a * EPS)) / (2 * EPS)
    np.testing.assert_allclose(task.compute_jacobian(st) @ a + drift, fd,
                               atol=1e-5 * max(1.0, np.abs(fd).max()))


@pytest.mark.parametrize("name", CASES)
def test_zero_error_at_the_target(talos, qp, name):
    q, v = _state(talos)
    st = _at(qp.model, q, v)
    task = CASES[name](qp, st)
    np.testing.assert_allclose(task.compute_error(st), 0.0, atol=1e-9)


@pytest.mark.parametrize("name", CASES)
def test_targets_are_copied(talos, qp, name):
    """Mutating what was passed to set_target leaves the task unchanged."""
    q, v = _state(talos)
    st = _at(qp.model, q, v)
    task = CASES[name](qp, st)
    if isinstance(task, ComTask):
        args = [st.com.copy(), np.ones(3), np.ones(3)]
    elif isinstance(task, OrientationTask):
        args = [st.frame_rotation(task.frame_id).copy()]
    elif isinstance(task, FrameTask):
        args = [frame_placement(st, task.frame_id), np.ones(6), np.ones(6)]
    elif isinstance(task, AngularMomentumTask):
        args = [st.hg[3:].copy()]
    elif isinstance(task, PostureTask):
        args = [st.q.copy()]
    else:
        return  # a float share, or no target at all
    task.set_target(*args)
    before, ref = task.compute_error(st).copy(), \
        task.compute_reference(st).copy()
    for a in args:  # the caller reuses its buffers
        if isinstance(a, pin.SE3):
            a.translation[:] += 1.0
            a.rotation[:] = np.eye(3)[::-1]
        else:
            a[...] += 1.0
    np.testing.assert_array_equal(task.compute_error(st), before)
    np.testing.assert_array_equal(task.compute_reference(st), ref)


@pytest.mark.parametrize("name", CASES)
def test_objective_matches_what_the_qp_adds(talos, qp, name):
    """What the task writes into the QP (stacked rows or added blocks) is
    the pink-style objective of its own Jacobian, drift and reference:
    w J^T J and -w J^T (a* - drift)."""
    q, v = _state(talos)
    st = _at(qp.model, q, v)
    task = CASES[name](qp, st)
    J = task.compute_jacobian(st)
    w = np.full(len(J), task.weight)
    if isinstance(task, FrameTask):  # its rotation rows: their own weight
        w[np.asarray(task.mask) >= 3] = task.orientation_weight
    k = qp.nv if task.kind != core.WRENCHES else len(st.wrenches)
    if task.kind == core.WRENCHES:
        H_ref, g_ref = J.T @ (w[:, None] * J), np.zeros(k)
        if isinstance(task, ContactForceTask):  # w |x_c - x_t|^2
            g_ref = -(J.T @ (w * task.target))
    else:
        r = task.compute_reference(st) - task.compute_drift(st)
        H_ref, g_ref = J.T @ (w[:, None] * J), -(J.T @ (w * r))
    if task.kind == core.ROWS:
        Jw, rw = np.zeros((task.dim, k)), np.zeros(task.dim)
        task.write(st, Jw, rw)
        H, g = Jw.T @ Jw, -(Jw.T @ rw)
    else:
        H, g = np.zeros((k, k)), np.zeros(k)
        task.add_objective(st, H, g)
    scale = max(1.0, np.abs(H_ref).max())
    np.testing.assert_allclose(H, H_ref, rtol=1e-10, atol=1e-12 * scale)
    np.testing.assert_allclose(g, g_ref, rtol=1e-10,
                               atol=1e-12 * max(1.0, np.abs(g_ref).max()))


def test_swing_sole_rotation_rows_have_their_own_weight(talos, qp):
    """The sole task's rotation rows weigh w_swing_orientation (default:
    w_swing, as its position rows): what the task writes into the QP is
    J^T W J and -J^T W (a* - drift) with those row weights; a negative
    weight is refused."""
    for task in qp.biped.soles.values():  # the default: one weight
        assert task.orientation_weight == task.weight == qp.config.w_swing
    assert qp.biped.torso.orientation_weight == qp.biped.torso.weight
    light = BipedQp(talos, QpConfig(w_swing_orientation=3.0))
    q, v = _state(talos)
    st = _at(light.model, q, v)
    task = _sole(light, st)
    assert (task.weight, task.orientation_weight) == (1e4, 3.0)
    J = task.compute_jacobian(st)
    r = task.compute_reference(st) - task.compute_drift(st)
    w = np.array([1e4] * 3 + [3.0] * 3)
    Jw, rw = np.zeros((6, light.nv)), np.zeros(6)
    task.write(st, Jw, rw)
    np.testing.assert_allclose(Jw.T @ Jw, J.T @ (w[:, None] * J),
                               rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(Jw.T @ rw, J.T @ (w * r), rtol=1e-10,
                               atol=1e-8)
    fid = qp.biped.soles["left"].frame_id
    plain = SoleTask(fid, 1.0, 1.0, 7.0)
    assert plain.orientation_weight == 7.0
    with pytest.raises(InvalidConfig, match="orientation weight"):
        SoleTask(fid, 1.0, 1.0, 7.0, "left", -1.0)


def test_target_shapes_and_gains_are_checked(qp):
    with pytest.raises(InvalidConfig,
                       match=r"Expected target CoM of shape \(3,\), got "
                             r"\(5,\)"):
        qp.biped.com.set_target(np.zeros(5))
    with pytest.raises(InvalidConfig,
                       match="Expected the swing_transform target as a "
                             "pin.SE3, got ndarray"):
        qp.biped.soles["left"].set_target(np.eye(4))
    with pytest.raises(InvalidConfig,
                       match=r"Expected target rotation of shape \(3, 3\), "
                             r"got \(4, 4\)"):
        qp.biped.torso.set_target(np.eye(4))
    with pytest.raises(InvalidConfig,
                       match=r"Expected a load share in \[0, 1\], got "
                             r"1.5"):
        qp.biped.load_share.set_target(1.5)
    with pytest.raises(InvalidConfig,
                       match="Expected a finite kp >= 0, got -1.0"):
        ComTask(kp=-1.0, kd=1.0, weight=1.0)
    with pytest.raises(InvalidConfig, match="CoM task needs a target"):
        ComTask(kp=1.0, kd=1.0, weight=1.0).compute_error(
            make_tick(qp.model))


def test_inertial_torque_acts_on_the_joints_off_the_legs(talos, qp):
    """Talos: the torso, arms and head, none of the leg joints (whose
    torques carry the contact wrenches)."""
    from wbc.control.task_space_qp import unloaded_joint_columns

    model = qp.model
    cols = unloaded_joint_columns(model, [talos.sole_frame_ids[s]
                                          for s in ("left", "right")])
    by_column = {model.joints[j].idx_v: model.names[j]
                 for j in range(2, model.njoints)}
    names = {by_column[c] for c in cols}
    assert names == {n for n in by_column.values()
                     if not n.startswith("leg")}
    assert np.array_equal(qp.biped.inertial_torque.columns, cols)


def _python_inertial_rows(tick, columns, tau_max, weight):
    """The rows the Python InertialTorqueTask wrote before the task was
    compiled: sqrt(w) M[cols, cols] / tau_max in the joints' columns, a
    zero right-hand side (the reference formula)."""
    cols = np.asarray(columns, dtype=int)
    scale = (1.0 / np.asarray(tau_max, float))[:, None]
    J = np.zeros((len(cols), tick.nv))
    J[:, cols] = np.asarray(tick.M)[np.ix_(cols, cols)] * (
        scale * math.sqrt(weight))
    return J, np.zeros(len(cols))


def test_inertial_torque_rows_are_the_python_formula(talos, qp):
    """The compiled task writes, on a Talos tick, the rows of the Python
    formula it replaced, to the last bit; its Jacobian is M_jJ/tau_max."""
    q, v = _state(talos)
    qp.update_state(q, v)
    task = qp.biped.inertial_torque
    assert task.weight > 0.0 and task.dim == len(task.columns) > 0
    J = np.full((task.dim, qp.nv), np.nan)
    r = np.full(task.dim, np.nan)
    core.Task.write(task, qp.tick, J, r)
    J_ref, r_ref = _python_inertial_rows(qp.tick, task.columns,
                                         task.tau_max, task.weight)
    np.testing.assert_array_equal(J, J_ref)
    np.testing.assert_array_equal(r, r_ref)
    J_ref, _ = _python_inertial_rows(qp.tick, task.columns, task.tau_max,
                                     1.0)
    np.testing.assert_array_equal(task.compute_jacobian(qp.tick), J_ref)
    assert not np.any(task.compute_error(qp.tick))


def test_inertial_torque_refuses_bad_columns_and_limits():
    with pytest.raises(InvalidConfig, match=r"Expected joint velocity "
                       r"indices >= 6 and torque limits > 0, got \[3, 7\]"):
        InertialTorqueTask([3, 7], [1.0, 2.0], 1.0)
    with pytest.raises(InvalidConfig, match=r"torque limits > 0, got "
                       r"\[6\] and \[0.0\]"):
        InertialTorqueTask([6], [0.0], 1.0)
    with pytest.raises(InvalidConfig, match=r"Expected torque limits of "
                       r"shape \(2,\), got \(1,\)"):
        InertialTorqueTask([6, 7], [1.0], 1.0)
    with pytest.raises(InvalidConfig, match="Expected a finite task weight"):
        InertialTorqueTask([6], [1.0], -1.0)


def test_a_default_walks_tick_calls_no_python_task():
    """Every task of the default walk's QP is compiled (no Python write or
    add_objective anywhere in its class), and the core's assembly of a
    tick runs no Python function."""
    import sys

    from wbc.app.config import WalkConfig
    from wbc.app.walk import build_walk
    from wbc.simulation.loop import simulate

    walk = build_walk(WalkConfig())
    qp = walk.controller.qp
    assert any(isinstance(t, InertialTorqueTask) for t in qp.tasks)
    for task in qp.tasks:
        assert not isinstance(task, Task), task.name
        python_classes = [c for c in type(task).__mro__
                          if c.__module__ != core.__name__]
        for c in python_classes:
            assert "write" not in vars(c) and "add_objective" not in vars(
                c), (task.name, c)
    simulate(walk.controller, walk.plant, 0.01)  # targets set, a tick's
    # state in the core
    calls = []

    def profile(frame, event, arg):
        if event == "call":
            calls.append(frame.f_code.co_name)

    sys.setprofile(profile)
    try:
        qp.core.assemble()
    finally:
        sys.setprofile(None)
    assert calls == []
