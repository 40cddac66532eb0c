"""Wiring a walk: robot, plan, controller and plant from a configuration.

:func:`build_walk` builds everything a :class:`~wbc.app.config.WalkConfig`
describes (the one place where a walk is wired: ``run_walk``, the
benchmarks and the scripts use it); :func:`run_walk` runs it with
:func:`~wbc.simulation.loop.simulate` and writes the run folder
(``run.npz``, ``run.json`` by :func:`~wbc.simulation.run_file.write_run`,
plots, ``replay.html``), also when the run stops early.
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..control.contact_observer import ContactObserver
from ..control.estimator import StateEstimator
from ..control.sensed_controller import SensedController
from ..control.settings import ControllerConfig
from ..control.velocity_follower import VelocityFollower
from ..control.walking_controller import WalkingController
from ..exceptions import InvalidConfig, Terminated, WbcError
from ..model.robot import RobotModel, load_robot
from ..model.sensor_specs import robot_sensors
from ..planning.footstep_plan import FootstepPlan
from ..planning.gaits import Timing
from ..planning.velocity import Cadence, VelocityLimits
from ..simulation.estimation import estimate_errors
from ..simulation.footholds import taken_footholds
from ..simulation.loop import StateNoise, control_ticks, simulate
from ..simulation.metrics import summarize
from ..simulation.plants import Plant, make_plant
from ..simulation.run_file import (
    RecordedRun,
    Recorder,
    check_run_size,
    plan_footprints,
    write_run,
)
from ..simulation.sensors import SensorModel
from ..simulation.stance import start_state
from ..terrain import Terrain
from .config import (
    FRAME_ALIASES,
    GAITS,
    MAX_PUSH_DELTA_V,
    Push,
    WalkConfig,
    push_frame,
)
from .outputs import Output, claim_output

#: Steps of the straight and paper gaits when none are given.
DEFAULT_STEPS = 10


@dataclass
class WalkResult:
    """Outcome of a simulated walk.

    Attributes:
        fell: Whether the fall detector stopped the run.
        fall_reason: Why, or empty.
        summary: Summary figures (see :func:`summarize`).
        log: Recorded arrays, one row per control tick.
        plan: The footstep plan walked.
        run_dir: Folder written, or None.
        status: ``completed`` or ``fell`` (a run that raises returns no
            result; its ``run.json`` says ``error`` or ``interrupted``).
    """

    fell: bool
    fall_reason: str
    summary: dict[str, Any]
    log: dict[str, np.ndarray]
    plan: FootstepPlan | None = None
    run_dir: Path | None = None
    status: str = "completed"


@dataclass(frozen=True)
class Walk:
    """A walk wired and ready to run: what :func:`build_walk` returns.

    Its duration is fixed when it is built (the plan and
    ``config.settle_time``), and the recorder sized from it: a walk is
    never lengthened afterwards (:meth:`simulate` may stop it sooner).

    Attributes:
        config: What to walk.
        robot: The robot simulated.
        plan: The footstep plan.
        controller_config: The controller's settings.
        controller: The walking controller.
        plant: The plant (engine ``config.plant``), reset at the start
            state.
        duration: Simulated time (plan and settle time), in [s].
        n_ticks: Control ticks of the run.
        max_run_bytes: Cap on the run's log, in [bytes] (None: default).
    """

    config: WalkConfig
    robot: RobotModel
    plan: FootstepPlan
    controller_config: ControllerConfig
    controller: WalkingController
    plant: Plant
    duration: float
    n_ticks: int
    max_run_bytes: int | None = None

    def recorder(self) -> Recorder:
        """An empty recorder sized for the run."""
        return Recorder(self.n_ticks, self.robot.nq, self.robot.nv,
                        self.plant.contact_points.shape[0],
                        self.max_run_bytes,
                        estimated=self.config.state == "estimated")

    def simulate(self, *, progress: bool = False,
                 on_tick: Callable | None = None,
                 recorder: Recorder | None = None,
                 until: float | None = None
                 ) -> tuple[dict[str, np.ndarray], str]:
        """Run the closed loop, see :func:`~wbc.simulation.loop.simulate`.

        Args:
            progress: Show a progress bar.
            on_tick: Per-tick callback.
            recorder: Where the ticks go (default: a new one).
            until: Stop at this time instead of :attr:`duration`, in [s]
                (at most :attr:`duration`).

        Returns:
            ``(log, fall_reason)``.

        Raises:
            InvalidConfig: ``until`` past the walk's duration.
        """
        config = self.config
        if until is not None and not until <= self.duration:
            raise InvalidConfig(
                f"walk until t = {until:g} s: expected at most its duration "
                f"{self.duration:g} s (a walk's duration is fixed when it "
                "is built: lengthen it with settle_time)")
        controller, sensors = self._state_source()
        return simulate(controller, self.plant,
                        self.duration if until is None else until,
                        control_dt=config.control_dt,
                        progress=progress, on_tick=on_tick,
                        recorder=recorder,
                        noise=StateNoise(config.noise_q, config.noise_v,
                                         config.noise_seed),
                        torque_delay=config.torque_delay,
                        sensors=sensors)

    def _state_source(self) -> tuple[Any, SensorModel | None]:
        """The controller the loop steps and the sensors it reads.

        The walking controller on the true state, or (``state =
        "estimated"``) on the robot's sensors through the estimator
        (seeded by ``noise_seed``).
        """
        config = self.config
        if config.state != "estimated":
            return self.controller, None
        gravity = np.asarray(self.plant.common.gravity)
        # the sensors as scaled; the estimator keeps the description's
        # noise model
        spec = robot_sensors(self.robot, "to measure the state").scaled(
            config.sensor_noise_scale, config.sensor_bias_scale,
            config.sensor_latency)
        sensors = SensorModel(self.robot, config.control_dt,
                              seed=config.noise_seed, spec=spec,
                              gravity=gravity)
        est_config = self.controller_config.estimator
        estimator = StateEstimator(self.robot, est_config,
                                   self.robot.description.sensors, gravity)
        observer = (None if estimator.has_force_sensors else
                    ContactObserver(self.robot, est_config.observer_gain,
                                    config.control_dt))
        return SensedController(self.controller, estimator, observer,
                                est_config.land_from_stance), sensors


def _steps(config: WalkConfig) -> int:
    """Steps of the straight and paper gaits (None: 10)."""
    return DEFAULT_STEPS if config.steps is None else config.steps


def build_plan(robot: RobotModel, config: WalkConfig) -> FootstepPlan:
    """The footstep plan that ``config`` asks for.

    Raises:
        InvalidConfig: Unknown gait; a turn with fewer steps than its
            angle needs; stairs whose tread no sole fits on.
    """
    from ..planning import gaits

    if config.plan is not None:
        return config.plan
    timing = gaits.Timing(config.single_support, config.double_support)
    terrain = walk_terrain(config)
    if config.gait == "straight" and not terrain.flat:
        # the straight gait follows the terrain: each sole on one patch
        _check_tread(robot, config)
        return gaits.terrain_plan(robot, terrain,
                                  step_length=config.step_length,
                                  timing=timing)
    if config.gait == "straight":
        return gaits.straight_plan(robot, n_steps=_steps(config),
                                   step_length=config.step_length,
                                   timing=timing)
    if config.gait == "turn":
        return _turn_plan(robot, config, timing)
    if config.gait == "in-place":
        return gaits.in_place_plan(robot,
                                   duration=config.stepping_duration,
                                   timing=timing)
    if config.gait == "velocity":
        if not terrain.flat:
            # a terrain the straight gait cannot cross (a tread too short
            # or out of reach, a rise beyond the robot's): refused here,
            # with the straight gait's line
            _check_tread(robot, config)
            gaits.terrain_plan(robot, terrain, timing=timing)
            # the CoM height reference crouches over the standing plan's
            # initial double support: as long as the terrain walk's
            return gaits.standing_plan(
                robot, duration=config.stepping_duration,
                initial=timing.initial_double_support)
        # standing until the commands replan it (VelocityFollower)
        return gaits.standing_plan(robot, duration=config.stepping_duration)
    if config.gait == "paper":
        # the paper's gait has its own timing (T0 = 1 s)
        return gaits.paper_gait_plan(
            robot, n_steps=_steps(config),
            step_length=gaits.default_step_length(robot,
                                                  config.step_length))
    raise InvalidConfig(
        f"Unknown gait '{config.gait}': expected one of {list(GAITS)}")


def _turn_plan(robot: RobotModel, config: WalkConfig,
               timing: Timing) -> FootstepPlan:
    """The turn, or the fewest steps its angle needs when too few.

    Raises:
        InvalidConfig: Fewer steps than the turn needs
            (:func:`~wbc.planning.gaits.min_turn_steps`), naming it.
    """
    from ..exceptions import InvalidFootstepPlan
    from ..planning import gaits

    angle = config.turn
    steps = config.steps if config.steps is not None else \
        gaits.default_turn_steps(robot.description, angle)
    failed: InvalidFootstepPlan | None = None
    if abs(angle) <= gaits.MAX_TURN_STEP * (steps - 1):
        try:
            return gaits.turn_plan(robot, total_yaw=angle, n_steps=steps,
                                   timing=timing)
        except InvalidFootstepPlan as exc:
            failed = exc
    need = gaits.min_turn_steps(robot, angle)
    if need <= steps and failed is not None:
        raise failed
    deg = f"{math.degrees(angle):g} deg"
    why = (f"fewer make the soles overlap or turn more than "
           f"{math.degrees(gaits.MAX_TURN_STEP):g} deg a step")
    if config.steps is None:
        raise InvalidConfig(
            f"WalkConfig turn_angle: a turn of {deg} needs at least {need} "
            f"steps on {robot.name} ({why}), more than its default "
            f"{steps}; give the steps", key="turn_angle")
    raise InvalidConfig(
        f"WalkConfig steps: a turn of {deg} needs at least {need} steps on "
        f"{robot.name} ({why}), got {steps}", key="steps")


def _check_tread(robot: RobotModel, config: WalkConfig) -> None:
    """Stairs whose tread holds a sole with the planner's margins.

    Raises:
        InvalidConfig: A tread shorter than the sole plus twice the
            planner's margin (:data:`~wbc.planning.gaits.FOOTHOLD_MARGIN`).
    """
    from ..planning.gaits import FOOTHOLD_MARGIN

    table = config.terrain
    if table.kind != "stairs":
        return
    sole = robot.description.sole_x[1] - robot.description.sole_x[0]
    least = sole + 2 * FOOTHOLD_MARGIN
    if table.tread < least:
        raise InvalidConfig(
            f"WalkConfig terrain: a {table.tread:g} m tread is shorter "
            f"than {robot.name}'s {sole:.3g} m sole plus the planner's "
            f"{FOOTHOLD_MARGIN:g} m margin at each edge: expected a tread "
            f"of at least {least:.3f} m", key="terrain")


def walk_terrain(config: WalkConfig) -> Terrain:
    """The ground of a walk: its ``[terrain]`` table's (default flat)."""
    return config.terrain.build()


