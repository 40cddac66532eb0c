import math

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.geometry import point_in_polygon
from wbc.planning.com_reference import (
    BoundedComPlanner,
    ExactComReference,
    FourierComReference,
)
from wbc.planning.footstep_plan import (
    OTHER_SIDE,
    Foothold,
    Footstep,
    FootstepPlan,
)
from wbc.planning.zmp_reference import PlanZmpReference

A, B, T0, W2 = 0.3, 0.3, 1.0, 10.0


def trapezoid(y, x):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def test_fourier_coefficients_match_numerical_projection():
    ref = FourierComReference(A, B, T0, W2, n=12, dt=1e-3)
    t = np.linspace(0.0, 2 * T0, 400001)
    # p'_x: staircase minus the ramp, periodic with period T0 (ERRATA 3)
    p_prime_x = ref.zmp(t)[:, 0] - B / T0 * (t - T0 / 2)
    p_y = ref.zmp(t)[:, 1]
    for k in range(1, 13):
        s = np.sin(k * np.pi * t / T0)
        gain = 1.0 + (k * np.pi) ** 2 / (T0 ** 2 * W2)
        # projections over the common period 2 T0
        bx = trapezoid(p_prime_x * s, t) / T0 / gain
        by = trapezoid(p_y * s, t) / T0 / gain
        assert bx == pytest.approx(ref.b_x[k - 1], abs=1e-6)
        assert by == pytest.approx(ref.b_y[k - 1], abs=1e-6)
    # ERRATA 4: only even n in x, odd n in y; 6 terms each up to n = 12
    assert np.count_nonzero(ref.b_x) == 6 and np.all(ref.b_x[0::2] == 0)
    assert np.count_nonzero(ref.b_y) == 6 and np.all(ref.b_y[1::2] == 0)


def test_fourier_closed_form_derivatives_and_symmetry():
    ref = FourierComReference(A, B, T0, W2, n=12, dt=1e-3)
    t = np.linspace(0.05, 4.95, 200)
    h = 1e-4
    c, dc, ddc = ref.evaluate(t)
    cp, _, _ = ref.evaluate(t + h)
    cm, _, _ = ref.evaluate(t - h)
    np.testing.assert_allclose((cp - cm) / (2 * h), dc, atol=1e-6)
    np.testing.assert_allclose((cp - 2 * c + cm) / h ** 2, ddc, atol=1e-4)
    c1, _, _ = ref.evaluate(t + T0)
    np.testing.assert_allclose(c1[:, 0], c[:, 0] + B, atol=1e-12)
    np.testing.assert_allclose(c1[:, 1], -c[:, 1], atol=1e-12)


def test_fourier_delta_rms_decreases_with_n_but_not_its_sup():
    t = np.linspace(1.0, 3.0, 40001)[:-1]  # one period of both axes
    far = np.abs(t - np.round(t)) > 0.1
    rms, sup, sup_far = [], [], []
    for n in (2, 4, 6, 12, 24, 48):
        d = FourierComReference(A, B, T0, W2, n, 1e-3).residual(t)
        rms.append(np.sqrt((d ** 2).mean(axis=0)))
        sup.append(np.abs(d).max(axis=0))
        sup_far.append(np.abs(d[far]).max(axis=0))
    rms, sup, sup_far = map(np.array, (rms, sup, sup_far))
    assert np.all(np.diff(rms, axis=0) < 0)
    assert np.all(np.diff(sup_far, axis=0) < 0)
    # ERRATA 5: at each jump the series gives the mid-value, for every n
    np.testing.assert_allclose(sup, np.tile([B / 2, A], (6, 1)), rtol=1e-9)


def test_fourier_zmp_of_com_is_p_ref_up_to_delta():
    ref = FourierComReference(A, B, T0, W2, n=12, dt=1e-3)
    t = np.linspace(0, 10, 10001)
    c, _, ddc = ref.evaluate(t)
    np.testing.assert_allclose(c - ddc / W2 + ref.residual(t), ref.zmp(t),
                               atol=1e-12)


