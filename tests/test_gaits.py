import dataclasses
import json
import math

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.geometry import point_in_polygon
from wbc.model.robot import WalkingLimits, load_robot
from wbc.planning.com_reference import BoundedComPlanner
from wbc.planning.footstep_plan import FootstepPlan
from wbc.planning.gaits import (
    PAPER_TIMING,
    Timing,
    in_place_plan,
    initial_footholds,
    paper_gait_parameters,
    paper_gait_plan,
    straight_plan,
    turn_plan,
)
from wbc.planning.lipm import omega2
from wbc.planning.zmp_reference import PlanZmpReference


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos_reduced")


@pytest.fixture(scope="module")
def plans(robot):
    return {
        "straight": straight_plan(robot),
        "turn": turn_plan(robot),
        "turn_right_arc": turn_plan(robot, -math.pi / 2, radius=0.6),
        "in_place": in_place_plan(robot),
        "paper": paper_gait_plan(robot, 8),
    }


def test_initial_footholds(robot):
    feet = initial_footholds(robot)
    assert feet["left"].y == pytest.approx(0.085, abs=1e-3)
    assert feet["right"].y == pytest.approx(-0.085, abs=1e-3)
    assert feet["left"].yaw == pytest.approx(0.0, abs=1e-6)


def test_every_plan_validates_and_roundtrips(plans):
    for plan in plans.values():
        again = FootstepPlan.from_dict(json.loads(json.dumps(
            plan.to_dict())))
        assert again.duration == pytest.approx(plan.duration)
        # the whole plan, not its end only: every input (footholds, steps,
        # timing, soles, limits) and the timeline derived from them
        assert again.to_dict() == plan.to_dict()
        assert again.steps == plan.steps
        assert (again.left, again.right) == (plan.left, plan.right)
        assert again.limits == plan.limits
        assert again.phases == plan.phases


def test_straight_steps_and_stop(plans):
    plan = plans["straight"]
    # every step lands the same distance ahead of the other foot's last
    # foothold, the last one beside it
    xs = [plan.left.x, plan.right.x] + [s.target.x for s in plan.steps]
    advance = np.diff(xs)[1:]
    assert advance[0] > 0.0
    np.testing.assert_allclose(advance[:-1], advance[0], atol=1e-12)
    assert advance[-1] == pytest.approx(0.0, abs=1e-12)
    f = plan.final_footholds
    assert f["left"].x == pytest.approx(f["right"].x)
    # distance covered by the feet over the walking time
    x0 = plan.left.x
    walk = plan.duration - plan.initial_double_support \
        - plan.final_double_support
    assert (f["left"].x - x0) / walk >= 0.2 * 0.8


@pytest.mark.parametrize("length", [0.1, 0.3])
def test_straight_step_length(robot, length):
    plan = straight_plan(robot, 6, step_length=length)
    xs = [plan.left.x] + [s.target.x for s in plan.steps]
    # each step but the closing one lands `length` ahead of the other
    # foot's foothold
    np.testing.assert_allclose(np.diff(xs)[:-1], length, atol=1e-12)


@pytest.mark.parametrize("name,yaw", [("turn", math.pi / 2),
                                      ("turn_right_arc", -math.pi / 2)])
def test_turn_ends_at_requested_yaw(plans, name, yaw):
    plan = plans[name]
    f = plan.final_footholds
    for side in ("left", "right"):
        assert f[side].yaw == pytest.approx(yaw)
    # side by side in the final heading frame, as initially
    rel = f["right"].point_to_sole(f["left"].xy)
    assert rel[0] == pytest.approx(0.0, abs=1e-9)
    assert rel[1] == pytest.approx(plan.left.y - plan.right.y)


def test_in_place_duration(plans):
    plan = plans["in_place"]
    assert plan.duration >= 20.0
    assert len(plan.steps) % 2 == 0


def test_paper_gait_uses_talos_feet(robot, plans):
    A, B, T0 = paper_gait_parameters(robot)
    assert A == pytest.approx(0.085, abs=1e-3)  # not the paper's 0.3 m
    plan = plans["paper"]
    assert plan.single_support + plan.double_support == pytest.approx(T0)
    assert plan.steps[1].target.x - plan.steps[0].target.x == \
        pytest.approx(B)


def test_planned_com_zmp_stays_in_support(robot, plans):
    w2 = omega2(0.88)
    for plan in plans.values():
        planner = BoundedComPlanner(PlanZmpReference(plan), w2, None, 1e-3)
        t = np.linspace(0, plan.duration, 1500)
        c, _, ddc = planner.evaluate(t)
        p = c - ddc / w2
        for ti, pi in zip(t, p):
            assert point_in_polygon(pi, plan.support_polygon_at(ti), 1e-9)


def test_a_timing_value_sets_every_builder_s_durations(robot):
    timing = Timing(0.7, 0.2, initial_double_support=0.5,
                    final_double_support=0.4)
    for plan in (straight_plan(robot, 4, timing=timing),
                 turn_plan(robot, timing=timing),
                 in_place_plan(robot, 6.0, timing=timing)):
        assert (plan.single_support, plan.double_support) == (0.7, 0.2)
        assert plan.phases[0].duration == pytest.approx(0.5)
        assert plan.phases[-1].duration == pytest.approx(0.4)
    paper = paper_gait_plan(robot, 4)
    assert paper.single_support + paper.double_support == \
        pytest.approx(1.0)
    assert paper.double_support == PAPER_TIMING.double_support
    for bad in ({"single_support": 0.0}, {"final_double_support": -1.0},
                {"initial_double_support": math.nan}):
        with pytest.raises(InvalidConfig, match="Timing"):
            Timing(**bad)


def test_builders_read_the_typed_walking_table(robot):
    """A description that sets no [walking] values walks on the
    declared defaults of WalkingLimits, read nowhere else."""
    bare = dataclasses.replace(robot, description=dataclasses.replace(
        robot.description, walking_limits=WalkingLimits()))
    plan = straight_plan(bare, 4)
    declared = WalkingLimits()
    assert (plan.single_support, plan.double_support) == \
        (declared.single_support, declared.double_support)
    assert plan.max_step_length == declared.max_step_length
    assert plan.min_foot_separation == declared.min_foot_separation
    assert plan.steps[1].target.x - plan.steps[0].target.x == \
        pytest.approx(declared.step_length)
    # the robot's own table replaces them
    own = robot.description.walking_limits
    talos = straight_plan(robot, 4)
    assert (talos.max_step_length, talos.min_foot_separation) == \
        (own.max_step_length, own.min_foot_separation)
