"""Campaign files: the TOML schema and its expansion into trial specs.

A campaign file has a ``[campaign]`` table (name, robot), a ``[walk]``
table (the walk every trial starts from and the survival criterion), an
optional ``[push]`` table (phases, directions, and impulses as a grid or
a ``[push.bisection]``) and an optional ``[sweep]`` table (a list of
values per swept parameter; the trials are their Cartesian product, times
the seeds). Every table is parsed by :func:`wbc.schema.parse`: a wrong
key, type or range is one :class:`~wbc.exceptions.InvalidConfig` line
naming the file, the table and the key.

A trial specification is a flat dict of JSON scalars (:data:`SPEC_KEYS`);
its id is a hash of its canonical JSON, so the same trial has the same id
in every run of the campaign (what makes a campaign resumable).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from ...exceptions import InvalidConfig
from ...schema import load_toml, parse, setting
from ...simulation.plants import ENGINES

PHASES = ("standing", "mid_single_support", "after_touchdown")
SCENARIOS = ("standing", "walk")


def _increasing(values: list[float]) -> bool:
    return all(a < b for a, b in zip(values, values[1:]))


@dataclass(frozen=True)
class CampaignTable:
    """``[campaign]``: what the campaign is.

    Attributes:
        name: Campaign name (names the output).
        robot: Robot description name.
        description: One line saying what the campaign measures.
    """

    name: str = setting()
    robot: str = "talos_reduced"
    description: str = ""


@dataclass(frozen=True)
class WalkTable:
    """``[walk]``: the walk of every trial and what survival means.

    Attributes:
        scenario: ``walk`` (a straight walk) or ``standing`` (an in-place
            plan whose initial double support is ``standing_time``) for
            trials without a push; a push's phase decides otherwise.
        steps: Steps of the straight walk.
        step_length: Step length, in [m].
        single_support: Swing duration, in [s].
        double_support: Double support between steps, in [s].
        standing_time: Initial double support of the standing plan, in
            [s].
        mu: Plant friction coefficient.
        horizon: Survival is judged at the end of the walk (the whole
            plan and 1 s of settling), and at least this long after the
            push ends, in [s].
        max_tilt_deg: Survival: base tilt below this at the end, in
            [deg].
        min_height_ratio: Survival: base height at least this fraction
            of its start at the end.
        engine: Plant engine, ``pinocchio`` or ``mujoco``.
    """

    scenario: str = setting("walk", choices=SCENARIOS)
    steps: int = setting(4, ge=3)
    step_length: float = setting(0.2, ge=0.0)
    single_support: float = setting(0.8, gt=0.0)
    double_support: float = setting(0.3, gt=0.0)
    standing_time: float = setting(6.0, gt=0.0)
    mu: float = setting(0.8, gt=0.0)
    horizon: float = setting(2.0, gt=0.0)
    max_tilt_deg: float = setting(15.0, gt=0.0, lt=90.0)
    min_height_ratio: float = setting(0.8, gt=0.0, lt=1.0)
    engine: str = setting("pinocchio", choices=ENGINES)


@dataclass(frozen=True)
class BisectionTable:
    """``[push.bisection]``: the push limit by bisection on the impulse.

    Impulses are tried on the grid ``low + k * resolution``; the limit
    is the largest impulse survived below the smallest one that falls
    (assuming survival is monotonic in the impulse).

    Attributes:
        low: Lowest impulse tried, in [N.s].
        high: Highest impulse tried, in [N.s].
        resolution: Grid step, in [N.s].
    """

    low: float = setting(ge=0.0)
    high: float = setting(gt=0.0)
    resolution: float = setting(2.0, gt=0.0)


@dataclass(frozen=True)
class PushTable:
    """``[push]``: the pushes of the campaign.

    Attributes:
        phases: Among ``standing`` (push at ``standing_time``),
            ``mid_single_support`` (centred on the middle of the swing of
            step ``step``) and ``after_touchdown`` (``touchdown_delay``
            after the planned touchdown of step ``step``).
        directions_deg: Push directions, in [deg] (0 = forward, 90 =
            left).
        impulses: A grid of impulses, in [N.s] (instead of a bisection).
        bisection: The bisection on the impulse (instead of a grid).
        duration: How long each push is held, in [s].
        frame: Frame pushed; empty: the base (pelvis).
        step: Step (1-based) of the walking phases.
        standing_time: Start of a standing push, in [s].
        touchdown_delay: Delay of an ``after_touchdown`` push after the
            planned touchdown, in [s].
    """

    phases: list[str] = setting(check=(
        lambda v: bool(v) and set(v) <= set(PHASES) and len(set(v)) ==
        len(v), f"a non-empty list of distinct phases among {PHASES}"))
    directions_deg: list[float] = setting(
        default_factory=lambda: [0.0],
        check=(lambda v: bool(v), "a non-empty list of numbers"))
    impulses: list[float] = setting(default_factory=list, ge=0.0)
    bisection: BisectionTable | None = None
    duration: float = setting(0.1, gt=0.0)
    frame: str = ""
    step: int = setting(3, ge=1)
    standing_time: float = setting(1.0, ge=0.0)
    touchdown_delay: float = setting(0.05, ge=0.0)


def _list(name: str, lo: float | None = None, gt: float | None = None,
          ) -> Any:
    return setting(default_factory=list, ge=lo, gt=gt)


@dataclass(frozen=True)
class SweepTable:
    """``[sweep]``: swept parameters, one list of values each.

    Trials are the Cartesian product of the non-empty lists (an empty
    list keeps the default), times ``seeds``.

    Attributes:
        gamma: Controller gain gamma of (18), in [1/s]; swept gains are
            not rejected outside (19) (the trial records whether (19)
            holds).
        zeta: Damping ratio zeta of (18).
        mu: Plant friction coefficient.
        mass_scale: Factor on every body's mass and inertia in the plant
            (the controller keeps the nominal model).
        torso_com_offset: Shift of the torso's CoM in the plant along the
            torso frame's x axis, in [m].
        noise_q: Std of the noise on the measured joint positions, in
            [rad].
        noise_v: Std of the noise on the measured joint velocities, in
            [rad/s].
        torque_delay: Torque delay, in [ticks].
        step_length: Step length, in [m].
        single_support: Swing duration, in [s].
        engine: Plant engines (``pinocchio``, ``mujoco``): the same
            trials on each.
        seeds: Seeds of the state noise.
    """

    gamma: list[float] = _list("gamma", gt=0.0)
    zeta: list[float] = _list("zeta", gt=0.0)
    mu: list[float] = _list("mu", gt=0.0)
    mass_scale: list[float] = _list("mass_scale", gt=0.0)
    torso_com_offset: list[float] = _list("torso_com_offset")
    noise_q: list[float] = _list("noise_q", lo=0.0)
    noise_v: list[float] = _list("noise_v", lo=0.0)
    torque_delay: list[int] = _list("torque_delay", lo=0)
    step_length: list[float] = _list("step_length", lo=0.0)
    single_support: list[float] = _list("single_support", gt=0.0)
    engine: list[str] = setting(default_factory=list, check=(
        lambda v: set(v) <= set(ENGINES) and len(set(v)) == len(v),
        f"a list of distinct engines among {list(ENGINES)}"))
    seeds: list[int] = setting(default_factory=lambda: [0], ge=0)


#: Parameters of :class:`SweepTable` (``seeds`` aside), in table order.
SWEEP_KEYS = ("gamma", "zeta", "mu", "mass_scale", "torso_com_offset",
              "noise_q", "noise_v", "torque_delay", "step_length",
              "single_support", "engine")


@dataclass(frozen=True)
class CampaignFile:
    """Schema of a campaign file."""

    campaign: CampaignTable = setting()
    walk: WalkTable = setting(default_factory=WalkTable)
    push: PushTable | None = None
    sweep: SweepTable = setting(default_factory=SweepTable)


#: Keys of a trial specification and their defaults (no push, nominal).
SPEC_KEYS: dict[str, Any] = {
    "robot": "talos_reduced", "scenario": "walk", "steps": 4,
    "step_length": 0.2, "single_support": 0.8, "double_support": 0.3,
    "standing_time": 6.0, "mu": 0.8, "gamma": None, "zeta": None,
    "mass_scale": 1.0, "torso_com_offset": 0.0, "noise_q": 0.0,
    "noise_v": 0.0, "torque_delay": 0, "seed": 0, "push_phase": "",
    "push_direction_deg": 0.0, "push_impulse": 0.0, "push_duration": 0.1,
    "push_frame": "", "push_step": 3, "push_time": 1.0,
    "touchdown_delay": 0.05, "horizon": 2.0, "max_tilt_deg": 15.0,
    "min_height_ratio": 0.8, "engine": "pinocchio",
}


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign.

    Attributes:
        file: The parsed file.
        source: Path of the file.
        groups: Trial specifications without their impulse, one per
            bisection (for a bisection campaign), else complete specs.
        impulses: The impulse grid (empty: bisection or no push).
    """

    file: CampaignFile
    source: str
    groups: tuple[dict[str, Any], ...]
    impulses: tuple[float, ...]

    @property
    def name(self) -> str:
        """Campaign name."""
        return self.file.campaign.name

    @property
    def bisection(self) -> BisectionTable | None:
        """The bisection, or None."""
        push = self.file.push
        return push.bisection if push is not None else None

    def grid_trials(self) -> list[dict[str, Any]]:
        """Every trial of a campaign without bisection."""
        if self.bisection is not None:
            raise InvalidConfig(f"{self.source}: a bisection campaign's "
                                "trials come in rounds")
        if not self.impulses:
            return [dict(g) for g in self.groups]
        return [dict(g, push_impulse=i) for g in self.groups
                for i in self.impulses]

    def swept(self) -> list[str]:
        """Names of the swept parameters (lists of more than one value)."""
        sweep = self.file.sweep
        out = [k for k in SWEEP_KEYS if len(getattr(sweep, k)) > 1]
        if len(sweep.seeds) > 1:
            out.append("seed")
        return out


