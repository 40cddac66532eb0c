"""Task-space QP: Jacobians against finite differences, solutions
against the physics they must satisfy."""

import numpy as np
import pinocchio as pin
import pytest
from biped_qp import BipedQp

from wbc.control.settings import QpConfig
from wbc.exceptions import InvalidConfig, InvalidState
from wbc.model.robot import SIDES


@pytest.fixture()
def qp(talos):
    return BipedQp(talos)


def _state(talos, rng, scale=0.3):
    q, v = talos.reference_state()
    q = pin.integrate(talos.model, q, rng.normal(size=talos.nv) * 0.05)
    return q, rng.normal(size=talos.nv) * scale


def _anchors(qp, q):
    pin.framesForwardKinematics(qp.model, qp.data, q)
    return {s: qp.data.oMf[qp.robot.sole_frame_ids[s]].copy()
            for s in SIDES}


def _set_targets(qp, com_acceleration, stance, anchors, swing_side=None,
                 swing_transform=None, left_load_share=None):
    """The targets of the old ``QpTargets`` on the task and contact
    objects (state already updated): the CoM task asks exactly
    ``com_acceleration`` (PD at zero error)."""
    for side in SIDES:
        if stance[side]:
            qp.biped.land(side, anchors[side])
        else:
            qp.biped.lift(side)
    if swing_side is not None and swing_transform is not None:
        qp.biped.soles[swing_side].set_target(swing_transform)
    qp.biped.com.set_target(qp.data.com[0].copy(), qp.data.vcom[0].copy(),
                           com_acceleration)
    if left_load_share is None:
        qp.biped.load_share.clear_target()
    else:
        qp.biped.load_share.set_target(left_load_share)


