r"""The state estimator's cost per tick, over a recorded walk.

    wbc walk --state estimated --out out/walk_est --no-plots --no-replay
    python -m benchmarks.estimator out/walk_est/run.npz [--ticks 600] [--numpy]

The sensor models read the run's true states (as
:func:`wbc.simulation.estimation.replay` does) for ``--ticks`` ticks from
``--start`` (1.0 s: past the settling, into the steps); the readings are
made first, then :meth:`~wbc.control.estimator.StateEstimator.update`
alone is timed tick by tick, twice (the second pass is reported), as
the controller calls it (for a robot without ankle sensors with the
run's planned stance). Prints the median and the 90th percentile in
microseconds, and the compiled core's call alone; ``--numpy``: also the
filter written in NumPy (``tests/estimator_reference.py``, the former
estimator), timed the same way in the same run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    """Command line entry point (see the module)."""
    from wbc.control.estimator import StateEstimator
    from wbc.model.loading import load_robot
    from wbc.simulation.sensors import SensorModel

    p = argparse.ArgumentParser(prog="python -m benchmarks.estimator",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="a walk's run.npz")
    p.add_argument("--ticks", type=int, default=600)
    p.add_argument("--start", type=float, default=1.0,
                   help="first timed tick, in [s] of the run")
    p.add_argument("--numpy", action="store_true",
                   help="also time tests/estimator_reference.py")
    args = p.parse_args(argv)
    if not args.run.is_file():
        print(f"run: expected a walk's run.npz, got {args.run} "
              "(no such file)", file=sys.stderr)
        return 2
    meta = json.loads((args.run.parent / "run.json").read_text())
    robot_name = meta["robot"]
    robot = load_robot(robot_name)
    arr = np.load(args.run)
    t = arr["t"]
    dt = float(t[1] - t[0])
    spec = robot.description.sensors
    sensors = SensorModel(robot, dt, seed=0, spec=spec)
    q, v = arr["q"], arr["v"]
    sensors.reset(q[0], v[0])
    first = int(round(args.start / dt))
    last = min(first + args.ticks, len(t))
    stance = arr["stance"]
    reads, plans = [], []
    for i in range(last):
        r = sensors.read(float(t[i]), q[i], v[i], arr["contact_points"][i],
                         arr["contact_forces"][i])
        if i >= first:
            reads.append(r)
            plans.append(None if r.wrenches is not None else {
                "left": (bool(stance[i, 0]), 0.0),
                "right": (bool(stance[i, 1]), 0.0)})

    def timed(call, kind=StateEstimator) -> np.ndarray:
        est = kind(robot, sensors=spec)
        est.reset(q[first], v[first])
        out = []
        for r, plan in zip(reads, plans):
            t0 = time.perf_counter_ns()
            call(est, r, plan)
            out.append(time.perf_counter_ns() - t0)
        return np.array(out) / 1e3

    def core(est, r, plan):
        stance_, rise = ((True, True), (0.0, 0.0)) if plan is None else (
            (plan["left"][0], plan["right"][0]), (0.0, 0.0))
        est._core.update(r.t_imu, r.gyro, r.accel, r.q_joints, r.v_joints,
                         r.wrenches, plan is not None, stance_, rise,
                         (math.inf, math.inf))

    update = lambda est, r, plan: est.update(r, plan)  # noqa: E731
    runs = [("StateEstimator.update", update, StateEstimator),
            ("the compiled core's call", core, StateEstimator)]
    if args.numpy:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from estimator_reference import NumpyEstimator
        runs.append(("the NumPy filter's update", update, NumpyEstimator))
    for label, call, kind in runs:
        timed(call, kind)
        us = timed(call, kind)
        print(f"{label}: median {np.median(us):.1f} us, p90 "
              f"{np.percentile(us, 90):.1f} us ({len(us)} ticks of "
              f"{robot_name})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
