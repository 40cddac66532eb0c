"""The reduced QP (equalities solved in closed form) is the same problem:
on QPs recorded from walk (a) it gives the full problem's accelerations,
wrenches and torques to the solver's tolerance."""

import numpy as np
import pytest

from wbc.app.config import WalkConfig
from wbc.app.walk import build_walk
from wbc.control.qp_backends import (
    Elimination,
    ProxQpBackend,
    QpProblem,
)
from wbc.control.task_space_qp import TaskSpaceQp
from wbc.model.robot import SIDES
from wbc.simulation.loop import simulate


@pytest.fixture(scope="module")
def recorded():
    """Full problems and contact states of every 3rd tick of walk (a)
    (2 steps: double support, both single supports, touchdowns)."""
    walk = build_walk(WalkConfig(gait="straight", steps=2,
                                 step_length=0.25, settle_time=0.3))
    qp = walk.controller.qp
    solve = qp._solve_assembled
    ticks = []

    def recording():
        sol = solve()
        if len(ticks) % 3 == 0 or qp.stance != ticks[-1][1]:
            ticks.append((qp.problem(), dict(qp.stance)))
        else:
            ticks.append((None, dict(qp.stance)))
        return sol

    qp._solve_assembled = recording
    log, reason = simulate(walk.controller, walk.plant, walk.duration)
    assert not reason
    out = []
    for d, stance in ticks:
        if d is None:
            continue
        p = QpProblem.zeros(d["H"].shape[0], d["A"].shape[0],
                            d["C"].shape[0])
        for key, value in d.items():
            getattr(p, key)[:] = value
        out.append((p, tuple(stance[s] for s in SIDES)))
    assert {st for _, st in out} == {(True, True), (True, False),
                                     (False, True)}
    return out


def _solve_all(backend, problems, layout=False):
    xs = []
    for p, stance in problems:
        if layout:
            backend.layout = stance
        xs.append(backend.solve(p).x.copy())
    return np.array(xs)


def test_reduced_and_full_qp_give_the_same_solutions(talos, recorded):
    """Both warm-started along the walk like in the loop, against a
    reference solved 1e4 times tighter: the reduced solution is as close
    to it as the full one (both within the solver's tolerance), and the
    two agree on accelerations, wrenches and torques."""
    n = len(recorded)
    assert n > 300
    qp = TaskSpaceQp(talos, formulation="reduced")
    nv, nj = qp.nv, qp.nj
    sizes = recorded[0][0].sizes
    full = _solve_all(ProxQpBackend(*sizes), recorded)
    reduced = _solve_all(qp.backend, recorded, layout=True)
    ref = _solve_all(ProxQpBackend(*sizes, eps_abs=1e-10, max_iter=1000),
                     recorded)
    tau = {k: np.array([p.C[:nj] @ x for (p, _), x in zip(recorded, xs)])
           for k, xs in (("full", full), ("reduced", reduced),
                         ("ref", ref))}
    for x, t in ((full, tau["full"]), (reduced, tau["reduced"])):
        assert np.abs(x[:, :nv] - ref[:, :nv]).max() < 1e-4  # 1/s^2
        assert np.abs(x[:, nv:] - ref[:, nv:]).max() < 0.2  # N, N.m
        assert np.abs(t - tau["ref"]).max() < 0.2  # N.m
    # typical ticks: both a few 1e-6 from the reference (ProxQP's
    # eps_abs 1e-6; measured medians 1e-6 full, 5e-6 reduced)
    for xs in (full, reduced):
        assert np.median(np.abs(xs - ref).max(axis=1)) < 1e-4
    # and the two agree, tick by tick
    assert np.abs(reduced[:, :nv] - full[:, :nv]).max() < 1e-4
    assert np.abs(reduced[:, nv:] - full[:, nv:]).max() < 0.2
    assert np.abs(tau["reduced"] - tau["full"]).max() < 0.2
    assert np.median(np.abs(tau["reduced"] - tau["full"]).max(axis=1)) \
        < 1e-3
    # a lifted foot's wrench is exactly zero, the rows hold
    for (p, stance), x in zip(recorded, reduced):
        assert p.violation(x) < 1e-5
        for k, down in enumerate(stance):
            if not down:
                assert np.all(x[nv + 6 * k:nv + 6 * k + 6] == 0.0)


@pytest.mark.parametrize("stance", [(True, True), (True, False),
                                    (False, True), (False, False)])
def test_closed_form_elimination_matches_lu(talos, stance):
    """The contact layouts' closed-form map equals the generic LU one on
    an assembled problem, meets the solved rows and pins lifted soles."""
    import pinocchio as pin

    rng = np.random.default_rng(3)
    qp = TaskSpaceQp(talos, formulation="reduced")
    q, _ = talos.reference_state()
    q = pin.integrate(qp.model, q, rng.normal(size=talos.nv) * 0.05)
    qp.update_state(q, rng.normal(size=talos.nv) * 0.3)
    for side, down in zip(SIDES, stance):
        M = qp.data.oMf[talos.sole_frame_ids[side]].copy()
        if down:
            qp.add_contact(side, M)
        else:
            qp.remove_contact(side)
            qp.sole_tasks[side].set_target(M)
    qp.com_task.set_target(qp.data.com[0].copy())
    qp.load_share_task.set_target(0.3)
    qp.assemble()
    p = qp.qp_problem
    fast = qp.backend.layouts[stance]
    lu = Elimination(fast.n, fast.solve_rows, fast.solve_cols,
                     fast.pinned_cols, fast.keep_rows, fast.keep_in)
    fast.reduce(p)
    lu.reduce(p)
    np.testing.assert_allclose(fast.T, lu.T, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.t, lu.t, rtol=1e-9, atol=1e-9)
    for key in ("H", "g", "A", "b", "C", "l", "u", "l_box", "u_box"):
        a, b = getattr(fast.problem, key), getattr(lu.problem, key)
        np.testing.assert_allclose(
            a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(b).max(initial=0.0)),
            err_msg=key)
    y = rng.normal(size=fast.sizes[0])
    x = fast.expand(y)
    rows = fast.solve_rows
    np.testing.assert_allclose(p.A[rows] @ x, p.b[rows], atol=1e-8)
    np.testing.assert_array_equal(x[fast.pinned_cols], 0.0)
    n_in = qp.nj + 16 * sum(stance)
    assert fast.sizes == (qp.nj + 6 * max(sum(stance) - 1, 0),
                          6 * max(sum(stance) - 1, 0), n_in)


def test_unknown_formulation_is_a_config_error(talos):
    from wbc.exceptions import InvalidConfig

    with pytest.raises(InvalidConfig, match="Unknown QP formulation"):
        TaskSpaceQp(talos, formulation="sparse")