def velocity_follower(robot: RobotModel, config: WalkConfig
                      ) -> VelocityFollower:
    """The follower of ``config.commands`` at the walk's timing."""
    from ..planning.gaits import default_timing

    ss, ds = default_timing(robot, config.single_support,
                            config.double_support)
    limits = VelocityLimits.for_robot(robot, ss, ds)
    cadence = Cadence.for_robot(robot, config.single_support,
                                config.double_support)
    return VelocityFollower(limits, ss, ds, config.commands,
                            cadence=cadence, terrain=walk_terrain(config))


def build_walk(config: WalkConfig | None = None, *,
               robot: RobotModel | None = None,
               controller_robot: RobotModel | None = None,
               points_per_foot: int = 4,
               initial_velocity: npt.ArrayLike | None = None,
               max_run_bytes: int | None = None) -> Walk:
    """Wire a walk: robot, plan, controller, plant reset at the start.

    The run's size is checked before the long parts are built: a log over
    the cap is refused up front.

    Args:
        config: What to walk; defaults to walk (a), 10 steps straight.
        robot: The robot to simulate, e.g. with locked joints; default
            ``load_robot(config.robot)``.
        controller_robot: The robot the controller models (e.g. more
            contact points per sole); default ``robot``.
        points_per_foot: Contact points per sole in the plant (4 or 8).
        initial_velocity: Start velocity (nv,) instead of rest, e.g. a
            push of the base, in [m/s] and [rad/s].
        max_run_bytes: Cap on the run's log, in [bytes]; default
            :func:`~wbc.simulation.run_file.max_run_bytes`.

    Returns:
        The wired walk.

    Raises:
        InvalidConfig: Unknown gait, ``control_dt`` not a multiple of
            ``dt``, a log over the cap, or a push on an unknown frame.
    """
    config = config or WalkConfig()
    robot = robot or load_robot(config.robot)
    n_points = 2 * points_per_foot
    if config.plan is None and config.gait == "in-place":
        # a long in-place plan takes long to build: check its size first
        n, _ = control_ticks(config.stepping_duration + config.settle_time,
                             config.control_dt, config.dt)
        check_run_size(n, robot.nq, robot.nv, n_points, max_run_bytes)
    plan = build_plan(robot, config)
    duration = plan.duration + config.settle_time
    n, _ = control_ticks(duration, config.control_dt, config.dt)
    check_run_size(n, robot.nq, robot.nv, n_points, max_run_bytes)
    ctrl_cfg = config.controller_config()  # resolved once, by the config
    config.check_reach(robot, ctrl_cfg)
    terrain = walk_terrain(config)
    controller = WalkingController(controller_robot or robot, plan, ctrl_cfg,
                                   dt=config.control_dt,
                                   terrain=None if terrain.flat else terrain)
    if config.plan is None and config.gait == "velocity":
        controller.follow(velocity_follower(robot, config))
    plant = make_plant(config.plant, robot, dt=config.dt, mu=config.mu,
                       points_per_foot=points_per_foot,
                       armature=ctrl_cfg.armature, terrain=terrain)
    q0, v0 = start_state(robot, terrain)
    if initial_velocity is not None:
        v0 = np.asarray(initial_velocity, dtype=float)
    plant.reset(q0, v0)
    for push in _checked_pushes(config, robot, duration):
        plant.add_external_wrench(push_frame(robot.description, push.frame),
                                  push.force(), push.t, push.duration)
    return Walk(config=config, robot=robot, plan=plan,
                controller_config=ctrl_cfg, controller=controller,
                plant=plant, duration=duration, n_ticks=n,
                max_run_bytes=max_run_bytes)


