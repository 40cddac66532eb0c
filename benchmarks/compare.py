"""Tick time of this checkout against another commit, in one run.

Each commit's tree is exported (``git archive``, the repository's own
``.git`` untouched) to a temporary folder and imported from there through
``PYTHONPATH`` in a fresh subprocess that runs walk (a) with the public
API both versions share (``wbc.run_walk(wbc.WalkConfig(steps=N))``) and
prints the per-tick times of the loop (``log["tick_time"]``) split by the
contact state (``log["stance"]``). Rounds alternate between the commits
so that both see the same machine load; medians over the ticks, then the
median over the rounds, and the ratio of this checkout to the other.

Also the plant step (timed in the walk through the loop's timing hook,
:mod:`wbc.control.timing`; NaN for a tree that predates it) and the
real-time factor of the loop (simulated time / wall time of
``simulate``). ``--this DIR`` measures another tree than this checkout
(e.g. an export of it with only some files changed); ``--base-tree DIR``
measures a tree as it is (a checkout with its compiled core built)
instead of ``--base``. A commit is measured as installed: its tree is
exported and ``pip install --no-deps --target`` builds it (the compiled
core with it) into ``$WBC_TREES`` (default ``~/.cache/wbc/trees``), one
folder per commit, built once (a few minutes) and reused. ``--plant``
adds the walk on MuJoCo (each round walks every plant with both trees).

Run: ``python -m benchmarks.compare --base 204ae30 --rounds 3``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from wbc.app.cli import run_guarded
from wbc.app.outputs import claim_output
from wbc.exceptions import InvalidConfig
from wbc.simulation.plants import ENGINES

from .results import add_output_options, write_results

ROOT = Path(__file__).resolve().parents[1]

#: The tree the speed targets of ``benchmarks/bench.py`` were set on
#: (the last before the compiled core became a library): the default
#: base of the comparison.
BASELINE = "204ae30"

#: Runs in the subprocess: one walk, tick medians per support phase. The
#: plant step is timed through the loop's timing hook
#: (``simulate(timer=...)``) by a timer that keeps only what the loop
#: records (the controller's own laps do nothing, as untimed: the ticks
#: of both trees are comparable); NaN on a tree without the hook. Nothing
#: is replaced on the live objects.
_MEASURE = r"""
import inspect, json, sys, time
import numpy as np
import wbc
from wbc.app.config import WalkConfig
from wbc.app.walk import build_walk
from wbc.simulation.loop import simulate
from wbc.simulation.metrics import summarize
steps = int(sys.argv[1])
# on the plant's true state, the only state of a tree before the estimator
true_state = {"state": "true"} if "state" in {
    f.name for f in __import__("dataclasses").fields(WalkConfig)} else {}
config = WalkConfig(steps=steps, plant=sys.argv[2], **true_state)
walk = build_walk(config)
class PlantSteps:  # keeps the plant steps the loop records, nothing else
    def __init__(self):
        self.steps = []
    def begin(self): pass
    def lap(self, part): pass
    def end(self, part): pass
    def record(self, part, seconds):
        if part == "plant_step":
            self.steps.append(seconds)
kw = {}
if "timer" in inspect.signature(simulate).parameters:
    kw["timer"] = times = PlantSteps()
rec = walk.recorder()
t0 = time.perf_counter()
log, reason = simulate(walk.controller, walk.plant, walk.duration,
                       control_dt=config.control_dt, recorder=rec, **kw)
wall = time.perf_counter() - t0
ctl = walk.controller
record = ctl.statistics() if hasattr(ctl, "statistics") else ctl
args = [log, walk.robot, walk.plan, walk.plant, record, config.mu]
if "control_dt" in inspect.signature(summarize).parameters:
    args.append(config.control_dt)
summary = summarize(*args)
tick = np.asarray(log["tick_time"])[1:]
down = np.asarray(log["stance"]).sum(axis=1)[1:]
plant = float(np.median(times.steps)) if kw else float("nan")
print(json.dumps({
    "module": wbc.__file__,
    "fell": bool(reason),
    "double": float(np.median(tick[down == 2])),
    "single": float(np.median(tick[down == 1])),
    "p99": float(np.percentile(tick, 99)),
    "all": float(np.median(tick)),
    "plant": plant,
    "rtf": len(log["t"]) * config.control_dt / wall,
    "com_rms_error_x": float(summary["com_rms_error_x"]),
    "com_rms_error_y": float(summary["com_rms_error_y"]),
    "zmp_rms_distance": float(summary["zmp_rms_distance"]),
    "zmp_margin_min": float(summary["zmp_margin_min"]),
}))
"""


def export_tree(rev: str, dest: Path) -> str:
    """Write the tree of ``rev`` to ``dest``; return its full hash."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", rev],
                         check=True, capture_output=True,
                         text=True).stdout.strip()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", sha],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive,
                   check=True)
    return sha


