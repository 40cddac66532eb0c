"""The linear ISS bound of the COG error (wbc/paper/iss.py) and the
coefficients of (25), against closed forms worked out by hand."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wbc.paper.certificate import certify_arrays, coefficients
from wbc.paper.iss import (
    disturbance,
    free_response,
    impact_gain,
    impulse_response,
    impulse_response_rate,
    l1_gain,
)
from wbc.paper.model import dissipation_bound

DAMPINGS = (0.4, 0.707, 1.0, 1.6)


def test_coefficients_of_25_set_a_worked_by_hand():
    # omega^2 = 10, gamma = 10, zeta = 1, alpha = 1:
    # D = (100 + 10)^2 - 4 * 1 * 100 * 10 = 12100 - 4000 = 8100
    # c_ep = 100 * ((4 - 1) * 1 * 100 - 110) / 8100 = 19000 / 8100
    # eta^2: 10/4 + 3 * 100 * 110^2 / (4 * 1 * 1 * 100 * 8100)
    #        = 2.5 + 3630000 / 3240000 (corrected; printed: / 12960000)
    # delta^2: 12 * 100 * 1 * 100 / 8100 (corrected; printed: / 32400)
    # eta'^2: 3 * 100 / 8100 (corrected; printed: / 32400)
    _check(10.0, 10.0, 1.0, 1.0, c_ep=19000 / 8100,
           corrected=(2.5 + 3630000 / 3240000, 120000 / 8100, 300 / 8100),
           printed=(2.5 + 3630000 / 12960000, 120000 / 32400,
                    300 / 32400))


def test_coefficients_of_25_set_b_worked_by_hand():
    # omega^2 = 10, gamma = 6, zeta = 0.8, alpha = 1 (inside (19):
    # gamma > sqrt(10) / sqrt(3 * 0.64 - 1) = 3.30):
    # D = 46^2 - 4 * 0.64 * 36 * 10 = 2116 - 921.6 = 1194.4
    # c_ep = 100 * (3 * 0.64 * 36 - 46) / 1194.4 = 2312 / 1194.4
    # eta^2: 2.5 + 3 * 100 * 2116 / (4 * 0.64 * 36 * 1194.4)
    #        = 2.5 + 634800 / 110075.904 (printed: / 440303.616)
    # delta^2: 12 * 100 * 0.64 * 36 / 1194.4 = 27648 / 1194.4 (printed
    #          / 4777.6); eta'^2: 300 / 1194.4 (printed: / 4777.6)
    _check(10.0, 6.0, 0.8, 1.0, c_ep=2312 / 1194.4,
           corrected=(2.5 + 634800 / 110075.904, 27648 / 1194.4,
                      300 / 1194.4),
           printed=(2.5 + 634800 / 440303.616, 27648 / 4777.6,
                    300 / 4777.6))


def _check(w2, gamma, zeta, alpha, c_ep, corrected, printed):
    one, zero = np.ones(1), np.zeros(1)
    for flag, (k_eta, k_delta, k_deta) in ((True, corrected),
                                           (False, printed)):
        def term(**kw):
            a = {"e_c": zero, "e_p": zero, "eta": zero, "deta": zero,
                 "delta": zero, **kw}
            return float(dissipation_bound(
                a["e_c"], a["e_p"], a["eta"], a["deta"], a["delta"], w2,
                gamma, zeta, alpha, flag)[0])

        assert term(e_c=one) == pytest.approx(-gamma ** 2, rel=1e-12)
        assert term(e_p=one) == pytest.approx(-c_ep, rel=1e-12)
        assert term(eta=one) == pytest.approx(k_eta, rel=1e-12)
        assert term(delta=one) == pytest.approx(k_delta, rel=1e-12)
        assert term(deta=one) == pytest.approx(k_deta, rel=1e-12)
    co = coefficients(w2, gamma, zeta, alpha)
    assert (co["k_eta"], co["k_delta"], co["k_deta"]) == pytest.approx(
        corrected, rel=1e-12)


@pytest.mark.parametrize("zeta", DAMPINGS)
def test_impulse_response_and_its_rate_solve_the_ode(zeta):
    gamma = 7.0
    tau = np.linspace(0.0, 2.0, 2001)
    sol = solve_ivp(lambda t, x: [x[1], -2 * zeta * gamma * x[1]
                                  - gamma ** 2 * x[0]],
                    (0.0, 2.0), [0.0, 1.0], t_eval=tau, rtol=1e-11,
                    atol=1e-13)
    np.testing.assert_allclose(impulse_response(tau, gamma, zeta),
                               sol.y[0], atol=1e-10)
    np.testing.assert_allclose(impulse_response_rate(tau, gamma, zeta),
                               sol.y[1], atol=1e-9)
    e0, de0 = np.array([0.01, -0.02]), np.array([0.3, 0.1])
    for k in range(2):
        s = solve_ivp(lambda t, x: [x[1], -2 * zeta * gamma * x[1]
                                    - gamma ** 2 * x[0]],
                      (0.0, 2.0), [e0[k], de0[k]], t_eval=tau,
                      rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(
            free_response(e0, de0, tau, gamma, zeta)[:, k], s.y[0],
            atol=1e-10)


@pytest.mark.parametrize("zeta", DAMPINGS)
def test_l1_gain_is_the_integral_of_the_impulse_response(zeta):
    gamma = 7.0
    # the slowest pole decays at gamma (zeta - sqrt(zeta^2 - 1)) if zeta > 1
    slow = gamma * (zeta - math.sqrt(max(zeta ** 2 - 1.0, 0.0)))
    tau = np.linspace(0.0, 40.0 / slow, 600_001)
    numeric = np.trapezoid(np.abs(impulse_response(tau, gamma, zeta)), tau)
    assert l1_gain(gamma, zeta) == pytest.approx(numeric, rel=1e-6)
    if zeta >= 1.0:
        assert l1_gain(gamma, zeta) == pytest.approx(1 / gamma ** 2)


def test_impact_gain_of_one_window_and_of_a_train():
    gamma, zeta = 10.0, 0.707
    tau = np.linspace(0.0, 3.0, 300_001)
    g, dg = (np.abs(f(tau, gamma, zeta)) for f in
             (impulse_response, impulse_response_rate))
    # one window of length L: sup|g| + L sup|g'| (= g'(0) = 1)
    assert impact_gain(math.inf, 0.03, gamma, zeta) == pytest.approx(
        g.max() + 0.03 * 1.0, rel=1e-6)
    # windows 0.3 s apart: the k-th last window is at least 0.3 k - L
    # before now, so it adds the sups of |g| and L |g'| beyond that
    g_bar = np.maximum.accumulate(g[::-1])[::-1]
    dg_bar = np.maximum.accumulate(dg[::-1])[::-1]
    expected = sum(
        g_bar[np.searchsorted(tau, max(0.0, 0.3 * k - 0.03))]
        + 0.03 * dg_bar[np.searchsorted(tau, max(0.0, 0.3 * k - 0.03))]
        for k in range(10))
    assert impact_gain(0.3, 0.03, gamma, zeta) == pytest.approx(
        expected, rel=1e-4)
    assert impact_gain(0.3, 0.03, gamma, zeta) > impact_gain(
        math.inf, 0.03, gamma, zeta)


def _step_run(gamma, zeta, w0, t_end=3.0, dt=1e-3):
    """e_c of a constant disturbance w0 from rest, sampled exactly."""
    t = np.arange(0.0, t_end, dt)
    # e = w0 (1 - free response of (1, 0)) / gamma^2 is the exact solution
    f = free_response(np.ones(1), np.zeros(1), t, gamma, zeta)[:, 0]
    e = w0 / gamma ** 2 * (1.0 - f)
    de = w0 * impulse_response(t, gamma, zeta)  # d/dt of (g * w0)
    z = np.zeros_like(t)
    e_c = np.c_[e, z]
    return t, e_c, np.c_[de, z]


def _arrays_of(t, e_c, de_c):
    n = len(t)
    z = np.zeros((n, 1))
    u = np.zeros((n, 2))
    return {"t": t, "com": np.hstack([-e_c, z]),
            "com_vel": np.hstack([-de_c, z]), "com_ref": np.zeros((n, 3)),
            "com_des": np.hstack([-e_c, z]),
            "com_ref_vel": np.zeros((n, 2)), "com_ref_acc": np.zeros((n, 2)),
            "zmp_ref": np.zeros((n, 2)), "zmp": u, "zmp_cmd": u,
            "zmp_raw": u}


@pytest.mark.parametrize("zeta", [0.707, 1.0])
def test_step_disturbance_exact_answer(zeta):
    # e'' + 2 zeta gamma e' + gamma^2 e = w0 from rest: e -> w0 / gamma^2,
    # overshooting by the factor 1 + q for zeta < 1 (q as in l1_gain);
    # the bound ||g||_1 w0 is reached for zeta >= 1
    gamma, w0 = 10.0, 0.3
    t, e_c, de_c = _step_run(gamma, zeta, w0)
    w = disturbance(t, e_c, de_c, gamma, zeta)
    # a first-order difference of the rate: off by at most h gamma = 1 %
    np.testing.assert_allclose(w[1:-1, 0], w0, rtol=1e-3 * gamma)
    cert = certify_arrays(_arrays_of(t, e_c, de_c), omega2=10.0,
                          gamma=gamma, zeta=zeta, alpha=1.0)
    i = cert.summary["iss"]
    assert i["contained"] == i["ticks"] == len(t)
    peak = np.abs(e_c[:, 0]).max()
    if zeta < 1.0:
        q = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
        assert peak == pytest.approx((1 + q) * w0 / gamma ** 2, rel=1e-3)
        assert i["ratio_to_measured"][0] == pytest.approx(1 / (1 - q),
                                                          rel=2e-3)
    else:
        assert i["ratio_to_measured"][0] == pytest.approx(1.0, rel=2e-3)


def test_the_bound_does_not_depend_on_the_sampling():
    # a disturbance with an impact: w = 0.2 sin(3 t) plus a velocity kick
    # of 5 mm/s at t = 1 s, sampled at 0.5, 1 and 2 ms
    gamma, zeta = 10.0, 0.707
    bounds = []
    for dt in (5e-4, 1e-3, 2e-3):
        t = np.arange(0.0, 4.0, dt)

        def rhs(s, x):
            return [x[1], 0.2 * math.sin(3 * s) - 2 * zeta * gamma * x[1]
                    - gamma ** 2 * x[0]]

        a = solve_ivp(rhs, (0.0, 1.0), [0.0, 0.0], rtol=1e-10,
                      atol=1e-12, dense_output=True)
        x1 = a.y[:, -1] + [0.0, 0.005]
        b = solve_ivp(rhs, (1.0, 4.0), x1, rtol=1e-10, atol=1e-12,
                      dense_output=True)
        x = np.where(t < 1.0, a.sol(np.minimum(t, 1.0)),
                     b.sol(np.maximum(t, 1.0)))
        arrays = _arrays_of(t, np.c_[x[0], 0 * t], np.c_[x[1], 0 * t])
        k = int(np.searchsorted(t, 1.0))
        stance = np.ones((len(t), 2), bool)
        stance[k:, 1] = False  # a contact event at the kick
        arrays["stance"] = stance
        cert = certify_arrays(arrays, omega2=10.0, gamma=gamma, zeta=zeta,
                              alpha=1.0)
        i = cert.summary["iss"]
        assert i["contained"] == i["ticks"]
        bounds.append(i["ultimate_bound"][0])
    assert max(bounds) / min(bounds) < 1.2, bounds
