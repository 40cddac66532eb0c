import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.geometry import point_in_polygon
from wbc.planning.footstep_plan import (
    OTHER_SIDE,
    Foothold,
    Footstep,
    FootstepPlan,
)
from wbc.planning.zmp_reference import PeriodicZmpReference, PlanZmpReference

A, B, T0 = 0.3, 0.3, 1.0


def unit_step_sums(t, kmax=30):
    """Eqs. (10)-(11) literally, as sums of unit steps."""
    px = sum(B * (t >= k * T0) for k in range(1, kmax))
    py = A * (t >= 0) + sum(2 * A * (-1) ** k * (t >= k * T0)
                            for k in range(1, kmax))
    return np.stack([px, py], axis=1)


def test_periodic_reference_is_exact_away_from_jumps():
    ref = PeriodicZmpReference(A, B, T0)
    t = np.linspace(0, 10, 10001)
    t = t[np.abs(t - np.round(t)) > 1e-6]
    np.testing.assert_allclose(ref.evaluate(t), unit_step_sums(t),
                               atol=1e-12)
    # right-continuous steps, p_y(t + T0) = -p_y(t) (ERRATA 4)
    np.testing.assert_allclose(ref.evaluate(2.0), [2 * B, A])
    np.testing.assert_allclose(ref.evaluate(t + T0)[:, 1],
                               -ref.evaluate(t)[:, 1])
    assert ref.evaluate_scalar(3.5) == tuple(ref.evaluate(3.5))


@pytest.fixture(scope="module")
def plan():
    steps, side = [], "right"
    n, L = 6, 0.25
    for k in range(1, n + 1):
        y = -0.085 if side == "right" else 0.085
        steps.append(Footstep(side, Foothold(min(k, n - 1) * L, y, 0.0)))
        side = OTHER_SIDE[side]
    return FootstepPlan(
        Foothold(0.0, 0.085), Foothold(0.0, -0.085), steps,
        single_support=0.8, double_support=0.3, initial_double_support=1.0,
        final_double_support=1.0, sole_x=(-0.1134, 0.1003),
        sole_y=(-0.0672, 0.0672))


@pytest.mark.parametrize("interpolation", ["smooth", "linear"])
def test_plan_reference(plan, interpolation):
    ref = PlanZmpReference(plan, interpolation)
    t = np.linspace(0, plan.duration, 5001)
    p = ref.evaluate(t)
    for ti, pi in zip(t, p):
        assert point_in_polygon(pi, plan.support_polygon_at(ti), 1e-12)
    # single support: at the stance sole rectangle's centre
    for ph in plan.phases:
        if ph.kind == "single":
            stance = ph.footholds[OTHER_SIDE[ph.swing_side]]
            ts = np.linspace(ph.t_start, ph.t_end, 7)[:-1]
            np.testing.assert_allclose(
                ref.evaluate(ts), np.tile(plan.sole_center(stance), (6, 1)),
                atol=1e-15)
    # starts and ends at the midpoint of the soles
    f0, f1 = plan.phases[0].footholds, plan.final_footholds
    np.testing.assert_allclose(p[0], 0.5 * (plan.sole_center(f0["left"])
                                            + plan.sole_center(f0["right"])))
    np.testing.assert_allclose(p[-1], 0.5 * (plan.sole_center(f1["left"])
                                             + plan.sole_center(f1["right"])))
    # continuous: no jump larger than the fastest double-support move
    dt = t[1] - t[0]
    speed = 0.3 / 0.3 * (1.5 if interpolation == "smooth" else 1.0)
    assert np.abs(np.diff(p, axis=0)).max() <= speed * dt * 1.0001


def test_smooth_interpolation_has_zero_velocity_at_boundaries(plan):
    ref = PlanZmpReference(plan)
    h = 1e-6
    for ph in plan.phases[1:]:
        v = (ref.evaluate(ph.t_start + h) - ref.evaluate(ph.t_start - h)) / (
            2 * h)
        assert np.abs(v).max() < 1e-4


def test_unknown_interpolation(plan):
    with pytest.raises(InvalidConfig, match="Expected interpolation in"):
        PlanZmpReference(plan, "cubic")
