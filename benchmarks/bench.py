r"""The wbc benchmark (issue 5): control tick, plant, TSID, scaling, solvers.

    python -m benchmarks --out out/bench   # from a source checkout's root
    wbc bench --out out/bench              # the same, from the same folder

Everything is measured during real closed-loop walks of Talos (controller
and contact plant, :func:`wbc.simulation.loop.simulate`, wired by
:func:`wbc.app.walk.build_walk` as ``wbc walk`` is), never in a synthetic
loop:

1. Walk (a), ``WalkConfig(gait="straight", steps=10, step_length=0.25)``
   at 1 kHz, run twice on the same (deterministic) walk:

   * **unwrapped**: plain :func:`~wbc.simulation.loop.simulate`; gives the tick
     total as ``simulate`` itself times it (log ``tick_time``) and the
     real-time factor (simulated time / wall time of ``simulate``);
   * **probed**: timed by parts through the controller's explicit timing
     hook (:mod:`wbc.control.timing`, ``simulate(timer=...)``): the total
     of ``WalkingController.step``, the model update (the tick's one
     Pinocchio pass), ``qp_assembly`` (QP matrices), ``qp_solve`` (the
     backend's solve, the solution check and the torques), the other
     parts the controller laps (``tick_ctl_<part>_...``: contacts,
     replanning, regulation, targets, ...) and the plant step. "Assembly"
     is the total minus model update minus solve, i.e. the QP's assembly
     plus the controller's own per-tick work, both also reported apart.
     The hook's own cost is visible as the difference of the probed and
     unwrapped totals.

   Ticks are split by the stance flags the QP used (both feet: double
   support; one: single support). The first tick (``qp.init``) and the
   three ticks whose QP is copied for the solver comparison are left out.
2. TSID (``benchmarks/tsid_talos.py``, built by
   ``bash benchmarks/build_tsid.sh``) ticked on the recorded states
   ``(q, v, stance)`` of the probed walk with the same task targets,
   interleaved tick by tick with a replay of our controller on the same
   recorded inputs (same machine load for both): the ratios wbc/TSID
   compare the two in that replay (:func:`tsid_side_by_side`).
3. Scaling: short walks (``--scaling-steps``) against the DoF count (arms
   locked, ``talos_reduced``, ``talos_full``), the contact points (4 and 8
   per foot, in the plant and in the controller) and the control period
   (1, 2, 5 ms with 1 ms plant substeps); ``scaling.png``.
4. QPs of the walk (a double-support, a single-support and a touchdown
   tick) solved by every qpsolvers backend (``benchmarks/solvers.py``).
5. A cProfile of a short walk (``profile.txt``).
6. Both plant engines in one run (``benchmarks/engines.py``): walk (a)
   on the Pinocchio plant and on MuJoCo (real-time factor), and each
   plant's step on the same recorded states, with ``mujoco.mj_step``
   alone beside it.

Writes ``DIR/bench.json`` (flat keys; times in [s]), ``DIR/tables.md``,
``DIR/scaling.png``, ``DIR/profile.txt`` and prints a table; with
``--doc MD`` also the section of ``MD`` between :data:`DOC_START` and
:data:`DOC_END` (the tables, the speed targets, the machine) and
``img/scaling.png`` beside it. Timings move
+-25 % between runs on shared machines: compare only within one run; no
test ever asserts a timing.
"""

from __future__ import annotations

import argparse
import cProfile
import importlib.metadata
import io
import math
import os
import platform
import pstats
import shutil
import subprocess
import sys
import time
from dataclasses import fields, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pinocchio as pin

from wbc.app import walk as app_walk
from wbc.app.cli import run_guarded, single_threaded_openmp
from wbc.app.cli_options import Parser, at_least
from wbc.app.config import WalkConfig
from wbc.app.outputs import claim_doc, claim_output
from wbc.control.biped_tasks import BipedTasks
from wbc.control.settings import ControllerConfig
from wbc.control.task_space_qp import TaskSpaceQp
from wbc.control.timing import TickTimes
from wbc.control.walking_controller import WalkingController
from wbc.model.robot import SIDES, RobotDescription, RobotModel, load_robot
from wbc.planning.gaits import MIN_STEPS
from wbc.schema import declared_default
from wbc.simulation.loop import control_ticks, simulate
from wbc.simulation.plant_base import sole_points
from wbc.simulation.plants import Plant
from wbc.simulation.run_file import json_text

from .compare import BASELINE

perf = time.perf_counter
PHASES = ("double", "single")
#: Parts of the tick, as keys ``tick_<part>_<phase>_<median|p99>``.
PARTS = ("model_update", "assembly", "assembly_qp", "assembly_controller",
         "qp_solve", "total", "total_unwrapped")


def walk_a(steps: int = 10) -> WalkConfig:
    """Walk (a) (``steps`` steps of 0.25 m, 1 kHz), on the true state.

    The state TSID's replay and the baseline commit tick on: the
    estimator's cost per tick is measured apart (docs/estimation.md).
    """
    return WalkConfig(gait="straight", steps=steps, step_length=0.25,
                      state="true")


# ----------------------------------------------------------------------
# robots and walks
def arm_joints(robot: RobotModel) -> list[str]:
    """Names of the arm and gripper joints (to lock)."""
    return [n for n in robot.model.names
            if n.startswith(("arm_", "gripper_"))]


class _EightPointDescription(RobotDescription):
    """A description whose sole has the plant's 8 points (corners, mids)."""

    @property
    def sole_corners_in_sole(self) -> np.ndarray:
        """Corners then edge midpoints, as ContactPlant(points_per_foot=8).

        Shape (8, 3).
        """
        corners = RobotDescription.sole_corners_in_sole.fget(  # type: ignore
            self)
        return sole_points(corners, 8)


def eight_point_robot(robot: RobotModel) -> RobotModel:
    """Same robot, its QP with 8 contact points per sole (the plant's)."""
    desc = robot.description
    eight = _EightPointDescription(
        **{f.name: getattr(desc, f.name) for f in fields(desc)})
    return replace(robot, description=eight)


def build_walk(robot: RobotModel, config: WalkConfig,
               points_per_foot: int = 4, controller_points: int = 4
               ) -> tuple[WalkingController, Plant, float]:
    """Controller and plant of a walk, wired by :func:`run_walk`'s wiring.

    Args:
        robot: The robot (may have locked joints).
        config: The walk (``config.robot`` is ignored).
        points_per_foot: Contact points per sole in the plant (4 or 8).
        controller_points: Contact points per sole in the QP (4 or 8).

    Returns:
        ``(controller, plant, duration)``, the plant reset at rest in the
        reference posture; duration in [s]. See
        :func:`wbc.app.walk.build_walk`.
    """
    walk = app_walk.build_walk(
        config, robot=robot, points_per_foot=points_per_foot,
        controller_robot=None if controller_points == 4
        else eight_point_robot(robot))
    return walk.controller, walk.plant, walk.duration


# ----------------------------------------------------------------------
# the probe
def qp_targets(tasks: BipedTasks, qp: TaskSpaceQp) -> dict[str, Any]:
    """The task targets the QP has this tick (for TSID), copied.

    ``com_acceleration`` is the CoM task's desired acceleration (its PD
    included); ``swing_*`` are None in double support.
    """
    swing = [s for s in SIDES if not qp.contacts[s].active]
    task = tasks.soles[swing[0]] if swing else None
    return {
        "com_acceleration": tasks.com.compute_reference(qp.state).copy(),
        "swing_side": swing[0] if swing else None,
        "swing_transform": task.transform if task else None,  # a copy
        "swing_velocity": task.velocity.copy() if task else None,
        "swing_acceleration": task.acceleration.copy() if task else None,
        "torso_rotation": tasks.torso.rotation.copy()}


