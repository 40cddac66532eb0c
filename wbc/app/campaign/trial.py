"""One campaign trial: a pure function of its specification.

:func:`run_trial` builds the walk a trial specification describes (see
:data:`~wbc.app.campaign.spec.SPEC_KEYS`), runs it headless and returns
its outcome as a flat dict: the same specification gives the same outcome
on any worker (the state noise is seeded by the spec; the QP and plant
are deterministic, OpenMP and BLAS held to one thread). A trial that
falls, raises a
:class:`~wbc.exceptions.WbcError` or any other exception is an outcome
with its reason, never an exception. Only ``wall_time`` and ``worker``
differ between two runs of the same trial.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import socket
import time
import traceback
from typing import Any

import numpy as np
import pinocchio as pin

from ...exceptions import InvalidGains
from ...geometry import tilt_of_quaternion
from ...model.robot import RobotModel, load_robot
from ...planning import gaits
from ...planning.footstep_plan import FootstepPlan
from ...simulation.estimation import ESTIMATE_KEYS, estimate_errors
from ...simulation.metrics import RESPONSE_KEYS, push_response, summarize
from ..config import Push, WalkConfig
from ..walk import build_walk
from .trial_spec import TrialSpec

#: Outcome columns of a trial (besides its spec, id, wall time, worker).
OUTCOME_KEYS = (
    "outcome", "survived", "reason", "fall_time", "push_start",
    "simulated_time", "final_tilt_deg", "final_height_ratio",
    "gains_satisfy_19", "com_rms_error_x", "com_rms_error_y",
    "com_final_error", "zmp_rms_distance", "zmp_margin_min",
    "zmp_margin_median", "max_sole_slip", "qp_failures",
    "qp_cold_restarts", "qp_iterations_median", "qp_iterations_p99",
    "qp_time_median", "qp_time_p99", "push_delta_v", "robot_mass",
    "max_tilt_after_push_deg", "step_adaptations", "tick_time_max",
    "ticks_over_period") + RESPONSE_KEYS + tuple(
        f"estimate_{k}" for k in ESTIMATE_KEYS)
#: Outcome columns holding text (the others are numbers or flags).
TEXT_KEYS = ("outcome", "reason", "step_cut_rule", "torque_limited_legs",
             "torque_limited_upper")


def empty_outcome(reason: str = "") -> dict[str, Any]:
    """The outcome of a trial that produced none: an ``error``.

    Numbers NaN (the counters -1), text empty, ``reason`` as given.
    """
    out: dict[str, Any] = dict.fromkeys(OUTCOME_KEYS, math.nan)
    out.update(dict.fromkeys(TEXT_KEYS, ""))
    out.update(outcome="error", survived=False, reason=reason,
               gains_satisfy_19=True, qp_failures=-1, qp_cold_restarts=-1,
               ticks_over_period=-1)
    return out

#: Figures that depend on the machine's timing, not on the spec.
TIMING_KEYS = ("qp_time_median", "qp_time_p99", "tick_time_max",
               "ticks_over_period", "wall_time", "worker")
#: ProxQP's counters: whether a solve needs a cold restart, and its
#: iterations, are decided by residuals against thresholds, so the round-off
#: that differs between processes (memory alignment) can change them by one
#: while every physical figure agrees to 1e-6.
SOLVER_KEYS = ("qp_cold_restarts", "qp_iterations_median",
               "qp_iterations_p99")


@functools.lru_cache(maxsize=4)
def _nominal_robot(name: str) -> RobotModel:
    return load_robot(name)


def perturbed_robot(robot: RobotModel, mass_scale: float = 1.0,
                    torso_com_offset: float = 0.0) -> RobotModel:
    """The robot with model errors, for the plant.

    Args:
        robot: The nominal robot (not modified).
        mass_scale: Factor on every body's mass and rotational inertia.
        torso_com_offset: Shift of the torso body's CoM along the torso
            frame's x axis, in [m].

    Returns:
        A robot sharing ``robot``'s description with a changed model (the
        same object when nothing changes).
    """
    if mass_scale == 1.0 and torso_com_offset == 0.0:
        return robot
    model = pin.Model(robot.model)
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(
            inertia.mass * mass_scale, inertia.lever.copy(),
            inertia.inertia * mass_scale)
    if torso_com_offset:
        frame = model.frames[robot.frame_id(
            robot.description.torso_frame)]
        j = frame.parentJoint
        inertia = model.inertias[j]
        shift = frame.placement.rotation @ np.array(
            [torso_com_offset, 0.0, 0.0])
        model.inertias[j] = pin.Inertia(
            inertia.mass, inertia.lever + shift, inertia.inertia)
    return dataclasses.replace(robot, model=model)


def _plan(robot: RobotModel, spec: TrialSpec | dict[str, Any]
          ) -> FootstepPlan:
    """The trial's footstep plan (a flat record or its typed setup)."""
    spec = TrialSpec.of(spec)
    ss, ds = spec.single_support, spec.double_support
    if spec.scenario == "standing":
        return gaits.in_place_plan(
            robot, duration=spec.standing_time + 2 * (ss + ds) + 1.0,
            timing=gaits.Timing(ss, ds, spec.standing_time))
    return gaits.straight_plan(robot, n_steps=spec.steps,
                               step_length=spec.step_length,
                               timing=gaits.Timing(ss, ds))


