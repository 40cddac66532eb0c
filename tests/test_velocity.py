"""Footsteps from a velocity command (wbc.planning.velocity), on Talos."""

import dataclasses
import math

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.geometry import mean_heading, rotation_2d, wrap_angle
from wbc.planning.footstep_plan import OTHER_SIDE, FootstepPlan
from wbc.planning.gaits import initial_footholds
from wbc.planning.velocity import (
    Cadence,
    VelocityCommand,
    VelocityLimits,
    feet_at_rest,
    first_side,
    next_footsteps,
    parse_command,
    walking_frame,
)

TIMINGS = {"0.8/0.3": (0.8, 0.3), "0.7/0.2": (0.7, 0.2)}
#: The Talos targets of issue 9 and their combinations, (vx, vy, wz).
COMMANDS = {
    "forward": (0.35, 0.0, 0.0),
    "backward": (-0.15, 0.0, 0.0),
    "left": (0.0, 0.1, 0.0),
    "right": (0.0, -0.1, 0.0),
    "turn left": (0.0, 0.0, 0.3),
    "turn right": (0.0, 0.0, -0.3),
    "forward turning": (0.35, 0.0, 0.3),
    "forward turning right": (0.2, 0.0, -0.3),
    "backward left": (-0.15, 0.1, 0.0),
    "backward right turning": (-0.15, -0.1, 0.3),
    "forward right": (0.3, -0.1, 0.0),
    "left turning left": (0.0, 0.1, 0.3),
    "right turning left": (0.0, -0.1, 0.3),
    "all": (0.2, 0.08, -0.2),
    "slow": (0.05, 0.02, 0.05),
    "excessive": (2.0, -1.0, 3.0),
}
N_STEPS = 20


@pytest.fixture(scope="module", params=list(TIMINGS))
def limits(request, talos):
    return VelocityLimits.for_robot(talos, *TIMINGS[request.param])


def steps_of(limits, feet, side, command, n):
    """``next_footsteps`` with the limits' own period, width and soles."""
    return next_footsteps(feet, side, command, n, limits.step_period,
                          limits.nominal_width, limits, limits.sole_x,
                          limits.sole_y)


def walk_online(limits, feet, commands, side=None):
    """One step per call, as online replanning would (one command each).

    Returns:
        The steps and the feet after each of them.
    """
    feet = dict(feet)
    steps, states = [], []
    for command in commands:
        new = steps_of(limits, feet, side, command, 1)
        if not new:
            break
        (step,) = new
        steps.append(step)
        feet[step.side] = step.target
        states.append(dict(feet))
        side = OTHER_SIDE[step.side]
    return steps, states


def talos_plan(talos, limits, feet, steps):
    """A plan with Talos's own limits (raises if it refuses the steps)."""
    desc = talos.description
    return FootstepPlan(
        feet["left"], feet["right"], steps,
        single_support=limits.step_period - 0.2, double_support=0.2,
        initial_double_support=1.0, final_double_support=1.0,
        sole_x=desc.sole_x, sole_y=desc.sole_y,
        max_step_length=desc.walking_limits.max_step_length,
        min_foot_separation=desc.walking_limits.min_foot_separation)


def in_frame(frame, foothold):
    """``(x, y, yaw)`` of a foothold in a frame."""
    x, y = frame.point_to_sole(foothold.xy)
    return np.array([x, y, wrap_angle(foothold.yaw - frame.yaw)])


def integrated(command, duration, n=20000):
    """Pose reached by a constant twist (midpoint rule), frame at 0."""
    dt = duration / n
    yaws = (np.arange(n) + 0.5) * command.wz * dt
    c, s = np.cos(yaws).sum() * dt, np.sin(yaws).sum() * dt
    p = np.array([c * command.vx - s * command.vy,
                  s * command.vx + c * command.vy])
    return p, command.wz * duration