def _checked_pushes(config: WalkConfig, robot: RobotModel,
                    duration: float) -> tuple[Push, ...]:
    """The walk's pushes, each inside the walk and physically plausible.

    Raises:
        InvalidConfig: A push that starts at or after the walk's end, an
            impulse giving the robot more than :data:`MAX_PUSH_DELTA_V`,
            or an unknown frame (the aliases and body frames listed).
    """
    model = robot.model
    for push in config.pushes:
        what = (f"push at t = {push.t:g} s of {push.impulse:g} N s")
        if push.t >= duration:
            raise InvalidConfig(
                f"{what}: expected a start before the walk's end at "
                f"{duration:g} s (plan and settling), got {push.t:g} s",
                key="pushes")
        dv = push.impulse / robot.mass
        if dv > MAX_PUSH_DELTA_V:
            raise InvalidConfig(
                f"{what}: expected at most {MAX_PUSH_DELTA_V:g} m/s of "
                f"velocity change for the {robot.mass:.1f} kg robot "
                f"({MAX_PUSH_DELTA_V * robot.mass:.0f} N s), got "
                f"{dv:.3g} m/s", key="pushes")
        frame = push_frame(robot.description, push.frame)
        if not model.existFrame(frame):
            bodies = [f.name for f in model.frames
                      if f.type == pin.FrameType.BODY]
            raise InvalidConfig(
                f"{what}: unknown frame '{push.frame}'; expected one of "
                f"{sorted(FRAME_ALIASES)} or a body frame of "
                f"{robot.name}: {bodies}", key="pushes")
    return config.pushes


