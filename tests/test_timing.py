"""The loop's controller interface and the explicit timing hook.

The loop takes any controller of its ``Controller`` protocol (a stand-in
here); the timing hook times every part of the walking controller's tick
and the loop's plant step and changes none of the arithmetic.
"""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest

from wbc.app.config import WalkConfig
from wbc.app.walk import build_walk
from wbc.control.outputs import ControlOutput
from wbc.control.timing import TickTimes
from wbc.simulation.loop import NO_FULL_COLLECTION, simulate

PARTS = ("model_update", "contacts", "replanning", "regulation",
         "targets", "qp_assembly", "qp_solve", "qp_recovery", "output")


class Holding:
    """A controller of the loop's protocol: holds the reset's torques."""

    def __init__(self, tau):
        self.tau, self.calls, self.timers = tau, [], []

    def reset(self, q, v):
        self.calls.append(("reset", q.copy()))

    def step(self, t, q, v, contact_forces):
        self.calls.append(("step", t))
        nan2, nan3 = np.full(2, np.nan), np.full(3, np.nan)
        return ControlOutput(
            tau=self.tau, com=nan3, com_ref=nan3, com_des=nan3,
            zmp_ref=nan2, zmp_cmd=nan2, swing_target=nan3,
            stance={"left": True, "right": True}, qp_status=0,
            qp_iterations=0, qp_time=0.0)

    def time_with(self, timer):
        self.timers.append(timer)


def test_the_loop_runs_any_controller_of_its_protocol(talos):
    walk = build_walk(WalkConfig(steps=2))
    plant = walk.plant
    q0 = plant.q.copy()
    ctl = Holding(np.zeros(talos.n_actuated))
    times = TickTimes()
    log, reason = simulate(ctl, plant, 0.01, timer=times)
    assert ctl.calls[0][0] == "reset"
    np.testing.assert_array_equal(ctl.calls[0][1], q0)
    assert [c[1] for c in ctl.calls[1:]] == pytest.approx(log["t"])
    np.testing.assert_array_equal(log["tau"], 0.0)
    assert ctl.timers == [times, None]  # given for the run, then taken
    assert "reset" in times.before  # the loop's own records


def test_timed_parts_add_up_and_change_nothing(talos):
    """The same walk timed and untimed gives the same torques, bit for
    bit (a walk is a pure function of its setup: tests/test_determinism.py);
    every tick has every part, and the parts add up to the total."""
    runs = {}
    for timed in (False, True):
        walk = build_walk(WalkConfig(steps=2))
        times = TickTimes() if timed else None
        # into the first single support
        log, _ = simulate(walk.controller, walk.plant, 1.5, timer=times)
        runs[timed] = (log, times)
    (plain, _), (timed, times) = runs[False], runs[True]
    assert np.array_equal(plain["tau"], timed["tau"])
    assert times.ticks == len(timed["t"])
    assert set(PARTS) | {"total", "plant_step"} == set(times.parts)
    total = times.array("total")
    laps = sum(times.array(p) for p in PARTS)
    np.testing.assert_allclose(laps, total, rtol=1e-9, atol=1e-9)
    assert np.all(times.array("plant_step") > 0.0)
    assert np.all(times.array("qp_solve") > 0.0)
    assert times.before["reset"] > 0.0


class Collecting(Holding):
    """A :class:`Holding` that reads the collector's thresholds per tick
    and leaves a reference cycle behind at each."""

    def __init__(self, tau):
        super().__init__(tau)
        self.thresholds = []
        self.cycles = []

    def step(self, t, q, v, contact_forces):
        self.thresholds.append(gc.get_threshold())
        cycle: list = []
        cycle.append(cycle)
        self.cycles.append(weakref.ref(Cycle(cycle)))
        return super().step(t, q, v, contact_forces)


class Cycle:
    """A weak-referenceable object in a reference cycle."""

    def __init__(self, inner):
        self.inner = inner
        inner.append(self)


def test_no_full_collection_inside_the_loop_one_after_it(talos):
    walk = build_walk(WalkConfig(steps=2))
    before = gc.get_threshold()
    ctl = Collecting(np.zeros(talos.n_actuated))
    simulate(ctl, walk.plant, 0.01)
    young = (before[0], before[1], NO_FULL_COLLECTION)
    assert ctl.thresholds == [young] * len(ctl.thresholds)
    assert gc.get_threshold() == before  # restored
    # the cycles left by the ticks were collected when the loop ended
    assert ctl.cycles and all(ref() is None for ref in ctl.cycles)