def push_start(plan: FootstepPlan, spec: TrialSpec | dict[str, Any]
               ) -> float:
    """Start time of the trial's push, in [s].

    ``standing``: ``push_time``; ``mid_single_support`` and ``transfer``:
    the push centred on the middle of the swing of step ``push_step`` or
    of the double support before it; ``swing``: at ``push_swing_fraction``
    of that swing; ``after_touchdown``: ``touchdown_delay`` after its
    planned touchdown.

    Raises:
        ValueError: The plan has no step ``push_step``.
    """
    spec = TrialSpec.of(spec)
    phase = spec.push_phase
    if phase == "standing":
        return float(spec.push_time)
    swings = [ph for ph in plan.phases if ph.kind == "single"]
    k = spec.push_step
    if not 1 <= k <= len(swings):
        raise ValueError(f"push_step {k}: the plan has {len(swings)} "
                         "steps")
    swing = swings[k - 1]
    if phase == "mid_single_support":
        mid = 0.5 * (swing.t_start + swing.t_end)
        return mid - 0.5 * spec.push_duration
    if phase == "swing":
        return swing.t_start + spec.push_swing_fraction * (
            swing.t_end - swing.t_start)
    if phase == "transfer":
        i = plan.phases.index(swing)
        before = plan.phases[i - 1] if i > 0 else swing
        if before.kind != "double":
            raise ValueError(f"push_step {k}: no double support before "
                             "its swing")
        mid = 0.5 * (before.t_start + before.t_end)
        return mid - 0.5 * spec.push_duration
    return swing.t_end + spec.touchdown_delay


def _tilt_deg(q: np.ndarray) -> float:
    return math.degrees(tilt_of_quaternion(q[3:7]))


