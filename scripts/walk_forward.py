"""Walk straight ahead, then show the recorded walk.

    python scripts/walk_forward.py --steps 4 --step-length 0.2
    python scripts/walk_forward.py --viewer        # live meshcat view

Writes run.npz, run.json, the plots and replay.html (open it in a
browser; it plays offline) to --out.
"""

import argparse

from wbc.app.config import WalkConfig
from wbc.app.live import watch_walk
from wbc.app.walk import run_walk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--step-length", type=float, default=0.2,
                        help="forward length of each step [m]")
    parser.add_argument("--out", default="out/walk_forward")
    parser.add_argument("--viewer", action="store_true",
                        help="show the walk live in meshcat")
    args = parser.parse_args()

    config = WalkConfig(gait="straight", steps=args.steps,
                        step_length=args.step_length)
    if args.viewer:
        result = watch_walk(config, out_dir=args.out, progress=True)
    else:
        result = run_walk(config, out_dir=args.out, progress=True)

    s = result.summary
    print("fell: " + result.fall_reason if result.fell else "no fall")
    print(f"CoM RMS error x/y: {s['com_rms_error_x'] * 1e3:.1f} / "
          f"{s['com_rms_error_y'] * 1e3:.1f} mm")
    print(f"replay: {result.run_dir / 'replay.html'}")


if __name__ == "__main__":
    main()
