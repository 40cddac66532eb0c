"""The compiled assembly writes the Python assembly's problem.

The Python loop over tasks and constraints is the reference: on states of
a walk in the contact plant, with tasks added and removed, the compiled
core's pass equals Pinocchio's and its QP equals the Python one's."""

import numpy as np
import pinocchio as pin
import pytest

from wbc.app.config import WalkConfig
from wbc.app.walk import build_walk
from wbc.control import native_assembly
from wbc.control.qp_backends import ProxQpBackend, QpProblem
from wbc.control.task_space_qp import TaskSpaceQp
from wbc.control.tasks import OrientationTask
from wbc.exceptions import InvalidConfig, InvalidState
from wbc.model.robot import SIDES
from wbc.simulation.loop import simulate
from wbc.simulation.metrics import summarize


def _difference(a, b, scales=None):
    """Largest difference of two problems, relative to each array's scale
    (the 1e20 bounds standing for infinity compared exactly).

    ``scales`` gives an array's entrywise scale where the entries are
    sums of large terms that cancel (the gradient: rounding is relative
    to the terms, not to their sum)."""
    out = {}
    scales = scales or {}
    for k in a:
        x, y = a[k], b[k]
        finite = np.abs(y) < 1e19
        assert np.array_equal(x[~finite], y[~finite]), k
        if k in scales:
            d = np.abs(x - y) / np.maximum(scales[k], 1e-300)
            out[k] = float(d[finite].max(initial=0.0))
            continue
        scale = max(1.0, np.abs(y[finite]).max(initial=0.0))
        out[k] = float(np.abs(x[finite] - y[finite]).max(initial=0.0)
                       / scale)
    return out


def _gradient_scale(qp):
    """Entrywise size of the terms of g after a Python assembly: the
    stacked tasks' |J|^T |r| and |g| itself (the direct tasks)."""
    k = sum(t.dim for t in qp._stacked if t.active)
    J, r = np.abs(qp.Jt[:k]), np.abs(qp.rt[:k])
    scale = np.abs(qp.qp_problem.g).copy()
    scale[:qp.nv] += J.T @ r
    return np.maximum(scale, 1.0)


def _random_state(robot, rng):
    q = pin.integrate(robot.model, robot.q_ref,
                      rng.normal(size=robot.nv) * 0.1)
    return q, rng.normal(size=robot.nv) * 0.5


def test_compiled_core_is_built_and_used_by_default(talos):
    assert native_assembly.available(), native_assembly.IMPORT_ERROR
    qp = TaskSpaceQp(talos)
    assert qp.assembly == "native", qp.native_unavailable
    assert TaskSpaceQp(talos, assembly="python").assembly == "python"


def test_core_pass_equals_pinocchio(talos):
    qp = TaskSpaceQp(talos)
    nat = qp._native
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = _random_state(talos, rng)
        qp.update_state(q, v)
        got = nat.check()
        st = qp.state  # the Python pass on the same state
        data = st.data
        np.testing.assert_allclose(got["M"], data.M, rtol=0, atol=1e-10)
        np.testing.assert_allclose(got["nle"], data.nle, rtol=0,
                                   atol=1e-10)
        np.testing.assert_allclose(got["com"], data.com[0], atol=1e-12)
        np.testing.assert_allclose(got["vcom"], data.vcom[0], atol=1e-12)
        for k, fid in enumerate(nat.frame_ids):
            np.testing.assert_allclose(got["oMf"][k],
                                       data.oMf[fid].homogeneous,
                                       atol=1e-12)
            np.testing.assert_allclose(got["J"][k], st.frame_jacobian(fid),
                                       atol=1e-12)
            np.testing.assert_allclose(got["nu"][k],
                                       st.frame_velocity(fid).vector,
                                       atol=1e-11)
            np.testing.assert_allclose(got["acc"][k],
                                       st.frame_acceleration(fid).vector,
                                       atol=1e-10)


