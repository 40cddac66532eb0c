"""The placement rules (wbc.planning.placement), called on their own.

Each rule is a function returning the rule it finds broken, or None; a
plan refuses exactly the steps the rules refuse, with the same rule; the
largest-scale search is written once; and no planning module keeps a
process-wide cache.
"""

import functools
import math
import sys

import numpy as np
import pytest
from plan_constants import SOLE_X, SOLE_Y

from wbc.exceptions import InvalidFootstepPlan
from wbc.planning import placement
from wbc.planning.footstep_plan import (
    Foothold,
    Footstep,
    FootstepPlan,
    steps_broken,
)
from wbc.planning.placement import (
    RULES,
    PlacementLimits,
    Soles,
    largest_accepted,
    pair_broken,
    step_broken,
)

LIMITS = PlacementLimits(max_step_length=0.4, min_foot_separation=0.1,
                         max_step_rise=0.2, max_step_drop=0.15)
LEFT, RIGHT = Foothold(0.0, 0.085), Foothold(0.0, -0.085)


def _plan(steps, left=LEFT, right=RIGHT):
    return FootstepPlan(
        left, right, steps, single_support=0.8, double_support=0.3,
        initial_double_support=1.0, final_double_support=1.0,
        sole_x=SOLE_X, sole_y=SOLE_Y,
        max_step_length=LIMITS.max_step_length,
        min_foot_separation=LIMITS.min_foot_separation,
        max_step_rise=LIMITS.max_step_rise,
        max_step_drop=LIMITS.max_step_drop)


@pytest.mark.parametrize("rule,target", [
    ("rise", Foothold(0.2, -0.085, 0.0, 0.25)),
    ("drop", Foothold(0.2, -0.085, 0.0, -0.18)),
    ("reach", Foothold(0.45, -0.085)),
    ("overlap", Foothold(0.0, 0.0)),
    ("crossing", Foothold(0.0, 0.3)),
    ("separation", Foothold(0.0, 0.0)),
])
def test_each_rule_is_a_function_that_names_itself(rule, target):
    soles = Soles(SOLE_X, SOLE_Y)
    stance, lift_off = soles.pose(LEFT), soles.pose(RIGHT)
    t = soles.pose(target)
    found = {
        "rise": placement.rise(stance, t, LIMITS.max_step_rise),
        "drop": placement.drop(stance, t, LIMITS.max_step_drop),
        "reach": placement.reach(stance, t, LIMITS.max_step_length),
        "swing_length": placement.swing_length(lift_off, t,
                                               LIMITS.max_step_length),
        "overlap": placement.overlap(stance, t),
        "crossing": placement.crossing(stance, t),
        "separation": placement.separation(stance, t,
                                           LIMITS.min_foot_separation),
    }
    assert set(found) == set(RULES)
    assert found[rule] is not None and found[rule].rule == rule
    # the nominal stance passes every rule
    home = soles.pose(Foothold(0.0, -0.085))
    assert placement.rise(stance, home, 0.2) is None
    assert placement.reach(stance, home, 0.4) is None
    assert placement.swing_length(home, home, 0.4) is None
    assert pair_broken(soles, LIMITS, LEFT, RIGHT) is None


def test_a_swing_longer_than_twice_the_reach():
    soles = Soles(SOLE_X, SOLE_Y)
    broken = step_broken(soles, LIMITS, Foothold(0.4, 0.085),
                         Foothold(-0.45, -0.085), Foothold(0.38, -0.085))
    assert broken is not None and broken.rule == "swing_length"
    # in a plan: only from feet standing farther apart than the reach
    with pytest.raises(InvalidFootstepPlan, match=r"Step 0 \(right\): "
                       "swing displacement 0.830 m too long") as exc:
        _plan([Footstep("right", Foothold(0.38, -0.085))],
              left=Foothold(0.4, 0.085), right=Foothold(-0.45, -0.085))
    assert exc.value.rule == "swing_length"


