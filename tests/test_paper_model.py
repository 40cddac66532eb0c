import math

import numpy as np
import pytest

from wbc.control.zmp_controller import max_servo_lag
from wbc.paper.model import (
    ControllerParams,
    settling_time,
    simulate_paper_loop,
)
from wbc.planning.com_reference import FourierComReference

W2, GAMMA, ZETA = 10.0, 10.0, 0.707


@pytest.fixture(scope="module")
def ref():
    return FourierComReference(0.3, 0.3, 1.0, W2, 12, 1e-3)


@pytest.fixture(scope="module")
def loops(ref):
    return {
        "ideal": simulate_paper_loop(ref, tracking="ideal", dt=1e-3),
        "lag": simulate_paper_loop(ref, tracking="lag", tau=0.015, dt=1e-3),
        "sine": simulate_paper_loop(ref, tracking="sine", eps_amp=0.005,
                                    eps_freq=1.0, dt=1e-3),
    }


def smooth_mask(t, margin=0.01):
    """Samples away from the reference ZMP jumps and the first 0.1 s."""
    return (np.abs(t - np.round(t)) > margin) & (t > 0.1)


def error_equation_residuals(log):
    """Residuals of the corrected and printed error equations, computed
    from finite differences of the simulated e_c, after the start
    transient and away from the ZMP jumps."""
    t, dt, e = log.t, log.t[1], log.e_c
    de = (e[2:] - e[:-2]) / (2 * dt)
    dde = (e[2:] - 2 * e[1:-1] + e[:-2]) / dt ** 2
    m = smooth_mask(t[1:-1]) & (t[1:-1] > 0.5)
    lhs = dde + 2 * ZETA * GAMMA * de + GAMMA ** 2 * e[1:-1]
    eta, delta = log.eta[1:-1], log.delta[1:-1]
    corrected = np.abs(lhs - W2 * (delta + eta))[m].max()
    printed = np.abs(lhs - W2 * (delta - eta))[m].max()
    return corrected, printed, np.abs(W2 * eta[m]).max()


@pytest.mark.parametrize("tracking", ["sine", "lag"])
def test_corrected_error_equation_holds(ref, tracking):
    res = [error_equation_residuals(simulate_paper_loop(
        ref, tracking=tracking, tau=0.015, eps_amp=0.005, dt=dt,
        t_end=3.0)) for dt in (1e-3, 2.5e-4)]
    (c1, p1, scale), (c4, p4, _) = res
    assert scale > 0.1  # the tracking error is not negligible
    # ERRATA 6: e'' + 2 zeta gamma e' + gamma^2 e = wn^2 (delta + eta):
    # the residual is the O(dt) zero-order-hold error and vanishes with dt
    assert c4 < c1 / 3 and c4 < 0.025 * scale
    # Remark 1's printed sign (delta - eta) misses by ~2 wn^2 |eta|
    assert min(p1, p4) > 1.5 * scale


@pytest.mark.parametrize("tracking", ["ideal", "lag", "sine"])
def test_lyapunov_derivative_below_corrected_bound(loops, tracking):
    log = loops[tracking]
    m = smooth_mask(log.t)
    # the analytic V' is the derivative of the simulated V ...
    fd_err = np.abs(log.V_dot - log.V_dot_numeric)[m]
    assert np.median(fd_err) < 1e-3 * np.abs(log.V_dot[m]).max()
    # ... it never exceeds the corrected (25), nor does the numerical one
    scale = np.abs(log.V_dot).max()
    assert np.all(log.V_dot <= log.rhs_corrected + 1e-12 * scale)
    assert np.all(log.V_dot_numeric[m] <= log.rhs_corrected[m])


@pytest.mark.parametrize("tracking", ["ideal", "lag", "sine"])
def test_printed_bound_is_violated(loops, tracking):
    log = loops[tracking]
    m = smooth_mask(log.t)
    excess = (log.V_dot_numeric - log.rhs_printed)[m]
    fd_err = np.abs(log.V_dot - log.V_dot_numeric)[m]
    i = np.argmax(excess)
    # violated by far more than the finite-difference error at that sample
    assert excess.flat[i] > 10 * fd_err.flat[i]
    assert excess.flat[i] > 0


def test_ideal_tracking_from_rest_at_0_9(loops):
    log = loops["ideal"]
    np.testing.assert_allclose(log.c[0], [0.9, 0.9])
    np.testing.assert_allclose(log.dc[0], [0.0, 0.0])
    ts = settling_time(log.t, log.e_c, 1e-3)
    assert ts < 1.5  # well under 2 s, and kept below 1 mm until 10 s
    # prediction of the decay exp(-zeta gamma t) from |e_c(0)| ~ 1.05 m
    e0 = np.abs(log.e_c[0]).max()
    assert ts == pytest.approx(math.log(e0 / 1e-3) / (ZETA * GAMMA),
                               rel=0.1)
    # ERRATA 9: at t = 0+ the commanded ZMP is metres away from any foot
    assert np.abs(log.u[0]).min() > 5.0


def test_servo_lag_15ms_stays_bounded(loops):
    log = loops["lag"]
    e = np.abs(log.e_c).max(axis=1)
    late = e[log.t >= 5.0].max()
    mid = e[(log.t >= 2.0) & (log.t < 5.0)].max()
    assert late < 0.01 and late <= mid * 1.05


def test_servo_lag_threshold(ref):
    tau_max = max_servo_lag(W2, GAMMA, ZETA)
    for factor in (0.8, 1.2):
        tau = factor * tau_max
        log = simulate_paper_loop(ref, tracking="lag", tau=tau, dt=1e-3)
        e = np.abs(log.e_c).max(axis=1)
        env = [e[(log.t >= a) & (log.t < a + 1)].max() for a in range(10)]
        roots = np.roots([tau, 1.0, 2 * ZETA * GAMMA - W2 * tau,
                          GAMMA ** 2])
        rate = roots.real.max()
        if factor < 1:
            assert rate < 0 and env[-1] < 0.1 * env[0]
        else:
            # diverges at the rate of the cubic's unstable root (the 1 ms
            # zero-order hold adds ~6 % to it)
            assert rate > 0 and env[-1] > 20 * env[2]
            fitted = math.log(env[9] / env[5]) / 4.0
            assert fitted == pytest.approx(rate, rel=0.1)


def test_higher_gamma_settles_faster(ref):
    times = []
    for g in (5.0, 10.0, 20.0):
        log = simulate_paper_loop(ref, ControllerParams(gamma=g), t_end=3.0,
                                  dt=1e-3)
        times.append(settling_time(log.t, log.e_c, 1e-3))
    assert times[0] > times[1] > times[2]