# ----------------------------------------------------------------------
# the limits
def test_limits_of_talos(talos, limits):
    w = 0.17
    assert limits.nominal_width == pytest.approx(w, abs=1e-3)
    reach = talos.description.walking_limits.max_step_length
    period = limits.step_period
    # parallel feet: forward step length sqrt(L^2 - w^2), lateral L - w
    # over two steps (within the margin of 1e-6 m)
    assert limits.forward == pytest.approx(
        math.sqrt(reach ** 2 - limits.nominal_width ** 2) / period,
        abs=1e-5)
    assert limits.backward == pytest.approx(limits.forward)
    assert limits.lateral == pytest.approx(
        (reach - limits.nominal_width) / (2 * period), abs=1e-5)
    # turning in place: the soles, 0.17 m apart, do not overlap up to
    # about 0.31 rad per step
    assert 0.25 < limits.yaw_rate * period < 0.35


def test_limits_honour_max_turn_per_step(talos):
    desc = talos.description
    slow_turn = dataclasses.replace(desc, walking_limits=dataclasses.replace(
        desc.walking_limits, max_turn_per_step=0.1))
    robot = dataclasses.replace(talos, description=slow_turn)
    limits = VelocityLimits.for_robot(robot, 0.8, 0.3)
    assert limits.yaw_rate == pytest.approx(0.1 / 1.1)
    command = limits.clamp(VelocityCommand(0.1, 0.0, 1.0)).command
    feet = initial_footholds(robot)
    steps, _ = walk_online(limits, feet, [command] * 6)
    yaws = [feet["right"].yaw] + [s.target.yaw for s in steps]
    assert max(abs(wrap_angle(b - a)) for a, b in zip(yaws, yaws[1:])) \
        <= 0.1 + 1e-9


def test_clamp(limits):
    inside = VelocityCommand(0.1, 0.02, 0.1)
    assert limits.clamp(inside) == (inside, False)
    command, clipped = limits.clamp(VelocityCommand(-1.0, 0.0, 0.0))
    assert clipped and command == VelocityCommand(-limits.backward, 0, 0)
    command, clipped = limits.clamp(VelocityCommand(*COMMANDS["excessive"]))
    assert clipped
    assert -limits.backward <= command.vx <= limits.forward
    assert abs(command.vy) <= limits.lateral
    assert abs(command.wz) <= limits.yaw_rate
    # a combination inside each speed but beyond the plan's rules is
    # scaled as a whole: same direction of motion and turning radius
    wanted = VelocityCommand(0.3, 0.0, 0.25)
    command, clipped = limits.clamp(wanted)
    assert clipped and command.vx < 0.3
    assert command.vx / command.wz == pytest.approx(1.2)
    # clipping a clipped command changes nothing
    assert limits.clamp(command) == (command, False)


def test_limits_refuse_a_width_the_plan_refuses(limits):
    with pytest.raises(InvalidConfig, match="nominal_width"):
        dataclasses.replace(limits, nominal_width=0.1)


# ----------------------------------------------------------------------
# the steps
@pytest.mark.parametrize("name", list(COMMANDS))
def test_steps_form_a_valid_plan(talos, limits, name):
    feet = initial_footholds(talos)
    command = VelocityCommand(*COMMANDS[name])
    steps, states = walk_online(limits, feet, [command] * N_STEPS)
    assert len(steps) == N_STEPS
    talos_plan(talos, limits, feet, steps)
    # one call for all the steps gives the same steps
    at_once = steps_of(limits, feet, None, command, N_STEPS)
    assert [s.side for s in at_once] == [s.side for s in steps]
    np.testing.assert_allclose(
        [[s.target.x, s.target.y, s.target.yaw] for s in at_once],
        [[s.target.x, s.target.y, s.target.yaw] for s in steps],
        atol=1e-12)
    # then it stops to rest, still a valid plan
    stop = steps_of(limits, states[-1], OTHER_SIDE[steps[-1].side],
                    VelocityCommand(), 5)
    assert len(stop) <= 2
    talos_plan(talos, limits, feet, steps + stop)


