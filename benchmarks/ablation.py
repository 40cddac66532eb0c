"""Ablation of the push-recovery settings of the controller (issue 20).

    python -m benchmarks.ablation [--plant pinocchio|mujoco] [--doc FILE]

Each key push (0.05 s on the torso, ``torso_2_link``, as in IHMC's quick
push recovery test; the impulse is the velocity change times the robot's
mass) is tried with the defaults, with the one setting that is on by
default switched off, and with each setting that is off by default
switched on: rows are configurations, columns pushes, cells ``survived``
or ``fell`` with the largest base tilt from the push on. The walking
pushes are in walk (a) (10 steps of 0.25 m, 0.8 s swing, 0.3 s double
support) during step 3, the right foot swinging: "inward"
is toward the stance (left) foot, +y; the standing pushes hit Talos
standing (the campaigns' standing plan, pushed at 1 s).

A trial is judged like a campaign trial (``wbc.app.campaign.trial``): no
fall detected until 3 s after the push, and there a base tilt under
15 deg and a base height of at least 80 % of its start. Prints a
markdown table; ``--doc`` puts it in that file between the ablation
markers (both engines' tables are kept, one per ``--plant``).
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.app.cli import run_guarded
from wbc.app.config import Push, WalkConfig
from wbc.app.outputs import claim_doc
from wbc.app.walk import build_walk
from wbc.geometry import tilt_of_quaternion
from wbc.model.robot import RobotModel, load_robot
from wbc.planning import gaits
from wbc.simulation.survival import SurvivalRule

ROBOT = "talos_reduced"
FRAME = "torso_2_link"
DURATION = 0.05
#: Survival: judged this long after the push, in [s].
HORIZON = 3.0

#: Step 3 of walk (a): the right foot swings from 3.2 to 4.0 s, then
#: double support to 4.3 s. Directions in world degrees (0 = forward).
SWING = (3.2, 4.0)
TRANSFER = (4.0, 4.3)
DIRECTIONS = {"forward": 0.0, "backward": 180.0, "inward": 90.0,
              "outward": 270.0}


@dataclass(frozen=True)
class Case:
    """One push: velocity change [m/s], direction name, phase."""

    dv: float
    direction: str
    phase: str  # "standing", "swing 20 %", "swing 50 %", ... "transfer"

    @property
    def label(self) -> str:
        """Column header."""
        return f"{self.dv:g} m/s {self.direction}, {self.phase}"

    def start(self) -> float:
        """Push start, in [s]: the push is centred on its phase (like
        the campaigns' mid single support push)."""
        if self.phase == "standing":
            return 1.0
        if self.phase == "transfer":
            return 0.5 * sum(TRANSFER) - 0.5 * DURATION
        frac = float(self.phase.split()[1]) / 100.0
        return SWING[0] + frac * (SWING[1] - SWING[0]) - 0.5 * DURATION


CASES = (
    Case(0.6, "backward", "standing"),
    Case(0.6, "forward", "standing"),
    Case(0.6, "backward", "swing 50 %"),
    Case(0.4, "outward", "swing 50 %"),
    Case(0.3, "inward", "swing 80 %"),
    Case(0.3, "inward", "swing 50 %"),
    Case(0.3, "inward", "swing 20 %"),
    Case(0.6, "forward", "swing 20 %"),
    Case(0.3, "inward", "transfer"),
    Case(0.2, "backward", "swing 50 %"),
    Case(0.6, "outward", "standing"),
    Case(0.5, "forward", "standing"),
)

#: name -> [controller] overrides over the defaults.
CONFIGS: dict[str, dict[str, Any]] = {
    "defaults": {},
    "without angular-momentum recovery": {
        "angular_momentum": {"enabled": False}},
    "without the orientation recovery": {
        "orientation_recovery": {"weight": 0.0}},
    "without the adaptation's timing lag": {
        "step_adaptation": {"timing_lag": False}},
    "without the recovery reach": {
        "step_adaptation": {"recovery_reach": False}},
    "without the generator bound": {"generator_bound": False},
    "without the measured growth": {
        "step_adaptation": {"measured_growth": False}},
    "defaults + recovery-step speed-up": {
        "step_adaptation": {"recovery_speed_up": True}},
    "defaults + generator anti-windup": {"generator_anti_windup": True},
}


@functools.lru_cache(maxsize=1)
def _robot() -> RobotModel:
    return load_robot(ROBOT)


def _tilt_deg(q: np.ndarray) -> np.ndarray:
    """Base tilt of each configuration of ``q`` (N, nq), in [deg]."""
    return np.degrees(tilt_of_quaternion(q[:, 3:7]))


def trial(case: Case, controller: dict[str, Any], plant: str
          ) -> dict[str, Any]:
    """Run one push; its outcome, largest tilt [deg] and wall time [s]."""
    robot = _robot()
    mass = pin.computeTotalMass(robot.model)
    t0 = case.start()
    push = Push(t=t0, impulse=case.dv * mass,
                direction_deg=DIRECTIONS[case.direction], duration=DURATION,
                frame=FRAME)
    if case.phase == "standing":
        # the campaigns' standing plan: 6 s of double support first
        plan = gaits.in_place_plan(robot, duration=6.0 + 2 * 1.1 + 1.0,
                                   timing=gaits.Timing(0.8, 0.3, 6.0))
        config = WalkConfig(robot=ROBOT, plan=plan, pushes=(push,),
                            controller=controller, plant=plant,
                            state="true")
    else:
        config = WalkConfig(robot=ROBOT, gait="straight", steps=10,
                            step_length=0.25, pushes=(push,),
                            controller=controller, plant=plant,
                            state="true")
    walk = build_walk(config)
    rec = walk.recorder()
    wall = time.perf_counter()
    # judged HORIZON after the push, before the plan's end (refused
    # otherwise: a walk is never lengthened after it is built)
    _, reason = walk.simulate(recorder=rec,
                              until=t0 + DURATION + HORIZON)
    wall = time.perf_counter() - wall
    log = rec.trimmed()
    t, q = log["t"], log["q"]
    tilt = _tilt_deg(q)
    after = t >= t0
    out = {"max_tilt": float(tilt[after].max()), "wall": wall,
           "adaptations": walk.controller.statistics().step_adaptations,
           "impulse": case.dv * mass}
    verdict = SurvivalRule().judge(log, reason)
    out.update(survived=verdict.survived, reason=verdict.reason)
    return out


def table(results: dict[tuple[str, Case], dict[str, Any]], plant: str
          ) -> str:
    """Markdown table of the results."""
    lines = [f"Engine: {plant}. Cell: outcome, largest base tilt from the "
             "push on.", "",
             "| configuration | " + " | ".join(c.label for c in CASES)
             + " |", "|---" * (len(CASES) + 1) + "|"]
    names = [n for n in CONFIGS if any(k[0] == n for k in results)]
    for name in names:
        cells = []
        for case in CASES:
            r = results.get((name, case))
            if r is None:
                cells.append("-")
                continue
            word = "survived" if r["survived"] else "**fell**"
            cells.append(f"{word}, {r['max_tilt']:.0f} deg")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    survived = {n: sum(bool(results.get((n, c), {}).get("survived"))
                       for c in CASES) for n in names}
    lines += ["", "Survived per configuration: " + ", ".join(
        f"{n} {k}/{len(CASES)}" for n, k in survived.items()) + "."]
    return "\n".join(lines)


START, END = "<!-- ablation:{}:start -->", "<!-- ablation:{}:end -->"


def command(doc: Path, plant: str, configs: str) -> str:
    """The command that writes ``plant``'s table into ``doc``."""
    return ("python -m benchmarks.ablation --plant " + plant
            + (f" --configs {configs}" if configs else "")
            + f" --doc {doc.as_posix()}")


def write_doc(doc: Path, text: str, plant: str, configs: str = "") -> None:
    """Put ``text`` in ``doc`` between the markers of ``plant``, under
    the command that wrote it."""
    start, end = START.format(plant), END.format(plant)
    old = doc.read_text() if doc.is_file() else ""
    block = (f"{start}\n*Written by `{command(doc, plant, configs)}`.*"
             f"\n\n{text}\n{end}")
    if start in old and end in old:
        new = old[:old.index(start)] + block + old[old.index(end)
                                                   + len(end):]
    else:
        new = old.rstrip() + "\n\n" + block + "\n"
    doc.write_text(new)


def main(argv: list[str] | None = None) -> int:
    """Run the ablation; print (and write) its table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plant", default="pinocchio",
                    choices=("pinocchio", "mujoco"))
    ap.add_argument("--doc", type=Path, default=None)
    ap.add_argument("--configs", default="",
                    help="configuration numbers, comma-separated, from 1 "
                    "(default: all)")
    args = ap.parse_args(argv)
    return run_guarded("ablation", lambda: _main(args))


def _main(args: argparse.Namespace) -> int:
    if args.doc is not None:  # before anything runs
        claim_doc(args.doc, (START.split("{")[0],),
                  "python -m benchmarks.ablation")
    names = list(CONFIGS)
    if args.configs:
        names = [names[int(k) - 1] for k in args.configs.split(",")]
    results: dict[tuple[str, Case], dict[str, Any]] = {}
    for name in names:
        for case in CASES:
            r = trial(case, CONFIGS[name], args.plant)
            results[(name, case)] = r
            print(f"{name} | {case.label} | "
                  f"{'survived' if r['survived'] else 'fell'} "
                  f"{r['max_tilt']:.1f} deg {r['reason']} "
                  f"({r['adaptations']} adaptations, {r['wall']:.0f} s)",
                  file=sys.stderr, flush=True)
    text = table(results, args.plant)
    print(text)
    if args.doc is not None:
        write_doc(args.doc, text, args.plant, args.configs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
