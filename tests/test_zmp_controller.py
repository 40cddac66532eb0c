import math

import numpy as np
import pytest

from wbc.control.zmp_controller import (
    IndirectZmpController,
    gamma_min,
    max_servo_lag,
)
from wbc.exceptions import InvalidGains, InvalidState
from wbc.geometry import point_in_polygon, project_to_polygon

W2 = 10.0


def _zmp(omega2, gamma=10.0, zeta=0.707, alpha=1.0, dt=1e-3, *,
         check_gain_condition=True, clamp_to_support=False,
         anti_windup=False, bound_generator=False):
    """The controller with the paper's gains unless given."""
    return IndirectZmpController(
        omega2, gamma, zeta, alpha, dt,
        check_gain_condition=check_gain_condition,
        clamp_to_support=clamp_to_support, anti_windup=anti_windup,
        bound_generator=bound_generator)


def test_gamma_min_of_the_paper():
    # (19) with alpha = 1, zeta = 0.707: sqrt(10 / (3 zeta^2 - 1)) ~ sqrt(20)
    g = gamma_min(W2, 0.707, 1.0)
    assert g == pytest.approx(math.sqrt(W2 / (3 * 0.707 ** 2 - 1)))
    assert g == pytest.approx(math.sqrt(20.0), rel=1e-3)
    assert _zmp(W2, 5.0).gamma_min == g  # 5 is inside (19)


def test_gains_outside_19_are_rejected():
    with pytest.raises(InvalidGains, match=r"expected gamma > gamma_min = "
                       r"4.4742 1/s and 0.5774 < zeta <= 1"):
        _zmp(W2, gamma=4.0)
    with pytest.raises(InvalidGains, match=r"Expected 0.5774 < zeta <= 1"):
        _zmp(W2, gamma=10.0, zeta=0.5)
    with pytest.raises(InvalidGains, match=r"Expected 0 < alpha < sqrt\(3\)"):
        _zmp(W2, gamma=10.0, alpha=2.0)
    # explicit opt-out: (19) is only sufficient
    ctrl = _zmp(W2, gamma=4.0, check_gain_condition=False)
    assert ctrl.gamma == 4.0


def test_bad_state_is_rejected():
    ctrl = _zmp(W2)
    z = np.zeros(2)
    with pytest.raises(InvalidState, match=r"Expected finite c, got"):
        ctrl.step([np.nan, 0.0], z, z, z, z)
    with pytest.raises(InvalidState, match=r"Expected p_ref of shape \(2,\), "
                       r"got \(3,\)"):
        ctrl.step(z, z, np.zeros(3), z, z)
    with pytest.raises(InvalidState, match=r"Expected dc_des of shape"):
        ctrl.reset(z, np.zeros((2, 1)))


def test_generator_is_the_exact_lipm_for_constant_input():
    ctrl = _zmp(W2, dt=1e-3)
    ctrl.reset([0.1, -0.2], [0.3, 0.0])
    # zero errors (c = c_ref, dc = dc_ref) make u = p_ref constant
    w = math.sqrt(W2)
    u = np.array([0.05, 0.0])
    for k in range(500):
        c0 = ctrl.c_des
        out = ctrl.step(c0, np.zeros(2), u, c0, np.zeros(2))
        np.testing.assert_array_equal(out.u, u)
        np.testing.assert_allclose(out.ddc_des, W2 * (out.c_des - u))
    t = 0.5
    x0, v0 = np.array([0.1, -0.2]) - u, np.array([0.3, 0.0])
    expected = u + x0 * math.cosh(w * t) + v0 / w * math.sinh(w * t)
    np.testing.assert_allclose(ctrl.c_des, expected, rtol=1e-10)


def test_ideal_closed_loop_matches_second_order_error_dynamics():
    # static reference (delta = 0): e'' + 2 zeta gamma e' + gamma^2 e = 0
    gamma, zeta, dt = 10.0, 0.707, 1e-3
    ctrl = _zmp(W2, gamma, zeta, dt=dt)
    c_ref = np.array([0.0, 0.0])
    c_init = np.array([0.05, -0.03])
    c = c_init.copy()
    ctrl.reset(c, np.zeros(2))
    wd = gamma * math.sqrt(1 - zeta ** 2)
    err = []
    for k in range(1500):
        t = k * dt
        e0 = c_ref - c
        e_closed = -c_init * math.exp(-zeta * gamma * t) * (
            math.cos(wd * t) + zeta * gamma / wd * math.sin(wd * t))
        err.append(np.abs(e0 - e_closed).max())
        out = ctrl.step(c, ctrl.dc_des, c_ref, c_ref, np.zeros(2))
        c = ctrl.c_des  # ideal robot: c = c_d
    # zero-order hold of u over 1 ms: error O(gamma dt) of the amplitude
    assert max(err) < gamma * dt * np.abs(c_init).max()
    assert out.c_des.shape == (2,)


