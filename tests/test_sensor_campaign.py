"""The state source and the sensor scales as a campaign axis.

``SensorsTable.scaled`` against what it states (the noise's standard
deviation, the constant biases, the readings' delay), the trial's state
and scales reaching the walk's controller and sensors, the ids of the
trials written before these keys, and bad values refused before
anything runs.
"""

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

import wbc.app.push
from wbc.app.campaign.spec import (
    LATER_KEYS,
    SENSOR_KEYS,
    load_campaign,
    trial_id,
)
from wbc.app.campaign.trial import trial_walk
from wbc.app.campaign.trial_spec import TrialSpec
from wbc.app.cli import main
from wbc.app.config import WalkConfig
from wbc.app.push import PushSpec
from wbc.exceptions import InvalidConfig
from wbc.simulation.sensors import SensorModel

DT = 1e-3
ZERO = np.zeros((8, 3))


def _standing(robot, spec, seed, n):
    """``n`` readings of ``robot`` standing still at its reference."""
    sensors = SensorModel(robot, DT, seed=seed, spec=spec)
    q, v = robot.q_ref, np.zeros(robot.nv)
    sensors.reset(q, v)
    return [sensors.read(i * DT, q, v, ZERO, ZERO) for i in range(n)]


def test_noise_scale_2_doubles_the_std_of_readings_standing_still(loaded):
    robot = loaded("g1")  # its joint velocities are reported, with noise
    base = robot.description.sensors
    imu = dataclasses.replace(base.imu, gyro_bias_walk=0.0,
                              accel_bias_walk=0.0)
    base = dataclasses.replace(base, imu=imu)
    n = 4000
    scaled = base.scaled(noise=2.0)
    assert scaled.imu.gyro_noise == 2.0 * imu.gyro_noise
    reads = _standing(robot, scaled, seed=11, n=n)[1:]
    # the standard deviation of a sample is 2 x density / sqrt(period);
    # the sample standard deviation of n - 1 draws is within 5 of its own
    # standard errors, sigma / sqrt(2 (n - 1)), of it
    for name, sigma in (("gyro", imu.gyro_noise / np.sqrt(DT)),
                        ("accel", imu.accel_noise / np.sqrt(DT))):
        x = np.array([getattr(r, name) for r in reads])
        want = 2.0 * sigma
        assert np.all(np.abs(x.std(axis=0) - want)
                      < 5 * want / np.sqrt(2 * len(x))), name
    v_j = np.array([r.v_joints for r in reads])
    want = 2.0 * base.encoders.velocity_noise
    assert want > 0.0
    err = np.abs(v_j.std(axis=0) - want) / (want / np.sqrt(2 * len(v_j)))
    assert np.all(err < 5.0)


def test_bias_scale_multiplies_the_offsets_and_the_start_biases(loaded):
    robot = loaded("talos_reduced")
    quiet = dataclasses.replace(
        robot.description.sensors.scaled(noise=0.0),
        imu=dataclasses.replace(
            robot.description.sensors.scaled(noise=0.0).imu,
            gyro_bias=(0.01, -0.02, 0.0), accel_bias=(0.0, 0.05, 0.1)))
    ft = quiet.force_torque
    assert any(ft.force_offset) and any(ft.torque_offset)
    (r,) = _standing(robot, quiet.scaled(bias=4.0), seed=0, n=2)[1:]
    # no force on the feet: the sensors read their offsets alone
    for k in range(2):
        np.testing.assert_allclose(r.wrenches[k][:3],
                                   4.0 * np.array(ft.force_offset),
                                   atol=1e-12)
        np.testing.assert_allclose(r.wrenches[k][3:],
                                   4.0 * np.array(ft.torque_offset),
                                   atol=1e-12)
    # standing still: the gyroscope reads its bias alone
    np.testing.assert_allclose(r.gyro, [0.04, -0.08, 0.0], atol=1e-12)
    (r0,) = _standing(robot, quiet.scaled(bias=0.0), seed=0, n=2)[1:]
    np.testing.assert_allclose(r0.gyro, 0.0, atol=1e-12)
    np.testing.assert_allclose(r0.wrenches, 0.0, atol=1e-12)


