"""Summary plots of campaigns and ``docs/robustness.md``.

:func:`push_limits` reduces a bisection campaign's rows to one limit per
phase and direction; :func:`write_push_map` draws them as a polar plot
per phase; :func:`write_sweep_plots` draws margins against each swept
parameter; :func:`robustness_doc` writes the Markdown report from result
tables, campaign files and the scale figures (Matplotlib's ``Figure``
API only: no global state, no GUI backend).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ...simulation.metrics import PUSH_RESPONSE_TIME
from ...simulation.survival import SurvivalRule
from ..push_summary import kept_summary
from .bisection import Grid, limit
from .response import cause_tally, recorded, response
from .scale import project_push_map
from .spec import PHASES, Campaign

#: Push-recovery target: the impulse to survive in every direction, in
#: [N.s].
TARGET = 40.0

_PHASE_TITLES = {"standing": "standing (double support)",
                 "mid_single_support": "mid single support",
                 "after_touchdown": "just after touchdown"}


#: How campaigns are written and run (a section of the report).
FORMAT = [
    "## Campaign files and how they run", "",
    "A campaign is a TOML file (schema in `wbc/app/campaign/spec.py`, "
    "checked key by key like any configuration: a wrong key, type or "
    "range is one `wbc: error:` line naming file, table and key, exit "
    "code 2):", "",
    "- `[campaign]` `name`, `robot`, `description`;",
    "- `[walk]` the walk of every trial: `scenario` (`walk`: a straight "
    "walk of `steps` steps of `step_length`; `standing`: an in-place plan "
    "whose first double support lasts `standing_time`), "
    "`single_support`, `double_support`, `mu`, the plant `engine` "
    "(`pinocchio` or `mujoco`), and survival: `horizon` "
    "(judged at the end of the walk, and at least that long after the "
    "push), `max_tilt_deg`, "
    "`min_height_ratio`;",
    "- `[push]` `phases` (`standing`, `mid_single_support`, "
    "`after_touchdown` of step `step`, `swing` at each of "
    "`swing_fractions` of its swing, `transfer`: the double support "
    "before it), `directions_deg` (world) and `directions` (`forward`, "
    "`backward`, `outward`, `inward`: relative to the stance foot of "
    "step `step`), `duration`, "
    "`frame` (empty: the pelvis), and one of `impulses` (a grid in N s), "
    "`delta_v` (a grid in m/s, times the model's mass) or "
    "`[push.bisection]` `low`, `high`, `resolution`; a grid with "
    "`scan_beyond = n` runs in increasing order and stops n points past "
    "the first fall;",
    "- `[sweep]` one list per swept parameter (`gamma`, `zeta`, `mu`, "
    "`mass_scale`, `torso_com_offset`, `noise_q`, `noise_v`, "
    "`torque_delay`, `step_length`, `single_support`, `engine`) and "
    "`seeds`: "
    "trials are their Cartesian product.", "",
    "Each trial is a pure function of its flat specification (same "
    "spec and seed, same outcome on any worker; `tests/test_determinism"
    ".py`) and its id is a hash of it. "
    "`results.parquet` (one row per "
    "trial: spec, outcome, fall time and reason, COM and ZMP figures, QP "
    "counters, and for a pushed trial what bounded its answer "
    "(`wbc.simulation.metrics.push_response`: the first adapted step's "
    "time to touchdown and whether it was the shortest swing, the first "
    "step whose whole shift no timing allowed with the length asked and "
    "the rule that refused the rest, the leg and upper-body joints at "
    f"their torque limits while the push acts and {PUSH_RESPONSE_TIME:g} "
    "s after; `push.md` "
    "of `wbc push` shows it per direction), wall time, worker; rewritten "
    "atomically after every result) doubles as the resume point. A "
    "bisection is a chain of dependent rounds (both ends of the grid "
    "first, then the middle of "
    "the bracket), all bisections advancing in parallel. `wbc campaign` "
    "starts an embedded Dask `LocalCluster` (one single-threaded worker "
    "per core, dashboard on 127.0.0.1) or joins `--scheduler "
    "tcp://HOST:PORT`; a worker killed mid-campaign loses no result "
    "(the scheduler re-runs its trials elsewhere).", ""]


def push_limits(campaign: Campaign, frame: pd.DataFrame) -> pd.DataFrame:
    """One row per bisection: phase, direction, limits and trials.

    Returns:
        Columns ``push_phase``, ``push_direction_deg``, ``survived``
        (largest impulse survived, NaN if none), ``fell`` (smallest that
        fell, NaN if none), ``limit`` (text), ``trials``, ``done`` (the
        bisection finished), the swept parameters, ``reason`` (of the
        smallest impulse that fell) and ``response`` (what bounded it,
        :func:`response`; empty when the store does not hold it).
    """
    from .bisection import next_indices

    b = campaign.bisection
    if b is None or frame.empty:
        return pd.DataFrame()
    grid = Grid(b.low, b.high, b.resolution)
    rows = []
    for gid, g in frame.groupby("group_id", sort=False):
        outcomes: dict[int, bool] = {}
        for imp, ok in zip(g["push_impulse"], g["survived"]):
            k = grid.index_of(float(imp))
            if k is not None:
                outcomes[k] = bool(ok)
        ok_i, bad_i, text = limit(grid, outcomes)
        first = g.iloc[0]
        fell = g[g["push_impulse"] == bad_i]
        row = {"group_id": gid, "push_phase": first["push_phase"],
               "push_direction_deg": float(first["push_direction_deg"]),
               "survived": ok_i, "fell": bad_i, "limit": text,
               "trials": len(g),
               "done": not next_indices(grid, outcomes),
               "reason": str(fell["reason"].iloc[0]) if len(fell) else "",
               "response": ""}
        if len(fell) and recorded(fell.iloc[0].to_dict()):
            row["response"] = response(fell.iloc[0].to_dict())
            row["response_row"] = fell.iloc[0].to_dict()
        for key in campaign.swept():
            row[key] = first[key]
        rows.append(row)
    out = pd.DataFrame(rows)
    return out.sort_values(["push_phase", "push_direction_deg"]
                           ).reset_index(drop=True)


def write_push_map(limits: pd.DataFrame, path: str | Path,
                   high: float, point: str = "pelvis") -> None:
    """Polar plot of push limits, one panel per phase.

    The radius is the largest impulse survived; an open marker at the
    radius is a limit at or beyond the highest impulse tried, a cross at
    the centre one below the lowest. ``point`` names what was pushed
    (in the title). With an ``engine`` column of several engines (a
    campaign sweeping the plant engine), one polygon per engine.
    """
    from matplotlib.figure import Figure

    phases = [p for p in PHASES if p in set(limits["push_phase"])]
    fig = Figure(figsize=(4.2 * len(phases), 4.6))
    for i, phase in enumerate(phases):
        ax = fig.add_subplot(1, len(phases), i + 1, projection="polar")
        in_phase = limits[limits["push_phase"] == phase]
        engines = (sorted(set(in_phase["engine"]))
                   if "engine" in in_phase else [])
        parts = ([(e, in_phase[in_phase["engine"] == e]) for e in engines]
                 if len(engines) > 1 else [("", in_phase)])
        for name, part in parts:
            d = part.sort_values("push_direction_deg")
            th = np.radians(d["push_direction_deg"].to_numpy(float))
            r = np.nan_to_num(d["survived"].to_numpy(float), nan=0.0)
            ax.fill(np.r_[th, th[:1]], np.r_[r, r[:1]], alpha=0.25)
            ax.plot(np.r_[th, th[:1]], np.r_[r, r[:1]], "o-", ms=4,
                    label=name or None)
            beyond = np.isnan(d["fell"].to_numpy(float))
            if beyond.any():
                ax.plot(th[beyond], r[beyond], "o", mfc="white", ms=9,
                        label=f">= {high:g} N s")
            for t, v in zip(th, r):
                ax.annotate(f"{v:g}", (t, v), fontsize=8,
                            xytext=(3, 3), textcoords="offset points")
        ring = np.linspace(0.0, 2.0 * np.pi, 73)
        ax.plot(ring, np.full_like(ring, TARGET), "--", color="gray",
                lw=0.8, label=f"target {TARGET:g} N s")
        ax.set_ylim(0, high * 1.05)
        ax.set_theta_zero_location("N")  # type: ignore[attr-defined]
        ax.set_title(_PHASE_TITLES.get(phase, phase), fontsize=10)
        ax.legend(loc="lower right", fontsize=7,
                  bbox_to_anchor=(1.15, -0.12))
    fig.suptitle(f"largest {point} push survived [N s]\n(top view: 0 "
                 "deg = forward, 90 deg = left)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def write_sweep_plots(campaign: Campaign, frame: pd.DataFrame,
                      path: str | Path) -> list[str]:
    """Margins against each swept parameter; returns the parameters.

    One row of panels per swept parameter, one line per value of the
    next swept parameter (if any); failed trials are crosses.
    """
    from matplotlib.figure import Figure

    swept = [k for k in campaign.swept() if k != "seed"]
    # the plant engine and the state source are names, not axes: one
    # line per engine, the swept numbers of the estimated trials alone
    numeric = [k for k in swept if k not in ("engine", "state")]
    if "state" in swept:
        frame = frame[frame["state"] == "estimated"]
    if not numeric or frame.empty:
        return []
    figs = (("zmp_margin_min", 1e3, "min ZMP margin [mm]"),
            ("com_rms_error_x", 1e3, "COM RMS error x [mm]"),
            ("com_rms_error_y", 1e3, "COM RMS error y [mm]"))
    fig = Figure(figsize=(4.0 * len(figs), 3.0 * len(numeric)))
    for i, key in enumerate(numeric):
        others = [k for k in numeric if k != key][:1] + (
            ["engine"] if "engine" in swept else [])
        groups = list(frame.groupby(others)) if others else [((), frame)]
        for j, (col, scale, label) in enumerate(figs):
            ax = fig.add_subplot(len(numeric), len(figs),
                                 i * len(figs) + j + 1)
            for value, d in groups:
                d = d.sort_values(key)
                x = d[key].astype(float).to_numpy()
                y = d[col].astype(float).to_numpy() * scale
                values = value if isinstance(value, tuple) else (value,)
                name = ", ".join(f"{k} = {_fmt(_scalar(v))}" for k, v in
                                 zip(others, values)) or "trials"
                style = "o--" if "mujoco" in values else "o-"
                line, = ax.plot(x, y, style, ms=4, label=name)
                bad = (d["outcome"] != "survived").to_numpy()
                if bad.any():
                    ax.plot(x[bad], np.nan_to_num(y[bad]), "x", ms=9,
                            color=line.get_color())
            ax.set_xlabel(key)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.legend(fontsize=7, title="x: failed", title_fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return swept


def _scalar(value: Any) -> Any:
    """A groupby key as a scalar (pandas gives 1-tuples)."""
    if isinstance(value, tuple) and len(value) == 1:
        return value[0]
    return value


def sweep_table(campaign: Campaign, frame: pd.DataFrame) -> str:
    """Markdown table of a sweep: one line per trial."""
    swept = [k for k in campaign.swept()] or ["seed"]
    head = swept + ["outcome", "min ZMP margin [mm]", "COM RMS x/y [mm]",
                    "QP failures", "reason"]
    lines = ["| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    cols = swept + ["gains_satisfy_19"] if "gamma" in swept else swept
    for _, r in frame.sort_values(cols).iterrows():
        vals = [_fmt(r[k]) for k in swept]
        if "gamma" in swept:
            vals[swept.index("gamma")] += \
                "" if r["gains_satisfy_19"] else " (outside 19)"
        lines.append("| " + " | ".join(vals + [
            r["outcome"], _fmt(r["zmp_margin_min"] * 1e3, 1),
            f"{_fmt(r['com_rms_error_x'] * 1e3, 1)} / "
            f"{_fmt(r['com_rms_error_y'] * 1e3, 1)}",
            _fmt(r["qp_failures"]), str(r["reason"])[:90]]) + " |")
    return "\n".join(lines)


def _fmt(x: Any, digits: int = 4) -> str:
    if isinstance(x, float):
        if math.isnan(x):
            return "-"
        return f"{x:.{digits}g}" if digits != 1 else f"{x:.1f}"
    return str(x)


def write_campaign_plots(campaign: Campaign, frame: pd.DataFrame,
                         out_dir: str | Path, stem: str = "") -> list[Path]:
    """The campaign's summary plots in ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = stem or campaign.name
    paths = []
    b = campaign.bisection
    if b is not None:
        limits = push_limits(campaign, frame)
        if len(limits):
            p = out / f"{stem}_push_map.png"
            write_push_map(limits, p, b.high)
            paths.append(p)
    elif write_sweep_plots(campaign, frame, out / f"{stem}_sweep.png"):
        paths.append(out / f"{stem}_sweep.png")
    return paths


