"""Outputs that describe the walk that happened, inputs refused up front.

The output folder checked before the run and written whole or not at
all; pushes, commands and frames checked before the simulation; the
footholds actually taken and the pushes in run.json and the plots; the
end state and the tick times reported as they were.
"""

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from wbc.app.cli import main
from wbc.app.config import Push, WalkConfig, push_frame
from wbc.app.outputs import MARKER, claim_output, read_marker
from wbc.app.report import fixed
from wbc.app.walk import build_walk, run_walk
from wbc.exceptions import InvalidConfig
from wbc.model.robot import SIDES
from wbc.planning.velocity import VelocityCommand
from wbc.simulation.footholds import taken_footholds
from wbc.simulation.metrics import _final_com_speed


def _cli(capsys, *argv):
    code = main(list(argv))
    return code, capsys.readouterr()


# ---------------------------------------------------------------- out dir
def test_out_dir_checks_name_no_file_no_unwritable(tmp_path):
    with pytest.raises(InvalidConfig, match=r"--out: expected a folder "
                       r"name, got ''"):
        claim_output("", "walk")
    f = tmp_path / "a_file"
    f.write_text("x")
    with pytest.raises(InvalidConfig, match=r"expected a folder, got an "
                       r"existing file"):
        claim_output(f, "walk")
    with pytest.raises(InvalidConfig, match=r"expected a folder path, but "
                       r".*a_file is a file"):
        claim_output(f / "sub" / "run", "walk")
    with pytest.raises(InvalidConfig, match=r"cannot be written"):
        claim_output("/proc/wbc_run", "walk")  # procfs takes no folder
    fresh = tmp_path / "new" / "run"
    assert claim_output(fresh, "walk").path == fresh
    assert not (tmp_path / "new").exists()  # nothing created
    assert list(tmp_path.iterdir()) == [f]