def test_clamp_to_support():
    square = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    ctrl = _zmp(W2, clamp_to_support=True)
    ctrl.reset([0.5, 0.0], [0.0, 0.0])
    out = ctrl.step([0.5, 0.0], [0, 0], [0, 0], [0, 0], [0, 0], square)
    assert not point_in_polygon(out.u_raw, square)
    np.testing.assert_allclose(out.u, [0.1, 0.0])  # closest boundary point
    np.testing.assert_allclose(out.ddc_des, W2 * (out.c_des - out.u))
    np.testing.assert_allclose(project_to_polygon(np.array([0.3, 0.4]),
                                                  square), [0.1, 0.1])
    inside = np.array([0.02, -0.03])
    np.testing.assert_array_equal(project_to_polygon(inside, square), inside)


def test_max_servo_lag():
    assert max_servo_lag(W2, 10.0, 0.707) == pytest.approx(
        2 * 0.707 * 10 / 110)
    assert _zmp(W2).max_servo_lag == pytest.approx(0.12854,
                                                                    rel=1e-4)


SQUARE = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])


def test_zmp_offset_clamps_u_plus_offset_into_the_support():
    # a moment's ZMP offset o: u is clamped so that u + o is in the polygon
    ctrl = _zmp(W2, clamp_to_support=True)
    ctrl.reset([0.0, 0.0], [0.0, 0.0])
    o = np.array([0.0, 0.04])
    out = ctrl.step([0.0, -0.2], [0, 0], [0, 0], [0, 0], [0, 0], SQUARE, o)
    # u_raw = -kp e_c = -(gamma^2 + w2) / w2 * 0.2 = -2.2 m in y
    np.testing.assert_allclose(out.u_raw, [0.0, -2.2])
    np.testing.assert_allclose(out.u, [0.0, -0.1 - 0.04])
    assert point_in_polygon(out.u + o, SQUARE)
    # inside the shifted polygon the law (18) is untouched
    ctrl.reset([0.0, 0.0], [0.0, 0.0])
    out = ctrl.step([0.0, -0.01], [0, 0], [0, 0], [0, 0], [0, 0], SQUARE, o)
    np.testing.assert_array_equal(out.u, out.u_raw)


def test_anti_windup_restarts_the_generator_only_when_clamped():
    c = np.array([0.05, 0.0])
    dc = np.array([0.3, 0.0])
    for clamped_state in (True, False):
        ctrl = _zmp(W2, clamp_to_support=True,
                                     anti_windup=True)
        ctrl.reset([0.0, 0.0], [0.0, 0.0])
        # a far reference clamps u; a near one does not
        ref = np.array([0.5, 0.0]) if clamped_state else c
        dref = np.zeros(2) if clamped_state else dc
        out = ctrl.step(c, dc, ref, ref, dref, SQUARE)
        assert ctrl.windup_reset is clamped_state
        if clamped_state:
            # the generator restarts at the real CoM, driven by u clamped
            np.testing.assert_array_equal(out.c_des, c)
            np.testing.assert_array_equal(out.dc_des, dc)
            np.testing.assert_allclose(out.ddc_des, W2 * (c - out.u))
        else:
            np.testing.assert_array_equal(out.c_des, [0.0, 0.0])


def test_bounded_generator_stays_between_the_com_and_the_reference():
    # clamped tick: a generator wound up past the reference (x) and
    # behind the real CoM (y) is put back between the two, per axis
    ctrl = _zmp(W2, clamp_to_support=True,
                                 bound_generator=True)
    c, dc = np.array([0.0, 0.05]), np.array([-0.2, 0.1])
    ref, dref = np.array([0.3, 0.0]), np.array([0.25, 0.0])
    ctrl.reset([0.4, -0.02], [0.5, -0.1])
    out = ctrl.step(c, dc, ref, ref, dref, SQUARE)
    assert not np.array_equal(out.u, out.u_raw)  # u is clamped
    assert ctrl.generator_bounded
    np.testing.assert_allclose(out.c_des, [0.3, 0.0])    # at the reference
    np.testing.assert_allclose(out.dc_des, [0.25, 0.0])
    np.testing.assert_allclose(out.ddc_des, W2 * (out.c_des - out.u))
    # a state already between them is left alone, even when clamped
    ctrl.reset([0.1, 0.02], [0.0, 0.05])
    out = ctrl.step(c, dc, ref, ref, dref, SQUARE)
    assert not ctrl.generator_bounded
    np.testing.assert_allclose(out.c_des, [0.1, 0.02])
    np.testing.assert_allclose(out.dc_des, [0.0, 0.05])


def test_bounded_generator_leaves_unclamped_ticks_to_the_law():
    # u inside the support: (16)-(18) exactly, the bound does nothing,
    # tick after tick, against the same controller without it
    runs = []
    for bound in (False, True):
        ctrl = _zmp(W2, clamp_to_support=True,
                                     bound_generator=bound)
        ctrl.reset([0.03, 0.0], [0.0, 0.0])  # generator off the real CoM
        outs = [ctrl.step([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
                          [0.0, 0.0], SQUARE) for _ in range(50)]
        assert not ctrl.generator_bounded
        assert all(np.array_equal(o.u, o.u_raw) for o in outs)
        runs.append(np.array([o.c_des for o in outs]))
    np.testing.assert_array_equal(runs[0], runs[1])
