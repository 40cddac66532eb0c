"""DAQP compiled into the core (``daqp_core``) against ProxQP and against
the optimality conditions, on the walking controller's own QPs.

The problems are the ones a walk assembles (both phases), and random
feasible ones of the same shape (the gradient of a recorded problem
perturbed: the same constraints, another optimum). DAQP's solution must
satisfy the KKT conditions of the problem (stationarity with its
multipliers, primal feasibility within its tolerance, the multipliers'
signs and complementarity) and agree with ProxQP's solved tightly
(``eps_abs`` 1e-11). An active-set method's solution is exact up to
rounding once its working set is right, while ProxQP's at the loop's
``eps_abs`` (1e-6) differs from its tight one by up to about 1e-3 N.m in
the torques on these problems: the loop's ProxQP is the less accurate.
"""

import numpy as np
import pytest

from wbc.app.config import WalkConfig
from wbc.app.walk import build_walk, run_walk
from wbc.control.qp_backends import DaqpCoreBackend, QpProblem, make_backend
from wbc.control.settings import QpConfig
from wbc.exceptions import QpInfeasible
from wbc.simulation.loop import simulate

EPS = QpConfig().eps_abs  # the loop's tolerance (DAQP's primal one)
#: ProxQP's tolerance for the reference solutions.
REF_EPS = 1e-11
#: Agreement with the reference: torques [N.m], solution (dv [m/s^2 or
#: rad/s^2] and wrenches [N, N.m]); measured up to 3e-8 on these problems.
TAU_TOL, X_TOL = 1e-6, 1e-6


@pytest.fixture(scope="module")
def walk_problems():
    """Problems of the first 1.6 s of a 2-step walk, every 80 ticks (both
    phases), and the torques [N.m] of ProxQP's and DAQP's solutions of
    each at the tick's state (the core's dynamics rows), both solved cold.
    """
    walk = build_walk(WalkConfig(steps=2))
    qp = walk.controller.qp
    kept, phases = [], set()
    tau = np.empty(qp.nj)

    def on_tick(i, arrays):
        if i % 80 != 40:
            return
        phases.add(all(qp.stance.values()))
        d = qp.problem()
        torques = {}
        for name, eps in (("proxqp", REF_EPS), ("daqp_core", EPS)):
            _, x = _solve(name, _problem(d), eps)
            qp.core.torques(x, tau)  # at the tick of qp.qp_problem
            torques[name] = tau.copy()
        kept.append((d, torques))

    simulate(walk.controller, walk.plant, 1.6, on_tick=on_tick)
    assert phases == {True, False}
    return kept


def _problem(d):
    p = QpProblem.zeros(d["H"].shape[0], d["A"].shape[0], d["C"].shape[0])
    for k, v in d.items():
        getattr(p, k)[...] = v
    return p


def _solve(name, p, eps=EPS):
    b = make_backend(name, *p.sizes, eps_abs=eps, max_iter=1000)
    return b, b.solve(p).x.copy()


def _check_kkt(p, backend, x):
    """KKT conditions of DAQP's solution, with DAQP's multipliers.

    DAQP's stack is [I; A; C] with bounds [box; b; l..u]: stationarity
    H x + g + stack^T lam = 0, lam > 0 on an upper bound that holds with
    equality, lam < 0 on a lower one, 0 on an inactive row.
    """
    n, n_eq, _ = p.sizes
    lam = np.array(backend.qp.lam)
    rows = np.vstack([np.eye(n), p.A, p.C])
    lo = np.concatenate([p.l_box, p.b, p.l])
    hi = np.concatenate([p.u_box, p.b, p.u])
    grad = p.H @ x + p.g
    scale = max(1.0, np.abs(grad).max(), np.abs(rows.T * lam).max())
    assert np.abs(grad + rows.T @ lam).max() <= 1e-9 * scale
    assert p.violation(x) <= EPS
    y = rows @ x
    ineq = np.ones(len(lam), dtype=bool)
    ineq[n:n + n_eq] = False  # equality multipliers: any sign
    up, down = ineq & (lam > 0), ineq & (lam < 0)
    assert np.all(np.abs(hi[up] - y[up]) <= EPS)
    assert np.all(np.abs(y[down] - lo[down]) <= EPS)


def _objective(p, x):
    return 0.5 * x @ p.H @ x + p.g @ x


def _lagrangian(p, backend, x):
    """f(x) + lam^T (rows x - the bound each multiplier holds), DAQP's
    multipliers (positive on upper bounds, negative on lower ones)."""
    n = p.sizes[0]
    lam = np.array(backend.qp.lam)
    y = np.vstack([np.eye(n), p.A, p.C]) @ x
    lo = np.concatenate([p.l_box, p.b, p.l])
    hi = np.concatenate([p.u_box, p.b, p.u])
    held = np.where(lam > 0, hi, lo)
    return _objective(p, x) + lam @ np.where(lam != 0, y - held, 0.0)


def _agree(x_ref, x):
    """The reference's solution."""
    np.testing.assert_allclose(x, x_ref, rtol=0.0, atol=X_TOL)


