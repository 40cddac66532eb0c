"""The velocity gait on a terrain: footholds placed on it, on Talos.

Planner tests (fast) compare the footholds of a forward command with the
terrain's own heights and patches; the plant tests (slow) walk up the
stairs and the slope from velocity commands in the Pinocchio contact
plant, judged as the straight terrain walks are (tests/test_terrain_walk).
"""

import math

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.geometry import rectangle_corners
from wbc.planning.footstep_plan import OTHER_SIDE
from wbc.planning.gaits import FOOTHOLD_MARGIN, initial_footholds
from wbc.planning.placement import Soles, step_broken
from wbc.planning.velocity import (
    Cadence,
    VelocityCommand,
    VelocityLimits,
    footsteps_ahead,
)
from wbc.terrain import Surface, Terrain, parse_terrain_spec

FORWARD = VelocityCommand(0.3, 0.0, 0.0)


def _limits(talos, command):
    """The limits at the cadence's timing of ``command``."""
    nominal = VelocityLimits.for_robot(talos)
    ss, ds = Cadence.for_robot(talos).timing(command, nominal)
    return nominal.at_period(ss + ds)


def _walk(talos, terrain, command=FORWARD, n_steps=40):
    """The footsteps of ``command`` from the reference posture, at once."""
    lim = _limits(talos, command)
    return lim, footsteps_ahead(initial_footholds(talos), None, command,
                                n_steps, lim.step_period, lim.nominal_width,
                                lim, lim.sole_x, lim.sole_y, terrain)


def _corners(lim, f):
    return f.corners_3d(rectangle_corners(lim.sole_x, lim.sole_y))


def test_stairs_footholds_each_on_one_tread_at_its_height(talos):
    """Up stairs:0.15:0.30:6, across the landing and down: every sole on
    one patch (2 cm inside its edges), flat at the terrain's height; both
    feet on every stair; steps lengthened or shortened to the treads."""
    terrain = parse_terrain_spec("stairs:0.15:0.30:6").build()
    lim, found = _walk(talos, terrain)
    assert found.held == ""
    steps = found.steps
    feet = dict(initial_footholds(talos))
    soles = Soles(lim.sole_x, lim.sole_y)
    treads = set()
    advances = []
    for s in steps:
        c = _corners(lim, s.target)
        surface = terrain.patch_fits(c[:, :2], FOOTHOLD_MARGIN)
        assert surface is not None, f"{s} straddles an edge"
        # every corner at the terrain's height: the sole flat on it
        assert np.allclose(c[:, 2], terrain.heights(c[:, :2]), atol=1e-9)
        assert s.target.pitch == 0.0 and s.target.roll == 0.0
        treads.add(surface.name)
        stance = feet[OTHER_SIDE[s.side]]
        # one stair at most per swing (both feet on every tread), within
        # the placement rules
        assert abs(s.target.z - feet[s.side].z) <= 0.15 + 1e-9
        assert step_broken(soles, lim.placement, stance, feet[s.side],
                           s.target) is None
        advances.append(s.target.x - stance.x)
        feet[s.side] = s.target
    assert {f"tread {k}" for k in range(1, 12) if k != 6} <= treads
    assert "landing" in treads
    assert max(f.z for f in feet.values()) == 0.0  # down again on the floor
    # the command's step is 0.25 m on the floor; on the stairs each lead
    # step is a tread long (lengthened), or shorter at the landing's end
    nominal = FORWARD.vx * lim.step_period
    assert nominal == pytest.approx(0.25, abs=0.01)
    assert any(a == pytest.approx(0.30, abs=1e-9) for a in advances)
    assert any(0.02 < a < nominal - 0.02 for a in advances)


def test_slope_footholds_lie_on_the_incline(talos):
    """Up slope:10 and down: soles on the incline lie on it (each corner
    at the terrain's height, pitched by the slope), none across the
    slope's edges."""
    terrain = parse_terrain_spec("slope:10").build()
    lim, found = _walk(talos, terrain)
    assert found.held == ""
    inclined = 0
    for s in found.steps:
        c = _corners(lim, s.target)
        assert terrain.patch_fits(c[:, :2], FOOTHOLD_MARGIN) is not None
        assert np.allclose(c[:, 2], terrain.heights(c[:, :2]), atol=1e-9)
        if s.target.pitch != 0.0:
            inclined += 1
            assert abs(s.target.pitch) == pytest.approx(math.radians(10.0))
    assert inclined >= 8  # up and down the 1.5 m inclines
    assert max(s.target.z for s in found.steps) == pytest.approx(
        math.tan(math.radians(10.0)) * 1.5)


