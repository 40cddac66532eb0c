"""How hard each robot can be pushed: the IHMC maps' names and summaries.

``wbc push --protocol ihmc --doc DOC`` stores the map it ran beside the
doc, as ``data/push_ihmc_<robot>_<engine>.json`` (its ``push.json``; a
map on the state estimate: ``..._estimated.json``, :func:`data_path`),
writes its section (:func:`write_section`, named by
:func:`section_name` and :func:`section_title`) and rewrites from every
map stored there the doc's summary section (the opening table of
docs/robustness.md: one row per robot, plant engine and state source,
per direction the largest velocity change survived standing and the
lowest and highest over the walking phases
(:data:`~wbc.app.push_ihmc.PHASES`), and how many of IHMC's targets are
met) and, for each map on the estimate whose true-state map is stored,
their comparison cell by cell (:func:`write_comparisons`). A robot of
:data:`ROBOTS` with no stored true-state map on an engine gets a row
saying so, with the command that measures it.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from ..exceptions import InvalidConfig
from ..simulation.loop import STATE_SOURCES, TRUE_STATE
from ..simulation.plants import ENGINES
from .push_ihmc import MAX_TILT_DEG, PHASE_TITLES, PHASES, TARGETS

#: The robots the summary reports, measured or not.
ROBOTS = ("talos_reduced", "g1")
#: The markers of the section this module owns.
START = "<!-- push-summary:start -->"
END = "<!-- push-summary:end -->"
#: Where the maps are stored, beside the doc.
DATA = "data"
#: The first words of the ``command`` of a stored map.
COMMAND = "wbc push --protocol ihmc"
# The maps on the estimate are compared with the true state's
# (TRUE_STATE, whose maps' names carry no state).
#: Largest difference of a cell of a map on the estimate from the
#: true-state map's for it to count as matched (issue 35), in [m/s].
MATCH_TOLERANCE = 0.1
#: The name of a comparison section after its map's section name.
COMPARED = "compared"


def _suffix(state: str) -> str:
    """``""`` on the true state, else ``_<state>``."""
    return "" if state == TRUE_STATE else f"_{state}"


def data_path(doc: str | Path, robot: str, engine: str,
              state: str = TRUE_STATE) -> Path:
    """Where ``wbc push --doc`` stores a map: ``data/`` beside the doc.

    ``push_ihmc_<robot>_<engine>.json`` on the true state,
    ``push_ihmc_<robot>_<engine>_<state>.json`` on another.
    """
    return Path(doc).parent / DATA / \
        f"push_ihmc_{robot}_{engine}{_suffix(state)}.json"


def section_name(robot: str, engine: str, state: str = TRUE_STATE) -> str:
    """The markers' name of a map's section in the doc.

    ``push-ihmc:<robot>:<engine>``, with ``:<state>`` off the true state.
    """
    return f"push-ihmc:{robot}:{engine}" + _suffix(state).replace("_", ":")


def section_title(robot: str, engine: str, state: str = TRUE_STATE) -> str:
    """The heading of a map (its section and its ``push.md``)."""
    title = f"IHMC-protocol push map of {robot}, {engine} plant"
    return title if state == TRUE_STATE else f"{title}, {state} state"


def state_of(m: dict[str, Any]) -> str:
    """The state source of a stored map.

    Maps stored before it was recorded are on the true state.
    """
    return str(m.get("state_source") or m["spec"].get("state")
               or TRUE_STATE)


def check_data_path(path: Path) -> None:
    """Refuse, before anything runs, to replace a file that is no map.

    Raises:
        InvalidConfig: ``path`` exists and is not a ``push.json`` of
            ``wbc push --protocol ihmc``.
    """
    if not path.exists():
        return
    try:
        command = json.loads(path.read_text()).get("command", "")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        command = ""
    if not (isinstance(command, str) and command.startswith(COMMAND)):
        raise InvalidConfig(
            f"wbc push --doc: {path}: expected a map {COMMAND} stored "
            "there (its push.json), got another file; move it away")


def load_maps(doc: str | Path) -> list[dict[str, Any]]:
    """The stored maps beside ``doc``, by robot, engine and state.

    The robots of :data:`ROBOTS` first, in its order; the true state
    first.
    """
    folder = Path(doc).parent / DATA
    maps = [json.loads(p.read_text())
            for p in sorted(folder.glob("push_ihmc_*.json"))]
    robots = {r: i for i, r in enumerate(ROBOTS)}
    engines = {e: i for i, e in enumerate(ENGINES)}
    states = {s: i for i, s in enumerate(STATE_SOURCES)}
    return sorted(
        (m for m in maps if str(m.get("command", "")).startswith(COMMAND)),
        key=lambda m: (robots.get(m["spec"]["robot"], len(robots)),
                       m["spec"]["robot"],
                       engines.get(m["spec"]["engine"], len(engines)),
                       states.get(state_of(m), len(states))))


def _span(cells: list[dict[str, Any]]) -> str:
    """The limits of some cells: one value, or lowest-highest [m/s].

    A cell whose first grid point fell counts as below that point.
    """
    def value(d: dict[str, Any]) -> tuple[float, str]:
        if d["survived_up_to"] is not None:
            return d["survived_up_to"], f"{d['survived_up_to']:g}"
        below = d["failed_at"]
        return 0.0, f"< {below:g}" if below is not None else "-"

    shown = sorted((value(d) for d in cells), key=lambda v: v[0])
    lo, hi = shown[0][1], shown[-1][1]
    return lo if lo == hi else f"{lo}-{hi}"


def _cell(lims: list[dict[str, Any]], direction: str) -> str:
    own = [d for d in lims if d["direction"] == direction]
    stand = [d for d in own if d["phase"] == "standing"]
    walk = [d for d in own if d["phase"] != "standing"]
    parts = []
    if stand:
        parts.append(f"{_span(stand)} standing")
    if walk:
        parts.append(f"{_span(walk)} walking")
    return ", ".join(parts) or "-"


def _met(lims: list[dict[str, Any]]) -> str:
    with_target = [d for d in lims if d["target"] is not None]
    met = [d for d in with_target if d["survived_up_to"] is not None
           and d["survived_up_to"] >= d["target"] - 1e-9
           and not d["tilted"]]
    return f"{len(met)} of {len(with_target)}"


def _command(maps: list[dict[str, Any]], robot: str, engine: str,
             state: str) -> str:
    """The command that measures ``robot`` on ``engine`` on ``state``.

    On the grid of the first stored map (the protocol's defaults when
    none is).
    """
    words = str(maps[0]["command"]).split() if maps else COMMAND.split()
    out, skip = [], False
    for w in words:
        if skip:
            skip = False
        elif w in ("--robot", "--plant", "--state"):
            skip = True
        else:
            out.append(w)
    out[len(COMMAND.split()):len(COMMAND.split())] = ["--robot", robot]
    if engine != ENGINES[0]:
        out += ["--plant", engine]
    return " ".join(out + ["--state", state])


def summary_markdown(maps: list[dict[str, Any]], doc: str | Path) -> str:
    """The summary section (without its markers) from stored maps."""
    data = (Path(doc).parent / DATA).as_posix()
    doc = Path(doc).as_posix()
    dirs = list(TARGETS)
    lines = [
        "## How hard the robots can be pushed",
        "",
        f"*Written by `{COMMAND} ... --doc {doc}` (the full command of "
        "each map is in its section below) from the maps it stores in "
        f"`{data}/push_ihmc_<robot>_<engine>.json` (on the state estimate: "
        "`..._estimated.json`); do not edit by hand.*",
        "",
        "Largest velocity change delta_v = impulse / mass [m/s] below "
        "which every push of the grid was survived, in IHMC's protocol "
        "(a 0.05 s push on the torso; directions relative to the stance "
        "foot): standing, and the lowest to highest over the walking "
        "phases (20, 50, 80 % of the swing and the transfer). IHMC's "
        "targets (Atlas): "
        + ", ".join(f"{n} {t:g}" for n, t in TARGETS.items())
        + f" m/s walking, 0.8 standing, each with the base tilt under "
        f"{MAX_TILT_DEG:g} deg. Each map's section below has every cell, "
        "its tilt and what bounded it; the campaigns below hold the "
        "pelvis push map of Talos (0.1 s pushes, by bisection) and the "
        "parameter sweeps. State: what the controller measured, the "
        "plant's true state (`true`) or the state estimate from the "
        "simulated sensors (`estimated`, `--state estimated`); survival "
        "is judged on the truth either way.",
        "",
        "| robot | plant | state | " + " | ".join(dirs)
        + " | IHMC targets met | grid [m/s] |",
        "|---|---|---|" + "---|" * len(dirs) + "---|---|"]
    seen = set()
    for m in maps:
        spec, lims = m["spec"], m["limits"]
        seen.add((spec["robot"], spec["engine"], state_of(m)))
        lines.append(
            f"| {spec['robot']} | {spec['engine']} | {state_of(m)} | "
            + " | ".join(_cell(lims, n) for n in dirs)
            + f" | {_met(lims)} | {spec['delta_v_step']:g} to "
            f"{spec['max_delta_v']:g} |")
    for robot in ROBOTS:
        for engine in ENGINES:
            if (robot, engine, TRUE_STATE) not in seen:
                lines.append(
                    f"| {robot} | {engine} | {TRUE_STATE} | not measured: `"
                    f"{_command(maps, robot, engine, TRUE_STATE)} --out DIR "
                    f"--doc "
                    f"{doc}` | | | | | |")
    return "\n".join(lines) + "\n"


def write_summary(doc: str | Path) -> Path:
    """Rewrite the summary section of ``doc`` from the maps beside it.

    The section replaces an earlier one, or goes right after the doc's
    title (a first line ``# ...``), or starts the file.
    """
    doc = Path(doc)
    block = f"{START}\n{summary_markdown(load_maps(doc), doc).rstrip()}" \
        f"\n{END}"
    old = doc.read_text() if doc.is_file() else ""
    if START in old and END in old:
        new = old[:old.index(START)] + block + old[old.index(END)
                                                   + len(END):]
    elif old.startswith("# "):
        title, _, rest = old.partition("\n")
        new = f"{title}\n\n{block}\n\n{rest.lstrip()}"
    else:
        new = block + "\n" + (f"\n{old}" if old else "")
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(new)
    return doc


def kept_summary(old: str) -> str:
    """The summary section of an old doc, markers included, or ``""``.

    For the writer that rewrites the rest of the doc's top.
    """
    if START in old and END in old:
        return old[old.index(START):old.index(END) + len(END)]
    return ""


def _place(old: str, name: str, block: str, keep_after: str) -> str:
    """``old`` with the section ``name`` (its markers) set to ``block``.

    Replaced, or after the last section of the same robot and engine, or
    after the other maps' sections, or after ``keep_after``, or at the
    end.
    """
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    if start in old and end in old:
        a, b = old.index(start), old.index(end) + len(end)
        return old[:a] + block + old[b:]
    robot_engine = ":".join(name.split(":")[:3])
    own = list(re.finditer(
        rf"<!-- {re.escape(robot_engine)}(:[\w:]+)?:end -->", old))
    others = own or list(re.finditer(r"<!-- push-ihmc:[\w:]+:end -->", old))
    if others:
        i = others[-1].end()
        return old[:i] + "\n\n" + block + old[i:]
    if keep_after in old:
        i = old.index(keep_after) + len(keep_after)
        return old[:i] + "\n\n" + block + "\n" + old[i:]
    return old + ("\n" if old else "") + block + "\n"


def write_section(doc: str | Path, text: str, robot: str, engine: str,
                  state: str, keep_after: str) -> Path:
    """Put one robot's map on one engine and state source in ``doc``.

    Between the markers of :func:`section_name`: the section replaces an
    earlier one of the same name, or follows the sections of the same
    robot and engine, or the other maps' sections, or goes right after
    the line ``keep_after`` (the marker after which other commands'
    sections are kept), or at the end.
    """
    doc = Path(doc)
    name = section_name(robot, engine, state)
    block = f"<!-- {name}:start -->\n{text.rstrip()}\n<!-- {name}:end -->"
    old = doc.read_text() if doc.is_file() else ""
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(_place(old, name, block, keep_after))
    return doc


def _value(d: dict[str, Any] | None) -> tuple[float | None, str]:
    """A cell's limit in [m/s] and as text.

    ``< x`` when the lowest grid point fell (its value 0), ``>= x`` when
    none fell.
    """
    if d is None:
        return None, "-"
    ok, bad = d["survived_up_to"], d["failed_at"]
    if ok is None:
        return 0.0, f"< {bad:g}" if bad is not None else "-"
    text = f">= {ok:g}" if bad is None else f"{ok:g}"
    return ok, text + ("" if d["done"] else " (unfinished)")


def compare(true_map: dict[str, Any],
            other: dict[str, Any]) -> list[dict[str, Any]]:
    """The cells of two maps side by side, in the protocol's order.

    Returns:
        One dict per phase and direction of either map: ``phase``,
        ``direction``, ``true`` and ``other`` (limits in [m/s], None: not
        in that map; 0 when its lowest grid point fell), their texts
        ``true_text`` and ``other_text``, ``difference`` (other - true,
        in [m/s], None: a map lacks the cell) and ``within`` (its size
        at most :data:`MATCH_TOLERANCE`).
    """
    def cells(m: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]]:
        return {(d["phase"], d["direction"]): d for d in m["limits"]}

    a, b = cells(true_map), cells(other)
    order = {p: i for i, p in enumerate(PHASES)}
    keys = sorted(set(a) | set(b), key=lambda k: (
        order.get(k[0], len(order)), k[0],
        [d["direction"] for d in (true_map["limits"] + other["limits"])]
        .index(k[1])))
    out = []
    for key in keys:
        (x, xt), (y, yt) = _value(a.get(key)), _value(b.get(key))
        diff = None if x is None or y is None else round(y - x, 6)
        out.append({"phase": key[0], "direction": key[1], "true": x,
                    "other": y, "true_text": xt, "other_text": yt,
                    "difference": diff,
                    "within": diff is not None
                    and abs(diff) <= MATCH_TOLERANCE + 1e-9})
    return out


def comparison_markdown(true_map: dict[str, Any], other: dict[str, Any],
                        doc: str | Path) -> str:
    """A map off the true state against the true-state map, cell by cell.

    The section, without its markers.
    """
    spec, state = other["spec"], state_of(other)
    robot, engine = spec["robot"], spec["engine"]
    rows = compare(true_map, other)
    both = [r for r in rows if r["difference"] is not None]
    within = [r for r in both if r["within"]]
    missed = [r for r in both if not r["within"]]
    dirs: list[str] = []
    for r in rows:
        if r["direction"] not in dirs:
            dirs.append(r["direction"])
    files = " and ".join(
        f"`{data_path(Path(doc).as_posix(), robot, engine, s).as_posix()}`"
        for s in (TRUE_STATE, state))
    lines = [
        f"## The map of {robot} on the {state} state against the true "
        f"state, {engine} plant", "",
        f"*Written by `{COMMAND} ... --doc {Path(doc).as_posix()}` from "
        f"{files} (the maps' sections above have their commands); do not "
        "edit by hand.*", "",
        "Per cell: the largest delta_v [m/s] below which every push of the "
        f"grid was survived with the controller on the true state / on the "
        f"{state} state, and the difference ({state} - true; a cell whose "
        "lowest grid point fell counts as 0). Issue 35's target: every "
        f"cell within {MATCH_TOLERANCE:g} m/s.", "",
        "| phase | " + " | ".join(dirs) + " |",
        "|---|" + "---|" * len(dirs)]
    for p in dict.fromkeys(r["phase"] for r in rows):
        own = {r["direction"]: r for r in rows if r["phase"] == p}
        cells = []
        for n in dirs:
            c = own.get(n)
            cells.append("" if c is None else
                         f"{c['true_text']} / {c['other_text']}" + (
                             "" if c["difference"] is None else
                             f" ({c['difference']:+.1f})"))
        lines.append(f"| {PHASE_TITLES.get(p, p)} | " + " | ".join(cells)
                     + " |")
    lines += ["", f"Within {MATCH_TOLERANCE:g} m/s of the true-state map: "
              f"{len(within)} of {len(both)} cells"
              + (f" ({len(rows) - len(both)} in one map only)"
                 if len(rows) > len(both) else "") + "."]
    if missed:
        lines[-1] += " Missed: " + "; ".join(
            f"{PHASE_TITLES.get(r['phase'], r['phase'])} {r['direction']} "
            f"{r['true_text']} / {r['other_text']} "
            f"({r['difference']:+.1f})" for r in missed) + "."
    lines.append(f"IHMC targets met: {_met(true_map['limits'])} on the true "
                 f"state, {_met(other['limits'])} on the {state} state.")
    return "\n".join(lines) + "\n"


def write_comparisons(doc: str | Path, keep_after: str) -> list[Path]:
    """Rewrite the comparisons of the maps off the true state.

    For each map off the true state stored beside ``doc`` whose
    true-state map is stored too, its section
    (:func:`comparison_markdown`), after that map's section.

    Returns:
        ``[doc]`` when a comparison was written, else ``[]``.
    """
    doc = Path(doc)
    maps = load_maps(doc)
    truth = {(m["spec"]["robot"], m["spec"]["engine"]): m for m in maps
             if state_of(m) == TRUE_STATE}
    wrote = []
    for m in maps:
        key = (m["spec"]["robot"], m["spec"]["engine"])
        state = state_of(m)
        if state == TRUE_STATE or key not in truth:
            continue
        name = f"{section_name(*key, state)}:{COMPARED}"
        block = (f"<!-- {name}:start -->\n"
                 f"{comparison_markdown(truth[key], m, doc).rstrip()}\n"
                 f"<!-- {name}:end -->")
        old = doc.read_text() if doc.is_file() else ""
        doc.write_text(_place(old, name, block, keep_after))
        wrote = [doc]
    return wrote
