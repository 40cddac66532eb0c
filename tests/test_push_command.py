"""``wbc push``: its arguments, the bisection it specifies (directions,
push times against the walk's contact phases, push point) and a small
real run whose three files must agree with each other and the physics."""

import json
import math
import re

import numpy as np
import pandas as pd
import pytest

import wbc.app.push
import wbc.app.push_ihmc
import wbc.simulation.loop
import wbc.simulation.plants
from wbc.app.campaign.spec import group_id
from wbc.app.campaign.trial import _plan, push_start, run_trial
from wbc.app.cli import main
from wbc.app.config import WalkConfig
from wbc.app.push import PushSpec
from wbc.app.walk import build_plan
from wbc.exceptions import InvalidConfig


@pytest.fixture
def nothing_runs(monkeypatch):
    """The campaign engine, faked: a bad argument must stop before it."""
    calls = []

    def fake(*args, **kwargs):
        calls.append(args)
        raise AssertionError("run_campaign called")

    monkeypatch.setattr(wbc.app.push, "run_campaign", fake)
    return calls


@pytest.mark.parametrize("argv, message", [
    (["--phase", "sitting"], r"argument --phase: invalid choice: "
     r"'sitting' \(choose from 'standing', 'mid-single', "
     r"'after-touchdown'\) \(see wbc push --help\)"),
    (["--point", "head"], r"argument --point: invalid choice: 'head'.*"),
    (["--directions", "0"], r"argument --directions: expected an integer "
     r">= 1, got '0' \(see wbc push --help\)"),
    (["--resolution", "-2"], r"argument --resolution: expected a finite "
     r"number > 0, got '-2'.*"),
    (["--duration", "nan"], r"argument --duration: expected a finite "
     r"number > 0, got 'nan'.*"),
    (["--min-impulse", "-1"], r"argument --min-impulse: expected a finite "
     r"number >= 0, got '-1'.*"),
    (["--workers", "-1"], r"argument --workers: expected an integer >= 0, "
     r"got '-1'.*"),
    (["--max-impulse", "15", "--min-impulse", "10", "--resolution", "10"],
     r"wbc push --max-impulse: expected at least --min-impulse \+ "
     r"--resolution = 20 N s, got 15"),
    (["--robot", "nosuch"], r"Unknown robot 'nosuch': expected one of .*"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
     r"--workers: for the embedded cluster, not with --scheduler"),
    (["--bogus"], r"unrecognized arguments: --bogus.*"),
    (["--protocol", "nasa"], r"argument --protocol: invalid choice: "
     r"'nasa'.*"),
    (["--protocol", "ihmc", "--ihmc-phase", "swing-30"],
     r"argument --ihmc-phase: invalid choice: 'swing-30'.*"),
    (["--protocol", "ihmc", "--max-delta-v", "0.05"],
     r"wbc push --max-delta-v: expected at least --delta-v-step = 0.1 "
     r"m/s, got 0.05"),
    (["--doc", "x.md"], r"wbc push --doc: expected --protocol ihmc .*"),
])
def test_bad_arguments_are_one_line_and_exit_2(capsys, nothing_runs,
                                               tmp_path, argv, message):
    out = tmp_path / "push"
    code = main(["push", "--out", str(out)] + argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1, err
    assert re.fullmatch(r"wbc: error: " + message + r"\n", err), err
    assert nothing_runs == [] and not out.exists()


def test_the_cli_offers_the_phases_and_points_of_the_spec():
    from wbc.app.cli import build_parser

    action = next(a for a in build_parser()._actions
                  if a.dest == "command")
    push = action.choices["push"]
    choices = {a.dest: tuple(a.choices) for a in push._actions
               if a.choices}
    assert choices == {"phase": tuple(wbc.app.push.PHASES),
                       "point": wbc.app.push.POINTS,
                       "plant": wbc.simulation.plants.ENGINES,
                       "protocol": wbc.app.push.PROTOCOLS,
                       "ihmc_phase": tuple(wbc.app.push_ihmc.PHASES),
                       "state": wbc.simulation.loop.STATE_SOURCES}


def test_the_python_api_checks_the_same_way():
    with pytest.raises(InvalidConfig, match="wbc push phase: expected one "
                       "of"):
        PushSpec(phase="mid_single_support")
    with pytest.raises(InvalidConfig, match="--max-impulse"):
        PushSpec(min_impulse=79.0)
    # the numbers are the campaign schema's: checked with the bisections
    with pytest.raises(InvalidConfig, match=r"wbc push \[push\] duration: "
                       "expected a finite number > 0, got -0.1"):
        PushSpec(duration=-0.1).campaign()
    with pytest.raises(InvalidConfig, match=r"\[walk\] horizon"):
        PushSpec(horizon=0.0).campaign()


def test_eight_directions_counter_clockwise_from_forward():
    spec = PushSpec()
    assert spec.directions_deg == (0, 45, 90, 135, 180, 225, 270, 315)
    c = spec.campaign()
    assert [g["push_direction_deg"] for g in c.groups] == list(
        spec.directions_deg)
    assert len({group_id(g) for g in c.groups}) == 8
    assert {g["push_frame"] for g in c.groups} == {""}  # the pelvis
    b = c.bisection
    assert (b.low, b.high, b.resolution) == (0.0, 80.0, 2.0)
    for g in c.groups:
        assert (g["push_duration"], g["horizon"], g["max_tilt_deg"],
                g["min_height_ratio"]) == (0.1, 2.0, 15.0, 0.8)
    # +x is forward and +y left in the push's force (Push.force)
    assert PushSpec(directions=3).directions_deg == (0.0, 120.0, 240.0)


def _window(plan, t0, t1):
    """The contact phases over [t0, t1]."""
    return [ph for ph in plan.phases if ph.t_end > t0 and ph.t_start < t1]


def test_push_times_fall_in_the_right_contact_phases(talos):
    walk_a = build_plan(talos, WalkConfig())  # `wbc walk`'s default plan
    expected = {"standing": 1.0,
                # step 3 of walk (a): 1 s standing, then 0.8 + 0.3 s a step
                "mid-single": 1.0 + 2 * 1.1 + 0.4 - 0.05,
                "after-touchdown": 1.0 + 2 * 1.1 + 0.8 + 0.05}
    for phase, t_expected in expected.items():
        spec = PushSpec(phase=phase, directions=1)
        g = dict(spec.campaign().groups[0], push_impulse=10.0)
        plan = _plan(talos, g)
        t0 = push_start(plan, g)
        assert t0 == pytest.approx(t_expected, abs=1e-9), phase
        t1 = t0 + g["push_duration"]
        judged = t1 + g["horizon"]  # at least; the trial runs the plan
        assert judged <= plan.duration + 1e-9
        inside = _window(plan, t0, t1)
        if phase == "standing":
            # the whole push and horizon in the first double support
            assert [ph.kind for ph in _window(plan, 0.0, judged)] == [
                "double"]
            continue
        # the walking phases push walk (a), the very plan of `wbc walk`
        assert [(p.t_start, p.t_end, p.kind, p.swing_side)
                for p in plan.phases] == [
            (p.t_start, p.t_end, p.kind, p.swing_side)
            for p in walk_a.phases]
        swings = [p for p in plan.phases if p.kind == "single"]
        third = swings[2]
        assert third.swing_side == "right"
        if phase == "mid-single":
            assert [(p.kind, p.t_start) for p in inside] == [
                ("single", third.t_start)]
            assert 0.5 * (t0 + t1) == pytest.approx(
                0.5 * (third.t_start + third.t_end))
        else:
            assert [p.kind for p in inside] == ["double"]
            assert inside[0].t_start == pytest.approx(third.t_end)
            assert t0 - third.t_end == pytest.approx(0.05)


def test_the_torso_push_is_on_the_description_torso_frame(talos):
    g = PushSpec(point="torso", directions=1).campaign().groups[0]
    assert g["push_frame"] == talos.description.torso_frame
    assert talos.model.existFrame(g["push_frame"])
    assert g["push_frame"] != talos.description.base_frame


# four directions: standing, the recovery step holds 80 N s forward and
# backward within the 1 s horizon, the sideways ones fall below it
ARGS = ["--directions", "2", "--resolution", "10", "--horizon", "1",
        "--workers", "0"]


@pytest.mark.slow  # about 10 standing trials, about a minute
def test_a_small_push_run_writes_consistent_files(tmp_path, capsys):
    # the files of a run, on the true state (the estimate's push run:
    # tests/test_sensor_campaign.py; its trials take 1.5-5x as long)
    out = tmp_path / "push"
    argv = ["push", "--out", str(out), "--state", "true"] + ARGS
    assert main(argv) == 0
    stdout = capsys.readouterr().out
    doc = json.loads((out / "push.json").read_text())
    results = pd.read_parquet(out / "results.parquet").set_index(
        "trial_id")
    assert doc["wbc_version"] == wbc.app.push.version()
    assert doc["directions_deg"] == [0.0, 180.0]
    assert doc["spec"]["resolution"] == 10.0
    limits = doc["limits"]
    assert [d["direction_deg"] for d in limits] == [0.0, 180.0]
    bracketed = 0
    for d in limits:
        assert d["done"]
        trials = {t["push_impulse"]: t for t in d["trials"]}
        for t in d["trials"]:
            row = results.loc[t["trial_id"]]
            assert row["outcome"] == t["outcome"]
            assert row["push_direction_deg"] == d["direction_deg"]
            assert t["push_start"] == 1.0
            if t["outcome"] == "fell":
                # a detected fall has its time; a robot tilted or sunk at
                # the end of the horizon has none
                assert t["reason"]
                if t["fall_time"] is not None:
                    assert t["fall_time"] > t["push_start"]
                else:
                    assert "at the end" in t["reason"], t["reason"]
        # the bisection always tries the lowest impulse: no push
        assert trials[0.0]["survived"], "falls without a push"
        ok, bad = d["survived_up_to"], d["failed_at"]
        assert ok is not None and trials[ok]["survived"]
        assert trials[ok]["final_tilt_deg"] < 15.0
        assert trials[ok]["final_height_ratio"] >= 0.8
        if bad is None:
            assert ok == 80.0 and all(t["survived"]
                                      for t in d["trials"])
            continue
        bracketed += 1
        assert not trials[bad]["survived"]
        assert trials[bad]["reason"] == d["failure_reason"] != ""
        assert 0 < bad - ok <= 10.0 + 1e-9
        # monotonic on what was tried: below the limit survived, above
        # it fell
        assert all(t["survived"] == (i <= ok) for i, t in trials.items())
    assert bracketed, "no direction fell even at 80 N s standing"

    rows = [line for line in (out / "push.md").read_text().splitlines()
            if re.match(r"\| \d", line)]
    assert len(rows) == 2
    for line, d in zip(rows, limits):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert float(cells[0]) == d["direction_deg"]
        assert float(cells[1]) == d["survived_up_to"]
        if d["failed_at"] is None:
            assert cells[2] == "none up to 80"
        else:
            assert float(cells[2]) == d["failed_at"]
            assert cells[3] == d["failure_reason"]
    for d in limits:
        assert re.search(rf"^\s*{d['direction_deg']:g} deg\s+"
                         rf"{d['survived_up_to']:g} N s", stdout, re.M)

    import matplotlib.image

    img = matplotlib.image.imread(out / "push_polar.png")
    assert img.shape[0] > 300 and img.shape[1] > 300
    assert np.std(img[..., :3]) > 0.05  # not blank

    # re-running reuses every trial and gives the same limits
    assert main(argv) == 0
    n = sum(len(d["trials"]) for d in limits)
    assert f"{n} trials, 0 run now" in capsys.readouterr().out
    again = json.loads((out / "push.json").read_text())
    assert [(d["survived_up_to"], d["failed_at"]) for d in
            again["limits"]] == [(d["survived_up_to"], d["failed_at"])
                                 for d in limits]
    assert not math.isnan(again["run"]["wall_time"])


@pytest.mark.slow  # one 6 s walk
def test_a_push_is_judged_to_the_end_of_the_walk():
    # 120 N s (1.3 m/s) backward at mid single support of step 3 with a
    # horizon of 0.05 s: the robot falls, later than the horizon after the
    # push; judging at the horizon would have called it survived (90 N s
    # fell until the step adapter's measured growth, and is survived now)
    g = next(g for g in PushSpec(phase="mid-single").campaign().groups
             if g["push_direction_deg"] == 180.0)
    g = dict(g, horizon=0.05)
    out = run_trial(dict(g, push_impulse=120.0))
    assert out["outcome"] == "fell", out["reason"]
    assert out["fall_time"] > out["push_start"] + g["push_duration"] \
        + g["horizon"]


def test_a_scan_tries_every_impulse_and_reports_above_the_failure():
    spec = PushSpec(directions=1, resolution=10.0, max_impulse=40.0,
                    scan=True)
    c = spec.campaign()
    assert c.bisection is None
    assert c.impulses == (0.0, 10.0, 20.0, 30.0, 40.0)
    assert spec.command().endswith(" --scan --state estimated")
    # a direction survived at 0-10, fell at 20, survived at 30, fell at 40
    g = c.groups[0]
    rows = [dict(g, group_id=group_id(g), push_impulse=i, survived=ok,
                 outcome="survived" if ok else "fell",
                 reason="" if ok else f"fell at {i:g}",
                 trial_id=f"t{i:g}", push_start=1.0, fall_time=2.0,
                 simulated_time=3.0, final_tilt_deg=1.0,
                 final_height_ratio=1.0, wall_time=1.0)
            for i, ok in ((0.0, True), (10.0, True), (20.0, False),
                          (30.0, True), (40.0, False))]
    (d,) = wbc.app.push._limits(spec, c, pd.DataFrame(rows))
    assert (d["survived_up_to"], d["failed_at"]) == (10.0, 20.0)
    assert d["survived_above"] == [30.0] and d["done"]
    assert d["failure_reason"] == "fell at 20"
    md = wbc.app.push.markdown(spec, [d])
    assert "| 0 | 10 | 20 (survived above: 30) | fell at 20 |" in md
    assert "every 10 N s" in md
