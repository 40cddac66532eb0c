"""``wbc push``: push-recovery limits by bisection on the impulse.

Two protocols: ``wbc`` (below) and ``ihmc``
(:mod:`~wbc.app.push_ihmc`: 0.05 s torso pushes sized in velocity
change, at 20, 50, 80 % of swing, mid transfer and standing, directions
relative to the stance foot, scanned on a grid).

:class:`PushSpec` says what to measure: a robot, a phase (standing, mid
single support of step 3, just after the touchdown of step 3), a push
point (pelvis or the description's torso frame), a number of directions
evenly spaced counter-clockwise from 0 deg (+x, forward), the push
duration and the impulse grid. :meth:`PushSpec.campaign` turns it into a
bisection :class:`~wbc.app.campaign.spec.Campaign` (one bisection per
direction), so each trial is a pure function of its specification
(:func:`~wbc.app.campaign.trial.run_trial`) and the campaign engine runs
them (:func:`~wbc.app.campaign.runner.run_campaign`): an embedded Dask
``LocalCluster``, an external scheduler, or in this process one trial at
a time. :func:`run_push` then writes ``push.json``, ``push.md`` and
``push_polar.png`` next to the engine's ``results.parquet`` (re-running
with the same output folder skips the trials done).

The walks are those of ``campaigns/push_map.toml``: walk (a) at the
robot's defaults (10 steps, as ``wbc walk``) for the walking phases, and
for ``standing`` an in-place plan whose initial double support outlasts
the push and the horizon. A trial survives when no fall is detected
to the end of the walk (at least ``horizon`` after the push ends) and
the base tilt is then below 15 deg and its height at least 80 % of its
start.
"""

from __future__ import annotations

import importlib.metadata
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from ..exceptions import InvalidConfig
from ..schema import check_fields, declared_default, parse, setting
from ..simulation.loop import STATE_SOURCES
from ..simulation.metrics import RESPONSE_KEYS
from ..simulation.plants import ENGINES
from ..simulation.run_file import json_text
from ..simulation.survival import SurvivalRule
from . import push_ihmc, push_summary
from .campaign.bisection import Grid
from .campaign.report import (
    GENERATED_MARKER,
    KEPT_MARKER,
    push_limits,
    write_push_map,
)
from .campaign.response import recorded, response
from .campaign.runner import (
    CampaignRun,
    check_cluster,
    dask_client,
    run_campaign,
)
from .campaign.spec import Campaign, CampaignFile, expand, group_id, is_number
from .config import WalkConfig, push_frame
from .outputs import claim_doc, claim_output
from .push_ihmc import json_value
from .walk import DEFAULT_STEPS

#: Command-line phase names -> the campaign engine's phases.
PHASES = {"standing": "standing", "mid-single": "mid_single_support",
          "after-touchdown": "after_touchdown"}
#: Push points: the base frame (pelvis) or the description's torso frame.
POINTS = ("pelvis", "torso")
#: Protocols: ``wbc`` (one phase, N world directions, impulses in N s)
#: or ``ihmc`` (:mod:`~wbc.app.push_ihmc`).
PROTOCOLS = ("wbc", "ihmc")

#: Steps of walk (a), as ``wbc walk`` by default.
WALK_STEPS = DEFAULT_STEPS
#: Step whose swing (right foot, the walk starts with it) or touchdown is
#: pushed.
PUSH_STEP = 3
#: Start of the standing push, in [s].
STANDING_PUSH_TIME = 1.0
#: Delay of the after-touchdown push after the planned touchdown, in [s].
TOUCHDOWN_DELAY = 0.05
#: Shortest initial double support of the standing plan, in [s].
STANDING_TIME = 6.0
#: Survival, judged ``horizon`` after the push: the rule's defaults.
SURVIVAL = SurvivalRule()

