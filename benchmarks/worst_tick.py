"""The worst tick of the docs' walks: does every tick end within its period?

Each walk of :data:`WALKS` (the README's: walks (a)-(d), the terrain
walks, the velocity walks, a push at mid swing) runs with ``wbc walk`` in
a fresh process, one after the other, on each plant asked and on the
state source asked (default the estimate, ``wbc walk``'s own), and its
``run.json`` gives the controller's tick (the ``tick_time`` of every
tick, the simulated sensors left out): median, p99, the longest, and the
ticks longer than the control period (1 ms), which at 1 kHz have missed
their deadline. The walk's outcome (fell, smallest ZMP margin) is given
beside them.

    python -m benchmarks.worst_tick [--plant pinocchio --plant mujoco]
        [--state estimated] [--walk a --walk stairs ...] [--out DIR]

Timings move with the machine's load: run it on a quiet machine, one walk
at a time (it does), and read the figures of one run together.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from wbc.app.cli import run_guarded
from wbc.app.outputs import claim_output
from wbc.simulation.loop import DEFAULT_STATE, STATE_SOURCES
from wbc.simulation.plants import ENGINES

from .results import add_output_options, write_results

#: The walks measured: name -> ``wbc walk`` arguments (the README's).
WALKS: dict[str, list[str]] = {
    "a": [],
    "b": ["--gait", "turn"],
    "c": ["--gait", "in-place", "--duration", "20"],
    "d": ["--gait", "paper"],
    "stairs": ["--terrain", "stairs:0.15:0.30:6"],
    "slope": ["--terrain", "slope:10"],
    "velocity": ["--gait", "velocity", "--single-support", "0.7",
                 "--double-support", "0.2", "--command", "0.5:0.3,0,0",
                 "--command", "6:0,0,0.2", "--command", "10:0,0,0",
                 "--duration", "14"],
    "velocity-0.5": ["--gait", "velocity", "--command", "0:0.5,0,0",
                     "--command", "10:0,0,0", "--duration", "14"],
    "velocity-stairs": ["--gait", "velocity", "--terrain",
                        "stairs:0.15:0.30:6", "--command", "0:0.3,0,0",
                        "--command", "26:0,0,0", "--duration", "30"],
    "push": ["--push", "3.55:30:0"],
}

_WALK = ("import sys; from wbc.app.cli import main; "
         "sys.exit(main(sys.argv[1:]))")


def run_walk(name: str, plant: str, state: str) -> dict[str, Any]:
    """Walk ``name`` on ``plant`` and ``state`` in a fresh process.

    Returns:
        The figures of its ``run.json`` summary, in [ms] and [mm].
    """
    with tempfile.TemporaryDirectory(prefix="wbc_worst_tick_") as tmp:
        out = Path(tmp) / "walk"
        argv = ["walk", *WALKS[name], "--plant", plant, "--state", state,
                "--out", str(out), "--no-plots", "--no-replay"]
        env = dict(os.environ, OMP_NUM_THREADS="1")
        wall = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", _WALK, *argv],
                              capture_output=True, text=True, env=env,
                              cwd=tmp)
        wall = time.perf_counter() - wall
        run_json = out / "run.json"
        if not run_json.exists():
            tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
            raise RuntimeError(f"wbc walk {' '.join(argv)}: {tail}")
        run = json.loads(run_json.read_text())
    s = run["summary"]
    return {
        "walk": name, "plant": plant, "state": state,
        "fell": bool(run["fell"]),
        "zmp_margin_min_mm": 1e3 * s["zmp_margin_min"],
        "tick_median_ms": 1e3 * s["tick_time_median"],
        "tick_p99_ms": 1e3 * s["tick_time_p99"],
        "tick_max_ms": 1e3 * s["tick_time_max"],
        "ticks_over_period": int(s["ticks_over_period"]),
        "ticks": int(run["ticks"]),
        "wall_s": wall,
    }


def markdown(rows: list[dict[str, Any]], load: tuple[float, float]) -> str:
    """The walks' ticks as a Markdown table."""
    lines = [
        f"The controller's tick per walk (`python -m benchmarks.worst_tick`;"
        f" one walk at a time, load average {load[0]:.1f} at the start and "
        f"{load[1]:.1f} at the end; `--state` {rows[0]['state']}):",
        "",
        "| walk | plant | tick median / p99 [ms] | worst tick [ms] | ticks "
        "over 1 ms | fell | min ZMP margin [mm] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['walk']} | {r['plant']} | {r['tick_median_ms']:.3f} / "
            f"{r['tick_p99_ms']:.3f} | {r['tick_max_ms']:.2f} | "
            f"{r['ticks_over_period']} | {r['fell']} | "
            f"{r['zmp_margin_min_mm']:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.worst_tick``."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.worst_tick",
                                description=__doc__.splitlines()[0])
    p.add_argument("--plant", action="append", choices=ENGINES,
                   help="plant engine (repeat; default: both)")
    p.add_argument("--state", choices=STATE_SOURCES, default=DEFAULT_STATE,
                   help="state source (default: %(default)s)")
    p.add_argument("--walk", action="append", choices=list(WALKS),
                   help="walk (repeat; default: all)")
    add_output_options(p, "worst_tick")
    a = p.parse_args(argv)
    return run_guarded("worst_tick", lambda: _run(a))


def _run(a: argparse.Namespace) -> int:
    """Measure and write the table of :func:`main`'s arguments."""
    claimed = claim_output(a.out, "worst_tick", force=a.force)
    plants = a.plant or list(ENGINES)
    walks = a.walk or list(WALKS)
    start = os.getloadavg()[0]
    rows = []
    for name in walks:
        for plant in plants:
            rows.append(run_walk(name, plant, a.state))
            r = rows[-1]
            print(f"  {name} on {plant}: worst {r['tick_max_ms']:.2f} ms, "
                  f"{r['ticks_over_period']} ticks over 1 ms", flush=True)
    write_results(claimed, "worst_tick", rows,
                  markdown(rows, (start, os.getloadavg()[0])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