def trees_folder() -> Path:
    """Where installed commits are kept: ``$WBC_TREES`` or
    ``~/.cache/wbc/trees``."""
    env = os.environ.get("WBC_TREES")
    return Path(env) if env else Path.home() / ".cache" / "wbc" / "trees"


def resolve_commit(rev: str) -> str:
    """The full hash of the commit ``rev`` of this checkout.

    Raises:
        InvalidConfig: ``rev`` names no commit here.
    """
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify",
                          "--quiet", f"{rev}^{{commit}}"],
                         capture_output=True, text=True)
    if sha.returncode != 0:
        raise InvalidConfig(f"--base {rev}: not a commit of the checkout "
                            f"{ROOT} (expected a hash, branch or tag)")
    return sha.stdout.strip()


def installed_tree(rev: str, say=print) -> tuple[Path, str]:
    """The commit ``rev`` installed with its compiled core; its folder
    (for ``PYTHONPATH``) and full hash.

    Built once per commit into :func:`trees_folder` (``pip install
    --no-deps --target`` of the exported tree: its own build
    requirements, its own ``setup.py``); a build that fails leaves
    nothing behind.
    """
    sha = resolve_commit(rev)
    dest = trees_folder() / sha
    if (dest / "wbc").is_dir():
        return dest, sha
    say(f"installing {sha[:7]} into {dest} (once; a few minutes) ...")
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=dest.parent) as tmp:
        src, target = Path(tmp) / "src", Path(tmp) / "target"
        src.mkdir()
        export_tree(sha, src)
        built = subprocess.run(
            [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
             "--no-compile", "--target", str(target), str(src)],
            capture_output=True, text=True)
        if built.returncode != 0:
            tail = (built.stderr or built.stdout).strip().splitlines()[-1:]
            raise RuntimeError(f"building {sha[:7]} failed: "
                               f"{' '.join(tail)}")
        target.rename(dest)
    return dest, sha