def run_trial(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one trial; never raises for the robot's or the walk's sake.

    Args:
        spec: A trial specification (keys of
            :data:`~wbc.app.campaign.spec.SPEC_KEYS`).

    Returns:
        The outcome (keys of :data:`OUTCOME_KEYS`) plus ``wall_time`` (in
        [s]) and ``worker`` (host and process). ``outcome`` is
        ``survived``, ``fell`` (fall detected, or tilted or sunk at the
        end) or ``error`` (an exception, named in ``reason``; its
        ``fall_time`` is the last tick simulated, NaN if none).
    """
    from threadpoolctl import threadpool_limits

    wall0 = time.perf_counter()
    out = empty_outcome()
    try:
        # one thread for OpenMP and BLAS, whatever the process's
        # defaults: the same floating-point sums in every process
        with threadpool_limits(limits=1):
            _run(spec, out)
    except Exception as exc:  # an outcome, not the campaign's end
        out["outcome"], out["survived"] = "error", False
        where = traceback.extract_tb(exc.__traceback__)[-1]
        out["reason"] = (f"{type(exc).__name__}: {exc} "
                         f"({os.path.basename(where.filename)}:"
                         f"{where.lineno})")[:500]
        out["fall_time"] = out["simulated_time"]  # where it stopped
    out["wall_time"] = time.perf_counter() - wall0
    out["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return out


def trial_walk(spec: dict[str, Any], out: dict[str, Any] | None = None
               ) -> tuple[Any, tuple[Push, ...]]:
    """The walk of a trial, built as long as it is judged, and its pushes.

    The walk lasts to the end of its plan and 1 s of settling, and at
    least the spec's ``horizon`` after the push ends: that time is the
    walk's settling (``settle_time``), so that the walk and its recorder
    are built that long.

    Args:
        spec: A trial specification.
        out: The outcome being filled (``push_start``,
            ``gains_satisfy_19``), or None.

    Returns:
        ``(walk, pushes)``.
    """
    out = {} if out is None else out
    setup = TrialSpec.of(spec)
    nominal = _nominal_robot(setup.robot)
    plant_robot = perturbed_robot(nominal, setup.mass_scale,
                                  setup.torso_com_offset)
    plan = _plan(nominal, setup)
    controller: dict[str, Any] = {}
    for key in ("gamma", "zeta"):
        if getattr(setup, key) is not None:
            controller[key] = getattr(setup, key)
    if controller:
        # judged, not refused: a trial may run gains outside (19)
        controller["check_gain_condition"] = False
    pushes: tuple[Push, ...] = ()
    settle = 1.0  # after the plan
    if setup.push_phase:
        t0 = push_start(plan, setup)
        out["push_start"] = t0
        pushes = (Push(t=t0, impulse=setup.push_impulse,
                       direction_deg=setup.push_direction_deg,
                       duration=setup.push_duration,
                       frame=setup.push_frame),)
        # judged at the end of the walk, never sooner than the horizon
        # after the push: a walk can fall seconds after a push it seemed
        # to have absorbed
        settle = max(settle, t0 + setup.push_duration + setup.horizon
                     - plan.duration)
    config = WalkConfig(
        robot=setup.robot, plan=plan, mu=setup.mu, settle_time=settle,
        controller=controller, pushes=pushes, noise_q=setup.noise_q,
        noise_v=setup.noise_v, noise_seed=setup.seed,
        torque_delay=setup.torque_delay,
        plant=setup.engine, state=setup.state,
        sensor_noise_scale=setup.sensor_noise_scale,
        sensor_bias_scale=setup.sensor_bias_scale,
        sensor_latency=setup.sensor_latency)
    if controller:
        checked = dataclasses.replace(config.controller_config(),
                                      check_gain_condition=True)
        try:
            checked.check_gains(
                nominal.description.walking_limits.com_height)
        except InvalidGains:
            out["gains_satisfy_19"] = False
    return build_walk(config, robot=plant_robot,
                      controller_robot=nominal), pushes


def _run(spec: dict[str, Any], out: dict[str, Any]) -> None:
    walk, pushes = trial_walk(spec, out)
    setup = TrialSpec.of(spec)
    nominal = _nominal_robot(setup.robot)
    plant_robot, plan = walk.robot, walk.plan
    rec = walk.recorder()
    try:
        _, reason = walk.simulate(recorder=rec)
    finally:
        log = rec.trimmed()
        if len(log["t"]):
            out["simulated_time"] = float(log["t"][-1])
    verdict = setup.survival.judge(log, reason)
    out["final_tilt_deg"] = verdict.final_tilt_deg
    out["robot_mass"] = nominal.mass
    if pushes:
        out["push_delta_v"] = setup.push_impulse / nominal.mass
        after = np.asarray(log["t"]) >= pushes[0].t
        if after.any():
            out["max_tilt_after_push_deg"] = max(
                _tilt_deg(qk) for qk in np.asarray(log["q"])[after])
        out.update(push_response(log, plant_robot,
                                 walk.controller.statistics(),
                                 pushes[0].t, pushes[0].duration))
    out["final_height_ratio"] = verdict.final_height_ratio
    summary = summarize(log, plant_robot, plan, walk.plant,
                        walk.controller.statistics(), setup.mu,
                        walk.controller.dt)
    for key in OUTCOME_KEYS:
        if key in summary:
            out[key] = summary[key]
    if "q_est" in log and len(log["t"]):
        # the estimate against the truth (NaN on the true state)
        errors = estimate_errors(log["q"], log["v"], log["q_est"],
                                 log["v_est"])
        out.update({f"estimate_{k}": errors[k] for k in ESTIMATE_KEYS})
    out.update(outcome=verdict.outcome, survived=verdict.survived,
               reason=verdict.reason)
    if reason:  # a detected fall: when it stopped the walk
        out["fall_time"] = float(log["t"][-1])
