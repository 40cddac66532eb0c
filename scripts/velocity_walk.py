"""Walk Talos from velocity commands, changed while it walks.

    python scripts/velocity_walk.py                 # the mixed sequence

The same from the command line:

    wbc walk --gait velocity --single-support 0.7 --double-support 0.2 \\
        --command 1:0.25,0,0 --command 5:0.2,0,0.2 --command 9:0,0.08,0 \\
        --command 13:0,0,0 --duration 16

Here the commands come from Python: the follower of the walk's controller
takes a new :class:`~wbc.planning.velocity.VelocityCommand` at any tick
(``controller.follower.set_command``), clipped to the robot's limits, and
replans the footsteps at the next touchdown. Writes run.npz, run.json, the
plots and replay.html to --out.
"""

import argparse

import numpy as np

from wbc.app.config import WalkConfig
from wbc.app.walk import run_walk
from wbc.planning.velocity import VelocityCommand

#: (time in s, vx in m/s, vy in m/s, wz in rad/s), applied from Python.
SEQUENCE = [(1.0, 0.25, 0.0, 0.0), (5.0, 0.2, 0.0, 0.2),
            (9.0, 0.0, 0.08, 0.0), (13.0, 0.0, 0.0, 0.0)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="out/velocity_walk")
    args = parser.parse_args()
    # the first command starts the velocity gait; the others are set from
    # the tick callback below, as a joystick would
    config = WalkConfig(gait="velocity", single_support=0.7,
                        double_support=0.2, duration=16.0,
                        commands=((SEQUENCE[0][0], VelocityCommand(
                            *SEQUENCE[0][1:])),))
    pending = list(SEQUENCE[1:])
    walk_ref = {}

    def on_tick(i: int, arrays: dict) -> None:
        t = arrays["t"][i]
        if pending and t >= pending[0][0]:
            _, vx, vy, wz = pending.pop(0)
            walk_ref["controller"].follower.set_command(
                VelocityCommand(vx, vy, wz))
            print(f"t = {t:5.2f} s: command ({vx}, {vy}, {wz})")

    result = run_walk(config, out_dir=args.out, progress=True,
                      on_tick=on_tick,
                      on_build=lambda w: walk_ref.update(
                          controller=w.controller))
    s = result.summary
    print("fell: " + result.fall_reason if result.fell else "no fall")
    t, com = result.log["t"], result.log["com"]
    for (t0, *cmd), (t1, *_) in zip(SEQUENCE, SEQUENCE[1:]):
        m = (t > t0 + 2.0) & (t < t1)
        v = (com[m][-1] - com[m][0]) / (t[m][-1] - t[m][0])
        print(f"{t0:4.1f}-{t1:4.1f} s: command {cmd}, CoM velocity "
              f"({v[0]:.3f}, {v[1]:.3f}) m/s (world frame)")
    print(f"replans: {s['replans']}, CoM RMS error x/y: "
          f"{s['com_rms_error_x'] * 1e3:.1f} / "
          f"{s['com_rms_error_y'] * 1e3:.1f} mm, min ZMP margin "
          f"{s['zmp_margin_min'] * 1e3:.1f} mm")
    print(f"replay: {result.run_dir / 'replay.html'}")
    assert np.isfinite(com).all()


if __name__ == "__main__":
    main()