def push_records(config: WalkConfig, robot: RobotModel
                 ) -> list[dict[str, Any]]:
    """The pushes of a walk as ``run.json`` records.

    Keys: ``t`` and ``duration`` in [s], ``impulse`` in [N.s],
    ``direction_deg``, ``delta_v`` (impulse / mass) in [m/s], ``frame``
    (the frame pushed) and ``force`` (world frame, in [N]).
    """
    return [{"t": p.t, "duration": p.duration, "impulse": p.impulse,
             "direction_deg": p.direction_deg,
             "delta_v": p.impulse / robot.mass,
             "frame": push_frame(robot.description, p.frame),
             "force": list(p.force())} for p in config.pushes]


def run_walk(config: WalkConfig | None = None,
             out_dir: str | Path | Output | None = None, *,
             force: bool = False, progress: bool = False,
             plots: bool = True, replay: bool = True,
             on_tick: Callable | None = None,
             initial_velocity: np.ndarray | None = None,
             max_run_bytes: int | None = None,
             on_build: Callable[[Walk], None] | None = None) -> WalkResult:
    """Build robot, plan, controller and plant, walk, and record.

    A run that stops early still writes its folder: at a fall (the result
    says so), and when the loop raises a :class:`~wbc.exceptions.WbcError`
    (e.g. ``QpInfeasible``, ``SimulationDiverged``) or is interrupted
    (``KeyboardInterrupt``, or :class:`~wbc.exceptions.Terminated` for a
    SIGTERM), ``run.npz`` holds the ticks recorded until then,
    ``run.json`` the status, reason and time of the stop, and the plots
    and replay are written when asked; then the exception is raised
    again, its message saying where the run was saved.

    Args:
        config: What to walk; defaults to walk (a), 10 steps straight.
        out_dir: Folder for ``run.npz``, ``run.json``, plots and
            ``replay.html`` (claimed by
            :func:`~wbc.app.outputs.claim_output` before anything runs,
            or already claimed); nothing written when None.
        force: Replace an earlier run in ``out_dir`` (only its files).
        progress: Show a progress bar.
        plots: Write the PNG plots (needs ``out_dir``).
        replay: Write ``replay.html`` (needs ``out_dir``).
        on_tick: Per-tick callback, see :func:`simulate`.
        initial_velocity: Start velocity (nv,) instead of rest, e.g. a
            push of the base, in [m/s] and [rad/s].
        max_run_bytes: Cap on the run's in-memory log, in [bytes]; default
            :func:`~wbc.simulation.run_file.max_run_bytes` (2 GiB, or
            ``WBC_MAX_RUN_BYTES``).
        on_build: Called with the wired :class:`Walk` before it runs
            (e.g. to keep its controller and change its velocity command
            from ``on_tick``).

    Returns:
        The walk's outcome and log.

    Raises:
        InvalidConfig: A bad configuration, an output folder that
            cannot be written or holds something else than an earlier run
            (see :func:`~wbc.app.outputs.claim_output`), or a log over the
            cap (refused before anything runs).
        WbcError: Raised by the loop, after the run folder is written.
        KeyboardInterrupt: Likewise (also a SIGTERM, ``Terminated``).
    """
    out = out_dir if isinstance(out_dir, Output) or out_dir is None \
        else claim_output(out_dir, "walk", force=force,
                          option="output folder")
    walk = build_walk(config, initial_velocity=initial_velocity,
                      max_run_bytes=max_run_bytes)
    if on_build is not None:
        on_build(walk)
    rec = walk.recorder()
    stop: WbcError | KeyboardInterrupt | None = None
    reason = ""
    wall0 = time.perf_counter()
    try:
        _, reason = walk.simulate(progress=progress, on_tick=on_tick,
                                  recorder=rec)
    except (WbcError, KeyboardInterrupt) as exc:
        stop = exc
    wall = time.perf_counter() - wall0
    log = rec.trimmed()
    stop_time = float(log["t"][-1]) if len(log["t"]) else None
    if stop is None:
        status = "fell" if reason else "completed"
        stop_reason = reason
    elif isinstance(stop, Terminated):
        status, stop_reason = "interrupted", "SIGTERM"
    elif isinstance(stop, KeyboardInterrupt):
        status, stop_reason = "interrupted", "KeyboardInterrupt"
    else:
        status, stop_reason = "error", f"{type(stop).__name__}: {stop}"
    robot, plan, controller = walk.robot, walk.plan, walk.controller
    try:
        summary = summarize(log, robot, plan, walk.plant,
                            controller.statistics(), walk.config.mu,
                            controller.dt)
    except Exception as exc:
        if stop is None:
            raise
        summary = {"error": f"no summary of the stopped run: {exc}"}
    follower = controller.follower
    if follower is not None and follower.held is not None:
        # the terrain stopped the command: at the last safe foothold
        summary["velocity_held"] = (f"at t = {follower.held[0]:.3f} s: "
                                    f"{follower.held[1]}")
    if "q_est" in log and len(log["t"]):
        # the estimate against the truth (judgements stay on the truth)
        summary["estimate"] = estimate_errors(log["q"], log["v"],
                                              log["q_est"], log["v_est"])
    summary["wall_time"] = wall
    summary["real_time_factor"] = \
        summary.get("duration_simulated", 0.0) / wall \
        if wall > 0 else float("nan")
    log["tau_max"] = robot.tau_max
    result = WalkResult(fell=bool(reason), fall_reason=reason,
                        summary=summary, log=log, plan=plan, status=status)
    if out is not None:
        if isinstance(stop, KeyboardInterrupt) and progress:
            views = " and its views" if plots or replay else ""
            print(f"walk interrupted at t = {stop_time or 0.0:.3f} s: "
                  f"writing the run{views} in {out.path}/ (Ctrl-C again "
                  "skips the views)", file=sys.stderr, flush=True)
        try:
            meta = _run_meta(walk, result, stop_reason, stop_time)
            with out.open() as folder:
                # run.npz and run.json are always whole: a Ctrl-C (or a
                # SIGTERM) there waits until they are written, then skips
                # the views
                with _signals_deferred() as caught:
                    write_run(folder, log, meta)
                # the views draw from the log in memory (no second copy)
                interrupt = _write_views(
                    RecordedRun(folder, log, meta), plots and not caught,
                    replay and not caught, stopped=stop is not None)
        except Exception as exc:
            if stop is None:
                raise
            # the stop's own exception is the one to raise
            warnings.warn(f"the stopped run could not be saved in "
                          f"{out.path}: {exc}", stacklevel=2)
        else:
            result.run_dir = out.path
            if stop is None and caught:
                stop = Terminated() if signal.SIGTERM in caught \
                    else KeyboardInterrupt()
            elif stop is None and interrupt is not None:
                stop = interrupt
    if stop is None:
        return result
    at = f"t = {stop_time:.3f} s" if stop_time is not None else ""
    if result.run_dir is not None:
        saved = (f"the run until then ({at or 'no tick recorded'}) is in "
                 f"{result.run_dir}/")
    else:
        saved = f"stopped at {at}" if at else "stopped before its first tick"
    if isinstance(stop, KeyboardInterrupt):
        if progress:
            print(f"walk interrupted: {saved}", file=sys.stderr, flush=True)
    elif stop.args and isinstance(stop.args[0], str):
        stop.args = (f"walk stopped: {stop.args[0]}; {saved}",) \
            + stop.args[1:]
    raise stop


