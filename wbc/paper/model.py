r"""The paper's simplified model as a closed-loop simulator.

A LIPM "robot" tracks the desired CoM of an
:class:`~wbc.control.zmp_controller.IndirectZmpController` with one of three
tracking-error models (the paper's (17), :math:`c = c^d + \epsilon`):

- ``"ideal"``: :math:`c = c^d` (:math:`\eta = 0`);
- ``"lag"``: a first-order servo :math:`\tau \dot{c} + c = c^d`,
  integrated exactly over each tick with the generator (3x3 matrix
  exponential, input held constant over the tick);
- ``"sine"``: :math:`c = c^d + \epsilon`, :math:`\epsilon = a
  \sin(2\pi f t)`, so :math:`\eta = a (1 + (2\pi f)^2/\omega_n^2)
  \sin(2\pi f t)`.

Along the loop it logs the errors :math:`e_c = c^{ref} - c`, :math:`e_p =
p^{ref} - p`, the disturbances :math:`\eta = \epsilon -
\ddot\epsilon/\omega_n^2`, :math:`\dot\eta`, :math:`\delta` (14), the
Lyapunov function V of (24), its derivative (analytic along the
continuous-time law, and numerical by central differences of the logged
V), and the right-hand side of (25) both as printed and CORRECTED
(ERRATA 7): the cross term of :math:`\dot V` is :math:`2 K e_p d` with
:math:`K = \zeta\gamma\omega_n^4 / D`, :math:`D = (\gamma^2 +
\omega_n^2)^2 - 4\zeta^2\gamma^2\omega_n^2`, so the square completion
:math:`2 K e_p d \le (\omega_n^4/D)(\alpha^2\zeta^2\gamma^2 e_p^2 +
d^2/\alpha^2)` gives a :math:`d^2` coefficient :math:`\omega_n^4 /
(\alpha^2 D)`, 4 times the printed one. With
:math:`d^2 \le 3(2\zeta\gamma\delta)^2 + 3((\gamma^2 + \omega_n^2)
\eta / 2\zeta\gamma)^2 + 3\dot\eta^2`:

.. math::

    \dot V \le -\gamma^2 e_c^2 - \frac{\omega_n^4[(4 - \alpha^2)
    \zeta^2\gamma^2 - \gamma^2 - \omega_n^2]}{D} e_p^2
    + \Big(\frac{\omega_n^2}{4} + \frac{3\omega_n^4(\gamma^2 +
    \omega_n^2)^2}{4\alpha^2\zeta^2\gamma^2 D}\Big)\eta^2
    + \frac{12\omega_n^4\zeta^2\gamma^2}{\alpha^2 D}\delta^2
    + \frac{3\omega_n^4}{\alpha^2 D}\dot\eta^2.

(The :math:`\omega_n^2/4` part of the :math:`\eta^2` coefficient comes
from the :math:`e_c\eta` term and is right as printed; multiplying it by
4 as well would still be a valid, looser bound.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..control.settings import ControllerConfig
from ..control.zmp_controller import IndirectZmpController
from ..exceptions import InvalidConfig
from ..schema import declared_default

TRACKING_MODELS = ("ideal", "lag", "sine")


@dataclass(frozen=True)
class ControllerParams:
    """Gains of the indirect ZMP controller.

    Default: the walking controller's, which are the paper's.

    Attributes:
        gamma: Error-dynamics bandwidth, in [1/s].
        zeta: Damping ratio.
        alpha: Weight of the proof (19), (25).
    """

    gamma: float = declared_default(ControllerConfig, "gamma")
    zeta: float = declared_default(ControllerConfig, "zeta")
    alpha: float = declared_default(ControllerConfig, "alpha")


@dataclass
class PaperLoopLog:
    r"""Time series of a simulated paper loop; (N, 2) arrays are x, y.

    Attributes:
        t: Times, in [s]. Shape (N,).
        c, dc, ddc: Real CoM position [m], velocity [m/s], acceleration
            [m/s^2] (right limits at the ticks).
        p: Real ZMP :math:`c - \ddot c / \omega_n^2`, in [m].
        c_des, dc_des, ddc_des: Desired CoM of the generator (16).
        u, u_raw: Commanded ZMP (18), in [m].
        c_ref, dc_ref, ddc_ref, p_ref: Reference CoM and ZMP.
        e_c, de_c, dde_c: CoM error :math:`c^{ref} - c` and derivatives.
        e_p: ZMP error :math:`p^{ref} - p`, in [m].
        eta, deta: ZMP disturbance :math:`\eta` [m] and :math:`\dot\eta`
            [m/s] of the tracking error.
        delta: Reference residual :math:`\delta` (14), in [m].
        V: Lyapunov function (24) per axis.
        V_dot: :math:`\dot V` along the continuous-time law.
        V_dot_numeric: Central differences of ``V``.
        rhs_corrected: Right-hand side of (25), corrected (ERRATA 7).
        rhs_printed: Right-hand side of (25) as printed.
        omega2: :math:`\omega_n^2`, in [1/s^2].
        params: Controller gains.
        tracking: Tracking-error model.
    """

    t: np.ndarray
    c: np.ndarray
    dc: np.ndarray
    ddc: np.ndarray
    p: np.ndarray
    c_des: np.ndarray
    dc_des: np.ndarray
    ddc_des: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray
    c_ref: np.ndarray
    dc_ref: np.ndarray
    ddc_ref: np.ndarray
    p_ref: np.ndarray
    e_c: np.ndarray
    de_c: np.ndarray
    dde_c: np.ndarray
    e_p: np.ndarray
    eta: np.ndarray
    deta: np.ndarray
    delta: np.ndarray
    V: np.ndarray
    V_dot: np.ndarray
    V_dot_numeric: np.ndarray
    rhs_corrected: np.ndarray
    rhs_printed: np.ndarray
    omega2: float
    params: ControllerParams = field(default_factory=ControllerParams)
    tracking: str = "ideal"


def lyapunov_weight(omega2: float, gamma: float, zeta: float) -> float:
    r"""Weight K of :math:`e_p^2` in V (24).

    :math:`K = \zeta\gamma\omega_n^4 / D`.
    """
    D = (gamma ** 2 + omega2) ** 2 - 4 * zeta ** 2 * gamma ** 2 * omega2
    return zeta * gamma * omega2 ** 2 / D


def lyapunov(e_c: np.ndarray, e_p: np.ndarray, omega2: float,
             gamma: float, zeta: float) -> np.ndarray:
    r"""Lyapunov function (24): :math:`\zeta\gamma e_c^2 + K e_p^2`."""
    K = lyapunov_weight(omega2, gamma, zeta)
    return zeta * gamma * e_c ** 2 + K * e_p ** 2


def dissipation_bound(e_c: np.ndarray, e_p: np.ndarray, eta: np.ndarray,
                      deta: np.ndarray, delta: np.ndarray, omega2: float,
                      gamma: float, zeta: float, alpha: float,
                      corrected: bool = True) -> np.ndarray:
    r"""Right-hand side of the dissipation inequality (25).

    Args:
        e_c: CoM error, in [m].
        e_p: ZMP error, in [m].
        eta: ZMP disturbance, in [m].
        deta: Its derivative, in [m/s].
        delta: Reference residual, in [m].
        omega2: :math:`\omega_n^2`, in [1/s^2].
        gamma: Gain, in [1/s].
        zeta: Damping ratio.
        alpha: Weight of the proof.
        corrected: Use the disturbance coefficients of ERRATA 7 (True)
            or the printed ones (False).

    Returns:
        The bound on :math:`\dot V`, same shape as the inputs.
    """
    w2, g2, z = omega2, gamma ** 2, zeta
    D = (g2 + w2) ** 2 - 4 * z ** 2 * g2 * w2
    c_ep = w2 ** 2 * ((4 - alpha ** 2) * z ** 2 * g2 - g2 - w2) / D
    # the d^2 coefficient: w^4 / (alpha^2 D) corrected (ERRATA 7), a
    # quarter of it printed; d^2 <= 3 (2 z g delta)^2 + 3 ((g^2 + w^2) /
    # (2 z g) eta)^2 + 3 eta'^2 (the paper's Schwarz step)
    f = 1.0 if corrected else 0.25
    k_eta = w2 / 4 + f * 3 * w2 ** 2 * (g2 + w2) ** 2 / (
        4 * alpha ** 2 * z ** 2 * g2 * D)
    k_delta = f * 12 * w2 ** 2 * z ** 2 * g2 / (alpha ** 2 * D)
    k_deta = f * 3 * w2 ** 2 / (alpha ** 2 * D)
    return (-g2 * e_c ** 2 - c_ep * e_p ** 2 + k_eta * eta ** 2
            + k_delta * delta ** 2 + k_deta * deta ** 2)


def _expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series."""
    norm = float(np.abs(M).sum(axis=1).max())
    j = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    A = M / 2.0 ** j
    E = np.eye(len(M))
    term = np.eye(len(M))
    for k in range(1, 20):
        term = term @ A / k
        E = E + term
    for _ in range(j):
        E = E @ E
    return E