def test_added_latency_delays_every_reading_by_that_time(loaded):
    robot = loaded("talos_reduced")
    spec = robot.description.sensors.scaled(noise=0.0, bias=0.0)
    spec = dataclasses.replace(spec, encoders=dataclasses.replace(
        spec.encoders, resolution=0.0))
    late = spec.scaled(latency=0.005)
    assert late.imu.latency == spec.imu.latency + 0.005

    def run(table):
        sensors = SensorModel(robot, DT, spec=table)
        q0 = robot.q_ref.copy()
        sensors.reset(q0, np.zeros(robot.nv))
        out = []
        for i in range(40):  # the first joint moves at 0.5 rad/s
            q, v = q0.copy(), np.zeros(robot.nv)
            q[7] += 0.5 * i * DT
            v[6] = 0.5
            forces = ZERO + [0.0, 0.0, 10.0 * i]
            out.append(sensors.read(i * DT, q, v, ZERO, forces))
        return out

    now, later = run(spec), run(late)
    shift = 5  # 5 ms of 1 ms samples
    for a, b in zip(now, later[shift:]):
        assert b.t_joints == pytest.approx(a.t_joints)
        assert b.t_imu == pytest.approx(a.t_imu)
        assert b.t_wrench == pytest.approx(a.t_wrench)
        np.testing.assert_array_equal(b.q_joints, a.q_joints)
        np.testing.assert_array_equal(b.wrenches, a.wrenches)
    # each reading is stamped 5 ms before its delivery
    assert later[20].t_joints == pytest.approx(20 * DT - 0.005)


def _sensors_of(spec):
    walk, _ = trial_walk(TrialSpec(**spec).flat())
    controller, sensors = walk._state_source()
    return walk, controller, sensors


def test_the_trials_state_and_scales_reach_the_controller_and_sensors():
    walk, ctrl, sensors = _sensors_of(dict(
        state="estimated", sensor_noise_scale=2.0, sensor_bias_scale=0.0,
        sensor_latency=0.002))
    described = walk.robot.description.sensors
    assert ctrl is not walk.controller and hasattr(ctrl, "estimate")
    assert sensors.spec.imu.gyro_noise == 2.0 * described.imu.gyro_noise
    assert sensors.spec.force_torque.force_offset == (0.0, 0.0, 0.0)
    assert sensors.spec.encoders.latency == \
        described.encoders.latency + 0.002
    rec = walk.recorder()
    walk.simulate(recorder=rec, until=0.01)
    log = rec.trimmed()
    assert "q_est" in log and len(log["q_est"]) == len(log["t"]) > 0
    # the default is the estimate; the true state reads no sensor
    assert _sensors_of({})[2] is not None
    walk, ctrl, sensors = _sensors_of(dict(state="true"))
    assert sensors is None and ctrl is walk.controller
    rec = walk.recorder()
    walk.simulate(recorder=rec, until=0.01)
    assert "q_est" not in rec.trimmed()


def test_the_new_keys_at_their_defaults_leave_every_id_unchanged():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "campaigns"
    specs = []
    for f in sorted(root.glob("*.toml")):
        specs += list(load_campaign(f).groups)
    for engine in ("pinocchio", "mujoco"):
        specs += list(PushSpec(protocol="ihmc", engine=engine,
                               state="true").campaign().groups)
    new = ("state",) + SENSOR_KEYS
    old_ones = [s for s in specs if s["state"] == "true"]
    assert len(old_ones) > 100
    for s in old_ones:
        assert all(s[k] == LATER_KEYS[k] for k in new)
        assert trial_id(s) == trial_id({k: v for k, v in s.items()
                                        if k not in new})
    # off its default a key enters the id
    one = dict(old_ones[0], state="estimated")
    assert trial_id(one) != trial_id(old_ones[0])


def test_a_state_axis_sweeps_the_sensors_on_the_estimate_only(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[campaign]\nname = "s"\n[sweep]\n'
                    'state = ["true", "estimated"]\n'
                    'sensor_noise_scale = [1.0, 2.0]\n'
                    'sensor_latency = [0.0, 0.005]\n')
    trials = load_campaign(path).grid_trials()
    # one true-state trial (it reads no sensor), four on the estimate
    states = sorted((t["state"], t["sensor_noise_scale"],
                     t["sensor_latency"]) for t in trials)
    assert states == [("estimated", n, lat) for n in (1.0, 2.0)
                      for lat in (0.0, 0.005)] + [("true", 1.0, 0.0)]


@pytest.mark.parametrize("text, message", [
    ('[sweep]\nsensor_noise_scale = [-1.0]\nstate = ["estimated"]\n',
     r"\[sweep\].*sensor_noise_scale.*>= 0"),
    ('[walk]\nstate = "guessed"\n', r"\[walk\].*state.*guessed"),
    ('[sweep]\nstate = ["true", "true"]\n', r"\[sweep\].*state"),
    ('[walk]\nsensor_latency = -0.001\nstate = "estimated"\n',
     r"\[walk\].*sensor_latency"),
    ('[walk]\nstate = "true"\n[sweep]\nsensor_bias_scale = [2.0]\n',
     r"\[sweep\] sensor_bias_scale: the sensors are read on the estimated "
     r"state only"),
])
def test_bad_sensor_axes_are_one_line(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text('[campaign]\nname = "bad"\n' + text)
    with pytest.raises(InvalidConfig, match=message) as info:
        load_campaign(path)
    assert "\n" not in str(info.value)
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--workers",
                 "0"]) == 2
    assert not out.exists()


