r"""The paper's indirect ZMP controller (section IV, eqs. (16)-(19)).

Per horizontal axis, the control input (a ZMP) is

.. math::

    u = p^{ref} - \frac{1}{\omega_n^2}\left[2\zeta\gamma\dot{e}_c
    + (\gamma^2 + \omega_n^2) e_c\right],\qquad e_c = c^{ref} - c

(18), with :math:`c` the REAL CoM, and it drives the desired CoM generator
:math:`\ddot{c}^d = \omega_n^2 (c^d - u)` (16), whose state and
acceleration are what a whole-body controller then tracks. For an ideal
robot (:math:`c = c^d`) the CoM error obeys :math:`\ddot{e}_c + 2\zeta
\gamma \dot{e}_c + \gamma^2 e_c = \omega_n^2 (\delta + \eta)` (Remark 1
with the sign of ERRATA 6).

Gain condition (19), sufficient for the paper's ISS proof (not necessary,
ERRATA 8): :math:`1/\sqrt{4 - \alpha^2} < \zeta \le 1`, :math:`0 <
\alpha < \sqrt{3}` and :math:`\gamma > \omega_n /
\sqrt{(4 - \alpha^2)\zeta^2 - 1}`. With a first-order servo lag
:math:`\tau \dot{c} + c = c^d` the closed loop is stable iff
:math:`\tau < 2\zeta\gamma / (\gamma^2 + \omega_n^2)` (Routh on
:math:`\tau s^3 + s^2 + (2\zeta\gamma - \omega_n^2\tau) s + \gamma^2`).

Saturation. With ``clamp_to_support`` the commanded ZMP ``u`` is
projected into the support polygon. The ISS argument of the paper assumes
``u`` unconstrained: it holds only on intervals where ``u`` is not
clamped. While clamped, the generator is driven by a bounded input but is
itself open-loop unstable (pole :math:`+\omega_n`), so the saturated loop
is a bounded-input system whose state may leave any region of attraction:
large errors (e.g. the paper's 0.9 m start, ERRATA 9) are then not
guaranteed to be recovered; recovery needs the error to re-enter the
region where ``u`` is unsaturated before the divergent component grows.
With ``bound_generator`` the generator's state is kept, on clamped ticks
only, between the real CoM's and the reference's (axis by axis, position
and velocity): while a push holds the real CoM back, (16) cannot run past
the reference, and the CoM task does not pull the body after it once the
clamp is released (the overshoot of a wound-up generator).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidGains, InvalidState
from ..geometry import project_to_polygon


class ZmpControlOutput(NamedTuple):
    r"""One tick of the indirect ZMP controller.

    Attributes:
        c_des: Desired CoM position at the current tick, in [m]. (2,).
        dc_des: Desired CoM velocity at the current tick, in [m/s]. (2,).
        ddc_des: Desired CoM acceleration :math:`\omega_n^2 (c^d - u)`,
            in [m/s^2]. Shape (2,).
        u: Commanded ZMP (after clamping, if any), in [m]. Shape (2,).
        u_raw: ZMP of the law (18) before clamping, in [m]. Shape (2,).
    """

    c_des: np.ndarray
    dc_des: np.ndarray
    ddc_des: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray


def zeta_range(alpha: float) -> tuple[float, float]:
    """Interval of zeta allowed by (19): ``(1/sqrt(4 - alpha^2), 1]``.

    Raises:
        InvalidGains: ``alpha`` outside (0, sqrt(3)).
    """
    if not (0.0 < alpha < math.sqrt(3.0)):
        raise InvalidGains(
            f"Expected 0 < alpha < sqrt(3) = {math.sqrt(3.0):.4f} for (19), "
            f"got alpha = {alpha}")
    return 1.0 / math.sqrt(4.0 - alpha ** 2), 1.0


def gamma_min(omega2: float, zeta: float, alpha: float) -> float:
    r"""Lower bound on gamma of the gain condition (19).

    Args:
        omega2: :math:`\omega_n^2`, in [1/s^2].
        zeta: Damping ratio.
        alpha: The proof's free weight, in (0, sqrt(3)).

    Returns:
        :math:`\omega_n / \sqrt{(4 - \alpha^2)\zeta^2 - 1}`, in [1/s].

    Raises:
        InvalidGains: ``zeta`` or ``alpha`` outside (19)'s ranges, or a
            non-positive ``omega2``.
    """
    if not (math.isfinite(omega2) and omega2 > 0):
        raise InvalidGains(f"Expected omega2 > 0 (1/s^2), got {omega2}")
    lo, hi = zeta_range(alpha)
    if not (lo < zeta <= hi):
        raise InvalidGains(
            f"Expected {lo:.4f} < zeta <= {hi} for alpha = {alpha} (19), "
            f"got zeta = {zeta}")
    return math.sqrt(omega2) / math.sqrt((4.0 - alpha ** 2) * zeta ** 2
                                         - 1.0)


def max_servo_lag(omega2: float, gamma: float, zeta: float) -> float:
    r"""Largest first-order servo lag keeping the loop stable, in [s].

    :math:`\tau < 2\zeta\gamma / (\gamma^2 + \omega_n^2)` (ERRATA 8).
    """
    return 2.0 * zeta * gamma / (gamma ** 2 + omega2)


def _zmp_input(kp, kd, c, dc, p_ref, c_ref, dc_ref):
    r"""The law (18) on floats or arrays alike, in [m].

    :math:`u = p^{ref} - k_d (\dot c^{ref} - \dot c) - k_p (c^{ref} - c)`.
    """
    return p_ref - kd * (dc_ref - dc) - kp * (c_ref - c)


def _generator_step(omega2, omega, ch, sh, c_des, dc_des, u):
    r"""The generator (16) over one period for a constant input ``u``.

    :math:`\ddot c^d = \omega_n^2 (c^d - u)` now, and the state after
    ``dt``: :math:`u + x \cosh \omega_n dt + \dot c^d \sinh(\omega_n
    dt) / \omega_n`, :math:`x \omega_n \sinh \omega_n dt + \dot c^d
    \cosh \omega_n dt` with :math:`x = c^d - u` (``ch``, ``sh``: the cosh
    and sinh); on floats or arrays alike.

    Returns:
        ``(ddc_des, c_next, dc_next)``.
    """
    x = c_des - u
    return (omega2 * x, u + x * ch + dc_des * (sh / omega),
            x * (omega * sh) + dc_des * ch)


def _vec2(name: str, value: npt.ArrayLike) -> np.ndarray:
    a = value if type(value) is np.ndarray and value.dtype == float \
        else np.asarray(value, dtype=float)
    if a.shape != (2,):
        raise InvalidState(
            f"Expected {name} of shape (2,), got {a.shape}")
    if not (math.isfinite(a[0]) and math.isfinite(a[1])):
        raise InvalidState(f"Expected finite {name}, got {a}")
    return a


class IndirectZmpController:
    r"""Indirect ZMP controller with its desired-CoM generator (16)-(18).

    Args:
        omega2: :math:`\omega_n^2 = g / c_z`, in [1/s^2].
        gamma: Bandwidth of the CoM error dynamics, in [1/s].
        zeta: Damping ratio of the CoM error dynamics.
        alpha: The proof's weight in (19) (only used by the check).
        dt: Control period, in [s].
        check_gain_condition: Raise if the gains are outside (19). Set
            False to opt out explicitly: (19) is only sufficient.
        clamp_to_support: Project ``u`` into the support polygon given to
            :meth:`step` (see the module docstring on saturation).
        anti_windup: On a tick where ``u`` is clamped, restart the
            generator (16) at the real CoM state before advancing it (see
            the module docstring); the law is unchanged on unclamped
            ticks.
        bound_generator: On a tick where ``u`` is clamped, keep the
            generator's state between the real CoM's and the
            reference's, axis by axis (position and velocity), before
            advancing it; unchanged on unclamped ticks.

    Raises:
        InvalidGains: Gains outside (19) (message with gamma_min and the
            zeta range), or non-positive gamma, zeta, omega2 or dt.
    """

    def __init__(self, omega2: float, gamma: float, zeta: float,
                 alpha: float, dt: float, *, check_gain_condition: bool,
                 clamp_to_support: bool, anti_windup: bool,
                 bound_generator: bool):
        for name, v in (("omega2", omega2), ("gamma", gamma),
                        ("zeta", zeta), ("dt", dt)):
            if not (math.isfinite(v) and v > 0):
                raise InvalidGains(f"Expected {name} > 0, got {v}")
        self._omega2 = float(omega2)
        self._omega = math.sqrt(self._omega2)
        self._gamma, self._zeta, self._alpha = float(gamma), float(zeta), alpha
        self._dt = float(dt)
        self._clamp_to_support = bool(clamp_to_support)
        self._anti_windup = bool(anti_windup)
        self._windup_reset = False
        self._bound_generator = bool(bound_generator)
        self._generator_bounded = False
        if check_gain_condition:
            gmin = gamma_min(self._omega2, self._zeta, self._alpha)
            if not self._gamma > gmin:
                lo, hi = zeta_range(self._alpha)
                raise InvalidGains(
                    f"Gains outside (19): expected gamma > gamma_min = "
                    f"{gmin:.4f} 1/s and {lo:.4f} < zeta <= {hi} "
                    f"(alpha = {self._alpha}), got gamma = {self._gamma}, "
                    f"zeta = {self._zeta}; pass check_gain_condition=False "
                    f"to opt out ((19) is only sufficient)")
        self._kp = (self._gamma ** 2 + self._omega2) / self._omega2
        self._kd = 2.0 * self._zeta * self._gamma / self._omega2
        self._ch = math.cosh(self._omega * self._dt)
        self._sh = math.sinh(self._omega * self._dt)
        self._c = np.zeros(2)
        self._dc = np.zeros(2)
        # cached support polygon and its half-planes n_i . p >= d_i
        self._polygon: object = None
        self._halfplanes: list[tuple[float, float, float]] = []
        self._poly_array = np.zeros((0, 2))

    @property
    def omega2(self) -> float:
        r""":math:`\omega_n^2 = g / c_z`, in [1/s^2]."""
        return self._omega2

    @property
    def omega(self) -> float:
        r""":math:`\omega_n`, in [1/s]."""
        return self._omega

    @property
    def gamma(self) -> float:
        """Bandwidth of the CoM error dynamics, in [1/s]."""
        return self._gamma

    @property
    def zeta(self) -> float:
        """Damping ratio of the CoM error dynamics."""
        return self._zeta

    @property
    def alpha(self) -> float:
        """The proof's weight in (19)."""
        return self._alpha

    @property
    def dt(self) -> float:
        """Control period, in [s]."""
        return self._dt

    @property
    def clamp_to_support(self) -> bool:
        """Whether ``u`` is projected into the support polygon."""
        return self._clamp_to_support

    @property
    def anti_windup(self) -> bool:
        """Whether a clamped tick restarts the generator (16)."""
        return self._anti_windup

    @property
    def bound_generator(self) -> bool:
        """Whether a clamped tick bounds the generator's state."""
        return self._bound_generator

    @property
    def windup_reset(self) -> bool:
        """Whether the last :meth:`step` restarted the generator."""
        return self._windup_reset

    @property
    def generator_bounded(self) -> bool:
        """Whether the last :meth:`step` bounded the generator's state."""
        return self._generator_bounded

    @property
    def gamma_min(self) -> float:
        """gamma_min of (19) for this omega2, zeta, alpha, in [1/s]."""
        return gamma_min(self._omega2, self._zeta, self._alpha)

    @property
    def max_servo_lag(self) -> float:
        """Largest stable first-order servo lag, in [s] (ERRATA 8)."""
        return max_servo_lag(self._omega2, self._gamma, self._zeta)

    @property
    def c_des(self) -> np.ndarray:
        """Desired CoM position of the generator, in [m]. Copy, (2,)."""
        return self._c.copy()

    @property
    def dc_des(self) -> np.ndarray:
        """Desired CoM velocity of the generator, in [m/s]. Copy, (2,)."""
        return self._dc.copy()

    def reset(self, c_des: npt.ArrayLike, dc_des: npt.ArrayLike) -> None:
        """Set the desired-CoM generator state.

        Args:
            c_des: Desired CoM position, in [m]. Shape (2,).
            dc_des: Desired CoM velocity, in [m/s]. Shape (2,).

        Raises:
            InvalidState: Wrong shape or non-finite values.
        """
        self._c = _vec2("c_des", c_des).copy()
        self._dc = _vec2("dc_des", dc_des).copy()

    def control_input(self, c: np.ndarray, dc: np.ndarray,
                      p_ref: np.ndarray, c_ref: np.ndarray,
                      dc_ref: np.ndarray) -> np.ndarray:
        """ZMP input (18) from the real CoM, unclamped, in [m]. (2,)."""
        return _zmp_input(self._kp, self._kd, c, dc, p_ref, c_ref, dc_ref)

    def _inside(self, p: np.ndarray) -> bool:
        """Whether ``p`` (2,) is in the support polygon's half-planes."""
        x, y = p.tolist()
        return all(nx * x + ny * y >= d for nx, ny, d in self._halfplanes)

    def step(self, c: npt.ArrayLike, dc: npt.ArrayLike,
             p_ref: npt.ArrayLike, c_ref: npt.ArrayLike,
             dc_ref: npt.ArrayLike,
             support_polygon: np.ndarray | None = None,
             zmp_offset: np.ndarray | None = None) -> ZmpControlOutput:
        r"""One control tick.

        Computes :math:`e_c = c^{ref} - c` from the REAL CoM, ``u`` from
        (18) (projected into ``support_polygon`` if ``clamp_to_support``),
        returns the generator's current state and acceleration
        :math:`\omega_n^2 (c^d - u)`, then advances the generator by
        ``dt`` exactly for ``u`` constant over the tick.

        Args:
            c: Real CoM position, in [m]. Shape (2,).
            dc: Real CoM velocity, in [m/s]. Shape (2,).
            p_ref: Reference ZMP, in [m]. Shape (2,).
            c_ref: Reference CoM position, in [m]. Shape (2,).
            dc_ref: Reference CoM velocity, in [m/s]. Shape (2,).
            support_polygon: Counter-clockwise vertices, in [m], shape
                (M, 2); used only with ``clamp_to_support``.
            zmp_offset: ZMP offset :math:`o` of a commanded moment about
                the CoM (angular-momentum recovery), in [m], shape (2,),
                or None: ``u`` is clamped so that ``u + o`` stays in the
                polygon (``u`` of (18) unchanged when it does already).

        Returns:
            The current desired state, acceleration and inputs.

        Raises:
            InvalidState: An argument of the wrong shape or non-finite.
        """
        return self.advance(_vec2("c", c), _vec2("dc", dc),
                            _vec2("p_ref", p_ref), _vec2("c_ref", c_ref),
                            _vec2("dc_ref", dc_ref), support_polygon,
                            zmp_offset)

    def advance(self, c: np.ndarray, dc: np.ndarray, p_ref: np.ndarray,
                c_ref: np.ndarray, dc_ref: np.ndarray,
                support_polygon: np.ndarray | None = None,
                zmp_offset: np.ndarray | None = None) -> ZmpControlOutput:
        """:meth:`step` of arguments already checked (the control tick's).

        Float arrays of shape (2,), finite, not checked here and not
        written: the tick's measured CoM and reference sample.

        Args:
            c: Measured CoM, in [m].
            dc: Its velocity, in [m/s].
            p_ref: Reference ZMP, in [m].
            c_ref: Reference CoM, in [m].
            dc_ref: Its velocity, in [m/s].
            support_polygon: As :meth:`step`'s.
            zmp_offset: As :meth:`step`'s.
        """
        # two axes: Python floats, each axis by the same expressions as
        # the arrays' (a NumPy call costs more than the arithmetic)
        kp, kd = self._kp, self._kd
        u_raw = np.array([_zmp_input(kp, kd, *axis) for axis in zip(
            c.tolist(), dc.tolist(), p_ref.tolist(), c_ref.tolist(),
            dc_ref.tolist())])
        u = u_raw
        if self._clamp_to_support and support_polygon is not None:
            if support_polygon is not self._polygon:
                # a new polygon: check it once and keep its half-planes
                # n_i . p >= d_i
                poly = np.asarray(support_polygon, dtype=float)
                if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
                    raise InvalidState(
                        f"Expected support_polygon of shape (M, 2) with "
                        f"M >= 3, got {poly.shape}")
                e = np.roll(poly, -1, axis=0) - poly
                self._halfplanes = list(zip(
                    (-e[:, 1]).tolist(), e[:, 0].tolist(),
                    (e[:, 0] * poly[:, 1] - e[:, 1] * poly[:, 0]).tolist()))
                self._polygon = support_polygon
                self._poly_array = poly
            if zmp_offset is None:
                if not self._inside(u_raw):
                    u = project_to_polygon(u_raw, self._poly_array)
            else:
                p = u_raw + zmp_offset
                if not self._inside(p):
                    u = project_to_polygon(p, self._poly_array) - zmp_offset
        c_des, dc_des = self._c, self._dc
        self._windup_reset = self._generator_bounded = False
        if self._anti_windup and u is not u_raw:
            # clamped: the generator restarts at the real CoM (anti-windup)
            c_des, dc_des = c.copy(), dc.copy()
            self._windup_reset = True
        elif self._bound_generator and u is not u_raw:
            # clamped: the generator stays between the real CoM and the
            # reference (it neither runs past it nor away from the CoM)
            c_b = np.clip(c_des, np.minimum(c, c_ref), np.maximum(c, c_ref))
            dc_b = np.clip(dc_des, np.minimum(dc, dc_ref),
                           np.maximum(dc, dc_ref))
            if (c_b != c_des).any() or (dc_b != dc_des).any():
                c_des, dc_des = c_b, dc_b
                self._generator_bounded = True
        # the generator (16) advanced by dt, per axis on floats
        w2, w, ch, sh = self._omega2, self._omega, self._ch, self._sh
        axes = [_generator_step(w2, w, ch, sh, *axis) for axis in zip(
            c_des.tolist(), dc_des.tolist(), u.tolist())]
        ddc_des, self._c, self._dc = (np.array(col) for col in zip(*axes))
        return ZmpControlOutput(c_des, dc_des, ddc_des,
                                u if u is not u_raw else u_raw.copy(), u_raw)