def no_plots_reason(campaign: Campaign, frame: pd.DataFrame) -> str:
    """Why :func:`write_campaign_plots` wrote no plot, in a phrase."""
    if frame.empty:
        return "no trial results"
    if campaign.bisection is not None:
        return "no push limit measured yet"
    if not [k for k in campaign.swept() if k not in ("seed", "engine")]:
        return ("nothing swept but the engine or the seed (the plots are "
                "margins against a swept number)")
    return "no trial result to plot"


#: The line that opens a report :func:`robustness_doc` wrote (how a
#: ``--doc`` file is recognised as one).
GENERATED_MARKER = "*Generated by `wbc campaign"

#: Everything after this line of ``docs/robustness.md`` belongs to other
#: generators (``python -m benchmarks.velocity --doc``) and is kept.
KEPT_MARKER = "<!-- sections below are written by other commands -->"


def robustness_doc(entries: list[tuple[Campaign, pd.DataFrame]],
                   doc: str | Path, scale: dict[str, Any] | None,
                   command: str, note: str = "") -> Path:
    """Write ``docs/robustness.md`` from campaign results.

    Args:
        entries: Each campaign with its result table.
        doc: The Markdown file.
        scale: Figures of :func:`~wbc.app.campaign.scale.measure_scale`,
            or None.
        command: The command that regenerates the document.
        note: Appended to the line naming the command.

    Returns:
        The path written.
    """
    doc = Path(doc)
    img = doc.parent / "img"
    old = doc.read_text() if doc.is_file() else ""
    top = kept_summary(old)  # the summary ``wbc push --doc`` owns
    lines = [
        "# Robustness: push maps and parameter sweeps",
        ""] + ([top, ""] if top else []) + [
        "## Campaigns", "",
        "*Generated by `" + command + "` from the campaigns' real "
        "result tables" + (f"; {note}" if note else "") +
        "; do not edit by hand.*",
        "",
        "Each trial is one closed-loop simulation of Talos (`wbc "
        "campaign`, see the README). A push is a horizontal world-frame "
        "force `F = I / duration` on the pelvis (the base frame), held "
        "0.1 s. A trial **survives** when no fall is detected (base "
        "below 60 % of its height or tilted over 30 deg) to the end of "
        "the walk (its plan and 1 s of settling, at least `horizon` after "
        "the push) and there the base tilt is below "
        f"{SurvivalRule().max_tilt_deg:g} deg and its height at least "
        f"{SurvivalRule().min_height_ratio * 100:g} % of its start. Push "
        "limits come from a bisection "
        "on the impulse on a grid (the resolution is in each campaign "
        "file); a bisection assumes survival is monotonic in the impulse, "
        "which it is not everywhere: `wbc push --scan` tries every "
        "impulse of the grid.",
        "",
        "The controller adapts its steps (`wbc/control/step_adaptation"
        ".py`): when the measured capture point leaves what the support "
        "polygon can absorb, the next footholds move and the swing is "
        "shortened within the plan's reach, overlap and crossing limits, "
        "with a recovery step from standing (set `enabled = false` in "
        "`[controller.step_adaptation]` for the ankle and "
        f"hip strategies alone). The target is {TARGET:g} N s in every "
        "direction, standing and at mid single support. Campaigns are "
        "resumable: the command above re-runs only missing trials, "
        "then rewrites this file.",
        ""]
    lines += FORMAT
    for campaign, frame in entries:
        lines += _campaign_section(campaign, frame, img)
    if scale is not None:
        lines += _scale_section(scale)
    doc.parent.mkdir(parents=True, exist_ok=True)
    kept = ""
    if KEPT_MARKER in old:  # sections other commands own (e.g. velocity)
        kept = old[old.index(KEPT_MARKER):]
    doc.write_text("\n".join(lines) + "\n" + (("\n" + kept) if kept
                                                 else ""))
    return doc


