"""Walking on terrain: 3-D footholds, their checks, the stairs gait,
terrain swings, the CoM height reference and a stair walk in the plant."""

import math

import numpy as np
import pytest
from plan_constants import SOLE_X, SOLE_Y
from plan_constants import TIMES as PLAN_TIMES

from wbc.control.settings import ControllerConfig
from wbc.exceptions import InvalidConfig, InvalidFootstepPlan
from wbc.planning.com_reference import ComHeightReference
from wbc.planning.footstep_plan import Foothold, Footstep, FootstepPlan
from wbc.planning.gaits import (
    FOOTHOLD_MARGIN,
    Timing,
    foothold_on,
    straight_plan,
    terrain_plan,
)
from wbc.planning.swing_foot import (
    SWING_MARGIN,
    TerrainSwing,
    check_swing_clearance,
    sole_points,
    swing_clearance,
    terrain_swing,
)
from wbc.terrain import FLOOR, parse_terrain_spec

TIMES = dict(PLAN_TIMES, sole_x=SOLE_X, sole_y=SOLE_Y)
LEFT, RIGHT = Foothold(0.0, 0.085), Foothold(0.0, -0.085)


def stairs(spec="stairs:0.15:0.30:6"):
    return parse_terrain_spec(spec).build()


# ----------------------------------------------------------------------
# 3-D footholds

def test_flat_foothold_defaults_and_dict_unchanged():
    f = Foothold(0.1, 0.2, 0.3)
    assert f.flat and (f.z, f.pitch, f.roll) == (0.0, 0.0, 0.0)
    assert f.to_dict() == {"x": 0.1, "y": 0.2, "yaw": 0.3}
    g = Foothold(0.1, 0.2, 0.3, 0.15, -0.1)
    assert not g.flat
    assert Foothold.from_dict(g.to_dict()) == g


def test_foothold_pose_round_trip():
    f = Foothold(0.4, -0.1, 0.2, 0.3, -0.17, 0.05)
    back = Foothold.of_pose(f.pose(), inclined=True)
    for k in ("x", "y", "yaw", "z", "pitch", "roll"):
        assert getattr(back, k) == pytest.approx(getattr(f, k), abs=1e-12)
    # without inclined: the old flat foothold of the pose
    assert Foothold.of_pose(f.pose()).flat


def test_rise_beyond_the_limit_is_refused_naming_the_step():
    up = Foothold(0.25, -0.085, 0.0, 0.21)
    with pytest.raises(InvalidFootstepPlan, match=r"Step 0 \(right\): rise "
                       r"0\.210 m .*max_step_rise"):
        FootstepPlan(LEFT, RIGHT, [Footstep("right", up)], **TIMES,
                     max_step_rise=0.2)
    # within the limit: accepted
    FootstepPlan(LEFT, RIGHT, [Footstep("right", up)], **TIMES,
                 max_step_rise=0.22)


def test_drop_beyond_the_limit_is_refused_naming_the_step():
    high_l, high_r = LEFT.with_height(0.3), RIGHT.with_height(0.3)
    down = Foothold(0.25, 0.085, 0.0, 0.05)
    steps = [Footstep("right", RIGHT.with_height(0.3)),
             Footstep("left", down)]
    with pytest.raises(InvalidFootstepPlan, match=r"Step 1 \(left\): drop "
                       r"0\.250 m .*max_step_drop"):
        FootstepPlan(high_l, high_r, steps, **TIMES, max_step_drop=0.2)


def test_reach_counts_the_height():
    # 0.30 ahead and 0.17 aside: 0.345 m on the floor, within 0.36 m;
    # 0.15 m higher: 0.376 m, beyond it
    flat = Foothold(0.30, -0.085)
    FootstepPlan(LEFT, RIGHT, [Footstep("right", flat)], **TIMES,
                 max_step_length=0.36)
    with pytest.raises(InvalidFootstepPlan, match=r"Step 0 \(right\): "
                       r"stance-to-target distance 0\.37\d m beyond reach"):
        FootstepPlan(LEFT, RIGHT, [Footstep("right", flat.with_height(0.15))],
                     **TIMES, max_step_length=0.36)