@pytest.fixture(scope="module")
def walk_differences():
    """Compiled against Python assembly every 5th tick of a 2-step walk
    (a) in the contact plant: double support, both single supports,
    touchdowns; the walk goes on with the Python-assembled problem."""
    walk = build_walk(WalkConfig(gait="straight", steps=2,
                                 step_length=0.25, settle_time=0.3))
    qp = walk.controller.qp
    assert qp.assembly == "native"
    native = qp.assemble
    worst: dict[str, float] = {}
    stances = set()
    ticks = [0]
    recorded = []

    def both():
        native()
        if ticks[0] % 5 == 0:
            a = qp.problem()
            qp._assemble_python()
            b = qp.problem()
            scales = {"g": _gradient_scale(qp)}
            for k, d in _difference(a, b, scales).items():
                worst[k] = max(worst.get(k, 0.0), d)
            stances.add(tuple(qp.stance[s] for s in SIDES))
            recorded.append((a, b, tuple(qp.stance[s] for s in SIDES)))
        ticks[0] += 1

    qp.assemble = both
    log, reason = simulate(walk.controller, walk.plant, walk.duration)
    assert not reason
    return worst, stances, recorded


def test_same_problem_on_walk_states(walk_differences):
    worst, stances, _ = walk_differences
    assert stances == {(True, True), (True, False), (False, True)}
    assert set(worst) == {"H", "g", "A", "b", "C", "l", "u", "l_box",
                          "u_box"}
    # the gradient carries the targets' rounding amplified by gain and
    # weight: the CoM (0.9 m, one ulp apart in the two passes) times
    # kp w = 1e6 is 2e-10 in a base-z entry of 3.6 (measured 3e-11
    # relative to the terms); every other array agrees to the last bits
    for k, d in worst.items():
        assert d < (1e-9 if k == "g" else 1e-12), (k, d)


def test_same_solutions_on_recorded_walk_qps(walk_differences):
    """The QPs recorded from walk (a), assembled by the core and by the
    Python loop, each sequence solved by its own ProxQP warm-started as in
    the loop, against the Python sequence solved 1e4 times tighter: the
    compiled problems' solutions are as close to it as the Python ones
    (ProxQP's tolerance: problems 1e-12 apart still give solutions a few
    1e-2 N apart along the flat load split, as the reduced formulation's
    test measured), with the bounds of tests/test_qp_formulations.py."""
    _, _, recorded = walk_differences
    assert len(recorded) > 800
    n, n_eq, n_in = (recorded[0][0][k].shape[0] for k in ("H", "A", "C"))
    nv = n - 12

    def solve_all(which, **kw):
        solver = ProxQpBackend(n, n_eq, n_in, **kw)
        xs, taus = [], []
        for rec in recorded:
            p = QpProblem.zeros(n, n_eq, n_in)
            for k, value in rec[which].items():
                getattr(p, k)[:] = value
            x = solver.solve(p).x.copy()
            xs.append(x)
            taus.append(p.C[:nv - 6] @ x)  # nle is common to both
        return np.array(xs), np.array(taus)

    native, tau_n = solve_all(0)
    python, tau_p = solve_all(1)
    ref, tau_r = solve_all(1, eps_abs=1e-10, max_iter=1000)
    for x, t in ((native, tau_n), (python, tau_p)):
        assert np.abs(x[:, :nv] - ref[:, :nv]).max() < 1e-4  # 1/s^2
        assert np.abs(x[:, nv:] - ref[:, nv:]).max() < 0.2  # N, N.m
        assert np.abs(t - tau_r).max() < 0.2  # N.m
        assert np.median(np.abs(x - ref).max(axis=1)) < 1e-4
    assert np.abs(native[:, :nv] - python[:, :nv]).max() < 1e-4
    assert np.abs(tau_n - tau_p).max() < 0.2
    # typical ticks: the same solution (measured median 5e-13 N.m)
    assert np.median(np.abs(tau_n - tau_p).max(axis=1)) < 1e-6


