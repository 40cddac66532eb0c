"""The contact observer against the contact plant's forces.

The soles' loads read from the dynamics' residual
(:mod:`wbc.control.contact_observer`) of a walk recorded in the
Pinocchio contact plant, fed with the plant's true state and the torques
the controller sent, against the plant's own per-sole contact forces.
"""

import numpy as np
import pytest

from wbc.control.contact_observer import ContactObserver
from wbc.control.settings import ControllerConfig, EstimatorConfig
from wbc.control.tick import make_tick
from wbc.geometry import GRAVITY


@pytest.fixture(scope="module")
def replayed(recorded_walk, talos):
    """Observed and plant vertical sole forces over the recorded walk
    (Talos, the default settings: the controller's armature)."""
    log = recorded_walk.log
    model = talos.model.copy()
    model.armature[6:] += np.broadcast_to(
        np.asarray(ControllerConfig().armature, dtype=float),
        (model.nv - 6,))
    tick = make_tick(model)
    t = log["t"]
    dt = float(t[1] - t[0])
    obs = ContactObserver(talos, EstimatorConfig().observer_gain, dt)
    observed = np.zeros((len(t), 2))
    for k in range(1, len(t)):
        tick.update(log["q"][k - 1], log["v"][k - 1])
        obs.update(tick, log["v"][k - 1], log["v"][k], log["tau"][k - 1])
        observed[k] = obs.wrenches[:, 2]
    fz = log["contact_forces"][..., 2]
    n = fz.shape[1] // 2
    plant = np.stack([fz[:, :n].sum(axis=1), fz[:, n:].sum(axis=1)], axis=1)
    return talos.mass * GRAVITY, t, observed, plant


def test_a_stance_sole_carries_what_the_plant_says(replayed):
    weight, t, observed, plant = replayed
    settled = t > 0.1  # the filter's start (its time constant 10 ms)
    err = np.abs(observed - plant)[settled]
    # the residual's filter lags a changing load: within 5 % of the weight
    # at the median tick and 15 % at the worst
    assert np.median(err) < 0.05 * weight, np.median(err) / weight
    assert np.percentile(err, 99) < 0.15 * weight


def test_a_sole_in_the_air_is_seen_unloaded_and_its_landing_within_ms(
        replayed):
    weight, t, observed, plant = replayed
    limit = EstimatorConfig().observer_force * weight
    air = plant < 1.0
    for k in range(2):
        # the swing, away from its lift-off and landing (the filter's lag)
        lag = np.convolve(~air[:, k], np.ones(41), "same") > 0
        assert np.all(observed[air[:, k] & ~lag, k] < limit)
    # each landing (the plant's load from 0 to above the threshold, and
    # held there for 20 ms: a one-tick impact before a bounce is not one)
    # is seen within 20 ms
    landings = 0
    for k in range(2):
        loaded = plant[:, k] > limit
        held = np.convolve(loaded, np.ones(20), "full")[19:] == 20
        for i in np.flatnonzero(~held[:-1] & held[1:]) + 1:
            if t[i] < 0.1 or not air[max(i - 300, 0):i, k].any():
                continue
            landings += 1
            seen = np.flatnonzero(observed[i:, k] > limit)
            assert len(seen) and seen[0] <= 20, (t[i], seen[:1])
    assert landings >= 2