def test_terrain_gait_turns_plan_errors_into_invalid_config(talos):
    # 0.25 m rises: beyond Talos' max_step_rise (0.2 m)
    with pytest.raises(InvalidConfig, match=r"terrain: Step \d+ .*rise "
                       r"0\.250 m"):
        terrain_plan(talos, stairs("stairs:0.25:0.30:2"))


# ----------------------------------------------------------------------
# the stairs gait

def test_stairs_footholds_each_on_one_tread(talos):
    terrain = stairs()
    plan = terrain_plan(talos, terrain)
    corners = [plan.sole_corners(s.target) for s in plan.steps]
    treads = set()
    for s, c in zip(plan.steps, corners):
        surface = terrain.patch_fits(c, FOOTHOLD_MARGIN)
        assert surface is not None, f"{s} straddles an edge"
        # its height is the tread's, the sole flat on it
        assert s.target.z == pytest.approx(float(surface.z(s.target.x)))
        assert s.target.pitch == 0.0 and s.target.roll == 0.0
        treads.add(surface.name)
    # every tread and the landing are stepped on, up and down
    assert {f"tread {k}" for k in range(1, 12) if k != 6} <= treads
    assert "landing" in treads
    # up and down again: it ends on the floor, feet side by side
    end = plan.final_footholds
    assert end["left"].flat and end["right"].flat
    assert end["left"].x == pytest.approx(end["right"].x)
    # both feet on every tread: no swing rises more than one stair
    for ph in plan.phases:
        if ph.kind == "single":
            assert abs(ph.swing_to.z - ph.swing_from.z) <= 0.15 + 1e-9


def test_slope_footholds_lie_on_the_incline(talos):
    terrain = parse_terrain_spec("slope:10").build()
    plan = terrain_plan(talos, terrain)
    inclined = [s.target for s in plan.steps if s.target.pitch != 0.0]
    assert inclined
    for f in inclined:
        corners = f.corners_3d(np.array([[x, y] for x in SOLE_X
                                         for y in SOLE_Y]))
        # every corner on the surface: the sole flat on the incline
        assert np.allclose(corners[:, 2], terrain.heights(corners[:, :2]),
                           atol=1e-9)
        assert abs(f.pitch) == pytest.approx(math.radians(10.0))


def test_foothold_on_refuses_a_sole_across_an_edge():
    terrain = stairs()
    # tread 1 spans x in [0.5, 0.8]; a sole origin at 0.5 straddles the
    # riser, one at 0.656 (the tread's middle) fits
    assert foothold_on(terrain, 0.5, 0.0, 0.0, SOLE_X, SOLE_Y) is None
    f = foothold_on(terrain, 0.656, 0.0, 0.0, SOLE_X, SOLE_Y)
    assert f is not None and f.z == pytest.approx(0.15)


def test_flat_terrain_gait_is_the_straight_gait(talos):
    # the walk wiring uses terrain_plan only off the floor: the straight
    # gait's plan is what it always was (its own function, unchanged)
    a, b = straight_plan(talos), straight_plan(talos)
    assert a.to_dict() == b.to_dict()
    assert all(s.target.flat for s in a.steps)


# ----------------------------------------------------------------------
# terrain swings

@pytest.mark.slow
@pytest.mark.parametrize("heel_off", [0.0, ControllerConfig().swing_heel_off])
@pytest.mark.parametrize("spec", ["stairs:0.15:0.30:3", "slope:10",
                                  "stairs:0.18:0.28:3"])
