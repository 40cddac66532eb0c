"""Replanning cost during a real walk (issue 9: a replan fits in a tick).

A velocity-command walk of Talos (0.25 m/s forward, 0.7 s / 0.2 s timing)
runs in the contact plant; besides its own replans (each touchdown), the
follower is asked for a new plan of the same command every ``every``
ticks and the controller follows it, so that hundreds of replans are timed
while the robot really walks (the plan is the same, the walk must go on).
Each replan is timed in two parts:

- **plan**: :meth:`VelocityFollower.plan_from`: the footsteps of the
  horizon and their validation (:class:`FootstepPlan`);
- **references**: :meth:`WalkingController.replan`: the plan's ZMP, the
  analytic bounded CoM reference from the state
  (:class:`~wbc.planning.dcm.OnlineComPlanner`), the swing redirected.

    python -m benchmarks.replan          # prints medians and maxima

Timings move with the machine's load: medians and maxima of one run, no
test asserts them.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from wbc.app.config import WalkConfig
from wbc.app.walk import build_walk
from wbc.planning.dcm import OnlineComPlanner
from wbc.planning.velocity import VelocityCommand
from wbc.simulation.run_file import json_text


def replan_timings(duration: float = 8.0, every: int = 20) -> dict:
    """Time replans during a velocity walk; see the module docstring.

    Returns:
        Flat dict: ``replan_plan_median``, ``replan_plan_max``,
        ``replan_refs_median``, ``replan_refs_max``,
        ``replan_total_median``, ``replan_total_max`` in [s],
        ``lambda_median``, ``lambda_max`` (the residual bound of those
        replans) in [m], ``replans`` (count) and ``fell``.
    """
    config = WalkConfig(gait="velocity", single_support=0.7,
                        double_support=0.2, duration=duration,
                        commands=((0.5, VelocityCommand(0.25, 0.0, 0.0)),),
                        state="true")
    walk = build_walk(config)
    ctl = walk.controller
    follower = ctl.follower
    assert follower is not None  # the walk follows velocity commands
    plan_t, refs_t, lam = [], [], []

    def on_tick(i: int, arrays: dict) -> None:
        t = float(arrays["t"][i]) + ctl.dt  # the next tick's time
        if i % every or t < 1.0 or t > ctl.state.plan.duration - 0.1:
            return
        tic = time.perf_counter()
        plan = follower.plan_from(ctl.state, t)
        mid = time.perf_counter()
        if plan is None:
            return
        ctl.replan(plan, t, reason="benchmark")
        plan_t.append(mid - tic)
        refs_t.append(time.perf_counter() - mid)
        ref = ctl.state.com_reference
        assert isinstance(ref, OnlineComPlanner)  # set by replan()
        lam.append(float(np.abs(ref.lam).max()))

    _, reason = walk.simulate(on_tick=on_tick)
    adaptations = ctl.statistics().step_adaptations
    p, r = np.array(plan_t), np.array(refs_t)
    total = p + r
    return {
        "replans": int(len(p)),
        "step_adaptations": int(adaptations),
        "fell": bool(reason),
        "replan_plan_median": float(np.median(p)),
        "replan_plan_max": float(p.max()),
        "replan_refs_median": float(np.median(r)),
        "replan_refs_max": float(r.max()),
        "replan_total_median": float(np.median(total)),
        "replan_total_p99": float(np.percentile(total, 99)),
        "replan_total_max": float(total.max()),
        # |delta| <= |lambda| (docs/paper.md): the residual of these
        # replans, started from the desired CoM, in [m]
        "lambda_median": float(np.median(lam)),
        "lambda_max": float(max(lam)),
    }


def main(argv: list[str] | None = None) -> int:
    """Print the replan timings (and write them with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=8.0)
    parser.add_argument("--every", type=int, default=20)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    res = replan_timings(args.duration, args.every)
    for k, v in res.items():
        print(f"{k:24s} {v * 1e3:8.3f} ms" if k.startswith("replan_")
              else f"{k:24s} {v * 1e3:8.3f} mm" if k.startswith("lambda")
              else f"{k:24s} {v}")
    if args.json:
        with open(args.json, "w") as f:
            f.write(json_text(res, indent=1))
    return 1 if res["fell"] else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