def test_exact_solution_solves_the_lipm_but_diverges():
    exact = ExactComReference(A, B, T0, W2)
    t = np.linspace(0.01, 2.99, 300)
    assert np.abs(exact.residual(t)).max() < 1e-9
    c, dc, _ = exact.evaluate(np.array([0.0]))
    np.testing.assert_array_equal(c, 0.0)  # from rest
    np.testing.assert_array_equal(dc, 0.0)
    w = math.sqrt(W2)
    c10 = exact.evaluate(np.array([10.0]))[0][0]
    # dominated by the first cosh: |c_y(10)| ~ A cosh(10 w) / 2...
    assert abs(c10[1]) > 1e12
    fourier = FourierComReference(A, B, T0, W2, 12, 1e-3)
    cf = fourier.evaluate(np.linspace(0, 10, 1001))[0]
    assert np.abs(cf[:, 1]).max() < A
    # growth rate of the exact solution is omega_n
    c8 = exact.evaluate(np.array([8.0]))[0][0]
    assert math.log(abs(c10[1] / c8[1])) / 2.0 == pytest.approx(w, rel=1e-3)


def _forbidden(*args, **kwargs):
    raise AssertionError("sample() must not re-evaluate the reference")


def test_fourier_sample_matches_evaluate_from_its_table(monkeypatch):
    ref = FourierComReference(A, B, T0, W2, 12, dt=1e-3)
    rng = np.random.default_rng(42)
    ts = rng.uniform(0, 10, 300)
    c, dc, ddc = ref.evaluate(ts)
    for i, t in enumerate(ts):
        s = ref.sample(t)
        # linear interpolation error h^2/8 |f''|, f'' <= sum b k^2 w^2...
        np.testing.assert_allclose(s.c, c[i], atol=2e-6)
        np.testing.assert_allclose(s.dc, dc[i], atol=5e-5)
        np.testing.assert_allclose(s.ddc, ddc[i], atol=2e-3)
        np.testing.assert_array_equal(s.p_ref, ref.zmp([t])[0])
    # the per-tick sample reads the precomputed table: it never sums the
    # series again (its speed is measured in wbc bench, not here)
    monkeypatch.setattr(ref, "evaluate", _forbidden)
    assert np.isfinite(ref.sample(3.3).c).all()


# ---------------------------------------------------------------------------
# bounded planner
SOLE_X, SOLE_Y = (-0.1134, 0.1003), (-0.0672, 0.0672)


@pytest.fixture(scope="module")
def planner():
    steps, side, n, L = [], "right", 8, 0.25
    for k in range(1, n + 1):
        y = -0.085 if side == "right" else 0.085
        steps.append(Footstep(side, Foothold(min(k, n - 1) * L, y)))
        side = OTHER_SIDE[side]
    plan = FootstepPlan(
        Foothold(0.0, 0.085), Foothold(0.0, -0.085), steps,
        single_support=0.8, double_support=0.3, initial_double_support=1.0,
        final_double_support=1.0, sole_x=SOLE_X, sole_y=SOLE_Y)
    return BoundedComPlanner(PlanZmpReference(plan), 9.81 / 0.88, None, 1e-3)


def test_bounded_planner_rests_over_the_feet(planner):
    plan = planner.zmp_ref.plan
    f0, f1 = plan.phases[0].footholds, plan.final_footholds
    mid0 = 0.5 * (plan.sole_center(f0["left"]) + plan.sole_center(f0["right"]))
    mid1 = 0.5 * (plan.sole_center(f1["left"]) + plan.sole_center(f1["right"]))
    T = plan.duration
    for t, mid in ((0.0, mid0), (-1.0, mid0), (T, mid1), (T + 1.0, mid1)):
        s = planner.sample(t)
        np.testing.assert_allclose(s.c, mid, atol=1e-12)
        np.testing.assert_allclose(s.dc, 0.0, atol=1e-12)
        np.testing.assert_allclose(s.ddc, 0.0, atol=1e-9)