def measure(tree: Path, steps: int, plant: str = "pinocchio"
            ) -> dict[str, Any]:
    """One walk (a) on ``plant`` with the ``wbc`` package found in
    ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", _MEASURE, str(steps),
                          plant],
                         check=True, capture_output=True, text=True,
                         env=env, cwd=tempfile.gettempdir())
    res = json.loads(out.stdout.strip().splitlines()[-1])
    if not res["module"].startswith(str(tree)):
        raise RuntimeError(f"imported {res['module']}, not from {tree}")
    return res


#: Figures of one walk compared between the trees: per-tick medians in
#: [s], the plant step in [s], the real-time factor and the walk's own.
FIGURES = ("double", "single", "p99", "all", "plant", "rtf",
           "com_rms_error_x", "com_rms_error_y", "zmp_rms_distance",
           "zmp_margin_min")
#: Figures whose ratio this / base is reported.
RATIOS = ("double", "single", "p99", "all", "plant", "rtf")


def compare(base: str, steps: int = 4, rounds: int = 3,
            this: Path | None = None, base_tree: Path | None = None,
            plants: tuple[str, ...] = ("pinocchio",),
            say=print) -> dict[str, Any]:
    """Interleaved rounds of walk (a) on ``base`` and on this checkout.

    Each round walks every plant of ``plants`` with the base tree, then
    with this one. ``base_tree``, if given, is measured as it is instead
    of the installed commit ``base`` (:func:`installed_tree`; the hash is
    then that tree's ``HEAD``).

    Returns:
        Per plant (``plants[name]``), per tree the medians over the rounds
        of :data:`FIGURES`, the falls, the ratios this / base of the
        medians and the median of each round's own ratio.
    """
    if base_tree is None:
        base_tree, sha = installed_tree(base, say=say)
    else:
        sha = subprocess.run(
            ["git", "-C", str(base_tree), "rev-parse", "HEAD"],
            check=True, capture_output=True, text=True).stdout.strip()
    runs: dict[str, dict[str, list]] = {
        p: {"base": [], "this": []} for p in plants}
    for i in range(rounds):
        for plant in plants:
            say(f"  round {i + 1}/{rounds}, {plant}: base, this ...")
            runs[plant]["base"].append(measure(base_tree, steps, plant))
            runs[plant]["this"].append(measure(this or ROOT, steps, plant))
    out: dict[str, Any] = {"base": sha, "steps": steps, "rounds": rounds,
                           "plants": {}}
    for plant, rp in runs.items():
        med = {name: {k: float(np.median([r[k] for r in rs]))
                      for k in FIGURES} for name, rs in rp.items()}
        for name, rs in rp.items():
            med[name]["falls"] = float(sum(r["fell"] for r in rs))
        # each round's two walks ran back to back: the median of the
        # rounds' own ratios is robust to the machine's speed changing
        # between rounds
        out["plants"][plant] = {
            "medians": med,
            "ratio_this_over_base": {k: med["this"][k] / med["base"][k]
                                     for k in RATIOS},
            "paired_ratio_this_over_base": {k: float(np.median(
                [t[k] / b[k] for b, t in zip(rp["base"], rp["this"])]))
                for k in RATIOS},
            "runs": rp}
    return out


def markdown(res: dict[str, Any]) -> str:
    """The comparison as markdown tables (times in ms), one per plant."""
    rows = [f"Walk (a), {res['steps']} steps, {res['rounds']} interleaved "
            f"rounds; base = `{res['base'][:7]}`. Paired: the median of "
            f"each round's own this / base."]
    for plant, r in res["plants"].items():
        m, ra = r["medians"], r["ratio_this_over_base"]
        pr = r["paired_ratio_this_over_base"]
        rows += ["", f"| {plant} plant | base | this | this / base | "
                 "paired |", "|---|---|---|---|---|"]
        for key, label in (("double", "tick median, double support [ms]"),
                           ("single", "tick median, single support [ms]"),
                           ("p99", "tick p99, all ticks [ms]"),
                           ("plant", "plant step median [ms]")):
            rows.append(f"| {label} | {m['base'][key] * 1e3:.3f} | "
                        f"{m['this'][key] * 1e3:.3f} | {ra[key]:.2f} | "
                        f"{pr[key]:.2f} |")
        rows.append(f"| real-time factor | {m['base']['rtf']:.2f} | "
                    f"{m['this']['rtf']:.2f} | {ra['rtf']:.2f} | "
                    f"{pr['rtf']:.2f} |")
        for key in ("com_rms_error_x", "com_rms_error_y",
                    "zmp_rms_distance", "zmp_margin_min"):
            rows.append(f"| {key} [mm] | {m['base'][key] * 1e3:.3f} | "
                        f"{m['this'][key] * 1e3:.3f} | | |")
        rows.append(f"| falls | {m['base']['falls']:.0f} | "
                    f"{m['this']['falls']:.0f} | | |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m benchmarks.compare``."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--base", default=BASELINE,
                   help="commit to compare with, installed once into "
                   "$WBC_TREES (default: %(default)s, the tree the speed "
                   "targets were set on)")
    p.add_argument("--plant", action="append", choices=ENGINES,
                   help="plant of the walks, repeatable (default: "
                   "pinocchio)")
    p.add_argument("--steps", type=int, default=4)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--this", default=None,
                   help="tree to measure instead of this checkout")
    p.add_argument("--base-tree", default=None,
                   help="a checkout (compiled core built) measured as the "
                   "base instead of the installed --base")
    add_output_options(p, "compare")
    a = p.parse_args(argv)
    return run_guarded("compare", lambda: _run(a))


def _run(a: argparse.Namespace) -> int:
    """Measure and write the comparison of :func:`main`'s arguments."""
    # before anything runs
    if a.base_tree is None:
        resolve_commit(a.base)
    claimed = claim_output(a.out, "compare", force=a.force)
    res = compare(a.base, a.steps, a.rounds,
                  Path(a.this).resolve() if a.this else None,
                  Path(a.base_tree).resolve() if a.base_tree else None,
                  tuple(a.plant or ("pinocchio",)))
    write_results(claimed, "compare", res, markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