def _qp_pair(robot, change):
    """The same QP assembled both ways at a random state, after
    ``change(qp)``."""
    out = []
    for assembly in ("native", "python"):
        qp = TaskSpaceQp(robot, assembly=assembly)
        rng = np.random.default_rng(7)
        q, v = _random_state(robot, rng)
        qp.update_state(q, v)
        qp.add_contact("left", qp.data.oMf[robot.sole_frame_ids["left"]])
        target = qp.data.oMf[robot.sole_frame_ids["right"]].copy()
        target.translation[2] += 0.05
        qp.sole_tasks["right"].set_target(target, np.ones(6) * 0.1,
                                          np.ones(6) * 0.2)
        qp.com_task.set_target(qp.data.com[0] + 0.01, (0.1, 0, 0),
                               (0.2, 0.1, 0))
        qp.torso_task.set_target(pin.rpy.rpyToMatrix(0.0, 0.05, 0.2))
        qp.angular_momentum_task.set_target((0.1, -0.2, 0.3))
        change(qp)
        qp.update_state(q, v)
        qp.assemble()
        out.append(qp.problem())
    return _difference(*out)


def test_added_and_removed_tasks(talos):
    def added(qp):
        task = OrientationTask(talos.frame_id("arm_left_7_link"), 10.0,
                               5.0, 3.0)
        task.set_target(pin.rpy.rpyToMatrix(0.3, 0.0, 0.0))
        qp.add_task(task)

    def removed(qp):
        qp.remove_task(qp.angular_momentum_task)
        qp.remove_task(qp.wrench_task)

    for change in (lambda qp: None, added, removed):
        for k, d in _qp_pair(talos, change).items():
            assert d < 1e-11, (k, d)


def test_double_support_with_load_share(talos):
    def both_feet(qp):
        qp.add_contact("right", qp.data.oMf[talos.sole_frame_ids["right"]])
        qp.load_share_task.set_target(0.3)

    for k, d in _qp_pair(talos, both_feet).items():
        assert d < 1e-11, (k, d)


def test_bad_assembly_and_state_are_refused(talos):
    with pytest.raises(InvalidConfig, match="Unknown QP assembly"):
        TaskSpaceQp(talos, assembly="fast")
    qp = TaskSpaceQp(talos)
    q, v = talos.reference_state()
    v = v.copy()
    v[3] = np.nan
    with pytest.raises(InvalidState, match="finite"):
        qp.update_state(q, v)
    qp.update_state(*talos.reference_state())
    with pytest.raises(InvalidConfig, match="CoM task needs a target"):
        qp.assemble()
    qp.com_task.set_target(qp.data.com[0])
    qp.remove_contact("left")
    with pytest.raises(InvalidConfig, match="swing_transform"):
        qp.assemble()


def test_python_and_compiled_walks_agree():
    """Walk (a), 2 steps in the contact plant, both assemblies: the same
    walk. The problems agree to 1e-12 (above); ProxQP's solution is
    unique to its tolerance (eps_abs 1e-6), so the torques may differ by
    what the reduced formulation's comparison measured along the flattest
    direction (the double-support load split, a few 1e-2 N.m at worst,
    a few 1e-6 at the median); the summary figures by far less than 1 %.
    """
    out = {}
    for assembly in ("native", "python"):
        walk = build_walk(WalkConfig(
            gait="straight", steps=2, step_length=0.25, settle_time=0.3,
            controller={"qp_assembly": assembly}))
        assert walk.controller.qp.assembly == assembly
        log, reason = simulate(walk.controller, walk.plant, walk.duration)
        assert not reason
        out[assembly] = (log, summarize(log, walk.robot, walk.plan,
                                        walk.plant, walk.controller,
                                        walk.config.mu))
    (a, sa), (b, sb) = out["native"], out["python"]
    np.testing.assert_allclose(a["com"], b["com"], atol=1e-6)
    dtau = np.abs(a["tau"] - b["tau"])
    assert np.median(dtau) < 1e-5 and dtau.max() < 0.1, dtau.max()
    for key in ("com_rms_error_x", "com_rms_error_y", "zmp_rms_distance",
                "zmp_margin_min", "tau_over_limit_max"):
        assert sa[key] == pytest.approx(sb[key], rel=1e-3), key