@pytest.mark.parametrize("name", list(COMMANDS))
def test_walking_frame_moves_at_the_command(talos, limits, name):
    """Mean rate over 18 steps after the first two, within 5 %.

    The walking frame is the one the stance foot defines; the feet's mean
    pose (midpoint, mean heading) must turn at the same rate and, without
    turning, translate at the same velocity.
    """
    feet = initial_footholds(talos)
    command = limits.clamp(VelocityCommand(*COMMANDS[name])).command
    steps, states = walk_online(limits, feet, [command] * N_STEPS)
    frames = [walking_frame(f, OTHER_SIDE[s.side], limits.nominal_width)
              for f, s in zip(states, steps)]
    first, last = frames[1], frames[-1]  # after step 2, after step 20
    duration = (N_STEPS - 2) * limits.step_period
    p, yaw = integrated(command, duration)
    turned = sum(wrap_angle(b.yaw - a.yaw)
                 for a, b in zip(frames[1:], frames[2:]))
    moved = first.point_to_sole(last.xy)
    speed = math.hypot(command.vx, command.vy)
    assert turned == pytest.approx(yaw, rel=0.05, abs=1e-9)
    assert np.linalg.norm(moved - p) <= 0.05 * speed * duration + 1e-9
    # the feet's own mean pose
    means = [(0.5 * (f["left"].xy + f["right"].xy),
              mean_heading([f["left"].yaw, f["right"].yaw]))
             for f in states]
    turned = sum(wrap_angle(b[1] - a[1]) for a, b in zip(means[1:],
                                                         means[2:]))
    assert turned == pytest.approx(yaw, rel=0.05, abs=1e-9)
    if command.wz == 0.0:
        moved = rotation_2d(means[1][1]).T @ (means[-1][0] - means[1][0])
        assert np.linalg.norm(moved - p) <= 0.05 * speed * duration + 1e-9


@pytest.mark.parametrize("vx", [0.0, 0.2, -0.1])
@pytest.mark.parametrize("vy", [0.1, -0.1])
def test_lateral_the_leading_foot_steps_out(talos, limits, vx, vy):
    feet = initial_footholds(talos)
    command = limits.clamp(VelocityCommand(vx, vy, 0.0)).command
    vx, vy = command.vx, command.vy  # (0.2, 0.1): beyond reach, scaled
    steps, states = walk_online(limits, feet, [command] * 10)
    lead = "left" if vy > 0 else "right"
    assert steps[0].side == lead
    w = limits.nominal_width
    for step, state in zip(steps, states):
        stance = state[OTHER_SIDE[step.side]]
        x, y, yaw = in_frame(stance, step.target)
        wide = w + 2 * abs(vy) * limits.step_period
        assert abs(y) == pytest.approx(wide if step.side == lead else w)
        assert y * (1 if step.side == "left" else -1) > 0  # never cross
        assert x == pytest.approx(vx * limits.step_period)
    # the other foot first (next_side given): it steps in place, then
    # the leading one goes out; the feet still never cross
    steps, states = walk_online(limits, feet, [command] * 4,
                                side=OTHER_SIDE[lead])
    assert steps[0].side == OTHER_SIDE[lead]
    talos_plan(talos, limits, feet, steps)
    for state in states:
        y = state["right"].point_to_sole(state["left"].xy)[1]
        assert y >= w - 1e-9


@pytest.mark.parametrize("command, side", [
    ((0.0, 0.1, 0.0), "left"), ((0.0, -0.1, 0.0), "right"),
    ((0.1, 0.0, 0.2), "left"), ((0.1, 0.0, -0.2), "right"),
    ((0.0, 0.05, -0.2), "left"), ((0.3, 0.0, 0.0), "right"),
])
def test_first_step_from_rest(talos, limits, command, side):
    command = VelocityCommand(*command)
    assert first_side(command) == side
    (step,) = steps_of(limits, initial_footholds(talos), None, command, 1)
    assert step.side == side


