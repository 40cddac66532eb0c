"""``wbc push --protocol ihmc``: push maps in velocity change per phase.

The protocol of IHMC's quick push recovery test
(``AvatarQuickPushRecoveryWalkingTest``): a horizontal world-frame push
held :data:`DURATION` (0.05 s) on the torso, sized by the velocity change
it gives the whole robot, ``delta_v = impulse / m`` with ``m`` the robot's
model mass (:attr:`~wbc.model.robot.RobotModel.mass`), at :data:`PHASES`:
starting at 20, 50 and 80 % of the swing of step 3 of walk (a), centred
on the middle of the double support before it (transfer), and standing.
Directions are named relative to the stance foot of the pushed step
(forward, backward, outward = away from the stance foot, inward = toward
it; the left foot for step 3, whose swing is the right foot's), resolved
to world degrees from the plan
(:func:`~wbc.app.campaign.spec.relative_direction_deg`).

wbc pushes the origin of the description's torso frame (Talos reduced:
``torso_2_link``, at the torso's second joint, 0.07 m above the pelvis
origin and 0.21 m above the CoM in the reference posture); IHMC pushes
Atlas's chest 0.3 m above its joint.

Survival is not monotonic in the impulse, so each map is a scan of a
``delta_v`` grid in increasing order, continued ``scan_beyond`` points
past the first fall (:func:`~wbc.app.campaign.bisection.scan_next`): the
limit is the largest ``delta_v`` below which every grid point was
survived, and survived points above the first fall are flagged. The
survival criterion is ``wbc push``'s; the largest base tilt after the
push is recorded per trial, against IHMC's 10 deg target.
"""

from __future__ import annotations

import math
from typing import Any

import pandas as pd

from ..simulation.metrics import PUSH_RESPONSE_TIME, RESPONSE_KEYS
from .campaign.response import (
    cause_tally,
    finite_or_none,
    recorded,
    response,
)
from .campaign.spec import RELATIVE_DIRECTIONS, Campaign, group_id

#: Push duration, in [s].
DURATION = 0.05
#: Push point: the description's torso frame.
POINT = "torso"
#: Protocol phases -> (campaign phase, swing fraction of the push start).
PHASES = {"swing-20": ("swing", 0.2), "swing-50": ("swing", 0.5),
          "swing-80": ("swing", 0.8), "transfer": ("transfer", 0.5),
          "standing": ("standing", 0.5)}
PHASE_TITLES = {"swing-20": "20 % of swing", "swing-50": "50 % of swing",
                "swing-80": "80 % of swing",
                "transfer": "mid transfer (double support)",
                "standing": "standing"}
#: Directions relative to the stance foot.
DIRECTIONS = tuple(RELATIVE_DIRECTIONS)
#: IHMC's targets (Atlas), in [m/s], walking, per direction.
TARGETS = {"forward": 0.8, "backward": 0.8, "outward": 0.6, "inward": 0.3}
#: IHMC's target standing, in every direction, in [m/s].
STANDING_TARGET = 0.8
#: Largest base tilt of a survived push, in [deg] (issue 20's target).
MAX_TILT_DEG = 10.0
#: Columns of a trial kept in ``push.json``.
TRIAL_KEYS = ("trial_id", "push_impulse", "push_delta_v", "outcome",
              "survived", "reason", "push_start", "fall_time",
              "simulated_time", "max_tilt_after_push_deg",
              "final_tilt_deg", "final_height_ratio", "step_adaptations",
              ) + RESPONSE_KEYS + ("wall_time",)
def protocol_phase(row: dict[str, Any]) -> str:
    """The protocol phase name of a trial row or spec."""
    phase = row["push_phase"]
    if phase == "swing":
        return f"swing-{round(100 * float(row['push_swing_fraction']))}"
    return str(phase)


def direction_name(row: dict[str, Any]) -> str:
    """A trial's direction: its relative name, or its world degrees."""
    return str(row["push_direction"]) or \
        f"{float(row['push_direction_deg']):g} deg"


def target(phase: str, direction: str) -> float | None:
    """IHMC's target for a phase and direction, in [m/s] (None: none)."""
    if direction not in TARGETS:
        return STANDING_TARGET if phase == "standing" else None
    return STANDING_TARGET if phase == "standing" else TARGETS[direction]