OUTPUT_FILES = ("push.json", "push.md", "push_polar.png")
#: The options of one protocol only: field -> (protocol, option).
PROTOCOL_OPTIONS = {
    "phase": ("wbc", "--phase"), "point": ("wbc", "--point"),
    "directions": ("wbc", "--directions"),
    "duration": ("wbc", "--duration"),
    "resolution": ("wbc", "--resolution"),
    "min_impulse": ("wbc", "--min-impulse"),
    "max_impulse": ("wbc", "--max-impulse"), "scan": ("wbc", "--scan"),
    "ihmc_phases": ("ihmc", "--ihmc-phase"),
    "world_directions": ("ihmc", "--world-directions"),
    "delta_v_step": ("ihmc", "--delta-v-step"),
    "max_delta_v": ("ihmc", "--max-delta-v"),
    "scan_beyond": ("ihmc", "--scan-beyond")}

#: Columns of a trial kept in ``push.json``.
TRIAL_KEYS = ("trial_id", "push_impulse", "outcome", "survived", "reason",
              "push_start", "fall_time", "simulated_time",
              "final_tilt_deg", "final_height_ratio") + RESPONSE_KEYS + (
                  "wall_time",)


@dataclass(frozen=True)
class PushSpec:
    """What ``wbc push`` measures.

    Phase, point and directions are checked when built; the numbers by
    the campaign schema when :meth:`campaign` builds the bisections (the
    ``[walk]`` and ``[push]`` tables of :mod:`~wbc.app.campaign.spec`).

    Attributes:
        robot: Robot description name.
        phase: ``standing``, ``mid-single`` (the push centred on the
            middle of the swing of step 3, the right foot) or
            ``after-touchdown`` (50 ms after the planned touchdown of
            step 3).
        point: ``pelvis`` (the base frame) or ``torso`` (the
            description's torso frame).
        directions: Number of directions, evenly spaced counter-clockwise
            from 0 deg (+x, forward; 90 deg = left).
        duration: How long each push is held, in [s] (force = impulse /
            duration).
        resolution: Impulse grid step of the bisection, in [N.s].
        min_impulse: Lowest impulse tried, in [N.s].
        max_impulse: Highest impulse tried, in [N.s].
        horizon: Survival is judged at the end of the walk, and at
            least this long after the push ends, in [s].
        scan: Try every impulse of the grid instead of bisecting:
            survival is not monotonic in the impulse, and a scan shows
            the impulses survived above the first that fell.
        engine: Plant engine, ``pinocchio`` or ``mujoco``.
        protocol: ``wbc`` (the fields above) or ``ihmc``
            (:mod:`~wbc.app.push_ihmc`: phase, point, directions,
            duration and the impulse grid are the protocol's; the fields
            below apply).
        ihmc_phases: The IHMC protocol's phases measured, among
            :data:`~wbc.app.push_ihmc.PHASES`.
        world_directions: IHMC protocol: number of world directions
            (evenly spaced from 0 deg) measured besides the four relative
            to the stance foot.
        delta_v_step: IHMC protocol: velocity-change grid step and first
            point, in [m/s].
        max_delta_v: IHMC protocol: last grid point, in [m/s].
        scan_beyond: IHMC protocol: grid points tried past the first
            fall (survival is not monotonic).
        state: What the controller measures, as ``wbc walk --state``:
            ``true`` or ``estimated`` (every judgement stays on the
            plant's truth).
    """

    robot: str = "talos_reduced"
    phase: str = setting("standing", choices=tuple(PHASES))
    point: str = setting("pelvis", choices=POINTS)
    directions: int = setting(8, ge=1)
    duration: float = 0.1
    resolution: float = 2.0
    min_impulse: float = 0.0
    max_impulse: float = 80.0
    horizon: float = 2.0
    scan: bool = False
    engine: str = setting("pinocchio", choices=ENGINES)
    protocol: str = setting("wbc", choices=PROTOCOLS)
    ihmc_phases: tuple[str, ...] = setting(
        tuple(push_ihmc.PHASES), check=(
            lambda v: bool(v) and set(v) <= set(push_ihmc.PHASES)
            and len(set(v)) == len(v),
            f"distinct phases among {list(push_ihmc.PHASES)}"))
    world_directions: int = setting(0, ge=0)
    delta_v_step: float = setting(0.1, gt=0.0)
    max_delta_v: float = setting(0.9, gt=0.0)
    scan_beyond: int = setting(1, ge=0)
    state: str = setting(declared_default(WalkConfig, "state"),
                         choices=STATE_SOURCES)

    def __post_init__(self) -> None:
        """Check phase, point, directions and the impulse range.

        Raises:
            InvalidConfig: A wrong phase, point or number of directions,
                ``max_impulse`` below ``min_impulse + resolution``, or an
                option of the other protocol (:data:`PROTOCOL_OPTIONS`)
                away from its default.
        """
        check_fields(self, source="wbc push")
        default = PushSpec.__dataclass_fields__
        for name, (protocol, flag) in PROTOCOL_OPTIONS.items():
            value = getattr(self, name)
            if protocol != self.protocol and value != default[name].default:
                shown = " ".join(value) if isinstance(value, tuple) \
                    else "" if value is True else f"{value:g}" \
                    if isinstance(value, float) else str(value)
                raise InvalidConfig(
                    f"wbc push {flag}{' ' + shown if shown else ''}: an "
                    f"option of --protocol {protocol}, given with "
                    f"--protocol {self.protocol}", key=name)
        low, res, high = self.min_impulse, self.resolution, self.max_impulse
        if all(map(is_number, (low, res, high))) and high < low + res:
            raise InvalidConfig(
                f"wbc push --max-impulse: expected at least --min-impulse "
                f"+ --resolution = {low + res:g} N s, got {high:g}",
                key="max_impulse")
        if self.max_delta_v < self.delta_v_step:
            raise InvalidConfig(
                f"wbc push --max-delta-v: expected at least --delta-v-step "
                f"= {self.delta_v_step:g} m/s, got {self.max_delta_v:g}",
                key="max_delta_v")

    @property
    def ihmc(self) -> bool:
        """Whether this is the IHMC protocol."""
        return self.protocol == "ihmc"

    @property
    def delta_v(self) -> tuple[float, ...]:
        """IHMC protocol: the velocity-change grid, in [m/s]."""
        n = int(math.floor(self.max_delta_v / self.delta_v_step + 1e-9))
        return tuple(round(self.delta_v_step * k, 9)
                     for k in range(1, n + 1))

    def frame(self) -> str:
        """The frame pushed (the IHMC protocol: the torso frame)."""
        from ..model.robot import find_description

        point = push_ihmc.POINT if self.ihmc else self.point
        return find_description(self.robot).base_frame \
            if point == "pelvis" else push_frame(
                find_description(self.robot), point)

    @staticmethod
    def step() -> int:
        """The pushed step of the walking phases."""
        return PUSH_STEP

    @property
    def directions_deg(self) -> tuple[float, ...]:
        """The push directions, in [deg], from 0 counter-clockwise."""
        return tuple(round(360.0 * k / self.directions, 9)
                     for k in range(self.directions))

    @property
    def grid(self) -> Grid:
        """The impulse grid of every bisection."""
        return Grid(self.min_impulse, self.max_impulse, self.resolution)

    def command(self) -> str:
        """The ``wbc push`` command line that measures this spec."""
        if self.ihmc:
            return self._ihmc_command()
        return (f"wbc push --robot {self.robot} --phase {self.phase} "
                f"--point {self.point} --directions {self.directions} "
                f"--duration {self.duration:g} --resolution "
                f"{self.resolution:g} --min-impulse {self.min_impulse:g} "
                f"--max-impulse {self.max_impulse:g} --horizon "
                f"{self.horizon:g}" + (" --scan" if self.scan else "")
                + (f" --plant {self.engine}" if self.engine != ENGINES[0]
                   else "") + self._state_option())

    def _state_option(self) -> str:
        """`` --state S``, always: a map's command names its state."""
        return f" --state {self.state}"

    def _ihmc_command(self) -> str:
        default = PushSpec()
        parts = [f"wbc push --protocol ihmc --robot {self.robot}"]
        if self.ihmc_phases != default.ihmc_phases:
            parts += [f"--ihmc-phase {p}" for p in self.ihmc_phases]
        if self.world_directions:
            parts.append(f"--world-directions {self.world_directions}")
        parts.append(f"--delta-v-step {self.delta_v_step:g} --max-delta-v "
                     f"{self.max_delta_v:g} --scan-beyond "
                     f"{self.scan_beyond} --horizon {self.horizon:g}")
        if self.engine != ENGINES[0]:
            parts.append(f"--plant {self.engine}")
        return " ".join(parts) + self._state_option()

    def campaign(self) -> Campaign:
        """The bisection campaign: one bisection per direction.

        The IHMC protocol: one increasing scan of the ``delta_v`` grid per
        phase and direction.

        Raises:
            UnknownRobot: No description of :attr:`robot`.
            InvalidConfig: A robot description without that torso frame.
        """
        from ..model.robot import find_description

        desc = find_description(self.robot)
        table: dict[str, dict[str, Any]] = {
            "campaign": {
                "name": "push", "robot": self.robot,
                "description": f"{self.command()} (wbc {version()})"},
            "walk": {
                "steps": WALK_STEPS,
                "step_length": desc.walking_limits.step_length,
                "single_support": desc.walking_limits.single_support,
                "double_support": desc.walking_limits.double_support,
                # the robot stands through the push and the horizon
                "standing_time": max(STANDING_TIME, STANDING_PUSH_TIME
                                     + self.duration + self.horizon
                                     + 1.0),
                "horizon": self.horizon, "max_tilt_deg": SURVIVAL.max_tilt_deg,
                "engine": self.engine, "state": self.state,
                "min_height_ratio": SURVIVAL.min_height_ratio},
            "push": {
                "phases": [PHASES[self.phase]],
                "directions_deg": list(self.directions_deg),
                "duration": self.duration,
                # "" is the base frame (as in a campaign file)
                "frame": "" if self.point == "pelvis"
                else push_frame(desc, self.point),
                "step": PUSH_STEP, "standing_time": STANDING_PUSH_TIME,
                "touchdown_delay": TOUCHDOWN_DELAY}}
        if self.ihmc:
            push = table["push"]
            chosen = [push_ihmc.PHASES[p] for p in self.ihmc_phases]
            push.update(
                phases=[ph for ph in ("swing", "transfer", "standing")
                        if any(c[0] == ph for c in chosen)],
                swing_fractions=[f for ph, f in chosen if ph == "swing"]
                or [0.5],
                directions=list(push_ihmc.DIRECTIONS),
                directions_deg=[round(360.0 * k / self.world_directions, 9)
                                for k in range(self.world_directions)],
                duration=push_ihmc.DURATION,
                frame=push_frame(desc, push_ihmc.POINT),
                delta_v=list(self.delta_v), scan_beyond=self.scan_beyond)
            table["walk"]["standing_time"] = max(
                STANDING_TIME, STANDING_PUSH_TIME + push_ihmc.DURATION
                + self.horizon + 1.0)
        elif self.scan:
            grid = self.grid
            table["push"]["impulses"] = [grid.impulse(k)
                                         for k in range(grid.size)]
        else:
            table["push"]["bisection"] = {"low": self.min_impulse,
                                          "high": self.max_impulse,
                                          "resolution": self.resolution}
        return expand(parse(CampaignFile, table, source="wbc push"),
                      source="wbc push")