def test_the_plan_refuses_what_the_rules_refuse_with_their_rule():
    """Random two-step sequences: the rules' verdict is the plan's."""
    rng = np.random.default_rng(42)
    seen = set()
    for _ in range(600):
        left = Foothold(rng.uniform(-0.45, 0.45), rng.uniform(0.05, 0.2))
        right = Foothold(rng.uniform(-0.45, 0.45), rng.uniform(-0.2, -0.05))
        steps = []
        side = "right"
        for _ in range(2):
            x, y = rng.uniform(-0.3, 0.5), rng.uniform(-0.35, 0.35)
            z = rng.choice([0.0, rng.uniform(-0.25, 0.3)])
            steps.append(Footstep(side, Foothold(x, y, rng.uniform(-1, 1),
                                                 z)))
            side = "left"
        broken = steps_broken(Soles(SOLE_X, SOLE_Y), LIMITS, left, right,
                              steps)
        try:
            plan = _plan(steps, left, right)
        except InvalidFootstepPlan as exc:
            assert broken is not None
            assert exc.rule == broken.rule
            assert str(exc) == broken.message
            seen.add(broken.rule)
        else:
            assert broken is None
            assert plan.refusal({"left": left, "right": right},
                                steps) is None
            seen.add("")
    # the sample exercises every rule and accepted plans
    assert seen >= set(RULES) | {""}


def test_refusal_asks_without_building_and_takes_a_recovery_reach():
    plan = _plan([Footstep("right", Foothold(0.2, -0.085))])
    far = [Footstep("right", Foothold(0.42, -0.085))]
    feet = {"left": LEFT, "right": RIGHT}
    assert plan.refusal(feet, far).rule == "reach"
    assert plan.refusal(feet, far, max_step_length=0.5) is None
    new = plan.continued(feet, far, start_time=0.0,
                         initial_double_support=1.0, max_step_length=0.5)
    assert new.max_step_length == 0.5
    assert plan.refusal(feet, [Footstep("right",
                                        Foothold(math.nan, 0.0))]).rule == ""


def test_largest_accepted_scans_a_fixed_grid_then_bisects():
    tried = []

    def build(s):
        tried.append(s)
        return "plan" if s <= 0.3 else None

    s, value = largest_accepted(build, 1.0, scan=16, iterations=24)
    assert value == "plan"
    assert 0.3 - 1.0 / 16 / 2 ** 24 <= s <= 0.3
    # the scan's scales do not move with the accepted ones
    assert tried[:5] == [k / 16 for k in range(1, 6)]
    assert len(tried) == 5 + 24
    tried.clear()
    s, _ = largest_accepted(build, 0.8, lo=0.2, iterations=30)
    assert tried[0] == 0.8 and tried[1] == 0.5
    assert 0.3 - 1e-9 <= s <= 0.3
    assert largest_accepted(lambda s: None, 1.0, iterations=5) is None
    assert largest_accepted(lambda s: s, 2.0, iterations=5) == (2.0, 2.0)


def _module_state(modules):
    """Sizes of every container and cache held at module level."""
    out = {}
    for module in modules:
        for name, value in vars(module).items():
            if isinstance(value, (dict, list, set)):
                out[(module.__name__, name)] = len(value)
            elif isinstance(value, functools._lru_cache_wrapper):
                out[(module.__name__, name)] = value.cache_info().currsize
    return out


def test_no_planning_module_keeps_a_process_wide_cache(talos):
    from wbc.control import step_adaptation, velocity_follower
    from wbc.planning import gaits, velocity
    from wbc.planning.dcm import OnlineComPlanner
    from wbc.planning.zmp_reference import PlanZmpReference

    modules = [m for name, m in sys.modules.items()
               if name.startswith("wbc.planning.")] + [step_adaptation,
                                                       velocity_follower]
    before = _module_state(modules)
    for _ in range(2):
        plan = gaits.straight_plan(talos, 6)
        OnlineComPlanner(PlanZmpReference(plan), 9.81 / 0.87, 2.0,
                         [0.0, 0.0], [0.1, 0.0], window=0.4)
        limits = velocity.VelocityLimits.for_robot(talos)
        limits.clamp(velocity.VelocityCommand(0.4, 0.1, 0.2))
        velocity.Cadence.for_robot(talos).timing(
            velocity.VelocityCommand(0.3, 0.1, 0.2), limits)
    assert _module_state(modules) == before