def limits(campaign: Campaign, frame: pd.DataFrame) -> list[dict[str, Any]]:
    """Per phase and direction: the scan's limit in [m/s] and [N s].

    Returns:
        One dict per group: ``engine``, ``phase``, ``direction``,
        ``direction_deg``
        (world), ``stance_foot``, ``survived_up_to`` (largest delta_v
        below which every grid point was survived, None: the lowest
        fell), ``failed_at`` (the first that fell, None: none), both in
        [m/s] with ``*_impulse`` in [N s], ``survived_above`` (delta_v
        survived above the first fall), ``max_tilt_deg`` (largest base
        tilt after the push over the survived trials up to the limit),
        ``tilted`` (delta_v survived up to the limit with a tilt >=
        :data:`MAX_TILT_DEG`), ``upright_up_to`` (largest delta_v below
        which every grid point was survived with a tilt under it),
        ``target``, ``done``, ``failure_reason``, ``first_fall`` (that
        trial's row, None: none), ``first_tilted`` (the first survived
        trial up to the limit tilted >= :data:`MAX_TILT_DEG`, None: none)
        and ``trials``.
    """
    mass = campaign.mass
    grid = campaign.impulses
    out = []
    for g in campaign.groups:
        rows = frame[frame["group_id"] == group_id(g)] if len(frame) \
            else frame
        rows = rows[rows["push_impulse"].map(
            lambda i: any(abs(float(i) - x) < 1e-7 for x in grid))] \
            if len(rows) else rows
        records = sorted(rows.to_dict("records"),
                         key=lambda r: float(r["push_impulse"]))
        ok: dict[str, Any] | None = None
        failed: dict[str, Any] | None = None
        above: list[float] = []
        tilts: list[float] = []
        tilted: list[float] = []
        upright: float | None = None
        first_tilted: dict[str, Any] | None = None
        for k, row in enumerate(records):
            dv = float(row["push_impulse"]) / mass
            if failed is None:
                if abs(float(row["push_impulse"]) - grid[k]) > 1e-7:
                    break  # a hole in the scan: the limit ends below it
                if row["survived"]:
                    ok = row
                    tilt = finite_or_none(row.get("max_tilt_after_push_deg"))
                    if tilt is not None:
                        tilts.append(tilt)
                        if tilt >= MAX_TILT_DEG:
                            tilted.append(round(dv, 6))
                            first_tilted = first_tilted or row
                    if not tilted and tilt is not None:
                        upright = round(dv, 6)
                else:
                    failed = row
            elif row["survived"]:
                above.append(round(dv, 6))
        phase, name = protocol_phase(g), direction_name(g)
        last = grid[-1] if grid else math.nan
        beyond = campaign.scan_beyond
        tried = {round(float(r["push_impulse"]), 6) for r in records}
        if failed is None:
            done = len(tried) >= len(grid)
        else:
            k = next(i for i, x in enumerate(grid)
                     if abs(x - float(failed["push_impulse"])) < 1e-7)
            stop = len(grid) if beyond < 0 else min(len(grid),
                                                    k + beyond + 1)
            done = all(round(x, 6) in tried for x in grid[:stop])
        out.append({
            "engine": str(g["engine"]), "phase": phase, "direction": name,
            "direction_deg": float(g["push_direction_deg"]),
            "stance_foot": str(g["push_stance_foot"]),
            "survived_up_to": None if ok is None
            else round(float(ok["push_impulse"]) / mass, 6),
            "survived_up_to_impulse": None if ok is None
            else float(ok["push_impulse"]),
            "failed_at": None if failed is None
            else round(float(failed["push_impulse"]) / mass, 6),
            "failed_at_impulse": None if failed is None
            else float(failed["push_impulse"]),
            "highest": round(last / mass, 6),
            "survived_above": above,
            "max_tilt_deg": max(tilts) if tilts else None,
            "tilted": tilted, "upright_up_to": upright,
            "target": target(phase, name),
            "done": done,
            "failure_reason": "" if failed is None
            else str(failed["reason"]),
            "first_fall": None if failed is None
            else {k: json_value(failed.get(k)) for k in TRIAL_KEYS},
            "first_tilted": None if first_tilted is None
            else {k: json_value(first_tilted.get(k)) for k in TRIAL_KEYS},
            "trials": [{k: json_value(r.get(k)) for k in TRIAL_KEYS}
                       for r in records]})
    return out


