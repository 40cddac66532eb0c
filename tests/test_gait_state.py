"""The gait state machine: lift-off from the plan, touchdown from forces.

Replayed on the forces a recorded walk measured, the gait state gives the
stance the walk's controller used at every tick and its touchdown
delays; on made-up forces, each rule of the machine: no touchdown before
``early_touchdown_phase`` of the swing, an early one counted, a late one
delayed by exactly its lateness, the landing deadline, the descent of a
late target, and the contact switches in the order they happen.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.control.gait_state import GaitState, SwingBuilder
from wbc.control.settings import ControllerConfig
from wbc.model.robot import SIDES
from wbc.planning.footstep_plan import FootstepPlan
from wbc.planning.gaits import straight_plan

WEIGHT = 900.0  # [N]


class Switches:
    """A ContactSwitch that notes each switch."""

    def __init__(self):
        self.events: list[tuple[str, str]] = []

    def lift(self, side):
        self.events.append(("lift", side))

    def land(self, side, transform_sole_to_world):
        assert isinstance(transform_sole_to_world, pin.SE3)
        self.events.append(("land", side))


def _gait(robot, config, poses):
    desc = robot.description
    return GaitState(config, WEIGHT, desc.sole_corners_in_sole,
                     SwingBuilder(desc, None, config.step_height,
                                  config.swing_heel_off),
                     lambda side: poses[side].copy())


def _poses(robot, q):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return {s: data.oMf[robot.sole_frame_ids[s]].copy() for s in SIDES}


def test_replayed_on_a_walks_forces_it_gives_the_walks_stance(
        talos, recorded_walk):
    """The forces the controller measured at each tick (the run's
    ``contact_forces``) and the plan: the same stance at every tick, the
    same touchdown delays, one lift-off and one touchdown per step."""
    log, summary = recorded_walk.log, recorded_walk.summary
    config = ControllerConfig.for_robot(talos)
    plan = straight_plan(talos, n_steps=2)
    poses = {}
    gait = _gait(talos, config, poses)
    switches = Switches()
    poses.update(_poses(talos, log["q"][0]))
    gait.start(poses, False, switches)
    stance = []
    for k, t in enumerate(log["t"]):
        poses.update(_poses(talos, log["q"][k]))
        gait.update(float(t), plan, log["contact_forces"][k], switches)
        stance.append([gait.stance[s] for s in SIDES])
    np.testing.assert_array_equal(np.array(stance), log["stance"])
    assert list(gait.touchdown_delays) == summary["touchdown_delays"]
    assert gait.early_touchdowns == summary["early_touchdowns"]
    assert gait.touchdowns == len(plan.steps) == 2
    sides = [s.side for s in plan.steps]
    assert switches.events == [("land", "left"), ("land", "right")] + [
        e for s in sides for e in (("lift", s), ("land", s))]
    # each lift-off at the first tick of its single support
    singles = [ph for ph in plan.phases if ph.kind == "single"]
    t, st = log["t"], log["stance"]
    for ph in singles:
        k = SIDES.index(ph.swing_side)
        i = np.flatnonzero(np.abs(t - ph.t_start) < 1e-9)[0]
        assert not st[i, k] and st[i - 1, k]
    # touchdown at the first tick past 80 % of the swing where the swing
    # sole carries more than 5 % of the weight
    ph = singles[0]
    k = SIDES.index(ph.swing_side)
    n = log["contact_forces"].shape[1] // 2
    load = log["contact_forces"][:, k * n:(k + 1) * n, 2].sum(axis=1)
    weight = talos.mass * 9.81
    progress = (t - ph.t_start) / ph.duration
    ready = (progress >= 0.8) & (load > 0.05 * weight) & (t >= ph.t_start)
    landed = np.flatnonzero(ready)[0]
    assert st[landed, k] and not st[landed - 1, k]
    assert summary["touchdown_delays"][0] == pytest.approx(
        t[landed] - ph.t_end, abs=1e-9)


def _in_swing(talos, **controller):
    """A gait state lifted at the start of the first swing of a 2-step
    plan (its sole poses the reference posture's)."""
    config = ControllerConfig.for_robot(talos).updated(controller)
    plan = straight_plan(talos, n_steps=2)
    q, _ = talos.reference_state()
    poses = _poses(talos, q)
    gait = _gait(talos, config, poses)
    switches = Switches()
    gait.start(poses, False, switches)
    ph = plan.phases[1]
    gait.update(ph.t_start, plan, np.zeros((8, 3)), switches)
    assert gait.swing_side == ph.swing_side
    assert not gait.stance[ph.swing_side]
    return gait, plan, ph, switches, config


def _load(side, newtons):
    f = np.zeros((8, 3))
    k = SIDES.index(side)
    f[4 * k:4 * k + 4, 2] = newtons / 4
    return f


def test_a_load_before_the_early_phase_is_not_a_touchdown(talos):
    gait, plan, ph, switches, config = _in_swing(talos)
    side = ph.swing_side
    heavy = _load(side, 0.5 * WEIGHT)
    t = ph.t_start + 0.79 * ph.duration
    gait.update(t, plan, heavy, switches)
    assert gait.swing_side == side and gait.touchdowns == 0
    # 80 % of the swing: early, counted, no delay
    gait.update(ph.t_start + 0.81 * ph.duration, plan, heavy, switches)
    assert gait.swing_side is None and gait.stance[side]
    assert (gait.early_touchdowns, gait.touchdown_delays) == (1, ())
    assert switches.events[-1] == ("land", side)


def test_a_light_load_is_not_a_touchdown_and_a_late_one_is_delayed(talos):
    gait, plan, ph, switches, config = _in_swing(talos)
    side = ph.swing_side
    light = _load(side, 0.9 * config.touchdown_force * WEIGHT)
    gait.update(ph.t_end + 0.01, plan, light, switches)
    assert gait.swing_side == side
    gait.update(ph.t_end + 0.02,
                plan, _load(side, 1.1 * config.touchdown_force * WEIGHT),
                switches)
    assert gait.swing_side is None
    assert gait.touchdown_delays == pytest.approx((0.02,), abs=1e-12)
    assert gait.early_touchdowns == 0


def test_no_contact_is_given_up_at_the_landing_deadline(talos):
    gait, plan, ph, switches, config = _in_swing(
        talos, max_touchdown_delay=0.05)
    side = ph.swing_side
    assert gait.landing_deadline == pytest.approx(ph.t_end + 0.05)
    gait.update(ph.t_end + 0.05, plan, np.zeros((8, 3)), switches)
    assert gait.swing_side == side  # not past it yet
    gait.update(ph.t_end + 0.051, plan, np.zeros((8, 3)), switches)
    assert gait.swing_side is None and gait.stance[side]
    assert gait.touchdown_delays == pytest.approx((0.051,), abs=1e-12)


def test_a_late_target_keeps_going_down_at_the_descent_speed(talos):
    gait, plan, ph, switches, config = _in_swing(talos, descent_speed=0.2)
    at_end = gait.swing_target(ph.t_end)
    late = gait.swing_target(ph.t_end + 0.03)
    np.testing.assert_allclose(late.transform.translation[:2],
                               at_end.transform.translation[:2], atol=1e-12)
    assert late.transform.translation[2] == pytest.approx(
        at_end.transform.translation[2] - 0.2 * 0.03, abs=1e-12)
    np.testing.assert_array_equal(late.velocity, at_end.velocity)
    # the landing point, and none with both feet down
    to = ph.swing_to
    np.testing.assert_allclose(gait.landing, [to.x, to.y, 0.0], atol=1e-12)


def test_the_contact_state_caches_follow_the_switches(talos):
    """The support polygon and the torso heading are kept per contact
    state: the same arrays until a switch, new ones after it."""
    config = ControllerConfig.for_robot(talos)
    plan = straight_plan(talos, n_steps=2)
    q, _ = talos.reference_state()
    poses = _poses(talos, q)
    gait = _gait(talos, config, poses)
    switches = Switches()
    gait.start(poses, False, switches)
    both, rot = gait.support_polygon(), gait.torso_rotation()
    assert gait.support_polygon() is both and gait.torso_rotation() is rot
    gait.update(plan.phases[1].t_start, plan, np.zeros((8, 3)), switches)
    one = gait.support_polygon()
    assert one is not both and len(one) == 4
    assert gait.torso_rotation() is not rot
    # the heading: the mean yaw of the stance sole and the landing
    yaw = math.atan2(gait.torso_rotation()[1, 0], gait.torso_rotation()[0, 0])
    assert yaw == pytest.approx(0.0, abs=1e-9)  # a straight walk
    # the load share: 1 with the ZMP on the left sole, 0 on the right
    left, right = (poses[s].translation for s in SIDES)
    assert gait.load_share(left[:2]) == 1.0
    assert gait.load_share(right[:2]) == 0.0
    assert gait.load_share(0.5 * (left + right)[:2]) == pytest.approx(0.5)


def test_terrain_swing_search_runs_before_its_lift_off(talos, monkeypatch):
    """Up and down two stairs: each terrain swing's clearance search runs
    in bounded parts on the ticks with both feet down, none of it in the
    lift-off tick (no sole pose of a search evaluated there, at most
    SEARCH_CHUNK in any tick), and the swing flown from the measured
    lift-off pose has the apex and lift fraction that ``terrain_swing``
    finds from the foot's anchor."""
    from wbc.control.gait_state import SEARCH_STEPS_PER_TICK
    from wbc.planning import swing_foot
    from wbc.planning.gaits import terrain_plan
    from wbc.terrain import parse_terrain_spec

    terrain = parse_terrain_spec("stairs:0.15:0.30:2").build()
    plan = terrain_plan(talos, terrain)
    config = ControllerConfig.for_robot(talos)
    desc = talos.description
    poses = {s: plan.phases[0].footholds[s].pose() for s in SIDES}
    gait = GaitState(config, WEIGHT, desc.sole_corners_in_sole,
                     SwingBuilder(desc, terrain, config.step_height,
                                  config.swing_heel_off),
                     lambda side: poses[side].copy())
    switches = Switches()
    gait.start(poses, True, switches)
    evaluated = [0]
    pose_at = swing_foot.TerrainSwing.pose_at

    def counted(self, t):
        evaluated[0] += 1
        return pose_at(self, t)

    monkeypatch.setattr(swing_foot.TerrainSwing, "pose_at", counted)
    n = len(desc.sole_corners_in_sole)
    points = swing_foot.sole_points(desc.sole_x, desc.sole_y)
    terrain_lifts, most = 0, 0
    for t in np.arange(0.0, plan.duration, 1e-3):
        t = float(t)
        forces = np.zeros((2 * n, 3))
        swing, side = gait.swing, gait.swing_side
        if side is not None and t >= swing.t_start + swing.duration:
            k = SIDES.index(side)
            forces[k * n:(k + 1) * n, 2] = WEIGHT
            landing = plan.phase_at(swing.t_start).swing_to.pose()
            poses[side] = pin.SE3(landing.rotation,
                                  landing.translation + [1e-3, 0.0, 0.0])
        anchors = dict(gait.anchor)
        before = evaluated[0]
        gait.update(t, plan, forces, switches)
        most = max(most, evaluated[0] - before)
        if side is None and gait.swing_side is not None:
            lifted = gait.swing_side
            assert evaluated[0] == before  # nothing searched in this tick
            ph = plan.phase_at(t)
            if not isinstance(gait.swing, swing_foot.TerrainSwing):
                assert ph.swing_to.flat and ph.swing_from.flat
                continue
            terrain_lifts += 1
            toe = float(desc.sole_x[1])
            steps = swing_foot.terrain_swing_search(
                terrain, anchors[lifted], ph.swing_to.pose(), 1.0,
                config.step_height, 0.0, points, config.swing_heel_off, toe)
            while True:  # the search run whole, from the anchor
                try:
                    next(steps)
                except StopIteration as done:
                    top, lift = done.value
                    break
            flown = swing_foot.TerrainSwing(
                poses[lifted], ph.swing_to.pose(), ph.t_end - t,
                config.step_height, t, top, lift, config.swing_heel_off,
                toe)
            assert gait.swing.lift == lift
            assert gait.swing.apex == flown.apex
            np.testing.assert_array_equal(gait.swing.p0,
                                          poses[lifted].translation)
        elif side is None:
            # the lifting foot moves a little while it is down (measured)
            nxt = plan.phases[min(plan.phase_index_at(t) + 1,
                                  len(plan.phases) - 1)]
            if nxt.kind == "single":
                p = poses[nxt.swing_side]
                poses[nxt.swing_side] = pin.SE3(
                    p.rotation, p.translation + [0.0, 0.0, 1e-7])
    assert terrain_lifts == sum(
        1 for ph in plan.phases if ph.kind == "single"
        and not (ph.swing_to.flat and ph.swing_from.flat)) > 0
    assert gait.late_swing_searches == 0
    assert 0 < most <= swing_foot.SEARCH_CHUNK * SEARCH_STEPS_PER_TICK


@pytest.mark.parametrize("relative", [False, True])
def test_a_swing_lands_at_the_plans_height_above_the_stance_anchor(
        talos, relative):
    """With the landing relative to the stance (an estimated state, whose
    height drifts), the swing's landing pose is raised by the stance
    anchor's height above its planned foothold, also when the landing is
    retargeted in flight; without it, the plan's world height (0 here)."""
    config = ControllerConfig.for_robot(talos)
    plan = straight_plan(talos, n_steps=2)
    q, _ = talos.reference_state()
    poses = _poses(talos, q)
    drift = -0.0023  # [m]: the estimate's floor below the plan's
    for s in SIDES:
        poses[s].translation[2] += drift
    gait = _gait(talos, config, poses)
    gait.land_relative_to_stance(relative)
    switches = Switches()
    gait.start(poses, False, switches)
    ph = plan.phases[1]
    gait.update(ph.t_start, plan, np.zeros((8, 3)), switches)
    other = SIDES[1 - SIDES.index(ph.swing_side)]
    assert ph.footholds[other].z == 0.0 == ph.swing_to.z
    rise = drift if relative else 0.0
    assert gait.swing.end[2] == pytest.approx(rise, abs=1e-15)
    end = gait.swing_target(ph.t_end).transform.translation
    assert end[2] == pytest.approx(rise, abs=1e-12)
    assert end[:2] == pytest.approx([ph.swing_to.x, ph.swing_to.y],
                                    abs=1e-12)
    # retargeted 3 cm forward at mid swing: the same height
    t = 0.5 * (ph.t_start + ph.t_end)
    d = plan.to_dict()
    d["steps"][0]["target"]["x"] += 0.03
    moved = FootstepPlan.from_dict(d)
    gait.follow(moved, t, gait.check_plan(moved, t))
    assert gait.swing.end[0] == pytest.approx(ph.swing_to.x + 0.03)
    assert gait.swing.end[2] == pytest.approx(rise, abs=1e-15)