def test_turning_inner_foot_first_and_per_step_yaw(talos, limits):
    feet = initial_footholds(talos)
    command = VelocityCommand(0.0, 0.0, limits.yaw_rate)
    steps, states = walk_online(limits, feet, [command] * 12)
    assert steps[0].side == "left"
    talos_plan(talos, limits, feet, steps)
    for step, state in zip(steps, states):
        stance = state[OTHER_SIDE[step.side]]
        assert in_frame(stance, step.target)[2] == pytest.approx(
            limits.yaw_rate * limits.step_period)


def test_command_change_takes_effect_at_the_next_step(talos, limits):
    feet = initial_footholds(talos)
    forward = VelocityCommand(0.3, 0.0, 0.0)
    back_turning = VelocityCommand(-0.1, 0.0, 0.2)
    steps, states = walk_online(limits, feet, [forward] * 6
                                + [back_turning] * 4)
    talos_plan(talos, limits, feet, steps)
    period = limits.step_period
    w = limits.nominal_width
    for k, step in enumerate(steps):
        before = feet if k == 0 else states[k - 1]
        frame = walking_frame(before, step.side, w)
        x, y, yaw = in_frame(frame, step.target)
        if k < 6:
            assert (x, yaw) == pytest.approx((0.3 * period, 0.0))
        else:
            a = 0.2 * period
            assert yaw == pytest.approx(a)
            assert x == pytest.approx(
                -0.1 * math.sin(a) / 0.2 - math.sin(a) * w / 2 * (
                    1 if step.side == "left" else -1))


@pytest.mark.parametrize("name", ["forward", "left", "right", "turn left",
                                  "backward right turning", "all"])
@pytest.mark.parametrize("n", [5, 6])
def test_zero_command_stops_to_rest(talos, limits, name, n):
    feet = initial_footholds(talos)
    steps, states = walk_online(
        limits, feet, [VelocityCommand(*COMMANDS[name])] * n)
    zero = VelocityCommand()
    stop = steps_of(limits, states[-1], OTHER_SIDE[steps[-1].side], zero,
                    5)
    # none when the last step closed the feet already (lateral walking)
    closed = feet_at_rest(states[-1], limits.nominal_width)
    assert len(stop) == (0 if closed else 1)
    talos_plan(talos, limits, feet, steps + stop)
    end = dict(states[-1])
    for step in stop:
        end[step.side] = step.target
    x, y, yaw = in_frame(end["right"], end["left"])
    assert (x, y, yaw) == pytest.approx((0.0, limits.nominal_width, 0.0),
                                        abs=1e-9)
    assert feet_at_rest(end, limits.nominal_width)
    last = (steps + stop)[-1].side
    assert steps_of(limits, end, OTHER_SIDE[last], zero, 5) == []
    assert steps_of(limits, end, None, zero, 5) == []


def test_standing_robot_with_zero_command_does_not_step(talos, limits):
    feet = initial_footholds(talos)
    assert feet_at_rest(feet, limits.nominal_width)
    for side in ("left", "right", None):
        assert steps_of(limits, feet, side, VelocityCommand(), 3) == []