def test_sensor_scales_are_refused_on_the_true_state():
    with pytest.raises(InvalidConfig, match=r"WalkConfig sensor_latency: "
                       r"the sensors are read on the estimated state only"):
        WalkConfig(state="true", sensor_latency=0.002)
    WalkConfig(sensor_latency=0.002)  # the default state reads them


@pytest.fixture
def nothing_runs(monkeypatch):
    """The campaign engine, faked: a bad argument must stop before it."""
    def fake(*args, **kwargs):
        raise AssertionError("run_campaign called")

    monkeypatch.setattr(wbc.app.push, "run_campaign", fake)


@pytest.mark.parametrize("argv, message", [
    (["--state", "guessed"], r"argument --state: invalid choice: "
     r"'guessed' \(choose from 'true', 'estimated'\).*"),
    (["--state", "estimated", "--doc", "x.md"],
     r"wbc push --doc: expected --protocol ihmc \(the map of the wbc "
     r"protocol is in push.md\)"),
])
def test_bad_push_states_are_one_line_and_exit_2(capsys, nothing_runs,
                                                 tmp_path, argv, message):
    out = tmp_path / "push"
    assert main(["push", "--out", str(out)] + argv) == 2
    err = capsys.readouterr().err
    assert re.fullmatch(r"wbc: error: " + message + r"\n", err), err
    assert not out.exists()