def test_walk_problems_solve_as_with_proxqp(walk_problems):
    for d, torques in walk_problems:
        p = _problem(d)
        _, x_ref = _solve("proxqp", p, REF_EPS)
        backend, x = _solve("daqp_core", p)
        _check_kkt(p, backend, x)
        _agree(x_ref, x)
        np.testing.assert_allclose(torques["daqp_core"], torques["proxqp"],
                                   rtol=0.0, atol=TAU_TOL)


def test_random_feasible_problems_of_the_controller_shape(walk_problems):
    """Other optima of the same constraints: the gradient perturbed by
    up to its own size, solved cold and warm-started from the previous
    one. The KKT conditions certify the optimum, and ProxQP's solution
    (the loop's tolerance; at 1e-11 it reports some of these infeasible)
    is no better: DAQP's objective is at most the Lagrangian of ProxQP's
    solution with DAQP's multipliers, a bound on the optimum for any x
    (the Lagrangian is convex and least at the optimum)."""
    rng = np.random.default_rng(7)
    for d, _ in walk_problems[::2]:
        p = _problem(d)
        warm = DaqpCoreBackend(*p.sizes, eps_abs=EPS)
        g0 = p.g.copy()
        for _ in range(4):
            p.g[:] = g0 + rng.normal(size=g0.shape) * np.abs(g0).max()
            _, x_ref = _solve("proxqp", p)
            for backend in (DaqpCoreBackend(*p.sizes, eps_abs=EPS), warm):
                x = backend.solve(p).x.copy()
                _check_kkt(p, backend, x)
                f = _objective(p, x)
                bound = _lagrangian(p, backend, x_ref)
                assert f <= bound + 1e-12 * max(1.0, abs(bound))
        assert warm.cold_restarts == 0


def _pinned(p):
    """(row, column) of equality rows e_j on a wrench column (a lifted
    sole's wrench pinned to 0)."""
    n, n_eq, _ = p.sizes
    return [(i, j) for i in range(n_eq) for j in range(n - 12, n)
            if p.A[i, j] == 1.0 and np.count_nonzero(p.A[i]) == 1]


def test_infeasible_problem_is_reported_not_solved(walk_problems):
    """A lifted sole's wrench pinned to 0 by its equality row and to 1 N
    by its bounds: DAQP says infeasible (an exception with its status),
    no NaN solution reaches the caller; the next problem is solved."""
    p = next(q for q in (_problem(d) for d, _ in walk_problems)
             if _pinned(q))
    i, j = _pinned(p)[0]
    p.l_box[j] = p.u_box[j] = p.b[i] + 1.0
    backend = DaqpCoreBackend(*p.sizes, eps_abs=EPS)
    with pytest.raises(QpInfeasible, match="DAQP failed") as exc:
        backend.solve(p)
    assert exc.value.status < 0
    p.l_box[j], p.u_box[j] = -1e20, 1e20
    x = backend.solve(p).x
    assert np.isfinite(x).all() and p.violation(x) <= EPS


def test_non_finite_problem_is_refused_before_solving(walk_problems):
    p = _problem(walk_problems[0][0])
    p.g[3] = np.nan
    with pytest.raises(QpInfeasible, match=r"NaN or inf in \['g'\]"):
        DaqpCoreBackend(*p.sizes, eps_abs=EPS).solve(p)


def test_fresh_solvers_give_the_same_solution(walk_problems):
    """DAQP at 24 heap addresses solves one problem bit-identically."""
    p = _problem(walk_problems[-1][0])
    held, sols = [], []
    for k in range(24):
        held.append(bytearray(16 * k + 8))
        backend = DaqpCoreBackend(*p.sizes, eps_abs=EPS)
        held.append(backend)
        sols.append(backend.solve(p).x.copy())
    assert all(np.array_equal(x, sols[0]) for x in sols)


def test_solution_check_is_the_cores(walk_problems):
    """QpProblem's check and the core's assembly check are one rule: a
    solution pushed off one row shows that row's block and excess."""
    p = _problem(walk_problems[0][0])
    _, x = _solve("proxqp", p)
    assert p.violation(x) <= EPS
    y = x.copy()
    y[0] += 0.5  # leaves the dynamics equality rows
    assert p.worst_block(y) == "equality rows"
    assert p.violation(y) == pytest.approx(
        np.abs(p.A @ y - p.b).max(), rel=1e-12)
    y = x.copy()
    y[2] = np.nan
    assert p.violation(y) == np.inf


def _walk(backend):
    return run_walk(WalkConfig(steps=2, controller={"qp_backend": backend},
                               state="true"),
                    plots=False, replay=False)


@pytest.mark.slow  # two 2-step walks, about 30 s
def test_walk_with_daqp_core_in_the_contact_plant():
    """The walk with DAQP in the core: no fall, no failed QP, the same
    motion as with ProxQP within the solvers' accuracy."""
    daqp, prox = _walk("daqp_core"), _walk("proxqp")
    assert not daqp.fell, daqp.fall_reason
    assert daqp.summary["qp_failures"] == 0
    assert daqp.summary["qp_fallbacks"] == 0
    # measured: 8e-12 m and 1.2e-3 N.m, the loop's ProxQP being the less
    # accurate (its eps_abs; see the module docstring)
    assert np.abs(daqp.log["com"] - prox.log["com"]).max() < 1e-8  # [m]
    assert np.abs(daqp.log["tau"] - prox.log["tau"]).max() < 1e-2  # [N.m]
