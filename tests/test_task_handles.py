"""Every handle operation gives the QP its definition says, on every robot.

The QP is written by the compiled core alone; the handles of
``wbc.control.tasks`` / ``constraints`` / ``contacts`` are the core's
objects. Each operation (active on and off, remove and add of every task
and constraint, gains, weights, targets, contact switches, kp_contact >
0) is followed by an assembly, compared with the NumPy oracle of
``tests/reference_problem.py`` (Pinocchio's Python data, the formulas of
the docstrings) to 1e-10 relative. Python tasks and constraints join the
same loop and read the tick's one pass.
"""

import gc
import math
import re
import textwrap
import weakref
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from biped_qp import BipedQp
from reference_problem import differences, reference_problem

from wbc.control.constraints import Constraint
from wbc.control.tasks import POSITION, FrameTask, Task
from wbc.exceptions import InvalidConfig, InvalidState
from wbc.model.robot import SIDES, known_robots, load_robot

TOL = 1e-10
ROBOTS = known_robots()


def test_every_robot_is_covered():
    assert {"talos_reduced", "talos_full", "g1", "romeo_reduced",
            "romeo_full"} <= set(ROBOTS)


def _ready_qp(robot, seed=5):
    """A QP at a random state near the reference, both feet down, every
    target set (away from the state: non-zero errors)."""
    rng = np.random.default_rng(seed)
    qp = BipedQp(robot)
    q = pin.integrate(robot.model, robot.q_ref,
                      rng.normal(size=robot.nv) * 0.05)
    v = rng.normal(size=robot.nv) * 0.3
    qp.update_state(q, v)
    for s in SIDES:
        M = qp.frame_placement(robot.sole_frame_ids[s])
        M.translation[:] += rng.normal(size=3) * 0.01
        qp.biped.land(s, M)
    qp.biped.com.set_target(qp.tick.com + 0.02, rng.normal(size=3),
                           rng.normal(size=3))
    R = pin.rpy.rpyToMatrix(*rng.normal(size=3) * 0.1)
    qp.biped.torso.set_target(R)
    qp.biped.base.set_target(R.T)
    qp.biped.angular_momentum.set_target(rng.normal(size=3))
    qp.biped.load_share.set_target(0.3)
    return qp, rng


def _check(qp, what):
    qp.assemble()
    d = differences(qp.problem(), reference_problem(qp))
    worst = max(d, key=d.get)
    assert d[worst] < TOL, f"{what}: {worst} off by {d[worst]:.3g}"


def _swing_target(qp, side, rng):
    M = qp.frame_placement(qp.robot.sole_frame_ids[side])
    M.translation[:] += (0.02, 0.0, 0.03)
    qp.biped.soles[side].set_target(M, rng.normal(size=6),
                                   rng.normal(size=6))


def _operations(qp, rng):
    """(name, operation) pairs; each leaves the QP usable."""
    ops = []
    for task in qp.tasks:
        def off(t=task):
            t.active = False

        def on(t=task):
            if t in qp.biped.soles.values():  # in contact: no target yet
                _swing_target(qp, t.name, rng)
            t.active = True

        def remove(t=task):
            qp.remove_task(t)

        def add(t=task):
            qp.add_task(t)

        def weight(t=task):
            t.weight = 3.0 * t.weight + 1.0
        ops += [(f"{task.name} off", off), (f"{task.name} on", on),
                (f"{task.name} removed", remove),
                (f"{task.name} added", add),
                (f"{task.name} weight", weight)]
        if hasattr(task, "kd"):
            def gains(t=task):
                t.kp, t.kd = 2.0 * t.kp + 1.0, 0.5 * t.kd + 2.0
            ops.append((f"{task.name} gains", gains))
    for c in (qp.dynamics, qp.torque_limits, qp.joint_limits):
        def remove_c(c=c):
            qp.remove_constraint(c)

        def add_c(c=c):
            qp.add_constraint(c)
        ops += [(f"{c.name} removed", remove_c), (f"{c.name} added", add_c)]

    def lift(side):
        def op():
            qp.biped.lift(side)
            _swing_target(qp, side, rng)
        return op

    def land(side):
        def op():
            qp.biped.land(side, qp.frame_placement(
                qp.robot.sole_frame_ids[side]))
        return op

    def kp_contact():  # anchors away from the soles: a pose error
        for s, c in qp.contacts.items():
            c.kp, c.kd = 50.0, 7.0
            M = qp.frame_placement(qp.robot.sole_frame_ids[s])
            M.translation[:] += rng.normal(size=3) * 0.01
            M.rotation[:] = M.rotation @ pin.rpy.rpyToMatrix(
                *rng.normal(size=3) * 0.05)
            qp.biped.land(s, M)

    def targets():
        qp.biped.com.set_target(qp.tick.com - 0.01)
        qp.biped.posture.set_target(pin.integrate(
            qp.model, qp.robot.q_ref, rng.normal(size=qp.nv) * 0.1))
        qp.biped.load_share.set_target(0.8)
        qp.biped.angular_momentum.set_target(rng.normal(size=3))

    def share_cleared():
        qp.biped.load_share.clear_target()
    ops += [("left lifted", lift("left")), ("left landed", land("left")),
            ("right lifted", lift("right")), ("both lifted", lift("left")),
            ("right landed", land("right")), ("left landed", land("left")),
            ("kp_contact > 0", kp_contact), ("targets", targets),
            ("share cleared", share_cleared)]
    return ops


