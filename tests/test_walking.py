"""The real closed loop: controller + Pinocchio contact plant.

The four walks of issue 3 are marked slow (CI runs them); a short walk
and the loop's plumbing checks run always.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.app.config import WalkConfig
from wbc.app.walk import run_walk
from wbc.control.walking_controller import ControllerConfig, WalkingController
from wbc.exceptions import InvalidConfig, InvalidState
from wbc.planning.gaits import straight_plan
from wbc.simulation.loop import FallDetector, simulate
from wbc.simulation.plant import ContactPlant

MU = 0.8


def check_walk(result, robot, final_tolerance=None):
    """Acceptance checks shared by every walk (issue 3)."""
    s, log = result.summary, result.log
    assert not result.fell, result.fall_reason
    assert np.all(np.isfinite(log["tau"]))
    assert np.all(np.isfinite(log["q"]))
    # COG tracking
    assert s["com_rms_error_x"] < 0.02
    assert s["com_rms_error_y"] < 0.02
    # contacts: no slip beyond 5 mm, no tilt beyond 2 degrees
    assert s["max_sole_slip"] < 5e-3
    assert s["max_sole_tilt_deg"] < 2.0
    # measured forces inside the friction cones, unilateral
    f = log["contact_forces"]
    assert np.all(f[..., 2] >= 0.0)
    ft = np.linalg.norm(f[..., :2], axis=-1)
    assert np.all(ft <= MU * f[..., 2] + 1e-9)
    # torques within the URDF limits
    assert np.all(np.abs(log["tau"]) <= robot.tau_max * (1 + 1e-9))
    # every QP solved
    assert s["qp_failures"] == 0
    assert np.all(log["qp_status"] == 0)
    if final_tolerance is not None:
        assert s["com_final_error"] < final_tolerance
        # at rest at the end
        assert np.abs(log["v"][-1]).max() < 0.05
    return s


def test_short_walk_two_steps(talos):
    result = run_walk(WalkConfig(gait="straight", steps=2,
                                 settle_time=0.5))
    check_walk(result, talos, final_tolerance=0.05)
    log = result.log
    # the robot moved forward by the plan's final foothold advance
    assert log["com"][-1, 0] - log["com"][0, 0] > 0.2
    # the swing feet really lifted: each foot carried zero force at times
    npf = log["contact_forces"].shape[1] // 2
    fn = log["contact_forces"][..., 2]
    assert np.any(fn[:, :npf].sum(axis=1) == 0.0)
    assert np.any(fn[:, npf:].sum(axis=1) == 0.0)
    # measured ZMP inside the support polygon (margin >= 0) once settled
    assert result.summary["zmp_margin_median"] > 0.01


def test_lower_control_rate_with_plant_substeps(talos):
    result = run_walk(WalkConfig(gait="straight", steps=2, settle_time=0.2,
                                 control_dt=2e-3))
    check_walk(result, talos)
    assert np.allclose(np.diff(result.log["t"]), 2e-3)


def test_control_dt_must_be_a_multiple(talos):
    plan = straight_plan(talos, n_steps=2)
    ctrl = WalkingController(talos, plan)
    plant = ContactPlant(talos)
    plant.reset(*talos.reference_state())
    with pytest.raises(InvalidConfig, match="multiple of the plant's dt"):
        simulate(ctrl, plant, 0.01, control_dt=1.5e-3)


def test_nan_state_is_rejected(talos):
    plan = straight_plan(talos, n_steps=2)
    ctrl = WalkingController(talos, plan)
    q, v = talos.reference_state()
    ctrl.reset(q, v)
    v[3] = np.nan
    with pytest.raises(InvalidState, match="NaN or inf in v"):
        ctrl.step(0.0, q, v, np.zeros((8, 3)))
    with pytest.raises(InvalidState, match=r"shape \(39,\)"):
        ctrl.step(0.0, q[:10], v, np.zeros((8, 3)))


def test_unknown_controller_setting(talos):
    with pytest.raises(InvalidConfig, match="Unknown controller setting"):
        ControllerConfig.for_robot(talos, {"gamm": 3.0})
    with pytest.raises(InvalidConfig, match="Unknown QP setting"):
        ControllerConfig.for_robot(talos, {"qp": {"w_cmo": 3.0}})


def test_fall_detector():
    fd = FallDetector(1.0)
    q = np.zeros(7)
    q[2], q[6] = 1.0, 1.0
    assert fd.check(q) == ""
    q[2] = 0.5
    assert "below 60%" in fd.check(q)
    q[2] = 1.0
    quat = pin.Quaternion(pin.utils.rpyToMatrix(math.radians(35), 0, 0))
    q[3:7] = quat.coeffs()
    assert "tilt 35.0 deg" in fd.check(q)


def test_a_hard_push_makes_the_robot_fall_and_is_reported(talos):
    """The plant is not forgiving: a 1.5 m/s shove of the base cannot be
    absorbed without stepping, the robot falls and the loop stops with a
    clear report instead of running on."""
    v0 = np.zeros(talos.nv)
    v0[0] = 1.5
    result = run_walk(WalkConfig(gait="straight", steps=2, settle_time=0.0),
                      plots=False, replay=False, initial_velocity=v0)
    assert result.fell
    assert result.fall_reason.startswith("fell at t")
    assert result.log["t"][-1] < result.plan.duration


@pytest.mark.slow
def test_walk_a_straight_ten_steps(talos):
    config = WalkConfig(gait="straight", steps=10, step_length=0.25)
    result = run_walk(config)
    plan_pace = 0.25 / (result.plan.phases[1].duration
                        + result.plan.phases[2].duration)
    assert plan_pace >= 0.2
    check_walk(result, talos, final_tolerance=0.05)
    assert result.log["com"][-1, 0] - result.log["com"][0, 0] > 2.0


@pytest.mark.slow
def test_walk_b_turn_ninety_degrees(talos):
    result = run_walk(WalkConfig(gait="turn", steps=10,
                                 turn_angle=math.pi / 2))
    check_walk(result, talos, final_tolerance=0.05)
    q = result.log["q"][-1]
    R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    assert math.degrees(math.atan2(R[1, 0], R[0, 0])) == pytest.approx(
        90.0, abs=5.0)


@pytest.mark.slow
def test_walk_c_twenty_seconds_in_place(talos):
    result = run_walk(WalkConfig(gait="in-place", duration=20.0))
    check_walk(result, talos)
    assert result.log["t"][-1] >= 20.0


@pytest.mark.slow
def test_walk_d_paper_gait(talos):
    result = run_walk(WalkConfig(gait="paper", steps=10))
    check_walk(result, talos)


def test_gains_outside_19_need_an_explicit_opt_out(talos):
    from wbc.exceptions import InvalidGains

    plan = straight_plan(talos, n_steps=2)
    q, v = talos.reference_state()
    low = ControllerConfig.for_robot(talos, {"gamma": 3.0})
    with pytest.raises(InvalidGains, match="expected gamma > gamma_min"):
        WalkingController(talos, plan, low).reset(q, v)
    opted = ControllerConfig.for_robot(
        talos, {"gamma": 3.0, "check_gain_condition": False})
    ctrl = WalkingController(talos, plan, opted)
    ctrl.reset(q, v)
    assert ctrl.zmp_controller.gamma == 3.0


def _run_to_swing(talos):
    """A controller in the first swing of a 2-step plan, on the plant."""
    plan = straight_plan(talos, n_steps=2)
    ctrl = WalkingController(talos, plan)
    plant = ContactPlant(talos, armature=ctrl.config.armature)
    plant.reset(*talos.reference_state())
    ph = plan.phases[1]
    assert ph.kind == "single"
    q, v, f = plant.q, plant.v, plant.contact_forces
    t = 0.0
    while t < ph.t_start + 0.5 * ph.duration:
        out = ctrl.step(t, q, v, f)
        res = plant.step(out.tau)
        q, v, f = res.q, res.v, res.contact_forces
        t += 1e-3
    return ctrl, plan, ph, q, v, t


def test_touchdown_is_confirmed_by_measured_force(talos):
    ctrl, plan, ph, q, v, t = _run_to_swing(talos)
    side = ph.swing_side
    assert not ctrl.stance[side]
    k = ["left", "right"].index(side)
    loaded = np.zeros((8, 3))
    loaded[4 * k:4 * k + 4, 2] = 0.1 * talos.mass * 9.81 / 4
    # a load felt before 80 % of the swing is not a touchdown
    ctrl.step(t, q, v, loaded)
    assert not ctrl.stance[side]
    # no load at the planned touchdown: the target keeps going down
    seen = []
    solve = ctrl.qp.solve

    def spy(targets):
        if targets.swing_transform is not None:
            seen.append(targets.swing_transform.translation[2])
        return solve(targets)

    ctrl.qp.solve = spy
    t_end = ph.t_end
    out = ctrl.step(t_end + 0.02, q, v, np.zeros((8, 3)))
    assert not ctrl.stance[side]
    assert out.swing_target[2] == pytest.approx(0.0)  # the landing point
    assert seen[-1] == pytest.approx(-ctrl.config.descent_speed * 0.02)
    # the load arrives: stance, anchored where the sole is, delay recorded
    ctrl.step(t_end + 0.03, q, v, loaded)
    assert ctrl.stance[side]
    assert ctrl.touchdown_delays[-1] == pytest.approx(0.03, abs=1e-9)


def test_touchdown_that_never_comes_is_given_up(talos):
    ctrl, plan, ph, q, v, t = _run_to_swing(talos)
    side = ph.swing_side
    late = ph.t_end + ctrl.config.max_touchdown_delay + 0.01
    ctrl.step(late, q, v, np.zeros((8, 3)))
    assert ctrl.stance[side]  # the fall detector decides from here
