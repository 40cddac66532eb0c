"""The rule of the torso orientation recovery, tick by tick (no plant).

``[controller.orientation_recovery] weight``: the torso and base tasks
weigh that much while the measured capture point is inside the support
polygon, their ``[controller.qp]`` weights while it is outside. The
strategy against that rule, then one controller tick: the weights it
gives reach the QP's tasks. The pushes it holds are in
``tests/test_push_recovery.py`` (slow).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.control.recovery import OrientationRecovery
from wbc.control.settings import ControllerConfig, OrientationRecoveryConfig
from wbc.control.walking_controller import WalkingController
from wbc.geometry import signed_margin
from wbc.planning import gaits

#: A square support 0.2 m wide about the origin, ccw.
SQUARE = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])


@pytest.mark.parametrize("dcom, inside", [
    ((0.0, 0.0), True), ((0.2, 0.1), True),      # xi = (0.06, 0.03)
    ((0.4, 0.0), False), ((0.0, -0.34), False),  # xi beyond an edge
    ((-0.3, 0.3), True)])                        # xi = (-0.09, 0.09)
def test_the_weights_follow_the_capture_point(dcom, inside):
    """xi = c + dc / omega against the polygon: the recovery's weight
    inside, the QP's own outside."""
    omega = math.sqrt(9.81 / 0.87)
    rec = OrientationRecovery(OrientationRecoveryConfig(weight=500.0),
                              50.0, 40.0)
    assert rec.enabled
    com, dcom = np.zeros(3), np.array([*dcom, 0.0])
    xi = com[:2] + dcom[:2] / omega
    assert (signed_margin(xi, SQUARE) > 0.0) == inside
    w = rec.weights(com, dcom, omega, SQUARE)
    assert w == ((500.0, 500.0) if inside else (50.0, 40.0))
    assert rec.recovering == inside


def test_a_zero_weight_is_off():
    assert not OrientationRecovery(OrientationRecoveryConfig(weight=0.0),
                                   50.0, 50.0).enabled


def _tick(talos, controller, base_velocity):
    """One tick standing on both feet with the base (and so the whole
    robot) moving at ``base_velocity`` [m/s]; the controller and the
    measured capture point."""
    plan = gaits.in_place_plan(
        talos, duration=4.0, timing=gaits.Timing(initial_double_support=3.0))
    config = ControllerConfig.for_robot(talos).updated(
        {"step_adaptation": {"enabled": False}, **controller})
    ctl = WalkingController(talos, plan, config, 1e-3)
    q, v = talos.reference_state()
    ctl.reset(q, v)
    v = v.copy()
    v[:2] = base_velocity
    forces = np.zeros((8, 3))
    forces[:, 2] = ctl.weight / 8
    ctl.step(0.0, q, v, forces)
    com, dcom = ctl.qp.measured_com()
    xi = com[:2] + dcom[:2] / math.sqrt(ctl.omega2)
    return ctl, xi


def test_raised_while_the_capture_point_is_in_the_support(talos):
    ctl, xi = _tick(talos, {}, (0.0, 0.0))
    assert signed_margin(xi, ctl.state.support_polygon()) > 0.0
    w = ctl.config.orientation_recovery.weight
    assert w > ctl.config.qp.w_torso
    assert ctl.tasks.torso.weight == pytest.approx(w)
    assert ctl.tasks.base.weight == pytest.approx(w)


@pytest.mark.parametrize("velocity", [(0.8, 0.0), (-0.8, 0.0), (0.0, 0.8),
                                      (0.0, -0.8)])
def test_qp_weights_while_the_capture_point_is_outside(talos, velocity):
    """0.8 m/s puts the capture point 0.24 m from the COG: beyond the
    soles in every direction. The QP keeps its own weights there (the
    hip strategy)."""
    ctl, xi = _tick(talos, {}, velocity)
    assert signed_margin(xi, ctl.state.support_polygon()) < 0.0
    assert ctl.tasks.torso.weight == pytest.approx(ctl.config.qp.w_torso)
    assert ctl.tasks.base.weight == pytest.approx(ctl.config.qp.w_base)


def test_off_leaves_the_qp_weights(talos):
    ctl, _ = _tick(talos, {"orientation_recovery": {"weight": 0.0}},
                   (0.0, 0.0))
    assert ctl.tasks.torso.weight == pytest.approx(ctl.config.qp.w_torso)
    assert ctl.tasks.base.weight == pytest.approx(ctl.config.qp.w_base)


def test_a_given_weight_reaches_the_tasks(talos):
    ctl, _ = _tick(talos, {"orientation_recovery": {"weight": 120.0}},
                   (0.0, 0.0))
    assert ctl.tasks.torso.weight == pytest.approx(120.0)
    assert ctl.tasks.base.weight == pytest.approx(120.0)