def json_value(x: Any) -> Any:
    """A table cell as JSON: NaN is None, numpy scalars are Python's."""
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def cell(d: dict[str, Any]) -> str:
    """One limit as table text: delta_v, impulse, tilt, flags."""
    ok = d["survived_up_to"]
    if ok is None:
        text = f"< {d['failed_at']:g} m/s" if d["failed_at"] is not None \
            else "-"
    elif d["failed_at"] is None:
        text = (f">= {ok:g} m/s ({d['survived_up_to_impulse']:.0f} N s)")
    else:
        text = f"{ok:g} m/s ({d['survived_up_to_impulse']:.0f} N s)"
    if d["max_tilt_deg"] is not None:
        text += f", tilt {d['max_tilt_deg']:.0f} deg"
    if d["tilted"]:
        up = d["upright_up_to"]
        text += (f"; tilt < {MAX_TILT_DEG:g} deg up to "
                 + (f"{up:g}" if up is not None else "none"))
    t = d["target"]
    if t is not None:
        met = ok is not None and ok >= t - 1e-9 and not d["tilted"]
        text += " ok" if met else f" (target {t:g})"
    if d["survived_above"]:
        text += (" [non-monotonic: survived "
                 + ", ".join(f"{v:g}" for v in d["survived_above"]) + "]")
    if not d["done"]:
        text += " (unfinished)"
    return text


def table(lims: list[dict[str, Any]]) -> list[str]:
    """The map as a Markdown table: phases x directions."""
    phases = [p for p in PHASES if any(d["phase"] == p for d in lims)]
    dirs: list[str] = []
    for d in lims:
        if d["direction"] not in dirs:
            dirs.append(d["direction"])
    heads = []
    for name in dirs:
        degs = {(d["stance_foot"], d["direction_deg"]) for d in lims
                if d["direction"] == name}
        if name in TARGETS and len(degs) == 1:
            (foot, deg), = degs
            heads.append(f"{name} ({deg:g} deg)")
        else:
            heads.append(name)
    lines = ["| phase | stance foot | " + " | ".join(heads) + " |",
             "|---|---|" + "---|" * len(dirs)]
    for p in phases:
        row = {d["direction"]: d for d in lims if d["phase"] == p}
        feet = sorted({d["stance_foot"] for d in row.values()} - {""})
        cells = [PHASE_TITLES[p], ", ".join(feet) or "-"]
        cells += [cell(row[n]) if n in row else "" for n in dirs]
        lines.append("| " + " | ".join(cells) + " |")
    targets = [f"{TARGETS[n]:g} / {STANDING_TARGET:g}" if n in TARGETS
               else f"- / {STANDING_TARGET:g}" for n in dirs]
    lines.append("| IHMC target (Atlas), walking / standing [m/s] | | "
                 + " | ".join(targets) + " |")
    return lines


def summary(lims: list[dict[str, Any]]) -> list[str]:
    """Targets met, tilts over the target, non-monotonic points."""
    with_target = [d for d in lims if d["target"] is not None]
    met = [d for d in with_target if d["survived_up_to"] is not None
           and d["survived_up_to"] >= d["target"] - 1e-9
           and not d["tilted"]]
    tilts = [d["max_tilt_deg"] for d in lims
             if d["max_tilt_deg"] is not None]
    odd = [d for d in lims if d["survived_above"]]
    lines = [f"IHMC targets met (limit >= target, every survived push up "
             f"to it tilted < {MAX_TILT_DEG:g} deg): {len(met)} of "
             f"{len(with_target)}."]
    if tilts:
        lines.append(f"Largest base tilt after a push survived below the "
                     f"limit: {max(tilts):.1f} deg.")
    if odd:
        lines.append("Non-monotonic (survived above the first fall): " +
                     "; ".join(f"{PHASE_TITLES[d['phase']]} "
                               f"{d['direction']} at "
                               + ", ".join(f"{v:g}"
                                           for v in d["survived_above"])
                               + " m/s" for d in odd) + ".")
    return lines


