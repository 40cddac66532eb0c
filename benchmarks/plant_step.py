"""The plant step of both engines, measured.

Default: ContactPlant.step on Talos, 4 vs 8 points per foot, armature.
Runs Talos standing 2 s in its reference posture under a joint PD plus
static torques (as tests/test_plant.py), then 0.3 s on the right foot with
the left one lifted. Reports plant step time (median, p99), ADMM
iterations, contact-force sum error, friction-cone violation, penetration
and the largest joint velocity (chatter).

``--parts RUN [RUN_MUJOCO]``: the step of each engine per part on the
recorded states of a walk (``RUN/run.npz``, e.g. of ``wbc walk --out
RUN``; MuJoCo's from ``RUN_MUJOCO`` when given, e.g. of ``wbc walk
--plant mujoco``): every
``--every``-th tick's ``(q, v, tau)`` is loaded into each plant and stepped,
each state ``--reps`` times (its fastest time kept, so that another job
preempting one step does not count), medians over the states. Parts: for
MuJoCo ``mj_step`` alone and the readout after it (``_read_contacts``: the
contacts, and in a tree with the compiled readout the ZMP and the state;
the rest of the step is the torques' check and the output); for Pinocchio
its dynamics calls (``computeMinverse``, ``nonLinearEffects``,
``computeJointJacobians``) on the same state (the rest is the ADMM contact
solve and NumPy). ``--base-tree DIR`` measures a checkout ``DIR`` (e.g.
of main: ``M``) in alternating rounds with this one, each in its own process,
and gives the ratios (this / base) of the same round.

Timings move +-25 % between runs on shared machines: compare only within
one run.

    python -m benchmarks.plant_step [--armature 0 0.05 0.1] [--points 4 8]
    python -m benchmarks.plant_step --parts out/a out/mj_a [--base-tree M]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from benchmarks.standing_pd import StandingPd
from wbc.model.robot import load_robot
from wbc.simulation.plant import ContactPlant


def single_support_state(robot, model):
    q, v = robot.reference_state()
    q[9] -= 0.15
    q[10] += 0.30
    q[11] -= 0.15
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    q[2] -= data.oMf[robot.sole_frame_ids["right"]].translation[2]
    return q, v


def run(robot, plant, q, v, sides, n_steps, settle):
    plant.reset(q, v)
    ctrl = StandingPd(robot, plant.model, q, sides=sides)
    weight = robot.mass * 9.81
    times, iters, fsum, cone, pen, vmax = [], [], [], [], [], []
    for k in range(n_steps):
        tau = ctrl(plant.q, plant.v)
        t0 = time.perf_counter()
        out = plant.step(tau)
        times.append(time.perf_counter() - t0)
        iters.append(plant.admm_iterations)
        f = out.contact_forces
        cone.append(np.max(np.linalg.norm(f[:, :2], axis=1)
                           - plant.mu * f[:, 2]))
        pen.append(-min(0.0, out.contact_points[:, 2].min()))
        vmax.append(np.abs(out.v[6:]).max())
        if k >= settle:
            fsum.append(abs(f[:, 2].sum() / weight - 1.0))
    us = 1e6 * np.array(times)
    return dict(
        median_us=np.median(us), p99_us=np.percentile(us, 99),
        iters_median=np.median(iters), iters_max=max(iters),
        unconverged=plant.unconverged_steps,
        fsum_err=max(fsum) if fsum else float("nan"),
        cone_err=max(cone), penetration_mm=1e3 * max(pen),
        late_penetration_mm=1e3 * max(pen[settle:]),
        vmax_late=max(vmax[settle:]))


#: Runs in a subprocess with the measured tree on PYTHONPATH (argv: the
#: run.npz of the Pinocchio plant's states, that of MuJoCo's, every,
#: reps); prints the medians per part in [s] as JSON.
#: Reads only what main's plants already have (``_read_contacts``,
#: ``_tau_max``, ``_model``, ``_data``).
_PARTS = r"""
import json, sys, time
import numpy as np
import mujoco
import pinocchio as pin
from wbc.model.robot import load_robot
from wbc.simulation.mujoco_plant import MujocoPlant
from wbc.simulation.plant import ContactPlant
perf = time.perf_counter
log, log_mj = np.load(sys.argv[1]), np.load(sys.argv[2])
every, reps = int(sys.argv[3]), int(sys.argv[4])
robot = load_robot("talos_reduced")
mj, pc = MujocoPlant(robot), ContactPlant(robot)
m, d = mj.mj_model, mj.mj_data
model, data = pc._model, pc._data
best = {}
def keep(part, seconds):
    best[part] = min(best.get(part, seconds), seconds)
