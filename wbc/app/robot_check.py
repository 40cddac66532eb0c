"""``wbc robots check NAME``: stand, walk a few steps, say what to change.

:func:`check_robot` runs any description on the Pinocchio contact plant
through :func:`~wbc.app.walk.run_walk` on the true state
(:data:`CHECK_STATE`): standing for
:data:`STAND_TIME` s, then :data:`CHECK_STEPS` straight steps at the
description's walking defaults. :func:`advice` turns the figures that
miss the acceptance criteria of docs/robots.md
(:data:`~wbc.app.report.CRITERIA`) into what to change first.
:func:`walk_ladder` (``wbc robots new --walk``) tries faster step lengths
and timings and keeps the fastest that meets the criteria.
"""

from __future__ import annotations

import contextlib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..exceptions import WbcError
from ..model.robot import find_description, load_robot
from ..planning.gaits import initial_footholds, standing_plan
from ..simulation.loop import TRUE_STATE
from .config import WalkConfig
from .report import missed_criteria
from .walk import WalkResult, run_walk

#: Standing time of the check, in [s].
STAND_TIME = 2.0
#: Straight steps walked by the check.
CHECK_STEPS = 4
#: What the check's controller measures: the plant's true state, so that
#: the check judges the description (its limits, timing, posture) apart
#: from the state estimator; ``wbc walk --robot NAME`` walks it on its
#: sensors.
CHECK_STATE = TRUE_STATE


@dataclass
class CheckResult:
    """The check of one description.

    Attributes:
        name: Description name.
        stand: The standing run.
        walk: The walk of :data:`CHECK_STEPS` steps.
        missed: Criteria each run misses, by ``stand`` and ``walk``.
        peak_joint: Joint of the walk's torque peak.
        advice: What to change first, one line each (empty: nothing).
        timing: ``(step_length, single_support, double_support)`` walked.
    """

    name: str
    stand: WalkResult
    walk: WalkResult
    missed: dict[str, list[str]]
    peak_joint: str
    advice: list[str] = field(default_factory=list)
    timing: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def passed(self) -> bool:
        """Both runs meet every criterion."""
        return not any(self.missed.values())


@contextlib.contextmanager
def robots_path(folder: str | Path | None) -> Iterator[None]:
    """``folder`` first on ``WBC_ROBOTS_PATH`` while the block runs."""
    if folder is None:
        yield
        return
    old = os.environ.get("WBC_ROBOTS_PATH")
    os.environ["WBC_ROBOTS_PATH"] = os.pathsep.join(
        [str(folder)] + ([old] if old else []))
    try:
        yield
    finally:
        if old is None:
            del os.environ["WBC_ROBOTS_PATH"]
        else:
            os.environ["WBC_ROBOTS_PATH"] = old


def _peak_joint(result: WalkResult, names: list[str],
                tau_max: np.ndarray) -> tuple[str, float]:
    """The joint whose torque came nearest its limit, and the ratio."""
    tau = result.log.get("tau")
    if tau is None or not len(tau):
        return "", float("nan")
    ratio = np.max(np.abs(tau), axis=0) / np.maximum(tau_max, 1e-9)
    i = int(np.argmax(ratio))
    return names[i], float(ratio[i])


def advice(result: CheckResult, leg_joints: set[str]) -> list[str]:
    """What to change first for each criterion missed, most urgent first.

    Args:
        result: The check (``missed`` and ``peak_joint`` filled).
        leg_joints: Names of the leg joints (a leg at its torque limit
            wants a slower gait; an arm, a stiffer posture).
    """
    out = []
    s = result.walk.summary
    length, ss, ds = result.timing
    missed = result.missed["walk"]
    if result.stand.fell or result.missed["stand"]:
        out.append(
            "it does not stand: check the [posture] (soles flat, COM over "
            "the support) and the sole rectangle before the gait "
            f"(standing misses: {', '.join(result.missed['stand'])})")
    if "torque <= 95 % of limit" in missed:
        j = result.peak_joint
        if j in leg_joints:
            out.append(
                f"{j} peaks at {s['tau_over_limit_max']:.0%} of its torque "
                f"limit: slow the swing first ([walking] single_support = "
                f"{ss + 0.2:g}), then shorten the steps (step_length = "
                f"{round(0.7 * length, 2):g}); if the URDF's limit of {j} "
                "is wrong, set it in [actuators.torque_limits]")
        else:
            out.append(
                f"{j} (off the legs) peaks at {s['tau_over_limit_max']:.0%} "
                f"of its torque limit: hold the upper body stiffer "
                f"([controller.qp] w_posture = 10) or raise [actuators] "
                "armature")
    if result.walk.fell or "ZMP margin >= 10 mm" in missed:
        out.append(
            f"ZMP margin {s.get('zmp_margin_min', float('nan')) * 1e3:.1f} "
            f"mm: shorten the steps first (step_length = "
            f"{round(0.7 * length, 2):g}), then lengthen the double "
            f"support (double_support = {ds + 0.1:g})")
    if any(k.startswith("COM RMS") for k in missed):
        out.append(
            "COM RMS error >= 20 mm: lengthen the swing (single_support = "
            f"{ss + 0.2:g}) or raise [controller] gamma within (19)")
    if "slip < 5 mm" in missed or "friction cones" in missed:
        out.append("the stance sole slips: shorter steps, or check "
                   "[controller.qp] mu against the plant's friction")
    if "tilt < 2 deg" in missed:
        out.append("a stance sole tilts: check the sole frame (level, on "
                   "the foot's bottom) and the rectangle against the "
                   "collision geometry")
    return out


