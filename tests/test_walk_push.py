"""Pushes, state noise and torque delay in recorded walks."""

import numpy as np
import pytest

from wbc.app.cli import main
from wbc.app.config import Push, WalkConfig
from wbc.exceptions import InvalidConfig
from wbc.simulation.run_file import load_run


@pytest.mark.slow
def test_a_push_is_applied_and_recorded_in_run_npz(tmp_path):
    # 12 N s to the left (90 deg) from 0.5 s, held 0.1 s: 120 N
    code = main(["walk", "--gait", "in-place", "--duration", "1.0",
                 "--push", "0.5:12:90", "--no-plots", "--no-replay",
                 "--out", str(tmp_path)])
    assert code == 0
    run = load_run(tmp_path)
    t, w = run.arrays["t"], run.arrays["external_wrench"]
    pushed = np.flatnonzero(np.abs(w).sum(axis=1) > 0)
    np.testing.assert_allclose(t[pushed[[0, -1]]], [0.5, 0.599], atol=1e-9)
    assert len(pushed) == 100
    np.testing.assert_allclose(w[pushed, :3], np.tile([0.0, 120.0, 0.0],
                                                      (100, 1)), atol=1e-9)
    # the moment about the world origin is that of a force at the pelvis
    base = run.arrays["q"][pushed, :3]
    np.testing.assert_allclose(w[pushed, 3:],
                               np.cross(base, [0.0, 120.0, 0.0]),
                               atol=0.5)
    # and the robot moved left with it
    v_y = run.arrays["v"][:, 1]
    assert v_y[pushed[-1] + 1] > 0.05


def test_push_text_and_errors():
    p = Push.from_text("3.6:20:180:0.2:torso_2_link")
    assert (p.t, p.impulse, p.duration, p.frame) == (3.6, 20.0, 0.2,
                                                      "torso_2_link")
    np.testing.assert_allclose(p.force(), [-100.0, 0.0, 0.0], atol=1e-12)
    for text, match in [("1:2", "expected T:IMPULSE:DIRECTION_DEG"),
                        ("1:x:0", "impulse: expected a number"),
                        ("1:-3:0", "impulse: expected a finite number >= 0"),
                        ("1:3:0:0", "duration: expected a finite number > 0")]:
        with pytest.raises(InvalidConfig, match=match):
            Push.from_text(text)
    with pytest.raises(InvalidConfig, match="noise_q: expected a finite"):
        WalkConfig(noise_q=-1.0)
    with pytest.raises(InvalidConfig, match="torque_delay: expected an int"):
        WalkConfig(torque_delay=1.5)


def test_bad_push_flag_is_one_line_and_exit_2(capsys):
    assert main(["walk", "--push", "1:2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "T:IMPULSE:DIRECTION_DEG" in err


def test_unknown_push_frame_is_refused_before_running():
    from wbc.app.walk import build_walk

    with pytest.raises(InvalidConfig, match=r"unknown frame 'nope'; expected "
                       r"one of \['base', 'pelvis', 'torso'\] or a body "
                       r"frame"):
        build_walk(WalkConfig(gait="in-place", duration=1.0, pushes=(
            Push(t=0.1, impulse=1.0, frame="nope"),)))


@pytest.mark.slow
def test_noise_and_delay_change_the_walk_but_not_its_outcome():
    from wbc.app.walk import build_walk

    logs = {}
    for name, extra in [("exact", {}),
                        ("noise", {"noise_q": 1e-3, "noise_v": 1e-2}),
                        ("noise again", {"noise_q": 1e-3, "noise_v": 1e-2}),
                        ("delay", {"torque_delay": 2})]:
        walk = build_walk(WalkConfig(gait="in-place", duration=1.0,
                                     state="true", **extra))
        logs[name], reason = walk.simulate(until=0.3)
        assert not reason
    tau = {k: v["tau"] for k, v in logs.items()}
    # the same seed gives the same noise (to round-off: sums in numpy
    # and Eigen may vary in the last bits with memory alignment); noise
    # changes the torques
    np.testing.assert_allclose(tau["noise"], tau["noise again"],
                               rtol=1e-7, atol=1e-7)
    assert np.abs(tau["noise"] - tau["exact"]).max() > 1e-3
    # the recorded state is the plant's: exact at the first tick
    np.testing.assert_array_equal(logs["noise"]["q"][0],
                                  logs["exact"]["q"][0])
    # a 2-tick delay: the first three ticks apply the first torques, so
    # the plant state of tick 1 and 2 equals the exact run's (whose
    # torques at ticks 0-2 differ by little), and later ticks differ
    assert not np.array_equal(logs["delay"]["q"][5], logs["exact"]["q"][5])