def _campaign_section(campaign: Campaign, frame: pd.DataFrame,
                      img: Path) -> list[str]:
    c = campaign.file.campaign
    lines = [f"## {c.name}", "", c.description, ""]
    src = Path(campaign.source)
    n_err = int((frame["outcome"] == "error").sum()) if len(frame) else 0
    link = f"`{src.as_posix()}`" if src.is_absolute() else \
        f"[`{src.as_posix()}`](../{src.as_posix()})"
    lines += [f"Campaign file {link}; {len(frame)} trials, {n_err} "
              "errors (an error is an exception in the trial, e.g. an "
              "infeasible QP, counted as a failure).", ""]
    for p in write_campaign_plots(campaign, frame, img,
                                  f"robustness_{c.name}"):
        lines += [f"![{c.name}](img/{p.name})", ""]
    push = campaign.file.push
    if campaign.bisection is not None:
        limits = push_limits(campaign, frame)
        if len(limits):
            lines += _limits_table(limits, _robot_mass(c.robot))
            lines += _fall_delays(frame)
    elif push is not None and (push.delta_v or push.directions):
        lines += _delta_v_tables(campaign, frame)
    elif len(frame):
        lines += [sweep_table(campaign, frame), ""]
    lines += ["<details><summary>campaign file</summary>", "",
              "```toml", src.read_text().strip() if src.is_file() else
              json.dumps(campaign.file, default=str), "```", "",
              "</details>", ""]
    return lines