class TickProbe:
    """The tick timed by parts through the controller's timing hook.

    A :class:`~wbc.control.timing.TickTimes` given to ``simulate``
    (``timer=``): the controller laps each part of its tick and the QP its
    assembly and solve (:mod:`wbc.control.timing`), the loop records the
    reset and the plant step. Nothing is replaced on the live objects.
    :meth:`on_tick` (``simulate``'s ``on_tick``) captures what the TSID
    comparison and the solver comparison need, after each tick.

    Args:
        controller: The live controller.
        substeps: Plant steps per control tick (the plant step is timed
            per tick: divided by it).
        capture_targets: Keep each tick's task targets (:func:`qp_targets`)
            and contact anchors (for TSID).
        capture_problems: Copy the QP of a touchdown tick, of the 30th
            tick after it (double support) and of the 100th tick of the
            first single support (``qp.problem()``); those ticks are
            marked in :attr:`excluded`.
    """

    def __init__(self, controller: WalkingController, substeps: int = 1,
                 capture_targets: bool = False,
                 capture_problems: bool = False):
        self.controller = controller
        self.times = TickTimes()
        self.substeps = substeps
        self.capture_targets = capture_targets
        self.capture_problems = capture_problems
        self.targets: list[Any] = []
        self.anchors: list[dict] = []
        self.problems: dict[str, dict] = {}
        self.excluded: set[int] = set()
        self._prev_stance: dict[str, bool] | None = None
        self._single_ticks = 0
        self._touchdown_tick = -1

    def on_tick(self, i: int, arrays: dict[str, np.ndarray]) -> None:
        """After tick ``i``: capture its targets and its QP, if asked."""
        ctrl = self.controller
        qp = ctrl.qp
        if self.capture_targets:
            self.targets.append(qp_targets(ctrl.tasks, qp))
            self.anchors.append({s: c.anchor for s, c in qp.contacts.items()})
        if self.capture_problems:
            self._capture(i, dict(zip(SIDES, map(bool, arrays["stance"][i]))))

    def _capture(self, k: int, stance: dict[str, bool]) -> None:
        prev = self._prev_stance
        self._prev_stance = dict(stance)
        both = all(stance.values())
        self._single_ticks = 0 if both else self._single_ticks + 1
        name = None
        if ("touchdown" not in self.problems and prev is not None
                and any(stance[s] and not prev[s] for s in SIDES)):
            name, self._touchdown_tick = "touchdown", k
        elif ("single" not in self.problems and not both
              and self._single_ticks == 100):
            name = "single"
        elif ("double" not in self.problems and both
              and self._touchdown_tick >= 0
              and k == self._touchdown_tick + 30):
            name = "double"
        if name is not None:
            prob: dict[str, Any] = dict(self.controller.qp.problem())
            prob["name"] = name
            self.problems[name] = prob
            self.excluded.add(k)

    @property
    def reset_time(self) -> float:
        """Wall time of the controller's reset, in [s]."""
        return self.times.before.get("reset", 0.0)

    @property
    def plant_step(self) -> np.ndarray:
        """Wall time of one plant step per tick, in [s]. Shape (N,)."""
        return self.times.array("plant_step") / self.substeps

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-tick times of the parts in [s], shape (N,).

        ``total`` (``WalkingController.step``), ``model_update``,
        ``assembly_qp``, ``qp_solve``, ``assembly`` (total - update -
        solve) and ``assembly_controller`` (the controller's own work),
        and each part the controller laps, as ``ctl_<part>``.
        """
        t = self.times
        total, u = t.array("total"), t.array("model_update")
        a, s = t.array("qp_assembly"), t.array("qp_solve")
        out = {"total": total, "model_update": u, "assembly_qp": a,
               "qp_solve": s, "assembly": total - u - s,
               "assembly_controller": total - u - a - s}
        for part in t.parts:
            if part not in ("total", "plant_step"):
                out[f"ctl_{part}"] = t.array(part)
        return out


def phase_masks(stance: np.ndarray, excluded: set[int] | None = None
                ) -> dict[str, np.ndarray]:
    """Double/single support masks over ticks, tick 0 and ``excluded`` off.

    Args:
        stance: Stance flags (left, right) per tick. Shape (N, 2).
        excluded: Tick indices to leave out.
    """
    keep = np.ones(len(stance), dtype=bool)
    keep[:1] = False
    for k in excluded or ():
        if k < len(keep):
            keep[k] = False
    n_down = stance.sum(axis=1)
    return {"double": keep & (n_down == 2), "single": keep & (n_down == 1)}


#: The ticks where the contact state switches: the first of single support
#: (a lift-off) and the first of double support after it (a touchdown).
SWITCHES = ("liftoff", "touchdown")


def switch_masks(stance: np.ndarray, excluded: set[int] | None = None
                 ) -> dict[str, np.ndarray]:
    """Masks of the :data:`SWITCHES` ticks (as :func:`phase_masks`)."""
    phases = phase_masks(stance, excluded)
    n_down = stance.sum(axis=1)
    change = np.r_[False, n_down[1:] != n_down[:-1]]
    return {"liftoff": change & phases["single"],
            "touchdown": change & phases["double"]}


def _stats(x: np.ndarray) -> tuple[float, float]:
    if len(x) == 0:
        return float("nan"), float("nan")
    return float(np.median(x)), float(np.percentile(x, 99))


def _put(res: dict, key: str, x: np.ndarray) -> None:
    res[f"{key}_median"], res[f"{key}_p99"] = _stats(np.asarray(x))


def probed_walk(robot: RobotModel, config: WalkConfig,
                points_per_foot: int = 4, controller_points: int = 4,
                duration: float | None = None,
                capture_targets: bool = False,
                capture_problems: bool = False) -> dict[str, Any]:
    """One walk with the probe; per-phase breakdown and plant step.

    Returns:
        ``stats`` (flat: ``tick_<part>_<phase>_<median|p99>``, counts,
        plant step, real-time factor, fell), ``probe``, ``log``,
        ``controller``, ``plant``.
    """
    ctrl, plant, dur = build_walk(robot, config, points_per_foot,
                                  controller_points)
    dur = dur if duration is None else duration
    sub = control_ticks(dur, config.control_dt, plant.dt)[1]
    probe = TickProbe(ctrl, sub, capture_targets, capture_problems)
    w0 = perf()
    log, reason = simulate(ctrl, plant, dur, control_dt=config.control_dt,
                           timer=probe.times, on_tick=probe.on_tick)
    wall = perf() - w0
    arr = probe.arrays()
    masks = phase_masks(log["stance"], probe.excluded)
    st: dict[str, Any] = {}
    for ph in PHASES:
        st[f"tick_count_{ph}"] = int(masks[ph].sum())
        for part in arr:
            _put(st, f"tick_{part}_{ph}", arr[part][masks[ph]])
    for sw, mask in switch_masks(log["stance"], probe.excluded).items():
        st[f"tick_count_{sw}"] = int(mask.sum())
        for part in arr:
            _put(st, f"tick_{part}_{sw}", arr[part][mask])
    _put(st, "plant_step", probe.plant_step)
    sim = len(log["t"]) * config.control_dt
    st.update(sim_time=sim, wall_time=wall,
              real_time_factor=sim / wall if wall > 0 else float("nan"),
              reset_time=probe.reset_time,
              tick_sum=float(arr["total"].sum()),
              plant_sum=float(np.sum(probe.plant_step) * sub),
              fell=bool(reason), fall_reason=reason,
              qp_failures=int(np.count_nonzero(log["qp_status"] != 0)),
              nv=int(robot.nv),
              qp_variables=int(getattr(ctrl.qp, "n", -1)),
              qp_equalities=int(getattr(ctrl.qp, "n_eq", -1)),
              qp_inequalities=int(getattr(ctrl.qp, "n_in", -1)),
              controller_points_per_foot=int(controller_points))
    return {"stats": st, "probe": probe, "log": log, "controller": ctrl,
            "plant": plant}


def unwrapped_walk(robot: RobotModel, config: WalkConfig,
                   duration: float | None = None) -> dict[str, Any]:
    """The same walk, nothing wrapped: ``simulate``'s own tick times."""
    ctrl, plant, dur = build_walk(robot, config)
    dur = dur if duration is None else duration
    w0 = perf()
    log, reason = simulate(ctrl, plant, dur, control_dt=config.control_dt)
    wall = perf() - w0
    masks = phase_masks(log["stance"])
    st: dict[str, Any] = {}
    for ph in PHASES:
        _put(st, f"tick_total_unwrapped_{ph}", log["tick_time"][masks[ph]])
    sim = len(log["t"]) * config.control_dt
    st.update(sim_time=sim, wall_time=wall,
              real_time_factor=sim / wall if wall > 0 else float("nan"),
              tick_sum=float(log["tick_time"].sum()), fell=bool(reason))
    return {"stats": st, "log": log}


def _loop_stats(robot: RobotModel, config: WalkConfig,
                duration: float | None, tag: str) -> dict[str, Any]:
    """One unwrapped walk's figures, keys ``<tag>_...``: tick and QP-solve
    medians per phase, tick p99, real-time factor, fell, QP failures, COM
    RMS error in x, y."""
    un = unwrapped_walk(robot, config, duration)
    log, st = un["log"], un["stats"]
    masks = phase_masks(log["stance"])
    out: dict[str, Any] = {}
    for ph in PHASES:
        out[f"{tag}_tick_{ph}_median"] = float(
            np.median(log["tick_time"][masks[ph]]))
        out[f"{tag}_qp_solve_{ph}_median"] = float(
            np.median(log["qp_time"][masks[ph]]))
    out[f"{tag}_tick_p99"] = float(np.percentile(log["tick_time"], 99))
    out[f"{tag}_real_time_factor"] = st["real_time_factor"]
    out[f"{tag}_fell"] = st["fell"]
    out[f"{tag}_qp_failures"] = int(np.count_nonzero(log["qp_status"] != 0))
    out[f"{tag}_com_rms_xy"] = float(np.sqrt(np.mean(
        (log["com"][:, :2] - log["com_ref"][:, :2]) ** 2)))
    return out


#: The backends walked in the loop by :func:`backends_in_the_loop`.
LOOP_BACKENDS = ("proxqp", "daqp_core", "daqp")


def backends_in_the_loop(robot: RobotModel, config: WalkConfig,
                         duration: float | None = None,
                         say: Callable[[str], None] = print
                         ) -> dict[str, Any]:
    """Walk (a) with each QP backend in the loop, back to back.

    Same walk, same tolerances; :data:`LOOP_BACKENDS` in turn, twice, so
    that a drift of the machine's speed shows. Keys
    ``loop_<backend>_<k>_...``: tick and QP-solve medians per phase,
    real-time factor, fell; ``loop_ratio_<backend>_proxqp_tick_<phase>``.
    """
    names: tuple[str, ...]
    try:
        import daqp  # noqa: F401
        names = LOOP_BACKENDS
    except ImportError:
        say("daqp is not installed: its Python backend is not compared "
            "in the loop (pip install daqp)")
        names = tuple(b for b in LOOP_BACKENDS if b != "daqp")
    out: dict[str, Any] = {"loop_backends": list(names)}
    for k in (1, 2):
        for backend in names:
            say(f"walk (a) with {backend} in the loop ({k}/2) ...")
            cfg = replace(config, controller={**config.controller,
                                              "qp_backend": backend})
            out.update(_loop_stats(robot, cfg, duration,
                                   f"loop_{backend}_{k}"))
    for ph in PHASES:
        p = np.mean([out[f"loop_proxqp_{i}_tick_{ph}_median"]
                     for i in (1, 2)])
        for b in names[1:]:
            d = np.mean([out[f"loop_{b}_{i}_tick_{ph}_median"]
                         for i in (1, 2)])
            out[f"loop_ratio_{b}_proxqp_tick_{ph}"] = float(d / p)
    return out


#: The parts shown at the contact switches: (bench.json part, label).
_SWITCH_PARTS = (("total", "total (probed)"),
                 ("ctl_contacts", "contacts"),
                 ("ctl_regulation", "regulation (ZMP controller)"),
                 ("ctl_targets", "task targets (swing)"),
                 ("ctl_qp_solve", "QP solve"))


def _switch_table(res: dict[str, Any]) -> list[str]:
    """The tick at the contact switches against the phases' medians."""
    if "tick_total_liftoff_median" not in res:
        return []
    lines = ["", f"At the contact switches of the probed walk (lift-offs: "
             f"{res.get('tick_count_liftoff')}, touchdowns: "
             f"{res.get('tick_count_touchdown')} ticks), medians:", "",
             "| tick part [ms] | lift-off | touchdown | double support |"
             " single support |", "|---|---|---|---|---|"]
    for part, label in _SWITCH_PARTS:
        k = f"tick_{part}"
        lines.append(
            f"| {label} | {_ms(res.get(f'{k}_liftoff_median'))} | "
            f"{_ms(res.get(f'{k}_touchdown_median'))} | "
            f"{_ms(res.get(f'{k}_double_median'))} | "
            f"{_ms(res.get(f'{k}_single_median'))} |")
    return lines


def _backend_table(res: dict[str, Any]) -> str:
    if "loop_proxqp_1_fell" not in res:
        return ""
    names = res.get("loop_backends", ["proxqp", "daqp"])
    rows = ["| QP backend in the loop (walk (a), run) | tick double "
            "[ms] | tick single [ms] | QP solve double / single [ms] | "
            "RTF | QP failures | COM RMS [mm] | fell |",
            "|---|---|---|---|---|---|---|---|"]
    for i in (1, 2):
        for b in names:
            t = f"loop_{b}_{i}"
            rows.append(
                f"| {b} ({i}) | {res[t + '_tick_double_median'] * 1e3:.3f} "
                f"| {res[t + '_tick_single_median'] * 1e3:.3f} | "
                f"{res[t + '_qp_solve_double_median'] * 1e3:.3f} / "
                f"{res[t + '_qp_solve_single_median'] * 1e3:.3f} | "
                f"{res[t + '_real_time_factor']:.2f} | "
                f"{res[t + '_qp_failures']} | "
                f"{res[t + '_com_rms_xy'] * 1e3:.3f} | {res[t + '_fell']} |")
    rows.append("\nratio of the tick median to proxqp's: " + ", ".join(
        f"{b} {res[f'loop_ratio_{b}_proxqp_tick_double']:.2f} / "
        f"{res[f'loop_ratio_{b}_proxqp_tick_single']:.2f}"
        for b in names[1:]) + " (double / single)")
    return "\n".join(rows)


# ----------------------------------------------------------------------
# TSID side by side
def tsid_side_by_side(robot: RobotModel, config: WalkConfig,
                      log: dict[str, np.ndarray], probe: TickProbe,
                      solvers: tuple[str, ...] = ("eiquadprog", "proxqp"),
                      say: Callable[[str], None] = print
                      ) -> dict[str, Any]:
    """Tick wbc and TSID, interleaved, on the walk's recorded states.

    A fresh :class:`WalkingController` replays the walk: fed the recorded
    ``(t, q, v, contact forces)`` it goes through the same internal states
    as in the walk (checked: ``replay_tau_max_diff``), unwrapped, timed
    around ``step``. At each tick TSID (one :class:`TsidTalos` per solver)
    then ticks the same ``(q, v)`` and contact mode with the targets our
    QP had in the probed walk: CoM acceleration, with the CoM reference
    set to the measured CoM so that TSID's CoM task asks the same
    acceleration; swing sole pose, velocity and acceleration; torso
    orientation; stance anchors. Interleaving puts both under the same
    machine load, so the ratios are fair on a shared machine. The measured
    CoM is computed before, outside any timing.

    Returns:
        Flat ``tick_total_replay_<phase>_<median|p99>``,
        ``tsid_<solver>_<phase>_<median|p99>`` (``TsidTick.t_total``),
        ``tsid_<solver>_problem_`` / ``_solve_`` parts, failures, sizes,
        median max |tau_TSID - tau_wbc| in [N.m], ratios; only
        ``tsid_skipped`` when TSID is unavailable.
    """
    try:
        from benchmarks.tsid_env import TsidUnavailable, import_tsid
        from benchmarks.tsid_talos import (
            TsidTalos,
            TsidTargets,
            TsidTickFailed,
            stance_to_mode,
        )
    except ImportError as exc:
        msg = (f"TSID comparison skipped: benchmarks/tsid_talos.py is not "
               f"importable ({exc})")
        say(msg)
        return {"tsid_skipped": msg}
    try:
        tsid = import_tsid()
    except TsidUnavailable as exc:
        msg = f"TSID comparison skipped: {exc}"
        say(msg)
        return {"tsid_skipped": msg}
    model = robot.model
    data = model.createData()
    q_all, v_all, st_all = log["q"], log["v"], log["stance"]
    f_all, t_all = log["contact_forces"], log["t"]
    n = min(len(q_all), len(probe.targets))
    coms = np.empty((n, 3))
    vcoms = np.empty((n, 3))
    for k in range(n):
        coms[k] = pin.centerOfMass(model, data, q_all[k], v_all[k])
        vcoms[k] = data.vcom[0]
    tsid_targets = []
    for k in range(n):
        tg = probe.targets[k]  # qp_targets: swing_* None in double support
        tsid_targets.append(TsidTargets(
            com_position=coms[k], com_velocity=vcoms[k],
            com_acceleration=tg["com_acceleration"],
            swing_transform=tg["swing_transform"],
            swing_velocity=tg["swing_velocity"],
            swing_acceleration=tg["swing_acceleration"],
            torso_rotation=tg["torso_rotation"],
            stance_anchor=probe.anchors[k]))
    modes = [stance_to_mode(bool(a), bool(b)) for a, b in st_all[:n]]
    peers = {}
    for solver in solvers:
        try:
            peers[solver] = TsidTalos(robot, solver=solver)
        except Exception as exc:  # e.g. a build without ProxQP
            say(f"TSID {solver} skipped: {exc}")
    replay = build_walk(robot, config)[0]
    replay.reset(q_all[0], v_all[0])
    wbc_t = np.full(n, np.nan)
    wbc_dtau = np.zeros(n)
    cols = ("t_total", "t_problem", "t_solve", "dtau")
    tm = {s: {c: np.full(n, np.nan) for c in cols} for s in peers}
    sizes: dict[str, dict[str, tuple[int, int, int]]] = {
        s: {} for s in peers}
    failures = {s: 0 for s in peers}
    for k in range(n):
        q, v = q_all[k], v_all[k]
        t0 = perf()
        out = replay.step(float(t_all[k]), q, v, f_all[k])
        wbc_t[k] = perf() - t0
        wbc_dtau[k] = float(np.max(np.abs(out.tau - log["tau"][k])))
        for s, tt in peers.items():
            try:
                o = tt.tick(q, v, k * config.control_dt, modes[k],
                            tsid_targets[k])
            except TsidTickFailed:
                failures[s] += 1
                continue
            r = tm[s]
            r["t_total"][k], r["t_problem"][k], r["t_solve"][k] = (
                o.t_total, o.t_problem, o.t_solve)
            r["dtau"][k] = float(np.max(np.abs(o.tau - log["tau"][k])))
            sizes[s]["double" if modes[k] == "double" else "single"] = (
                o.n_var, o.n_eq, o.n_in)
    masks = phase_masks(st_all[:n], probe.excluded)
    res: dict[str, Any] = {
        "version_tsid": str(getattr(tsid, "__version__", "1.10.0")),
        "replay_tau_max_diff": float(wbc_dtau.max())}
    for ph in PHASES:
        _put(res, f"tick_total_replay_{ph}", wbc_t[masks[ph]])
    for s in peers:
        key, r = f"tsid_{s}", tm[s]
        res[f"{key}_failures"] = failures[s]
        for ph in PHASES:
            m = masks[ph] & np.isfinite(r["t_total"])
            _put(res, f"{key}_{ph}", r["t_total"][m])
            # TSID's double-support tick is, in some processes, 8-16 ms
            # throughout (same solution): count such ticks
            slow = int(np.count_nonzero(r["t_total"][m] > 3e-3))
            res[f"{key}_{ph}_ticks_over_3ms"] = slow
            res[f"{key}_{ph}_anomalous"] = bool(slow > 0.05 * m.sum())
            if res[f"{key}_{ph}_anomalous"]:
                say(f"WARNING: TSID {s} took over 3 ms on {slow} of "
                    f"{int(m.sum())} {ph}-support ticks (a slow mode of "
                    f"TSID seen in some processes, same solution): its "
                    f"{ph} median and the ratio are not representative; "
                    f"rerun")
            _put(res, f"{key}_problem_{ph}", r["t_problem"][m])
            _put(res, f"{key}_solve_{ph}", r["t_solve"][m])
            res[f"{key}_tau_diff_{ph}_median"] = float(
                np.median(r["dtau"][m])) if m.any() else float("nan")
            if ph in sizes[s]:
                (res[f"{key}_{ph}_n_var"], res[f"{key}_{ph}_n_eq"],
                 res[f"{key}_{ph}_n_in"]) = sizes[s][ph]
            suffix = "" if s == "eiquadprog" else f"_{s}"
            if res[f"{key}_{ph}_median"] > 0:
                res[f"ratio_wbc_tsid{suffix}_{ph}"] = (
                    res[f"tick_total_replay_{ph}_median"]
                    / res[f"{key}_{ph}_median"])
    return res


# ----------------------------------------------------------------------
# scaling
SCALING = (
    # name, label, robot, plant points, QP points, control_dt
    ("dof_arms_locked", "arms locked", "locked", 4, 4, 1e-3),
    ("dof_reduced", "talos_reduced", "talos_reduced", 4, 4, 1e-3),
    ("dof_full", "talos_full", "talos_full", 4, 4, 1e-3),
    ("points_8", "8 points/foot", "talos_reduced", 8, 8, 1e-3),
    ("rate_2ms", "2 ms", "talos_reduced", 4, 4, 2e-3),
    ("rate_5ms", "5 ms", "talos_reduced", 4, 4, 5e-3),
)


def run_scaling(steps: int, say: Callable[[str], None] = print
                ) -> dict[str, dict[str, Any]]:
    """Short probed walks of every :data:`SCALING` configuration."""
    out: dict[str, dict[str, Any]] = {}
    reduced = load_robot("talos_reduced")
    robots: dict[str, RobotModel] = {"talos_reduced": reduced}
    for name, label, rname, ppf, cpts, cdt in SCALING:
        if rname not in robots:
            try:
                robots[rname] = load_robot(
                    "talos_reduced", locked_joints=arm_joints(reduced)) \
                    if rname == "locked" else load_robot(rname)
            except Exception as exc:
                say(f"scaling {name} skipped: {exc}")
                continue
        cfg = replace(walk_a(steps), control_dt=cdt)
        r = probed_walk(robots[rname], cfg, ppf, cpts)["stats"]
        r.update(label=label, plant_points_per_foot=ppf, control_dt=cdt)
        out[name] = r
        say(f"  scaling {label:14} nv {r['nv']:2d} vars "
            f"{r['qp_variables']:3d} tick double/single "
            f"{1e3 * r['tick_total_double_median']:.3f}/"
            f"{1e3 * r['tick_total_single_median']:.3f} ms, plant "
            f"{1e3 * r['plant_step_median']:.3f} ms, RTF "
            f"{r['real_time_factor']:.2f}, "
            f"{'FELL ' + r['fall_reason'] if r['fell'] else 'walked'}")
    return out


def plot_scaling(scaling: dict[str, dict[str, Any]], path: Path) -> None:
    """Three panels: DoF, contact points, control rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    ms = 1e3
    # DoF
    ax = axes[0]
    rows = [scaling[k] for k in ("dof_arms_locked", "dof_reduced",
                                 "dof_full") if k in scaling]
    nv = [r["nv"] for r in rows]
    for ph, mk in (("double", "o"), ("single", "s")):
        ax.plot(nv, [ms * r[f"tick_total_{ph}_median"] for r in rows],
                marker=mk, label=f"tick total, {ph}")
        for part, ls in (("assembly", ":"), ("qp_solve", "--"),
                         ("model_update", "-.")):
            ax.plot(nv, [ms * r[f"tick_{part}_{ph}_median"] for r in rows],
                    marker=mk, ls=ls, lw=1, alpha=0.6,
                    label=f"{part.replace('_', ' ')}, {ph}")
    for r in rows:
        ax.annotate(r["label"], (r["nv"], ms * r["tick_total_double_median"]),
                    textcoords="offset points", xytext=(0, 6), fontsize=8,
                    ha="center")
    ax.set_xlabel("nv (degrees of freedom)")
    ax.set_ylabel("median time [ms]")
    ax.set_title("tick vs degrees of freedom")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=6, ncol=2, loc="lower right")
    ax.grid(alpha=0.3)
    # contact points
    ax = axes[1]
    rows = [scaling[k] for k in ("dof_reduced", "points_8") if k in scaling]
    x = np.arange(len(rows))
    w = 0.27
    for i, (key, lab) in enumerate((("tick_total_double_median",
                                     "tick, double"),
                                    ("tick_total_single_median",
                                     "tick, single"),
                                    ("plant_step_median", "plant step"))):
        ax.bar(x + (i - 1) * w, [ms * r[key] for r in rows], w, label=lab)
    ax.set_xticks(x, [f"{r['plant_points_per_foot']} points/foot\n"
                      f"({r['qp_variables']} QP vars)" for r in rows])
    ax.set_ylabel("median time [ms]")
    ax.set_title("vs contact points (plant and QP)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    # control rate
    ax = axes[2]
    rows = [scaling[k] for k in ("dof_reduced", "rate_2ms", "rate_5ms")
            if k in scaling]
    per = [ms * r["control_dt"] for r in rows]
    for ph, mk in (("double", "o-"), ("single", "s-")):
        ax.plot(per, [ms * r[f"tick_total_{ph}_median"] for r in rows], mk,
                label=f"tick total, {ph}")
    for r, p in zip(rows, per):
        ax.annotate(f"RTF {r['real_time_factor']:.1f}"
                    + (" FELL" if r["fell"] else ""),
                    (p, ms * r["tick_total_single_median"]),
                    textcoords="offset points", xytext=(0, 8), fontsize=8,
                    ha="center", color="red" if r["fell"] else "black")
    ax.set_xlabel("control period [ms] (plant at 1 ms)")
    ax.set_ylabel("median tick [ms]")
    ax.set_title("vs control rate")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def scaling_from_bench(res: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The scaling results of a ``bench.json`` dict, per configuration."""
    out: dict[str, dict[str, Any]] = {}
    for name, *_ in SCALING:
        p = f"scaling_{name}_"
        if f"{p}label" in res:
            out[name] = {k[len(p):]: v for k, v in res.items()
                         if k.startswith(p)}
    return out


# ----------------------------------------------------------------------
# solver comparison
def solver_comparison(problems: dict[str, dict], repeats: int = 20,
                      say: Callable[[str], None] = print
                      ) -> tuple[dict[str, Any], str]:
    """Recorded QPs through ``benchmarks/solvers.py``'s compare_solvers.

    Returns:
        Flat ``solver_<problem>_<solver>_<field>`` entries and the text
        table (empty when solvers.py is missing).
    """
    try:
        from benchmarks.solvers import compare_solvers, format_table
    except ImportError as exc:
        msg = f"solver comparison skipped: benchmarks/solvers.py ({exc})"
        say(msg)
        return {"solvers_skipped": msg}, ""
    probs = [problems[k] for k in ("double", "single", "touchdown")
             if k in problems]
    if not probs:
        return {"solvers_skipped": "no QP recorded"}, ""
    rows = compare_solvers(probs, repeats=repeats)
    res: dict[str, Any] = {}
    for r in rows:
        key = f"solver_{r['problem']}_{r['solver']}"
        for f in ("time_median", "time_min", "dx_max", "dobj_rel",
                  "violation"):
            res[f"{key}_{f}"] = float(r[f])
        res[f"{key}_found"] = bool(r["found"])
        res[f"solver_{r['problem']}_n_in"] = int(r["n_in"])
        res[f"solver_{r['problem']}_n_eq"] = int(r["n_eq"])
        if "error" in r:
            res[f"{key}_error"] = str(r["error"])
    return res, format_table(rows)


# ----------------------------------------------------------------------
# profile
def profile_walk(robot: RobotModel, steps: int, path: Path,
                 top: int = 30) -> dict[str, Any]:
    """cProfile of a short unwrapped walk; top functions to ``path``."""
    cfg = walk_a(steps)
    ctrl, plant, dur = build_walk(robot, cfg)
    prof = cProfile.Profile()
    prof.enable()
    log, _ = simulate(ctrl, plant, dur, control_dt=cfg.control_dt)
    prof.disable()
    ticks = len(log["t"])
    buf = io.StringIO()
    ps = pstats.Stats(prof, stream=buf)
    ps.sort_stats("tottime").print_stats(top)
    ps.sort_stats("cumulative").print_stats(top)
    path.write_text(f"cProfile of a {steps}-step walk, {ticks} ticks "
                    f"(cProfile slows Python calls: read shares, not "
                    f"absolute times)\n\n" + buf.getvalue())
    st = ps.stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in st.values())
    entries = sorted(st.items(), key=lambda kv: -kv[1][2])[:12]
    out: dict[str, Any] = {"profile_ticks": ticks,
                           "profile_total_time": total}
    for i, ((fname, line, func), v) in enumerate(entries):
        out[f"profile_top{i:02d}"] = (
            f"{func} ({Path(fname).name}:{line}): {100 * v[2] / total:.1f}"
            f" % tottime, {1e6 * v[2] / ticks:.1f} us/tick, "
            f"{v[1] / ticks:.1f} calls/tick")
    return out