def _vec(name: str, v: npt.ArrayLike) -> np.ndarray:
    a = np.broadcast_to(np.asarray(v, dtype=float), (2,)).copy()
    if not np.all(np.isfinite(a)):
        raise InvalidConfig(f"Expected finite {name}, got {a}")
    return a


def simulate_paper_loop(
    reference,
    controller_params: ControllerParams | None = None,
    tracking: str = "ideal",
    *,
    tau: float = 0.015,
    eps_amp: npt.ArrayLike = 0.005,
    eps_freq: float = 1.0,
    c0: npt.ArrayLike = (0.9, 0.9),
    dc0: npt.ArrayLike = (0.0, 0.0),
    c_des0: npt.ArrayLike | None = None,
    dc_des0: npt.ArrayLike | None = None,
    t_end: float = 10.0,
    dt: float,
    check_gain_condition: bool = True,
) -> PaperLoopLog:
    """Simulate the paper's closed loop (Fig. 6) on the simplified model.

    The robot starts at rest (``c0``, ``dc0``); the desired-CoM generator
    starts at the same state unless ``c_des0``/``dc_des0`` are given. The
    paper's "p(0) = 0.9 m" is mapped to c(0) = 0.9 m at rest (ERRATA 9):
    the ZMP of a static CoM is below it.

    Args:
        reference: A :class:`~wbc.planning.com_reference.ComReference` (its
            ``evaluate``, ``zmp`` and ``residual``).
        controller_params: Gains; default gamma 10, zeta 0.707, alpha 1.
        tracking: ``"ideal"``, ``"lag"`` or ``"sine"``.
        tau: Servo lag of ``"lag"``, in [s].
        eps_amp: Amplitude of ``"sine"``'s tracking error, in [m]; scalar
            or (2,).
        eps_freq: Frequency of ``"sine"``'s tracking error, in [Hz].
        c0: Initial real CoM, in [m]. Shape (2,).
        dc0: Initial real CoM velocity, in [m/s]. Shape (2,).
        c_des0: Initial desired CoM, in [m]; default ``c0``.
        dc_des0: Initial desired CoM velocity, in [m/s]; default ``dc0``.
        t_end: Duration, in [s].
        dt: Control period (and log step), in [s].
        check_gain_condition: Passed to the controller.

    Returns:
        The log of the loop.

    Raises:
        InvalidConfig: Unknown tracking model or bad durations.
        InvalidGains: Gains outside (19) (when checked).
    """
    if tracking not in TRACKING_MODELS:
        raise InvalidConfig(
            f"Expected tracking in {TRACKING_MODELS}, got {tracking!r}")
    for name, v in (("t_end", t_end), ("dt", dt), ("tau", tau)):
        if not (math.isfinite(v) and v > 0):
            raise InvalidConfig(f"Expected {name} > 0 s, got {v}")
    prm = controller_params or ControllerParams()
    w2 = float(reference.omega2)
    ctrl = IndirectZmpController(
        w2, prm.gamma, prm.zeta, prm.alpha, dt,
        check_gain_condition=check_gain_condition,
        # the paper's loop: the law (18) unclamped, its generator free
        clamp_to_support=False, anti_windup=False, bound_generator=False)
    n = int(round(t_end / dt)) + 1
    t = np.arange(n) * dt
    c_ref, dc_ref, ddc_ref = reference.evaluate(t)
    p_ref = reference.zmp(t)
    delta = reference.residual(t)
    c0, dc0 = _vec("c0", c0), _vec("dc0", dc0)
    cd0 = c0 if c_des0 is None else _vec("c_des0", c_des0)
    dcd0 = dc0 if dc_des0 is None else _vec("dc_des0", dc_des0)
    ctrl.reset(cd0, dcd0)

    eps = np.zeros((n, 2))
    deps = np.zeros((n, 2))
    ddeps = np.zeros((n, 2))
    dddeps = np.zeros((n, 2))
    if tracking == "sine":
        amp = _vec("eps_amp", eps_amp)
        om = 2 * math.pi * eps_freq
        s, co = np.sin(om * t)[:, None], np.cos(om * t)[:, None]
        eps, deps = amp * s, amp * om * co
        ddeps, dddeps = -amp * om ** 2 * s, -amp * om ** 3 * co
    if tracking == "lag":
        M = np.array([[0.0, 1.0, 0.0], [w2, 0.0, 0.0],
                      [1.0 / tau, 0.0, -1.0 / tau]])
        lag_row = _expm(M * dt)[2]
    c = np.empty((n, 2))
    dc = np.empty((n, 2))
    cd = np.empty((n, 2))
    dcd = np.empty((n, 2))
    ddcd = np.empty((n, 2))
    u = np.empty((n, 2))
    u_raw = np.empty((n, 2))
    c_lag = c0.copy()
    for k in range(n):
        cdk, dcdk = ctrl._c, ctrl._dc
        if tracking == "ideal":
            ck, dck = cdk, dcdk
        elif tracking == "sine":
            ck, dck = cdk + eps[k], dcdk + deps[k]
        else:
            ck = c_lag
            dck = (cdk - ck) / tau
        out = ctrl.step(ck, dck, p_ref[k], c_ref[k], dc_ref[k])
        c[k], dc[k] = ck, dck
        cd[k], dcd[k], ddcd[k] = out.c_des, out.dc_des, out.ddc_des
        u[k], u_raw[k] = out.u, out.u_raw
        if tracking == "lag":
            uk = out.u
            z0, z1, z2 = out.c_des - uk, out.dc_des, ck - uk
            c_lag = uk + lag_row[0] * z0 + lag_row[1] * z1 + lag_row[2] * z2
    if tracking == "ideal":
        ddc = ddcd.copy()
    elif tracking == "sine":
        ddc = ddcd + ddeps
    else:
        ddc = (dcd - dc) / tau
        eps = c - cd
        deps = dc - dcd
        ddeps = ddc - ddcd
        # c''' - c_d''' with the continuous-time law's input rate u'
        # (the held input jumps by u' dt at each tick)
        du = np.gradient(u, dt, axis=0)
        dddeps = (ddcd - ddc) / tau - w2 * (dcd - du)
    eta = eps - ddeps / w2
    deta = deps - dddeps / w2
    p = c - ddc / w2
    e_c, de_c, dde_c = c_ref - c, dc_ref - dc, ddc_ref - ddc
    e_p = p_ref - p
    g, z, a = prm.gamma, prm.zeta, prm.alpha
    K = lyapunov_weight(w2, g, z)
    V = lyapunov(e_c, e_p, w2, g, z)
    de_p = (2 * z * g * dde_c + (g ** 2 + w2) * de_c) / w2 - deta
    V_dot = 2 * z * g * e_c * de_c + 2 * K * e_p * de_p
    V_dot_num = np.gradient(V, dt, axis=0)
    rhs_c = dissipation_bound(e_c, e_p, eta, deta, delta, w2, g, z, a, True)
    rhs_p = dissipation_bound(e_c, e_p, eta, deta, delta, w2, g, z, a,
                              False)
    return PaperLoopLog(
        t=t, c=c, dc=dc, ddc=ddc, p=p, c_des=cd, dc_des=dcd, ddc_des=ddcd,
        u=u, u_raw=u_raw, c_ref=c_ref, dc_ref=dc_ref, ddc_ref=ddc_ref,
        p_ref=p_ref, e_c=e_c, de_c=de_c, dde_c=dde_c, e_p=e_p, eta=eta,
        deta=deta, delta=delta, V=V, V_dot=V_dot, V_dot_numeric=V_dot_num,
        rhs_corrected=rhs_c, rhs_printed=rhs_p, omega2=w2, params=prm,
        tracking=tracking)


def settling_time(t: np.ndarray, err: np.ndarray, tol: float) -> float:
    """First time after which ``|err| < tol`` for good, in [s].

    Args:
        t: Times, in [s]. Shape (N,).
        err: Errors, shape (N,) or (N, k) (the max over columns is used).
        tol: Threshold, same unit as ``err``.

    Returns:
        The settling time, ``inf`` if ``|err|`` is not below ``tol`` at
        the end.
    """
    e = np.abs(np.asarray(err))
    if e.ndim == 2:
        e = e.max(axis=1)
    above = np.nonzero(e >= tol)[0]
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return math.inf
    return float(t[above[-1] + 1])
