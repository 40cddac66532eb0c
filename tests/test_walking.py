"""The real closed loop: controller + Pinocchio contact plant.

The four walks of issue 3 are marked slow (CI runs them); a short walk
and the loop's plumbing checks run always.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.app.config import WalkConfig
from wbc.app.outputs import MARKER
from wbc.app.walk import run_walk
from wbc.control.settings import ControllerConfig
from wbc.control.walking_controller import WalkingController
from wbc.exceptions import (
    InvalidConfig,
    InvalidState,
    QpInfeasible,
    SimulationDiverged,
)
from wbc.planning.gaits import straight_plan
from wbc.simulation.loop import FallDetector, simulate
from wbc.simulation.plant import ContactPlant
from wbc.simulation.run_file import Recorder, load_run, tick_bytes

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
    # no false steps: an unpushed walk never adapts its steps
    assert s["step_adaptations"] == 0
    # every QP solved
    assert s["qp_failures"] == 0
    assert np.all(log["qp_status"] == 0)
    if final_tolerance is not None:
        assert s["com_final_error"] < final_tolerance
        # at rest at the end
        assert np.abs(log["v"][-1]).max() < 0.05
    return s


def test_short_walk_two_steps(talos):
    # 2 steps and 1 s of settling: the inertial-torque task slows the arms'
    # posture loop, and 0.5 s after the last touchdown their shoulder rolls
    # still swing at 0.065 rad/s (0.020 after 1 s)
    result = run_walk(WalkConfig(gait="straight", steps=2, settle_time=1.0))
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


@pytest.mark.slow  # a whole walk: with the walks of the full run
def test_lower_control_rate_with_plant_substeps(talos):
    # the true state: the sensors sample at 1 kHz, faster than this tick
    result = run_walk(WalkConfig(gait="straight", steps=2, settle_time=0.2,
                                 control_dt=2e-3, state="true"))
    check_walk(result, talos)
    assert np.allclose(np.diff(result.log["t"]), 2e-3)


def test_control_dt_must_be_a_multiple(talos):
    plan = straight_plan(talos, n_steps=2)
    ctrl = WalkingController(talos, plan,
                             ControllerConfig.for_robot(talos), 1e-3)
    plant = ContactPlant(talos)
    plant.reset(*talos.reference_state())
    with pytest.raises(InvalidConfig, match="multiple of the plant's dt"):
        simulate(ctrl, plant, 0.01, control_dt=1.5e-3)
    # a recorder given must be empty and large enough
    small = Recorder(5, talos.nq, talos.nv, 8)
    with pytest.raises(InvalidConfig, match=r"Expected an empty recorder "
                       r"of >= 11 ticks, nq = 39, 8 contact points; got 5"):
        simulate(ctrl, plant, 0.01, recorder=small)
    rec = Recorder(20, talos.nq, talos.nv, 8)
    log, _ = simulate(ctrl, plant, 0.01, recorder=rec)
    assert rec.i == len(log["t"]) == 11
    assert log["q"].base is rec.arrays["q"]


def test_nan_state_is_rejected(talos):
    plan = straight_plan(talos, n_steps=2)
    ctrl = WalkingController(talos, plan,
                             ControllerConfig.for_robot(talos), 1e-3)
    q, v = talos.reference_state()
    ctrl.reset(q, v)
    v[3] = np.nan
    with pytest.raises(InvalidState, match="NaN or inf in v"):
        ctrl.step(0.0, q, v, np.zeros((8, 3)))
    with pytest.raises(InvalidState, match=r"shape \(39,\)"):
        ctrl.step(0.0, q[:10], v, np.zeros((8, 3)))


def test_unknown_controller_setting(talos):
    with pytest.raises(InvalidConfig,
                       match=r"\[controller\] gamm: unknown key"):
        ControllerConfig.for_robot(talos, {"gamm": 3.0})
    with pytest.raises(InvalidConfig,
                       match=r"\[controller.qp\] w_cmo: unknown key"):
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


def test_a_hard_push_makes_the_robot_fall_and_is_reported(talos,
                                                          tmp_path):
    """The plant is not forgiving: a 1.5 m/s shove of the base cannot be
    absorbed without stepping, the robot falls and the loop stops with a
    clear report instead of running on."""
    v0 = np.zeros(talos.nv)
    v0[0] = 1.5
    result = run_walk(WalkConfig(gait="straight", steps=2, settle_time=0.0),
                      tmp_path, plots=False, replay=False,
                      initial_velocity=v0)
    assert result.fell and result.status == "fell"
    assert result.fall_reason.startswith("fell at t")
    assert result.log["t"][-1] < result.plan.duration
    run = load_run(tmp_path)
    assert run.status == "fell" and run.meta["fell"] is True
    assert run.meta["stop_reason"] == result.fall_reason
    assert run.meta["ticks"] == len(run.t) == len(result.log["t"])
    assert result.fall_reason.startswith(
        f"fell at t = {run.meta['stop_time']:.3f} s")


@pytest.mark.slow
def test_walk_a_straight_ten_steps(talos):
    config = WalkConfig(gait="straight", steps=10, step_length=0.25)
    result = run_walk(config)
    check_walk(result, talos, final_tolerance=0.05)
    assert result.log["com"][-1, 0] - result.log["com"][0, 0] > 2.0
    # the robot keeps the plan's pace: from the first lift-off to the
    # last touchdown its CoM covers what the CoM reference covers
    log, plan = result.log, result.plan
    t0, t1 = plan.phases[1].t_start, plan.phases[-1].t_start
    span = [np.interp([t0, t1], log["t"], log[k][:, 0])
            for k in ("com", "com_ref")]
    pace, plan_pace = (np.diff(x)[0] / (t1 - t0) for x in span)
    assert pace == pytest.approx(plan_pace, rel=0.01)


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
    # refused when the controller is built, before anything runs
    with pytest.raises(InvalidGains, match="expected gamma > gamma_min"):
        WalkingController(talos, plan, low, 1e-3)
    opted = ControllerConfig.for_robot(
        talos, {"gamma": 3.0, "check_gain_condition": False})
    ctrl = WalkingController(talos, plan, opted, 1e-3)
    ctrl.reset(q, v)
    assert ctrl.centroidal.zmp_controller.gamma == 3.0


def _run_to_swing(talos):
    """A controller in the first swing of a 2-step plan, on the plant."""
    plan = straight_plan(talos, n_steps=2)
    ctrl = WalkingController(talos, plan,
                             ControllerConfig.for_robot(talos), 1e-3)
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
    assert not ctrl.state.stance[side]
    k = ["left", "right"].index(side)
    loaded = np.zeros((8, 3))
    loaded[4 * k:4 * k + 4, 2] = 0.1 * talos.mass * 9.81 / 4
    # a load felt before 80 % of the swing is not a touchdown
    ctrl.step(t, q, v, loaded)
    assert not ctrl.state.stance[side]
    # no load at the planned touchdown: the target keeps going down
    seen = []
    task = ctrl.tasks.soles[side]
    set_target = task.set_target

    def spy(transform_sole_to_world, *args, **kwargs):
        seen.append(transform_sole_to_world.translation[2])
        return set_target(transform_sole_to_world, *args, **kwargs)

    task.set_target = spy
    t_end = ph.t_end
    out = ctrl.step(t_end + 0.02, q, v, np.zeros((8, 3)))
    assert not ctrl.state.stance[side]
    assert out.swing_target[2] == pytest.approx(0.0)  # the landing point
    assert seen[-1] == pytest.approx(-ctrl.config.descent_speed * 0.02)
    # the load arrives: stance, anchored where the sole is, delay recorded
    ctrl.step(t_end + 0.03, q, v, loaded)
    assert ctrl.state.stance[side]
    assert ctrl.statistics().touchdown_delays[-1] == pytest.approx(
        0.03, abs=1e-9)


def test_touchdown_that_never_comes_is_given_up(talos):
    ctrl, plan, ph, q, v, t = _run_to_swing(talos)
    side = ph.swing_side
    late = ph.t_end + ctrl.config.max_touchdown_delay + 0.01
    ctrl.step(late, q, v, np.zeros((8, 3)))
    assert ctrl.state.stance[side]  # the fall detector decides from here


# ----------------------------------------------------------------------
# a run that stops still saves its data; a run too large is refused


def _fail_on_call(monkeypatch, cls, name, k, error):
    """Make ``cls.name`` raise ``error`` on its ``k``-th call."""
    real = getattr(cls, name)
    calls = []

    def wrapper(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == k:
            raise error
        return real(self, *args, **kwargs)

    monkeypatch.setattr(cls, name, wrapper)


SHORT = WalkConfig(gait="straight", steps=2, settle_time=0.0)


def test_a_diverged_plant_still_saves_the_run(monkeypatch, tmp_path):
    # the 40th plant step blows up: ticks 0..39 were recorded
    _fail_on_call(monkeypatch, ContactPlant, "step", 40,
                  SimulationDiverged("Plant state became non-finite"))
    with pytest.raises(SimulationDiverged,
                       match=r"^walk stopped: Plant state became non-finite"
                       r"; the run until then \(t = 0.039 s\) is in "):
        run_walk(SHORT, tmp_path, plots=True, replay=False)
    run = load_run(tmp_path)
    assert len(run.t) == 40 and run.t[-1] == pytest.approx(0.039)
    assert run.meta["ticks"] == 40
    assert run.status == "error" and run.meta["fell"] is False
    assert run.meta["stop_reason"] == (
        "SimulationDiverged: Plant state became non-finite")
    assert run.meta["stop_time"] == pytest.approx(0.039)
    assert run.meta["summary"]["duration_simulated"] == pytest.approx(0.039)
    assert np.all(np.isfinite(run["q"]))
    assert (tmp_path / "zmp_com.png").is_file()


def test_an_infeasible_qp_still_saves_the_run(monkeypatch, tmp_path):
    # the 26th controller tick fails: ticks 0..24 were recorded
    _fail_on_call(monkeypatch, WalkingController, "step", 26,
                  QpInfeasible("ProxQP: primal infeasible", 3, "H, g"))
    with pytest.raises(QpInfeasible, match="^walk stopped: ProxQP: primal "
                       r"infeasible; the run until then \(t = 0.024 s\)"
                       ) as info:
        run_walk(SHORT, tmp_path, plots=False, replay=False)
    assert (info.value.status, info.value.details) == (3, "H, g")
    run = load_run(tmp_path)
    assert len(run.t) == 25 and run.meta["ticks"] == 25
    assert run.meta["stop_reason"].startswith("QpInfeasible: ProxQP")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        MARKER, "run.json", "run.npz"]


def test_an_interrupted_run_saves_and_interrupts(monkeypatch, tmp_path):
    _fail_on_call(monkeypatch, ContactPlant, "step", 30, KeyboardInterrupt)
    with pytest.raises(KeyboardInterrupt):
        run_walk(SHORT, tmp_path, plots=False, replay=False)
    run = load_run(tmp_path)
    assert run.status == "interrupted" and len(run.t) == 30
    assert run.meta["stop_reason"] == "KeyboardInterrupt"


def test_a_run_failing_at_its_first_tick(monkeypatch, tmp_path):
    _fail_on_call(monkeypatch, WalkingController, "step", 1,
                  QpInfeasible("first tick"))
    with pytest.raises(QpInfeasible, match=r"\(no tick recorded\)"):
        run_walk(SHORT, tmp_path, plots=True, replay=False)
    run = load_run(tmp_path)
    assert run["q"].shape == (0, 39) and run.meta["stop_time"] is None
    # no figure of a run without ticks (strict JSON: null)
    assert run.meta["summary"]["com_rms_error_x"] is None


def test_a_stopped_run_without_folder_says_when(monkeypatch):
    _fail_on_call(monkeypatch, ContactPlant, "step", 5,
                  SimulationDiverged("boom"))
    with pytest.raises(SimulationDiverged,
                       match=r"^walk stopped: boom; stopped at t = 0.004 s$"):
        run_walk(SHORT)


def test_a_run_too_large_is_refused_before_the_plan_is_built(monkeypatch):
    # wbc walk --gait in-place --duration 100000: 1e8 ticks, ~134 GiB
    import wbc.app.walk as walk

    def no_plan(*args):
        raise AssertionError("the plan was built")

    monkeypatch.setattr(walk, "build_plan", no_plan)
    n = 100_001_001  # 100000 s of stepping + 1 s of settling, at 1 kHz
    with pytest.raises(InvalidConfig) as info:
        run_walk(WalkConfig(gait="in-place", duration=100000.0))
    gib = n * tick_bytes(39, 38, 8) / 2**30
    assert f"about {gib:.3g} GiB ({n} ticks" in str(info.value)
    assert "over the limit of 2 GiB" in str(info.value)


def test_a_run_over_a_given_cap_is_refused_before_it_runs(monkeypatch,
                                                         tmp_path):
    import wbc.app.walk as walk

    def no_controller(*args, **kwargs):
        raise AssertionError("the controller was built")

    monkeypatch.setattr(walk, "WalkingController", no_controller)
    with pytest.raises(InvalidConfig, match="over the limit of 0.000977 GiB"):
        run_walk(SHORT, tmp_path, max_run_bytes=1024 ** 2)
    assert list(tmp_path.iterdir()) == []


def test_a_stopped_run_that_cannot_be_saved_raises_its_stop(monkeypatch,
                                                            tmp_path):
    import wbc.app.walk as walk

    def full_disk(*args):
        raise OSError("No space left on device")

    monkeypatch.setattr(walk, "write_run", full_disk)
    _fail_on_call(monkeypatch, ContactPlant, "step", 5,
                  SimulationDiverged("boom"))
    with pytest.warns(UserWarning, match="could not be saved in .*: No "
                      "space left"), pytest.raises(
            SimulationDiverged, match="^walk stopped: boom; stopped at t"):
        run_walk(SHORT, tmp_path)


def test_the_controller_and_its_parts_keep_their_state_private(talos):
    """No public instance attribute on the controller or its parts: what
    others read of them is a read-only property (or a method)."""
    plan = straight_plan(talos, n_steps=2)
    ctrl = WalkingController(talos, plan,
                             ControllerConfig.for_robot(talos), 1e-3)
    q, v = talos.reference_state()
    forces = np.zeros((8, 3))
    forces[:, 2] = ctrl.weight / 8
    for k in range(3):
        ctrl.step(k * ctrl.dt, q, v, forces)
    parts = [ctrl, ctrl.state, ctrl.tasks, ctrl.centroidal,
             ctrl._gait, ctrl._adapter, ctrl._angular, ctrl._orientation,
             ctrl._servo_lag, ctrl._qp_recovery,
             ctrl.centroidal.zmp_controller]
    for part in parts:
        names = getattr(part, "__dict__", {}) or {
            n: None for n in getattr(part, "__slots__", ())}
        public = [n for n in names if not n.startswith("_")]
        assert public == [], type(part).__name__
    for name in ("robot", "config", "qp", "tasks", "state", "centroidal",
                 "omega2", "weight"):
        with pytest.raises(AttributeError):
            setattr(ctrl, name, None)
    for name in ("gamma", "dt", "clamp_to_support", "windup_reset",
                 "generator_bounded"):
        with pytest.raises(AttributeError):
            setattr(ctrl.centroidal.zmp_controller, name, None)
    with pytest.raises(AttributeError):
        ctrl.state.swing_side = "left"