def _delta_v_tables(campaign: Campaign, frame: pd.DataFrame) -> list[str]:
    """A scanned push map in velocity change, one table per engine.

    The tables of ``wbc push --protocol ihmc``
    (:func:`wbc.app.push_ihmc.table`).
    """
    from .. import push_ihmc

    lims = push_ihmc.limits(campaign, frame)
    lines = [f"Largest velocity change delta_v = impulse / "
             f"{campaign.mass:.2f} kg below which every grid point was "
             "survived, per phase and direction (see `wbc push --help`, "
             "`--protocol ihmc`):", ""]
    for engine in sorted({d["engine"] for d in lims}):
        mine = [d for d in lims if d["engine"] == engine]
        lines += [f"{engine}:", ""] + push_ihmc.table(mine) + [""]
        lines += push_ihmc.summary(mine) + [""]
    return lines


def _robot_mass(robot: str) -> float:
    """Total mass of a robot description's model, in [kg]."""
    from ...model.robot import load_robot

    return load_robot(robot).mass


def _limits_table(limits: pd.DataFrame, mass: float) -> list[str]:
    """Limits per phase (and plant engine) and direction, N s and m/s.

    The velocity change is impulse / mass, the unit of IHMC's push tests.
    """
    phases = [p for p in PHASES if p in set(limits["push_phase"])]
    dirs = sorted(set(limits["push_direction_deg"]))
    engines = sorted(set(limits["engine"])) if "engine" in limits else [""]
    head = ["phase"] + (["engine"] if len(engines) > 1 else []) + [
        f"{d:g} deg" for d in dirs]
    lines = ["Largest impulse survived per direction (0 = forward, 90 = "
             f"left), in N s and as the velocity change impulse / mass "
             f"({mass:.2f} kg) in m/s:", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    for phase in phases:
        for engine in engines:
            cells = [_PHASE_TITLES[phase]] + (
                [engine] if len(engines) > 1 else [])
            for d in dirs:
                r = limits[(limits["push_phase"] == phase)
                           & (limits["push_direction_deg"] == d)]
                if len(engines) > 1:
                    r = r[r["engine"] == engine]
                if not len(r):
                    cells.append("")
                    continue
                r = r.iloc[0]
                dv = (f" ({r['survived'] / mass:.2f} m/s)"
                      if pd.notna(r["survived"]) else "")
                cells.append(r["limit"] + dv
                             + ("" if r["done"] else " (unfinished)"))
            lines.append("| " + " | ".join(cells) + " |")
    ok = limits["survived"].fillna(-1.0) >= TARGET
    lines += ["", f"Bisections reaching the {TARGET:g} N s target: "
              f"{int(ok.sum())} of {len(limits)}."]
    reasons = limits[limits["reason"] != ""]["reason"]
    if len(reasons):
        kinds = reasons.map(reason_kind).value_counts()
        lines += ["", "Outcome of the smallest impulse that failed, per "
                  "bisection: " + ", ".join(
                      f"{k} ({n})" for k, n in kinds.items()) + "."]
    if "response_row" in limits:
        rows = [r for r in limits["response_row"] if isinstance(r, dict)]
        if rows:
            lines += ["", "What bounded the smallest impulse that failed "
                      "(the step adapter's record, the torques while the "
                      f"push acts and {PUSH_RESPONSE_TIME:g} s after), per "
                      "bisection: "
                      + cause_tally(rows) + "."]
    return lines + [""]


def _fall_delays(frame: pd.DataFrame) -> list[str]:
    """Time from the push to a detected fall, per phase."""
    fell = frame[frame["fall_time"].notna() & frame["push_start"].notna()]
    if not len(fell):
        return []
    delay = fell["fall_time"] - fell["push_start"]
    parts = []
    for phase in PHASES:
        d = delay[fell["push_phase"] == phase]
        if len(d):
            parts.append(f"{_PHASE_TITLES[phase]} {d.median():.2f} s "
                         f"(range {d.min():.2f}-{d.max():.2f} s, "
                         f"{len(d)} trials)")
    return ["Time from the start of the push to the detected fall or "
            "error, median: " + "; ".join(parts) + ".", ""]


def reason_kind(reason: str) -> str:
    """A short class of a failure reason (for counts)."""
    if reason.startswith("fell at"):
        what = reason.split(": ", 1)[-1]
        return "fall detected, " + " ".join(what.split()[:2])
    if "at the end" in reason:
        return "tilted or sunk at the end"
    return reason.split(":", 1)[0]


def _scale_section(s: dict[str, Any]) -> list[str]:
    n = s["trials"]
    plain, one, two = s["plain_loop"], s["workers_1"], s["workers_2"]
    trial = plain["trial_mean"]
    over = s["overhead_per_trial"]
    lines = [
        "## Scale", "",
        f"Measured on this machine ({s['cores']} cores, shared with other "
        f"work: 1-minute load average {s.get('load_before', math.nan):.1f}"
        f" before, {s.get('load_after', math.nan):.1f} after) with the "
        f"`{s['campaign']}` campaign: {n} trials, each a pure function of "
        "its spec; the plain loop calls the same trial function in one "
        "process, after one warm-up trial (robot loading), as each "
        "worker gets one.", "",
        f"Best of {s.get('repeats', 1)} interleaved runs per mode (all "
        "runs in the last column):", "",
        "| mode | wall time [s] | trials / min | all runs [s] |",
        "|---|---|---|---|",
        f"| plain loop in one process (no engine) | "
        f"{plain['wall_time']:.1f} | {plain['trials_per_minute']:.1f} | "
        f"{_runs(plain)} |",
        f"| embedded cluster, 1 worker | {one['wall_time']:.1f} | "
        f"{one['trials_per_minute']:.1f} | {_runs(one)} |",
        f"| embedded cluster, 2 workers | {two['wall_time']:.1f} | "
        f"{two['trials_per_minute']:.1f} | {_runs(two)} |", "",
        f"Engine overhead per trial (1 worker against the plain loop): "
        f"{over * 1e3:.0f} ms ({over / trial:.1%} of a {trial:.2f} s "
        f"trial)"
        + (f", of which {s['engine_per_trial'] * 1e3:.0f} ms is the "
           "engine itself (scheduling, result transfer, the Parquet "
           "rewrite after each result: the run's wall time beyond the "
           "time spent inside the trials) and the rest the trials "
           "running "
           f"{(s['worker_trial_slowdown'] - 1) * 100:.0f} % slower "
           "inside a worker process than in the plain loop"
           if "engine_per_trial" in s else "")
        + f"; 2 workers run {s['speedup_2_workers']:.2f}x as fast as "
        f"one. Starting the embedded cluster took "
        f"{one['cluster_start']:.1f} s (1 worker) and "
        f"{two['cluster_start']:.1f} s (2 workers), not counted above.",
        "",
        "**Projection** (not measured): a 1000-trial push map, e.g. 8 "
        "directions x 3 phases x 6 settings = 144 bisections of 7 trials "
        "(10-60 N s at 2 N s), each trial costing the median wall time "
        "of the push map's walking trials plus the overhead above; a "
        "bisection's rounds are sequential, so on many workers the "
        "rounds, not the trials, bound the time.", ""]
    walk = float(s.get("walk_trial_time", trial))
    what = "walking trials of the push map" if "walk_trial_time" in s \
        else f"the `{s['campaign']}` trials (no walking trial measured)"
    lines += [f"Trial time used: {walk:.1f} s (median of the {what}).",
              "",
              "| machines x cores | workers | projected wall time |",
              "|---|---|---|"]
    for machines, cores in ((1, 2), (1, 16), (4, 16), (16, 16),
                            (64, 16)):
        w = machines * cores
        t = project_push_map(walk, over, w, 144, 7)
        lines.append(f"| {machines} x {cores} | {w} | {_duration(t)} |")
    return lines + [""]


def _runs(mode: dict[str, Any]) -> str:
    return ", ".join(f"{t:.1f}" for t in mode.get("wall_times",
                                                  [mode["wall_time"]]))


def _duration(t: float) -> str:
    if t >= 3600:
        return f"{t / 3600:.1f} h"
    if t >= 60:
        return f"{t / 60:.1f} min"
    return f"{t:.0f} s"