# ----------------------------------------------------------------------
def machine_info() -> dict[str, Any]:
    """CPU, cores, load, Python and package versions."""
    cpu = platform.processor() or platform.machine()
    try:
        txt = subprocess.run(["lscpu"], capture_output=True, text=True,
                             timeout=10).stdout
        for line in txt.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    info: dict[str, Any] = {
        "machine": f"{platform.system()} {platform.machine()}",
        "cpu_model": cpu, "cpu_cores": os.cpu_count() or 0,
        "load_average_1min": float(os.getloadavg()[0]),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS", ""),
        "python": platform.python_version()}
    root = Path(__file__).resolve().parent.parent
    try:
        git = ["git", "-C", str(root)]
        info["git_commit"] = subprocess.run(
            git + ["rev-parse", "--short", "HEAD"], capture_output=True,
            text=True, timeout=10).stdout.strip() or "unknown"
        dirty = subprocess.run(
            git + ["status", "--porcelain", "--", "wbc"],
            capture_output=True, text=True, timeout=10).stdout.strip()
        info["git_wbc_modified"] = bool(dirty)
    except (OSError, subprocess.SubprocessError):
        info["git_commit"] = "unknown"
    for dist in ("pin", "proxsuite", "numpy", "scipy", "qpsolvers", "daqp",
                 "quadprog", "osqp", "clarabel", "example-robot-data"):
        try:
            info[f"version_{dist.replace('-', '_')}"] = \
                importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            info[f"version_{dist.replace('-', '_')}"] = "absent"
    return info