def check_robot(name: str, *, steps: int = CHECK_STEPS,
                stand_time: float = STAND_TIME,
                step_length: float | None = None,
                single_support: float | None = None,
                double_support: float | None = None,
                out_dir: str | Path | None = None) -> CheckResult:
    """Stand, walk ``steps`` straight steps, and judge both runs.

    Args:
        name: Description name (found on ``WBC_ROBOTS_PATH`` or shipped).
        steps: Straight steps walked.
        stand_time: Standing time, in [s].
        step_length: Step length, in [m] (None: the description's).
        single_support: Swing duration, in [s] (None: the description's).
        double_support: Double support, in [s] (None: the description's).
        out_dir: Folder for the walk's run files (None: none written).

    Returns:
        The check, with its advice.
    """
    robot = load_robot(name)
    stand = run_walk(WalkConfig(robot=name,
                                plan=standing_plan(robot, stand_time),
                                settle_time=0.0, state=CHECK_STATE),
                     plots=False, replay=False)
    config = WalkConfig(robot=name, gait="straight", steps=steps,
                        step_length=step_length,
                        single_support=single_support,
                        double_support=double_support, state=CHECK_STATE)
    walk = run_walk(config, out_dir, plots=out_dir is not None,
                    replay=False)
    desc = find_description(name)
    timing = (desc.walking_limits.step_length if step_length is None
              else step_length,
              desc.walking_limits.single_support if single_support is None
              else single_support,
              desc.walking_limits.double_support if double_support is None
              else double_support)
    names = list(robot.model.names)[2:]
    joint, _ = _peak_joint(walk, names, robot.tau_max)
    result = CheckResult(
        name=name, stand=stand, walk=walk,
        missed={"stand": missed_criteria(stand),
                "walk": missed_criteria(walk)},
        peak_joint=joint, timing=timing)
    legs = _leg_joints(robot)
    result.advice = advice(result, legs)
    return result


def _leg_joints(robot: Any) -> set[str]:
    """Joints on the chains from the base to the sole frames."""
    model = robot.model
    out = set()
    for fid in robot.sole_frame_ids.values():
        j = model.frames[fid].parentJoint
        while j > 1:
            out.add(model.names[j])
            j = model.parents[j]
    return out


def summary_lines(result: CheckResult) -> list[str]:
    """The check printed: the figures, the criteria missed, the advice."""
    s, st = result.walk.summary, result.stand.summary
    length, ss, ds = result.timing
    speed = length / (ss + ds)
    lines = [
        f"check of {result.name}: stand {STAND_TIME:g} s: "
        + ("FELL" if result.stand.fell else
           f"ZMP margin min {st['zmp_margin_min'] * 1e3:.1f} mm, torque "
           f"peak {st['tau_over_limit_max']:.0%}"),
        f"  walk {len(result.walk.plan.steps) if result.walk.plan else 0} "
        f"steps of {length:g} m, {ss:g} s + {ds:g} s ({speed:.2f} m/s): "
        + (f"FELL ({result.walk.fall_reason})" if result.walk.fell
           else "no fall"),
        f"  ZMP margin min {s['zmp_margin_min'] * 1e3:.1f} mm; torque peak "
        f"{s['tau_over_limit_max']:.0%} of the limit ({result.peak_joint});"
        f" COM RMS error x/y {s['com_rms_error_x'] * 1e3:.1f} / "
        f"{s['com_rms_error_y'] * 1e3:.1f} mm; slip "
        f"{s['max_sole_slip'] * 1e3:.2f} mm",
    ]
    if result.passed:
        lines.append("  meets the acceptance criteria of docs/robots.md")
    else:
        missed = sorted(set(result.missed["stand"] + result.missed["walk"]))
        lines.append(f"  misses: {', '.join(missed)}")
        lines += [f"  change first: {a}" for a in result.advice]
    return lines


