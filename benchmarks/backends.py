"""The QP backends on the same problems: every tick of a walk solved by each.

Walk (a) runs with ProxQP (the default backend) in the loop; at each tick
the assembled problem is also solved by the other backends of
:data:`wbc.control.qp_backends.BACKENDS`, each kept alive and warm-started
on its own history, on the very same problem, one after the other (so a
change of the machine's load affects them alike). Per backend and phase:
the solve time (median, p99, through its Python call as the tick makes
it), failures, the largest constraint violation (the core's check), and
the largest differences of the solution and of the torques from ProxQP's
at the same problem (torques from the core's dynamics rows), and at the
tick of the largest torque difference the differences of both from a
tight cold ProxQP solve (``eps_abs`` :data:`REF_EPS`): which of the two is
off. A few of the problems are then solved cold (a new solver per
solve), ``repeats`` times each.

    python -m benchmarks.backends [--steps 4] [--repeats 20]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from typing import Any, Callable

import numpy as np

from wbc.control.qp_backends import BACKENDS, QpProblem, make_backend
from wbc.exceptions import QpInfeasible

perf = time.perf_counter
PHASES = ("double", "single")
#: Keep every this many ticks' problem for the cold solves.
COLD_EVERY = 400
#: ProxQP's tolerance for the reference solve at the worst tick.
REF_EPS = 1e-10


class ShadowBackend:
    """The loop's backend, followed on each main problem by the others.

    Stands in for the QP's backend (same interface); the walk goes on
    with the main backend's solution.

    Args:
        qp: The controller's task-space QP.
        names: The other backends.
    """

    def __init__(self, qp: Any, names: tuple[str, ...]):
        self.qp = qp
        self.main = qp.backend
        self.name = self.main.name
        n, n_eq, n_in = qp.qp_problem.sizes
        cfg = qp.config
        self.others = {b: make_backend(b, n, n_eq, n_in, eps_abs=cfg.eps_abs,
                                       eps_primal_inf=cfg.eps_primal_inf,
                                       max_iter=cfg.max_iter)
                       for b in names}
        self.rows: dict[str, list[tuple]] = {
            b: [] for b in (self.name, *names)}
        self.kept: list[dict[str, np.ndarray]] = []
        #: Per other backend, at its largest torque difference: (its
        #: torque difference from the reference, the main's) [N.m].
        self.worst: dict[str, tuple[float, float, float]] = {
            b: (0.0, np.nan, np.nan) for b in names}
        self._tau = np.empty(qp.nj)
        self._ticks = 0

    @property
    def cold_restarts(self) -> int:
        """The main backend's."""
        return self.main.cold_restarts

    def solve(self, problem: QpProblem):
        """See :class:`~wbc.control.qp_backends.QpBackend`."""
        problem.check_finite()
        return self.solve_finite(problem)

    def _torques(self, x: np.ndarray) -> np.ndarray:
        self.qp.core.torques(x, self._tau)
        return self._tau.copy()

    def solve_finite(self, problem: QpProblem):
        """The main solve, then the others on the same problem."""
        t0 = perf()
        res = self.main.solve_finite(problem)
        dt = perf() - t0
        if problem is not self.qp.qp_problem:
            return res
        phase = "double" if all(self.qp.stance.values()) else "single"
        x0 = res.x.copy()
        tau0 = self._torques(x0)
        self.rows[self.name].append(
            (phase, dt, problem.violation(x0), 0.0, 0.0, False))
        if self._ticks % COLD_EVERY == COLD_EVERY // 2:
            self.kept.append(problem.as_dict())
        self._ticks += 1
        for b, backend in self.others.items():
            t0 = perf()
            try:
                r = backend.solve_finite(problem)
            except QpInfeasible:
                self.rows[b].append((phase, perf() - t0, np.nan, np.nan,
                                     np.nan, True))
                continue
            dt = perf() - t0
            x = r.x.copy()
            tau = self._torques(x)
            dtau = float(np.max(np.abs(tau - tau0)))
            self.rows[b].append(
                (phase, dt, problem.violation(x),
                 float(np.max(np.abs(x - x0))), dtau, False))
            if dtau > self.worst[b][0]:
                ref = self._reference(problem)
                self.worst[b] = (dtau, float(np.max(np.abs(tau - ref))),
                                 float(np.max(np.abs(tau0 - ref))))
        return res

    def _reference(self, problem: QpProblem) -> np.ndarray:
        """Torques of a tight cold ProxQP solve of ``problem`` (NaN if it
        fails)."""
        ref = make_backend("proxqp", *problem.sizes, eps_abs=REF_EPS,
                           max_iter=1000)
        try:
            return self._torques(ref.solve_finite(problem).x.copy())
        except QpInfeasible:
            return np.full(self.qp.nj, np.nan)


def _cold(problem: dict[str, np.ndarray], name: str, repeats: int,
          eps_abs: float, max_iter: int) -> list[float]:
    n, n_eq, n_in = problem["H"].shape[0], problem["A"].shape[0], \
        problem["C"].shape[0]
    p = QpProblem.zeros(n, n_eq, n_in)
    for k, v in problem.items():
        getattr(p, k)[...] = v
    times = []
    for _ in range(repeats):
        backend = make_backend(name, n, n_eq, n_in, eps_abs=eps_abs,
                               max_iter=max_iter)
        t0 = perf()
        backend.solve(p)
        times.append(perf() - t0)
    return times


