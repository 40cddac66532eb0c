"""The step adapter's timing lag and its order of fallbacks (quick).

A foothold reached sooner than planned moves back by the reference capture
point's travel over the time skipped, never back along the error; when the
whole shift is refused the part across the error stays whole and the part
along it is cut (``wbc.control.step_adaptation``).
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from wbc.control.step_adaptation import _search, _timing_lag
from wbc.planning import gaits
from wbc.planning.com_reference import BoundedComPlanner
from wbc.planning.zmp_reference import PlanZmpReference

OMEGA2 = 9.81 / 0.87
W = math.sqrt(OMEGA2)


@pytest.fixture(scope="module")
def walking(talos):
    """A controller-like state whose CoM reference is walk (a)'s."""
    plan = gaits.straight_plan(talos, n_steps=6, step_length=0.25)
    ref = BoundedComPlanner(PlanZmpReference(plan), OMEGA2, plan.duration,
                            1e-3)
    return SimpleNamespace(com_reference=ref)


def _xi(ref, t):
    s = ref.sample(t)
    return s.c + s.dc / W


def test_the_lag_is_the_reference_capture_points_travel(walking):
    """Across the error the lag is xi_ref(t_p) - xi_ref(t_l), zero at the
    planned time; along the error it never moves the foot back."""
    ref = walking.com_reference
    t_p, t_l = 4.0, 3.6   # a swing of step 3 landing 0.4 s early
    across = _timing_lag(walking, W, t_p, np.array([0.0, 0.05]))
    np.testing.assert_array_equal(across(t_p), [0.0, 0.0])
    travel = _xi(ref, t_p) - _xi(ref, t_l)
    assert travel[0] > 0.05  # walking forward: the capture point moves on
    lag = across(t_l)
    # the error is along +y: x whole; y only where it moves the foot on
    assert lag[0] == pytest.approx(travel[0], abs=1e-12)
    assert lag[1] == pytest.approx(min(travel[1], 0.0), abs=1e-12)
    # a forward error: the forward travel is not taken off the shift
    along = _timing_lag(walking, W, t_p, np.array([0.05, 0.0]))
    assert along(t_l)[0] == 0.0
    assert along(t_l)[1] == pytest.approx(travel[1], abs=1e-12)


def test_a_refused_shift_keeps_its_part_across_the_error():
    """Only |d_y| <= 0.02 m passes (say, the feet's separation): of a
    shift (-0.1, 0.05) for an error along +y, x stays whole and y is cut
    to the largest share that passes (bisection, 5 rounds)."""
    grown = np.array([0.0, 0.05])
    lag = np.array([0.1, 0.0])

    def plan_for(i, d):
        return d.copy() if abs(d[1]) <= 0.02 + 1e-12 else None

    d = _search(plan_for, lambda i: grown, lambda i: lag, grown, 2)
    assert d[0] == pytest.approx(-0.1)
    assert 0.02 - 0.05 / 32 <= d[1] <= 0.02
    # without the lag (timing_lag off): the whole shift is cut
    d = _search(plan_for, lambda i: grown, None, grown, 2)
    assert d[0] == 0.0 and 0.02 - 0.05 / 32 <= d[1] <= 0.02


def test_the_whole_shift_at_the_preferred_timing_comes_first():
    """Every timing gets the whole shift (error and lag) before any is
    cut; the first timing that passes wins."""
    tried = []

    def plan_for(i, d):
        tried.append(i)
        return (i, d.copy()) if i == 1 else None

    i, d = _search(plan_for, lambda i: np.array([0.1 * (i + 1), 0.0]),
                   lambda i: np.array([0.0, 0.01]), np.array([1.0, 0.0]), 3)
    assert tried == [0, 1] and i == 1
    np.testing.assert_allclose(d, [0.2, -0.01])