def test_cli_bad_out_is_one_line_and_exit_2_before_the_run(tmp_path,
                                                            capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    for out in (str(f), "", str(f / "sub")):
        code, cap = _cli(capsys, "walk", "--steps", "2", "--out", out)
        assert code == 2
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("wbc: error: --out")
        assert "walk:" not in cap.err  # no progress bar: nothing ran
    assert f.read_text() == "x"


def test_a_failed_writer_removes_nothing_it_did_not_write(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(RuntimeError):
        with claim_output(out, "walk").open() as folder:
            (folder / "run.json").write_text("{}")
            raise RuntimeError("writer failed")
    # what it wrote is listed as its own: a later --force replaces it
    (out / "notes.txt").write_text("mine")
    assert read_marker(out)["walk"]["files"] == ["run.json"]
    with claim_output(out, "walk", force=True).open() as folder:
        assert not (folder / "run.json").exists()  # the earlier run's
        (folder / "run.npz").write_text("x")
    assert sorted(p.name for p in out.iterdir()) == [
        MARKER, "notes.txt", "run.npz"]
    assert (out / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.slow  # a whole walk: with the walks of the full run
def test_ctrl_c_while_writing_views_keeps_the_run_whole(tmp_path,
                                                         monkeypatch):
    import wbc.views.replay as replay

    def interrupted(run_dir, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(replay, "write_replay_html", interrupted)
    out = tmp_path / "run"
    with pytest.warns(UserWarning, match=r"interrupted while writing the "
                      r"views: run.npz and run.json are whole, not "
                      r"written: replay"):
        with pytest.raises(KeyboardInterrupt):
            run_walk(WalkConfig(steps=2, settle_time=0.0), out_dir=out,
                     plots=False, replay=True)
    assert sorted(p.name for p in out.iterdir()) == [
        MARKER, "run.json", "run.npz"]
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "completed" and meta["ticks"] > 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


# --------------------------------------------------------- pushes, frames
def test_push_after_the_end_of_the_walk_is_refused(capsys):
    code, cap = _cli(capsys, "walk", "--steps", "2", "--push", "60:30:0",
                     "--no-plots", "--no-replay")
    assert code == 2
    assert "push at t = 60 s of 30 N s: expected a start before the " \
           "walk's end at" in cap.err


def test_push_beyond_the_physical_bound_is_refused(talos):
    dv_max = 3.0
    ok = Push(t=1.0, impulse=0.99 * dv_max * talos.mass)
    build_walk(WalkConfig(steps=2, pushes=(ok,)), robot=talos)
    big = Push(t=1.0, impulse=1e9)
    with pytest.raises(InvalidConfig, match=r"expected at most 3 m/s of "
                       r"velocity change for the 90.3 kg robot \(271 N s\)"
                       r", got 1.11e\+07 m/s"):
        build_walk(WalkConfig(steps=2, pushes=(big,)), robot=talos)


def test_frame_aliases_are_the_same_for_every_command(talos):
    desc = talos.description
    assert push_frame(desc, "") == desc.base_frame
    assert push_frame(desc, "pelvis") == desc.base_frame
    assert push_frame(desc, "torso") == desc.torso_frame == "torso_2_link"
    assert push_frame(desc, "arm_left_4_link") == "arm_left_4_link"
    walk = build_walk(WalkConfig(steps=2, pushes=(
        Push(t=1.0, impulse=10.0, frame="torso"),)), robot=talos)
    (push,) = walk.plant._pushes
    assert push.frame_id == talos.model.getFrameId("torso_2_link")
    with pytest.raises(InvalidConfig, match=r"unknown frame 'chest'; "
                       r"expected one of \['base', 'pelvis', 'torso'\] or "
                       r"a body frame of talos_reduced"):
        build_walk(WalkConfig(steps=2, pushes=(
            Push(t=1.0, impulse=10.0, frame="chest"),)), robot=talos)


def test_negative_option_values_reach_their_own_check(capsys):
    code, cap = _cli(capsys, "walk", "--push", "-1:30:0")
    assert code == 2
    assert "expected one argument" not in cap.err
    assert "push '-1:30:0'" in cap.err and ">= 0" in cap.err


# ------------------------------------------------------------- commands
def _cmd(t, vx=0.2):
    return (t, VelocityCommand(vx, 0.0, 0.0))


@pytest.mark.parametrize("kwargs, message", [
    ({"gait": "straight", "commands": (_cmd(0.5),)},
     r"velocity commands drive the velocity gait only \(--gait velocity\)"
     r", got 1 with the straight gait"),
    ({"gait": "velocity", "commands": (_cmd(2.0), _cmd(1.0))},
     r"expected strictly increasing times, got 1 s after 2 s"),
    ({"gait": "velocity", "commands": (_cmd(1.0), _cmd(1.0, 0.3))},
     r"expected strictly increasing times, got 1 s after 1 s"),
    ({"gait": "velocity", "duration": 5.0, "commands": (_cmd(6.0),)},
     r"expected every command before the walk's duration 5 s, got one "
     r"at 6 s"),
])
def test_careless_velocity_commands_are_refused(kwargs, message):
    with pytest.raises(InvalidConfig, match=message):
        WalkConfig(**kwargs)


def test_cli_command_with_another_gait_is_refused(capsys):
    code, cap = _cli(capsys, "walk", "--command", "0.5:0.2,0,0")
    assert code == 2
    assert cap.err.startswith("wbc: error: --command: velocity "
                              "commands drive the velocity gait only")


# ------------------------------------------------------- what happened
def test_taken_footholds_follow_the_contacts(talos):
    q0, _ = talos.reference_state()
    n = 10
    q = np.tile(q0, (n, 1))
    q[5:, 0] += 0.3  # the robot (and its soles) 0.3 m forward from tick 5
    stance = np.ones((n, 2), dtype=bool)
    stance[2:5, 1] = False  # right foot lifted at tick 2, lands at 5
    log = {"t": np.arange(n) * 0.01, "q": q, "stance": stance}
    fh = taken_footholds(log, talos)
    assert [f["side"] for f in fh] == ["left", "right", "right"]
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, q0)
    right0 = data.oMf[talos.sole_frame_ids["right"]].translation
    assert fh[1]["t_land"] == 0.0 and fh[1]["t_lift"] == pytest.approx(0.02)
    assert fh[2]["t_land"] == pytest.approx(0.05) and fh[2]["t_lift"] is None
    np.testing.assert_allclose([fh[2]["x"], fh[2]["y"], fh[2]["z"]],
                               right0 + [0.3, 0.0, 0.0], atol=1e-12)
    assert fh[0]["t_lift"] is None  # the left foot never lifted


def test_walk_records_the_footholds_it_took(recorded_walk):
    meta = json.loads((recorded_walk.run_dir / "run.json").read_text())
    plan, taken = meta["footprints"], meta["footholds_taken"]
    # a walk without adaptation lands where it planned, in plan order
    assert [f["side"] for f in taken] == [f["side"] for f in plan]
    for p, f in zip(plan, taken):
        assert abs(f["x"] - p["x"]) < 0.01 and abs(f["y"] - p["y"]) < 0.01
        assert abs(f["z"]) < 1e-3
        if p["t_land"] > 0:  # touchdown felt near the planned time
            assert abs(f["t_land"] - p["t_land"]) < 0.1
    assert meta["pushes"] == []
    assert recorded_walk.summary["com_final_speed"] < 0.05


def test_run_json_counts_the_ticks_over_the_control_period(recorded_walk):
    """``ticks_over_period``: the ticks of ``run.npz`` whose controller
    step took longer than the run's control period (``dt`` of run.json),
    beside the worst tick."""
    meta = json.loads((recorded_walk.run_dir / "run.json").read_text())
    ticks = np.load(recorded_walk.run_dir / "run.npz")["tick_time"]
    s = meta["summary"]
    assert s["ticks_over_period"] == int(np.sum(ticks > meta["dt"]))
    assert s["tick_time_max"] == float(ticks.max())


def test_final_speed_is_the_true_states(talos):
    q0, v0 = talos.reference_state()
    v = np.zeros((2, talos.nv))
    v[-1, 0] = 0.4  # the base moving forward at 0.4 m/s (base frame)
    log = {"q": np.tile(q0, (2, 1)), "v": v}
    assert _final_com_speed(log, talos) == pytest.approx(0.4, rel=1e-9)


@pytest.mark.slow  # a whole walk: with the walks of the full run
def test_pushes_in_run_json_and_on_the_plots(tmp_path, talos):
    out = tmp_path / "run"
    push = Push(t=1.5, impulse=20.0, direction_deg=90.0)
    res = run_walk(WalkConfig(steps=2, settle_time=0.5, pushes=(push,)),
                   out_dir=out, plots=True, replay=False)
    meta = json.loads((out / "run.json").read_text())
    (rec,) = meta["pushes"]
    assert rec["frame"] == talos.description.base_frame
    assert rec["impulse"] == 20.0 and rec["delta_v"] == pytest.approx(
        20.0 / talos.mass)
    np.testing.assert_allclose(rec["force"], [0.0, 200.0, 0.0], atol=1e-9)
    # the push really acted: the applied wrench over its window
    i = (res.log["t"] >= 1.5) & (res.log["t"] < 1.6 - 1e-9)
    np.testing.assert_allclose(res.log["external_wrench"][i, 1], 200.0)
    assert (out / "top_view.png").stat().st_size > 0


def test_fixed_never_prints_minus_zero():
    assert fixed(-0.00004, 1) == "0.0"
    assert fixed(-0.04, 1) == "0.0"
    assert fixed(-0.06, 1) == "-0.1"
    assert fixed(2.345, 2) == "2.35" or fixed(2.345, 2) == "2.34"


@pytest.mark.slow  # a whole walk: with the walks of the full run
def test_cli_summary_of_a_walk(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "wbc.app.cli", "walk", "--steps", "2",
         "--out", str(out), "--no-plots", "--no-replay"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert "-0.0 " not in text
    assert "tick median / p99 / max" in text
    assert "solved by the fallback QP" in text
    assert "walk finished without a fall, at rest" in text
    assert set(SIDES) == {f["side"] for f in json.loads(
        (out / "run.json").read_text())["footholds_taken"]}
