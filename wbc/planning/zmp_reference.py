r"""Reference ZMP trajectories: the paper's periodic one and a plan's.

:class:`PeriodicZmpReference` is the paper's eqs. (10)-(11): a staircase
in x (a step of ``B`` every ``T0``) and a square wave of amplitude ``A``
in y. Its period is ``T0`` in x (up to the ramp) and ``2 T0`` in y
(ERRATA 4).

:class:`PlanZmpReference` follows a
:class:`~wbc.planning.footstep_plan.FootstepPlan` as in the paper's Fig. 3:
in single support the ZMP sits at the centre of the stance sole
rectangle; in double support it moves to the centre of the next stance
sole. The initial double support moves it from the
midpoint of both sole centres to the first stance sole, the final one to
the midpoint of the final soles. The move is a C1 "smoothstep"
:math:`s(\tau) = 3\tau^2 - 2\tau^3` of the phase's normalised time by
default (zero ZMP velocity at the phase boundaries, so the CoM jerk is
continuous), or linear with ``interpolation="linear"``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidConfig
from .footstep_plan import OTHER_SIDE, FootstepPlan


def _as_times(t: npt.ArrayLike) -> tuple[np.ndarray, bool]:
    arr = np.asarray(t, dtype=float)
    if arr.ndim > 1:
        raise InvalidConfig(
            f"Expected a time or a 1-D array of times, got shape "
            f"{arr.shape}")
    return np.atleast_1d(arr), arr.ndim == 0


class PeriodicZmpReference:
    r"""The paper's periodic reference ZMP, eqs. (10)-(11).

    :math:`p_x(t) = B \sum_{k \ge 1} 1(t - k T_0)` and
    :math:`p_y(t) = A\,1(t) + 2A \sum_{k \ge 1} (-1)^k 1(t - k T_0)`,
    i.e. :math:`p_x = B \lfloor t / T_0 \rfloor` and
    :math:`p_y = A (-1)^{\lfloor t / T_0 \rfloor}` for t >= 0, and 0 for
    t < 0. Unit steps are right-continuous.

    Args:
        A: Lateral ZMP half swing, in [m].
        B: Step length, in [m].
        T0: Step period, in [s].

    Raises:
        InvalidConfig: Non-positive period or non-finite amplitudes.
    """

    def __init__(self, A: float, B: float, T0: float):
        if not (math.isfinite(T0) and T0 > 0):
            raise InvalidConfig(f"Expected T0 > 0 s, got {T0}")
        if not (math.isfinite(A) and math.isfinite(B)):
            raise InvalidConfig(f"Expected finite A and B, got {A}, {B}")
        self.A, self.B, self.T0 = float(A), float(B), float(T0)

    def jump_times(self, t_end: float) -> np.ndarray:
        """Times of the ZMP jumps in [0, t_end], in [s]."""
        return np.arange(0, math.floor(t_end / self.T0) + 1) * self.T0

    def evaluate(self, t: npt.ArrayLike) -> np.ndarray:
        """Reference ZMP at time(s) ``t``, in [s].

        Returns:
            ZMP in [m], shape (2,) for a scalar time, (N, 2) otherwise.
        """
        ts, scalar = _as_times(t)
        k = np.floor(ts / self.T0)
        out = np.empty((ts.size, 2))
        out[:, 0] = self.B * k
        out[:, 1] = self.A * np.where(k % 2 == 0, 1.0, -1.0)
        out[ts < 0] = 0.0
        return out[0] if scalar else out

    def evaluate_scalar(self, t: float) -> tuple[float, float]:
        """Fast scalar version of :meth:`evaluate`: ``(p_x, p_y)``."""
        if t < 0:
            return 0.0, 0.0
        k = math.floor(t / self.T0)
        return self.B * k, self.A if k % 2 == 0 else -self.A


class PlanZmpReference:
    """Reference ZMP of a footstep plan (paper's Fig. 3).

    Args:
        plan: The footstep plan.
        interpolation: ``"smooth"`` (C1 smoothstep, default) or
            ``"linear"`` move between soles in double support.
        initial_zmp: Where the ZMP starts, in [m], shape (2,): for a robot
            at rest, the ground projection of its real CoM. Default: the
            midpoint of the two sole centres.

    Raises:
        InvalidConfig: Unknown interpolation.
    """

    INTERPOLATIONS = ("smooth", "linear")

    def __init__(self, plan: FootstepPlan, interpolation: str = "smooth",
                 initial_zmp: npt.ArrayLike | None = None):
        if interpolation not in self.INTERPOLATIONS:
            raise InvalidConfig(
                f"Expected interpolation in {self.INTERPOLATIONS}, got "
                f"{interpolation!r}")
        self.plan = plan
        self.interpolation = interpolation
        phases = plan.phases
        # stance sole centre of each single-support phase
        stance_centres: list[np.ndarray] = []
        for ph in phases:
            if ph.kind == "single":
                assert ph.swing_side is not None
                stance = ph.footholds[OTHER_SIDE[ph.swing_side]]
                stance_centres.append(plan.sole_center(stance))
        first = {"left": plan.left, "right": plan.right}
        mid0 = 0.5 * (plan.sole_center(first["left"])
                      + plan.sole_center(first["right"]))
        if initial_zmp is not None:
            p0 = np.asarray(initial_zmp, dtype=float)
            if p0.shape != (2,) or not np.all(np.isfinite(p0)):
                raise InvalidConfig(
                    f"Expected a finite initial_zmp of shape (2,) in [m], "
                    f"got {p0!r}")
            mid0 = p0
        last = phases[-1].footholds
        mid1 = 0.5 * (plan.sole_center(last["left"])
                      + plan.sole_center(last["right"]))
        waypoints = [mid0] + stance_centres + [mid1]
        starts, ends, p_a, p_b = [], [], [], []
        # index of the waypoint the ZMP is at or leaves; a plan that
        # starts with a swing (made online) has its ZMP on the stance foot
        k = 0 if phases[0].kind == "double" else 1
        if k == 1:
            mid0 = stance_centres[0]
        for ph in phases:
            starts.append(ph.t_start)
            ends.append(ph.t_end)
            if ph.kind == "single":
                p_a.append(waypoints[k])
                p_b.append(waypoints[k])
            else:
                p_a.append(waypoints[k])
                k = min(k + 1, len(waypoints) - 1)
                p_b.append(waypoints[k])
        self._t0 = np.array(starts)
        self._t1 = np.array(ends)
        self._pa = np.array(p_a)
        self._pb = np.array(p_b)
        self.start = mid0.copy()
        self.end = mid1.copy()

    def pieces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                              np.ndarray]:
        """The ZMP as pieces along the interpolation.

        Each moves from ``p_a`` to ``p_b`` over ``[t_a, t_b]`` (constant
        when equal).

        Returns:
            ``(t_a, t_b, p_a, p_b)``, shapes (K,), (K,), (K, 2), (K, 2).
        """
        return self._t0, self._t1, self._pa, self._pb

    @property
    def duration(self) -> float:
        """Plan duration, in [s]."""
        return self.plan.duration

    def evaluate(self, t: npt.ArrayLike) -> np.ndarray:
        """Reference ZMP at time(s) ``t`` (clamped to the plan).

        Args:
            t: Time(s), in [s]. Scalar or shape (N,).

        Returns:
            ZMP in the world frame, in [m]. Shape (2,) or (N, 2).
        """
        ts, scalar = _as_times(t)
        i = np.clip(np.searchsorted(self._t0, ts, side="right") - 1, 0,
                    len(self._t0) - 1)
        tau = np.clip((ts - self._t0[i]) / (self._t1[i] - self._t0[i]),
                      0.0, 1.0)
        if self.interpolation == "smooth":
            s = tau * tau * (3.0 - 2.0 * tau)
        else:
            s = tau
        out = self._pa[i] + s[:, None] * (self._pb[i] - self._pa[i])
        return out[0] if scalar else out