out = {}
n = min(len(log["t"]), len(log_mj["t"]))
for i in range(1, n, every):
    q, v, tau = log["q"][i], log["v"][i], log["tau"][i]
    qm, vm, taum = log_mj["q"][i], log_mj["v"][i], log_mj["tau"][i]
    ctrl = np.clip(taum, -mj._tau_max, mj._tau_max)
    best.clear()
    for _ in range(reps):
        mj.reset(qm, vm)
        t0 = perf(); mj.step(taum); keep("mujoco_step", perf() - t0)
        mj.reset(qm, vm); d.ctrl[:] = ctrl
        t0 = perf(); mujoco.mj_step(m, d); t1 = perf()
        mj._read_contacts(); t2 = perf()
        keep("mujoco_mj_step", t1 - t0); keep("mujoco_extraction", t2 - t1)
        pc.reset(q, v)
        t0 = perf(); pc.step(tau); keep("pinocchio_step", perf() - t0)
        pc.reset(q, v)
        t0 = perf(); pin.computeMinverse(model, data, q); t1 = perf()
        pin.nonLinearEffects(model, data, q, v); t2 = perf()
        pin.computeJointJacobians(model, data, q); t3 = perf()
        keep("pinocchio_minverse", t1 - t0); keep("pinocchio_nle", t2 - t1)
        keep("pinocchio_jacobians", t3 - t2)
    for part, seconds in best.items():
        out.setdefault(part, []).append(seconds)
print(json.dumps({k: float(np.median(x)) for k, x in out.items()}
                 | {"states": len(out["mujoco_step"])}))