def test_sole_jacobian_and_drift_against_finite_differences(talos):
    """The stance constraint J a + drift (LOCAL_WORLD_ALIGNED Jacobian and
    classical acceleration of the sole) equals d/dt of the sole's
    [linear, angular] velocity, by finite differences."""
    rng = np.random.default_rng(42)
    model = talos.model
    data = model.createData()
    q, v = _state(talos, rng)
    a = rng.normal(size=talos.nv)
    fid = talos.sole_frame_ids["left"]

    def sole_velocity(q, v):
        d = model.createData()
        pin.forwardKinematics(model, d, q, v)
        pin.updateFramePlacements(model, d)
        return pin.getFrameVelocity(model, d, fid,
                                    pin.LOCAL_WORLD_ALIGNED).vector

    pin.computeAllTerms(model, data, q, v)
    pin.updateFramePlacements(model, data)
    J6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(J6 @ v, sole_velocity(q, v), atol=1e-10)
    eps = 1e-6
    fd = (sole_velocity(pin.integrate(model, q, v * eps), v + a * eps)
          - sole_velocity(q, v)) / eps
    drift = pin.getFrameClassicalAcceleration(
        model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
    np.testing.assert_allclose(J6 @ a + drift, fd, atol=1e-4)


def test_com_jacobian_and_drift_against_finite_differences(talos, qp):
    rng = np.random.default_rng(1)
    q, v = _state(talos, rng)
    a = rng.normal(size=talos.nv)
    qp.update_state(q, v)
    Jcom, drift = qp.tick.Jcom.copy(), qp.tick.acom.copy()  # the core's

    def vcom(q, v):
        d = talos.model.createData()
        pin.centerOfMass(talos.model, d, q, v)
        return d.vcom[0].copy()

    eps = 1e-6
    fd = (vcom(pin.integrate(talos.model, q, v * eps), v + a * eps)
          - vcom(q, v)) / eps
    np.testing.assert_allclose(Jcom @ a + drift, fd, atol=1e-4)


def test_standing_solution_satisfies_dynamics_and_contacts(talos, qp):
    q, v = talos.reference_state()
    qp.update_state(q, v)
    anchors = _anchors(qp, q)
    qp.update_state(q, v)
    _set_targets(qp, com_acceleration=np.zeros(3),
                 stance={"left": True, "right": True},
                 anchors=anchors, left_load_share=0.5)
    sol = qp.solve()
    assert sol.status == 0
    m = qp.model
    d = m.createData()
    M = pin.crba(m, d, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(m, d, q, v)
    # equation of motion with the contact wrenches, all rows
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacements(m, d)
    JT = np.hstack([pin.getFrameJacobian(m, d, talos.sole_frame_ids[s],
                                         pin.LOCAL_WORLD_ALIGNED).T
                    for s in SIDES])
    tau_full = np.r_[np.zeros(6), sol.tau]
    np.testing.assert_allclose(
        M @ sol.dv + h, tau_full + JT @ sol.w, atol=1e-4)
    # weight carried, wrenches in their cones, torques within limits
    w = sol.w.reshape(2, 6)
    assert w[:, 2].sum() == pytest.approx(talos.mass * 9.81, rel=1e-3)
    assert np.all(np.abs(sol.tau) <= qp.tau_max + 1e-6)
    for k, side in enumerate(SIDES):
        R = d.oMf[talos.sole_frame_ids[side]].rotation
        local = np.r_[R.T @ w[k, :3], R.T @ w[k, 3:]]
        assert np.all(qp.contacts[side].wrench_cone @ local <= 1e-6)
        # the CoP lies inside the sole rectangle
        cop = (-local[4] / local[2], local[3] / local[2])
        sx, sy = talos.description.sole_x, talos.description.sole_y
        assert sx[0] <= cop[0] <= sx[1] and sy[0] <= cop[1] <= sy[1]
    # load share task: half the weight on each foot
    assert w[0, 2] / w[:, 2].sum() == pytest.approx(0.5, abs=0.02)


def test_com_acceleration_task_is_achieved(talos, qp):
    q, v = talos.reference_state()
    target = np.array([0.3, -0.2, 0.1])
    anchors = _anchors(qp, q)
    qp.update_state(q, v)
    _set_targets(qp, com_acceleration=target,
                 stance={"left": True, "right": True}, anchors=anchors)
    sol = qp.solve()
    achieved = qp.tick.Jcom @ sol.dv + qp.tick.acom
    np.testing.assert_allclose(achieved, target, atol=5e-3)
    # Newton: total contact force = m (a_com - g)
    np.testing.assert_allclose(
        sol.w.reshape(2, 6)[:, :3].sum(axis=0),
        qp.mass * (target + np.array([0, 0, 9.81])), rtol=1e-2, atol=1.0)


def test_swing_foot_carries_no_force(talos, qp):
    q, v = talos.reference_state()
    anchors = _anchors(qp, q)
    qp.update_state(q, v)
    _set_targets(qp, com_acceleration=np.zeros(3),
                 stance={"left": True, "right": False},
                 anchors=anchors, swing_side="right",
                 swing_transform=anchors["right"])
    sol = qp.solve()
    assert np.all(sol.forces["right"] == 0.0)
    assert sol.forces["left"][2] == pytest.approx(talos.mass * 9.81, rel=2e-2)


def test_bad_inputs(talos, qp):
    q, v = talos.reference_state()
    q[0] = np.nan
    with pytest.raises(InvalidState, match="finite"):
        qp.update_state(q, v)
    with pytest.raises(InvalidConfig, match=r"\[controller.qp\] w_cmo: "
                       r"unknown key \(did you mean 'w_com'\?\)"):
        QpConfig.from_mapping({"w_cmo": 1.0})
    with pytest.raises(InvalidConfig, match="w_com: expected a finite number "
                       ">= 0, got 'heavy' \\(str\\)"):
        QpConfig.from_mapping({"w_com": "heavy"})
    for bad in (2.5, 300.0, True):  # integers must be integers
        with pytest.raises(InvalidConfig, match="max_iter: expected an "
                           "integer >= 1"):
            QpConfig.from_mapping({"max_iter": bad})
    with pytest.raises(InvalidConfig, match="w_com: expected a finite number "
                       ">= 0, got -1.0"):
        QpConfig.from_mapping({"w_com": -1.0})
    assert QpConfig.from_mapping({"max_iter": 300}).max_iter == 300
    q, v = talos.reference_state()
    qp.update_state(q, v)
    anchors = _anchors(qp, q)
    qp.update_state(q, v)
    _set_targets(qp, com_acceleration=np.zeros(3),
                 stance={"left": True, "right": False},
                 anchors=anchors, swing_side="right")
    with pytest.raises(InvalidConfig, match="Frame task .right. needs a "
                       r"target \(pin.SE3\): call set_target\(\) first"):
        qp.solve()


def test_no_state_leaks_between_ticks(talos):
    """Assembling after other ticks gives the same problem as a fresh QP,
    and the Hessian stays symmetric positive semi-definite."""
    rng = np.random.default_rng(5)
    q, v = _state(talos, rng, scale=0.1)
    used = BipedQp(talos)
    anchors = _anchors(used, q)
    for share in (0.1, 0.9, 0.3):  # load-share ticks with other targets
        used.update_state(q, v)
        _set_targets(used, com_acceleration=rng.normal(size=3),
                     stance={"left": True, "right": True},
                     anchors=anchors, left_load_share=share)
        used.solve()
    used.update_state(q, v)
    _set_targets(used, com_acceleration=np.zeros(3),
                 stance={"left": True, "right": False}, anchors=anchors,
                 swing_side="right", swing_transform=anchors["right"])
    used.solve()
    fresh = BipedQp(talos)
    for qp in (used, fresh):
        qp.update_state(q, v)
        _set_targets(qp, com_acceleration=np.array([0.1, 0.0, 0.0]),
                     stance={"left": True, "right": True},
                     anchors=anchors, left_load_share=0.5)
        qp.assemble()
    a, b = used.problem(), fresh.problem()
    for key in a:  # equal up to floating-point summation order
        np.testing.assert_allclose(a[key], b[key], rtol=1e-12, atol=1e-15,
                                   err_msg=key)
    H = a["H"]
    np.testing.assert_allclose(H, H.T, rtol=1e-12, atol=1e-15)
    assert np.linalg.eigvalsh(H).min() > -1e-9


def test_daqp_backend_solves_the_same_problem(talos):
    """The optional DAQP backend (for comparison) finds ProxQP's solution."""
    pytest.importorskip("daqp")
    q, v = talos.reference_state()
    sols = []
    for backend in ("proxqp", "daqp"):
        qp = BipedQp(talos, backend=backend)
        qp.update_state(q, v)
        anchors = _anchors(qp, q)
        qp.update_state(q, v)
        _set_targets(qp, com_acceleration=np.array([0.2, -0.1, 0.0]),
                     stance={"left": True, "right": True},
                     anchors=anchors, left_load_share=0.4)
        sols.append(qp.solve())
    np.testing.assert_allclose(sols[0].tau, sols[1].tau, atol=1e-3)
    np.testing.assert_allclose(sols[0].w, sols[1].w,
                               atol=1e-2)
    with pytest.raises(InvalidConfig, match="Unknown QP backend 'gurobi'"):
        BipedQp(talos, backend="gurobi")


def test_contacts_are_added_and_removed(talos):
    """A removed contact pins its wrench with full-rank rows, frees its
    cone and switches its sole task on; adding it back restores the
    problem of a QP that never lifted it."""
    q, v = talos.reference_state()
    qp, fresh = BipedQp(talos), BipedQp(talos)
    anchors = _anchors(qp, q)
    for p in (qp, fresh):
        p.update_state(q, v)
        _set_targets(p, np.zeros(3), {"left": True, "right": True},
                     anchors)
    qp.biped.lift("right")
    assert qp.stance == {"left": True, "right": False}
    assert qp.biped.soles["right"].active
    qp.biped.soles["right"].set_target(anchors["right"])
    qp.assemble()
    prob, nv = qp.problem(), qp.nv
    rows, cols = slice(12, 18), slice(nv + 6, nv + 12)
    np.testing.assert_array_equal(prob["A"][rows, :nv], 0.0)
    np.testing.assert_array_equal(prob["A"][rows, cols], np.eye(6))
    np.testing.assert_array_equal(prob["A"][:6, cols], 0.0)
    assert np.all(prob["u"][qp.nj + 16:] == 1e20)
    qp.biped.land("right", anchors["right"])
    assert not qp.biped.soles["right"].active
    assert qp.biped.soles["right"].transform is None  # target cleared
    for p in (qp, fresh):
        p.assemble()
    a, b = qp.problem(), fresh.problem()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    with pytest.raises(InvalidConfig,
                       match=r"Unknown contact 'middle': expected one of "
                             r"\['left', 'right'\]"):
        qp.biped.land("middle", anchors["left"])
    with pytest.raises(InvalidConfig, match="as a pin.SE3, got ndarray"):
        qp.biped.land("left", np.eye(4))


def test_missing_daqp_is_a_clear_config_error(talos, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "daqp", None)  # import fails
    with pytest.raises(InvalidConfig, match="needs the daqp package"):
        BipedQp(talos, backend="daqp")