def test_bounded_planner_is_a_lipm_solution(planner):
    # finite differences of the planned CoM give its acceleration
    h = planner.t_grid[1]
    t = planner.t_grid[1:-1:7]
    c, dc, ddc = planner.evaluate(t)
    cp, cm = planner.evaluate(t + h)[0], planner.evaluate(t - h)[0]
    np.testing.assert_allclose((cp - cm) / (2 * h), dc, atol=1e-5)
    np.testing.assert_allclose((cp - 2 * c + cm) / h ** 2, ddc, atol=2e-3)


def test_bounded_planner_delta_zero_outside_windows(planner):
    T, h = planner.duration, planner.t_grid[1]
    t = np.arange(planner.start_window, T - planner.end_window, h)[:-1]
    t = t + 0.5 * h  # between grid nodes: worst case of interpolation
    # documented bound: h^2 / 8 max |p_ref''|
    fine = np.linspace(0, T, 200001)
    pf = planner.zmp(fine)
    df = fine[1] - fine[0]
    ddp = np.abs(np.diff(pf, 2, axis=0)).max(axis=0) / df ** 2
    bound = h ** 2 / 8 * ddp
    assert np.all(np.abs(planner.residual(t)).max(axis=0) <= bound * 1.01)


def test_bounded_planner_delta_within_documented_bound(planner):
    w, T = planner.omega, planner.duration
    # r0, G0 of the docstring, by independent quadrature on a fine grid
    t = np.linspace(0, T, 400001)
    p = planner.zmp(t)
    p0, pT = p[0], p[-1]
    r0 = p0 - (np.array([trapezoid(w * np.exp(-w * t) * p[:, i], t)
                         for i in range(2)]) + math.exp(-w * T) * pT)
    W0 = planner.start_window
    rho0 = np.where(t <= W0, np.sin(np.pi * np.minimum(t, W0) / W0) ** 2, 0)
    G0 = trapezoid(rho0 * planner.omega2 * np.exp(-2 * w * t), t)
    shape = rho0 * w * np.exp(-w * t)
    predicted = np.abs(r0) / G0 * shape.max()
    d = planner.residual(t[t <= W0])
    measured = np.abs(d).max(axis=0)
    np.testing.assert_allclose(measured, predicted, rtol=2e-3, atol=2e-6)
    # the lateral correction is what lets the CoM start: a few centimetres
    assert 0.01 < measured[1] < 0.08
    np.testing.assert_allclose(planner.delta_max[1], measured[1], rtol=1e-3)


def test_bounded_planner_zmp_stays_in_support_polygon(planner):
    plan = planner.zmp_ref.plan
    t = np.linspace(0, plan.duration, 3001)
    c, _, ddc = planner.evaluate(t)
    p = c - ddc / planner.omega2
    for ti, pi in zip(t, p):
        assert point_in_polygon(pi, plan.support_polygon_at(ti), 1e-9)


def test_bounded_planner_sample_reads_its_table(planner, monkeypatch):
    ts = np.linspace(0.0, planner.duration, 97)
    c, dc, ddc = planner.evaluate(ts)
    monkeypatch.setattr(planner, "evaluate", _forbidden)
    monkeypatch.setattr(planner, "correction", _forbidden)
    for i, t in enumerate(ts):
        s = planner.sample(float(t))
        np.testing.assert_allclose(s.c, c[i], atol=1e-5)
        np.testing.assert_allclose(s.dc, dc[i], atol=1e-4)


def test_bad_arguments():
    with pytest.raises(InvalidConfig, match="Expected an integer n >= 1"):
        FourierComReference(A, B, T0, W2, n=0, dt=1e-3)
    with pytest.raises(InvalidConfig, match="Expected omega2 > 0"):
        FourierComReference(A, B, T0, -1.0, 12, 1e-3)
