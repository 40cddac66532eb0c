"""The walking-speed envelope of a robot in velocity mode.

    python scripts/speed_envelope.py --robot talos_reduced
    python scripts/speed_envelope.py --robot g1 --axes forward,lateral
    python scripts/speed_envelope.py --plant mujoco --axes forward
    python scripts/speed_envelope.py --robot g1 --axes turning \
        --fractions 0.4,0.3,0.2

For each axis (forward, backward, lateral to the left, turning left) the
walk of issue 20 at a speed: the command from t = 0 s, a zero command at
10 s, 14 s simulated (``wbc walk --gait velocity --command 0:V,0,0
--command 10:0,0,0 --duration 14``). Speeds are tried from the velocity
limit at the fastest timing of the robot's cadence rule
(:class:`~wbc.planning.velocity.Cadence`,
:meth:`~wbc.planning.velocity.VelocityLimits.at_period`) down in steps of
10 % of it (``--fractions``); the first that walks with the criteria of
docs/walking.md (``missed_criteria``) and no limit warning
(``limit_warnings``) is the axis's figure. Prints one markdown row per
walk tried and a summary.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pinocchio as pin

from wbc.app.config import WalkConfig
from wbc.app.report import limit_warnings, missed_criteria
from wbc.app.walk import run_walk
from wbc.model.loading import load_robot
from wbc.planning.gaits import default_timing
from wbc.planning.velocity import Cadence, VelocityCommand, VelocityLimits

AXES = {"forward": (1, 0, 0), "backward": (-1, 0, 0), "lateral": (0, 1, 0),
        "turning": (0, 0, 1)}
START, STOP, DURATION = 0.0, 10.0, 14.0


def yaw(q: np.ndarray) -> float:
    """Heading of the base quaternion (x, y, z, w) of ``q``, in [rad]."""
    R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    return math.atan2(R[1, 0], R[0, 0])


def achieved(result, axis: str) -> float:
    """Mean speed along the axis from 2 s to the stop, [m/s] or [rad/s]."""
    t, com, q = result.log["t"], result.log["com"], result.log["q"]
    k0, k1 = np.searchsorted(t, [2.0, STOP])
    span = t[k1] - t[k0]
    if axis == "turning":
        turn = np.unwrap([yaw(q[k]) for k in range(k0, k1 + 1, 10)])
        return float((turn[-1] - turn[0]) / span)
    i = 1 if axis == "lateral" else 0
    return float(abs(com[k1, i] - com[k0, i]) / span)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="talos_reduced")
    parser.add_argument("--plant", default="pinocchio")
    parser.add_argument("--axes", default=",".join(AXES))
    parser.add_argument("--fractions", default="1,0.9,0.8,0.7,0.6,0.5",
                        help="fractions of the limit tried, in this order")
    args = parser.parse_args()
    robot = load_robot(args.robot)
    ss, ds = default_timing(robot)
    cad = Cadence.for_robot(robot)
    fastest = VelocityLimits.for_robot(robot, ss, ds).at_period(
        cad.min_single_support + cad.min_double_support)
    tops = {"forward": fastest.forward, "backward": fastest.backward,
            "lateral": fastest.lateral, "turning": fastest.yaw_rate}
    print("| robot | plant | axis | command | timing [s] | mean achieved | "
          "ZMP margin min [mm] | peak torque / limit | criteria missed |")
    print("|---|---|---|---|---|---|---|---|---|")
    found = {}
    for axis in args.axes.split(","):
        top = tops[axis]
        for fraction in map(float, args.fractions.split(",")):
            speed = math.floor(top * fraction * 1000) / 1000
            command = VelocityCommand(*(speed * c for c in AXES[axis]))
            config = WalkConfig(robot=args.robot, gait="velocity",
                                duration=DURATION, plant=args.plant,
                                commands=((START, command),
                                          (STOP, VelocityCommand())))
            res = run_walk(config, plots=False, replay=False)
            missed = missed_criteria(res) + limit_warnings(res, args.robot)
            s = res.summary
            timing = cad.timing(command, fastest.at_period(ss + ds))
            mean = achieved(res, axis) if not res.fell else float("nan")
            print(f"| {args.robot} | {args.plant} | {axis} | "
                  f"{command.vx:g},{command.vy:g},{command.wz:g} | "
                  f"{timing[0]:g} + {timing[1]:g} | {mean:.3f} | "
                  f"{s['zmp_margin_min'] * 1e3:.1f} | "
                  f"{s['tau_over_limit_max']:.3f} | "
                  f"{'; '.join(missed) or 'none'} |", flush=True)
            if not missed:
                found[axis] = (speed, mean)
                break
    for axis, (speed, mean) in found.items():
        print(f"{args.robot} {args.plant} {axis}: {speed:g} "
              f"(achieved {mean:.3f})")


if __name__ == "__main__":
    main()
