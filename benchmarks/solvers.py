r"""Compare QP solvers on wbc's task-space QPs through qpsolvers (issue 5).

Problems are the dicts of
:meth:`wbc.control.task_space_qp.TaskSpaceQp.problem`:
:math:`\min \tfrac12 x^T H x + g^T x` s.t. :math:`A x = b`,
:math:`l \le C x \le u`, :math:`l_{box} \le x \le u_{box}`, with ``1e20``
for infinity. :func:`to_qpsolvers` turns one into a ``qpsolvers.Problem``:
rows of C with :math:`l = u` (stance-sole accelerations) join the
equalities, finite :math:`u` give :math:`C x \le u`, finite :math:`l` give
:math:`-C x \le -l`, the boxes stay boxes (infinite bounds as ``inf``)
except fixed ones (:math:`l_{box} = u_{box}`, the swing sole's forces),
which become equalities :math:`x_i = l_{box,i}`, and inequality rows on
fixed variables only (the swing sole's friction rows, constant) are
dropped: quadprog fails on either ("constraints are inconsistent"). osqp
and clarabel get the same matrices as ``scipy.sparse`` CSC, converted
before timing.

Every solver that imports (proxqp, daqp, quadprog, osqp, clarabel) is timed
over ``repeats`` cold solves of each problem (qpsolvers builds its own
matrices on each call, as a loop calling it would); ``proxsuite`` is also
timed natively (dense ``QP`` with two-sided rows and box constraints, as
``TaskSpaceQp`` sets it up, but cold). Agreement is measured against
qpsolvers' proxqp: ``max |x - x_proxqp|``, objective difference, and each
solution's own largest constraint violation.

    python benchmarks/solvers.py [--repeats 20]    # QPs built here
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Callable

import numpy as np

from wbc.exceptions import WbcError

BIG = 1e20
SOLVERS = ("proxqp", "daqp", "quadprog", "osqp", "clarabel")
SPARSE_SOLVERS = ("osqp", "clarabel")

#: Per-solver settings, chosen to match TaskSpaceQp's accuracy (ProxQP
#: eps_abs 1e-6, eps_rel 0) where the solver has such a setting.
SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "proxqp": {"eps_abs": 1e-6, "eps_rel": 0.0, "backend": "dense"},
    "osqp": {"eps_abs": 1e-6, "eps_rel": 0.0, "max_iter": 20000,
             "polish": True},
    "clarabel": {},
    "daqp": {},
    "quadprog": {},
}


def to_qpsolvers(problem: dict[str, np.ndarray],
                 sparse: bool = False) -> Any:
    """A ``qpsolvers.Problem`` from a ``TaskSpaceQp.problem()`` dict.

    Args:
        problem: The QP (see the module docstring).
        sparse: Give the matrices as ``scipy.sparse.csc_matrix``.

    Raises:
        WbcError: Missing key or inconsistent shapes.
    """
    import qpsolvers

    keys = ("H", "g", "A", "b", "C", "l", "u", "l_box", "u_box")
    missing = [k for k in keys if k not in problem]
    if missing:
        raise WbcError(f"QP dict misses {missing}: expected keys {keys}")
    H = np.asarray(problem["H"], float)
    g = np.asarray(problem["g"], float)
    n = g.shape[0]
    if H.shape != (n, n):
        raise WbcError(f"Expected H of shape ({n}, {n}), got {H.shape}")
    A, b = np.asarray(problem["A"], float), np.asarray(problem["b"], float)
    C = np.asarray(problem["C"], float)
    lo, up = np.asarray(problem["l"], float), np.asarray(problem["u"], float)
    eq = (lo == up) & (np.abs(up) < BIG)
    fin_u = (up < BIG) & ~eq
    fin_l = (lo > -BIG) & ~eq
    l_box = np.asarray(problem["l_box"], float)
    u_box = np.asarray(problem["u_box"], float)
    fixed = (l_box == u_box) & (np.abs(l_box) < BIG)
    A_all = np.vstack([A.reshape(-1, n), C[eq], np.eye(n)[fixed]])
    b_all = np.concatenate([b, up[eq], l_box[fixed]])
    G = np.vstack([C[fin_u], -C[fin_l]])
    h = np.concatenate([up[fin_u], -lo[fin_l]])
    # inequalities on fixed variables only are constants: drop them (the
    # swing sole's friction rows, which make quadprog report the active
    # set degenerate, "constraints are inconsistent")
    const = ~np.any(G[:, ~fixed] != 0.0, axis=1)
    if np.any(G[const] @ np.where(fixed, l_box, 0.0) > h[const] + 1e-9):
        raise WbcError("QP infeasible: an inequality on fixed variables "
                       "only is violated")
    G, h = G[~const], h[~const]
    lb = np.where((l_box <= -BIG) | fixed, -np.inf, l_box)
    ub = np.where((u_box >= BIG) | fixed, np.inf, u_box)
    P = 0.5 * (H + H.T)  # TaskSpaceQp assembles H symmetric
    if sparse:
        import scipy.sparse as spa

        P, G, A_all = (spa.csc_matrix(M) for M in (P, G, A_all))
    return qpsolvers.Problem(P, g, G if G.shape[0] else None,
                             h if len(h) else None,
                             A_all if A_all.shape[0] else None,
                             b_all if len(b_all) else None, lb, ub)


def objective(problem: dict[str, np.ndarray], x: np.ndarray) -> float:
    r""":math:`\tfrac12 x^T H x + g^T x`."""
    return float(0.5 * x @ problem["H"] @ x + problem["g"] @ x)


def violation(problem: dict[str, np.ndarray], x: np.ndarray) -> float:
    """Largest violation of the equalities, inequalities and boxes."""
    p = problem
    Cx = p["C"] @ x
    parts = [np.abs(p["A"] @ x - p["b"]),
             np.maximum(0.0, p["l"] - Cx), np.maximum(0.0, Cx - p["u"]),
             np.maximum(0.0, p["l_box"] - x),
             np.maximum(0.0, x - p["u_box"])]
    return float(max(np.max(v) if v.size else 0.0 for v in parts))


def _proxsuite_native(problem: dict[str, np.ndarray]
                      ) -> Callable[[], np.ndarray | None]:
    """A cold native proxsuite dense solve, set up as TaskSpaceQp does."""
    import proxsuite

    p = problem
    n, n_eq, n_in = len(p["g"]), len(p["b"]), len(p["l"])

    def solve() -> np.ndarray | None:
        qp = proxsuite.proxqp.dense.QP(
            n, n_eq, n_in, True, proxsuite.proxqp.dense.HessianType.Dense)
        qp.settings.eps_abs = 1e-6
        qp.settings.eps_rel = 0.0
        qp.settings.verbose = False
        qp.init(p["H"], p["g"], p["A"], p["b"], p["C"], p["l"], p["u"],
                p["l_box"], p["u_box"])
        qp.solve()
        ok = qp.results.info.status == (
            proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED)
        return qp.results.x.copy() if ok else None

    return solve


def available_solvers() -> list[str]:
    """Solvers of :data:`SOLVERS` that qpsolvers can import here."""
    import qpsolvers

    return [s for s in SOLVERS if s in qpsolvers.available_solvers]


def compare_solvers(problems: list[dict[str, np.ndarray]],
                    repeats: int = 20,
                    solvers: list[str] | None = None,
                    native_proxsuite: bool = True) -> list[dict]:
    """Time each solver on each problem and compare its solution.

    Args:
        problems: QPs as returned by ``TaskSpaceQp.problem()``, optionally
            with a ``"name"`` entry (e.g. ``"double support"``).
        repeats: Cold solves per problem and solver (median reported).
        solvers: qpsolvers backends to try; default: each of
            :data:`SOLVERS` that imports.
        native_proxsuite: Also time proxsuite's dense API directly
            (solver name ``proxsuite_native``).

    Returns:
        One flat dict per (problem, solver): ``problem``, ``solver``,
        ``n``, ``n_eq``, ``n_in`` (rows given to qpsolvers), ``found``,
        ``time_median`` and ``time_min`` in [s], ``dx_max`` (max
        ``|x - x_proxqp|``), ``dobj`` (objective minus proxqp's),
        ``dobj_rel`` (``dobj / max(1, |objective of proxqp|)``),
        ``violation`` (largest constraint violation of the solution).
        Entries of a failed solve are NaN; ``error`` then says why.
    """
    import qpsolvers

    names = solvers if solvers is not None else available_solvers()
    if "proxqp" in names:
        names = ["proxqp"] + [s for s in names if s != "proxqp"]
    rows = []
    for k, prob in enumerate(problems):
        pname = str(prob.get("name", f"qp{k}"))
        qpp = to_qpsolvers(prob)
        qpp_sparse = to_qpsolvers(prob, sparse=True)
        n_eq = 0 if qpp.A is None else len(qpp.A)
        n_in = 0 if qpp.G is None else len(qpp.G)
        runners: list[tuple[str, Callable[[], np.ndarray | None]]] = []
        for s in names:
            opts = SOLVER_OPTIONS.get(s, {})

            pb = qpp_sparse if s in SPARSE_SOLVERS else qpp

            def run_qpsolvers(s=s, opts=opts, pb=pb):
                sol = qpsolvers.solve_problem(pb, solver=s, **opts)
                return sol.x if sol.found else None

            runners.append((s, run_qpsolvers))
        if native_proxsuite:
            runners.append(("proxsuite_native", _proxsuite_native(prob)))
        x_ref = None
        for s, run in runners:
            row: dict[str, Any] = {
                "problem": pname, "solver": s, "n": len(prob["g"]),
                "n_eq": n_eq, "n_in": n_in}
            times, x = [], None
            try:
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    x = run()
                    times.append(time.perf_counter() - t0)
            except Exception as exc:  # a backend's own failure
                row["error"] = f"{type(exc).__name__}: {exc}"
                x = None
            row["found"] = x is not None
            if times:
                row["time_median"] = float(np.median(times))
                row["time_min"] = float(np.min(times))
            else:
                row["time_median"] = row["time_min"] = float("nan")
            if x is None:
                row.update(dx_max=float("nan"), dobj=float("nan"),
                           dobj_rel=float("nan"), violation=float("nan"))
                row.setdefault("error", "no solution found")
            else:
                x = np.asarray(x, float)
                if s == "proxqp":
                    x_ref = x
                row["violation"] = violation(prob, x)
                if x_ref is not None:
                    row["dx_max"] = float(np.max(np.abs(x - x_ref)))
                    ref = objective(prob, x_ref)
                    row["dobj"] = objective(prob, x) - ref
                    row["dobj_rel"] = row["dobj"] / max(1.0, abs(ref))
                else:
                    row["dx_max"] = row["dobj"] = float("nan")
                    row["dobj_rel"] = float("nan")
            rows.append(row)
    return rows


def format_table(rows: list[dict]) -> str:
    """Rows of :func:`compare_solvers` as a text table (times in us)."""
    out = [f"{'problem':18} {'solver':16} {'n':>3} {'neq':>4} {'nin':>4} "
           f"{'med us':>8} {'min us':>8} {'max|dx|':>8} {'dobj rel':>9} "
           f"{'viol':>8}"]
    for r in rows:
        out.append(
            f"{r['problem'][:18]:18} {r['solver']:16} {r['n']:3d} "
            f"{r['n_eq']:4d} {r['n_in']:4d} {1e6 * r['time_median']:8.1f} "
            f"{1e6 * r['time_min']:8.1f} {r['dx_max']:8.1e} "
            f"{r['dobj_rel']:9.1e} {r['violation']:8.1e}"
            + (f"  {r['error']}" if "error" in r else ""))
    return "\n".join(out)


def sample_problems(robot: Any = None) -> list[dict[str, np.ndarray]]:
    """QPs of TaskSpaceQp on Talos: standing, CoM push, single support.

    Built as in tests/test_task_space_qp.py, from the reference posture
    and a perturbed state; a stand-in until QPs recorded from the walk are
    passed in.
    """
    import pinocchio as pin

    from wbc.control.biped_tasks import BipedTasks
    from wbc.control.settings import ControllerConfig
    from wbc.control.task_space_qp import TaskSpaceQp
    from wbc.model.robot import SIDES, load_robot

    robot = robot or load_robot("talos_reduced")
    ctrl = ControllerConfig.for_robot(robot)
    qp = TaskSpaceQp(robot, ctrl.qp, dt=1e-3, armature=ctrl.armature,
                     backend=ctrl.qp_backend)
    tasks = BipedTasks(qp)
    rng = np.random.default_rng(42)
    q0, v0 = robot.reference_state()
    q1 = pin.integrate(robot.model, q0, rng.normal(size=robot.nv) * 0.02)
    v1 = rng.normal(size=robot.nv) * 0.2

    def anchors(q):
        d = robot.model.createData()
        pin.framesForwardKinematics(robot.model, d, q)
        return {s: d.oMf[robot.sole_frame_ids[s]].copy() for s in SIDES}

    out = []
    for name, q, v, stance, acc in (
            ("double standing", q0, v0, (True, True), np.zeros(3)),
            ("double push", q1, v1, (True, True), np.array([0.5, -0.3, 0])),
            ("single left", q0, v0, (True, False), np.array([0, 0.2, 0])),
            ("single left pert", q1, v1, (True, False),
             np.array([0.2, 0.3, 0]))):
        anc = anchors(q)
        swing = None if all(stance) else "right"
        up = anc["right"].copy()
        up.translation[2] += 0.03
        qp.update_state(q, v)
        for side, down in zip(SIDES, stance):
            if down:
                tasks.land(side, anc[side])
            else:
                tasks.lift(side)
        if swing:
            tasks.track_swing(swing, up, np.zeros(6), np.zeros(6))
        # the CoM task at zero error asks exactly acc
        tasks.track_com(np.array([qp.data.com[0], qp.data.vcom[0], acc]))
        tasks.share_load(0.5 if all(stance) else None)
        qp.solve()
        prob: dict[str, Any] = qp.problem()  # plus a str "name"
        prob["name"] = name
        out.append(prob)
    return out


def main() -> None:
    """Compare the solvers on QPs built from Talos states."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    rows = compare_solvers(sample_problems(), repeats=args.repeats)
    print(format_table(rows))


if __name__ == "__main__":
    main()