def limit_causes(lims: list[dict[str, Any]]) -> list[str]:
    """Per cell whose target is missed, what bounded its first fall.

    And, for a cell whose limit meets the target but not the tilt, its
    first tilted push. A tally of the first falls' causes ends the list.
    """
    lines: list[str] = []
    falls: list[dict[str, Any]] = []
    for d in lims:
        t = d["target"]
        ok = d["survived_up_to"]
        met = ok is not None and t is not None and ok >= t - 1e-9
        where = f"{PHASE_TITLES[d['phase']]}, {d['direction']}"
        if not (recorded(d["first_fall"]) or recorded(d["first_tilted"])):
            continue  # a store from before the response was recorded
        if d["first_fall"] is not None and not met:
            row = d["first_fall"]
            falls.append(row)
            lines.append(f"- {where}: fell at {d['failed_at']:g} m/s "
                         f"({row['fall_time'] - row['push_start']:.2f} s "
                         f"after the push start): {response(row)}.")
        elif met and d["first_tilted"] is not None:
            row = d["first_tilted"]
            lines.append(f"- {where}: tilted "
                         f"{row['max_tilt_after_push_deg']:.0f} deg at "
                         f"{row['push_delta_v']:.1f} m/s: "
                         f"{response(row)}.")
    if falls:
        lines += ["", "First falls of the missed cells: " + cause_tally(falls)
                  + "."]
    return lines


def markdown(spec: Any, lims: list[dict[str, Any]], mass: float,
             title: str, level: str = "#", command: str = "") -> str:
    """The IHMC-protocol map of one engine as Markdown.

    Args:
        spec: The :class:`~wbc.app.push.PushSpec`.
        lims: Its :func:`limits`.
        mass: The robot's model mass, in [kg].
        title: Its heading (:func:`~wbc.app.push_summary.section_title`).
        level: Heading level.
        command: The command that wrote it (default: the spec's).
    """
    lines = [
        f"{level} {title}", "",
        f"`{command or spec.command()}`: a horizontal world-frame push of "
        f"{DURATION:g} s on the origin of the torso frame "
        f"(`{spec.frame()}`), delta_v = impulse / {mass:.2f} kg (the "
        f"model's mass) on a grid of {spec.delta_v_step:g} m/s up to "
        f"{spec.max_delta_v:g} m/s, tried in increasing order and "
        f"{spec.scan_beyond} point(s) past the first fall. Phases of step "
        f"{spec.step()} of walk (a): the push starts at 20, 50, 80 % of its "
        "swing, or is centred on the double support before it (transfer); "
        "standing: at 1 s of an in-place plan. Directions relative to the "
        "stance foot of that step (standing: of the plan's first step): "
        "outward = away from it, inward = toward it, world degrees beside "
        "(0 = +x forward, 90 = left). A cell is the largest delta_v below "
        "which every grid point was survived (its impulse), the largest "
        "base tilt after the push up to it (and, when over 10 deg, the "
        "largest delta_v up to which every push left it under 10 deg), "
        "and IHMC's target (Atlas: "
        "forward / backward 0.8 m/s, outward 0.6, inward 0.3, standing 0.8 "
        "everywhere; base tilt < 10 deg) when missed.", ""]
    lines += table(lims) + [""] + summary(lims)
    causes = limit_causes(lims)
    if causes:
        lines += ["", "What bounded each missed cell (the first fall; for a "
                  "cell short only of the tilt, its first push tilted "
                  f"over {MAX_TILT_DEG:g} deg), from the step adapter's "
                  "record and the torques logged while the push acts and "
                  f"{PUSH_RESPONSE_TIME:g} s after:", ""] + causes
    return "\n".join(lines) + "\n"


def text_table(lims: list[dict[str, Any]]) -> str:
    """The map for the terminal: one line per phase and direction."""
    lines = [f"{'phase':<9} {'direction':<9} {'world':>7} {'stance':<6} "
             "limit"]
    for d in lims:
        foot = d["stance_foot"] or "-"
        lines.append(f"{d['phase']:<9} {d['direction']:<9} "
                     f"{d['direction_deg']:>3g} deg {foot:<6} {cell(d)}")
    return "\n".join(lines)
