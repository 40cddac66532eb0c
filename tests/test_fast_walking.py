"""Talos walks at 0.5 m/s from a velocity command, on both plants.

The walk of issue 20: ``wbc walk --gait velocity --command 0:0.5,0,0
--command 10:0,0,0 --duration 14``.
The velocity mode picks the step timing for the speed (the cadence rule,
:class:`wbc.planning.velocity.Cadence`); the walk must meet the criteria of
docs/walking.md (wbc.app.report CRITERIA: no fall, COM errors, slip, tilt,
friction cones, ZMP margin >= 10 mm, torques <= 95 % of their limits), end
without a limit warning, and cover the commanded speed.
"""

from __future__ import annotations

import numpy as np
import pytest

from wbc.app.config import WalkConfig
from wbc.app.report import limit_warnings, missed_criteria
from wbc.app.walk import run_walk
from wbc.planning.velocity import VelocityCommand

#: Command start and stop, in [s], and the speed asked, in [m/s].
START, STOP, SPEED = 0.0, 10.0, 0.5
#: Tolerance of the mean forward speed over whole steps, relative.
SPEED_TOLERANCE = 0.05


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_talos_walks_at_half_a_metre_per_second(plant):
    # on the true state, as the figures of docs/walking.md (the estimate's
    # are in docs/estimation.md: a swing of 0.575 s there on MuJoCo)
    config = WalkConfig(gait="velocity", duration=14.0, plant=plant,
                        commands=((START, VelocityCommand(SPEED, 0.0, 0.0)),
                                  (STOP, VelocityCommand())),
                        state="true")
    res = run_walk(config)
    assert not res.fell, res.fall_reason
    assert missed_criteria(res) == []
    assert limit_warnings(res, config.robot) == []
    assert res.summary["zmp_margin_min"] >= 0.01
    # the cadence chose the fastest timing: 0.6 s swings, 0.1 s double
    # support (swings measured from the controller's contact states)
    t, com = res.log["t"], res.log["com"]
    single = res.log["stance"].sum(axis=1) == 1
    edges = np.flatnonzero(np.diff(single.astype(int)))
    starts, ends = t[edges[::2] + 1], t[edges[1::2] + 1]
    swings = ends - starts[:len(ends)]
    assert len(swings) >= 8
    assert np.median(swings) == pytest.approx(0.6, abs=0.02)
    assert np.median(starts[1:len(ends)] - ends[:-1]) == pytest.approx(
        0.1, abs=0.02)
    # the CoM's mean speed over whole steps, from the second lift-off to
    # the lift-off before the stop
    t0, t1 = starts[1], starts[starts < STOP][-1]
    x = np.interp([t0, t1], t, com[:, 0])
    assert (x[1] - x[0]) / (t1 - t0) == pytest.approx(SPEED,
                                                      rel=SPEED_TOLERANCE)
