"""Wiring a walk: robot, plan, controller and plant from a configuration.

:func:`run_walk` builds everything a :class:`~wbc.app.config.WalkConfig`
describes, runs :func:`~wbc.simulation.loop.simulate` and writes the run
folder (``run.npz``, ``run.json``, plots, ``replay.html``).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..control.walking_controller import ControllerConfig, WalkingController
from ..exceptions import InvalidConfig, QpInfeasible
from ..model.robot import RobotModel, load_robot
from ..planning.footstep_plan import FootstepPlan
from ..simulation.loop import simulate
from ..simulation.metrics import summarize
from ..simulation.plant import ContactPlant
from .config import GAITS, WalkConfig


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
    from ..planning import gaits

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
            from ..views.plots import write_walk_plots
            write_walk_plots(out)
        if replay:
            from ..views.visualization import write_replay_html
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
