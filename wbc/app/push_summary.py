"""How hard each robot can be pushed: the opening table of docs/robustness.md.

``wbc push --protocol ihmc --doc DOC`` stores the map it ran beside the
doc, as ``data/push_ihmc_<robot>_<engine>.json`` (its ``push.json``), and
rewrites the doc's summary section from every map stored there: one row
per robot and plant engine, per direction the largest velocity change
survived standing and the lowest and highest over the walking phases
(:data:`~wbc.app.push_ihmc.PHASES`), and how many of IHMC's targets are
met. A robot of :data:`ROBOTS` with no stored map on an engine gets a
row saying so, with the command that measures it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..exceptions import InvalidConfig
from ..simulation.plants import ENGINES
from .push_ihmc import MAX_TILT_DEG, TARGETS

#: The robots the summary reports, measured or not.
ROBOTS = ("talos_reduced", "g1")
#: The markers of the section this module owns.
START = "<!-- push-summary:start -->"
END = "<!-- push-summary:end -->"
#: Where the maps are stored, beside the doc.
DATA = "data"
#: The first words of the ``command`` of a stored map.
COMMAND = "wbc push --protocol ihmc"


def data_path(doc: str | Path, robot: str, engine: str) -> Path:
    """Where ``wbc push --doc`` stores a map: ``data/`` beside the doc."""
    return Path(doc).parent / DATA / f"push_ihmc_{robot}_{engine}.json"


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
    """The stored maps beside ``doc``, by robot and engine.

    The robots of :data:`ROBOTS` first, in its order.
    """
    folder = Path(doc).parent / DATA
    maps = [json.loads(p.read_text())
            for p in sorted(folder.glob("push_ihmc_*.json"))]
    robots = {r: i for i, r in enumerate(ROBOTS)}
    engines = {e: i for i, e in enumerate(ENGINES)}
    return sorted(
        (m for m in maps if str(m.get("command", "")).startswith(COMMAND)),
        key=lambda m: (robots.get(m["spec"]["robot"], len(robots)),
                       m["spec"]["robot"],
                       engines.get(m["spec"]["engine"], len(engines))))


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


def _command(maps: list[dict[str, Any]], robot: str, engine: str) -> str:
    """The command that measures ``robot`` on ``engine``.

    On the grid of the first stored map (the protocol's defaults when
    none is).
    """
    words = str(maps[0]["command"]).split() if maps else COMMAND.split()
    out, skip = [], False
    for w in words:
        if skip:
            skip = False
        elif w in ("--robot", "--plant"):
            skip = True
        else:
            out.append(w)
    out[len(COMMAND.split()):len(COMMAND.split())] = ["--robot", robot]
    if engine != ENGINES[0]:
        out += ["--plant", engine]
    return " ".join(out)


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
        f"`{data}/push_ihmc_<robot>_<engine>.json`; do not edit by hand.*",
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
        "parameter sweeps.",
        "",
        "| robot | plant | " + " | ".join(dirs)
        + " | IHMC targets met | grid [m/s] |",
        "|---|---|" + "---|" * len(dirs) + "---|---|"]
    seen = set()
    for m in maps:
        spec, lims = m["spec"], m["limits"]
        seen.add((spec["robot"], spec["engine"]))
        lines.append(
            f"| {spec['robot']} | {spec['engine']} | "
            + " | ".join(_cell(lims, n) for n in dirs)
            + f" | {_met(lims)} | {spec['delta_v_step']:g} to "
            f"{spec['max_delta_v']:g} |")
    for robot in ROBOTS:
        for engine in ENGINES:
            if (robot, engine) not in seen:
                lines.append(
                    f"| {robot} | {engine} | not measured: `"
                    f"{_command(maps, robot, engine)} --out DIR --doc "
                    f"{doc}` | | | | | |")
    return "\n".join(lines) + "\n"


def write_summary(doc: str | Path) -> Path:
    """Rewrite the summary section of ``doc`` from the maps beside it.

    The section replaces an earlier one, or goes right after the doc's
    first line (its title), or starts a new file.
    """
    doc = Path(doc)
    block = f"{START}\n{summary_markdown(load_maps(doc), doc).rstrip()}" \
        f"\n{END}"
    old = doc.read_text() if doc.is_file() else ""
    if START in old and END in old:
        new = old[:old.index(START)] + block + old[old.index(END)
                                                   + len(END):]
    elif old:
        title, _, rest = old.partition("\n")
        new = f"{title}\n\n{block}\n\n{rest.lstrip()}"
    else:
        new = block + "\n"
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