def trial_id(spec: dict[str, Any]) -> str:
    """Stable id of a trial: a hash of its canonical JSON.

    The default engine (``pinocchio``) is left out of the hash, so the
    trials of campaigns written before the engine was a key keep their
    ids (and their stored results).
    """
    if spec.get("engine") == ENGINES[0]:
        spec = {k: v for k, v in spec.items() if k != "engine"}
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def group_id(spec: dict[str, Any]) -> str:
    """Id of a trial's bisection group: its spec without the impulse."""
    return trial_id({k: v for k, v in spec.items() if k != "push_impulse"})


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file.

    Raises:
        InvalidConfig: Missing file, invalid TOML, an unknown table or
            key, a wrong value (one line naming file, table and key), or
            a ``[push]`` with both or neither of ``impulses`` and
            ``[push.bisection]``.
        UnknownRobot: No description of that robot.
    """
    source = str(path)
    parsed = parse(CampaignFile, load_toml(path), source=source)
    return expand(parsed, source)


def expand(parsed: CampaignFile, source: str = "") -> Campaign:
    """Expand a parsed campaign file into trial specifications.

    Raises:
        InvalidConfig: Inconsistent push impulses or bisection bounds.
    """
    from ...model.robot import find_description

    find_description(parsed.campaign.robot)
    walk, push, sweep = parsed.walk, parsed.push, parsed.sweep
    base = dict(SPEC_KEYS)
    base.update(robot=parsed.campaign.robot, scenario=walk.scenario,
                steps=walk.steps, step_length=walk.step_length,
                single_support=walk.single_support,
                double_support=walk.double_support,
                standing_time=walk.standing_time, mu=walk.mu,
                horizon=walk.horizon, max_tilt_deg=walk.max_tilt_deg,
                min_height_ratio=walk.min_height_ratio, engine=walk.engine)
    impulses: tuple[float, ...] = ()
    pushes: list[dict[str, Any]] = [{}]
    if push is not None:
        impulses = _check_impulses(push, source)
        if push.frame:
            _check_frame(parsed.campaign.robot, push.frame, source)
        pushes = [{"push_phase": ph, "push_direction_deg": d,
                   "scenario": "standing" if ph == "standing" else "walk",
                   "push_duration": push.duration,
                   "push_frame": push.frame, "push_step": push.step,
                   "push_time": push.standing_time,
                   "touchdown_delay": push.touchdown_delay}
                  for ph in push.phases for d in push.directions_deg]
    axes = [(k, getattr(sweep, k)) for k in SWEEP_KEYS
            if getattr(sweep, k)]
    names = [k for k, _ in axes]
    groups = []
    for values in itertools.product(*(v for _, v in axes)):
        for seed in sweep.seeds:
            for p in pushes:
                spec = dict(base, seed=seed, **dict(zip(names, values)))
                spec.update(p)
                groups.append(spec)
    if len({trial_id(g) for g in groups}) != len(groups):
        raise InvalidConfig(f"{source} [sweep]: a value is repeated "
                            "(two trials would be the same)",
                            file=source, table="sweep")
    return Campaign(parsed, source, tuple(groups), impulses)


def _check_frame(robot: str, frame: str, source: str) -> None:
    from ...model.robot import load_robot

    model = load_robot(robot).model
    if not model.existFrame(frame):
        names = sorted({f.name for f in model.frames})
        close = [n for n in names if frame.lower() in n.lower()][:5]
        raise InvalidConfig(
            f"{source} [push] frame: expected a frame of {robot}, got "
            f"{frame!r}" + (f" (e.g. {', '.join(close)})" if close else
                            ""), file=source, table="push", key="frame")


def _check_impulses(push: PushTable, source: str) -> tuple[float, ...]:
    if (push.bisection is None) == (not push.impulses):
        raise InvalidConfig(
            f"{source} [push]: expected either impulses or a "
            "[push.bisection] table, got "
            f"{'both' if push.bisection else 'neither'}",
            file=source, table="push")
    b = push.bisection
    if b is not None:
        if not b.high > b.low or b.resolution > b.high - b.low:
            raise InvalidConfig(
                f"{source} [push.bisection] high: expected high > low + "
                f"resolution, got low = {b.low:g}, high = {b.high:g}, "
                f"resolution = {b.resolution:g}", file=source,
                table="push.bisection", key="high")
        return ()
    if not _increasing(push.impulses):
        raise InvalidConfig(
            f"{source} [push] impulses: expected increasing values, got "
            f"{push.impulses!r}", file=source, table="push",
            key="impulses")
    return tuple(push.impulses)


def describe(campaign: Campaign) -> dict[str, Any]:
    """The campaign file as a JSON-able dict (for the report)."""
    return asdict(campaign.file)


def is_number(x: Any) -> bool:
    """Whether ``x`` is a finite real number (not a bool)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and \
        math.isfinite(x)
