"""Campaign files: the TOML schema and its expansion into trial specs.

A campaign file has a ``[campaign]`` table (name, robot), a ``[walk]``
table (the walk every trial starts from and the survival criterion), an
optional ``[push]`` table (phases, directions, and impulses as a grid or
a ``[push.bisection]``) and an optional ``[sweep]`` table (a list of
values per swept parameter; the trials are their Cartesian product, times
the seeds). Every table is parsed by :func:`wbc.schema.parse`: a wrong
key, type or range is one :class:`~wbc.exceptions.InvalidConfig` line
naming the file, the table and the key.

A trial specification is the flat record of its typed setup
(:class:`TrialSpec`, :data:`SPEC_KEYS` its defaults), a flat dict of JSON
scalars; its id is a hash of its canonical JSON, so the same trial has
the same id in every run of the campaign (what makes a campaign resumable).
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
from ...schema import declared_default, load_toml, parse, setting
from ...simulation.loop import STATE_SOURCES, TRUE_STATE
from ...simulation.plants import ENGINES
from ..config import SENSOR_SCALES, TRUE_STATE_NOISE
from .trial_spec import TrialSpec

PHASES = ("standing", "mid_single_support", "after_touchdown", "swing",
          "transfer")
SCENARIOS = ("standing", "walk")
#: Push directions named relative to the stance foot of the pushed step:
#: the angle from the stance sole's heading, in [deg], for a left stance
#: foot (outward = away from the stance foot, inward = toward it; a right
#: stance foot mirrors them, see :func:`relative_direction_deg`).
RELATIVE_DIRECTIONS = {"forward": 0.0, "backward": 180.0, "outward": -90.0,
                       "inward": 90.0}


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


def _trial(name: str) -> Any:
    """The trial's default of ``name``, declared by :class:`TrialSpec`."""
    return declared_default(TrialSpec, name)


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
            [deg] (:class:`~wbc.simulation.survival.SurvivalRule`).
        min_height_ratio: Survival: base height at least this fraction
            of its start at the end.
        engine: Plant engine, ``pinocchio`` or ``mujoco``.
        state: What the controller measures: ``true`` (the plant's
            state) or ``estimated`` (the robot's sensors through the
            state estimator).
        sensor_noise_scale: Factor on the sensors' white noises and bias
            random walks (estimated state only).
        sensor_bias_scale: Factor on the sensors' constant biases (the
            IMU's start biases, the force/torque offsets).
        sensor_latency: Latency added to every sensor's, in [s].
    """

    scenario: str = setting(_trial("scenario"), choices=SCENARIOS)
    steps: int = setting(_trial("steps"), ge=3)
    step_length: float = setting(_trial("step_length"), ge=0.0)
    single_support: float = setting(_trial("single_support"), gt=0.0)
    double_support: float = setting(_trial("double_support"), gt=0.0)
    standing_time: float = setting(_trial("standing_time"), gt=0.0)
    mu: float = setting(_trial("mu"), gt=0.0)
    horizon: float = setting(_trial("horizon"), gt=0.0)
    max_tilt_deg: float = setting(_trial("max_tilt_deg"), gt=0.0, lt=90.0)
    min_height_ratio: float = setting(_trial("min_height_ratio"), gt=0.0,
                                      lt=1.0)
    engine: str = setting(_trial("engine"), choices=ENGINES)
    state: str = setting(_trial("state"), choices=STATE_SOURCES)
    sensor_noise_scale: float = setting(_trial("sensor_noise_scale"),
                                        ge=0.0)
    sensor_bias_scale: float = setting(_trial("sensor_bias_scale"), ge=0.0)
    sensor_latency: float = setting(_trial("sensor_latency"), ge=0.0)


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
            step ``step``), ``after_touchdown`` (``touchdown_delay``
            after the planned touchdown of step ``step``), ``swing``
            (starting at each of ``swing_fractions`` of the swing of step
            ``step``) and ``transfer`` (centred on the middle of the
            double support before step ``step``).
        directions_deg: Push directions in the world, in [deg] (0 =
            forward, 90 = left); default ``[0]`` unless ``directions``
            is given.
        directions: Push directions named relative to the stance foot
            of step ``step`` (the foot that carries the robot during or
            after the push; standing: of the plan's first step), among
            ``forward``, ``backward``, ``outward`` (away from the stance
            foot) and ``inward`` (toward it), resolved to world degrees
            from the plan.
        swing_fractions: Push starts of the ``swing`` phase, as
            fractions of the swing duration (0 = lift-off, 1 =
            touchdown).
        impulses: A grid of impulses, in [N.s] (instead of a bisection).
        delta_v: A grid of velocity changes, in [m/s]: impulses = delta_v
            x the robot's model mass (instead of ``impulses``).
        scan_beyond: With a grid: -1 tries every point; n >= 0 tries
            them in increasing order and stops n points above the first
            that fell (the points below it are all tried, those above it
            show survival that is not monotonic).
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
    directions_deg: list[float] = setting(default_factory=list)
    directions: list[str] = setting(default_factory=list, check=(
        lambda v: set(v) <= set(RELATIVE_DIRECTIONS) and len(set(v)) ==
        len(v), f"a list of distinct names among "
        f"{list(RELATIVE_DIRECTIONS)}"))
    swing_fractions: list[float] = setting(
        default_factory=lambda: [0.5], check=(
            lambda v: bool(v) and all(0.0 <= f < 1.0 for f in v)
            and len(set(v)) == len(v),
            "a non-empty list of distinct fractions in [0, 1)"))
    impulses: list[float] = setting(default_factory=list, ge=0.0)
    delta_v: list[float] = setting(default_factory=list, ge=0.0)
    scan_beyond: int = setting(-1, ge=-1)
    bisection: BisectionTable | None = None
    duration: float = setting(_trial("push_duration"), gt=0.0)
    frame: str = _trial("push_frame")
    step: int = setting(_trial("push_step"), ge=1)
    standing_time: float = setting(_trial("push_time"), ge=0.0)
    touchdown_delay: float = setting(_trial("touchdown_delay"), ge=0.0)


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
        state: State sources (``true``, ``estimated``); a true-state
            trial keeps the sensor keys at their defaults (it reads no
            sensor), so it is one trial whatever they sweep.
        sensor_noise_scale: Factors on the sensors' noises.
        sensor_bias_scale: Factors on the sensors' constant biases.
        sensor_latency: Latencies added to every sensor's, in [s].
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
    state: list[str] = setting(default_factory=list, check=(
        lambda v: set(v) <= set(STATE_SOURCES) and len(set(v)) == len(v),
        f"a list of distinct state sources among {list(STATE_SOURCES)}"))
    sensor_noise_scale: list[float] = _list("sensor_noise_scale", lo=0.0)
    sensor_bias_scale: list[float] = _list("sensor_bias_scale", lo=0.0)
    sensor_latency: list[float] = _list("sensor_latency", lo=0.0)
    seeds: list[int] = setting(default_factory=lambda: [0], ge=0)


#: Parameters of :class:`SweepTable` (``seeds`` aside), in table order.
SWEEP_KEYS = ("gamma", "zeta", "mu", "mass_scale", "torso_com_offset",
              "noise_q", "noise_v", "torque_delay", "step_length",
              "single_support", "engine", "state", "sensor_noise_scale",
              "sensor_bias_scale", "sensor_latency")
#: The trial keys that scale the sensor models: read on the estimated
#: state only.
SENSOR_KEYS = SENSOR_SCALES


@dataclass(frozen=True)
class CampaignFile:
    """Schema of a campaign file."""

    campaign: CampaignTable = setting()
    walk: WalkTable = setting(default_factory=WalkTable)
    push: PushTable | None = None
    sweep: SweepTable = setting(default_factory=SweepTable)


#: Keys of a trial specification and their defaults (no push, nominal):
#: the flat record of the default :class:`TrialSpec`.
SPEC_KEYS: dict[str, Any] = TrialSpec().flat()
#: Keys left out of a trial's id at these values: added after campaigns
#: had stored results, whose trials keep their ids. The values those
#: trials had, not today's defaults: ``state`` was ``true`` before the
#: estimator existed (its default is now ``estimated``).
LATER_KEYS = {"engine": "pinocchio", "push_swing_fraction": 0.5,
              "push_direction": "", "push_stance_foot": "",
              "state": TRUE_STATE,
              **{k: _trial(k) for k in SENSOR_KEYS}}


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign.

    Attributes:
        file: The parsed file.
        source: Path of the file.
        groups: Trial specifications without their impulse, one per
            bisection (for a bisection campaign), else complete specs.
        impulses: The impulse grid (empty: bisection or no push).
        mass: The robot's model mass, in [kg] (impulse / mass is the
            velocity change of a push).
    """

    file: CampaignFile
    source: str
    groups: tuple[dict[str, Any], ...]
    impulses: tuple[float, ...]
    mass: float = math.nan

    @property
    def name(self) -> str:
        """Campaign name."""
        return self.file.campaign.name

    @property
    def scan_beyond(self) -> int:
        """Points tried above a grid's first fall (-1: the whole grid)."""
        push = self.file.push
        return push.scan_beyond if push is not None and self.impulses \
            else -1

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

    The keys of :data:`LATER_KEYS` at their value there (the default
    engine ``pinocchio``, ...) are left out of the hash, so the trials
    of campaigns written before those keys existed keep their ids (and
    their stored results).
    """
    spec = {k: v for k, v in spec.items()
            if not (k in LATER_KEYS and v == LATER_KEYS[k])}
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
                min_height_ratio=walk.min_height_ratio, engine=walk.engine,
                state=walk.state,
                **{k: getattr(walk, k) for k in SENSOR_KEYS})
    _check_sensor_axes(walk, sweep, source)
    impulses: tuple[float, ...] = ()
    pushes: list[dict[str, Any]] = [{}]
    robot: Any = None
    if push is not None and (push.delta_v or push.directions):
        from .trial import _nominal_robot

        robot = _nominal_robot(parsed.campaign.robot)
    mass = robot.mass if robot is not None else math.nan
    if push is not None:
        impulses = _check_impulses(push, source, mass)
        if push.frame:
            _check_frame(parsed.campaign.robot, push.frame, source)
        directions: list[Any] = list(push.directions_deg) + list(
            push.directions)
        if not directions:
            directions = [0.0]
        pushes = [{"push_phase": ph,
                   "scenario": "standing" if ph == "standing" else "walk",
                   "push_duration": push.duration,
                   "push_frame": push.frame, "push_step": push.step,
                   "push_time": push.standing_time,
                   "touchdown_delay": push.touchdown_delay,
                   "push_swing_fraction": f,
                   "push_direction": d if isinstance(d, str) else "",
                   "push_direction_deg": 0.0 if isinstance(d, str)
                   else float(d)}
                  for ph in push.phases
                  for f in (push.swing_fractions if ph == "swing"
                            else [LATER_KEYS["push_swing_fraction"]])
                  for d in directions]
    axes = [(k, getattr(sweep, k)) for k in SWEEP_KEYS
            if getattr(sweep, k)]
    names = [k for k, _ in axes]
    groups = []
    collapsed: set[str] = set()  # true-state trials of several sweeps
    for values in itertools.product(*(v for _, v in axes)):
        for seed in sweep.seeds:
            for p in pushes:
                spec = dict(base, seed=seed, **dict(zip(names, values)))
                spec.update(p)
                if spec["push_direction"]:
                    _resolve_direction(robot, spec, source)
                if spec["state"] == TRUE_STATE:
                    # no sensor is read: one trial whatever they sweep
                    spec.update({k: SPEC_KEYS[k] for k in SENSOR_KEYS})
                    if trial_id(spec) in collapsed:
                        continue
                    collapsed.add(trial_id(spec))
                groups.append(spec)
    if len({trial_id(g) for g in groups}) != len(groups):
        raise InvalidConfig(f"{source} [sweep]: a value is repeated "
                            "(two trials would be the same)",
                            file=source, table="sweep")
    return Campaign(parsed, source, tuple(groups), impulses, mass)


def _check_sensor_axes(walk: WalkTable, sweep: SweepTable,
                       source: str) -> None:
    """Sensor scales only in a campaign with estimated-state trials.

    Raises:
        InvalidConfig: A sensor key away from its default in ``[walk]``
            or swept while no trial runs on the estimated state, or the
            joint-state noise swept while one does.
    """
    states = sweep.state or [walk.state]
    if "estimated" in states:
        for key in TRUE_STATE_NOISE:
            if getattr(sweep, key):
                raise InvalidConfig(
                    f"{source} [sweep] {key}: the joint-state noise is of "
                    f"the true state only, got trials with state "
                    f"'estimated' ([walk] state = \"true\" for a noise "
                    f"sweep)", file=source, table="sweep", key=key)
        return
    for table, given in (("walk", lambda k: getattr(walk, k)
                          != SPEC_KEYS[k]),
                         ("sweep", lambda k: bool(getattr(sweep, k)))):
        for key in SENSOR_KEYS:
            if given(key):
                raise InvalidConfig(
                    f"{source} [{table}] {key}: the sensors are read on "
                    f"the estimated state only, got no trial with state "
                    f"'estimated' ([walk] state or [sweep] state)",
                    file=source, table=table, key=key)


def relative_direction_deg(name: str, stance_foot: str,
                           heading_deg: float) -> float:
    """World direction of a push named relative to a stance foot.

    Args:
        name: A key of :data:`RELATIVE_DIRECTIONS`.
        stance_foot: ``left`` or ``right``.
        heading_deg: The stance sole's heading in the world, in [deg].

    Returns:
        The world direction in [0, 360), in [deg] (0 = +x, 90 = +y):
        for a left stance foot inward is to the left of its heading,
        outward to the right; mirrored for a right stance foot.
    """
    rel = RELATIVE_DIRECTIONS[name]
    if stance_foot == "right":
        rel = -rel
    return round((heading_deg + rel) % 360.0, 9)


def _resolve_direction(robot: Any, spec: dict[str, Any],
                       source: str) -> None:
    """Set a relative push's stance foot and world direction (in place).

    The stance foot is that of step ``push_step`` (the foot on the
    ground in its swing, the foot the double support before it shifts
    onto); standing, that of the plan's first step.
    """
    from .trial import _plan

    plan = _plan(robot, spec)
    swings = [ph for ph in plan.phases if ph.kind == "single"]
    k = 1 if spec["push_phase"] == "standing" else spec["push_step"]
    if not 1 <= k <= len(swings):
        raise InvalidConfig(f"{source} [push] step: expected at most "
                            f"{len(swings)} (the plan's steps), got {k}",
                            file=source, table="push", key="step")
    swing = swings[k - 1]
    (stance,) = swing.support
    heading = math.degrees(swing.footholds[stance].yaw)
    spec["push_stance_foot"] = stance
    spec["push_direction_deg"] = relative_direction_deg(
        spec["push_direction"], stance, heading)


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


def _check_impulses(push: PushTable, source: str,
                    mass: float) -> tuple[float, ...]:
    given = [name for name, v in (("impulses", push.impulses),
                                  ("delta_v", push.delta_v),
                                  ("[push.bisection]", push.bisection))
             if v]
    if len(given) != 1:
        raise InvalidConfig(
            f"{source} [push]: expected one of impulses, delta_v or a "
            "[push.bisection] table, got "
            f"{' and '.join(given) if given else 'none'}",
            file=source, table="push")
    if push.delta_v:
        if not _increasing(push.delta_v):
            raise InvalidConfig(
                f"{source} [push] delta_v: expected increasing values, "
                f"got {push.delta_v!r}", file=source, table="push",
                key="delta_v")
        return tuple(round(dv * mass, 9) for dv in push.delta_v)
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