def test_swing_soles_clear_the_terrain(talos, spec, heel_off):
    """Every sole point stays SWING_MARGIN above the terrain while the
    sole moves horizontally, away from its own lift-off and touchdown
    surfaces (and half of it above those), sampled densely; with the
    heel-off too (the toe edge then rises straight up over its own
    footprint)."""
    terrain = parse_terrain_spec(spec).build()
    plan = terrain_plan(talos, terrain)
    pts = sole_points(plan.sole_x, plan.sole_y)
    h = talos.description.walking_limits.step_height
    toe = np.array([plan.sole_x[1], 0.0, 0.0])
    for ph in plan.phases:
        if ph.kind != "single":
            continue
        a, b = ph.swing_from.pose(), ph.swing_to.pose()
        sw = terrain_swing(terrain, a, b, ph.duration, h, 0.0, pts,
                           heel_off, toe[0])
        own = [terrain.surface_at(sw.p0[:2]), terrain.surface_at(sw.p1[:2])]
        for s in np.linspace(0.0, 1.0, 121):
            M = sw.at(s * ph.duration).transform
            world = pts @ M.rotation.T + M.translation
            under = terrain.heights(world[:, :2])
            gap = world[:, 2] - under
            assert gap.min() > -1e-9  # never inside the terrain
            if not sw.lift <= s <= 1.0 - sw.lift:
                # straight up or down over its own footprint
                end = a if s < 0.5 else b
                assert np.allclose((M.act(toe))[:2], end.act(toe)[:2])
                continue
            mine = np.zeros(len(world), bool)
            for surface in own:  # over its lift-off or landing surface
                mine |= (surface.contains(world[:, :2])
                         & np.isclose(under, surface.z(world[:, 0])))
            need = np.where(mine, 0.5, 1.0) * SWING_MARGIN - 1e-9
            assert np.all(gap >= need), (
                f"step {ph.step_index} at s = {s:.3f}: a sole point "
                f"{gap.min():.4f} m above the terrain")


def test_heel_off_swing_velocity_and_acceleration_are_its_derivatives():
    """The heel-off swing's twist and classical acceleration (world-
    aligned) are the finite differences of its poses; the sole pitches
    toe-down by heel_off at the end of the lift, about its toe edge, and
    is back on the straight swing's rotation before it comes down."""
    import pinocchio as pin

    R0 = pin.rpy.rpyToMatrix(0.0, 0.1, 0.3)
    R1 = pin.rpy.rpyToMatrix(0.05, -0.2, 0.5)
    a, b = pin.SE3(R0, np.array([0.1, 0.2, 0.3])), \
        pin.SE3(R1, np.array([0.4, 0.1, 0.15]))
    sw = TerrainSwing(a, b, 1.6, 0.05, 0.0, None, 0.2, 0.3, 0.1)
    flat = TerrainSwing(a, b, 1.6, 0.05, 0.0, None, 0.2)
    h = 1e-5
    for t in np.linspace(0.01, 1.59, 41):
        m, c, p = sw.at(t - h), sw.at(t), sw.at(t + h)
        M0, M1, M2 = m.transform, c.transform, p.transform
        v = (M2.translation - M0.translation) / (2 * h)
        acc = (M2.translation - 2 * M1.translation + M0.translation) / h**2
        w = M1.rotation @ pin.log3(M0.rotation.T @ M2.rotation) / (2 * h)
        dw = (p.velocity[3:] - m.velocity[3:]) / (2 * h)
        np.testing.assert_allclose(c.velocity[:3], v, atol=1e-7)
        np.testing.assert_allclose(c.velocity[3:], w, atol=1e-7)
        np.testing.assert_allclose(c.acceleration[:3], acc, atol=1e-4)
        np.testing.assert_allclose(c.acceleration[3:], dw, atol=1e-6)
    toe = np.array([0.1, 0.0, 0.0])
    lifted, straight = sw.at(0.2 * 1.6).transform, \
        flat.at(0.2 * 1.6).transform
    tilt = pin.log3(straight.rotation.T @ lifted.rotation)
    np.testing.assert_allclose(tilt, [0.0, 0.3, 0.0], atol=1e-12)
    np.testing.assert_allclose(lifted.act(toe), straight.act(toe),
                               atol=1e-12)
    for t in (0.8 * 1.6, 0.9 * 1.6, 1.6):
        assert sw.at(t).transform.isApprox(flat.at(t).transform, 1e-12)