"""


def measure_parts(tree: Path, runs: list[Path], every: int, reps: int
                  ) -> dict:
    """The per-part medians of the tree ``tree`` (its own process)."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    done = subprocess.run(
        [sys.executable, "-c", _PARTS, *map(str, runs), str(every),
         str(reps)],
        capture_output=True, text=True, env=env, cwd=tempfile.gettempdir())
    if done.returncode:
        raise SystemExit(f"measuring {tree} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


#: The rows of the per-part table: (label, key or (key, minus key)).
_ROWS = [
    ("MuJoCo plant step", "mujoco_step"),
    ("`mj_step` alone", "mujoco_mj_step"),
    ("readout after `mj_step` (`_read_contacts`)", "mujoco_extraction"),
    ("MuJoCo step - `mj_step`", ("mujoco_step", "mujoco_mj_step")),
    ("Pinocchio plant step", "pinocchio_step"),
    ("`computeMinverse`", "pinocchio_minverse"),
    ("`nonLinearEffects`", "pinocchio_nle"),
    ("`computeJointJacobians`", "pinocchio_jacobians"),
    ("Pinocchio step - these three (ADMM solve, NumPy)",
     ("pinocchio_step", "pinocchio_minverse", "pinocchio_nle",
      "pinocchio_jacobians")),
]


def _value(res: dict, key) -> float:
    if isinstance(key, str):
        return res[key]
    return res[key[0]] - sum(res[k] for k in key[1:])


def parts_table(this: list[dict], base: list[dict] | None) -> str:
    """Markdown: medians over the rounds per part, ratios per round."""
    def med(rounds: list[dict], key) -> float:
        return float(np.median([_value(r, key) for r in rounds]))

    head = "| part [us] | this |"
    rule = "|---|---|"
    if base:
        head += " base | this / base (median of the rounds' ratios) |"
        rule += "---|---|"
    lines = [head, rule]
    for label, key in _ROWS:
        row = f"| {label} | {1e6 * med(this, key):.1f} |"
        if base:
            ratios = [_value(a, key) / _value(b, key)
                      for a, b in zip(this, base)]
            row += (f" {1e6 * med(base, key):.1f} |"
                    f" {float(np.median(ratios)):.2f} |")
        lines.append(row)
    return "\n".join(lines)


def main_parts(args: argparse.Namespace) -> None:
    folders = (args.parts * 2)[:2]  # Pinocchio's states, MuJoCo's
    runs = [Path(f) / "run.npz" for f in folders]
    for run in runs:
        if not run.is_file():
            raise SystemExit(f"--parts: no run.npz in {run.parent} (make "
                             f"one with `wbc walk --out {run.parent}`)")
    root = Path(__file__).resolve().parents[1]
    this, base = [], []
    for r in range(args.rounds):
        print(f"round {r + 1}/{args.rounds} ...", file=sys.stderr)
        this.append(measure_parts(root, runs, args.every, args.reps))
        if args.base_tree:
            base.append(measure_parts(Path(args.base_tree), runs,
                                      args.every, args.reps))
    print(f"{this[0]['states']} states of each of "
          f"{', '.join(map(str, runs))}, {args.reps} "
          f"repetitions each (fastest kept), {args.rounds} rounds; load "
          f"average {os.getloadavg()[0]:.1f} at the end\n")
    print(parts_table(this, base or None))


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--armature", type=float, nargs="+",
                        default=[0.0, 0.05, 0.1])
    parser.add_argument("--points", type=int, nargs="+", default=[4, 8])
    parser.add_argument("--parts", metavar="RUN", nargs="+",
                        help="a walk's run folder (a second one: the "
                        "MuJoCo plant's states): the step per part on "
                        "its recorded states")
    parser.add_argument("--base-tree", metavar="DIR",
                        help="with --parts: a checkout to compare with")
    parser.add_argument("--every", type=int, default=20)
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    if args.parts:
        main_parts(args)
        return
    robot = load_robot("talos_reduced")
    print(f"{'scenario':16} {'P':>2} {'arm':>5} {'med us':>7} {'p99 us':>7}"
          f" {'it med':>6} {'it max':>6} {'uncv':>5} {'|sumFz/mg-1|':>12}"
          f" {'cone N':>8} {'pen mm':>7} {'pen>0.5s':>8} {'|qd|max':>8}")
    for arm in args.armature:
        for ppf in args.points:
            plant = ContactPlant(robot, points_per_foot=ppf, armature=arm)
            q, v = robot.reference_state()
            scen = [("double support", q, v, ("left", "right"), 2000, 500)]
            q1, v1 = single_support_state(robot, plant.model)
            scen.append(("single support", q1, v1, ("right",), 300, 100))
            for name, q0, v0, sides, n, settle in scen:
                r = run(robot, plant, q0, v0, sides, n, settle)
                fs = r["fsum_err"] if sides == ("left", "right") else \
                    float("nan")
                print(f"{name:16} {2 * ppf:2d} {arm:5.2f} "
                      f"{r['median_us']:7.1f} {r['p99_us']:7.1f} "
                      f"{r['iters_median']:6.0f} {r['iters_max']:6d} "
                      f"{r['unconverged']:5d} {fs:12.2e} "
                      f"{r['cone_err']:8.1e} {r['penetration_mm']:7.3f} "
                      f"{r['late_penetration_mm']:8.4f} "
                      f"{r['vmax_late']:8.3f}")


if __name__ == "__main__":
    main()