# ----------------------------------------------------------------------
# inputs
def test_next_footsteps_checks_its_arguments(talos, limits):
    feet = initial_footholds(talos)
    go = VelocityCommand(0.1)
    args = (limits.step_period, limits.nominal_width, limits,
            limits.sole_x, limits.sole_y)
    with pytest.raises(InvalidConfig, match="step_period.*derived for"):
        next_footsteps(feet, "left", go, 2, 2.0, *args[1:])
    with pytest.raises(InvalidConfig, match="nominal_width"):
        next_footsteps(feet, "left", go, 2, args[0], 0.25, *args[2:])
    for n in (0, 2.5, "3", True):
        with pytest.raises(InvalidConfig, match="n_steps"):
            next_footsteps(feet, "left", go, n, *args)
    with pytest.raises(InvalidConfig, match="sole_x"):
        next_footsteps(feet, "left", go, 2, *args[:3], (-0.1, 0.1),
                       args[4])
    with pytest.raises(InvalidConfig, match="next_side"):
        next_footsteps(feet, "middle", go, 2, *args)
    with pytest.raises(InvalidConfig, match="feet"):
        next_footsteps({"left": feet["left"]}, "left", go, 2, *args)
    with pytest.raises(InvalidConfig, match="VelocityCommand"):
        next_footsteps(feet, "left", (0.1, 0, 0), 2, *args)


@pytest.mark.parametrize("value", [math.nan, math.inf, "0.3", None, True])
def test_command_must_be_finite_numbers(value):
    with pytest.raises(InvalidConfig,
                       match="VelocityCommand vy: expected a finite"):
        VelocityCommand(0.1, value, 0.0)


@pytest.mark.parametrize("text, expected", [
    ("1:0.3,0,0.1", (1.0, VelocityCommand(0.3, 0.0, 0.1))),
    ("0:0,0,0", (0.0, VelocityCommand())),
    (" 2.5 : -0.15, 0.1 ,-0.3", (2.5, VelocityCommand(-0.15, 0.1, -0.3))),
    ("4:1e-1,0,0", (4.0, VelocityCommand(0.1))),
])
def test_parse_command(text, expected):
    assert parse_command(text) == expected


@pytest.mark.parametrize("text, got", [
    ("1:0.3,0", "got 2 velocity values"),
    ("1:0.3,0,0,0", "got 4 velocity values"),
    ("1:0.3", "got 1 velocity value$"),
    ("0.3,0,0", "got no ':' after T"),
    ("", "got no ':' after T"),
    ("-1:0,0,0", "got T = -1"),
    ("x:0,0,0", "got T = 'x'"),
    ("1:a,0,0", "got VX = 'a'"),
    ("1:0,,0", "got VY = ''"),
    ("1:0,0,nan", "got WZ = nan"),
    ("inf:0,0,0", "got T = inf"),
])
def test_parse_command_errors(text, got):
    with pytest.raises(InvalidConfig) as info:
        parse_command(text)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"command {text!r}: expected T:VX,VY,WZ (T in "
                              f"s >= 0")
    assert message.endswith(got.rstrip("$"))


# ----------------------------------------------------------------------
# the cadence rule: a speed asked, a timing chosen
def test_limits_at_another_period_are_those_derived_there(talos):
    nominal = VelocityLimits.for_robot(talos, 0.8, 0.3)
    fast = nominal.at_period(0.7)
    derived = VelocityLimits.for_robot(talos, 0.6, 0.1)
    for name in ("forward", "backward", "lateral", "yaw_rate"):
        assert getattr(fast, name) == pytest.approx(getattr(derived, name),
                                                    rel=1e-5)
    assert fast.step_period == 0.7
    with pytest.raises(InvalidConfig, match="step period > 0"):
        nominal.at_period(0.0)


def test_cadence_of_talos(talos):
    cad = Cadence.for_robot(talos)
    assert (cad.single_support, cad.double_support) == (0.8, 0.3)
    assert (cad.min_single_support, cad.min_double_support) == (0.6, 0.1)
    assert cad.step_length == 0.25
    # a timing given is kept: no cadence rule
    assert Cadence.for_robot(talos, 0.7, 0.2).fixed
    assert Cadence.for_robot(talos, 0.7, 0.2).timing(
        VelocityCommand(0.5, 0.0, 0.0)) == (0.7, 0.2)