@dataclass
class Rung:
    """One try of the ladder: a gait and whether it met the criteria.

    Attributes:
        step_length: Step length, in [m].
        single_support: Swing duration, in [s].
        double_support: Double support, in [s].
        passed: Whether the walk met every criterion.
        missed: The criteria missed (or why the plan was refused).
        zmp_margin: Minimum ZMP margin, in [m] (NaN: not walked).
        torque_peak: Torque peak over the limit (NaN: not walked).
    """

    step_length: float
    single_support: float
    double_support: float
    passed: bool
    missed: list[str]
    zmp_margin: float = math.nan
    torque_peak: float = math.nan

    @property
    def speed(self) -> float:
        """Walking speed, in [m/s]."""
        return self.step_length / (self.single_support
                                   + self.double_support)


#: Slower rungs (step length, single and double support factors), tried
#: in order when the description's gait misses a criterion.
SLOWER = ((0.6, 1.4, 1.2), (0.6, 1.8, 1.2), (0.4, 2.2, 1.4))
#: Faster rungs, tried in order while the gait before meets them all.
FASTER = ((1.25, 1.0, 1.0), (1.5, 1.0, 1.0), (1.5, 0.85, 0.85))


def walk_ladder(name: str, steps: int = CHECK_STEPS,
                first: CheckResult | None = None) -> list[Rung]:
    """A short ladder of gaits around the description's.

    From the description's gait (``first``, or walked here): when it
    misses a criterion, the :data:`SLOWER` rungs (shorter steps, longer
    phases) until one meets them all; when it meets them, the
    :data:`FASTER` rungs (longer steps up to the reach, lateral
    separation included, then shorter phases) until one misses; a rung
    the plan refuses counts as missed. Each rung walks ``steps``
    straight steps.

    Returns:
        The rungs tried, the description's first.
    """
    desc = find_description(name)
    length = desc.walking_limits.step_length
    ss = desc.walking_limits.single_support
    ds = desc.walking_limits.double_support
    # the plan's reach holds the stance-to-target distance, lateral
    # separation included: the longest step that the reach allows
    feet = initial_footholds(load_robot(name))
    sep = float(np.linalg.norm(feet["left"].xy - feet["right"].xy))
    reach = math.sqrt(max(desc.walking_limits.max_step_length ** 2
                          - sep ** 2, 0.0))

    def walk(lg: float, s1: float, d1: float) -> Rung:
        try:
            result = run_walk(WalkConfig(
                robot=name, gait="straight", steps=steps, step_length=lg,
                single_support=s1, double_support=d1, state=CHECK_STATE),
                plots=False, replay=False)
        except WbcError as exc:
            return Rung(lg, s1, d1, False, [f"refused ({exc})"])
        missed = missed_criteria(result)
        return Rung(lg, s1, d1, not missed, missed,
                    result.summary.get("zmp_margin_min", math.nan),
                    result.summary.get("tau_over_limit_max", math.nan))

    if first is None:
        rungs = [walk(length, ss, ds)]
    else:
        missed = first.missed["walk"]
        s = first.walk.summary
        rungs = [Rung(length, ss, ds, not missed, missed,
                      s.get("zmp_margin_min", math.nan),
                      s.get("tau_over_limit_max", math.nan))]
    passed = rungs[0].passed
    for k_len, k_ss, k_ds in (FASTER if passed else SLOWER):
        gait = (math.floor(min(length * k_len, reach) * 100) / 100,
                round(ss * k_ss, 2), round(ds * k_ds, 2))
        last = rungs[-1]
        if gait == (last.step_length, last.single_support,
                    last.double_support):
            continue  # capped by the reach: the same gait again
        rung = walk(*gait)
        rungs.append(rung)
        if rung.passed != passed:
            break
    return rungs


def fastest(rungs: list[Rung]) -> Rung | None:
    """The fastest rung that met every criterion, or None."""
    good = [r for r in rungs if r.passed]
    return max(good, key=lambda r: r.speed) if good else None


def keep_gait(path: Path, rung: Rung) -> None:
    """Write a rung's gait into a description's ``[walking]`` table.

    Rewrites the ``step_length``, ``single_support`` and
    ``double_support`` lines that ``wbc robots new`` wrote (and its
    stamp: the file stays one it wrote).
    """
    from .outputs import STAMP, edited, stamped

    text = path.read_text()
    ours = not edited(text)  # unedited: stamped again below
    if text.startswith(STAMP):
        text = text.partition("\n")[2]
    lines = text.splitlines()
    values = {"step_length": rung.step_length,
              "single_support": rung.single_support,
              "double_support": rung.double_support}
    for i, line in enumerate(lines):
        key = line.split("=")[0].strip()
        if key in values:
            lines[i] = (f"{key} = {values.pop(key):g}    # the fastest "
                        "gait of the --walk ladder that met the criteria")
    text = "\n".join(lines) + "\n"
    path.write_text(stamped(text) if ours else text)