def test_swing_reaches_its_poses_at_rest():
    a = Foothold(0.0, 0.0, 0.0).pose()
    b = Foothold(0.6, 0.0, 0.1, 0.3, -0.1).pose()
    sw = TerrainSwing(a, b, 1.2, 0.05, 2.0)
    for t, M in ((2.0, a), (3.2, b)):
        st = sw.at(t)
        assert np.allclose(st.transform.homogeneous, M.homogeneous)
        assert np.allclose(st.velocity, 0.0)
        assert np.allclose(st.acceleration, 0.0)
    mid = sw.at(2.6).transform.translation[2]
    assert mid == pytest.approx(0.35)  # the apex: above the higher pose


def test_swing_clearance_check_names_the_step(talos):
    terrain = stairs("stairs:0.15:0.30:2")
    plan = terrain_plan(talos, terrain)
    check_swing_clearance(plan, terrain, 0.05)
    # a box on the way, higher than the swing can clear
    from wbc.terrain import Surface, Terrain
    block = Surface((0.0, 0.6), (-1.0, 1.0), 0.2, name="wall")
    flat_plan = straight_plan(talos, n_steps=4)
    with pytest.raises(InvalidFootstepPlan, match=r"Step \d \(\w+\): the "
                       r"swing clears the terrain by"):
        check_swing_clearance(flat_plan, Terrain((block,), "boxes"), 0.05)
    pts = sole_points(plan.sole_x, plan.sole_y)
    away, own = swing_clearance(
        terrain_swing(terrain, Foothold(0, 0).pose(),
                      Foothold(0.3, 0).pose(), 1.0, 0.05, 0.0, pts),
        Terrain(), pts)
    assert away == math.inf and own >= 0.5 * SWING_MARGIN
    assert FLOOR.flat


# ----------------------------------------------------------------------
# CoM height reference

def test_height_reference_follows_the_support_smoothly(talos):
    terrain = stairs("stairs:0.15:0.30:2")
    plan = terrain_plan(talos, terrain)
    ref = ComHeightReference(plan, 0.877, 0.03, (0.0, 1.0), 0.0)
    ts = np.arange(0.0, plan.duration, 1e-3)
    z = np.array([ref.at(t) for t in ts])
    # continuous in position and velocity (finite differences)
    assert np.max(np.abs(np.diff(z[:, 0]))) < 1e-3
    assert np.max(np.abs(np.diff(z[:, 1]))) < 1e-2
    assert np.allclose(np.gradient(z[:, 0], ts)[5:-5], z[5:-5, 1],
                       atol=2e-3)
    # at each double support's end: walking height above the mean level
    for ph in plan.phases:
        if ph.kind == "double" and ph.step_index is not None:
            f = ph.footholds
            level = 0.5 * (f["left"].z + f["right"].z)
            assert ref.at(ph.t_end - 1e-9)[0] == pytest.approx(
                0.877 - 0.03 + level, abs=1e-6)
    assert ref.walking_height == pytest.approx(0.847)
    assert z[0, 0] == pytest.approx(0.877)