def version() -> str:
    """The installed wbc distribution's version (not git's)."""
    try:
        return importlib.metadata.version("wbc")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        return "unknown"


@dataclass
class PushResult:
    """What :func:`run_push` measured and wrote.

    Attributes:
        spec: The specification.
        limits: One row per direction: ``direction_deg``,
            ``survived_up_to`` (largest impulse survived, None: even the
            lowest fell), ``failed_at`` (smallest that fell, None: none
            did), ``limit`` (text), ``done``, ``failure_reason`` (of the
            trial at ``failed_at``) and ``trials`` (each trial's impulse,
            outcome, reason, ...).
        run: The campaign engine's run.
        paths: The files written.
    """

    spec: PushSpec
    limits: list[dict[str, Any]]
    run: CampaignRun
    paths: list[Path]


def run_push(spec: PushSpec, out_dir: str | Path = "out/push", *,
             scheduler: str | None = None, workers: int | None = None,
             log: Callable[[str], None] | None = None,
             doc: str | Path | None = None) -> PushResult:
    """Measure the push limits of ``spec``; write them in ``out_dir``.

    ``out_dir`` and ``doc`` are claimed before anything runs
    (:mod:`~wbc.app.outputs`): an earlier ``wbc push`` output there is
    resumed.

    Args:
        spec: What to measure.
        out_dir: Output folder: ``results.parquet`` (the engine's table,
            the trials already there are skipped), ``push.json``,
            ``push.md``, ``push_polar.png``.
        scheduler: Address of an external Dask scheduler.
        workers: Workers of the embedded cluster (default: one per core;
            0: the trials run in this process, one at a time).
        log: Where progress lines go; default stdout.
        doc: IHMC protocol: a Markdown file (e.g. docs/robustness.md)
            whose section of this robot's map on this engine and state
            source is (re)written; the map (``push.json``) is stored
            beside it (:func:`~wbc.app.push_summary.data_path`), and the
            summary and the comparisons of the maps on the estimate with
            the true-state maps are rewritten from every stored map
            (:func:`~wbc.app.push_summary.write_summary`,
            :func:`~wbc.app.push_summary.write_comparisons`).

    Returns:
        The limits, the engine's run and the files written.

    Raises:
        InvalidConfig: ``workers`` given with ``scheduler``, ``doc`` with
            the wbc protocol, an output that may not be written.
        WbcError: Unknown robot, unreachable scheduler, unreadable table.
    """
    check_cluster(scheduler, workers)
    if doc is not None and not spec.ihmc:
        raise InvalidConfig("wbc push --doc: expected --protocol ihmc "
                            "(the map of the wbc protocol is in push.md)")
    campaign = spec.campaign()  # checked before any cluster starts
    claimed = claim_output(out_dir, "push")
    if doc is not None:
        claim_doc(doc, (KEPT_MARKER, "<!-- push-ihmc:", GENERATED_MARKER),
                  "wbc push")
        push_summary.check_data_path(
            push_summary.data_path(doc, spec.robot, spec.engine, spec.state))
    say = log or (lambda text: print(text, flush=True))
    if spec.ihmc:
        _say_ihmc(spec, campaign, say)
    with claimed.open() as out:
        with dask_client(scheduler, workers, say) as client:
            run = run_campaign(campaign, out, client=client, log=say)
        if spec.ihmc:
            return _ihmc_result(spec, campaign, run, out, doc)
        return _wbc_result(spec, campaign, run, out)


