"""Walk the paper's periodic gait and plot ZMP and CoM as its Figs. 7-8.

    python scripts/paper_gait.py --steps 6

The plot zmp_com.png in --out shows x(t) and y(t) of the reference and
measured ZMP and of the reference and real CoM.
"""

import argparse

from wbc.app.config import WalkConfig
from wbc.app.walk import run_walk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--step-length", type=float, default=0.2,
                        help="forward length of each step [m]")
    parser.add_argument("--out", default="out/paper_gait")
    args = parser.parse_args()

    config = WalkConfig(gait="paper", steps=args.steps,
                        step_length=args.step_length)
    result = run_walk(config, out_dir=args.out, progress=True)

    s = result.summary
    print("fell: " + result.fall_reason if result.fell else "no fall")
    print(f"ZMP RMS distance to its reference: "
          f"{s['zmp_rms_distance'] * 1e3:.1f} mm")
    print(f"figure: {result.run_dir / 'zmp_com.png'}")


if __name__ == "__main__":
    main()
