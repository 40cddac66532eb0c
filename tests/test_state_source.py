"""What the controller measures: the plant's state, or sensors alone.

With the state source ``estimated`` the loop hands the controller the
robot's sensor readings and nothing of the plant's state: no base
position, no base velocity, no per-corner forces.
"""

import dataclasses
import inspect

import numpy as np
import pytest

from wbc.app.cli import main
from wbc.app.config import WalkConfig, read_config_file
from wbc.control.measurement import SensorReadings
from wbc.control.outputs import ControlOutput
from wbc.control.sensed_controller import SensedController
from wbc.exceptions import InvalidConfig
from wbc.simulation.loop import StateNoise, simulate
from wbc.simulation.plants import make_plant
from wbc.simulation.run_file import Recorder
from wbc.simulation.sensors import SensorModel


def test_sensor_readings_hold_no_base_state_nor_corner_forces():
    fields = set(SensorReadings._fields)
    assert fields == {"t_imu", "gyro", "accel", "t_joints", "q_joints",
                      "v_joints", "t_wrench", "wrenches"}
    params = list(inspect.signature(SensedController.step).parameters)
    assert params == ["self", "t", "readings"]


class _Recording:
    """A controller on readings that records what it was given."""

    def __init__(self, nj):
        self.given, self.nj = [], nj
        self.estimate = None

    def reset(self, q, v):
        pass

    def step(self, t, *args):
        self.given.append(args)
        self.estimate = _Estimate(self.nj)
        return _output(self.nj)

    def time_with(self, timer):
        pass


class _Estimate:
    def __init__(self, nj):
        self.q = np.zeros(nj + 7)
        self.v = np.zeros(nj + 6)
        self.contact = np.ones(2)
        self.trusted = np.ones(2)


def _output(nj):
    two = ("zmp_ref", "zmp_cmd", "zmp_raw", "com_ref_vel", "com_ref_acc",
           "com_des_vel", "com_des_acc")
    values = {f.name: np.zeros(2 if f.name in two else 3)
              for f in dataclasses.fields(ControlOutput)}
    values.update(tau=np.zeros(nj), stance={"left": True, "right": True},
                  qp_time=0.0, qp_status=0, qp_iterations=0,
                  zmp_extension=0)
    return ControlOutput(**values)


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
def test_the_controller_is_given_the_sensors_readings_alone(talos, engine):
    plant = make_plant(engine, talos)
    sensors = SensorModel(talos, plant.dt, spec=talos.description.sensors)
    ctrl = _Recording(talos.nv - 6)
    log, _ = simulate(ctrl, plant, 0.004, sensors=sensors)
    assert len(ctrl.given) == 5
    for args, q, v in zip(ctrl.given, log["q"], log["v"]):
        assert len(args) == 1 and isinstance(args[0], SensorReadings)
        arrays = [np.ravel(a) for a in args[0] if isinstance(a, np.ndarray)]
        for truth in (q[:7], v[:6], log["contact_forces"][0].ravel()):
            assert not any(a.shape == truth.shape and np.allclose(a, truth)
                           for a in arrays)
    # the recorder keeps the truth and the estimate side by side
    assert {"q", "v", "q_est", "v_est", "contact_est"} <= set(log)


def test_the_true_state_records_no_estimate(talos):
    rec = Recorder(3, talos.nq, talos.nv, 8)
    assert "q_est" not in rec.arrays
    assert "q_est" in Recorder(3, talos.nq, talos.nv, 8,
                               estimated=True).arrays


def test_state_noise_and_sensors_are_refused_together(talos):
    plant = make_plant("pinocchio", talos)
    sensors = SensorModel(talos, plant.dt)
    with pytest.raises(InvalidConfig, match="state noise or sensors"):
        simulate(_Recording(talos.nv - 6), plant, 0.002, sensors=sensors,
                 noise=StateNoise(q_std=0.01))


def test_the_state_source_is_a_setting(tmp_path):
    assert WalkConfig().state == "estimated"  # the robot's sensors
    assert dataclasses.replace(WalkConfig(), state="true").state == "true"
    with pytest.raises(InvalidConfig, match="state"):
        WalkConfig(state="guessed")
    path = tmp_path / "c.toml"
    path.write_text('[state]\nsource = "true"\n')
    assert read_config_file(path).state.source == "true"
    path.write_text('[state]\n')
    assert read_config_file(path).state.source == "estimated"
    path.write_text('[state]\nsource = "guessed"\n')
    with pytest.raises(InvalidConfig, match=r"\[state\].*source"):
        read_config_file(path)


class _OnState(_Recording):
    """A controller on the true state (no ``estimate``)."""

    def __init__(self, nj):
        super().__init__(nj)
        del self.estimate


def test_a_controller_of_the_other_state_source_is_refused(talos):
    plant = make_plant("pinocchio", talos)
    sensors = SensorModel(talos, plant.dt)
    on_state, on_readings = _OnState(talos.nv - 6), _Recording(talos.nv - 6)
    with pytest.raises(InvalidConfig, match="Expected a SensedController"):
        simulate(on_state, plant, 0.002, sensors=sensors)
    with pytest.raises(InvalidConfig, match="Expected a Controller"):
        simulate(on_readings, plant, 0.002)
    assert on_state.given == on_readings.given == []


def test_a_robot_without_sensors_is_refused_on_the_default_state(
        tmp_path, monkeypatch):
    """The estimate is the default: a description with no ``[sensors]``
    is refused before anything runs, one line naming its file; the true
    state runs it."""
    from pathlib import Path

    talos = (Path(__file__).resolve().parents[1] / "robots"
             / "talos_reduced.toml").read_text()
    cut = talos.index("[sensors.imu]")
    text = talos[:cut].replace('name = "talos_reduced"', 'name = "blind"')
    (tmp_path / "blind.toml").write_text(text)
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
    with pytest.raises(InvalidConfig, match=r"robot 'blind' has no "
                       r"\[sensors\] table in .*blind.toml"):
        WalkConfig(robot="blind")
    assert WalkConfig(robot="blind", state="true").state == "true"
    out = tmp_path / "out"
    assert main(["walk", "--robot", "blind", "--out", str(out)]) == 2
    assert not out.exists()


def test_the_joint_state_noise_is_refused_on_the_estimate(tmp_path):
    """The state noise perturbs the true state the controller reads; on
    the estimate the sensors carry their own: refused before any run."""
    with pytest.raises(InvalidConfig, match=r"WalkConfig noise_q: the "
                       r"joint-state noise is of the true state only"):
        WalkConfig(noise_q=1e-3)
    assert WalkConfig(noise_q=1e-3, state="true").noise_q == 1e-3
    out = tmp_path / "out"
    assert main(["walk", "--noise-v", "0.01", "--out", str(out)]) == 2
    assert not out.exists()
