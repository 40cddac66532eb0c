"""Campaign trials per minute of this checkout against another commit.

The same small campaign (unpushed 4-step walks of Talos, a torque delay
of 0-3 ticks, two seeds: 8 trials, on the true state, which both trees
have) runs with each tree's own ``wbc campaign`` on an embedded Dask
cluster of ``--workers`` single-threaded workers (a real scheduler and
real worker processes), in a fresh subprocess importing that tree
(``PYTHONPATH``, as :mod:`benchmarks.compare`, whose installed trees it
reuses). Rounds alternate between the trees so that both see the same
machine load. Per run: the campaign's wall time (cluster start to the
table written), trials per minute over it, the trials' own median wall
time; the ratios this / base are medians of the rounds' ratios. The
trials' outcomes of both trees are compared (``survived`` and the
figures of :data:`OUTCOME_FIGURES`): the largest difference is reported.

Run: ``python -m benchmarks.campaign_rate --base 204ae30 --rounds 2``.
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

from .compare import BASELINE, ROOT, installed_tree, resolve_commit
from .results import add_output_options, write_results

#: The campaign both trees run (the ``[walk]`` table gets ``state =
#: "true"`` in a tree that has the key).
CAMPAIGN = """[campaign]
name = "rate"
description = "Campaign throughput: unpushed 4-step walks, torque delays."

[walk]
steps = 4
step_length = 0.2
{state}
[sweep]
torque_delay = [0, 1, 2, 3]
seeds = [0, 1]
"""

#: Figures of a trial compared between the trees.
OUTCOME_FIGURES = ("zmp_margin_min", "com_rms_error_x", "com_rms_error_y",
                   "final_tilt_deg")

_RUN = r"""
import dataclasses, json, sys, tempfile, time
from pathlib import Path
import wbc
from wbc.app.campaign.spec import WalkTable
from wbc.app.cli import main
campaign, workers = sys.argv[1], sys.argv[2]
has_state = "state" in {f.name for f in dataclasses.fields(WalkTable)}
scratch = tempfile.TemporaryDirectory(prefix="wbc_rate_")
tmp = Path(scratch.name)
path = tmp / "rate.toml"
path.write_text(campaign.format(state='state = "true"' if has_state
                                else ""))
out = tmp / "out"
wall = time.perf_counter()
rc = main(["campaign", str(path), "--out", str(out), "--workers", workers])
wall = time.perf_counter() - wall
import pandas as pd
table = next(out.rglob("results.parquet"))
df = pd.read_parquet(table).sort_values(["torque_delay", "seed"])
df["id"] = [f"{d}/{s}" for d, s in zip(df["torque_delay"], df["seed"])]
keep = ["id", "survived", "wall_time"] + [c for c in sys.argv[3:]
                                          if c in df.columns]
rows = df[keep].to_dict("list")
scratch.cleanup()
print(json.dumps({"module": wbc.__file__, "rc": rc, "wall": wall,
                  "rows": rows}))