def _wbc_result(spec: PushSpec, campaign: Campaign, run: CampaignRun,
                out: Path) -> PushResult:
    """Limits of the wbc protocol; ``push.json``, ``push.md``, the map."""
    frame = _own_rows(spec, campaign, run.frame)
    limits = _limits(spec, campaign, frame)
    paths = [out / name for name in OUTPUT_FILES]
    _write_json(paths[0], spec, campaign, limits, run)
    paths[1].write_text(markdown(spec, limits))
    table = pd.DataFrame([{
        "push_phase": PHASES[spec.phase],
        "push_direction_deg": d["direction_deg"],
        "survived": _nan(d["survived_up_to"]),
        "fell": _nan(d["failed_at"])} for d in limits])
    write_push_map(table, paths[2], spec.max_impulse, point=spec.point)
    return PushResult(spec, limits, run, paths)


def _say_ihmc(spec: PushSpec, campaign: Campaign,
              say: Callable[[str], None]) -> None:
    """The protocol's units, push point and stance feet, before running."""
    grid = ", ".join(f"{dv:g}" for dv in spec.delta_v)
    say(f"push: IHMC protocol, robot mass {campaign.mass:.2f} kg (model): "
        f"delta_v {grid} m/s = impulses "
        + ", ".join(f"{i:.1f}" for i in campaign.impulses)
        + f" N s, {push_ihmc.DURATION:g} s on the origin of "
        f"{spec.frame()} (the torso frame)")
    seen = set()
    for g in campaign.groups:
        key = (push_ihmc.protocol_phase(g), g["push_stance_foot"])
        if g["push_direction"] and key not in seen:
            seen.add(key)
            dirs = ", ".join(
                f"{h['push_direction']} = {h['push_direction_deg']:g} deg"
                for h in campaign.groups
                if push_ihmc.protocol_phase(h) == key[0]
                and h["push_direction"])
            say(f"push: {key[0]}: stance foot {key[1]}: {dirs}")