def test_height_reference_dips_on_a_step_down(talos):
    """With step_down_dip 1 a step down brings the level to the lower
    sole at touchdown and back to the mean by the end of the double
    support; steps up and level steps are what they were without it."""
    plan = terrain_plan(talos, stairs("stairs:0.15:0.30:2"))
    plain = ComHeightReference(plan, 0.877, 0.03, (0.0, 1.0), 0.0)
    dip = ComHeightReference(plan, 0.877, 0.03, (0.0, 1.0), 1.0)
    ts = np.arange(0.0, plan.duration, 1e-3)
    z = np.array([dip.at(t) for t in ts])
    assert np.max(np.abs(np.diff(z[:, 0]))) < 1e-3  # continuous
    assert np.allclose(np.gradient(z[:, 0], ts)[5:-5], z[5:-5, 1],
                       atol=2e-3)
    assert np.allclose(np.gradient(z[:, 1], ts)[5:-5], z[5:-5, 2],
                       atol=5e-2)
    swing, downs = None, 0
    for ph in plan.phases:
        if ph.kind == "single":
            swing = ph
            continue
        if ph.step_index is None or swing is None:
            continue
        f = ph.footholds
        mean = 0.5 * (f["left"].z + f["right"].z)
        low = min(f["left"].z, f["right"].z)
        before = 0.5 * (swing.swing_from.z
                        + (f["left"].z if swing.swing_side == "right"
                           else f["right"].z))
        at_touchdown = dip.at(ph.t_start)[0] - (0.877 - 0.03)
        if mean < before - 1e-9:  # a step down
            downs += 1
            assert at_touchdown == pytest.approx(low, abs=1e-9)
        else:
            assert dip.at(ph.t_start)[0] == plain.at(ph.t_start)[0]
        assert dip.at(ph.t_end - 1e-9)[0] == pytest.approx(
            0.877 - 0.03 + mean, abs=1e-6)
    # onto tread 1 and onto the floor, each by the leading then the
    # trailing foot (whose dip is nil: both soles at one height)
    assert downs == 4


# ----------------------------------------------------------------------
# a stair walk in the plant

@pytest.mark.slow
def test_talos_steps_up_a_stair_in_the_plant(talos):
    """Talos steps onto a 0.15 m stair, both feet, in the Pinocchio
    contact plant: no fall, the soles on the tread, the criteria of
    docs/walking.md and a single-support ZMP margin of 10 mm."""
    import pinocchio as pin

    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk
    from wbc.terrain import TerrainConfig

    table = TerrainConfig(kind="stairs", start=0.3, rise=0.15, count=1,
                          landing=0.6, down=False)
    terrain = table.build()
    full = terrain_plan(talos, terrain, timing=Timing(
        initial_double_support=0.5, final_double_support=0.3))
    # up to both feet on the landing
    k = next(i for i, s in enumerate(full.steps) if s.target.z > 0.0)
    plan = full.continued(
        {"left": full.left, "right": full.right}, full.steps[:k + 2],
        start_time=0.0, initial_double_support=0.5)
    assert {s.target.z for s in plan.steps[-2:]} == {0.15}
    result = run_walk(WalkConfig(plan=plan, terrain=table, settle_time=0.2))
    s = result.summary
    assert not result.fell, result.fall_reason
    assert s["max_sole_slip"] < 5e-3
    assert s["friction_cone_max_excess"] < 1e-6
    assert s["zmp_margin_single_min"] >= 0.010
    assert s["tau_over_limit_max"] <= 1.0 + 1e-6
    # each terrain swing's clearance search ran before its lift-off tick
    assert s["late_swing_searches"] == 0
    # the soles rest on the tread (its height, flat)
    q = result.log["q"][-1]
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, q)
    for side, fid in talos.sole_frame_ids.items():
        M = data.oMf[fid]
        assert M.translation[2] == pytest.approx(0.15, abs=3e-3), side
        assert M.rotation[2, 2] > math.cos(math.radians(1.0))


def test_g1_stairs_with_its_terrain_foot_separation():
    """G1's reach (0.30 m between sole centres) takes 0.25 m treads of
    0.10 m rises only with its feet 0.13 m apart (its description's
    terrain_foot_separation): each step within reach, with the height."""
    from wbc.model.robot import load_robot

    g1 = load_robot("g1")
    plan = terrain_plan(g1, stairs("stairs:0.10:0.25:2"))
    width = g1.description.walking_limits.terrain_foot_separation
    assert width == pytest.approx(0.13)
    for s in plan.steps:
        side = 1.0 if s.side == "left" else -1.0
        assert s.target.y * side > 0
    ys = {round(s.target.y, 6) for s in plan.steps}
    assert max(ys) - min(ys) == pytest.approx(width, abs=1e-6)
    assert max(s.target.z for s in plan.steps) == pytest.approx(0.20)


