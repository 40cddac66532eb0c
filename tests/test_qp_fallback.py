"""No blind abort: checked solutions, a reduced QP that always solves,
the last torques held as the last resort."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from biped_qp import BipedQp

from wbc.app.config import WalkConfig
from wbc.app.walk import build_walk
from wbc.control.qp_backends import STATUS_NON_FINITE, QpProblem
from wbc.control.settings import QpConfig
from wbc.control.task_space_qp import SOLUTION_TOLERANCE
from wbc.exceptions import InvalidState, QpInfeasible, QpSolutionRejected
from wbc.model.robot import SIDES
from wbc.simulation.loop import simulate


def _standing_qp(robot, config=None):
    qp = BipedQp(robot, config)
    q, v = robot.reference_state()
    qp.update_state(q, v)
    for s in SIDES:
        qp.biped.land(s, qp.data.oMf[robot.sole_frame_ids[s]].copy())
    com = qp.data.com[0].copy()
    qp.biped.com.set_target(com, np.zeros(3), np.zeros(3))
    qp.biped.torso.set_target(np.eye(3))
    qp.biped.base.set_target(np.eye(3))
    qp.biped.load_share.set_target(0.5)
    return qp


def test_solutions_are_checked_against_their_rows(talos):
    qp = _standing_qp(talos)
    sol = qp.solve()
    p, x = qp.qp_problem, np.r_[sol.dv, sol.w]
    qp.check_solution(p, x)  # the solver's own solution passes
    assert p.violation(x) < 1e-5
    # a wrench pulling on the ground (and breaking the dynamics)
    bad = x.copy()
    bad[qp.nv + 2] = -50.0  # left normal force, in [N]
    with pytest.raises(QpSolutionRejected, match="violated by"):
        qp.check_solution(p, bad)
    # accelerations that break the floating-base dynamics
    bad = x.copy()
    bad[0] += 10 * SOLUTION_TOLERANCE
    with pytest.raises(QpSolutionRejected, match="equality rows violated"):
        qp.check_solution(p, bad)
    with pytest.raises(QpSolutionRejected, match="non-finite"):
        qp.check_solution(p, np.full_like(x, np.nan))
    assert np.all(np.isfinite(sol.tau))


def test_violation_names_the_worst_block():
    p = QpProblem.zeros(2, 1, 1)
    p.A[0] = [1.0, 1.0]
    p.b[0] = 1.0
    p.C[0] = [1.0, -1.0]
    p.l[0], p.u[0] = -0.5, 0.5
    p.l_box[:], p.u_box[:] = -2.0, 2.0
    def check(x, value, block):
        x = np.array(x)
        assert p.violation(x) == pytest.approx(value)
        assert p.worst_block(x) == block

    check([0.5, 0.5], 0.0, "none")  # nothing violated
    check([1.0, 0.5], 0.5, "equality rows")
    check([1.0, 0.0], 0.5, "inequality rows")
    check([4.0, -3.0], 6.5, "inequality rows")
    p.C[0] = 0.0
    check([3.0, -2.0], 1.0, "bounds")


def test_a_nan_target_is_refused_before_the_solver_runs(talos, monkeypatch):
    qp = _standing_qp(talos)
    qp.solve()  # initialised

    class NoSolver:
        def update(self, *args):
            raise AssertionError("ProxQP must not see a non-finite problem")

        solve = init = update

    monkeypatch.setattr(qp.backend, "qp", NoSolver())
    com = qp.data.com[0].copy()
    qp.biped.com.set_target(com, np.zeros(3), [np.nan, 0.0, 0.0])
    with pytest.raises(QpInfeasible, match="NaN or inf in \\['g'\\]") as e:
        qp.solve()
    assert e.value.status == STATUS_NON_FINITE


def test_fallback_solves_what_the_full_qp_cannot(talos):
    """Torque limits at 1 % and friction 0.01 make the stance infeasible;
    the reduced QP still returns dynamics-consistent torques within
    limits and forces inside the cones."""
    model = pin.Model(talos.model)
    model.effortLimit[6:] *= 0.01
    weak = dataclasses.replace(talos, model=model)
    qp = _standing_qp(weak, QpConfig(mu=0.01))
    with pytest.raises(QpInfeasible):
        qp.solve()
    sol = qp.solve_fallback()
    assert np.all(np.abs(sol.tau) <= qp.tau_max + SOLUTION_TOLERANCE)
    # the equation of motion holds with the torques and wrenches returned
    data = qp.data
    Jc = np.vstack([pin.getFrameJacobian(qp.model, data, fid,
                                         pin.LOCAL_WORLD_ALIGNED)
                    for fid in (talos.sole_frame_ids[s] for s in SIDES)])
    lhs = data.M @ sol.dv + data.nle - Jc.T @ sol.w
    np.testing.assert_allclose(lhs[:6], 0.0, atol=1e-2)
    np.testing.assert_allclose(lhs[6:], sol.tau, atol=1e-2)
    # unilateral: the soles only push
    assert np.all(sol.w.reshape(2, 6)[:, 2] >= -1e-6)


@pytest.mark.parametrize("stance", [(True, True), (True, False),
                                    (False, True)])
def test_free_fall_satisfies_every_fallback_constraint(talos, stance):
    """Why the reduced QP always has a solution: zero wrenches, zero
    torques and the free-fall accelerations meet all its rows."""
    rng = np.random.default_rng(4)
    qp = BipedQp(talos)
    q, _ = talos.reference_state()
    v = rng.normal(size=talos.nv) * 0.3
    qp.update_state(q, v)
    for side, down in zip(SIDES, stance):
        M = qp.data.oMf[talos.sole_frame_ids[side]].copy()
        if down:
            qp.biped.land(side, M)
        else:
            qp.biped.lift(side)
            qp.biped.soles[side].set_target(M, np.zeros(6), np.zeros(6))
    qp.biped.com.set_target(qp.data.com[0].copy(), np.zeros(3), np.zeros(3))
    qp.biped.torso.set_target(np.eye(3))
    qp.biped.base.set_target(np.eye(3))
    qp.biped.load_share.set_target(0.5)
    qp.assemble()
    prob, _ = qp.fallback_problem()
    x = np.zeros(qp.n)
    x[:qp.nv] = -np.linalg.solve(qp.data.M, qp.data.nle)
    assert prob.violation(x) < 1e-8, prob.worst_block(x)
    # while the full problem's stance rows reject it
    if any(stance):
        assert qp.qp_problem.violation(x) > 1.0


def _walk(**controller):
    walk = build_walk(WalkConfig(steps=2, settle_time=0.5,
                                 controller=controller))
    return walk


def test_a_failing_qp_falls_back_and_the_robot_keeps_walking(talos):
    walk = _walk()
    ctrl = walk.controller
    solve = ctrl.qp.backend.solve_finite  # what the QP calls
    calls = {"n": 0}

    def failing(problem):
        calls["n"] += 1
        # 100 ticks of the first single support (1.2 s to 1.3 s)
        if 1200 < calls["n"] <= 1300:
            raise QpInfeasible("forced failure", status=7)
        return solve(problem)

    ctrl.qp.backend.solve_finite = failing
    log, reason = simulate(ctrl, walk.plant, walk.duration)
    assert not reason
    stats = ctrl.statistics()
    assert (stats.qp_failures, stats.qp_fallbacks, stats.qp_holds) == (
        100, 100, 0)
    assert np.count_nonzero(log["qp_status"] == 7) == 100
    assert np.all(np.isfinite(log["tau"]))
    # the walk ended where it was planned, at rest
    final = ctrl.state.com_reference.sample(walk.plan.duration).c
    assert np.linalg.norm(log["com"][-1, :2] - final) < 0.01
    # forces stayed in the plant's cones, soles kept still while loaded
    f = log["contact_forces"]
    assert np.all(np.linalg.norm(f[..., :2], axis=-1)
                  <= 0.8 * f[..., 2] + 1e-9)


def test_both_qps_failing_hold_the_torques_then_give_up(talos):
    walk = _walk(qp_recovery={"max_failures": 3})
    ctrl = walk.controller
    solve = ctrl.qp.backend.solve_finite  # what the QP calls
    calls = {"n": 0}

    def failing(problem):
        calls["n"] += 1
        if calls["n"] > 500:
            raise QpInfeasible("forced failure", status=7)
        return solve(problem)

    def no_fallback():
        raise QpInfeasible("forced fallback failure", status=8)

    ctrl.qp.backend.solve_finite = failing
    ctrl.qp.solve_fallback = no_fallback
    rec = walk.recorder()
    with pytest.raises(QpInfeasible, match="forced failure"):
        simulate(ctrl, walk.plant, walk.duration, recorder=rec)
    # three held ticks tolerated, the fourth not
    assert ctrl.statistics().qp_holds == 4
    log = rec.trimmed()
    held = log["tau"][-3:]  # the last three ticks recorded: held torques
    np.testing.assert_array_equal(log["qp_iterations"][-3:], -1)
    np.testing.assert_array_equal(held, np.broadcast_to(log["tau"][-4],
                                                        held.shape))
    assert np.all(np.isfinite(held))


def test_measured_forces_are_checked(talos):
    walk = _walk()
    ctrl, plant = walk.controller, walk.plant
    q, v = plant.q, plant.v
    ctrl.reset(q, v)
    with pytest.raises(InvalidState, match="shape \\(P, 3\\)"):
        ctrl.step(0.0, q, v, np.zeros((8, 2)))
    forces = plant.contact_forces
    forces[0, 2] = np.nan
    with pytest.raises(InvalidState, match="finite measured contact"):
        ctrl.step(0.0, q, v, forces)


@pytest.mark.parametrize("eps_primal_inf, restarted", [(1e-4, True),
                                                       (None, False)])
def test_no_false_infeasibility_on_the_estimate(eps_primal_inf, restarted):
    """At ProxQP's own primal infeasibility tolerance (1e-4) feasible
    problems of walk (a) on the estimate (the weight shift before the first
    lift-off, a foot unloading at the apex of its wrench cone) are reported
    infeasible and solved again from scratch; at the controller's
    (PROXQP_EPS_PRIMAL_INF) none is, and every solve is accepted."""
    qp = {} if eps_primal_inf is None else {"eps_primal_inf": eps_primal_inf}
    walk = build_walk(WalkConfig(steps=2, state="estimated",
                                 controller={"qp": qp}))
    _, reason = walk.simulate(until=1.2)
    stats = walk.controller.statistics()
    assert not reason and stats.qp_failures == 0
    assert (stats.qp_cold_restarts > 0) == restarted