def test_an_adapted_step_may_reach_the_robots_recovery_reach(talos):
    """A plan is walked within ``max_step_length`` (0.4 m for Talos); a
    step the adapter moves is validated against the robot's
    ``max_recovery_step_length`` (0.55 m) instead, or against the plan's
    reach with ``recovery_reach`` off."""
    from wbc.control.settings import ControllerConfig
    from wbc.control.step_adaptation import StepAdapter
    from wbc.planning.footstep_plan import Foothold, Footstep

    limits = talos.description.walking_limits
    assert (limits.max_step_length, limits.max_recovery_step_length) == (
        0.4, 0.55)
    plan = gaits.in_place_plan(talos, duration=4.0)
    feet = plan.final_footholds
    left = feet["left"]
    # the right foot steps 0.45 m forward of the left (sole centres
    # 0.17 m apart sideways: a 0.48 m step)
    landing = Foothold(left.x + 0.45, feet["right"].y, left.yaw)
    steps = [Footstep("right", landing, 0.5, 0.1)]
    d = plan.sole_center(landing) - plan.sole_center(left)
    assert limits.max_step_length < math.hypot(*d) \
        < limits.max_recovery_step_length
    cfg = ControllerConfig.for_robot(talos).step_adaptation
    adapter = StepAdapter(cfg, None, limits.max_recovery_step_length)
    new, rule = adapter._make(plan, feet, steps, 10.0, 0.1)
    assert new is not None and rule == ""
    assert new.max_step_length == limits.max_recovery_step_length
    off = StepAdapter(dataclasses.replace(cfg, recovery_reach=False), None,
                      limits.max_recovery_step_length)
    assert off._reach is None
    assert off._make(plan, feet, steps, 10.0, 0.1) == (None, "reach")
    # a reach below the plan's never narrows it
    narrow, _ = StepAdapter(cfg, None, 0.3)._make(
        plan, feet, [Footstep("right", feet["right"], 0.5, 0.1)], 10.0, 0.1)
    assert narrow is not None
    assert narrow.max_step_length == plan.max_step_length


def test_the_measured_growth_cuts_the_ankles_share_to_what_it_holds():
    """The error of a clamped loop grows as de/dt = omega (e - u): the
    adapter's rate, low-passed over one plan, gives back the offset u the
    ankle holds; the share counted on is cut to it (never raised above
    the model's, never below 0) and forgotten when the plan changes."""
    from wbc.control.settings import StepAdaptationConfig
    from wbc.control.step_adaptation import GROWTH_TIME, StepAdapter

    w, dt = 3.4, 1e-3
    adapter = StepAdapter(StepAdaptationConfig())
    plan_a, plan_b = object(), object()
    u_true = np.array([-0.02, 0.0])  # the ankle holds 2 cm of it
    e = np.array([-0.05, 0.0])
    for k in range(int(5 * GROWTH_TIME / dt)):  # e(t) of that loop
        adapter._track_rate(plan_a, k * dt, e)
        e = u_true + (e - u_true) * math.exp(w * dt)
    model = np.array([-0.06, 0.0])  # 70 % of the heel's room
    held = adapter._measured_held(model, e, w)
    # the low-pass filter lags an exponential: its rate is omega (e - u)
    # / (1 + omega GROWTH_TIME) (the finite difference adds half a tick)
    lagged = e - (e - u_true) / (1.0 + w * GROWTH_TIME)
    np.testing.assert_allclose(held, lagged, atol=3e-4)
    assert abs(held[0] - u_true[0]) < 0.1 * abs(e[0] - u_true[0])
    # never more than the model's share
    small = np.array([-0.01, 0.0])
    np.testing.assert_allclose(adapter._measured_held(small, e, w), small)
    # an error growing faster than with no ankle at all: nothing held
    adapter._error_rate = 2.0 * w * e
    np.testing.assert_allclose(adapter._measured_held(model, e, w), 0.0)
    # a new plan restarts the reference and the rate
    adapter._track_rate(plan_b, 1.0, e)
    assert adapter._error_rate is None
    np.testing.assert_allclose(adapter._measured_held(model, e, w), model)
