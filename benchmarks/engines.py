"""The two plant engines side by side in one run (part of ``wbc bench``).

1. Walk (a) on each engine, probed (:func:`benchmarks.bench.probed_walk`:
   ``plant.step`` and the controller timed in the loop), the engines
   alternating twice (pinocchio, mujoco, pinocchio, mujoco): real-time
   factor, controller tick and plant step (in the loop: caches shared
   with the controller) of each run, and each engine's best run (the one
   least slowed by other work on a shared machine).
2. The plant step of each engine on the same states, out of the loop:
   every 10th tick of the Pinocchio walk's log ``(q, v, tau)`` is loaded
   into each plant and stepped once, timed; for MuJoCo also
   ``mujoco.mj_step`` alone on the same state, so that the plant's own
   Python (state conversion, contact extraction) is the difference.
   Double and single support apart.

Timings move +-25 % between runs on shared machines: compare only within
one run.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Callable

import numpy as np

from wbc.app.config import WalkConfig
from wbc.model.robot import RobotModel
from wbc.simulation.mujoco_plant import MujocoPlant
from wbc.simulation.plants import ENGINES, make_plant

perf = time.perf_counter


def _plant_steps(robot: RobotModel, config: WalkConfig,
                 log: dict[str, np.ndarray], every: int = 10
                 ) -> dict[str, Any]:
    """Each engine's step on the recorded states, timed."""
    import mujoco

    from .bench import PHASES, phase_masks

    ticks = np.arange(1, len(log["t"]), every)
    masks = phase_masks(log["stance"][ticks])
    out: dict[str, Any] = {}
    plants = {e: make_plant(e, robot, dt=config.dt, mu=config.mu)
              for e in ENGINES}
    mj = plants["mujoco"]
    assert isinstance(mj, MujocoPlant)
    times: dict[str, list[float]] = {e: [] for e in ENGINES}
    times["mj_step"] = []
    m, d = mj.mj_model, mj.mj_data
    for i in ticks:
        q, v, tau = log["q"][i], log["v"][i], log["tau"][i]
        for engine, plant in plants.items():
            plant.reset(q, v)
            t0 = perf()
            plant.step(tau)
            times[engine].append(perf() - t0)
        mj.reset(q, v)
        d.ctrl[:] = np.clip(tau, -mj.tau_max, mj.tau_max)
        t0 = perf()
        mujoco.mj_step(m, d)
        times["mj_step"].append(perf() - t0)
    for name, values in times.items():
        arr = np.array(values)
        for ph in PHASES:
            sel = arr[masks[ph]]
            out[f"engines_{name}_{ph}_median"] = \
                float(np.median(sel)) if len(sel) else float("nan")
    out["engines_plant_states"] = len(ticks)
    return out


def engines_side_by_side(robot: RobotModel, config: WalkConfig,
                         duration: float | None = None,
                         say: Callable[[str], None] = print
                         ) -> dict[str, Any]:
    """Walk (a) and the plant step on both engines (flat keys)."""
    from .bench import probed_walk

    out: dict[str, Any] = {}
    logs = {}
    for run in (1, 2):
        for engine in ENGINES:
            say(f"walk (a) on the {engine} plant ({run}/2) ...")
            pr = probed_walk(robot, replace(config, plant=engine),
                             duration=duration)
            st, logs[engine] = pr["stats"], pr["log"]
            tag = f"engines_{engine}_{run}"
            out[f"{tag}_real_time_factor"] = st["real_time_factor"]
            out[f"{tag}_fell"] = st["fell"]
            out[f"{tag}_tick_median"] = float(
                np.median(logs[engine]["tick_time"]))
            out[f"{tag}_wall_time"] = st["wall_time"]
            out[f"{tag}_loop_plant_step_median"] = st["plant_step_median"]
    for engine in ENGINES:
        best = max((1, 2), key=lambda r: out[
            f"engines_{engine}_{r}_real_time_factor"])
        for key in ("real_time_factor", "tick_median", "wall_time",
                    "loop_plant_step_median"):
            out[f"engines_{engine}_{key}"] = \
                out[f"engines_{engine}_{best}_{key}"]
        out[f"engines_{engine}_fell"] = (out[f"engines_{engine}_1_fell"]
                                         or out[f"engines_{engine}_2_fell"])
    say("plant steps on the recorded states ...")
    out.update(_plant_steps(robot, config, logs["pinocchio"]))
    return out


def engines_table(res: dict[str, Any]) -> list[str]:
    """Markdown lines of the engine comparison (empty when not run)."""
    if "engines_mujoco_real_time_factor" not in res:
        return []

    def ms(key: str) -> str:
        value = res.get(key)
        return "-" if value is None else f"{value * 1e3:.3f}"

    lines = ["| plant engine | walk (a) real-time factor, best (runs 1, "
             "2) | controller tick median [ms] | plant step in the loop, "
             "median [ms] | plant step on recorded states, double / "
             "single support median [ms] |", "|---|---|---|---|---|"]
    for engine in ENGINES:
        fell = " (fell)" if res.get(f"engines_{engine}_fell") else ""
        runs = ", ".join(
            f"{res.get(f'engines_{engine}_{r}_real_time_factor', 0):.2f}"
            for r in (1, 2))
        lines.append(
            f"| {engine} | {res[f'engines_{engine}_real_time_factor']:.2f}"
            f" ({runs}){fell} | {ms(f'engines_{engine}_tick_median')} | "
            f"{ms(f'engines_{engine}_loop_plant_step_median')} | "
            f"{ms(f'engines_{engine}_double_median')} / "
            f"{ms(f'engines_{engine}_single_median')} |")
    lines.append(f"| `mujoco.mj_step` alone | | | | "
                 f"{ms('engines_mj_step_double_median')} / "
                 f"{ms('engines_mj_step_single_median')} |")
    return lines
