"""Online replanning: plans made while walking, the analytic CoM reference
from any state, redirected swings, the controller's replan and step
adaptation (the walks with pushes are in test_step_adaptation.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.control.settings import ControllerConfig
from wbc.control.walking_controller import WalkingController
from wbc.exceptions import InvalidConfig, InvalidFootstepPlan
from wbc.planning import gaits
from wbc.planning.com_reference import BoundedComPlanner
from wbc.planning.dcm import OnlineComPlanner
from wbc.planning.footstep_plan import Foothold, Footstep, FootstepPlan
from wbc.planning.swing_foot import RetargetedSwing, SwingFootTrajectory
from wbc.planning.zmp_reference import PlanZmpReference

OMEGA2 = 9.81 / 0.877


@pytest.fixture(scope="module")
def plan(talos):
    return gaits.straight_plan(talos, 4)


def _lipm_checks(ref: OnlineComPlanner, t0: float, t1: float) -> None:
    """c'' from finite differences equals ddc, and the residual (14) is
    exactly minus the correction, bounded by |lambda|, zero after W."""
    h = 1e-4
    ts = np.arange(t0 + 2 * h, t1, 0.0131)
    c, dc, ddc = ref.evaluate(ts)
    cp, dcp, _ = ref.evaluate(ts + h)
    cm, dcm, _ = ref.evaluate(ts - h)
    np.testing.assert_allclose((cp - cm) / (2 * h), dc, atol=2e-7)
    np.testing.assert_allclose((dcp - dcm) / (2 * h), ddc, atol=2e-5)
    delta = ref.zmp(ts) - (c - ddc / ref.omega2)
    np.testing.assert_allclose(delta, -ref.correction(ts), atol=1e-12)
    assert (np.abs(delta) <= ref.delta_max + 1e-12).all()
    after = ts > t0 + ref.window + 1e-9
    assert np.abs(delta[after]).max() < 1e-12


@pytest.mark.parametrize("t0", [0.3, 1.5, 2.45, 3.9, 5.0])
def test_online_reference_from_any_state(plan, t0):
    z = PlanZmpReference(plan)
    rng = np.random.default_rng(int(t0 * 100))
    c0 = z.evaluate(t0) + rng.uniform(-0.05, 0.05, 2)
    dc0 = rng.uniform(-0.3, 0.3, 2)
    ref = OnlineComPlanner(z, OMEGA2, t0, c0, dc0, window=0.4)
    s = ref.sample(t0)
    np.testing.assert_allclose(s.c, c0, atol=1e-12)
    np.testing.assert_allclose(s.dc, dc0, atol=1e-12)
    _lipm_checks(ref, t0, plan.duration + 1.0)
    # bounded: it comes to rest on the final ZMP
    late = ref.sample(plan.duration + 8.0)
    np.testing.assert_allclose(late.c, z.end, atol=1e-6)
    assert np.abs(late.dc).max() < 1e-5


def test_online_reference_agrees_with_the_bounded_planner(plan):
    """Started from the bounded planner's own state, the online reference
    needs no correction and follows the same CoM until the final double
    support, whose end correction the bounded planner has and which reaches
    back about 1 s (exp(-omega t)): they agree until 1 s before it."""
    z = PlanZmpReference(plan)
    bounded = BoundedComPlanner(z, OMEGA2, plan.duration, 1e-3)
    for t0 in (1.7, 3.0):
        s = bounded.sample(t0)
        ref = OnlineComPlanner(z, OMEGA2, t0, s.c, s.dc, window=0.4)
        assert np.abs(ref.lam).max() < 1e-4  # the end correction, again
        # the end correction reaches back like exp(-omega (T_f - t))
        ts = np.arange(t0, plan.duration - plan.final_double_support - 1.0,
                       0.01)
        c, _, _ = ref.evaluate(ts)
        cb, _, _ = bounded.evaluate(ts)
        assert np.abs(c - cb).max() < 2e-4


def test_online_reference_refuses_bad_input(plan):
    z = PlanZmpReference(plan)
    with pytest.raises(InvalidConfig, match="switch time"):
        OnlineComPlanner(z, OMEGA2, plan.duration + 1.0, [0, 0], [0, 0],
                         window=0.4)
    with pytest.raises(InvalidConfig, match="finite CoM state"):
        OnlineComPlanner(z, OMEGA2, 1.0, [np.nan, 0], [0, 0], window=0.4)
    with pytest.raises(InvalidConfig, match="window"):
        OnlineComPlanner(z, OMEGA2, 1.0, [0, 0], [0, 0], window=0.0)


def test_plan_starting_with_a_swing_under_way(plan):
    ph = plan.phases[3]  # the second swing
    assert ph.kind == "single"
    feet = {ph.swing_side: ph.swing_from,
            **ph.footholds}
    target = Foothold(ph.swing_to.x + 0.05, ph.swing_to.y, ph.swing_to.yaw)
    new = FootstepPlan(
        feet["left"], feet["right"],
        [Footstep(ph.swing_side, target, 0.6, 0.2)],
        single_support=plan.single_support,
        double_support=plan.double_support, initial_double_support=0.0,
        final_double_support=1.0, sole_x=plan.sole_x, sole_y=plan.sole_y,
        max_step_length=plan.max_step_length, start_time=ph.t_start)
    assert new.phases[0].kind == "single"
    assert new.phases[0].t_start == ph.t_start
    assert new.phases[0].t_end == pytest.approx(ph.t_start + 0.6)
    assert new.phases[1].duration == pytest.approx(0.2)  # the step.s own
    again = FootstepPlan.from_dict(new.to_dict())
    assert [(p.t_start, p.t_end, p.kind) for p in again.phases] == \
        [(p.t_start, p.t_end, p.kind) for p in new.phases]
    # its ZMP starts on the stance foot
    z = PlanZmpReference(new)
    stance = new.phases[0].footholds
    (side,) = stance
    np.testing.assert_allclose(z.evaluate(ph.t_start),
                               new.sole_center(stance[side]))
    # zero initial double support needs a step; negative is refused
    with pytest.raises(InvalidFootstepPlan, match="initial_double_support"):
        FootstepPlan(feet["left"], feet["right"], [], single_support=0.8,
                     double_support=0.3, initial_double_support=0.0,
                     final_double_support=1.0, sole_x=plan.sole_x,
                     sole_y=plan.sole_y)


def test_redirected_swing_is_continuous():
    sw = SwingFootTrajectory([0.0, 0.1, 0.0, 0.0], [0.25, 0.1, 0.0, 0.1],
                             0.8, 0.05, 1.0)
    for t in (1.2, 1.4, 1.6):
        new = RetargetedSwing(sw, t, [0.35, 0.18, 0.0, -0.2], t + 0.3)
        a, b = sw.at(t), new.at(t)
        np.testing.assert_allclose(b.transform.translation,
                                   a.transform.translation, atol=1e-12)
        np.testing.assert_allclose(b.transform.rotation,
                                   a.transform.rotation, atol=1e-12)
        np.testing.assert_allclose(b.velocity, a.velocity, atol=1e-12)
        np.testing.assert_allclose(b.acceleration, a.acceleration,
                                   atol=1e-9)
        end = new.at(t + 0.3)
        np.testing.assert_allclose(end.transform.translation,
                                   [0.35, 0.18, 0.0], atol=1e-12)
        assert math.isclose(math.atan2(end.transform.rotation[1, 0],
                                       end.transform.rotation[0, 0]), -0.2,
                            abs_tol=1e-12)
        # derivatives by finite differences
        h = 1e-6
        for s in (t + 0.05, t + 0.2):
            v = (new.at(s + h).transform.translation
                 - new.at(s - h).transform.translation) / (2 * h)
            np.testing.assert_allclose(v, new.at(s).velocity[:3], atol=1e-6)
            acc = (new.at(s + h).velocity - new.at(s - h).velocity) / (2 * h)
            np.testing.assert_allclose(acc, new.at(s).acceleration,
                                       atol=1e-4)
        assert new.t_start == sw.t_start
        assert new.duration == pytest.approx(t + 0.3 - 1.0)


def _controller(talos, plan):
    """A controller fed a frozen state (its references do not care; step
    adaptation, which would react to the frozen CoM, is off)."""
    q, v = talos.reference_state()
    config = ControllerConfig.for_robot(talos).updated(
        {"step_adaptation": {"enabled": False}})
    ctl = WalkingController(talos, plan, config, 1e-3)
    forces = np.zeros((8, 3))
    forces[:, 2] = ctl.weight / 8
    ctl.reset(q, v)
    return ctl, q, v, forces


def _replan(ctl, plan, t, starts, refs):
    zmp = ctl.centroidal.zmp_controller
    c, dc = zmp.c_des, zmp.dc_des
    old = ctl.state.com_reference.sample(t)
    ctl.replan(plan, t)
    # replan does not touch the generator's state
    np.testing.assert_array_equal(zmp.c_des, c)
    np.testing.assert_array_equal(zmp.dc_des, dc)
    starts.append((t, old.c, old.dc))
    refs.append((t, old.c, old.dc, ctl.state.com_reference))


def test_replan_keeps_the_desired_com_continuous(talos, plan):
    """A replan between two ticks (double support, then a swing redirected
    in flight) leaves the desired CoM (the generator) untouched and
    continuous in position and velocity, starts the new reference at the
    old one's state, and redirects the swing; the controller then follows
    the new plan (its swing lands where the new plan says)."""
    ctl, q, v, forces = _controller(talos, plan)
    dt = ctl.dt
    outs = []
    starts, starts_refs = [], []
    # the state is frozen: the controller does not care, its references do
    for k in range(int(1.3 / dt)):
        t = k * dt
        outs.append(ctl.step(t, q, v, forces))
        if abs(t - 0.6) < dt / 2:
            steps = [Footstep(s.side, Foothold(s.target.x + 0.03,
                                               s.target.y, s.target.yaw))
                     for s in plan.steps]
            feet = {s: Foothold(*ctl.state.anchor[s].translation[:2], 0.0)
                    for s in ("left", "right")}
            new = FootstepPlan(
                feet["left"], feet["right"], steps,
                single_support=plan.single_support,
                double_support=plan.double_support,
                initial_double_support=plan.phases[0].t_end - (t + dt),
                final_double_support=plan.final_double_support,
                sole_x=plan.sole_x, sole_y=plan.sole_y,
                max_step_length=plan.max_step_length, start_time=t + dt)
            _replan(ctl, new, t + dt, starts, starts_refs)
        if abs(t - 1.1) < dt / 2:
            assert ctl.state.swing_side is not None
            ph = ctl.state.plan.phase_at(t + dt)
            to = ph.swing_to
            moved = Foothold(to.x + 0.05, to.y + 0.02, to.yaw)
            steps = [Footstep(ph.swing_side, moved)] + [
                Footstep(s.side, s.target)
                for s in ctl.state.plan.steps[1:]]
            new = FootstepPlan(
                ph.swing_from if ph.swing_side == "left"
                else ph.footholds["left"],
                ph.swing_from if ph.swing_side == "right"
                else ph.footholds["right"],
                steps, single_support=plan.single_support,
                double_support=plan.double_support,
                initial_double_support=0.0,
                final_double_support=plan.final_double_support,
                sole_x=plan.sole_x, sole_y=plan.sole_y,
                max_step_length=plan.max_step_length, start_time=ph.t_start)
            _replan(ctl, new, t + dt, starts, starts_refs)
            assert np.allclose(ctl.state.swing.end[:2], [moved.x, moved.y])
    assert len(ctl.statistics().replans) == 2
    c = np.array([o.com_des[:2] for o in outs])
    dc = np.array([o.com_des_vel for o in outs])
    ddc = np.array([o.com_des_acc for o in outs])
    # one tick of the generator: c_{k+1} - c_k = dc dt + O(dt^2), and the
    # same for dc; at a replan the increments are those of the ticks
    # around it (the frozen state makes the generator drift: compare
    # locally)
    pos = np.abs(c[1:] - c[:-1] - dc[:-1] * dt).max(axis=1)
    vel = np.abs(dc[1:] - dc[:-1] - ddc[:-1] * dt).max(axis=1)
    for k in (600, 1100):
        near = np.r_[k - 20:k - 1, k + 2:k + 20]
        assert pos[k] <= 2.0 * pos[near].max() + 1e-12
        assert vel[k] <= 2.0 * vel[near].max() + 1e-12
    swing = np.array([o.swing_target for o in outs])
    assert np.isfinite(swing[int(1.2 / dt)]).all()
    # the new references go on from the old ones' state at the switch
    assert [x[0] for x in starts] == [
        r[0] for r in ctl.statistics().replans]
    for t1, c1, dc1, ref in starts_refs:
        sample = ref.sample(t1)
        np.testing.assert_allclose(sample.c, c1, atol=1e-12)
        np.testing.assert_allclose(sample.dc, dc1, atol=1e-12)


def test_replan_refuses_a_plan_that_disagrees(talos, plan):
    ctl, q, v, forces = _controller(talos, plan)
    ctl.step(0.0, q, v, forces)
    feet = {s: Foothold(*ctl.state.anchor[s].translation[:2], 0.0)
            for s in ("left", "right")}
    kwargs = dict(single_support=0.8, double_support=0.3,
                  final_double_support=1.0, sole_x=plan.sole_x,
                  sole_y=plan.sole_y, max_step_length=plan.max_step_length)
    swinging = FootstepPlan(feet["left"], feet["right"],
                            [Footstep("right", feet["right"])],
                            initial_double_support=0.0, start_time=0.0,
                            **kwargs)
    with pytest.raises(InvalidFootstepPlan, match="both feet are down"):
        ctl.replan(swinging, 0.001)
    far = FootstepPlan(Foothold(feet["left"].x + 0.1, feet["left"].y),
                       Foothold(feet["right"].x + 0.1, feet["right"].y),
                       [], initial_double_support=1.0, start_time=0.0,
                       **kwargs)
    with pytest.raises(InvalidFootstepPlan, match="the plan puts it"):
        ctl.replan(far, 0.001)
    late = FootstepPlan(feet["left"], feet["right"], [],
                        initial_double_support=1.0, start_time=0.5,
                        **kwargs)
    with pytest.raises(InvalidFootstepPlan, match="covering t"):
        ctl.replan(late, 0.001)


def test_a_replanner_asks_and_the_tick_follows(talos):
    """The velocity follower reads the controller and returns a request;
    the controller is unchanged until its tick follows the request (the
    one replanning point of ``step``), with the request's plan and
    reason."""
    from wbc.control.replanning import Replan
    from wbc.control.velocity_follower import VelocityFollower
    from wbc.planning.velocity import VelocityCommand, VelocityLimits

    rest = gaits.standing_plan(talos, duration=3.0)
    ctl, q, v, forces = _controller(talos, rest)
    limits = VelocityLimits.for_robot(talos, 0.8, 0.3)
    follower = VelocityFollower(limits, 0.8, 0.3)
    ctl.step(0.0, q, v, forces)  # no follower yet: at rest
    follower.set_command(VelocityCommand(0.2, 0.0, 0.0))
    plan_before = ctl.state.plan
    replans_before = ctl.statistics().replans
    request = follower.check(ctl.state, 0.001)
    assert isinstance(request, Replan)
    assert request.reason == "velocity command"
    assert request.com_state is None  # the reference goes on continuously
    assert ctl.state.plan is plan_before
    assert ctl.statistics().replans == replans_before
    assert len(request.plan.steps) == follower.horizon_steps
    # asked again with nothing new: no request
    assert follower.check(ctl.state, 0.001) is None

    follower = VelocityFollower(limits, 0.8, 0.3)
    follower.set_command(VelocityCommand(0.2, 0.0, 0.0))
    ctl.follow(follower)
    ctl.step(0.001, q, v, forces)
    assert [r[1] for r in ctl.statistics().replans] == ["velocity command"]
    assert ctl.state.plan.steps == request.plan.steps


def test_a_stop_after_an_early_touchdown_keeps_the_final_double_support(
        talos):
    """The last step of a stop lands early: the follower's plan waits to
    the end of the step's single support and then for the double support
    the stop had after it (its final one, 1 s), not a step's 0.3 s, so
    the reference ZMP comes to the feet's middle as slowly as planned."""
    import types

    import pinocchio as pin

    from wbc.control.velocity_follower import (
        FINAL_DOUBLE_SUPPORT,
        VelocityFollower,
    )
    from wbc.planning.velocity import VelocityLimits

    limits = VelocityLimits.for_robot(talos, 0.8, 0.3)
    start = gaits.standing_plan(talos, duration=1.0)
    feet = dict(start.phases[0].footholds)
    last = Footstep("right", feet["right"])  # to rest beside the left
    stop = start.continued(feet, [last], start_time=0.0,
                           initial_double_support=0.3, single_support=0.8,
                           double_support=0.3,
                           final_double_support=FINAL_DOUBLE_SUPPORT)
    k, single = next((i, ph) for i, ph in enumerate(stop.phases)
                     if ph.kind == "single")
    t = single.t_end - 0.02  # landed 20 ms early
    anchors = {}
    for side in ("left", "right"):
        f = last.target if side == "right" else feet[side]
        anchors[side] = pin.SE3(pin.utils.rpyToMatrix(0, 0, f.yaw),
                                np.array([f.x, f.y, 0.0]))
    ctl = types.SimpleNamespace(
        plan=stop, swing_side=None, swing=None, touchdowns=1,
        swing_phase_index=k, last_swing_side="right", anchor=anchors)
    follower = VelocityFollower(limits, 0.8, 0.3)
    request = follower.check(ctl, t)
    assert request is not None and not request.plan.steps
    first = request.plan.phases[0]
    assert first.kind == "double"
    assert first.t_start == pytest.approx(t)
    assert first.t_end - t == pytest.approx(0.02 + FINAL_DOUBLE_SUPPORT)