def test_solution_check_and_torques_match_python(talos):
    """The core's check of a solution (largest row violation) and its
    torques equal QpProblem.violation and the torque rows plus nle."""
    qp = TaskSpaceQp(talos)
    rng = np.random.default_rng(11)
    q, v = _random_state(talos, rng)
    qp.update_state(q, v)
    qp.add_contact("left", qp.data.oMf[talos.sole_frame_ids["left"]])
    qp.add_contact("right", qp.data.oMf[talos.sole_frame_ids["right"]])
    qp.com_task.set_target(qp.data.com[0])
    qp.assemble()
    p = qp.qp_problem
    nat = qp._native
    for scale in (1e-3, 1.0, 100.0):
        x = rng.normal(size=qp.n) * scale
        got = nat.violation(x)
        assert got == pytest.approx(p.violation(x), rel=1e-12, abs=1e-12)
        n_eq = p.A.shape[0]
        expected = p.product[n_eq:n_eq + qp.nj] + qp.data.nle[6:]
        np.testing.assert_allclose(nat.torques(), expected, rtol=1e-12,
                                   atol=1e-9)
    sol = qp.solve()
    assert p.violation(np.concatenate([sol.dv, sol.wrenches.ravel()])) \
        < 1e-3


@pytest.mark.parametrize("stance", [(True, True), (True, False),
                                    (False, True), (False, False)])
def test_compiled_reduction_equals_numpy(talos, stance):
    """The core's reduced problem (formulation="reduced") equals the
    numpy Elimination's, for each contact state."""
    qp = TaskSpaceQp(talos, formulation="reduced")
    rng = np.random.default_rng(5)
    q, v = _random_state(talos, rng)
    qp.update_state(q, v)
    for side, on in zip(SIDES, stance):
        M = qp.data.oMf[talos.sole_frame_ids[side]].copy()
        if on:
            qp.add_contact(side, M)
        else:
            qp.remove_contact(side)
            qp.sole_tasks[side].set_target(M)
    qp.com_task.set_target(qp.data.com[0])
    if all(stance):
        qp.load_share_task.set_target(0.4)
    qp.update_state(q, v)
    qp.assemble()
    elim = qp.backend.layouts[stance]
    assert elim.reducer is not None
    names = ("_Tt", "_HG", "_AT", "_CT")
    native = elim.reduce(qp.qp_problem).as_dict()
    native.update({k: getattr(elim, k).copy() for k in names})
    reducer, elim.reducer = elim.reducer, None
    try:
        ref = elim.reduce(qp.qp_problem).as_dict()
        ref.update({k: getattr(elim, k).copy() for k in names})
    finally:
        elim.reducer = reducer
    for k, d in _difference(native, ref).items():
        assert d < 1e-11, (k, d)
    # and the solve through it is the full problem's solution
    sol = qp.solve()
    full = TaskSpaceQp(talos, assembly="python")
    full.update_state(q, v)
    for side, on in zip(SIDES, stance):
        if on:
            full.add_contact(side, qp.contacts[side].anchor)
        else:
            full.remove_contact(side)
            full.sole_tasks[side].set_target(qp.sole_tasks[side].transform)
    full.com_task.set_target(qp.com_task.position)
    if all(stance):
        full.load_share_task.set_target(0.4)
    ref_sol = full.solve()
    np.testing.assert_allclose(sol.tau, ref_sol.tau, atol=0.05)
    np.testing.assert_allclose(sol.dv, ref_sol.dv, atol=1e-3)