"""


def run_once(tree: Path, workers: int) -> dict[str, Any]:
    """One campaign with the ``wbc`` of ``tree``; its figures."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", _RUN, CAMPAIGN, str(workers),
         *OUTCOME_FIGURES], capture_output=True, text=True,
        env=env, cwd=tempfile.gettempdir())
    if out.returncode != 0:
        tail = out.stderr.strip().splitlines()[-1:] or ["no output"]
        raise RuntimeError(f"the campaign of {tree} failed: {tail[0]}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    if not res["module"].startswith(str(tree)):
        raise RuntimeError(f"imported {res['module']}, not from {tree}")
    rows = res["rows"]
    n = len(rows["id"])
    return {"trials": n, "wall": res["wall"],
            "trials_per_minute": 60.0 * n / res["wall"],
            "trial_wall_median": float(np.median(rows["wall_time"])),
            "rows": rows}


def _largest_difference(a: dict[str, list], b: dict[str, list]
                        ) -> dict[str, Any]:
    """Outcomes of the same trials (by torque delay and seed) in two
    runs, compared."""
    ia = {t: i for i, t in enumerate(a["id"])}
    common = [t for t in b["id"] if t in ia]
    ib = {t: i for i, t in enumerate(b["id"])}
    out: dict[str, Any] = {
        "common_trials": len(common),
        "survival_differs": sum(
            a["survived"][ia[t]] != b["survived"][ib[t]] for t in common)}
    for key in OUTCOME_FIGURES:
        if key in a and key in b:
            diffs = [abs(a[key][ia[t]] - b[key][ib[t]]) for t in common
                     if a[key][ia[t]] is not None
                     and b[key][ib[t]] is not None]
            out[f"{key}_max_difference"] = max(diffs) if diffs else None
    return out


def campaign_rate(base: str = BASELINE, rounds: int = 2,
                  workers: int = 2, say=print) -> dict[str, Any]:
    """Both trees' campaign throughput, rounds alternating.

    Returns:
        ``base``, ``rounds``, ``workers``, per tree (``base``, ``this``)
        the runs' figures, the ratios this / base (medians of the
        rounds') and the outcome comparison.
    """
    base_tree, sha = installed_tree(base, say=say)
    runs: dict[str, list[dict[str, Any]]] = {"base": [], "this": []}
    for i in range(rounds):
        for name, tree in (("base", base_tree), ("this", ROOT)):
            say(f"  round {i + 1}/{rounds}: {name} ...")
            runs[name].append(run_once(tree, workers))
            r = runs[name][-1]
            say(f"    {r['trials']} trials in {r['wall']:.1f} s: "
                f"{r['trials_per_minute']:.1f} trials/min")
    ratio = [t["trials_per_minute"] / b["trials_per_minute"]
             for t, b in zip(runs["this"], runs["base"])]
    trial = [t["trial_wall_median"] / b["trial_wall_median"]
             for t, b in zip(runs["this"], runs["base"])]
    return {
        "base": sha, "rounds": rounds, "workers": workers,
        "cpu_count": os.cpu_count(),
        "load_average_end": os.getloadavg()[0],
        **{f"{name}_trials_per_minute": float(np.median(
            [r["trials_per_minute"] for r in rs])) for name, rs in
           runs.items()},
        **{f"{name}_trial_wall_median": float(np.median(
            [r["trial_wall_median"] for r in rs])) for name, rs in
           runs.items()},
        "ratio_trials_per_minute": float(np.median(ratio)),
        "ratio_trial_wall": float(np.median(trial)),
        "outcomes": _largest_difference(runs["base"][0]["rows"],
                                        runs["this"][0]["rows"]),
    }


def markdown(res: dict[str, Any]) -> str:
    """The comparison as a Markdown table."""
    o = res["outcomes"]
    lines = [
        f"Campaign throughput against `{res['base'][:7]}` (8 unpushed "
        f"4-step walks on a Dask cluster of {res['workers']} workers, "
        f"{res['rounds']} rounds alternating; `python -m "
        "benchmarks.campaign_rate`):",
        "",
        "| | base | this | this / base |",
        "|---|---|---|---|",
        f"| trials per minute | {res['base_trials_per_minute']:.1f} | "
        f"{res['this_trials_per_minute']:.1f} | "
        f"{res['ratio_trials_per_minute']:.2f} |",
        f"| a trial's wall time, median [s] | "
        f"{res['base_trial_wall_median']:.2f} | "
        f"{res['this_trial_wall_median']:.2f} | "
        f"{res['ratio_trial_wall']:.2f} |",
        "",
        f"Outcomes of the {o['common_trials']} trials: survival differs in "
        f"{o['survival_differs']}; largest differences "
        + ", ".join(f"{k.removesuffix('_max_difference')} {v:.3g}"
                    for k, v in o.items() if k.endswith("_difference")
                    and v is not None) + ".",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.campaign_rate``."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.campaign_rate",
                                description=__doc__.splitlines()[0])
    p.add_argument("--base", default=BASELINE,
                   help="commit to compare with (default: %(default)s)")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--workers", type=int, default=2)
    add_output_options(p, "campaign_rate")
    a = p.parse_args(argv)
    return run_guarded("campaign_rate", lambda: _run(a))


def _run(a: argparse.Namespace) -> int:
    """Measure and write the comparison of :func:`main`'s arguments."""
    resolve_commit(a.base)  # before anything runs
    claimed = claim_output(a.out, "campaign_rate", force=a.force)
    res = campaign_rate(a.base, a.rounds, a.workers)
    write_results(claimed, "campaign_rate", res, markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