def _ms(x: float | None) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{1e3 * x:.3f}"


def _replan_table(res: dict[str, Any]) -> list[str]:
    if "replan_total_median" not in res:
        return []
    rows = [("plan (footsteps of the horizon, validated)", "replan_plan"),
            ("references (ZMP, online COM reference, swing)", "replan_refs"),
            ("replan total", "replan_total")]
    out = [f"Replans during a velocity walk ({res['replans']} replans; "
           "budget: median <= 0.5 ms, max <= 2 ms):", "",
           "| replan part [ms] | median | max |", "|---|---|---|"]
    for label, k in rows:
        out.append(f"| {label} | {_ms(res[f'{k}_median'])} | "
                   f"{_ms(res[f'{k}_max'])} |")
    return out + [""]


def format_tables(res: dict[str, Any], solver_table: str = "") -> str:
    """Markdown tables of a bench.json dict (times in ms)."""
    lines = ["| tick part [ms] | double median | double p99 | single median"
             " | single p99 |", "|---|---|---|---|---|"]
    labels = {
        "model_update": "model update (`qp.update_state`, Pinocchio)",
        "assembly": "assembly (total - update - solve)",
        "assembly_qp": "  of which the QP's assembly",
        "assembly_controller": "  of which controller (contacts, COM, "
                               "ZMP ctrl, swing)",
        "qp_solve": "QP solve (backend, check, torques)",
        "total": "total (`WalkingController.step`), probed",
        "total_unwrapped": "total, unwrapped (no probe)",
        "total_replay": "total, replay interleaved with TSID"}
    for part in PARTS + ("total_replay",):
        k = f"tick_{part}"
        if f"{k}_double_median" not in res:
            continue
        lines.append(
            f"| {labels[part]} | {_ms(res.get(f'{k}_double_median'))} | "
            f"{_ms(res.get(f'{k}_double_p99'))} | "
            f"{_ms(res.get(f'{k}_single_median'))} | "
            f"{_ms(res.get(f'{k}_single_p99'))} |")
    for s in ("eiquadprog", "proxqp"):
        k = f"tsid_{s}"
        if f"{k}_double_median" in res:
            lines.append(
                f"| TSID {s} (`TsidTalos.tick`) | "
                f"{_ms(res[f'{k}_double_median'])} | "
                f"{_ms(res[f'{k}_double_p99'])} | "
                f"{_ms(res[f'{k}_single_median'])} | "
                f"{_ms(res[f'{k}_single_p99'])} |")
    for s in ("", "_proxqp"):
        if f"ratio_wbc_tsid{s}_double" in res:
            lines.append(
                f"| ratio wbc / TSID{s.replace('_', ' ')} (median, "
                f"interleaved) | "
                f"{res[f'ratio_wbc_tsid{s}_double']:.2f} | | "
                f"{res[f'ratio_wbc_tsid{s}_single']:.2f} | |")
    lines.append(f"| ticks | {res.get('tick_count_double')} | | "
                 f"{res.get('tick_count_single')} | |")
    lines += _switch_table(res)
    lines += ["", "| walk (a) and plant | value |", "|---|---|",
              f"| plant step median / p99 [ms] | "
              f"{_ms(res.get('plant_step_median'))} / "
              f"{_ms(res.get('plant_step_p99'))} |",
              f"| simulated time [s] | {res.get('walk_a_sim_time', 0):.2f} |",
              f"| wall time of simulate, unwrapped [s] | "
              f"{res.get('walk_a_wall_time', float('nan')):.2f} |",
              f"| real-time factor, unwrapped | "
              f"{res.get('walk_a_real_time_factor', float('nan')):.2f} |",
              f"| real-time factor, probed | "
              f"{res.get('walk_a_real_time_factor_probed', float('nan')):.2f}"
              " |",
              f"| real-time factor without recorder and loop overhead | "
              f"{res.get('walk_a_real_time_factor_no_recorder', float('nan')):.2f} |",  # noqa: E501
              f"| loop overhead per tick (recorder, measured ZMP, fall "
              f"check) [ms] | "
              f"{_ms(res.get('walk_a_loop_overhead_per_tick'))} |",
              f"| controller reset (COM reference for the plan) [s] | "
              f"{res.get('walk_a_reset_time', float('nan')):.3f} |",
              f"| fell | {res.get('walk_a_fell')} |"]
    sc = [k[len("scaling_"):-len("_label")] for k in res
          if k.startswith("scaling_") and k.endswith("_label")]
    if sc:
        lines += ["", "| scaling (short walk) | nv | QP vars | QP ineq | "
                  "tick double [ms] | tick single [ms] | update | solve |"
                  " plant step [ms] | RTF | walked |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for name in sc:
            p = f"scaling_{name}_"
            lines.append(
                f"| {res[p + 'label']} ({1e3 * res[p + 'control_dt']:.0f} ms"
                f", {res[p + 'plant_points_per_foot']} pts/foot) | "
                f"{res[p + 'nv']} | {res[p + 'qp_variables']} | "
                f"{res[p + 'qp_inequalities']} | "
                f"{_ms(res[p + 'tick_total_double_median'])} | "
                f"{_ms(res[p + 'tick_total_single_median'])} | "
                f"{_ms(res[p + 'tick_model_update_single_median'])} | "
                f"{_ms(res[p + 'tick_qp_solve_single_median'])} | "
                f"{_ms(res[p + 'plant_step_median'])} | "
                f"{res[p + 'real_time_factor']:.2f} | "
                f"{'no: ' + res[p + 'fall_reason'] if res[p + 'fell'] else 'yes'}"  # noqa: E501
                f" |")
    if solver_table:
        lines += ["", "Solvers on QPs recorded from walk (a) (cold solves; "
                  "in the loop ProxQP is warm-started: "
                  f"{_ms(res.get('tick_qp_solve_double_median'))} / "
                  f"{_ms(res.get('tick_qp_solve_single_median'))} ms "
                  "double / single):", "", "```", solver_table, "```"]
    backend_table = _backend_table(res)
    if backend_table:
        lines += ["", backend_table]
    from .backends import same_problems_table

    same_table = same_problems_table(res)
    if same_table:
        lines += ["", same_table]
    from .engines import engines_table

    engine_lines = engines_table(res)
    if engine_lines:
        lines += [""] + engine_lines
    return "\n".join(lines)


def run_bench(out_dir: str | Path, steps: int = 10,
              duration: float | None = None, tsid: bool = True,
              scaling: bool = True, solvers: bool = True,
              profile: bool = True, scaling_steps: int = 2,
              replan: bool = True, engines: bool = True,
              solver_repeats: int = 20,
              say: Callable[[str], None] = print,
              force: bool = False,
              doc: str | Path | None = None,
              base: str | None = BASELINE,
              base_rounds: int = 3) -> dict[str, Any]:
    """Run the benchmark and write ``bench.json`` and friends.

    ``out_dir`` (and ``doc``) are claimed before anything runs
    (:func:`wbc.app.outputs.claim_output`, :func:`~wbc.app.outputs.claim_doc`).

    Args:
        out_dir: Output folder (new, empty, or an earlier benchmark's
            output with ``force``).
        steps: Steps of walk (a) (10 for the real benchmark).
        duration: Cut walk (a) to this simulated time, in [s] (tests).
        tsid: Compare with TSID when it is built.
        scaling: Run the scaling walks and plot ``scaling.png``.
        solvers: Compare QP solvers on QPs recorded from walk (a).
        profile: cProfile a short walk into ``profile.txt``.
        replan: Time replans during a velocity walk
            (:func:`benchmarks.replan.replan_timings`).
        engines: Walk (a) and the plant step on both plant engines
            (:func:`benchmarks.engines.engines_side_by_side`).
        scaling_steps: Steps of each scaling walk.
        solver_repeats: Cold solves per problem and solver.
        say: Progress printer.
        force: Replace an earlier benchmark's output in ``out_dir``.
        doc: A Markdown file (``docs/performance.md``) whose section
            between :data:`DOC_START` and :data:`DOC_END` is rewritten
            with the tables, the targets and the machine.
        base: A commit whose walk (a) is measured beside this tree's,
            on both plants (:func:`base_side_by_side`); None: not.
        base_rounds: Interleaved rounds of that comparison.

    Returns:
        The flat dict written to ``bench.json`` (times in [s]).
    """
    if doc is not None:
        claim_doc(doc, (DOC_START,), "wbc bench",
                  figures=("scaling.png",) if scaling else ())
    if base is not None:
        from .compare import resolve_commit

        resolve_commit(base)
    claimed = claim_output(out_dir, "bench", force=force)
    start = time.perf_counter()
    with claimed.open() as out:
        res = _run_bench(out, steps, duration, tsid, scaling, solvers,
                         profile, scaling_steps, replan, engines,
                         solver_repeats, say, base, base_rounds)
        wall = time.perf_counter() - start
        if doc is not None:
            tables = (out / "tables.md").read_text()
            figure = ""
            if (out / "scaling.png").is_file():
                img = Path(doc).parent / "img"
                img.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(out / "scaling.png", img / "scaling.png")
                figure = "img/scaling.png"
            command = f"wbc bench --out {Path(out_dir).as_posix()} " \
                f"--doc {Path(doc).as_posix()}" + (
                    "" if base == BASELINE else
                    " --no-base" if base is None else f" --base {base}")
            write_doc(doc, doc_section(res, tables, command, figure,
                                       wall))
        return res


#: The markers of the section of ``--doc`` the benchmark owns.
DOC_START, DOC_END = "<!-- bench:start -->", "<!-- bench:end -->"

#: The speed targets (issue figures): (label, bench.json key, bound, "<="
#: for a time in [s], "<=x" for a ratio or ">=" for a real-time factor).
TARGETS = (
    ("tick median, double support <= 0.2 ms",
     "tick_total_unwrapped_double_median", 2e-4, "<="),
    ("tick median, single support <= 0.2 ms",
     "tick_total_unwrapped_single_median", 2e-4, "<="),
    ("tick p99, double support <= 0.4 ms",
     "tick_total_unwrapped_double_p99", 4e-4, "<="),
    ("tick p99, single support <= 0.4 ms",
     "tick_total_unwrapped_single_p99", 4e-4, "<="),
    ("tick median <= 0.7x TSID eiquadprog's, double support "
     "(interleaved)", "ratio_wbc_tsid_double", 0.7, "<=x"),
    ("tick median <= 0.7x TSID eiquadprog's, single support "
     "(interleaved)", "ratio_wbc_tsid_single", 0.7, "<=x"),
    ("walk (a) >= 2x real time (Pinocchio plant)",
     "walk_a_real_time_factor", 2.0, ">="),
    ("walk (a) >= 3x real time (MuJoCo plant)",
     "engines_mujoco_real_time_factor", 3.0, ">="),
    ("replan median <= 0.5 ms", "replan_total_median", 5e-4, "<="),
    ("replan max <= 2 ms", "replan_total_max", 2e-3, "<="),
)


def targets_table(res: dict[str, Any]) -> list[str]:
    """The speed targets against this run (those it measured)."""
    lines = ["| target | this run | met |", "|---|---|---|"]
    for label, key, bound, op in TARGETS:
        value = res.get(key)
        if value is None or not math.isfinite(value):
            continue
        met = value >= bound if op == ">=" else value <= bound
        shown = (f"{_ms(value)} ms" if op == "<=" else f"{value:.2f}x")
        lines.append(f"| {label} | {shown} | {'yes' if met else '**no**'} |")
    return lines if len(lines) > 2 else []


def doc_section(res: dict[str, Any], tables: str, command: str,
                figure: str = "", wall: float = float("nan")) -> str:
    """The benchmark's section of ``--doc``, markers included.

    ``figure``: the scaling plot's path relative to the doc, or empty;
    ``wall``: the benchmark's wall time, in [s].
    """
    versions = ", ".join(
        f"{k[len('version_'):]} {v}" for k, v in sorted(res.items())
        if k.startswith("version_"))
    modified = " (wbc/ modified)" if res.get("git_wbc_modified") else ""
    lines = [
        DOC_START, "## Measured", "",
        f"*Written by `{command}` ({wall / 60:.0f} min on this machine); "
        "do not edit by hand.*", "",
        f"Commit `{res.get('git_commit', 'unknown')}`{modified}; "
        f"{res.get('cpu_model', '')}, {res.get('cpu_cores', 0)} cores, "
        f"load average {res.get('load_average_1min', float('nan')):.1f} "
        f"at the start; {res.get('machine', '')}, Python "
        f"{res.get('python', '')}; {versions}. One run: compare figures "
        "within it only.", ""]
    targets = targets_table(res)
    if targets:
        lines += targets + [""]
    lines += [tables.rstrip()]
    if figure:
        lines += ["", f"![scaling]({figure})", "",
                  "Scaling: 2-step walks at each robot size, number of "
                  "contact points per sole and control period (1 ms plant "
                  "substeps)."]
    lines += [DOC_END]
    return "\n".join(lines)


def write_doc(doc: str | Path, block: str) -> Path:
    """Put ``block`` (markers included) in ``doc`` in place of the
    earlier one, or at its end."""
    doc = Path(doc)
    old = doc.read_text() if doc.is_file() else ""
    if DOC_START in old and DOC_END in old:
        new = old[:old.index(DOC_START)] + block + old[
            old.index(DOC_END) + len(DOC_END):]
    else:
        new = (old.rstrip() + "\n\n" if old else "") + block + "\n"
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(new)
    return doc


#: Steps of walk (a) in the comparison with the base commit.
BASE_STEPS = 4


def base_side_by_side(base: str, steps: int, rounds: int,
                      say: Callable[[str], None]) -> tuple[dict[str, Any],
                                                         str]:
    """Walk (a) of the commit ``base`` (installed once,
    :func:`benchmarks.compare.installed_tree`) and of this tree, in
    interleaved fresh processes, on both plants.

    Returns:
        ``base_*`` keys for ``bench.json`` (per plant and tree the medians
        over the rounds, in [s], the ratios this / base) and the markdown
        table.
    """
    from .compare import compare, markdown

    say(f"walk (a) of {base} and of this tree, {rounds} rounds ...")
    cmp = compare(base, steps=steps, rounds=rounds,
                  plants=("pinocchio", "mujoco"), say=say)
    res: dict[str, Any] = {"base_commit": cmp["base"],
                           "base_rounds": rounds, "base_steps": steps}
    for plant, r in cmp["plants"].items():
        for tree, med in r["medians"].items():
            for k, v in med.items():
                res[f"base_{plant}_{tree}_{k}"] = v
        for k, v in r["paired_ratio_this_over_base"].items():
            res[f"base_{plant}_ratio_{k}"] = v
    return res, markdown(cmp)


def _run_bench(out: Path, steps: int, duration: float | None, tsid: bool,
               scaling: bool, solvers: bool, profile: bool,
               scaling_steps: int, replan: bool, engines: bool,
               solver_repeats: int, say: Callable[[str], None],
               base: str | None = None, base_rounds: int = 3
               ) -> dict[str, Any]:
    res: dict[str, Any] = machine_info()
    robot = load_robot("talos_reduced")
    cfg = walk_a(steps)
    res.update(walk_a_steps=steps, walk_a_control_dt=cfg.control_dt,
               walk_a_plant_dt=cfg.dt,
               # the backend of the unwrapped and probed walks
               default_qp_backend=declared_default(ControllerConfig,
                                                   "qp_backend"))
    say(f"walk (a), {steps} steps, unwrapped ...")
    un = unwrapped_walk(robot, cfg, duration)
    say("walk (a), probed ...")
    pr = probed_walk(robot, cfg, duration=duration, capture_targets=tsid,
                     capture_problems=solvers)
    s_un, s_pr = un["stats"], pr["stats"]
    for k, v in s_pr.items():
        if k.startswith(("tick_", "plant_step")):
            res[k] = v
    for k, v in s_un.items():
        if k.startswith("tick_"):
            res[k] = v
    for ph in PHASES:
        res[f"probe_overhead_{ph}_median"] = (
            res[f"tick_total_{ph}_median"]
            - res[f"tick_total_unwrapped_{ph}_median"])
    n_ticks = len(un["log"]["t"])
    loop = s_un["wall_time"] - s_pr["reset_time"] - s_un["tick_sum"] - \
        s_pr["plant_sum"]
    res.update(
        walk_a_sim_time=s_un["sim_time"], walk_a_ticks=n_ticks,
        walk_a_wall_time=s_un["wall_time"],
        walk_a_real_time_factor=s_un["real_time_factor"],
        walk_a_wall_time_probed=s_pr["wall_time"],
        walk_a_real_time_factor_probed=s_pr["real_time_factor"],
        walk_a_reset_time=s_pr["reset_time"],
        walk_a_tick_time_sum=s_un["tick_sum"],
        walk_a_plant_time_sum=s_pr["plant_sum"],
        walk_a_loop_overhead=loop,
        walk_a_loop_overhead_per_tick=loop / max(n_ticks, 1),
        walk_a_real_time_factor_no_recorder=s_un["sim_time"] / (
            s_un["tick_sum"] + s_pr["plant_sum"]),
        walk_a_fell=s_un["fell"] or s_pr["fell"],
        walk_a_qp_failures=s_pr["qp_failures"],
        qp_variables=s_pr["qp_variables"],
        qp_equalities=s_pr["qp_equalities"],
        qp_inequalities=s_pr["qp_inequalities"], nv=s_pr["nv"])
    if tsid:
        say("TSID on the recorded states ...")
        res.update(tsid_side_by_side(robot, cfg, pr["log"], pr["probe"],
                                     say=say))
    else:
        res["tsid_skipped"] = "not asked (--no-tsid)"
    solver_table = ""
    if solvers:
        say("solvers on the recorded QPs ...")
        sres, solver_table = solver_comparison(
            pr["probe"].problems, repeats=solver_repeats, say=say)
        res.update(sres)
    if solvers:
        res.update(backends_in_the_loop(robot, cfg, duration, say=say))
        from .backends import same_problems

        res.update(same_problems(say=say))
    if engines:
        from .engines import engines_side_by_side

        res.update(engines_side_by_side(robot, cfg, duration, say=say))
    if scaling:
        say(f"scaling, {scaling_steps}-step walks ...")
        sc = run_scaling(scaling_steps, say=say)
        for name, r in sc.items():
            for k, v in r.items():
                if k.startswith(("tick_", "plant_step", "nv", "qp_",
                                 "controller_points", "real_time", "fell",
                                 "fall_reason", "label", "control_dt",
                                 "plant_points", "sim_time", "wall_time")):
                    res[f"scaling_{name}_{k}"] = v
        plot_scaling(sc, out / "scaling.png")
    if replan:
        say("replans during a velocity walk ...")
        from .replan import replan_timings

        res.update(replan_timings())
    if profile:
        say("cProfile of a 2-step walk ...")
        res.update(profile_walk(robot, 2, out / "profile.txt"))
    base_table = ""
    if base is not None:
        base_res, base_table = base_side_by_side(base, BASE_STEPS,
                                                 base_rounds, say)
        res.update(base_res)
    (out / "bench.json").write_text(json_text(res, indent=1,
                                              sort_keys=True))
    replan_lines = _replan_table(res)
    tables = ("\n".join(replan_lines) + "\n\n" if replan_lines else "") \
        + format_tables(res, solver_table)
    if base_table:
        tables += "\n\nThis tree against `" + res["base_commit"][:7] + \
            "` (the speed targets' baseline), walk (a) in fresh processes" \
            " alternating between the two trees (`python -m " \
            "benchmarks.compare`):\n\n" + base_table.split("\n", 2)[2]
    (out / "tables.md").write_text(tables + "\n")
    say("")
    say(tables)
    say(f"\nresults in {out}/ (bench.json, tables.md"
        f"{', scaling.png' if scaling else ''}"
        f"{', profile.txt' if profile else ''})")
    return res


def build_parser(parser: argparse.ArgumentParser | None = None
                 ) -> argparse.ArgumentParser:
    """Options of ``python -m benchmarks`` (``wbc bench``).

    Each default is :func:`run_bench`'s.
    """
    p = parser or Parser(
        prog="python -m benchmarks",
        description="Benchmarks of wbc, run from the root of a source "
        "checkout (also as `wbc bench`): " + __doc__.split("\n")[0])

    def default(name: str) -> Any:
        return declared_default(run_bench, name)

    p.add_argument("--out", default="out/bench",
                   help="output folder, new or empty (default: "
                   "%(default)s)")
    p.add_argument("--doc", default=None, metavar="MD",
                   help="also write the tables, the targets and the "
                   "machine into this Markdown file's benchmark section "
                   "(docs/performance.md)")
    p.add_argument("--force", action="store_true",
                   help="replace an earlier benchmark's output in --out "
                   "(only the files it wrote there)")
    steps = at_least(MIN_STEPS["straight"])
    p.add_argument("--steps", type=steps, default=default("steps"),
                   help="steps of walk (a), at least "
                   f"{MIN_STEPS['straight']} (default %(default)s)")
    p.add_argument("--scaling-steps", type=steps,
                   default=default("scaling_steps"),
                   help="steps of each scaling walk (default %(default)s)")
    p.add_argument("--solver-repeats", type=at_least(1),
                   default=default("solver_repeats"),
                   help="cold solves per recorded QP and solver (default "
                   "%(default)s)")
    p.add_argument("--no-tsid", action="store_true",
                   help="skip the TSID comparison")
    p.add_argument("--no-scaling", action="store_true",
                   help="skip the scaling walks and scaling.png")
    p.add_argument("--no-solvers", action="store_true",
                   help="skip the QP solver comparison")
    p.add_argument("--no-profile", action="store_true",
                   help="skip the cProfile of a short walk")
    p.add_argument("--no-replan", action="store_true",
                   help="skip the replan timings (benchmarks/replan.py)")
    p.add_argument("--no-engines", action="store_true",
                   help="skip walk (a) and the plant step on both plant "
                        "engines")
    p.add_argument("--base", default=default("base"), metavar="COMMIT",
                   help="commit whose walk (a) runs beside this tree's, "
                   "both plants, alternating fresh processes; installed "
                   "once into $WBC_TREES, a few minutes (default "
                   "%(default)s, the speed targets' baseline)")
    p.add_argument("--no-base", action="store_true",
                   help="skip the comparison with --base")
    p.add_argument("--base-rounds", type=at_least(1),
                   default=default("base_rounds"),
                   help="rounds of that comparison (default %(default)s)")
    return p


def run_from_args(args: argparse.Namespace) -> int:
    """Run :func:`run_bench` from parsed options; 1 if walk (a) fell."""
    res = run_bench(args.out, steps=args.steps, tsid=not args.no_tsid,
                    scaling=not args.no_scaling,
                    solvers=not args.no_solvers,
                    profile=not args.no_profile,
                    replan=not args.no_replan,
                    engines=not args.no_engines,
                    scaling_steps=args.scaling_steps,
                    solver_repeats=args.solver_repeats, force=args.force,
                    doc=args.doc, base=None if args.no_base else args.base,
                    base_rounds=args.base_rounds)
    return 1 if res["walk_a_fell"] else 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m benchmarks`` (and ``wbc bench``).

    OpenMP single-threaded unless ``OMP_NUM_THREADS`` says otherwise, as
    for the ``wbc`` command.
    """
    single_threaded_openmp()
    # one line and an exit code for every error, as the wbc command
    return run_guarded("bench", lambda: run_from_args(
        build_parser().parse_args(argv)))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