def test_a_map_on_the_estimate_has_its_own_file_beside_the_true_map(
        capsys, nothing_runs, tmp_path):
    """--doc on the estimate claims ``..._estimated.json``, not the
    true-state map: a file there that is no map stops it, one line."""
    from wbc.app import push_summary

    doc = tmp_path / "docs" / "r.md"
    true = push_summary.data_path(doc, "talos_reduced", "pinocchio")
    estimated = push_summary.data_path(doc, "talos_reduced", "pinocchio",
                                       "estimated")
    assert true.name == "push_ihmc_talos_reduced_pinocchio.json"
    assert estimated.name == "push_ihmc_talos_reduced_pinocchio_" \
        "estimated.json"
    estimated.parent.mkdir(parents=True)
    estimated.write_text("{}")
    out = tmp_path / "push"
    argv = ["push", "--protocol", "ihmc", "--state", "estimated",
            "--workers", "0", "--out", str(out), "--doc", str(doc)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.fullmatch(
        r"wbc: error: wbc push --doc: .*push_ihmc_talos_reduced_pinocchio_"
        r"estimated.json: expected a map wbc push --protocol ihmc stored "
        r"there \(its push.json\), got another file; move it away\n", err)
    estimated.unlink()
    true.write_text("{}")  # the true-state file is not this map's
    spec = PushSpec(protocol="ihmc", state="estimated")
    with pytest.raises(AssertionError, match="run_campaign called"):
        wbc.app.push.run_push(spec, out, workers=0, doc=doc)


def test_the_push_campaign_runs_on_the_state_asked():
    spec = PushSpec(protocol="ihmc", state="estimated")
    assert spec.command().endswith(" --state estimated")
    assert {g["state"] for g in spec.campaign().groups} == {"estimated"}
    assert {g["state"] for g in PushSpec().campaign().groups} == \
        {"estimated"}  # the default
    assert PushSpec(state="true").command().endswith(" --state true")


@pytest.mark.slow  # two 9 s standing walks on the estimate
def test_a_small_push_on_the_estimate_runs_and_names_its_state(tmp_path):
    import pandas as pd

    out = tmp_path / "push"
    argv = ["push", "--state", "estimated", "--directions", "1",
            "--min-impulse", "0", "--max-impulse", "10", "--resolution",
            "10", "--horizon", "0.5", "--workers", "0", "--out", str(out)]
    assert main(argv) == 0
    doc = json.loads((out / "push.json").read_text())
    assert doc["state_source"] == "estimated" and doc["plant"] == "pinocchio"
    assert "--state estimated" in doc["command"]
    rows = pd.read_parquet(out / "results.parquet")
    assert set(rows["state"]) == {"estimated"} and len(rows) == 2
    # recorded on the estimate: its errors against the truth are there
    assert rows["estimate_velocity_rms"].notna().all()
    # no push: standing on the estimate survives (judged on the truth)
    assert bool(rows.set_index("push_impulse").loc[0.0, "survived"])


def test_a_campaign_section_is_rewritten_in_place(tmp_path):
    import pandas as pd

    from wbc.app.campaign.section import markers, write_section
    from wbc.app.campaign.trial import empty_outcome

    path = tmp_path / "s.toml"
    path.write_text('[campaign]\nname = "s"\n[sweep]\n'
                    'state = ["true", "estimated"]\n'
                    'sensor_noise_scale = [1.0, 2.0]\n')
    c = load_campaign(path)
    rows = []
    for spec in c.grid_trials():
        out = dict(spec, **empty_outcome(), trial_id=trial_id(spec))
        out.update(outcome="survived", survived=True, zmp_margin_min=0.05,
                   com_rms_error_x=1e-4, com_rms_error_y=1e-3)
        if spec["state"] == "estimated":
            out["estimate_velocity_rms"] = 0.002 * spec["sensor_noise_scale"]
        rows.append(out)
    frame = pd.DataFrame(rows)
    doc = tmp_path / "d.md"
    start, end = markers("s")
    doc.write_text(f"# Title\n\nbefore\n\n{start}\nold\n{end}\n\nafter\n")
    write_section(doc, c, frame, "wbc campaign s.toml --section d.md")
    text = doc.read_text()
    assert text.startswith("# Title\n\nbefore\n\n" + start)
    assert text.endswith(end + "\n\nafter\n") and "old" not in text
    lines = [x for x in text.splitlines() if x.startswith("| ")]
    assert len(lines) == 1 + 3  # the header, one line per trial
    true_row = next(x for x in lines if "| true |" in x)
    assert true_row.startswith("| true | - | survived | 50.0 |")
    assert any(x.startswith("| estimated | 2.0 | survived |")
               and "| 4.0 |" in x for x in lines)
    write_section(doc, c, frame, "wbc campaign s.toml --section d.md")
    assert doc.read_text() == text


def test_the_map_on_the_estimate_is_stored_beside_and_compared(
        monkeypatch, tmp_path):
    """--doc with --state estimated (the trials faked: every cell holds
    up to 0.3 m/s): its own section, file and summary row, and its
    comparison with the stored true-state map."""
    import pandas as pd

    from wbc.app import push_summary
    from wbc.app.campaign.runner import CampaignRun
    from wbc.app.campaign.spec import group_id

    spec = PushSpec(protocol="ihmc", state="estimated")

    def fake(campaign, out, **kwargs):
        rows = [{"group_id": group_id(g), "push_impulse": imp,
                 "survived": imp / campaign.mass <= 0.3 + 1e-9,
                 "reason": "" if imp / campaign.mass <= 0.3 + 1e-9
                 else "fall detected", "max_tilt_after_push_deg": 1.0}
                for g in campaign.groups for imp in campaign.impulses[:5]]
        return CampaignRun(pd.DataFrame(rows), len(rows), 0, 1.0, 1, "")

    monkeypatch.setattr(wbc.app.push, "run_campaign", fake)
    doc = tmp_path / "docs" / "r.md"
    true = push_summary.data_path(doc, spec.robot, spec.engine)
    true.parent.mkdir(parents=True)
    stored = push_summary.data_path(
        Path(__file__).resolve().parents[1] / "docs" / "robustness.md",
        spec.robot, spec.engine)
    true.write_text(stored.read_text())
    wbc.app.push.run_push(spec, tmp_path / "push", workers=0, doc=doc)
    text = doc.read_text()
    saved = json.loads(push_summary.data_path(
        doc, spec.robot, spec.engine, "estimated").read_text())
    assert saved["state_source"] == "estimated"
    assert true.read_text() == stored.read_text()
    name = push_summary.section_name(spec.robot, spec.engine, "estimated")
    assert f"<!-- {name}:start -->\n## " + push_summary.section_title(
        spec.robot, spec.engine, "estimated") in text
    assert f"| {spec.robot} | {spec.engine} | estimated | 0.3 standing, " \
        "0.3 walking |" in text
    truth = json.loads(stored.read_text())
    within = sum(1 for d in truth["limits"]
                 if abs((d["survived_up_to"] or 0.0) - 0.3) <= 0.1 + 1e-9)
    assert f"Within 0.1 m/s of the true-state map: {within} of 20 cells." \
        in text
    assert text.index(f"<!-- {name}:end -->") < text.index(
        f"<!-- {name}:compared:start -->")
