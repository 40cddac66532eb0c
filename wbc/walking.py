"""Closed-loop walks: controller + contact plant, recorded to disk.

:func:`simulate` runs a :class:`~wbc.walking_controller.WalkingController`
against a :class:`~wbc.plant.ContactPlant` and records every control tick;
:func:`run_walk` builds both from a :class:`WalkConfig` and writes
``run.npz`` and ``run.json`` (and, when asked, plots and the replay).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pinocchio as pin

from .exceptions import InvalidConfig, QpInfeasible
from .footstep_plan import FootstepPlan, convex_hull
from .plant import ContactPlant
from .robot_model import SIDES, RobotModel, load_robot
from .walking_controller import (
    ControllerConfig,
    ControlOutput,
    WalkingController,
)

GAITS = ("straight", "turn", "in-place", "paper")


@dataclass
class WalkConfig:
    """What to walk and how to simulate it.

    Attributes:
        robot: Robot description name.
        gait: One of ``straight``, ``turn``, ``in-place``, ``paper``
            (ignored when ``plan`` is given).
        steps: Number of steps (straight, turn, paper).
        step_length: Step length, in [m] (straight, paper).
        turn_angle: Total heading change of the turn gait, in [rad].
        duration: Stepping duration of the in-place gait, in [s].
        plan: A custom footstep plan (overrides gait).
        dt: Plant time step, in [s].
        control_dt: Control period, in [s]; a multiple of ``dt``
            (plant substeps).
        mu: Ground friction coefficient of the plant.
        settle_time: Time simulated at rest after the plan ends, in [s].
        controller: Controller setting overrides (see
            :class:`~wbc.walking_controller.ControllerConfig`).
    """

    robot: str = "talos_reduced"
    gait: str = "straight"
    steps: int = 10
    step_length: float = 0.25
    turn_angle: float = math.pi / 2
    duration: float = 20.0
    plan: FootstepPlan | None = None
    dt: float = 1e-3
    control_dt: float = 1e-3
    mu: float = 0.8
    settle_time: float = 1.0
    controller: dict[str, Any] = field(default_factory=dict)


@dataclass
class WalkResult:
    """Outcome of a simulated walk.

    Attributes:
        fell: Whether the fall detector stopped the run.
        fall_reason: Why, or empty.
        summary: Summary figures (see :func:`summarize`).
        log: Recorded arrays, one row per control tick.
        run_dir: Folder written, or None.
    """

    fell: bool
    fall_reason: str
    summary: dict[str, Any]
    log: dict[str, np.ndarray]
    plan: FootstepPlan | None = None
    run_dir: Path | None = None


def build_plan(robot: RobotModel, config: WalkConfig) -> FootstepPlan:
    """The footstep plan that ``config`` asks for.

    Raises:
        InvalidConfig: Unknown gait.
    """
    from . import gaits

    if config.plan is not None:
        return config.plan
    if config.gait == "straight":
        return gaits.straight_plan(robot, n_steps=config.steps,
                                   step_length=config.step_length)
    if config.gait == "turn":
        return gaits.turn_plan(robot, total_yaw=config.turn_angle,
                               n_steps=config.steps)
    if config.gait == "in-place":
        return gaits.in_place_plan(robot, duration=config.duration)
    if config.gait == "paper":
        return gaits.paper_gait_plan(robot, n_steps=config.steps,
                                     step_length=config.step_length)
    raise InvalidConfig(
        f"Unknown gait '{config.gait}': expected one of {list(GAITS)}")


class FallDetector:
    """Base below a fraction of its start height, or tilt too large.

    Args:
        base_height0: Base height at the start, in [m].
        min_height_ratio: Fall below this fraction of ``base_height0``.
        max_tilt: Fall beyond this tilt of the base z axis, in [rad].
    """

    def __init__(self, base_height0: float, min_height_ratio: float = 0.6,
                 max_tilt: float = math.radians(30.0)):
        self.h0 = base_height0
        self.ratio = min_height_ratio
        self.max_tilt = max_tilt

    def check(self, q: np.ndarray) -> str:
        """Reason of a fall, or an empty string."""
        if q[2] < self.ratio * self.h0:
            return (f"base height {q[2]:.3f} m below "
                    f"{self.ratio:.0%} of its start {self.h0:.3f} m")
        # R[2, 2] of the base orientation, from its unit quaternion
        x, y = q[3], q[4]
        r22 = 1.0 - 2.0 * (x * x + y * y)
        tilt = math.acos(min(1.0, max(-1.0, r22)))
        if tilt > self.max_tilt:
            return (f"base tilt {math.degrees(tilt):.1f} deg over "
                    f"{math.degrees(self.max_tilt):.0f} deg")
        return ""


class Recorder:
    """Preallocated per-tick log of a walk."""

    def __init__(self, n: int, nq: int, nv: int, P: int):
        self.i = 0
        z = np.zeros
        self.arrays = {
            "t": z(n), "q": z((n, nq)), "v": z((n, nv)),
            "tau": z((n, nv - 6)), "com": z((n, 3)), "com_ref": z((n, 3)),
            "com_des": z((n, 3)), "zmp_ref": z((n, 2)), "zmp": z((n, 2)),
            "zmp_cmd": z((n, 2)), "contact_points": z((n, P, 3)),
            "contact_forces": z((n, P, 3)), "swing_target": z((n, 3)),
            "stance": z((n, 2), dtype=bool), "qp_time": z(n),
            "qp_status": z(n, dtype=int), "qp_iterations": z(n, dtype=int),
            "tick_time": z(n),
        }

    def add(self, t: float, q: np.ndarray, v: np.ndarray,
            out: ControlOutput, points: np.ndarray, forces: np.ndarray,
            zmp: np.ndarray, tick_time: float) -> None:
        """Record one control tick."""
        a, i = self.arrays, self.i
        a["t"][i] = t
        a["q"][i] = q
        a["v"][i] = v
        a["tau"][i] = out.tau
        a["com"][i] = out.com
        a["com_ref"][i] = out.com_ref
        a["com_des"][i] = out.com_des
        a["zmp_ref"][i] = out.zmp_ref
        a["zmp"][i] = zmp
        a["zmp_cmd"][i] = out.zmp_cmd
        a["contact_points"][i] = points
        a["contact_forces"][i] = forces
        a["swing_target"][i] = out.swing_target
        a["stance"][i] = [out.stance[s] for s in SIDES]
        a["qp_time"][i] = out.qp_time
        a["qp_status"][i] = out.qp_status
        a["qp_iterations"][i] = out.qp_iterations
        a["tick_time"][i] = tick_time
        self.i += 1

    def trimmed(self) -> dict[str, np.ndarray]:
        """Arrays cut to the ticks recorded."""
        return {k: v[:self.i] for k, v in self.arrays.items()}


def simulate(controller: WalkingController, plant: ContactPlant,
             duration: float, *, control_dt: float | None = None,
             progress: bool = False,
             on_tick: Callable[[int, dict[str, np.ndarray]], None]
             | None = None) -> tuple[dict[str, np.ndarray], str]:
    """Run the closed loop from the plant's current state.

    Args:
        controller: The walking controller (reset on the plant's state).
        plant: The contact plant, already reset.
        duration: Simulated time, in [s].
        control_dt: Control period, a multiple of ``plant.dt``; default
            ``plant.dt``.
        progress: Show a progress bar.
        on_tick: Called after each control tick with the tick index and
            the recorder's arrays (e.g. a live viewer).

    Returns:
        ``(log, fall_reason)``: the per-tick log and an empty string, or
        the reason of the fall that stopped the run.
    """
    dt = plant.dt
    control_dt = control_dt or dt
    sub = int(round(control_dt / dt))
    if sub < 1 or abs(sub * dt - control_dt) > 1e-9:
        raise InvalidConfig(
            f"control_dt {control_dt} s must be a multiple of the plant's "
            f"dt {dt} s")
    n = int(round(duration / control_dt)) + 1
    robot = controller.robot
    rec = Recorder(n, robot.nq, robot.nv, plant.contact_points.shape[0])
    q, v = plant.q, plant.v
    controller.reset(q, v)
    falls = FallDetector(float(q[2]))
    forces = plant.contact_forces
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n, unit="tick", desc="walk", mininterval=0.5)
    reason = ""
    for i in range(n):
        t = i * control_dt
        t0 = time.perf_counter()
        out = controller.step(t, q, v, forces)
        tick = time.perf_counter() - t0
        points = plant.contact_points
        rec.add(t, q, v, out, points, forces, plant.measured_zmp(), tick)
        if on_tick is not None:
            on_tick(i, rec.arrays)
        for _ in range(sub):
            res = plant.step(out.tau)
        q, v, forces = res.q, res.v, res.contact_forces
        if bar is not None:
            bar.update(1)
        reason = falls.check(q)
        if reason:
            reason = f"fell at t = {t:.3f} s: {reason}"
            break
    if bar is not None:
        bar.close()
    return rec.trimmed(), reason


def support_margin(zmp: np.ndarray, polygons: list[np.ndarray]) -> float:
    """Signed distance from a point to a convex polygon's edge, in [m].

    Positive inside. ``polygons`` holds one ccw polygon (M, 2).
    """
    poly = polygons[0]
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return float(np.min(np.einsum("ij,ij->i", poly - zmp, normals)))


def summarize(log: dict[str, np.ndarray], robot: RobotModel,
              plan: FootstepPlan, plant: ContactPlant,
              controller: WalkingController, mu: float) -> dict[str, Any]:
    """Summary figures of a walk (tracking, contacts, QP, torques).

    Returns:
        A JSON-able dict: COM and ZMP tracking RMS, final COM error, sole
        slip and tilt, friction cone excess, ZMP stability margin, torque
        ratio, QP statistics.
    """
    t = log["t"]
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
            robot.mass * 9.81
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
        pts_i = []
        for k, side in enumerate(SIDES):
            if loaded_feet[i, k]:
                M = data.oMf[robot.sole_frame_ids[side]]
                pts_i.append((corners @ M.rotation.T + M.translation)[:, :2])
        hull = convex_hull(np.vstack(pts_i))
        margins.append(support_margin(zmp[i], [hull]))
    margins_a = np.array(margins) if margins else np.array([np.nan])
    qp_time = log["qp_time"]
    status = log["qp_status"]
    final_com_ref = controller.com_reference.sample(plan.duration).c
    return {
        "duration_simulated": float(t[-1]) if len(t) else 0.0,
        "com_rms_error_x": float(np.sqrt(np.mean(e[:, 0] ** 2))),
        "com_rms_error_y": float(np.sqrt(np.mean(e[:, 1] ** 2))),
        "com_final_error": float(np.linalg.norm(
            com[-1, :2] - final_com_ref)),
        "com_final_speed": float(np.linalg.norm(
            np.diff(com[-2:, :2], axis=0)) / max(t[1] - t[0], 1e-9))
        if len(t) > 1 else 0.0,
        "zmp_rms_distance": float(np.sqrt(np.mean(dz ** 2)))
        if len(dz) else float("nan"),
        "zmp_margin_min": float(np.nanmin(margins_a)),
        "zmp_margin_median": float(np.nanmedian(margins_a)),
        "max_sole_slip": slip,
        "max_sole_tilt_deg": tilt,
        "friction_cone_max_excess": cone_excess,
        "tau_over_limit_max": float(tau_ratio.max()),
        "qp_failures": int(np.count_nonzero(status != 0)),
        "qp_cold_restarts": int(controller.qp.cold_restarts),
        "qp_time_median": float(np.median(qp_time)),
        "qp_time_p99": float(np.percentile(qp_time, 99)),
        "qp_iterations_median": float(np.median(log["qp_iterations"])),
        "qp_iterations_p99": float(np.percentile(log["qp_iterations"], 99)),
        "tick_time_median": float(np.median(log["tick_time"])),
        "tick_time_p99": float(np.percentile(log["tick_time"], 99)),
        "touchdown_delays": [float(x) for x in controller.touchdown_delays],
        "early_touchdowns": controller.early_touchdowns,
    }


def run_walk(config: WalkConfig | None = None,
             out_dir: str | Path | None = None, *, progress: bool = False,
             plots: bool = True, replay: bool = True,
             on_tick: Callable | None = None,
             initial_velocity: np.ndarray | None = None) -> WalkResult:
    """Build robot, plan, controller and plant, walk, and record.

    Args:
        config: What to walk; defaults to walk (a), 10 steps straight.
        out_dir: Folder for ``run.npz``, ``run.json``, plots and
            ``replay.html``; nothing written when None.
        progress: Show a progress bar.
        plots: Write the PNG plots (needs ``out_dir``).
        replay: Write ``replay.html`` (needs ``out_dir``).
        on_tick: Per-tick callback, see :func:`simulate`.
        initial_velocity: Start velocity (nv,) instead of rest, e.g. a
            push of the base, in [m/s] and [rad/s].

    Returns:
        The walk's outcome and log.
    """
    config = config or WalkConfig()
    robot = load_robot(config.robot)
    plan = build_plan(robot, config)
    ctrl_cfg = ControllerConfig.for_robot(robot, config.controller)
    controller = WalkingController(robot, plan, ctrl_cfg,
                                   dt=config.control_dt)
    plant = ContactPlant(robot, dt=config.dt, mu=config.mu,
                         armature=ctrl_cfg.armature)
    q0, v0 = robot.reference_state()
    if initial_velocity is not None:
        v0 = np.asarray(initial_velocity, dtype=float)
    plant.reset(q0, v0)
    wall0 = time.perf_counter()
    try:
        log, reason = simulate(
            controller, plant, plan.duration + config.settle_time,
            control_dt=config.control_dt, progress=progress,
            on_tick=on_tick)
    except QpInfeasible as exc:
        raise QpInfeasible(f"walk stopped: {exc}", exc.status,
                           exc.details) from exc
    wall = time.perf_counter() - wall0
    summary = summarize(log, robot, plan, plant, controller, config.mu)
    summary["wall_time"] = wall
    summary["real_time_factor"] = summary["duration_simulated"] / wall \
        if wall > 0 else float("nan")
    log["tau_max"] = robot.tau_max
    result = WalkResult(fell=bool(reason), fall_reason=reason,
                        summary=summary, log=log, plan=plan)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        # numpy's stub has allow_pickle: bool next to **kwds: ArrayLike, so
        # mypy checks a **dict of arrays against allow_pickle too
        np.savez_compressed(out / "run.npz", **log)  # type: ignore[arg-type]
        gains = {k: v for k, v in asdict(ctrl_cfg).items() if k != "qp"}
        meta = {
            "robot": robot.name, "dt": config.control_dt,
            "plant_dt": config.dt, "mu": config.mu,
            "gait": config.gait if config.plan is None else "custom",
            "fell": result.fell, "fall_reason": reason,
            "footprints": plan_footprints(plan),
            "plan": plan.to_dict(), "gains": gains,
            "qp": asdict(ctrl_cfg.qp),
            "joint_names": list(robot.model.names)[2:],
            "omega2": controller.omega2,
            "com_height": controller.com_height,
            "summary": summary,
        }
        (out / "run.json").write_text(json.dumps(meta, indent=2))
        result.run_dir = out
        if plots:
            from .plots import write_walk_plots
            write_walk_plots(out)
        if replay:
            from .visualization import write_replay_html
            write_replay_html(out)
    return result


def plan_footprints(plan: FootstepPlan) -> list[dict[str, Any]]:
    """Every foothold of a plan as JSON-able dicts.

    Keys: side, x, y, yaw (sole frame pose, in [m] and [rad]), t_land.
    """
    out = []
    for item in plan.footholds_sequence():
        side, fh, t_land = item[0], item[1], item[2]
        out.append({"side": side, "x": fh.x, "y": fh.y, "yaw": fh.yaw,
                    "t_land": t_land})
    return out