def same_problems(steps: int = 4, repeats: int = 20,
                  say: Callable[[str], None] = print) -> dict[str, Any]:
    """Walk (a) with every backend on each tick's problem (module doc).

    Returns:
        Flat ``same_<backend>_<field>`` entries: ``solve_<phase>_median``
        and ``_p99`` [s], ``failures``, ``violation_max``, ``dx_max``,
        ``dtau_max`` [N.m], ``cold_median`` [s] (over the kept problems),
        and ``same_ticks``, ``same_fell``.
    """
    from benchmarks.bench import build_walk, walk_a
    from wbc.model.robot import load_robot
    from wbc.simulation.loop import simulate

    robot = load_robot("talos_reduced")
    cfg = walk_a(steps)
    cfg = replace(cfg, controller={**cfg.controller, "qp_backend": "proxqp"})
    ctrl, plant, dur = build_walk(robot, cfg)
    others = tuple(b for b in BACKENDS if b != "proxqp")
    shadow = ShadowBackend(ctrl.qp, others)
    ctrl.qp.backend = shadow
    say(f"walk (a), {steps} steps, every tick solved by "
        f"{', '.join(BACKENDS)} ...")
    log, reason = simulate(ctrl, plant, dur, control_dt=cfg.control_dt)
    out: dict[str, Any] = {"same_ticks": len(shadow.rows["proxqp"]),
                           "same_fell": bool(reason),
                           "same_steps": steps}
    for b, rows in shadow.rows.items():
        phase = np.array([r[0] for r in rows])
        t, viol, dx, dtau, failed = (np.array([r[k] for r in rows], float)
                                     for k in range(1, 6))
        ok = failed == 0
        for ph in PHASES:
            m = phase == ph
            out[f"same_{b}_solve_{ph}_median"] = float(np.median(t[m]))
            out[f"same_{b}_solve_{ph}_p99"] = float(np.percentile(t[m], 99))
        out[f"same_{b}_failures"] = int(np.count_nonzero(~ok))
        out[f"same_{b}_violation_max"] = float(np.max(viol[ok]))
        out[f"same_{b}_dx_max"] = float(np.max(dx[ok]))
        out[f"same_{b}_dtau_max"] = float(np.max(dtau[ok]))
        out[f"same_{b}_dtau_p99"] = float(np.percentile(dtau[ok], 99))
        if b in shadow.worst:
            _, ref, main_ref = shadow.worst[b]
            out[f"same_{b}_dtau_worst_vs_reference"] = ref
            out[f"same_{b}_dtau_worst_proxqp_vs_reference"] = main_ref
    say(f"cold solves of {len(shadow.kept)} of the problems, {repeats} "
        f"each ...")
    qc = ctrl.qp.config
    for b in BACKENDS:
        times = [np.median(_cold(p, b, repeats, qc.eps_abs, qc.max_iter))
                 for p in shadow.kept]
        out[f"same_{b}_cold_median"] = float(np.median(times))
    return out


def same_problems_table(res: dict[str, Any]) -> str:
    """The Markdown table of :func:`same_problems`' entries ("" if none)."""
    if "same_ticks" not in res:
        return ""
    rows = [f"Every tick of walk (a) ({res['same_steps']} steps, "
            f"{res['same_ticks']} ticks, ProxQP in the loop) solved by each "
            "backend on the same problem, each warm-started on its own "
            "history (`python -m benchmarks.backends`):", "",
            "| backend | solve double [us] median / p99 | solve single "
            "[us] median / p99 | cold [us] | failures | max violation | "
            "max dx vs proxqp | dtau vs proxqp [N.m] p99 / max | at the max"
            ", dtau of it / of proxqp vs a tight cold ProxQP [N.m] |",
            "|---|---|---|---|---|---|---|---|---|"]
    for b in BACKENDS:
        k = f"same_{b}_"
        rows.append(
            f"| {b} | {res[k + 'solve_double_median'] * 1e6:.0f} / "
            f"{res[k + 'solve_double_p99'] * 1e6:.0f} | "
            f"{res[k + 'solve_single_median'] * 1e6:.0f} / "
            f"{res[k + 'solve_single_p99'] * 1e6:.0f} | "
            f"{res[k + 'cold_median'] * 1e6:.0f} | {res[k + 'failures']} | "
            f"{res[k + 'violation_max']:.1e} | {res[k + 'dx_max']:.1e} | "
            f"{res[k + 'dtau_p99']:.1e} / {res[k + 'dtau_max']:.1e} | "
            + (f"{res[k + 'dtau_worst_vs_reference']:.1e} / "
               f"{res[k + 'dtau_worst_proxqp_vs_reference']:.1e} |"
               if k + "dtau_worst_vs_reference" in res else "reference |"))
    p = res["same_proxqp_solve_double_median"]
    q = res["same_proxqp_solve_single_median"]
    rows.append("")
    rows.append("ratio of the solve median to proxqp's: " + ", ".join(
        f"{b} {res[f'same_{b}_solve_double_median'] / p:.2f} / "
        f"{res[f'same_{b}_solve_single_median'] / q:.2f}"
        for b in BACKENDS if b != "proxqp") + " (double / single)")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    """Print :func:`same_problems`' table."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.backends",
                                description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=4,
                   help="steps of walk (a) (default %(default)s)")
    p.add_argument("--repeats", type=int, default=20,
                   help="cold solves per kept problem (default %(default)s)")
    args = p.parse_args(argv)
    res = same_problems(args.steps, args.repeats)
    print(same_problems_table(res))
    return 1 if res["same_fell"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
