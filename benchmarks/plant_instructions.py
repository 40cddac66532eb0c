"""Instruction counts of the Pinocchio plant's step per part (callgrind).

Run under callgrind; the script dumps the counts after each phase
(``callgrind_control -d``), every phase running over the same recorded
states of a walk (every ``EVERY``-th tick of ``RUN/run.npz``):

    valgrind --tool=callgrind --callgrind-out-file=cg.%p \\
        python -m benchmarks.plant_instructions RUN [EVERY]
    callgrind_annotate --inclusive=yes cg.<pid>.<n>   # a phase's functions

then ``python -m benchmarks.plant_instructions --read cg.<pid>`` prints
the instructions per step of each part: the step minus the reset it
starts from, and each dynamics call of the step (``computeMinverse``,
``nonLinearEffects``, ``computeJointJacobians``, and the kinematics the
step ends with, ``_update_kinematics``). Counts, unlike timings, do not
move with the machine's load. MuJoCo is not measured: valgrind 3.19 stops
at an AVX instruction of MuJoCo's collision detection.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Callable

import numpy as np


def _dump(tag: str) -> None:
    subprocess.run(["callgrind_control", "-d", tag, str(os.getpid())],
                   capture_output=True, check=False)


def run(run_npz: Path, every: int) -> None:
    """The phases, each dumped (run under callgrind)."""
    import pinocchio as pin

    from wbc.model.robot import load_robot
    from wbc.simulation.plant import ContactPlant

    log = np.load(run_npz)
    plant = ContactPlant(load_robot("talos_reduced"))
    model, data = plant.model, plant._data
    ticks = range(1, len(log["t"]), every)
    q, v, tau = log["q"], log["v"], log["tau"]

    def reset(i: int) -> None:
        plant.reset(q[i], v[i])

    def after_reset(part: Callable[[int], object]) -> Callable[[int], None]:
        def phase(i: int) -> None:
            reset(i)
            part(i)
        return phase

    phases: dict[str, Callable[[int], object]] = {
        "empty": lambda i: None,
        "reset": reset,
        "step": after_reset(lambda i: plant.step(tau[i])),
        "minverse": after_reset(
            lambda i: pin.computeMinverse(model, data, q[i])),
        "nle": after_reset(
            lambda i: pin.nonLinearEffects(model, data, q[i], v[i])),
        "jacobians": after_reset(
            lambda i: pin.computeJointJacobians(model, data, q[i])),
        "update_kinematics": after_reset(
            lambda i: plant._update_kinematics(q[i])),
    }
    for phase in phases.values():  # warm: the active sets built
        for i in list(ticks)[:3]:
            phase(i)
    _dump("setup")
    for name, phase in phases.items():
        for i in ticks:
            phase(i)
        _dump(f"{name} {len(ticks)}")


def read(prefix: str) -> None:
    """Instructions per step of each part from the dumps ``prefix.*``."""
    counts, n = {}, 1
    for f in sorted(Path().glob(f"{prefix}.*")):
        text = f.read_text(errors="replace")
        desc = [x for x in text.splitlines() if x.startswith("desc: Trigger")]
        total = [x for x in text.splitlines() if x.startswith("summary:")]
        if desc and total and "dump" in desc[0]:
            name, *rest = desc[0].split("dump ", 1)[1].split()
            counts[name] = int(total[0].split()[1])
            n = int(rest[0]) if rest else n
    base = counts["reset"]
    step = (counts["step"] - base) / n
    print(f"{n} states; instructions per step [k]: step {step / 1e3:.0f}")
    for part in ("minverse", "nle", "jacobians", "update_kinematics"):
        own = (counts[part] - base) / n
        print(f"  {part}: {own / 1e3:.0f} ({100 * own / step:.0f} % of "
              f"the step)")


if __name__ == "__main__":
    if sys.argv[1] == "--read":
        read(sys.argv[2])
    else:
        run(Path(sys.argv[1]) / "run.npz",
            int(sys.argv[2]) if len(sys.argv) > 2 else 40)
