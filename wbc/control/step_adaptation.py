r"""Step adaptation from the measured capture point.

The divergent component of motion (the capture point, DCM) of the real
CoM, :math:`\xi = c + \dot c/\omega_n`, obeys :math:`\dot\xi =
\omega_n(\xi - p)`: the ankle (the ZMP :math:`p` inside the support
polygon) can stop an error :math:`e = \xi - \xi^{ref}` only while
:math:`p^{ref} + e` stays inside the polygon. :class:`StepAdapter` checks
that every tick; when :math:`|e|` exceeds ``threshold`` times
the distance from :math:`p^{ref}` to the polygon's edge in the direction
of :math:`e` (and ``min_error``; the settings are
``[controller.step_adaptation]``) while the ZMP of the law (18)
is clamped to the support polygon (the ankle has no room left), it moves
the footholds:

- in single support, the landing foothold of the swing in flight (and
  every later one) by :math:`d = e\,e^{\omega_n T_r}`, the error grown
  until touchdown after the remaining swing time :math:`T_r`; when that is
  beyond reach, the swing is shortened (down to ``min_swing_time``), then
  the shift is reduced, until the plan passes the same validation as any
  plan (reach, overlap, crossing, separation);
- in double support, the next step likewise when it comes soon, else (a
  robot standing) a recovery step: after a weight shift of
  ``recovery_double_support``, the foot on the side of the error steps
  by :math:`d = e\,e^{\omega_n T}` over ``recovery_single_support``, the
  other foot closes beside it, and the rest of the plan follows, shifted.

The error's growth over the remaining swing counts on the stance ankle
holding ``ANKLE_SHARE`` of its sole's room; with
``measured_growth`` (on by default) that share is cut to what
the error's own measured growth shows the ankle holds:
:math:`\dot e = \omega_n (e - u)` gives :math:`u = e - \dot e /
\omega_n` along the error (the rate low-passed over ``GROWTH_TIME`` and
restarted with each plan). A pushed robot's ankle often holds less than
its sole's room (torque limits, the hip strategy): the step then asks for
the whole shift early, and lands sooner when it is beyond reach late.

An adapted step may reach the robot's ``max_recovery_step_length``
(``recovery_reach``, on by default): a plan's nominal reach
(``max_step_length``) leaves the leg room that a push can use.

A foothold suits its planned touchdown time. When the adapted foot lands
at :math:`t_l` instead of the planned :math:`t_p` (a shortened swing, a
sooner recovery step) its foothold also moves by
:math:`-(\xi^{ref}(t_p) - \xi^{ref}(t_l))`, the reference capture point's
travel over the time skipped (``timing_lag``; never back
along the error, where the ankle's share is a guess). When the whole
shift is refused, the nearest of three cuts that passes is taken: the
part along the error cut, the whole cut, the whole without the lag cut
(:func:`_search`).

The adapter reads the walk through the read-only
:class:`~wbc.control.replanning.WalkingState` and returns the new plan as
a :class:`~wbc.control.replanning.Replan` request, which the controller
follows (:meth:`~wbc.control.walking_controller.WalkingController.replan`)
with the CoM reference and generator restarted at the measured CoM
state: the reference then holds the measured capture point, and the walk
goes on with the rest of its plan (translated by the shift).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..geometry import distance_to_edge
from ..planning.com_reference import ComSample
from ..planning.footstep_plan import (
    OTHER_SIDE,
    SIDES,
    Foothold,
    Footstep,
    FootstepPlan,
)
from ..planning.gaits import foothold_on
from ..planning.lipm import capture_point
from ..planning.placement import largest_accepted
from ..terrain import Terrain
from .replanning import Replan, WalkingState
from .settings import StepAdaptationConfig

#: Shortest time between two adaptations, in [s].
COOLDOWN = 0.05
#: A next step starting within this time is adapted (else: recovery step).
NEXT_STEP_HORIZON = 0.6


#: Bisection rounds on the shift's scale when the full shift is refused.
SCALE_ROUNDS = 5


def _largest_valid(build: Callable[[float], FootstepPlan | None]
                   ) -> FootstepPlan | None:
    """The plan of the largest scale in [0, 1] that ``build`` accepts.

    Scale 1 first, then :data:`SCALE_ROUNDS` halvings
    (:func:`~wbc.planning.placement.largest_accepted`); None when none is
    accepted.
    """
    found = largest_accepted(build, 1.0, iterations=SCALE_ROUNDS)
    return None if found is None else found[1]


def _direction(e: np.ndarray) -> np.ndarray:
    """Unit vector along the error ``e`` (zero for a zero error). (2,)."""
    n = math.hypot(e[0], e[1])
    return e / n if n > 0.0 else np.zeros(2)


def _search(plan_for: Callable[[int, np.ndarray], FootstepPlan | None],
            grown: Callable[[int], np.ndarray],
            lag: Callable[[int], np.ndarray] | None, e: np.ndarray,
            timings: int) -> FootstepPlan | None:
    """The first plan that passes, for the shifts tried in this order.

    ``plan_for(i, d)`` is the plan with footholds shifted by ``d`` [m] at
    timing ``i`` (the preferred first), or None when refused; ``grown(i)``
    is the capture-point error at that timing's touchdown and ``lag(i)``
    the timing lag (:func:`_timing_lag`). Tried: the whole shift
    ``grown - lag`` at each timing; at each timing the whole error with
    the largest share of the lag that passes (down to none); at the last
    timing, of three cuts each at the largest share that passes (the
    shift along the error only, the whole shift, the whole shift without
    the lag), the one nearest the whole shift. None when none passes.

    Without ``lag`` (``timing_lag`` off): the whole error at
    each timing, then the largest share of it at the last timing.
    """
    if lag is None:
        for i in range(timings):
            plan = plan_for(i, grown(i))
            if plan is not None:
                return plan
        return _largest_valid(lambda k: plan_for(timings - 1,
                                                 k * grown(timings - 1)))
    for i in range(timings):
        plan = plan_for(i, grown(i) - lag(i))
        if plan is not None:
            return plan
    for i in range(timings):
        g, k_lag = grown(i), lag(i)
        plan = _largest_valid(lambda k: plan_for(i, g - k * k_lag))
        if plan is None:
            plan = plan_for(i, g)
        if plan is not None:
            return plan
    last = timings - 1
    d = grown(last) - lag(last)
    u = _direction(e)
    along = float(d @ u) * u
    best, best_gap = None, math.inf
    for cut in (lambda k: d - (1.0 - k) * along,   # along the error only
                lambda k: k * d,                   # the whole shift
                lambda k: k * grown(last)):        # without the lag
        def tried(k: float, cut: Callable[[float], np.ndarray] = cut
                  ) -> FootstepPlan | None:
            return plan_for(last, cut(k))

        found = largest_accepted(tried, 1.0, iterations=SCALE_ROUNDS)
        if found is not None:
            gap = float(np.linalg.norm(cut(found[0]) - d))
            if gap < best_gap:
                best, best_gap = found[1], gap
    return best


#: Share of the stance sole's room (centre to edge, along the error) that
#: the ankle is counted on to hold while the foot swings.
ANKLE_SHARE = 0.7
#: Time constant of the low-pass filter on the error's rate, in [s]
#: (``measured_growth``).
GROWTH_TIME = 0.02


def _grown(e: np.ndarray, held: np.ndarray, w: float, T: float
           ) -> np.ndarray:
    r"""Capture-point error after ``T`` s with the ZMP offset ``held``.

    :math:`\dot e = \omega_n (e - u)` with u constant:
    :math:`e(T) = (e - u) e^{\omega_n T} + u`.
    """
    return (e - held) * math.exp(w * T) + held


def _timing_lag(ctl: WalkingState, w: float, t_planned: float,
                e: np.ndarray) -> Callable[[float], np.ndarray]:
    r"""The reference's capture-point travel a sooner touchdown skips.

    A foothold of the plan suits its planned touchdown time
    :math:`t_p`: the reference capture point :math:`\xi^{ref}(t_p)` is
    where the plan puts it then. A foot that lands at :math:`t_l < t_p`
    meets the capture point :math:`\xi^{ref}(t_p) - \xi^{ref}(t_l)`
    short of that, so its foothold moves back by as much (the rest of
    the plan with it, at its own timing).

    Along the error ``e`` the foothold is never moved back (only further
    along it): the shift along the error rests on the ankle's share of
    the stance sole (ANKLE_SHARE), which a pushed robot may not have, and
    a step too far along the push is caught by the next one, a step too
    short is not.

    Returns:
        ``lag(t_l)``, in [m], shape (2,): zero at ``t_planned``.
    """
    ref = ctl.com_reference
    planned = ref.sample(t_planned)
    xi_p = capture_point(planned.c, planned.dc, w)
    along = _direction(e)

    def lag(t_land: float) -> np.ndarray:
        if abs(t_land - t_planned) < 1e-9:
            return np.zeros(2)
        s = ref.sample(t_land)
        out = xi_p - capture_point(s.c, s.dc, w)
        k = float(out @ along)
        if k > 0.0:
            out = out - k * along
        return out

    return lag


@dataclass(frozen=True)
class Adaptation:
    """One trigger of the step adapter: the step it asked for, and got.

    Step lengths are horizontal distances from the stance sole's centre
    to the landing sole's centre, in [m].

    Attributes:
        t: Time of the trigger, in [s].
        kind: ``"swing"`` (the foot in flight), ``"next step"`` or
            ``"recovery step"`` (both from double support).
        swing_time: Time from the trigger to the touchdown of the step
            taken (refused: of the last timing tried), in [s]; from
            double support the weight shift is not counted.
        shortest: Whether that is the shortest swing allowed
            (``min_swing_time``).
        adapted: Whether a plan was found (else the plan is kept).
        asked: Step length of the whole shift at that timing, in [m].
        taken: Step length of the plan taken, or (refused) of the step the
            plan keeps, in [m] (NaN: none, a robot standing).
        refused_by: The rule that refused the whole shift at that timing
            (:attr:`~wbc.exceptions.InvalidFootstepPlan.rule`,
            ``"max_swing_speed"`` or ``"terrain"``), empty when it passed.
    """

    t: float
    kind: str
    swing_time: float
    shortest: bool
    adapted: bool
    asked: float
    taken: float
    refused_by: str

    @property
    def cut(self) -> float:
        """Step length asked but not taken, in [m]."""
        return self.asked - (0.0 if math.isnan(self.taken) else self.taken)


#: A shifted foothold that straddles a terrain edge: not finite, so the
#: plan holding it is refused (InvalidFootstepPlan) like any other.
_OFF_PATCH = Foothold(math.nan, math.nan)


def _shifted(f: Foothold, d: np.ndarray,
             terrain: Terrain | None = None,
             sole: tuple[tuple[float, float], tuple[float, float]] | None
             = None) -> Foothold:
    """``f`` moved by ``d`` [m]; on terrain, placed on its patch.

    With a terrain that is not flat the foothold takes the height and
    inclination of the one patch carrying its whole sole
    (:func:`~wbc.planning.gaits.foothold_on`, with its margin), or is
    :data:`_OFF_PATCH` when the sole would straddle an edge.
    """
    x, y = f.x + float(d[0]), f.y + float(d[1])
    if terrain is None or terrain.flat or sole is None:
        return Foothold(x, y, f.yaw)
    placed = foothold_on(terrain, x, y, f.yaw, *sole)
    return _OFF_PATCH if placed is None else placed


class StepAdapter:
    """Capture-point monitor and foothold adaptation of a controller.

    Args:
        config: Its settings (``[controller.step_adaptation]``).
        terrain: The ground; when not flat, adapted footholds stay on
            its patches (no sole across an edge).
        reach: The robot's ``max_recovery_step_length``, in [m] (None:
            the plan's reach); used when ``recovery_reach`` is on.
    """

    def __init__(self, config: StepAdaptationConfig,
                 terrain: Terrain | None = None,
                 reach: float | None = None):
        self._config = config
        #: Reach of an adapted step, in [m] (None: the plan's).
        self._reach = reach if config.recovery_reach else None
        #: The ground the footholds are placed on (None: the floor).
        self._terrain = terrain
        self._adaptations = 0
        self._refused = 0
        self._records: list[Adaptation] = []
        #: The plans tried by the trigger under way: (timing key,
        #: landing, plan or None, rule that refused it).
        self._attempts: list[tuple[float, Foothold,
                                   FootstepPlan | None, str]] = []
        self._quiet_until = -math.inf
        #: Low-passed rate of the error, in [m/s] (2,); None until two
        #: ticks of one plan were seen (a new plan restarts the
        #: reference, and the error with it).
        self._error_rate: np.ndarray | None = None
        self._last: tuple[float, np.ndarray, FootstepPlan] | None = None

    @property
    def adaptations(self) -> int:
        """Adapted plans returned so far."""
        return self._adaptations

    @property
    def refused(self) -> int:
        """Triggers for which no valid plan was found."""
        return self._refused

    @property
    def records(self) -> tuple[Adaptation, ...]:
        """Per trigger that tried a plan (adapted or refused), in order."""
        return tuple(self._records)

    # ------------------------------------------------------------------
    def check(self, ctl: WalkingState, t: float, com: np.ndarray,
              dcom: np.ndarray, ref: ComSample) -> Replan | None:
        """A new plan for the controller at time ``t``, when needed.

        Args:
            ctl: The walk (read only), contacts updated for ``t``.
            t: Time, in [s].
            com: Measured CoM, in [m]. Shape (3,).
            dcom: Measured CoM velocity, in [m/s]. Shape (3,).
            ref: The tick's CoM reference sample.

        Returns:
            The adapted plan, to follow from ``t`` with the CoM reference
            restarted at the measured CoM state; None when the support
            can absorb the error (or no valid plan was found: counted in
            :attr:`refused`).
        """
        cfg = self._config
        w = math.sqrt(ctl.omega2)
        e = (capture_point(com[:2], dcom[:2], w)
             - capture_point(ref.c, ref.dc, w))
        if cfg.measured_growth:
            self._track_rate(ctl.plan, t, e)
        n = math.hypot(e[0], e[1])
        if n < cfg.min_error or t < self._quiet_until:
            return None
        if not ctl.zmp_clamped:
            return None  # the ankle still has room: (18) is not clamped
        room = distance_to_edge(ref.p_ref, e / n, ctl.support_polygon())
        if n < cfg.threshold * room:
            return None
        self._quiet_until = t + COOLDOWN
        plan = self.adapted_plan(ctl, t, e, w)
        if plan is None:
            self._refused += 1
            return None
        self._adaptations += 1
        return Replan(plan, "step adaptation",
                      com_state=(com[:2].copy(), dcom[:2].copy()))

    def _track_rate(self, plan: FootstepPlan, t: float, e: np.ndarray
                    ) -> None:
        """Low-pass the error's rate over one plan (GROWTH_TIME)."""
        last = self._last
        self._last = (t, e, plan)  # e: a new array each tick (check)
        if last is None or last[2] is not plan or t <= last[0]:
            self._error_rate = None
            return
        dt = t - last[0]
        rate = (e - last[1]) / dt
        if self._error_rate is None:
            self._error_rate = rate
        else:
            k = min(1.0, dt / GROWTH_TIME)
            self._error_rate = self._error_rate + k * (rate - self._error_rate)

    def _measured_held(self, held: np.ndarray, e: np.ndarray, w: float
                       ) -> np.ndarray:
        r"""``held`` cut to what the error's rate shows, in [m]. (2,).

        :math:`\dot e = \omega_n (e - u)`: the offset held is
        :math:`u = e - \dot e / \omega_n`; along ``e`` at most
        ``held``'s length, at least 0.
        """
        n = math.hypot(e[0], e[1])
        if self._error_rate is None or n == 0.0 or w <= 0.0:
            return held
        u = e / n
        shown = float((e - self._error_rate / w) @ u)
        return u * min(float(held @ u), max(shown, 0.0))

    # ------------------------------------------------------------------
    def adapted_plan(self, ctl: WalkingState, t: float, e: np.ndarray,
                     w: float) -> FootstepPlan | None:
        """A plan whose footholds capture the error ``e`` (or None).

        The trigger is added to :attr:`records`.
        """
        self._attempts = []
        if ctl.swing_side is not None:
            return self._in_swing(ctl, t, e, w)
        return self._in_double_support(ctl, t, e, w)

    def _try(self, key: float, plan: FootstepPlan, landing: Foothold,
             feet: dict[str, Foothold], steps: list[Footstep], start: float,
             initial: float, fast_enough: bool = True
             ) -> FootstepPlan | None:
        """:meth:`_make`, noted among the trigger's attempts."""
        new, rule = None, "max_swing_speed"
        if fast_enough:
            new, rule = self._make(plan, feet, steps, start, initial)
        if rule == "" and new is None:
            rule = "terrain"  # a foothold off its patch (_OFF_PATCH)
        self._attempts.append((key, landing, new, rule))
        return new

    def _record(self, t: float, kind: str, plan: FootstepPlan,
                stance: Foothold, kept: Foothold | None,
                result: FootstepPlan | None,
                swing_time: Callable[[float], float]
                ) -> FootstepPlan | None:
        """Add the trigger under way to :attr:`records`; ``result``.

        ``kept`` is the landing the plan keeps when refused (None: none).
        """
        attempts = self._attempts
        if not attempts:
            return result
        whole: dict[float, tuple[Foothold, str]] = {}
        for key, landing, _, rule in attempts:
            whole.setdefault(key, (landing, rule))
        key, taken = attempts[-1][0], kept
        for k, landing, new, _ in attempts:
            if result is not None and new is result:
                key, taken = k, landing
        centre = plan.sole_center(stance)

        def length(f: Foothold | None) -> float:
            if f is None or not math.isfinite(f.x):
                return math.nan
            return float(np.linalg.norm(plan.sole_center(f) - centre))

        T = swing_time(key)
        self._records.append(Adaptation(
            t, kind, T, T <= self._config.min_swing_time + 1e-9,
            result is not None, length(whole[key][0]), length(taken),
            whole[key][1]))
        return result

    @staticmethod
    def _held(plan: FootstepPlan, stance: Foothold, e: np.ndarray
              ) -> np.ndarray:
        """ZMP offset the stance sole holds along ``e``, in [m]. (2,).

        ANKLE_SHARE of the room from its centre to its edge.
        """
        n = math.hypot(e[0], e[1])
        if n == 0.0:
            return np.zeros(2)
        u = e / n
        room = distance_to_edge(plan.sole_center(stance), u,
                                plan.sole_corners(stance))
        return u * min(n, ANKLE_SHARE * room)

    def _anchor(self, ctl: WalkingState, side: str) -> Foothold:
        on_terrain = self._terrain is not None and not self._terrain.flat
        return Foothold.of_pose(ctl.anchor[side], inclined=on_terrain)

    def _shift(self, plan: FootstepPlan, f: Foothold, d: np.ndarray
               ) -> Foothold:
        return _shifted(f, d, self._terrain, (plan.sole_x, plan.sole_y))

    @staticmethod
    def _later_steps(plan: FootstepPlan, after: float) -> list[Footstep]:
        """The plan's steps whose swing starts at or after ``after``.

        Each keeps its own timing.
        """
        out = []
        phases = plan.phases
        for i, ph in enumerate(phases):
            if ph.kind == "single" and ph.t_start >= after - 1e-9:
                # a single-support phase has both (FootstepPlan)
                assert ph.swing_side is not None and ph.swing_to is not None
                ds = phases[i + 1].duration if i + 1 < len(phases) else None
                out.append(Footstep(ph.swing_side, ph.swing_to,
                                    ph.duration, ds))
        return out

    def _make(self, plan: FootstepPlan, feet: dict[str, Foothold],
              steps: list[Footstep], start: float, initial: float
              ) -> tuple[FootstepPlan | None, str]:
        """The adapted plan, validated with the recovery reach.

        The placement rules judge the steps first
        (:meth:`~wbc.planning.footstep_plan.FootstepPlan.refusal`); only
        steps they accept become a plan.

        Returns:
            The plan and ``""``, or None and the rule that refused it.
        """
        reach = (None if self._reach is None
                 else max(self._reach, plan.max_step_length))
        broken = plan.refusal(feet, steps, max_step_length=reach)
        if broken is not None:
            return None, broken.rule
        return plan.continued(feet, steps, start_time=start,
                              initial_double_support=initial,
                              max_step_length=reach), ""

    def _in_swing(self, ctl: WalkingState, t: float, e: np.ndarray,
                  w: float) -> FootstepPlan | None:
        cfg = self._config
        plan = ctl.plan
        index = plan.phase_index_at(t)
        phase = plan.phases[index]
        side, swing = ctl.swing_side, ctl.swing
        # called with a foot in flight: both are set
        assert side is not None and swing is not None
        t_lift = swing.t_start
        remaining = swing.t_start + swing.duration - t
        if remaining < 0.5 * cfg.min_swing_time or phase.kind != "single":
            return None  # too late to move this foot: the next step will
        # a single-support phase has both (FootstepPlan)
        assert phase.swing_from is not None and phase.swing_to is not None
        stance = OTHER_SIDE[side]
        feet = {stance: self._anchor(ctl, stance),
                side: phase.swing_from}
        ds = (plan.phases[index + 1].duration
              if index + 1 < len(plan.phases) else plan.final_double_support)
        rest = self._later_steps(plan, phase.t_end)
        target = phase.swing_to
        held = self._held(plan, feet[stance], e)
        if cfg.measured_growth:
            held = self._measured_held(held, e, w)
        times = self._swing_times(remaining)

        here = swing.at(t).transform.translation
        lag = (_timing_lag(ctl, w, t + remaining, e)
               if cfg.timing_lag else None)

        def build(i: int, d: np.ndarray) -> FootstepPlan | None:
            T = times[i]
            landing = self._shift(plan, target, d)
            steps = [Footstep(side, landing, t + T - t_lift, ds)]
            steps += [Footstep(s.side, self._shift(plan, s.target, d),
                               s.single_support, s.double_support)
                      for s in rest]
            return self._try(i, plan, landing, feet, steps, t_lift, 0.0,
                             self._swing_speed_ok(here, landing, T))

        # the whole shift, landing as late as possible
        return self._record(
            t, "swing", plan, feet[stance], target,
            _search(build, lambda i: _grown(e, held, w, times[i]),
                    None if lag is None else lambda i: lag(t + times[i]),
                    e, len(times)),
            lambda i: times[int(i)])

    def _in_double_support(self, ctl: WalkingState, t: float,
                           e: np.ndarray, w: float) -> FootstepPlan | None:
        cfg = self._config
        plan = ctl.plan
        feet = {s: self._anchor(ctl, s) for s in SIDES}
        rest = self._later_steps(plan, t)
        if rest and plan.phase_at(t).t_end - t <= NEXT_STEP_HORIZON:
            # the next step comes soon: move it (and the rest), at its own
            # timing, else at the recovery step's (sooner, shorter)
            first_t = plan.phase_at(t).t_end
            held = self._held(plan, feet[OTHER_SIDE[rest[0].side]], e)
            own_swing = rest[0].single_support
            assert own_swing is not None  # _later_steps keeps each timing
            timings = [(max(first_t - t, 1e-3), own_swing),
                       (min(max(first_t - t, 1e-3),
                            cfg.recovery_double_support),
                        cfg.recovery_single_support)]
            if cfg.recovery_speed_up:  # then faster swings
                wait = timings[1][0]
                timings += [(wait, T) for T in
                            self._swing_times(timings[1][1])[1:]]

            lag = (_timing_lag(ctl, w, first_t + own_swing, e)
                   if cfg.timing_lag else None)

            def build(i: int, d: np.ndarray) -> FootstepPlan | None:
                wait, swing = timings[i]
                landing = self._shift(plan, rest[0].target, d)
                steps = [Footstep(rest[0].side, landing,
                                  swing, rest[0].double_support)]
                steps += [Footstep(s.side, self._shift(plan, s.target, d),
                                   s.single_support, s.double_support)
                          for s in rest[1:]]
                return self._try(i, plan, landing, feet, steps, t, wait,
                                 self._swing_speed_ok(
                                     ctl.anchor[rest[0].side].translation,
                                     landing, swing))

            return self._record(
                t, "next step", plan, feet[OTHER_SIDE[rest[0].side]],
                rest[0].target,
                _search(build, lambda i: _grown(e, held, w, sum(timings[i])),
                        None if lag is None
                        else lambda i: lag(t + sum(timings[i])),
                        e, len(timings)),
                lambda i: timings[int(i)][1])
        # standing: a recovery step by the foot on the error's side, the
        # other foot closing beside it, then the rest of the plan
        side = "left" if e[1] > 0.0 else "right"
        other = OTHER_SIDE[side]
        t_ds, t_ss = cfg.recovery_double_support, cfg.recovery_single_support
        if rest and rest[0].side == other:
            rest = rest[1:]  # sides alternate: the other foot has stepped
        held = self._held(plan, feet[other], e)

        def recovery(t_ss: float, scale: float) -> FootstepPlan | None:
            d = scale * _grown(e, held, w, t_ds + t_ss)
            landing = self._shift(plan, feet[side], d)
            steps = [Footstep(side, landing, t_ss, t_ds),
                     Footstep(other, self._shift(plan, feet[other], d), t_ss,
                              plan.double_support if rest else None)]
            steps += [Footstep(s.side, self._shift(plan, s.target, d),
                               s.single_support, s.double_support)
                      for s in rest]
            return self._try(t_ss, plan, landing, feet, steps, t, t_ds,
                             self._swing_speed_ok(
                                 ctl.anchor[side].translation, landing,
                                 t_ss))

        times = self._swing_times(t_ss) if cfg.recovery_speed_up \
            else [t_ss]

        def first() -> FootstepPlan | None:
            for T in times:  # the whole shift, the slowest swing with it
                new = recovery(T, 1.0)
                if new is not None:
                    return new
            return _largest_valid(lambda k: recovery(times[-1], k))

        return self._record(t, "recovery step", plan, feet[other], None,
                            first(),
                            lambda T: T)

    def _swing_speed_ok(self, here: np.ndarray, landing: Foothold,
                        duration: float) -> bool:
        """Whether an adapted swing is slow enough.

        From ``here`` (in [m], (3,)) to ``landing`` in ``duration`` s at
        most ``max_swing_speed`` on average (horizontal distance).
        """
        limit = self._config.max_swing_speed
        if limit <= 0.0:
            return True
        dist = math.hypot(landing.x - float(here[0]),
                          landing.y - float(here[1]))
        return dist <= limit * duration

    def _swing_times(self, longest: float) -> list[float]:
        """Swing durations tried, in [s] (swing speed-up).

        ``longest``, then each 0.7 times the last, down to
        ``min_swing_time``.
        """
        T, times = longest, [longest]
        while T > self._config.min_swing_time + 1e-9:
            T = max(self._config.min_swing_time, 0.7 * T)
            times.append(T)
        return times
