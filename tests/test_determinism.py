"""A walk is a pure function of its setup, bit for bit.

The same walk run again in the same process, after itself or after a
different walk, gives the same arrays and summary exactly, on both plants;
so does a campaign trial (its id is a hash of its spec). What broke this
before: ProxQP's factor storage, whose address changed the rounding of its
vectorised kernels (``src/proxqp.cpp``); the solver test below shows that
directly, fresh solvers at different addresses solving one problem (a
quick test; the whole walks run with the slow ones).
"""

import numpy as np
import pytest

from wbc.app.campaign.spec import SPEC_KEYS
from wbc.app.campaign.trial import TIMING_KEYS, run_trial
from wbc.app.config import WalkConfig
from wbc.app.walk import build_walk, run_walk
from wbc.control.qp_backends import ProxQpBackend, QpProblem
from wbc.control.settings import QpConfig

#: Arrays and summary figures that measure the machine's time, not the walk.
TIMED = ("qp_time", "tick_time", "ticks_over_period", "wall_time",
         "real_time_factor")


def _walk(config: WalkConfig):
    """Log and summary of ``config`` run as ``wbc walk`` runs it."""
    result = run_walk(config, plots=False, replay=False)
    log = {k: v for k, v in result.log.items() if k not in TIMED}
    summary = {k: v for k, v in result.summary.items()
               if not k.startswith(TIMED)}
    return log, summary


def _same(a, b) -> bool:
    """Equal bit for bit, NaN where the other has NaN (e.g. no swing)."""
    a, b = np.asarray(a), np.asarray(b)
    return np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


def _assert_identical(a, b, what: str) -> None:
    (log_a, sum_a), (log_b, sum_b) = a, b
    assert log_a.keys() == log_b.keys()
    for key in ("tau", "q", "v", "com", "contact_forces"):
        assert key in log_a
    differ = {k: float(np.nanmax(np.abs(log_a[k] - log_b[k])))
              if log_a[k].shape == log_b[k].shape else "shape"
              for k in log_a if not _same(log_a[k], log_b[k])}
    assert not differ, f"{what}: arrays differ (max abs): {differ}"
    assert sum_a.keys() == sum_b.keys()
    differ = {k: (sum_a[k], sum_b[k]) for k in sum_a
              if not _same(sum_a[k], sum_b[k])}
    assert not differ, f"{what}: summary differs: {differ}"


def _check_walk(plant: str, backend: str = "proxqp") -> None:
    """Walk (a) of 2 steps, another walk, then (a) again: the same."""
    controller = {"qp_backend": backend}
    walk = WalkConfig(steps=2, settle_time=0.2, plant=plant,
                      controller=controller)
    other = WalkConfig(steps=2, step_length=0.15, settle_time=0.2,
                       plant=plant, controller=controller)
    first = _walk(walk)
    _walk(other)
    _assert_identical(first, _walk(walk), f"{plant}: after another walk")


@pytest.mark.slow
def test_walk_is_identical_in_one_process_pinocchio():
    _check_walk("pinocchio")


@pytest.mark.slow
def test_walk_is_identical_in_one_process_mujoco():
    _check_walk("mujoco")


@pytest.mark.slow
def test_walk_with_daqp_in_the_core_is_identical_in_one_process():
    _check_walk("pinocchio", "daqp_core")


def test_fresh_solvers_give_the_same_solution():
    """Solvers at 24 heap addresses solve a walk's first QP identically."""
    walk = build_walk(WalkConfig(steps=2))
    plant = walk.plant
    walk.controller.step(0.0, plant.q, plant.v, plant.contact_forces)
    qp = walk.controller.qp
    problem = QpProblem.zeros(*qp.qp_problem.sizes)
    for key, value in qp.qp_problem.as_dict().items():
        getattr(problem, key)[:] = value
    solutions, held = [], []
    for k in range(24):
        # odd-sized blocks between solvers move the next one's buffers
        held.append(bytearray(16 * k + 8))
        backend = ProxQpBackend(*problem.sizes, eps_abs=QpConfig().eps_abs,
                                max_iter=QpConfig().max_iter)
        held.append(backend)
        solutions.append(backend.solve(problem).x.copy())
    assert not any(np.isnan(x).any() for x in solutions)
    differ = [k for k, x in enumerate(solutions)
              if not np.array_equal(x, solutions[0])]
    assert not differ, (
        f"solvers {differ} differ from the first by up to "
        f"{max(np.max(np.abs(solutions[k] - solutions[0])) for k in differ)}")


@pytest.mark.slow  # two 4-step trials with model errors, about 25 s
def test_campaign_trial_is_identical_in_one_process():
    # the model-errors trial whose ZMP margin was 42.9 mm or 51.0 mm
    # depending on what ran before it in its process
    spec = dict(SPEC_KEYS, mass_scale=0.9, torso_com_offset=0.02)
    first, second = run_trial(spec), run_trial(spec)
    assert first["outcome"] == "survived", first["reason"]
    assert first.keys() == second.keys()
    differ = {k: (first[k], second[k]) for k in first
              if k not in TIMING_KEYS and not _same(first[k], second[k])}
    assert not differ, differ
