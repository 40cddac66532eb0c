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

from wbc.app.cli import run_guarded
from wbc.app.config import WalkConfig
from wbc.app.outputs import claim_doc, claim_output
from wbc.app.report import missed_criteria
from wbc.app.walk import run_walk
from wbc.model.robot import load_robot
from wbc.planning.velocity import VelocityCommand

C = VelocityCommand
#: name -> [(t, command)], the last one the stop; the steady window is
#: the whole gait cycles (two steps) ending at the next command, starting
#: at least 2 s after this one.
WALKS = {
    "forward 0.35 m/s": [(0.5, C(0.35, 0, 0)), (9.7, C())],
    "backward 0.15 m/s": [(0.5, C(-0.15, 0, 0)), (9.7, C())],
    "sideways 0.1 m/s": [(0.5, C(0, 0.1, 0)), (9.7, C())],
    "turning 0.3 rad/s": [(0.5, C(0, 0, 0.3)), (9.7, C())],
    "mixed": [(0.5, C(0.25, 0, 0)), (6.1, C(0.2, 0, 0.2)),
              (11.7, C(0, -0.08, 0)), (17.3, C(-0.1, 0, 0)), (22.9, C())],
}


def _yaw(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
    return np.unwrap(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def measure(name: str, timing: tuple[float, float]) -> dict:
    """Run one walk of :data:`WALKS`; its figures."""
    commands = WALKS[name]
    duration = commands[-1][0] + 3.0
    config = WalkConfig(gait="velocity", single_support=timing[0],
                        double_support=timing[1], duration=duration,
                        commands=tuple(commands), state="true")
    res = run_walk(config, None, plots=False, replay=False)
    t, com, q = res.log["t"], res.log["com"], res.log["q"]
    yaw = _yaw(q)
    windows = []
    cycle = 2.0 * (timing[0] + timing[1])
    for (t0, cmd), (t1, _) in zip(commands, commands[1:]):
        k = math.floor((t1 - t0 - 2.0) / cycle)
        if k < 1:
            continue
        m = (t >= t1 - k * cycle) & (t < t1)
        d = com[m][-1, :2] - com[m][0, :2]
        h = 0.5 * (yaw[m][0] + yaw[m][-1])  # the chord's mean heading
        c, s = math.cos(h), math.sin(h)
        dt = t[m][-1] - t[m][0]
        windows.append((cmd, (c * d[0] + s * d[1]) / dt,
                        (-s * d[0] + c * d[1]) / dt,
                        (yaw[m][-1] - yaw[m][0]) / dt))
    ratio = np.abs(res.log["tau"]) / np.maximum(res.log["tau_max"], 1e-9)
    names = list(load_robot(config.robot).model.names)[2:]
    peak = names[int(np.argmax(ratio.max(axis=0)))]
    return {"name": name, "fell": res.fell, "reason": res.fall_reason,
            "windows": windows, "missed": missed_criteria(res),
            "summary": res.summary, "peak_joint": peak}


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
                    f"{s.get('tau_over_limit_max', math.nan):.2f} "
                    f"({r['peak_joint']}) | "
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
    parser.add_argument("--doc", default=None,
                        help="write the table as the velocity section of "
                        "this Markdown file (docs/robustness.md)")
    args = parser.parse_args(argv)
    return run_guarded("velocity", lambda: _main(args))


def _main(args: argparse.Namespace) -> int:
    from wbc.app.campaign.report import GENERATED_MARKER, KEPT_MARKER

    # the outputs claimed before anything runs
    out = claim_output(args.out, "velocity") if args.out else None
    if args.doc:
        claim_doc(args.doc, (START, KEPT_MARKER, GENERATED_MARKER),
                  "python -m benchmarks.velocity")
    single, double = (float(x) for x in args.timing.split(","))
    timing = (single, double)
    rows = [measure(n, timing) for n in args.walks.split(",")]
    text = table(rows, timing)
    print(text)
    if out is not None:
        with out.open() as folder:
            (folder / "velocity.md").write_text(text)
    if args.doc:
        write_section(Path(args.doc), text, timing)
    return 0


START, END = "<!-- velocity:start -->", "<!-- velocity:end -->"


def write_section(doc: Path, text: str, timing: tuple[float, float]) -> None:
    """Put the table in ``doc`` between the velocity markers, after the
    campaign report's kept-sections marker (which it keeps)."""
    from wbc.app.campaign.report import KEPT_MARKER

    command = ("python -m benchmarks.velocity --timing "
               f"{timing[0]},{timing[1]} --doc {doc.as_posix()}")
    block = "\n".join([
        START, "## Velocity commands", "",
        f"*Written by `{command}` (real walks in the contact plant; "
        "criteria: walk (a)'s).*", "",
        "Each walk starts at rest, follows its command from 0.5 s (clipped "
        "to the robot's limits, `VelocityLimits.for_robot`), then a zero "
        "command brings it to rest. *Reached* is the CoM displacement "
        "(chord) in the base's mean heading frame per second and the base "
        "yaw rate, over whole gait cycles of the steady part of each "
        "command (on a turn the chord is shorter than the arc: "
        "sin(a/2)/(a/2) of it for a turn a in the window).", "",
        text.rstrip(), END])
    old = doc.read_text() if doc.is_file() else ""
    if START in old and END in old:
        new = old[:old.index(START)] + block + old[old.index(END)
                                                   + len(END):]
    else:
        if KEPT_MARKER not in old:
            old = old.rstrip() + "\n\n" + KEPT_MARKER + "\n"
        new = old.rstrip() + "\n\n" + block + "\n"
    doc.write_text(new)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