def _run_meta(walk: Walk, result: WalkResult, stop_reason: str,
              stop_time: float | None) -> dict[str, Any]:
    """Content of ``run.json`` (keys of :data:`RUN_JSON_KEYS`)."""
    config, ctrl_cfg = walk.config, walk.controller_config
    gains = {k: v for k, v in asdict(ctrl_cfg).items() if k != "qp"}
    return {
        "robot": walk.robot.name, "dt": config.control_dt,
        "plant_dt": config.dt, "mu": config.mu,
        "plant": walk.plant.settings(),
        "terrain": walk.plant.terrain.describe(),
        "gait": config.gait if config.plan is None else "custom",
        "state_source": config.state,
        "status": result.status, "stop_reason": stop_reason,
        "stop_time": stop_time, "ticks": len(result.log["t"]),
        "fell": result.fell, "fall_reason": result.fall_reason,
        "footprints": plan_footprints(walk.plan),
        "footholds_taken": taken_footholds(result.log, walk.robot),
        "pushes": push_records(config, walk.robot),
        "plan": walk.plan.to_dict(), "gains": gains,
        "qp": asdict(ctrl_cfg.qp),
        "joint_names": list(walk.robot.model.names)[2:],
        "omega2": walk.controller.omega2,
        "com_height": walk.controller.com_height,
        "summary": result.summary,
    }