@pytest.mark.parametrize("axis", ["vx", "-vx", "vy"])
def test_cadence_rises_with_speed_within_its_bounds(talos, axis):
    """The period as a function of speed: nominal while a step is at most
    step_length, then step_length / d (d = |vx| or 2 |vy|), then the
    fastest; never outside [fastest, nominal]; single and double support
    in proportion; the step of the chosen timing within reach."""
    cad = Cadence.for_robot(talos)
    nominal = VelocityLimits.for_robot(talos, 0.8, 0.3)
    fastest = nominal.at_period(0.7)
    top = fastest.lateral if axis == "vy" else (
        fastest.backward if axis == "-vx" else fastest.forward)
    periods = []
    for speed in np.linspace(0.0, top, 41):
        value = {"vx": (speed, 0, 0), "-vx": (-speed, 0, 0),
                 "vy": (0, speed, 0)}[axis]
        command = VelocityCommand(*value)
        ss, ds = cad.timing(command, nominal)
        period = ss + ds
        d = speed * (2.0 if axis == "vy" else 1.0)
        # the longest period at which the step is within reach
        reach = 1.1 * min(1.0, top * 0.7 / 1.1 / max(speed, 1e-12))
        expected = 1.1 if d == 0 else min(max(min(0.25 / d, reach), 0.7),
                                          1.1)
        assert period == pytest.approx(expected, abs=2e-3)
        share = (1.1 - period) / 0.4
        assert ss == pytest.approx(0.8 - 0.2 * share, abs=1e-3)
        assert ds == pytest.approx(0.3 - 0.2 * share, abs=1e-3)
        if 0.7 + 2e-3 < period < min(1.1, reach) - 2e-3:  # steps kept
            # step_length long
            assert d * period == pytest.approx(0.25, abs=1e-3)
        # the command walks unclipped at its own timing: within reach
        assert not nominal.at_period(period).clamp(command).clipped
        periods.append(period)
    assert all(b <= a + 1e-12 for a, b in zip(periods, periods[1:]))
    assert periods[0] == 1.1 and periods[-1] == 0.7


def test_cadence_lets_talos_walk_faster_than_at_the_default_timing(talos):
    from wbc.control.velocity_follower import VelocityFollower

    limits = VelocityLimits.for_robot(talos, 0.8, 0.3)
    fixed = VelocityFollower(limits, 0.8, 0.3)
    ruled = VelocityFollower(limits, 0.8, 0.3,
                             cadence=Cadence.for_robot(talos))
    # the default timing clips 0.35 m/s to its reach, the cadence does not
    assert fixed.timed(VelocityCommand(0.35, 0, 0))[0].vx < 0.33
    command, ss, ds = ruled.timed(VelocityCommand(0.35, 0, 0))
    assert command.vx == 0.35 and ss + ds == pytest.approx(0.25 / 0.35,
                                                           abs=2e-3)
    command, ss, ds = ruled.timed(VelocityCommand(0.5, 0, 0))
    assert command.vx == 0.5 and (ss, ds) == (0.6, 0.1)
    # beyond the fastest timing's reach: clipped there
    command, ss, ds = ruled.timed(VelocityCommand(2.0, 0, 0))
    assert (ss, ds) == (0.6, 0.1)
    assert command.vx == pytest.approx(limits.at_period(0.7).forward)
    with pytest.raises(InvalidConfig, match="nominal timing"):
        VelocityFollower(limits, 0.8, 0.3,
                         cadence=Cadence.for_robot(talos, 0.7, 0.4))


@pytest.mark.parametrize("kwargs, key", [
    (dict(min_single_support=0.9), "min_single_support"),
    (dict(step_length=0.0), "step_length")])
def test_cadence_checks_its_values(kwargs, key):
    base = dict(single_support=0.8, double_support=0.3,
                min_single_support=0.6, min_double_support=0.1,
                step_length=0.25)
    with pytest.raises(InvalidConfig, match=key):
        Cadence(**{**base, **kwargs})