def _ihmc_result(spec: PushSpec, campaign: Campaign, run: CampaignRun,
                 out: Path, doc: str | Path | None) -> PushResult:
    """Limits of the IHMC protocol; ``push.json``, ``push.md``, doc."""
    lims = push_ihmc.limits(campaign, run.frame)
    paths = [out / "push.json", out / "push.md"]
    _write_json(paths[0], spec, campaign, lims, run)
    title = push_summary.section_title(spec.robot, spec.engine, spec.state)
    text = push_ihmc.markdown(spec, lims, campaign.mass, title)
    paths[1].write_text(text)
    if doc is not None:
        command = f"{spec.command()} --out {out.as_posix()} --doc " \
            f"{Path(doc).as_posix()}"
        paths.append(push_summary.write_section(
            doc, push_ihmc.markdown(spec, lims, campaign.mass, title, "##",
                                    command),
            spec.robot, spec.engine, spec.state, KEPT_MARKER))
        data = push_summary.data_path(doc, spec.robot, spec.engine,
                                      spec.state)
        data.parent.mkdir(parents=True, exist_ok=True)
        data.write_text(paths[0].read_text())
        paths.append(data)
        push_summary.write_summary(doc)
        push_summary.write_comparisons(doc, KEPT_MARKER)
    return PushResult(spec, lims, run, paths)