def test_step_adaptation_keeps_soles_on_the_patches():
    """An adapted foothold on terrain takes its patch's height, and one
    that would straddle an edge is refused (the plan holding it fails)."""
    from wbc.control.step_adaptation import _OFF_PATCH, _shifted

    terrain = stairs()
    f = Foothold(0.656, -0.085, 0.0, 0.15)  # tread 1's middle
    moved = _shifted(f, np.array([0.02, 0.01]), terrain, (SOLE_X, SOLE_Y))
    assert moved.z == pytest.approx(0.15)
    assert (moved.x, moved.y) == pytest.approx((0.676, -0.075))
    up = _shifted(f, np.array([0.30, 0.0]), terrain, (SOLE_X, SOLE_Y))
    assert up.z == pytest.approx(0.30)  # onto tread 2
    across = _shifted(f, np.array([0.12, 0.0]), terrain, (SOLE_X, SOLE_Y))
    assert across is _OFF_PATCH
    with pytest.raises(InvalidFootstepPlan):
        FootstepPlan(LEFT, RIGHT, [Footstep("right", across)], **TIMES)
    # on the floor: the old flat shift
    flat = _shifted(Foothold(0.1, 0.2, 0.3), np.array([0.1, 0.0]))
    assert flat == Foothold(0.2, 0.2, 0.3)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
def test_talos_steps_down_a_stair_without_saturating_its_arms(talos,
                                                              engine):
    """Up a 0.15 m stair, across the landing and down again, on both
    plants: the criteria of docs/walking.md (torque <= 95 % of every
    limit among them) and a 10 mm single-support margin. On the
    Pinocchio plant, without the step-down dip and the heel-off (the
    controller before them) the arms reach their torque limits on the
    way down: the stretched reaching leg and the trailing ankle at its
    limit left the QP the arms to move."""
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk
    from wbc.terrain import TerrainConfig

    table = TerrainConfig(kind="stairs", start=0.3, rise=0.15, count=1,
                          landing=0.6)

    def walk(**controller):
        result = run_walk(WalkConfig(terrain=table, plant=engine,
                                     settle_time=0.3,
                                     controller=controller))
        assert not result.fell, result.fall_reason
        return result.summary

    s = walk()
    assert s["max_sole_slip"] < 5e-3
    assert s["friction_cone_max_excess"] < 1e-6
    assert s["zmp_margin_single_min"] >= 0.010
    assert s["tau_over_limit_max"] <= 0.95
    if engine == "pinocchio":
        before = walk(terrain_step_down_dip=0.0, swing_heel_off=0.0)
        assert before["tau_over_limit_max"] > 0.99


@pytest.mark.slow
def test_g1_walks_up_and_down_stairs_with_its_description():
    """G1 up two 0.10 m stairs (0.25 m treads) and down, with the crouch
    and heel-off of its description's [controller] table: the criteria
    of docs/walking.md and a 10 mm single-support margin."""
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk

    # on the true state, as the terrain table of docs/walking.md (on the
    # estimate its single-support margin is 8.2 mm, under the criterion)
    result = run_walk(WalkConfig(robot="g1",
                                 terrain=parse_terrain_spec(
                                     "stairs:0.10:0.25:2"),
                                 settle_time=0.3, state="true"))
    s = result.summary
    assert not result.fell, result.fall_reason
    assert s["max_sole_slip"] < 5e-3
    assert s["friction_cone_max_excess"] < 1e-6
    assert s["zmp_margin_single_min"] >= 0.010
    assert s["tau_over_limit_max"] <= 0.95
