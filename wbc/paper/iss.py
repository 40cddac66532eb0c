r"""The ISS bound of the COG error: a stable filter driven by a disturbance.

With the law (18), the COG error of any robot, whole body included, obeys
(ERRATA 6, Remark 1)

.. math::

    \ddot e_c + 2\zeta\gamma\dot e_c + \gamma^2 e_c = w, \qquad
    w = \omega_n^2 (c - \ddot c/\omega_n^2 - u_{raw} + \delta),

:math:`u_{raw}` the ZMP of (18) before any clamp and :math:`\delta` the
reference residual (14): the disturbance :math:`w` [m/s^2] is how far the
real CoM acceleration is from the one the LIPM would have under the
commanded ZMP (the paper's :math:`\omega_n^2\eta` in its model (17)). So
:math:`e_c = \phi + g * w`: the free response :math:`\phi` of the initial
error plus the convolution with the impulse response g of
:math:`1/(s^2 + 2\zeta\gamma s + \gamma^2)`, and

.. math::

    |e_c(t)| \le |\phi(t)| + \|g\|_1 \sup_{flow} |w|
        + \Gamma_T \max_j \sup_{\sigma \in W_j} |\int_{s_j}^\sigma w|

where the contacts switch (touchdowns carry an impulse, so :math:`w` has
Dirac-like peaks whose sup grows as the sampling period shrinks, but
whose integral does not): windows :math:`W_j = [s_j, s_j + L]` around
each contact event, at least T apart (the dwell time), are counted by
the largest running integral of w inside them (a change of COG error
rate, in [m/s]), the rest ("flow") by its sup. :math:`\|g\|_1` is
:func:`l1_gain`, :math:`\Gamma_T` :func:`impact_gain`. Derivation and
assumptions: ``docs/paper.md``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..exceptions import InvalidConfig


def _check(gamma: float, zeta: float) -> None:
    if not (math.isfinite(gamma) and gamma > 0 and math.isfinite(zeta)
            and zeta > 0):
        raise InvalidConfig(
            f"Expected gamma > 0 [1/s] and zeta > 0, got {gamma}, {zeta}")


def _critical(zeta: float) -> bool:
    return abs(zeta - 1.0) < 1e-9


def impulse_response(tau: np.ndarray, gamma: float,
                     zeta: float) -> np.ndarray:
    r"""The impulse response g of :math:`1/(s^2 + 2\zeta\gamma s + \gamma^2)`.

    In [s] (the response to a unit impulse of w [m/s], in [m]).

    Args:
        tau: Times since the impulse, >= 0, in [s].
        gamma: Gain of (18), in [1/s].
        zeta: Damping ratio of (18).
    """
    _check(gamma, zeta)
    tau = np.asarray(tau, dtype=float)
    if _critical(zeta):
        return tau * np.exp(-gamma * tau)
    if zeta < 1.0:
        wd = gamma * math.sqrt(1.0 - zeta ** 2)
        return np.exp(-zeta * gamma * tau) * np.sin(wd * tau) / wd
    r = gamma * math.sqrt(zeta ** 2 - 1.0)
    r1, r2 = -zeta * gamma + r, -zeta * gamma - r
    return (np.exp(r1 * tau) - np.exp(r2 * tau)) / (r1 - r2)


def impulse_response_rate(tau: np.ndarray, gamma: float,
                          zeta: float) -> np.ndarray:
    """The time derivative g' of :func:`impulse_response` (g'(0) = 1)."""
    _check(gamma, zeta)
    tau = np.asarray(tau, dtype=float)
    if _critical(zeta):
        return (1.0 - gamma * tau) * np.exp(-gamma * tau)
    if zeta < 1.0:
        wd = gamma * math.sqrt(1.0 - zeta ** 2)
        return np.exp(-zeta * gamma * tau) * (
            np.cos(wd * tau) - zeta * gamma / wd * np.sin(wd * tau))
    r = gamma * math.sqrt(zeta ** 2 - 1.0)
    r1, r2 = -zeta * gamma + r, -zeta * gamma - r
    return (r1 * np.exp(r1 * tau) - r2 * np.exp(r2 * tau)) / (r1 - r2)


def free_response(e0: np.ndarray, de0: np.ndarray, tau: np.ndarray,
                  gamma: float, zeta: float) -> np.ndarray:
    r"""e_c(tau) of the unforced error dynamics from (e0, de0).

    Args:
        e0: Initial error, in [m]. Shape (k,).
        de0: Initial error rate, in [m/s]. Shape (k,).
        tau: Times since the start, >= 0, in [s]. Shape (N,).
        gamma: Gain of (18), in [1/s].
        zeta: Damping ratio of (18).

    Returns:
        The error, in [m]. Shape (N, k).
    """
    _check(gamma, zeta)
    tau = np.asarray(tau, dtype=float)[:, None]
    e0 = np.asarray(e0, dtype=float)[None, :]
    de0 = np.asarray(de0, dtype=float)[None, :]
    if _critical(zeta):
        return np.exp(-gamma * tau) * (e0 + (de0 + gamma * e0) * tau)
    if zeta < 1.0:
        wd = gamma * math.sqrt(1.0 - zeta ** 2)
        return np.exp(-zeta * gamma * tau) * (
            e0 * np.cos(wd * tau)
            + (de0 + zeta * gamma * e0) / wd * np.sin(wd * tau))
    r = gamma * math.sqrt(zeta ** 2 - 1.0)
    r1, r2 = -zeta * gamma + r, -zeta * gamma - r
    a = (de0 - r2 * e0) / (r1 - r2)
    return a * np.exp(r1 * tau) + (e0 - a) * np.exp(r2 * tau)


def l1_gain(gamma: float, zeta: float) -> float:
    r""":math:`\|g\|_1 = \int_0^\infty |g|`, in [s^2]: the peak-to-peak gain.

    :math:`1/\gamma^2` for :math:`\zeta \ge 1` (g >= 0); for
    :math:`\zeta < 1` the lobes of g form a geometric series of ratio
    :math:`q = e^{-\pi\zeta/\sqrt{1 - \zeta^2}}`:
    :math:`(1 + q) / ((1 - q)\gamma^2) = \coth(\pi\zeta / (2\sqrt{1 -
    \zeta^2})) / \gamma^2`.
    """
    _check(gamma, zeta)
    if zeta >= 1.0 or _critical(zeta):
        return 1.0 / gamma ** 2
    q = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta ** 2))
    return (1.0 + q) / ((1.0 - q) * gamma ** 2)


def impact_gain(dwell: float, window: float, gamma: float,
                zeta: float) -> float:
    r"""The impact gain :math:`\Gamma_T` of a train of windows, in [s].

    :math:`\Gamma_T = \sum_{k \ge 0} \bar g(\tau_k) + L \bar g'(\tau_k)`,
    :math:`\tau_k = \max(0, kT - L)`, bars the sups beyond. The most a
    train of windows of length L, starting at least T apart, can add to
    :math:`|e_c|` at any time, per unit of the largest running integral
    :math:`P(\sigma) = \int_{s_j}^\sigma w` inside a window. By parts,
    :math:`|\int_{W_j} g(t - \sigma) w(\sigma) d\sigma| \le \sup|P|
    (|g(t - e_j)| + L \sup_{W_j}|g'(t - \sigma)|)` (:math:`e_j` the
    window's end), so a window whose w oscillates from tick to tick costs
    its net effect, not the sum of its peaks.

    Args:
        dwell: T, in [s] (``inf``: a single window).
        window: L, in [s].
        gamma: Gain of (18), in [1/s].
        zeta: Damping ratio of (18).
    """
    _check(gamma, zeta)
    decay = zeta * gamma if zeta < 1.0 else \
        gamma * (zeta - math.sqrt(max(zeta ** 2 - 1.0, 0.0)))
    horizon = 40.0 / decay  # |g| below e^-40 of its peak beyond
    sigma = np.linspace(0.0, horizon, 200_001)
    g = np.abs(impulse_response(sigma, gamma, zeta))
    dg = np.abs(impulse_response_rate(sigma, gamma, zeta))
    # sups over sigma' >= sigma, of |g| + L |g'|
    g_bar = np.maximum.accumulate(g[::-1])[::-1] + \
        window * np.maximum.accumulate(dg[::-1])[::-1]

    def at(tau: float) -> float:
        k = min(int(np.searchsorted(sigma, tau, side="right")) - 1,
                len(sigma) - 1)
        return float(g_bar[max(k, 0)])

    if not math.isfinite(dwell):
        return at(0.0)
    if not dwell > 0:
        raise InvalidConfig(f"Expected a dwell time > 0 s, got {dwell}")
    total, k = 0.0, 0
    while True:
        tau = max(0.0, k * dwell - window)
        if tau > horizon:
            return total
        total += at(tau)
        k += 1


def disturbance(t: np.ndarray, e_c: np.ndarray, de_c: np.ndarray,
                gamma: float, zeta: float) -> np.ndarray:
    r"""The disturbance w of the error dynamics from a run, in [m/s^2].

    :math:`w_k = (\dot e_{k+1} - \dot e_k)/h_k + 2\zeta\gamma\dot e_k +
    \gamma^2 e_k`: the forward difference of the error rate, so that the
    sum of :math:`w h` over a window is the rate's change (an impact's
    integral does not depend on the sampling). The last tick repeats the
    one before.

    Args:
        t: Tick times, in [s]. Shape (N,), N >= 2.
        e_c: COG error, in [m]. Shape (N, k).
        de_c: Its rate, in [m/s]. Shape (N, k).
        gamma: Gain of (18), in [1/s].
        zeta: Damping ratio of (18).
    """
    h = np.diff(t)[:, None]
    w = np.empty_like(e_c, dtype=float)
    w[:-1] = np.diff(de_c, axis=0) / h + 2 * zeta * gamma * de_c[:-1] + \
        gamma ** 2 * e_c[:-1]
    w[-1] = w[-2]
    return w


class Windows(NamedTuple):
    """Impact windows of an interval, merged where they overlap.

    Attributes:
        starts: First tick of each window. Shape (M,).
        ends: One past the last tick of each window. Shape (M,).
        mask: Ticks inside a window. Shape (N,).
        dwell: Shortest time between two window starts, in [s]
            (``inf`` for fewer than two windows).
        length: Longest window, in [s] (of the start times to the last
            tick's time plus one period).
    """

    starts: np.ndarray
    ends: np.ndarray
    mask: np.ndarray
    dwell: float
    length: float


def impact_windows(t: np.ndarray, events: np.ndarray, before: float,
                   after: float) -> Windows:
    """Windows ``[t_e - before, t_e + after)`` of the event ticks, merged.

    Args:
        t: Tick times of the interval, in [s]. Shape (N,).
        events: Tick indices of the contact events (the interval's first
            tick included by the caller when it is one).
        before: Time counted before each event, in [s].
        after: Time counted after it, in [s].
    """
    n = len(t)
    spans: list[list[int]] = []
    for k in sorted(set(int(e) for e in events)):
        a = int(np.searchsorted(t, t[k] - before - 1e-12))
        b = int(np.searchsorted(t, t[k] + after - 1e-12))
        b = max(b, k + 1)
        if spans and a <= spans[-1][1]:
            spans[-1][1] = max(spans[-1][1], b)
        else:
            spans.append([a, b])
    mask = np.zeros(n, bool)
    for a, b in spans:
        mask[a:b] = True
    starts = np.array([a for a, _ in spans], dtype=int)
    ends = np.array([b for _, b in spans], dtype=int)
    dt = float(np.median(np.diff(t))) if n > 1 else 0.0
    dwell = float(np.min(np.diff(t[starts]))) if len(starts) > 1 \
        else math.inf
    length = max((t[b - 1] - t[a] + dt for a, b in spans), default=0.0)
    return Windows(starts, ends, mask, dwell, float(length))