def _own_rows(spec: PushSpec, campaign: Campaign,
              frame: pd.DataFrame) -> pd.DataFrame:
    """The rows of this spec's bisections, on its grid.

    A reused output folder may hold other phases, points or grids.
    """
    if frame.empty:
        return frame
    groups = {group_id(g) for g in campaign.groups}
    grid = spec.grid
    on_grid = frame["push_impulse"].map(
        lambda i: grid.index_of(float(i)) is not None)
    return frame[frame["group_id"].isin(groups) & on_grid]


def _scan_limits(spec: PushSpec, campaign: Campaign,
                 frame: pd.DataFrame) -> list[dict[str, Any]]:
    """Per direction, from a scan: every impulse of the grid tried.

    ``survived_up_to`` is the largest impulse below which every impulse
    was survived, ``failed_at`` the first that fell; ``survived_above``
    lists the impulses survived above it (survival is not monotonic).
    """
    grid = spec.grid
    out = []
    for g in campaign.groups:
        rows = frame[frame["group_id"] == group_id(g)].sort_values(
            "push_impulse") if not frame.empty else frame
        records = rows.to_dict("records") if len(rows) else []
        ok_up_to: float | None = None
        failed: dict[str, Any] | None = None
        above: list[float] = []
        for row in records:
            imp = float(row["push_impulse"])
            if failed is None:
                if row["survived"]:
                    ok_up_to = imp
                else:
                    failed = row
            elif row["survived"]:
                above.append(imp)
        bad = None if failed is None else float(failed["push_impulse"])
        text = ("< " + f"{grid.impulse(0):g} N s" if ok_up_to is None
                else f">= {ok_up_to:g} N s" if bad is None
                else f"{ok_up_to:g} N s")
        out.append({
            "direction_deg": float(g["push_direction_deg"]),
            "survived_up_to": ok_up_to, "failed_at": bad, "limit": text,
            "survived_above": above,
            "done": len(records) == grid.size,
            "failure_reason": "" if failed is None
            else str(failed["reason"]),
            "failure_response": "" if failed is None
            or not recorded(failed) else response(failed),
            "trials": [{k: json_value(row.get(k)) for k in TRIAL_KEYS}
                       for row in records]})
    return sorted(out, key=lambda d: d["direction_deg"])


def _limits(spec: PushSpec, campaign: Campaign,
            frame: pd.DataFrame) -> list[dict[str, Any]]:
    """Per direction: the bracket of the limit and the trials."""
    if spec.scan:
        return _scan_limits(spec, campaign, frame)
    out = []
    for r in push_limits(campaign, frame).itertuples():
        rows = frame[frame["group_id"] == r.group_id].sort_values(
            "push_impulse")
        trials = [{k: json_value(row.get(k)) for k in TRIAL_KEYS}
                  for row in rows.to_dict("records")]
        out.append({"direction_deg": float(r.push_direction_deg),
                    "survived_up_to": json_value(r.survived),
                    "failed_at": json_value(r.fell), "limit": r.limit,
                    "done": bool(r.done), "failure_reason": r.reason,
                    "failure_response": r.response, "trials": trials})
    return sorted(out, key=lambda d: d["direction_deg"])