@pytest.mark.parametrize("name", ROBOTS)
def test_every_handle_operation_reaches_the_problem(name):
    robot = load_robot(name)
    qp, rng = _ready_qp(robot)
    _check(qp, "initial")
    for what, op in _operations(qp, rng):
        op()
        _check(qp, what)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_tick_shows_pinocchios_pass(name):
    """The views a Python task reads equal Pinocchio's Python pass, on
    every frame of the model."""
    robot = load_robot(name)
    qp, rng = _ready_qp(robot, seed=9)
    tick, model = qp.tick, qp.model
    assert tick.nframes == model.nframes
    d = model.createData()
    q, v = np.array(tick.q), np.array(tick.v)
    pin.computeAllTerms(model, d, q, v)
    pin.updateFramePlacements(model, d)
    pin.centerOfMass(model, d, pin.KinematicLevel.ACCELERATION, False)
    pin.computeCentroidalMomentumTimeVariation(model, d)
    M = np.triu(d.M) + np.triu(d.M, 1).T
    np.testing.assert_allclose(tick.M, M, rtol=0, atol=1e-10)
    np.testing.assert_allclose(tick.nle, d.nle, rtol=0, atol=1e-10)
    for got, want in ((tick.com, d.com[0]), (tick.vcom, d.vcom[0]),
                      (tick.acom, d.acom[0]), (tick.Jcom, d.Jcom),
                      (tick.Ag, d.Ag), (tick.hg, d.hg.vector),
                      (tick.dhg, d.dhg.vector)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    lwa = pin.LOCAL_WORLD_ALIGNED
    for fid in rng.choice(model.nframes, size=12, replace=False):
        fid = int(fid)
        oMf = d.oMf[fid]
        np.testing.assert_allclose(tick.frame_rotation(fid), oMf.rotation,
                                   atol=1e-12)
        np.testing.assert_allclose(tick.frame_translation(fid),
                                   oMf.translation, atol=1e-12)
        np.testing.assert_allclose(
            tick.frame_jacobian(fid),
            pin.getFrameJacobian(model, d, fid, lwa), atol=1e-12)
        np.testing.assert_allclose(
            tick.frame_velocity(fid),
            pin.getFrameVelocity(model, d, fid, lwa).vector, atol=1e-11)
        np.testing.assert_allclose(
            tick.frame_acceleration(fid),
            pin.getFrameClassicalAcceleration(model, d, fid, lwa).vector,
            atol=1e-10)
    with pytest.raises(ValueError, match="read-only"):
        tick.M[0, 0] = 1.0


def test_divergences_of_issue_19_are_impossible(talos):
    """A switched-off torso task leaves the problem; a removed joint-limit
    constraint leaves the boxes; the constraint list is read only."""
    qp, _ = _ready_qp(talos)
    qp.assemble()
    before = qp.problem()
    qp.biped.torso.active = False
    qp.assemble()
    after = qp.problem()
    assert np.abs(after["H"] - before["H"]).max() > 1.0
    _check(qp, "torso off")
    qp.remove_constraint(qp.joint_limits)
    qp.assemble()
    assert np.all(np.abs(qp.problem()["u_box"]) == 1e20)
    _check(qp, "joint limits removed")
    with pytest.raises(AttributeError):
        qp.constraints.remove(qp.dynamics)  # a tuple: no second copy
    with pytest.raises(InvalidConfig, match="owns variables"):
        qp.remove_constraint(qp.contacts["left"])
    with pytest.raises(InvalidConfig, match="is not in the QP"):
        qp.remove_constraint(qp.joint_limits)
    with pytest.raises(InvalidConfig, match="already in the QP"):
        qp.add_task(qp.biped.com)


DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def _doc_example(name, **names):
    """Run the worked example of docs/architecture.md that defines
    ``name`` (it ends by adding its object to ``qp``)."""
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    code = textwrap.dedent(next(b for b in blocks if f"class {name}(" in b))
    ns = {"np": np, **names}
    exec(compile(code, str(DOC), "exec"), ns)
    for k in names:  # no cycle through the core (qp -> task -> globals)
        del ns[k]
    return ns[name]


def test_the_worked_example_task_equals_the_built_in_frame_task(talos):
    """The Python task of docs/architecture.md gives the H and g of the
    built-in frame task on the same rows."""
    qp, _ = _ready_qp(talos)
    fid = talos.frame_id("arm_left_7_link")
    target = qp.tick.frame_translation(fid) + (0.05, -0.02, 0.03)
    cls = _doc_example("HandPosition", qp=qp, robot=talos, target=target)
    hand = next(t for t in qp.tasks if isinstance(t, cls))
    assert issubclass(cls, Task)
    qp.assemble()
    with_python = qp.problem()
    _check(qp, "python hand task")
    qp.remove_task(hand)
    builtin = FrameTask(fid, 40.0, 12.0, 10.0, POSITION, "hand")
    builtin.set_target(pin.SE3(np.eye(3), target))
    qp.add_task(builtin)
    qp.assemble()
    with_builtin = qp.problem()
    for k in ("H", "g"):
        scale = max(1.0, np.abs(with_builtin[k]).max())
        assert np.abs(with_python[k] - with_builtin[k]).max() < TOL * scale
    qp.remove_task(builtin)
    qp.assemble()
    assert np.abs(qp.problem()["H"] - with_builtin["H"]).max() > 1.0


def test_python_tasks_read_the_one_pass(talos, monkeypatch):
    """With a Python task in the QP, a tick is one Pinocchio pass: no
    Python Pinocchio algorithm runs while it assembles and solves."""
    qp, _ = _ready_qp(talos)
    fid = talos.frame_id("arm_left_7_link")
    _doc_example("HandPosition", qp=qp, robot=talos,
                 target=qp.tick.frame_translation(fid).copy())
    q, v = np.array(qp.tick.q), np.array(qp.tick.v)
    qp.solve()

    def forbidden(*args, **kwargs):
        raise AssertionError("a second Pinocchio pass")
    for name in ("computeAllTerms", "forwardKinematics", "centerOfMass",
                 "computeJointJacobians", "updateFramePlacements",
                 "updateFramePlacement", "getFrameJacobian",
                 "computeFrameJacobian", "getFrameVelocity",
                 "getFrameClassicalAcceleration", "crba", "rnea",
                 "nonLinearEffects", "framesForwardKinematics",
                 "computeCentroidalMomentumTimeVariation", "ccrba"):
        monkeypatch.setattr(pin, name, forbidden)
    passes = qp.tick.passes
    for k in range(5):
        qp.update_state(q, v + 0.01 * k)
        sol = qp.solve()
        assert sol.status == 0
    assert qp.tick.passes == passes + 5


def test_the_worked_example_constraint_grows_the_problem(talos):
    qp, _ = _ready_qp(talos)
    n, n_eq, n_in = qp.core.sizes()
    qp.assemble()
    before = qp.problem()
    cls = _doc_example("JointAccelerationBox", qp=qp)
    box = next(c for c in qp.constraints if isinstance(c, cls))
    assert issubclass(cls, Constraint)
    assert qp.core.sizes() == (n, n_eq, n_in + 1)
    _check(qp, "python constraint")
    sol = qp.solve()
    assert abs(sol.dv[6 + 3]) <= 0.5 + 1e-6
    eq0, m_eq, in0, m_in = qp.core.rows_of(box)
    assert (eq0, m_eq, in0, m_in) == (n_eq, 0, n_in, 1)
    qp.remove_constraint(box)
    assert qp.core.sizes() == (n, n_eq, n_in)
    qp.assemble()
    for k, x in qp.problem().items():
        np.testing.assert_array_equal(x, before[k], err_msg=k)


def test_a_python_task_referring_to_its_qp_is_collected(talos):
    """A QP and a Python task that refers back to it (through the core)
    form a cycle the garbage collector sees and frees."""
    class Follower(Task):
        def __init__(self, qp):
            super().__init__(dim=3, weight=1.0, name="follower")
            self.qp = qp

    qp = BipedQp(talos)
    qp.add_task(Follower(qp))
    ref = weakref.ref(qp)
    del qp
    gc.collect()
    assert ref() is None


def test_core_errors_are_wbc_errors(talos):
    qp = BipedQp(talos)
    with pytest.raises(InvalidState, match="Expected finite q and v"):
        q, v = talos.reference_state()
        qp.update_state(q, v * math.nan)
    with pytest.raises(InvalidState, match="Expected q of size 39"):
        qp.update_state(np.zeros(3), np.zeros(38))
    with pytest.raises(InvalidConfig, match=r"Expected a frame id in \[0, "):
        qp.tick.frame_jacobian(10**6)
    with pytest.raises(InvalidConfig, match="Expected a finite kp >= 0, "
                       "got -1"):
        qp.biped.com.kp = -1.0
    with pytest.raises(InvalidConfig, match="CoM task needs a target"):
        qp.update_state(*talos.reference_state())
        qp.solve()


def test_a_python_task_the_qp_holds_lives_without_its_name(talos):
    """The core's shared pointer keeps a Python task (its class, its
    attributes, its overrides) alive once Python drops it; removing it
    through the object the QP hands back takes its rows out and frees it."""
    class Lifted(Task):
        def __init__(self, lift):
            super().__init__(dim=3, weight=4.0, name="lifted")
            self.lift = lift

        def compute_error(self, tick):
            return np.asarray(tick.com) - self.lift

        def compute_jacobian(self, tick):
            return np.asarray(tick.Jcom)

        def compute_reference(self, tick):
            return -10.0 * self.compute_error(tick)

    qp, _ = _ready_qp(talos)
    qp.assemble()
    without = qp.problem()
    task = Lifted(np.array([0.0, 0.0, 1.2]))
    qp.add_task(task)
    qp.assemble()
    with_task = qp.problem()
    assert np.abs(with_task["g"] - without["g"]).max() > 1.0
    ref = weakref.ref(task)
    del task
    gc.collect()
    assert ref() is not None
    qp.assemble()
    for k, x in qp.problem().items():
        np.testing.assert_array_equal(x, with_task[k], err_msg=k)
    _check(qp, "python task without its name")
    held = [t for t in qp.tasks if t.name == "lifted"]
    assert len(held) == 1 and held[0] is ref()
    assert type(held[0]) is Lifted and held[0].lift[2] == 1.2
    qp.remove_task(held[0])
    del held
    gc.collect()
    assert ref() is None
    qp.assemble()
    for k, x in qp.problem().items():
        np.testing.assert_array_equal(x, without[k], err_msg=k)


def test_a_built_in_handle_the_qp_holds_keeps_its_python_class(talos):
    """A handle of wbc.control.tasks dropped by Python stays the handle
    (its class and methods) the QP hands back, and is freed once removed."""
    qp, _ = _ready_qp(talos)
    hand = FrameTask(talos.frame_id("arm_left_7_link"), kp=40.0, kd=12.0,
                     weight=10.0, mask=POSITION, name="hand")
    qp.add_task(hand)
    ref = weakref.ref(hand)
    del hand
    gc.collect()
    held = [t for t in qp.tasks if t.name == "hand"]
    assert len(held) == 1 and held[0] is ref()
    assert type(held[0]) is FrameTask
    held[0].set_target(qp.frame_placement(held[0].frame_id))
    _check(qp, "a handle without its name")
    qp.remove_task(held[0])
    del held
    gc.collect()
    assert ref() is None