def test_a_rise_beyond_the_limit_holds_at_the_last_safe_foothold(talos):
    """A 0.25 m block (Talos: max_step_rise 0.2 m) stops the steps before
    it, feet side by side, and says why."""
    wall = Terrain((Surface((0.6, 1.5), (-1.0, 1.0), 0.25, name="block"),),
                   "boxes")
    lim, found = _walk(talos, wall)
    assert found.held and "rise" in found.held
    assert found.steps
    last = {s.side: s.target for s in found.steps}
    assert all(f.z == 0.0 for f in last.values())
    assert last["left"].x == pytest.approx(last["right"].x)


def test_the_follower_holds_at_rest_and_says_why(talos):
    """Standing right before a 0.25 m block (its edge 3 cm ahead of the
    toes: no step on the floor fits, the block's top beyond reach with
    its height), a forward command gives no step:
    the follower asks for no plan and records when and why it held."""
    from wbc.control.settings import ControllerConfig
    from wbc.control.velocity_follower import VelocityFollower
    from wbc.control.walking_controller import WalkingController
    from wbc.planning.gaits import standing_plan

    block = Terrain((Surface((0.12, 1.5), (-1.0, 1.0), 0.25,
                             name="block"),), "boxes")
    ctl = WalkingController(talos, standing_plan(talos, duration=3.0),
                            ControllerConfig.for_robot(talos),
                            terrain=block)
    q, v = talos.reference_state()
    forces = np.zeros((8, 3))
    forces[:, 2] = ctl.weight / 8
    ctl.reset(q, v)
    ctl.step(0.0, q, v, forces)
    limits = VelocityLimits.for_robot(talos, 0.8, 0.3)
    follower = VelocityFollower(limits, 0.8, 0.3, terrain=block)
    follower.set_command(FORWARD)
    assert follower.check(ctl.state, 0.001) is None
    t, why = follower.held
    assert t == 0.001
    assert why.startswith("no foothold for the right foot within reach "
                          "(0.4 m) ahead of x = -0.009 m on the floor")


def test_a_lateral_or_turning_command_on_a_terrain_is_refused(talos):
    terrain = parse_terrain_spec("stairs:0.15:0.30:6").build()
    with pytest.raises(InvalidConfig, match="forward only"):
        _walk(talos, terrain, VelocityCommand(0.2, 0.05, 0.0))
    with pytest.raises(InvalidConfig, match="forward only"):
        _walk(talos, terrain, VelocityCommand(0.2, 0.0, 0.1))


def test_flat_terrain_steps_are_the_flat_gaits(talos):
    lim, found = _walk(talos, Terrain(), n_steps=6)
    _, none = _walk(talos, None, n_steps=6)
    assert found.steps == none.steps and found.held == ""


# ----------------------------------------------------------------------
# in the plant

def _judge(result):
    """The terrain walks' criteria (tests/test_terrain_walk.py)."""
    s = result.summary
    assert not result.fell, result.fall_reason
    assert "velocity_held" not in s
    assert s["max_sole_slip"] < 5e-3
    assert s["friction_cone_max_excess"] < 1e-6
    assert s["zmp_margin_single_min"] >= 0.010
    return s


def _sole_heights(talos, q):
    import pinocchio as pin

    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, q)
    return {side: float(data.oMf[fid].translation[2])
            for side, fid in talos.sole_frame_ids.items()}


@pytest.mark.slow
def test_talos_walks_up_the_stairs_from_a_velocity_command(talos):
    """0.3 m/s forward up stairs:0.15:0.30:6, then a stop: both soles on
    the landing, 0.9 m up, at rest."""
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk

    result = run_walk(WalkConfig(
        gait="velocity", terrain=parse_terrain_spec("stairs:0.15:0.30:6"),
        commands=((0.0, FORWARD), (26.0, VelocityCommand())),
        duration=30.0))
    s = _judge(result)
    assert s["tau_over_limit_max"] <= 0.95
    assert s["com_final_speed"] < 0.05
    heights = _sole_heights(talos, result.log["q"][-1])
    for side, z in heights.items():
        assert z == pytest.approx(0.90, abs=3e-3), side


@pytest.mark.slow
def test_talos_walks_up_the_slope_from_a_velocity_command(talos):
    """0.3 m/s forward up slope:10, then a stop on the landing."""
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk

    result = run_walk(WalkConfig(
        gait="velocity", terrain=parse_terrain_spec("slope:10"),
        commands=((0.0, FORWARD), (16.0, VelocityCommand())),
        duration=19.0))
    s = _judge(result)
    assert s["tau_over_limit_max"] <= 0.95
    top = math.tan(math.radians(10.0)) * 1.5
    heights = _sole_heights(talos, result.log["q"][-1])
    assert min(heights.values()) > 0.5 * top