def _nan(x: float | None) -> float:
    return math.nan if x is None else x


def _write_json(path: Path, spec: PushSpec, campaign: Campaign,
                limits: list[dict[str, Any]], run: CampaignRun) -> None:
    base = dict(campaign.groups[0])
    for key in ("push_direction_deg", "push_impulse"):
        base.pop(key, None)
    doc = {
        "wbc_version": version(), "command": spec.command(),
        "plant": spec.engine, "state_source": spec.state,
        "spec": asdict(spec), "directions_deg": list(spec.directions_deg),
        "trial_spec": base, "robot_mass": campaign.mass,
        "delta_v_grid": list(spec.delta_v) if spec.ihmc else [],
        "impulse_grid": list(campaign.impulses),
        "survival": (
            f"no fall detected to the end of the walk (at least "
            f"{spec.horizon:g} s after the push ends), then base tilt < "
            f"{SURVIVAL.max_tilt_deg:g} deg and base height >= "
            f"{SURVIVAL.min_height_ratio:.0%} of its start"
            + (f"; the largest base tilt after the push is recorded "
               f"(target < {push_ihmc.MAX_TILT_DEG:g} deg)" if spec.ihmc
               else "")),
        "limits": limits,
        "run": {"trials": sum(len(d["trials"]) for d in limits),
                "ran_now": run.ran, "n_workers": run.n_workers,
                "wall_time": run.wall_time}}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json_text(doc, indent=2) + "\n")
    os.replace(tmp, path)


def _cells(spec: PushSpec, d: dict[str, Any]) -> tuple[str, str, str]:
    """Survived up to, failed at, failure reason, as table text.

    A scan's impulses survived above the first failure follow it.
    """
    ok, bad = d["survived_up_to"], d["failed_at"]
    survived = "none" if ok is None else f"{ok:g}"
    failed = f"none up to {spec.max_impulse:g}" if bad is None \
        else f"{bad:g}"
    above = d.get("survived_above")
    if above:
        failed += " (survived above: " + ", ".join(
            f"{a:g}" for a in above) + ")"
    if not d["done"]:
        failed += " (unfinished)"
    return survived, failed, d["failure_reason"] or "-"


def markdown(spec: PushSpec, limits: list[dict[str, Any]]) -> str:
    """``push.md``: what was measured and the table of limits."""
    lines = [
        f"# Push recovery of {spec.robot}: {spec.phase}, {spec.point}, "
        f"{spec.engine} plant", "",
        f"`{spec.command()}` (wbc {version()}): a horizontal world-frame "
        f"push of {spec.duration:g} s on the {spec.point}, impulses "
        f"{spec.min_impulse:g}-{spec.max_impulse:g} N s "
        f"{'every' if spec.scan else 'by bisection at'} "
        f"{spec.resolution:g} N s; survived = no fall detected to the "
        f"end of the walk (at least {spec.horizon:g} s after the push), "
        f"then tilt < {SURVIVAL.max_tilt_deg:g} deg and base height >= "
        f"{SURVIVAL.min_height_ratio:.0%}. Direction 0 deg = "
        "forward (+x), 90 deg = left.", "",
        "| direction [deg] | survived up to [N s] | failed at [N s] | "
        "failure reason | what bounded it |", "|---|---|---|---|---|"]
    for d in limits:
        cells = (f"{d['direction_deg']:g}",) + _cells(spec, d) + (
            d.get("failure_response") or "-",)
        lines.append("| " + " | ".join(c.replace("|", "\\|")
                                       for c in cells) + " |")
    return "\n".join(lines) + "\n"


def text_table(spec: PushSpec, limits: list[dict[str, Any]]) -> str:
    """The limits as a short plain-text table (for the terminal)."""
    lines = [f"{'direction':>9}  {'survived up to':>14}  "
             f"{'failed at':>16}  failure reason"]
    for d in limits:
        survived, failed, reason = _cells(spec, d)
        lines.append(f"{d['direction_deg']:>5g} deg  {survived:>10} N s  "
                     f"{failed:>12} N s  {reason[:70]}")
    return "\n".join(lines)
