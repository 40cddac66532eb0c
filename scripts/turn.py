"""Turn on the spot by a given angle, in small steps.

    python scripts/turn.py --angle 90 --steps 6
"""

import argparse
import math

from wbc.app.config import WalkConfig
from wbc.app.walk import run_walk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--angle", type=float, default=90.0,
                        help="total turn, counter-clockwise [deg]")
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--out", default="out/turn")
    args = parser.parse_args()

    config = WalkConfig(gait="turn", steps=args.steps,
                        turn_angle=math.radians(args.angle))
    result = run_walk(config, out_dir=args.out, progress=True)

    q_final = result.log["q"][-1]
    qx, qy, qz, qw = q_final[3:7]
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy**2 + qz**2))
    print("fell: " + result.fall_reason if result.fell else "no fall")
    print(f"base yaw at the end: {math.degrees(yaw):.1f} deg "
          f"(asked {args.angle:.1f} deg)")
    print(f"plots and replay.html in {result.run_dir}")


if __name__ == "__main__":
    main()
