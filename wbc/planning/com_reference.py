r"""CoM references from a reference ZMP (the paper's COG planner).

Three planners share one interface (:class:`ComReference`):

- :class:`ExactComReference`: the paper's exact solution (section III-A),
  sums of :math:`\cosh`. It solves :math:`c - \ddot{c}/\omega_n^2 =
  p^{ref}` from rest but grows like :math:`e^{\omega_n t}`: kept to show
  why it is unusable.
- :class:`FourierComReference`: the paper's bounded approximation
  (12)-(13), a ramp plus ``n`` harmonics. Only even harmonics contribute
  to x and only odd ones to y (ERRATA 4).
- :class:`BoundedComPlanner`: any finite plan (e.g. a
  :class:`~wbc.planning.zmp_reference.PlanZmpReference`), starting and
  stopping at rest over the feet. It is the :math:`n \to \infty` limit
  of the Fourier planner (the bounded solution of the LIPM, a two-sided
  exponential kernel) plus two small ZMP corrections confined to the
  first and last double supports that make the start and the end rest
  states exact.

Every planner gives :meth:`~ComReference.sample` (one time, fast: a
precomputed grid, linearly interpolated; for the 1 kHz loop),
:meth:`~ComReference.evaluate` (vectorised), :meth:`~ComReference.zmp`
(the reference ZMP :math:`p^{ref}`) and :meth:`~ComReference.residual`,
the paper's :math:`\delta = p^{ref} - (c - \ddot{c}/\omega_n^2)` (14).
"""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidConfig
from .zmp_reference import PeriodicZmpReference


class ComSample(NamedTuple):
    """Reference CoM state at one time.

    Attributes:
        c: Horizontal CoM position, in [m]. Shape (2,).
        dc: Horizontal CoM velocity, in [m/s]. Shape (2,).
        ddc: Horizontal CoM acceleration, in [m/s^2]. Shape (2,).
        p_ref: Reference ZMP, in [m]. Shape (2,).
    """

    c: np.ndarray
    dc: np.ndarray
    ddc: np.ndarray
    p_ref: np.ndarray


def _times(t: npt.ArrayLike) -> np.ndarray:
    ts = np.atleast_1d(np.asarray(t, dtype=float))
    if ts.ndim != 1:
        raise InvalidConfig(
            f"Expected a 1-D array of times, got shape {ts.shape}")
    return ts


def _check_omega2(omega2: float) -> float:
    if not (math.isfinite(omega2) and omega2 > 0):
        raise InvalidConfig(f"Expected omega2 > 0 (1/s^2), got {omega2}")
    return float(omega2)