@contextlib.contextmanager
def _signals_deferred() -> Iterator[list[int]]:
    """Hold Ctrl-C and SIGTERM while the block runs (main thread only).

    Yields:
        The signals caught during the block (empty: none); the caller
        decides what they then mean.
    """
    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, frame:
                                 caught.append(signum)) for s in held}
    try:
        yield caught
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _write_views(run: RecordedRun, plots: bool, replay: bool,
                 stopped: bool) -> KeyboardInterrupt | None:
    """Plots and replay of a written run; a stopped run only warns.

    Returns:
        The Ctrl-C (or SIGTERM) that stopped the views, or None (the run
        files are whole; the views written until then stay, a warning
        names the missing ones).
    """
    done: list[str] = []
    out = run.path
    try:
        if plots:
            from ..views.plots import write_walk_plots
            write_walk_plots(out, run=run)
            done.append("plots")
        if replay:
            from ..views.replay import write_replay_html
            write_replay_html(out, run=run)
            done.append("replay")
    except KeyboardInterrupt as exc:
        missing = [v for v, on in (("plots", plots), ("replay", replay))
                   if on and v not in done]
        warnings.warn(f"interrupted while writing the views: run.npz and "
                      f"run.json are whole, not written: "
                      f"{', '.join(missing)}", stacklevel=3)
        return exc
    except Exception as exc:
        if not stopped:
            raise
        warnings.warn(f"views of the stopped run in {out} not written: "
                      f"{exc}", stacklevel=3)
    return None
