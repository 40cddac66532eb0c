"""Velocity-command walks of Talos against issue 9's targets.

    python -m benchmarks.velocity [--timing 0.7,0.2] [--out out/velocity]

Each walk starts at rest, follows one command from 0.5 s (or the mixed
sequence), is told to stop, and is judged by walk (a)'s acceptance
criteria (``wbc.app.report.CRITERIA``). The speed reached is measured in
the steady window (2.5 s after the command until it changes): the CoM's
displacement in the robot's heading frame per second, and the base yaw
rate. Prints a markdown table (and writes it with ``--out``).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from wbc.app.config import WalkConfig
from wbc.app.report import missed_criteria
from wbc.app.walk import run_walk
from wbc.planning.velocity import VelocityCommand

C = VelocityCommand
#: name -> [(t, command)], the last one the stop; the steady window is
#: from 2.5 s after the first command to the next.
WALKS = {
    "forward 0.35 m/s": [(0.5, C(0.35, 0, 0)), (8.5, C())],
    "backward 0.15 m/s": [(0.5, C(-0.15, 0, 0)), (8.5, C())],
    "sideways 0.1 m/s": [(0.5, C(0, 0.1, 0)), (8.5, C())],
    "turning 0.3 rad/s": [(0.5, C(0, 0, 0.3)), (8.5, C())],
    "mixed": [(0.5, C(0.25, 0, 0)), (4.5, C(0.2, 0, 0.2)),
              (8.5, C(0, -0.08, 0)), (12.5, C(-0.1, 0, 0)), (15.5, C())],
}


def _yaw(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
    return np.unwrap(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def measure(name: str, timing: tuple[float, float]) -> dict:
    """Run one walk of :data:`WALKS`; its figures."""
    commands = WALKS[name]
    duration = commands[-1][0] + 3.0
    res = run_walk(WalkConfig(gait="velocity", single_support=timing[0],
                              double_support=timing[1], duration=duration,
                              commands=tuple(commands)),
                   None, plots=False, replay=False)
    t, com, q = res.log["t"], res.log["com"], res.log["q"]
    yaw = _yaw(q)
    windows = []
    for (t0, cmd), (t1, _) in zip(commands, commands[1:]):
        m = (t > t0 + 2.5) & (t < t1)
        if m.sum() < 100:
            continue
        d = com[m][-1, :2] - com[m][0, :2]
        h = yaw[m][0]
        c, s = math.cos(h), math.sin(h)
        dt = t[m][-1] - t[m][0]
        windows.append((cmd, (c * d[0] + s * d[1]) / dt,
                        (-s * d[0] + c * d[1]) / dt,
                        (yaw[m][-1] - yaw[m][0]) / dt))
    return {"name": name, "fell": res.fell, "reason": res.fall_reason,
            "windows": windows, "missed": missed_criteria(res),
            "summary": res.summary}


def table(rows: list[dict], timing: tuple[float, float]) -> str:
    """Markdown table of :func:`measure` results."""
    out = [f"Talos, {timing[0]} s single / {timing[1]} s double support "
           "(`python -m benchmarks.velocity`):", "",
           "| walk | command (vx, vy, wz) | reached (vx, vy, wz) | "
           "COM RMS x / y [mm] | min ZMP margin [mm] | peak torque | "
           "criteria missed |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        s = r["summary"]
        first = True
        for cmd, vx, vy, wz in r["windows"] or [(None, 0, 0, 0)]:
            asked = "-" if cmd is None else \
                f"({cmd.vx:.2f}, {cmd.vy:.2f}, {cmd.wz:.2f})"
            got = "-" if cmd is None else f"({vx:.3f}, {vy:.3f}, {wz:.3f})"
            tail = (f"{s.get('com_rms_error_x', math.nan) * 1e3:.1f} / "
                    f"{s.get('com_rms_error_y', math.nan) * 1e3:.1f} | "
                    f"{s.get('zmp_margin_min', math.nan) * 1e3:.1f} | "
                    f"{s.get('tau_over_limit_max', math.nan):.2f} | "
                    + (", ".join(r["missed"]) or "none")
                    + (f" ({r['reason']})" if r["fell"] else "")) \
                if first else " | | |"
            out.append(f"| {r['name'] if first else ''} | {asked} | {got} "
                       f"| {tail} |")
            first = False
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the walks; print (and write) the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--timing", default="0.7,0.2",
                        help="single,double support in s")
    parser.add_argument("--walks", default=",".join(WALKS),
                        help="comma-separated names of WALKS")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    timing = tuple(float(x) for x in args.timing.split(","))
    rows = [measure(n, timing) for n in args.walks.split(",")]
    text = table(rows, timing)
    print(text)
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "velocity.md").write_text(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