class ComReference:
    r"""Interface of the CoM planners.

    Attributes:
        omega2: :math:`\omega_n^2 = g / c_z`, in [1/s^2].
    """

    omega2: float

    def evaluate(self, t: npt.ArrayLike
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position, velocity, acceleration at times ``t``, in [s].

        Returns:
            ``(c, dc, ddc)`` in [m], [m/s], [m/s^2], each shape (N, 2).
        """
        raise NotImplementedError

    def zmp(self, t: npt.ArrayLike) -> np.ndarray:
        """Reference ZMP :math:`p^{ref}` at times ``t``. Shape (N, 2)."""
        raise NotImplementedError

    def sample(self, t: float) -> ComSample:
        """Reference state at one time ``t``, in [s] (fast).

        Its arrays are new ones, never written again (the control tick
        hands them on without copies).
        """
        raise NotImplementedError

    def residual(self, t: npt.ArrayLike) -> np.ndarray:
        r""":math:`\delta = p^{ref} - (c - \ddot{c} / \omega_n^2)` (14).

        Args:
            t: Times, in [s]. Shape (N,).

        Returns:
            :math:`\delta`, in [m]. Shape (N, 2).
        """
        c, _, ddc = self.evaluate(t)
        return self.zmp(t) - (c - ddc / self.omega2)


class _Grid:
    """Table of ``[c, dc, ddc, p_ref]`` rows on a uniform grid."""

    def __init__(self, t0: float, h: float, table: np.ndarray):
        self.t0, self.h = t0, h
        self.inv_h = 1.0 / h
        self.table = np.ascontiguousarray(table, dtype=float)
        self.last = len(table) - 1

    def row(self, t: float) -> np.ndarray:
        x = (t - self.t0) * self.inv_h
        if x <= 0.0:
            return self.table[0].copy()
        if x >= self.last:
            return self.table[self.last].copy()
        i = int(x)
        a = self.table[i]
        return a + (x - i) * (self.table[i + 1] - a)

    def columns(self, t: np.ndarray) -> np.ndarray:
        grid = self.t0 + self.h * np.arange(self.last + 1)
        return np.stack([np.interp(t, grid, self.table[:, j])
                         for j in range(self.table.shape[1])], axis=1)


class ExactComReference(ComReference):
    r"""The paper's exact CoM solution (section III-A), from rest.

    :math:`c_x = B \sum_{k \ge 1} [1 - \cosh \omega_n (t - k T_0)]
    1(t - k T_0)`, :math:`c_y = A [1 - \cosh \omega_n t] + 2A
    \sum_{k \ge 1} (-1)^k [1 - \cosh \omega_n (t - k T_0)] 1(t - k T_0)`.
    It is unbounded (grows like :math:`e^{\omega_n t}`), so it cannot be
    tracked; kept to show why. :meth:`sample` evaluates the closed form
    (no grid: the values explode).

    Args:
        A: Lateral ZMP half swing, in [m].
        B: Step length, in [m].
        T0: Step period, in [s].
        omega2: :math:`\omega_n^2`, in [1/s^2].
    """

    def __init__(self, A: float, B: float, T0: float, omega2: float):
        self.zmp_ref = PeriodicZmpReference(A, B, T0)
        self.A, self.B, self.T0 = self.zmp_ref.A, self.zmp_ref.B, T0
        self.omega2 = _check_omega2(omega2)
        self.omega = math.sqrt(self.omega2)

    def evaluate(self, t: npt.ArrayLike
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closed-form c, dc, ddc, each shape (N, 2); zero for t < 0."""
        ts = _times(t)
        w = self.omega
        c = np.zeros((ts.size, 2))
        dc = np.zeros((ts.size, 2))
        ddc = np.zeros((ts.size, 2))
        kmax = int(max(0.0, math.floor(ts.max() / self.T0)))
        for k in range(0, kmax + 1):
            s = ts - k * self.T0
            on = s >= 0
            ch, sh = np.cosh(w * s[on]), np.sinh(w * s[on])
            if k >= 1:  # x: B * 1(t - k T0) for k >= 1
                c[on, 0] += self.B * (1.0 - ch)
                dc[on, 0] += -self.B * w * sh
                ddc[on, 0] += -self.B * w * w * ch
            ay = self.A if k == 0 else 2.0 * self.A * (-1.0) ** k
            c[on, 1] += ay * (1.0 - ch)
            dc[on, 1] += -ay * w * sh
            ddc[on, 1] += -ay * w * w * ch
        return c, dc, ddc

    def zmp(self, t: npt.ArrayLike) -> np.ndarray:
        """Reference ZMP (10)-(11), shape (N, 2)."""
        return self.zmp_ref.evaluate(_times(t))

    def sample(self, t: float) -> ComSample:
        """Closed form at one time (not real-time safe for large t)."""
        c, dc, ddc = self.evaluate([t])
        return ComSample(c[0], dc[0], ddc[0], self.zmp_ref.evaluate(t))


class FourierComReference(ComReference):
    r"""The paper's Fourier CoM reference, eqs. (12)-(13), truncated at n.

    .. math::

        c_x = \frac{B}{T_0}(t - \frac{T_0}{2}) + \sum_{k=1}^{n}
        b^x_k \sin\frac{k \pi t}{T_0},\quad
        b^x_k = \frac{B T_0^2 \omega_n^2 (1 + \cos k\pi)}
        {k \pi (T_0^2 \omega_n^2 + k^2 \pi^2)}

        c_y = \sum_{k=1}^{n} b^y_k \sin\frac{k \pi t}{T_0},\quad
        b^y_k = \frac{2 A T_0^2 \omega_n^2 (1 - \cos k\pi)}
        {k \pi (T_0^2 \omega_n^2 + k^2 \pi^2)}

    so only even k enter x and odd k enter y (ERRATA 4); the periodic
    part of x has period T0, y has period 2 T0 with
    :math:`c_y(t + T_0) = -c_y(t)`. The corresponding ZMP
    :math:`c - \ddot{c}/\omega_n^2` is the truncated Fourier series of
    the staircase / square wave: it converges to :math:`p^{ref}` in RMS
    and away from the jumps, but at each jump it takes the mid-value, so
    :math:`\sup|\delta|` stays at half the jump (B/2 in x, A in y) for
    every n (Gibbs, ERRATA 5). Valid for t >= 0.

    Args:
        A: Lateral ZMP half swing, in [m].
        B: Step length, in [m].
        T0: Step period, in [s].
        omega2: :math:`\omega_n^2`, in [1/s^2].
        n: Highest harmonic kept (the paper's n, e.g. 12).
        dt: Grid step of :meth:`sample`, in [s].

    Raises:
        InvalidConfig: n < 1, non-positive omega2, T0 or dt.
    """

    def __init__(self, A: float, B: float, T0: float, omega2: float,
                 n: int, dt: float):
        self.zmp_ref = PeriodicZmpReference(A, B, T0)
        self.A, self.B, self.T0 = self.zmp_ref.A, self.zmp_ref.B, float(T0)
        self.omega2 = _check_omega2(omega2)
        if int(n) != n or n < 1:
            raise InvalidConfig(f"Expected an integer n >= 1, got {n}")
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidConfig(f"Expected dt > 0 s, got {dt}")
        self.n = int(n)
        k = np.arange(1, self.n + 1)
        sign = np.where(k % 2 == 0, 1.0, -1.0)  # cos(k pi), exactly
        w2T2 = self.omega2 * self.T0 ** 2
        denom = k * np.pi * (w2T2 + (k * np.pi) ** 2)
        #: Coefficients b_k of x, k = 1..n. Shape (n,).
        self.b_x = self.B * w2T2 * (1.0 + sign) / denom
        #: Coefficients b_k of y, k = 1..n. Shape (n,).
        self.b_y = 2.0 * self.A * w2T2 * (1.0 - sign) / denom
        self._k = k
        self._kw = k * np.pi / self.T0
        # grid of the 2 T0-periodic parts, for sample()
        m = max(2, int(math.ceil(2.0 * self.T0 / dt)))
        self._period = 2.0 * self.T0
        tg = np.linspace(0.0, self._period, m + 1)
        c, dc, ddc = self._periodic(tg)
        self._grid = _Grid(0.0, self._period / m, np.hstack([c, dc, ddc]))

    def _periodic(self, ts: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ph = np.outer(ts, self._kw)
        s, co = np.sin(ph), np.cos(ph)
        b = np.stack([self.b_x, self.b_y], axis=1)  # (n, 2)
        c = s @ b
        dc = co @ (b * self._kw[:, None])
        ddc = -s @ (b * self._kw[:, None] ** 2)
        return c, dc, ddc

    def evaluate(self, t: npt.ArrayLike
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closed-form c, dc, ddc (12)-(13), each shape (N, 2)."""
        ts = _times(t)
        c, dc, ddc = self._periodic(ts)
        c[:, 0] += self.B / self.T0 * (ts - self.T0 / 2)
        dc[:, 0] += self.B / self.T0
        return c, dc, ddc

    def zmp(self, t: npt.ArrayLike) -> np.ndarray:
        """Reference ZMP (10)-(11), shape (N, 2)."""
        return self.zmp_ref.evaluate(_times(t))

    def sample(self, t: float) -> ComSample:
        """Reference at one time: periodic grid plus the exact ramp."""
        tau = t % self._period
        row = self._grid.row(tau)
        out = np.empty(8)
        out[:6] = row
        out[0] += self.B / self.T0 * (t - 0.5 * self.T0)
        out[2] += self.B / self.T0
        out[6], out[7] = self.zmp_ref.evaluate_scalar(t)
        return ComSample(out[0:2], out[2:4], out[4:6], out[6:8])


class BoundedComPlanner(ComReference):
    r"""Bounded CoM reference of a finite ZMP plan, from rest to rest.

    Method (exact on a grid of step ``h`` <= ``dt``, ZMP piecewise linear
    between nodes). With the divergent and convergent components
    :math:`\xi = c + \dot{c}/\omega_n` and :math:`s = c -
    \dot{c}/\omega_n`, the LIPM :math:`c - \ddot{c}/\omega_n^2 = p`
    splits into :math:`\dot{\xi} = \omega_n(\xi - p)` (integrated
    backward from :math:`\xi(T) = p(T)`, the bounded two-sided
    exponential-kernel solution that the Fourier planner tends to as
    :math:`n \to \infty`) and :math:`\dot{s} = -\omega_n(s - p)`
    (forward from :math:`s(0) = p(0)`). Rest at both ends needs
    :math:`\xi(0) = p(0)` and :math:`s(T) = p(T)`: two conditions per axis
    that a given :math:`p^{ref}` does not meet in general (to start moving,
    the ZMP must first go the other way). The planner therefore tracks
    :math:`p = p^{ref} + \Delta p` with

    .. math::

        \Delta p(t) = \lambda_0 \rho_0(t) \omega_n e^{-\omega_n t}
        + \lambda_T \rho_T(t) \omega_n e^{-\omega_n (T - t)},

    :math:`\rho_0 = \sin^2(\pi t / W_0)` on the first ``start_window``
    :math:`W_0` (the initial double support), :math:`\rho_T` likewise on
    the last ``end_window``: the minimum of :math:`\int \Delta p^2 / \rho`
    meeting both conditions; :math:`\lambda_0, \lambda_T` solve a 2x2
    linear system per axis. Hence the residual :math:`\delta = p^{ref} -
    (c - \ddot{c}/\omega_n^2) = -\Delta p` exactly at the nodes: zero
    outside the two windows (up to the linear interpolation of
    :meth:`sample`, below :math:`h^2/8 \max|\ddot{p}^{ref}|`), and inside
    the first window :math:`|\delta| \le |\lambda_0| \max_t \rho_0
    \omega_n e^{-\omega_n t}` with :math:`\lambda_0 \approx r_0 / G_0`,
    :math:`r_0 = p^{ref}(0) - \int_0^\infty \omega_n e^{-\omega_n t}
    p^{ref}(t) dt`, :math:`G_0 = \int \rho_0 \omega_n^2 e^{-2\omega_n t}
    dt` (similarly at the end). ``delta_max`` holds the measured bound.

    Args:
        zmp_ref: Reference ZMP with ``evaluate(t) -> (N, 2)`` (e.g. a
            :class:`~wbc.planning.zmp_reference.PlanZmpReference`); held
            constant before 0 and after ``duration``.
        omega2: :math:`\omega_n^2`, in [1/s^2].
        duration: Plan duration T, in [s]; default ``zmp_ref.duration``.
        dt: Largest grid step, in [s].
        start_window: Length of the start correction, in [s]; default the
            plan's initial double support (1 s without a plan).
        end_window: Length of the end correction, in [s]; default the
            plan's final double support (1 s without a plan).

    Raises:
        InvalidConfig: Non-positive durations or windows.
    """

    def __init__(self, zmp_ref, omega2: float, duration: float | None,
                 dt: float, *, start_window: float | None = None,
                 end_window: float | None = None):
        self.zmp_ref = zmp_ref
        self.omega2 = _check_omega2(omega2)
        w = math.sqrt(self.omega2)
        self.omega = w
        if duration is None:
            duration = float(zmp_ref.duration)
        plan = getattr(zmp_ref, "plan", None)
        if start_window is None:
            start_window = (plan.initial_double_support if plan is not None
                            else 1.0)
        if end_window is None:
            end_window = (plan.final_double_support if plan is not None
                          else 1.0)
        for name, v in (("duration", duration), ("dt", dt),
                        ("start_window", start_window),
                        ("end_window", end_window)):
            if not (math.isfinite(v) and v > 0):
                raise InvalidConfig(f"Expected {name} > 0 s, got {v}")
        T = float(duration)
        self.duration = T
        self.start_window = min(float(start_window), T)
        self.end_window = min(float(end_window), T)
        n = max(1, int(math.ceil(T / dt)))
        h = T / n
        tg = np.linspace(0.0, T, n + 1)
        self.t_grid = tg
        p = np.asarray(zmp_ref.evaluate(tg), dtype=float)
        p0, pT = p[0].copy(), p[-1].copy()
        phi = np.zeros((n + 1, 2))
        phi[:, 0] = self._rho(tg, self.start_window) * w * np.exp(-w * tg)
        phi[:, 1] = self._rho(T - tg, self.end_window) * w * np.exp(
            -w * (T - tg))
        cols = np.hstack([p, phi])  # (n + 1, 4)
        a = w * h
        E = math.exp(-a)
        w1 = (1.0 - E) / a - E
        w0 = (1.0 - E) - w1
        xi = np.empty_like(cols)
        s = np.empty_like(cols)
        xi[n] = [pT[0], pT[1], 0.0, 0.0]
        for k in range(n - 1, -1, -1):
            xi[k] = E * xi[k + 1] + w0 * cols[k] + w1 * cols[k + 1]
        s[0] = [p0[0], p0[1], 0.0, 0.0]
        for k in range(n):
            s[k + 1] = E * s[k] + w1 * cols[k] + w0 * cols[k + 1]
        M = np.array([[xi[0, 2], xi[0, 3]], [s[n, 2], s[n, 3]]])
        lam = np.linalg.solve(
            M, np.array([p0 - xi[0, :2], pT - s[n, :2]]))  # (2, 2)
        #: Correction weights, rows (lambda_0, lambda_T), columns x, y.
        self.lambdas = lam
        xi_t = xi[:, :2] + xi[:, 2:3] * lam[0] + xi[:, 3:4] * lam[1]
        s_t = s[:, :2] + s[:, 2:3] * lam[0] + s[:, 3:4] * lam[1]
        self._dp = phi[:, 0:1] * lam[0] + phi[:, 1:2] * lam[1]
        c = 0.5 * (xi_t + s_t)
        dc = 0.5 * w * (xi_t - s_t)
        ddc = self.omega2 * (c - (p + self._dp))
        self.start = p0
        self.end = pT
        #: Largest measured |delta| at the nodes, per axis, in [m]. (2,).
        self.delta_max = np.abs(self._dp).max(axis=0)
        self._grid = _Grid(0.0, h, np.hstack([c, dc, ddc, p]))

    @staticmethod
    def _rho(s: np.ndarray, width: float) -> np.ndarray:
        return np.where((s >= 0) & (s <= width),
                        np.sin(np.pi * np.clip(s, 0, width) / width) ** 2,
                        0.0)

    def correction(self, t: npt.ArrayLike) -> np.ndarray:
        r"""ZMP correction :math:`\Delta p(t) = -\delta(t)`. Shape (N, 2)."""
        ts = _times(t)
        w, T = self.omega, self.duration
        lam = self.lambdas
        f0 = self._rho(ts, self.start_window) * w * np.exp(-w * ts)
        fT = self._rho(T - ts, self.end_window) * w * np.exp(-w * (T - ts))
        return f0[:, None] * lam[0] + fT[:, None] * lam[1]

    def evaluate(self, t: npt.ArrayLike
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """c, dc, ddc interpolated on the grid, each shape (N, 2).

        Clamped outside [0, duration]: at rest at the start and end.
        """
        cols = self._grid.columns(_times(t))
        return cols[:, 0:2], cols[:, 2:4], cols[:, 4:6]

    def zmp(self, t: npt.ArrayLike) -> np.ndarray:
        """Reference ZMP of the plan (without the correction). (N, 2)."""
        ts = np.clip(_times(t), 0.0, self.duration)
        return np.asarray(self.zmp_ref.evaluate(ts), dtype=float)

    def sample(self, t: float) -> ComSample:
        """Reference at one time: one grid row, linearly interpolated."""
        r = self._grid.row(t)
        return ComSample(r[0:2], r[2:4], r[4:6], r[6:8])


def support_level(left, right) -> float:
    """Support level of two footholds: their mean height, in [m]."""
    return 0.5 * (left.z + right.z)


class ComHeightReference:
    r"""CoM height reference on terrain: it follows the footholds.

    The support level :math:`L` of a double-support phase is the mean
    height of its two sole-frame origins. During each step the level
    moves from the previous double support's to the next one's by a
    min-jerk (quintic) profile, zero velocity and acceleration at both
    ends: a step down lowers it while the foot swings (lift-off to
    touchdown: the stance leg bends as the swing leg reaches down), a
    step up raises it from mid-swing to the end of the double support
    after it (mostly with both feet down). The height target is

    .. math:: z^{ref}(t) = h - d\,s_0(t) + L(t)

    with :math:`h` the CoM height above the support level at rest and
    :math:`d` a lowering (a deeper crouch on terrain) reached by a
    min-jerk :math:`s_0` from 0 to 1 over ``crouch = (t0, T)``. The
    height above the support level, :math:`h - d`, is constant while
    walking: the LIPM's :math:`\omega_n^2 = g / (h - d)` is kept constant
    and the CoM's vertical motion enters the residual :math:`\delta`.

    A step down also dips the CoM: by :math:`k (L_{new} - z_{low})`, with
    :math:`z_{low}` the lower sole after the step and :math:`k` =
    ``step_down_dip``, reached by a min-jerk over the swing (at
    touchdown the level is the lower sole's, for k = 1: the reaching leg
    is not stretched) and undone by one over the double support after
    it (the trailing ankle, on the higher tread, is not bent to its
    limit when the next swing starts).

    Args:
        plan: The footstep plan (a replan's too: levels are absolute).
        height: CoM height above the support level at rest, in [m].
        lowering: Crouch while walking, in [m] (>= 0).
        crouch: ``(t0, T)``: start and duration of the crouch, in [s].
        step_down_dip: k, the dip of a step down as a fraction of the
            support level's height above the lower sole (>= 0).
    """

    def __init__(self, plan, height: float, lowering: float,
                 crouch: tuple[float, float], step_down_dip: float):
        self.height = float(height)
        self.lowering = float(lowering)
        self.step_down_dip = float(step_down_dip)
        self.crouch = (float(crouch[0]), max(float(crouch[1]), 1e-3))
        level = support_level(plan.left, plan.right)
        self._level0 = level
        starts, ends, froms, tos = [], [], [], []
        self._dips: list[tuple[float, float, float, float]] = []
        swing = None
        for ph in plan.phases:
            if ph.kind == "single":
                swing = ph
            elif ph.step_index is not None and swing is not None:
                f = ph.footholds
                new = support_level(f["left"], f["right"])
                if new < level:  # down: while the foot swings down
                    a, b = swing.t_start, swing.t_end
                    depth = self.step_down_dip * (
                        new - min(f["left"].z, f["right"].z))
                    if depth > 0.0:
                        self._dips.append((a, b, ph.t_end, depth))
                else:  # up: from mid-swing to the end of the support
                    a, b = 0.5 * (swing.t_start + swing.t_end), ph.t_end
                starts.append(a)
                ends.append(b)
                froms.append(level)
                tos.append(new)
                level = new
        self._dip_starts = [d[0] for d in self._dips]
        self._starts = np.array(starts, float)
        self._ends = np.array(ends, float)
        self._from = np.array(froms, float)
        self._to = np.array(tos, float)

    @property
    def walking_height(self) -> float:
        """CoM height above the support level while walking, in [m]."""
        return self.height - self.lowering

    def at(self, t: float) -> tuple[float, float, float]:
        """Height, vertical velocity and acceleration at ``t`` [s].

        Returns:
            ``(z, dz, ddz)`` in [m], [m/s], [m/s^2].
        """
        z, dz, ddz = self.height, 0.0, 0.0
        if self.lowering > 0.0:
            t0, T = self.crouch
            p, dp, ddp = _min_jerk((t - t0) / T)
            z -= self.lowering * p
            dz -= self.lowering * dp / T
            ddz -= self.lowering * ddp / T ** 2
        # the dips follow one another (a swing and its double support)
        j = bisect.bisect_right(self._dip_starts, t) - 1
        if j >= 0 and t < self._dips[j][2]:
            a, m, b, depth = self._dips[j]
            if t <= m:
                p, dp, ddp = _min_jerk((t - a) / (m - a))
                T = m - a
            else:
                p, dp, ddp = _min_jerk((t - m) / (b - m))
                p, dp, ddp, T = 1.0 - p, -dp, -ddp, b - m
            z -= depth * p
            dz -= depth * dp / T
            ddz -= depth * ddp / T ** 2
        k = int(np.searchsorted(self._starts, t, side="right")) - 1
        if k < 0:
            return z + self._level0, dz, ddz
        a, b = self._starts[k], self._ends[k]
        l0, l1 = float(self._from[k]), float(self._to[k])
        if t >= b or l1 == l0:
            return z + l1, dz, ddz
        T = b - a
        p, dp, ddp = _min_jerk((t - a) / T)
        return (z + l0 + p * (l1 - l0), dz + dp / T * (l1 - l0),
                ddz + ddp / T ** 2 * (l1 - l0))


def _min_jerk(s: float) -> tuple[float, float, float]:
    """Quintic 0 -> 1 over s in [0, 1], held outside; derivatives in s."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    return (10 * s**3 - 15 * s**4 + 6 * s**5,
            30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)
