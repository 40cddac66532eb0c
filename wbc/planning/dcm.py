r"""Online CoM reference: the analytic bounded LIPM solution from any state.

A replanned walk needs a CoM reference that starts from the current CoM
state :math:`(c_0, \dot c_0)` at the switch time :math:`t_0` and stays
bounded. With the divergent and convergent components :math:`\xi = c +
\dot c/\omega_n` and :math:`s = c - \dot c/\omega_n`, the LIPM
:math:`c - \ddot c/\omega_n^2 = p` splits into :math:`\dot\xi =
\omega_n(\xi - p)` and :math:`\dot s = -\omega_n(s - p)`. On a piece where
:math:`p` is a cubic polynomial the solutions are closed form,

.. math::

    \xi = p + \frac{\dot p}{\omega_n} + \frac{\ddot p}{\omega_n^2}
    + \frac{\dddot p}{\omega_n^3} + A e^{\omega_n (t - t_b)},\qquad
    s = p - \frac{\dot p}{\omega_n} + \frac{\ddot p}{\omega_n^2}
    - \frac{\dddot p}{\omega_n^3} + B e^{-\omega_n (t - t_a)},

so the bounded solution (:math:`\xi` integrated backward from the plan's
end, after which :math:`p` is held, :math:`s` forward from :math:`s(t_0)`)
costs one pass over the pieces: the *analytic DCM solution* on the horizon
of the plan (a velocity-command walk re-extends that horizon at every
step). The bounded :math:`\xi(t_0)` is fixed by the plan, the current one
by the state; their difference is absorbed by a ZMP correction on the
first ``window`` seconds,

.. math::

    \Delta p(t) = \lambda\,(1 - 3\tau^2 + 2\tau^3),\quad
    \tau = (t - t_0)/W,\qquad
    \lambda = \frac{\xi_0 - \xi^{plan}(t_0)}{g(\omega_n W)},

with :math:`g` the correction's own :math:`\xi(t_0)` for
:math:`\lambda = 1`. The reference is then exact for :math:`p^{ref} +
\Delta p`: the paper's residual (14) is :math:`\delta = -\Delta p`,
:math:`|\delta| \le |\lambda|` on :math:`[t_0, t_0 + W]` and zero after
(up to rounding), and :math:`c, \dot c` equal the given state at
:math:`t_0`. After the plan's end :math:`\xi = p(T)` and :math:`c \to
p(T)` like :math:`e^{-\omega_n (t - T)}`: the walk ends at rest.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidConfig
from .com_reference import ComReference, ComSample, _check_omega2, _times

_SMOOTH = np.array([0.0, 0.0, 3.0, -2.0])  # smoothstep 3 tau^2 - 2 tau^3
_LINEAR = np.array([0.0, 1.0, 0.0, 0.0])
_DECAY = np.array([1.0, 0.0, -3.0, 2.0])  # 1 - smoothstep
_UNIT = np.outer(_DECAY, np.ones(2))


_BINOM = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [1, 2, 1, 0], [1, 3, 3, 1]],
                  dtype=float)
_BINOM_T = _BINOM.T.copy()
_K = np.arange(4.0)
_EXPO = np.clip(_K[None, :] - _K[:, None], 0, None)
_D = np.diag([1.0, 2.0, 3.0], k=1)  # d/dtau on coefficients c_0..c_3
_D_POWERS = (_D, _D @ _D, _D @ _D @ _D)


def _reparametrize(coef: np.ndarray, alpha: float, beta: float
                   ) -> np.ndarray:
    """Cubic ``sum_k c_k u^k`` with ``u = alpha + beta tau``, in tau.

    Args:
        coef: Coefficients ``c_0..c_3``, shape (4, 2).
        alpha: Offset of the affine map.
        beta: Slope of the affine map.

    Returns:
        The coefficients in tau, shape (4, 2).
    """
    # M[j, k] = binom(k, j) alpha^(k - j) beta^j for j <= k
    M = _BINOM_T * np.power(alpha, _EXPO) * np.power(beta, _K)[:, None]
    return M @ coef


def _reparametrize_batch(coef: np.ndarray, alpha: np.ndarray,
                         beta: np.ndarray) -> np.ndarray:
    """:func:`_reparametrize` of pieces (n, 4, 2) with maps (n,), (n,)."""
    M = (_BINOM_T[None] * np.power(alpha[:, None, None], _EXPO[None])
         * np.power(beta[:, None, None], _K[None, :, None]))
    return M @ coef


def _correction_gain(omega: float, window: float) -> float:
    """xi(t0) of the unit correction, the gain g of lambda.

    The correction is ``1 - 3 tau^2 + 2 tau^3`` on ``[t0, t0 + window]``
    (xi = 0 after it).
    """
    X, _ = _component_matrices(window, omega)
    dec = X @ _DECAY
    return float(dec[0] - dec.sum() * math.exp(-omega * window))


def _component_matrices(L: float, omega: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    r"""Maps from ZMP coefficients to :math:`\xi_p, s_p` coefficients.

    For :math:`p(\tau) = \sum c_k \tau^k` on a piece of length ``L``,
    :math:`\xi_p = \sum_n (\omega L)^{-n} d^n p / d\tau^n` (alternating
    signs for :math:`s_p`). Returns two (4, 4) matrices ``X``, ``S`` with
    ``xi_p coefficients = X @ c``.
    """
    r = 1.0 / (omega * L)
    D1, D2, D3 = _D_POWERS
    even = np.eye(4) + (r * r) * D2
    odd = r * D1 + (r * r * r) * D3
    return even + odd, even - odd


class OnlineComPlanner(ComReference):
    r"""Bounded CoM reference of a (replanned) ZMP, from a given state.

    Args:
        zmp_ref: Reference ZMP with ``pieces()`` (e.g. a
            :class:`~wbc.planning.zmp_reference.PlanZmpReference`) and its
            ``interpolation`` (``"smooth"`` or ``"linear"``).
        omega2: :math:`\omega_n^2`, in [1/s^2].
        t0: Switch time, in [s]: the reference starts there.
        c0: CoM position at ``t0``, in [m]. Shape (2,).
        dc0: CoM velocity at ``t0``, in [m/s]. Shape (2,).
        window: Length W of the ZMP correction, in [s].

    Raises:
        InvalidConfig: ``t0`` after the plan's end, a non-positive window
            or omega2, non-finite state.
    """

    def __init__(self, zmp_ref, omega2: float, t0: float,
                 c0: npt.ArrayLike, dc0: npt.ArrayLike,
                 window: float):
        self.zmp_ref = zmp_ref
        self.omega2 = _check_omega2(omega2)
        w = math.sqrt(self.omega2)
        self.omega = w
        c0 = np.asarray(c0, dtype=float)
        dc0 = np.asarray(dc0, dtype=float)
        if c0.shape != (2,) or dc0.shape != (2,) or not (
                np.isfinite(c0).all() and np.isfinite(dc0).all()):
            raise InvalidConfig(
                f"Expected a finite CoM state of shapes (2,), got {c0!r}, "
                f"{dc0!r}")
        if not (math.isfinite(window) and window > 0):
            raise InvalidConfig(f"Expected window > 0 s, got {window}")
        ta, tb, pa, pb = zmp_ref.pieces()
        T = float(tb[-1])
        t0 = float(t0)
        if not (math.isfinite(t0) and ta[0] - 1e-9 <= t0 < T):
            raise InvalidConfig(
                f"Expected a switch time within the plan [{ta[0]:.3f}, "
                f"{T:.3f}) s, got t0 = {t0}")
        self.t0, self.duration = t0, T
        self.window = W = float(window)
        shape = _SMOOTH if zmp_ref.interpolation == "smooth" else _LINEAR
        # the plan's pieces from t0 on, cut at t0 and t0 + W
        cut = t0 + W
        K = len(ta)
        coef = (np.eye(4)[0][None, :, None] * pa[:, None, :]
                + shape[None, :, None] * (pb - pa)[:, None, :])  # (K, 4, 2)
        inner = tb[(tb > t0 + 1e-12) & (np.abs(tb - cut) > 1e-12)]
        edges = np.sort(np.concatenate([[t0, cut], inner]))
        edges = edges[edges <= max(T, cut)]
        x0, x1 = edges[:-1], edges[1:]
        self._t = np.append(x0, x1[-1])
        parent = np.clip(np.searchsorted(tb, x0, side="right"), 0, K - 1)
        a_, b_ = ta[parent], tb[parent]
        span = b_ - a_
        beyond = x0 >= T - 1e-12  # the window outlasts the plan: hold p(T)
        alpha = np.where(beyond, 1.0, (x0 - a_) / span)
        beta = np.where(beyond, 0.0, (x1 - x0) / span)
        P = _reparametrize_batch(coef[parent], alpha, beta)  # (n, 4, 2)
        L = x1 - x0
        w_t = w * self._t
        r = (1.0 / (w * L))[:, None, None]
        D1, D2, D3 = _D_POWERS
        even = np.eye(4) + r * r * D2
        odd = r * D1 + r * r * r * D3
        X, S = even + odd, even - odd  # (n, 4, 4)
        p_end = P[-1].sum(axis=0)  # p at tau = 1 of the last piece
        self.end = p_end
        # decay between edges: G[k, j] = exp(-w (t_j - t_k)), j >= k
        G = np.exp(np.minimum(w_t[:, None] - w_t[None, :], 0.0))
        G = np.triu(G)
        # the correction: one decaying cubic on [t0, t0 + W], per unit
        g = _correction_gain(w, W)
        m = int(np.count_nonzero(x1 <= cut + 1e-12))  # pieces in the window
        dP = np.zeros_like(P)
        dP[:m] = _reparametrize_batch(_UNIT[None].repeat(m, axis=0),
                                      (x0[:m] - t0) / W, L[:m] / W)
        # the plan's own xi(t0), backward from xi(T) = p(T)
        xi_plan0 = self._backward(X @ P, G, p_end)[0]
        xi0 = c0 + dc0 / w
        s0 = c0 - dc0 / w
        #: ZMP correction amplitude lambda per axis, in [m]. (2,).
        self.lam = (xi0 - xi_plan0) / g
        #: Bound on |delta| (14) of this reference, per axis, in [m]. (2,).
        self.delta_max = np.abs(self.lam)
        dP = dP * self.lam
        tot = P + dP
        xi_c = X @ tot
        s_c = S @ tot
        xi_b = self._backward(xi_c, G, p_end)[1:]  # at the right ends
        A = xi_b - xi_c.sum(axis=1)  # xi = xi_p + A exp(w (t - t_b))
        # s forward: s_{k+1} = E_k s_k + (S_k(1) - S_k(0) E_k), i.e.
        # s_k = G[0, k] s_0 + sum_{j < k} G[j + 1, k] b_j
        E = np.exp(-w * L)
        bf = s_c.sum(axis=1) - s_c[:, 0] * E[:, None]
        s_edges = G[0][:, None] * s0 + G[1:].T @ bf  # (n + 1, 2)
        B = s_edges[:-1] - s_c[:, 0]  # s = s_p + B exp(-w (t - t_a))
        self._s_end = s_edges[-1]
        # per piece one (4, 8) table: basis @ table = [xi_p, s_p, p, dp]
        self._table = np.concatenate([xi_c, s_c, P, dP], axis=2)
        self._A, self._B = A, B
        self._edges = self._t.tolist()
        self._starts = self._edges[:-1]
        self._inv_L = (1.0 / L).tolist()
        self._t_end = self._edges[-1]

    @staticmethod
    def _backward(xi_c: np.ndarray, G: np.ndarray, p_end: np.ndarray
                  ) -> np.ndarray:
        """Backward integration of xi from ``xi = p_end`` at the end.

        ``xi_k = c_k(0) + (xi_{k+1} - c_k(1)) E_k`` in closed form with
        the decays ``G``. Returns xi at each edge, ``t0`` first, shape
        (n + 1, 2).
        """
        n = len(xi_c)
        E = np.diagonal(G, 1)
        bk = xi_c[:, 0] - xi_c.sum(axis=1) * E[:, None]  # (n, 2)
        out = np.empty((n + 1, 2))
        out[:n] = G[:n, :n] @ bk + G[:n, n][:, None] * p_end
        out[n] = p_end
        return out

    # ------------------------------------------------------------------
    def _state(self, t: float) -> tuple[np.ndarray, np.ndarray,
                                        np.ndarray, np.ndarray]:
        """xi, s, total ZMP, plan ZMP at one time (closed form)."""
        w = self.omega
        if t >= self._t_end:
            p = self.end
            s = p + (self._s_end - p) * math.exp(-w * (t - self._t_end))
            return p.copy(), s, p, p.copy()  # a sample's arrays are new
        t = max(t, self.t0)
        k = bisect.bisect_right(self._starts, t) - 1
        t_a = self._starts[k]
        tau = (t - t_a) * self._inv_L[k]
        row = np.array([1.0, tau, tau * tau, tau * tau * tau]) @ \
            self._table[k]
        xi = row[0:2] + self._A[k] * math.exp(-w * (self._edges[k + 1] - t))
        s = row[2:4] + self._B[k] * math.exp(-w * (t - t_a))
        p = row[4:6]
        return xi, s, p + row[6:8], p

    def sample(self, t: float) -> ComSample:
        """Reference at one time ``t``, in [s] (closed form)."""
        xi, s, p_tot, p = self._state(t)
        c = 0.5 * (xi + s)
        dc = (0.5 * self.omega) * (xi - s)
        return ComSample(c, dc, self.omega2 * (c - p_tot), p)

    def evaluate(self, t: npt.ArrayLike
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """c, dc, ddc at times ``t``, each shape (N, 2)."""
        rows = [self.sample(float(x)) for x in _times(t)]
        return (np.array([r.c for r in rows]), np.array([r.dc for r in rows]),
                np.array([r.ddc for r in rows]))

    def zmp(self, t: npt.ArrayLike) -> np.ndarray:
        """Reference ZMP of the plan (without the correction). (N, 2)."""
        return np.array([self._state(float(x))[3] for x in _times(t)])

    def correction(self, t: npt.ArrayLike) -> np.ndarray:
        r"""ZMP correction :math:`\Delta p(t) = -\delta(t)`. (N, 2)."""
        out = []
        for x in _times(t):
            _, _, p_tot, p = self._state(float(x))
            out.append(p_tot - p)
        return np.array(out)
