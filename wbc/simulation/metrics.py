"""Summary figures of a recorded walk: tracking, contacts, QP, torques.

What the controller did (QP fallbacks, touchdowns, replans, the step
adapter's records) comes in its run record,
:class:`~wbc.control.outputs.ControllerStatistics`
(:meth:`~wbc.control.walking_controller.WalkingController.statistics`),
handed to :func:`summarize` and :func:`push_response`; nothing here reads
a controller.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from ..control.outputs import ControllerStatistics
from ..geometry import GRAVITY, signed_margin, support_polygon
from ..model.robot import SIDES, RobotModel
from ..planning.footstep_plan import FootstepPlan
from ..terrain import Terrain
from .plants import Plant

#: Fraction of a torque or velocity limit that counts as reaching it.
AT_LIMIT_RATIO = 0.99


def at_limit(values: np.ndarray, limits: np.ndarray,
             ratio: float = AT_LIMIT_RATIO) -> np.ndarray:
    """Whether each ``|value|`` reaches ``ratio`` of its limit, per tick.

    Args:
        values: Joint torques or velocities over ticks. Shape (n, nj).
        limits: Their limits (same unit). Shape (nj,).
        ratio: Share of the limit that counts as reaching it.

    Returns:
        Shape (n, nj), bool.
    """
    return np.abs(np.asarray(values, dtype=float)) >= ratio * np.maximum(
        limits, 1e-9)


def joints_at_limit(values: np.ndarray, limits: np.ndarray,
                    names: list[str], ratio: float = AT_LIMIT_RATIO
                    ) -> tuple[list[str], float]:
    """Joints whose ``|values|`` reach ``ratio`` of their ``limits``.

    Args:
        values: Joint torques or velocities over ticks. Shape (n, nj).
        limits: Their limits (same unit). Shape (nj,).
        names: Joint names. Length nj.
        ratio: Share of the limit that counts as reaching it.

    Returns:
        The joints that reach it on some tick (in joint order), and the
        largest ``|value| / limit`` (0 for no tick).
    """
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return [], 0.0
    hit = at_limit(values, limits, ratio).any(axis=0)
    peak = np.max(np.abs(values), axis=0) / np.maximum(limits, 1e-9)
    return ([names[i] for i in np.flatnonzero(hit) if i < len(names)],
            float(peak.max()))


#: Time after a push over which joints at their torque limit are counted,
#: in [s]: the ankle's and the hip's answer, before the steps (and any
#: fall, whose own collapse saturates every joint).
PUSH_RESPONSE_TIME = 0.3


#: The columns :func:`push_response` returns, in order.
RESPONSE_KEYS = ("adaptations_refused", "first_step_swing",
                 "first_step_shortest", "step_cut_time", "step_cut_asked",
                 "step_cut", "step_cut_rule", "torque_limited_legs",
                 "torque_limited_legs_share", "torque_limited_upper")


def push_response(log: dict[str, np.ndarray], robot: RobotModel,
                  statistics: ControllerStatistics, t_push: float,
                  duration: float) -> dict[str, Any]:
    """What bounded the answer to a push at ``t_push`` [s]: steps, torques.

    From the step adapter's records after the push
    (:attr:`~wbc.control.outputs.ControllerStatistics.adaptations`), and
    the torques logged while it acts (``duration`` [s]) and
    :data:`PUSH_RESPONSE_TIME` after.

    Returns:
        ``adaptations_refused`` (triggers with no valid plan);
        ``first_step_swing`` (the swing time of the first adapted step, in
        [s], NaN: none) and ``first_step_shortest`` (whether it is the
        shortest allowed, ``min_swing_time``); of the first adapted step
        whose whole shift no timing allowed: ``step_cut_time`` (after the
        push start, in [s]; NaN: none), ``step_cut_asked`` (the step length
        the whole shift asked, in [m]), ``step_cut`` (the length asked but
        not taken, in [m]) and ``step_cut_rule`` (the rule that refused it:
        ``reach``, ``crossing``, ``separation``, ...; empty: none);
        ``torque_limited_legs`` (the leg joints, those carrying a sole,
        at :data:`AT_LIMIT_RATIO` of their torque limit in the response
        window, comma-separated), ``torque_limited_legs_share`` (the
        share of its ticks with one there) and ``torque_limited_upper``
        (the other joints there: torso, arms, head).
    """
    records = [r for r in statistics.adaptations if r.t >= t_push]
    taken = [r for r in records if r.adapted]
    cut = next((r for r in records if r.refused_by and r.cut > 1e-3),
               None)
    t = np.asarray(log["t"])
    window = (t >= t_push) & (t <= t_push + duration + PUSH_RESPONSE_TIME)
    tau = np.asarray(log["tau"])[window] if len(t) else np.zeros(
        (0, robot.n_actuated))
    at = at_limit(tau, robot.tau_max)
    names = robot.joint_names
    legs = robot.leg_joints
    hit = at.any(axis=0)
    return {
        "adaptations_refused": len(records) - len(taken),
        "first_step_swing": taken[0].swing_time if taken else math.nan,
        "first_step_shortest": bool(taken and taken[0].shortest),
        "step_cut_time": math.nan if cut is None else cut.t - t_push,
        "step_cut_asked": math.nan if cut is None else cut.asked,
        "step_cut": math.nan if cut is None else cut.cut,
        "step_cut_rule": "" if cut is None else cut.refused_by,
        "torque_limited_legs": ", ".join(
            names[i] for i in np.flatnonzero(hit & legs)),
        "torque_limited_legs_share": float(np.mean(
            at[:, legs].any(axis=1))) if len(at) else 0.0,
        "torque_limited_upper": ", ".join(
            names[i] for i in np.flatnonzero(hit & ~legs)),
    }


def summarize(log: dict[str, np.ndarray], robot: RobotModel,
              plan: FootstepPlan, plant: Plant,
              statistics: ControllerStatistics, mu: float,
              control_dt: float) -> dict[str, Any]:
    """Summary figures of a walk (tracking, contacts, QP, torques, ticks).

    Args:
        log: The walk's log.
        robot: The robot walked (the plant's).
        plan: The walk's plan.
        plant: The plant (its terrain).
        statistics: The controller's record of the run.
        mu: Friction coefficient of the plant, for the cones.
        control_dt: The controller's period, in [s]: a tick longer than
            it (``ticks_over_period``) has missed its deadline.

    Returns:
        A JSON-able dict: COM and ZMP tracking RMS, final COM error, sole
        slip and tilt, friction cone excess, ZMP stability margin, torque
        ratio, QP statistics. NaN figures when no tick was recorded (a
        run stopped at its first tick).
    """
    t = log["t"]
    if len(t) == 0:
        return _empty_summary(statistics)
    com, com_ref = log["com"], log["com_ref"]
    e = com[:, :2] - com_ref[:, :2]
    zmp, zmp_ref = log["zmp"], log["zmp_ref"]
    ok = np.all(np.isfinite(zmp), axis=1)
    dz = np.linalg.norm(zmp[ok] - zmp_ref[ok], axis=1)
    forces = log["contact_forces"]
    fn = forces[..., 2]
    ft = np.linalg.norm(forces[..., :2], axis=-1)
    cone_excess = float(np.max(ft - mu * fn, initial=-np.inf))
    tau_ratio = np.abs(log["tau"]) / np.maximum(robot.tau_max, 1e-9)
    # stance sole slip / tilt: while a foot stays in contact, how far
    # its corners move in the plane and how much the sole tilts
    npf = forces.shape[1] // 2
    pts = log["contact_points"]
    slip = 0.0
    tilt = 0.0
    for k in range(2):
        loaded = fn[:, k * npf:(k + 1) * npf].sum(axis=1) > 0.05 * \
            robot.mass * GRAVITY
        # contiguous loaded segments
        edges = np.flatnonzero(np.diff(np.r_[0, loaded.astype(int), 0]))
        for a, b in zip(edges[::2], edges[1::2]):
            seg = pts[a:b, k * npf:(k + 1) * npf]
            if len(seg) < 2:
                continue
            centre = seg.mean(axis=1)
            slip = max(slip, float(np.max(np.linalg.norm(
                centre[:, :2] - centre[0, :2], axis=1))))
            # tilt from the corners' height spread over the sole size
            span = np.linalg.norm(seg[0, 0, :2] - seg[0, 2, :2])
            dzc = seg[..., 2].max(axis=1) - seg[..., 2].min(axis=1)
            tilt = max(tilt, float(np.degrees(np.arctan2(dzc.max(), span))))
    # ZMP stability margin: signed distance from the measured ZMP to the
    # edge of the support polygon (hull of the soles that carry load)
    corners = robot.description.sole_corners_in_sole
    margins = []
    loaded_feet = np.stack([fn[:, k * npf:(k + 1) * npf].sum(axis=1)
                            for k in range(2)], axis=1) > 1.0
    q = log["q"]
    data = robot.model.createData()
    for i in np.flatnonzero(ok):
        if not loaded_feet[i].any():
            continue
        pin.framesForwardKinematics(robot.model, data, q[i])
        hull = support_polygon(
            [data.oMf[robot.sole_frame_ids[side]]
             for k, side in enumerate(SIDES) if loaded_feet[i, k]], corners)
        margins.append(signed_margin(zmp[i], hull))
    margins_a = np.array(margins) if margins else np.array([np.nan])
    qp_time = log["qp_time"]
    status = log["qp_status"]
    terrain = getattr(plant, "terrain", None)
    extra: dict[str, Any] = {}
    if terrain is not None and not terrain.flat:
        # on terrain: the cones about the surfaces' normals, and the
        # margin in single support (the acceptance criterion)
        extra = terrain_figures(log, terrain, mu, np.array(margins),
                                loaded_feet[ok][loaded_feet[ok].any(1)])
    # the plan followed last (a replanned walk ends with its own)
    final_ref = statistics.com_reference
    final_com_ref = (np.full(2, np.nan) if final_ref is None else
                     final_ref.sample(max(plan.duration,
                                          statistics.plan.duration)).c)
    return {
        "duration_simulated": float(t[-1]) if len(t) else 0.0,
        "com_rms_error_x": float(np.sqrt(np.mean(e[:, 0] ** 2))),
        "com_rms_error_y": float(np.sqrt(np.mean(e[:, 1] ** 2))),
        "com_final_error": float(np.linalg.norm(
            com[-1, :2] - final_com_ref)),
        "com_final_speed": _final_com_speed(log, robot),
        "zmp_rms_distance": float(np.sqrt(np.mean(dz ** 2)))
        if len(dz) else float("nan"),
        "zmp_margin_min": float(np.nanmin(margins_a)),
        "zmp_margin_median": float(np.nanmedian(margins_a)),
        "max_sole_slip": slip,
        "max_sole_tilt_deg": tilt,
        "friction_cone_max_excess": cone_excess,
        "tau_over_limit_max": float(tau_ratio.max()),
        "qp_failures": int(np.count_nonzero(status != 0)),
        "replans": len(statistics.replans),
        "step_adaptations": statistics.step_adaptations,
        "qp_fallbacks": int(statistics.qp_fallbacks),
        "qp_torque_holds": int(statistics.qp_holds),
        "qp_cold_restarts": int(statistics.qp_cold_restarts),
        "qp_time_median": float(np.median(qp_time)),
        "qp_time_p99": float(np.percentile(qp_time, 99)),
        "qp_iterations_median": float(np.median(log["qp_iterations"])),
        "qp_iterations_p99": float(np.percentile(log["qp_iterations"], 99)),
        "tick_time_median": float(np.median(log["tick_time"])),
        "tick_time_p99": float(np.percentile(log["tick_time"], 99)),
        "tick_time_max": float(np.max(log["tick_time"])),
        "ticks_over_period": ticks_over_period(log["tick_time"],
                                               control_dt),
        "late_swing_searches": statistics.late_swing_searches,
        "touchdown_delays": [float(x) for x in statistics.touchdown_delays],
        "early_touchdowns": statistics.early_touchdowns,
        **extra,
    }


def ticks_over_period(tick_time: np.ndarray, control_dt: float) -> int:
    """Ticks whose controller step took longer than ``control_dt`` [s].

    Args:
        tick_time: Controller step time of each tick, in [s]. Shape (N,).
        control_dt: The controller's period, in [s].
    """
    return int(np.count_nonzero(np.asarray(tick_time) > control_dt))


def terrain_figures(log: dict[str, np.ndarray], terrain: Terrain, mu: float,
                    margins: np.ndarray, loaded: np.ndarray
                    ) -> dict[str, float]:
    r"""Figures of a walk on terrain (added to its summary).

    ``friction_cone_max_excess`` measured about each point's surface
    normal (:meth:`~wbc.terrain.Terrain.contact`):
    :math:`\max (|f_t| - \mu f_n)` in [N] with :math:`f_n = f \cdot n`,
    :math:`f_t = f - f_n n`; ``zmp_margin_single_min``: the smallest ZMP
    margin [m] while one foot alone carries the load.

    Args:
        log: The walk's log.
        terrain: The ground.
        mu: Friction coefficient.
        margins: ZMP margin of each loaded tick, in [m]. Shape (M,).
        loaded: Which feet carry load at those ticks. Shape (M, 2).
    """
    f = log["contact_forces"].reshape(-1, 3)
    p = log["contact_points"].reshape(-1, 3)
    _, n = terrain.contact(p)
    fn = np.einsum("ij,ij->i", f, n)
    ft = np.linalg.norm(f - fn[:, None] * n, axis=1)
    touching = np.linalg.norm(f, axis=1) > 0.0
    excess = float(np.max((ft - mu * fn)[touching], initial=-np.inf))
    single = loaded.sum(axis=1) == 1 if len(loaded) else np.zeros(0, bool)
    return {"friction_cone_max_excess": excess,
            "zmp_margin_single_min": float(np.min(margins[single]))
            if np.any(single) else float("nan")}


#: Horizontal CoM speed below which a run ends at rest, in [m/s].
AT_REST_SPEED = 0.05


def _final_com_speed(log: dict[str, np.ndarray],
                     robot: RobotModel) -> float:
    """Horizontal CoM speed of the last tick's true state, in [m/s].

    From the recorded plant state (``q``, ``v``), not the controller's
    measurement, which carries the injected sensor noise.
    """
    v = log.get("v")
    if v is None or len(v) == 0:
        return float("nan")
    data = robot.model.createData()
    pin.centerOfMass(robot.model, data, log["q"][-1], v[-1])
    return float(np.linalg.norm(data.vcom[0][:2]))


#: Figures of :func:`summarize` that are NaN for a run without ticks.
_FIGURES = (
    "com_rms_error_x", "com_rms_error_y", "com_final_error",
    "com_final_speed", "zmp_rms_distance", "zmp_margin_min",
    "zmp_margin_median", "max_sole_slip", "max_sole_tilt_deg",
    "friction_cone_max_excess", "tau_over_limit_max", "qp_time_median",
    "qp_time_p99", "qp_iterations_median", "qp_iterations_p99",
    "tick_time_median", "tick_time_p99", "tick_time_max")


def _empty_summary(statistics: ControllerStatistics) -> dict[str, Any]:
    out: dict[str, Any] = {"duration_simulated": 0.0}
    out.update(dict.fromkeys(_FIGURES, float("nan")))
    out.update(
        qp_failures=0, ticks_over_period=0,
        late_swing_searches=statistics.late_swing_searches,
        qp_fallbacks=int(statistics.qp_fallbacks),
        qp_torque_holds=int(statistics.qp_holds),
        qp_cold_restarts=int(statistics.qp_cold_restarts),
        touchdown_delays=[float(x) for x in statistics.touchdown_delays],
        early_touchdowns=statistics.early_touchdowns)
    return out
