"""Campaigns on Dask: local and external clusters, a killed worker,
resume, malformed files, and the pure pieces (bisection, specs)."""

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest

from wbc.app.campaign.bisection import Grid, limit, max_trials, next_indices
from wbc.app.campaign.runner import run_campaign
from wbc.app.campaign.spec import (
    LATER_KEYS,
    SPEC_KEYS,
    load_campaign,
    trial_id,
)
from wbc.app.campaign.store import RESULTS_FILE
from wbc.app.campaign.trial import SOLVER_KEYS, TIMING_KEYS, run_trial
from wbc.app.cli import main
from wbc.exceptions import InvalidConfig

# four 1.4 s standing trials: a 5 N s push survived, 80 N s falls (even
# with a recovery step: standing, Talos holds about 50-60 N s). Forward
# and to the left: those falls are reproducible to the tick across
# processes; backward (180 deg) the recovery step makes the fall chaotic
# (measured 1.176-1.181 s from round-off that differs with memory
# alignment between processes)
TINY = """
[campaign]
name = "tiny"
[walk]
standing_time = 6.0
horizon = 1.0
[push]
phases = ["standing"]
directions_deg = [0, 90]
impulses = [5, 80]
standing_time = 0.3
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("campaign") / "tiny.toml"
    path.write_text(TINY)
    return load_campaign(path)


def _children():
    """Live child processes, but multiprocessing's resource tracker (one
    per parent, started with the first worker, ends with the parent)."""
    out = []
    for p in psutil.Process().children(recursive=True):
        try:
            if p.status() != psutil.STATUS_ZOMBIE and not any(
                    "resource_tracker" in a for a in p.cmdline()):
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def _comparable(frame):
    cols = [c for c in frame.columns
            if c not in TIMING_KEYS + SOLVER_KEYS]
    return frame[cols].sort_values("trial_id").reset_index(drop=True)


def _assert_same(a, b):
    """Same trials and outcomes; figures equal to round-off (numpy and
    Eigen sums may differ in the last bits with memory alignment)."""
    a, b = _comparable(a), _comparable(b)
    assert list(a["trial_id"]) == list(b["trial_id"])
    assert list(a["outcome"]) == list(b["outcome"])
    # tilts in degrees near zero (0.0026 deg in the tiny campaign) carry the
    # round-off grown over a walk in absolute terms (4e-9 deg = 7e-11 rad
    # between processes): compared to 1e-7 deg, the rest to 1e-6 relative
    tilts = [c for c in a.columns if "tilt" in c]
    for c in tilts:
        np.testing.assert_allclose(a[c].astype(float), b[c].astype(float),
                                   rtol=1e-6, atol=1e-7, err_msg=c)
    pd.testing.assert_frame_equal(a.drop(columns=tilts),
                                  b.drop(columns=tilts), check_exact=False,
                                  rtol=1e-6, atol=1e-9, check_dtype=False)


def _check_tiny(frame):
    assert len(frame) == 4
    got = {(r.push_direction_deg, r.push_impulse): r.outcome
           for r in frame.itertuples()}
    assert got == {(0.0, 5.0): "survived", (90.0, 5.0): "survived",
                   (0.0, 80.0): "fell", (90.0, 80.0): "fell"}
    fell = frame[frame["outcome"] == "fell"]
    assert (fell["fall_time"] > 0.3).all()
    assert fell["reason"].str.contains("fell at t").all()


@pytest.fixture(scope="module")
def local_run(tiny, tmp_path_factory):
    before = {p.pid for p in _children()}
    out = tmp_path_factory.mktemp("local")
    run = run_campaign(tiny, out, n_workers=2, log=lambda s: None)
    left = [p for p in _children() if p.pid not in before]
    return run, out, left


@pytest.mark.slow  # a Dask cluster: CI runs it
def test_local_cluster_runs_the_campaign(local_run):
    run, out, left = local_run
    assert run.n_workers == 2 and run.ran == 4 and run.skipped == 0
    _check_tiny(run.frame)
    on_disk = pd.read_parquet(out / RESULTS_FILE)
    pd.testing.assert_frame_equal(
        _comparable(on_disk), _comparable(run.frame), check_dtype=False)
    assert (run.frame["worker"].str.count(":") == 1).all()
    assert (run.frame["wall_time"] > 0).all()
    assert not left, f"processes left behind: {left}"


@pytest.mark.slow  # a Dask cluster: CI runs it
def test_trial_is_a_pure_function_of_its_spec(tiny, local_run):
    spec = tiny.grid_trials()[0]
    here = run_trial(spec)
    row = local_run[0].frame.set_index("trial_id").loc[trial_id(spec)]
    for key, value in here.items():
        if key in TIMING_KEYS + SOLVER_KEYS:
            continue
        if isinstance(value, float):
            np.testing.assert_allclose(row[key], value, rtol=1e-6,
                                       atol=1e-9, err_msg=key)
        else:
            assert row[key] == value, key


@pytest.fixture(scope="module")
def external(tmp_path_factory):
    """A `dask scheduler` and two `dask worker` processes on 127.0.0.1."""
    d = tmp_path_factory.mktemp("dask")
    file = d / "scheduler.json"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen(
        dask + ["--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                "--scheduler-file", str(file)], env=env,
        start_new_session=True, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(300):
            if file.exists() and file.stat().st_size:
                break
            time.sleep(0.1)
        workers = [subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker",
             "--scheduler-file", str(file), "--nthreads", "1",
             "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{i}"],
            env=env, start_new_session=True, stderr=subprocess.DEVNULL)
            for i in range(2)]
        procs += workers
        from distributed import Client
        with Client(scheduler_file=str(file), timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            address = client.scheduler.address
        yield address, workers
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


@pytest.mark.slow  # a Dask cluster: CI runs it
def test_external_scheduler_gives_the_local_results(tiny, local_run,
                                                    external, tmp_path):
    address, _ = external
    run = run_campaign(tiny, tmp_path, scheduler=address,
                       log=lambda s: None)
    assert run.n_workers == 2 and run.ran == 4
    _assert_same(run.frame, local_run[0].frame)


@pytest.mark.slow  # a Dask cluster: CI runs it
def test_bisection_runs_in_dependent_rounds(external, tmp_path):
    from wbc.app.campaign.report import push_limits

    path = tmp_path / "bis.toml"
    path.write_text(TINY.replace("impulses = [5, 80]", "").replace(
        "directions_deg = [0, 90]", "directions_deg = [0]")
        + "[push.bisection]\nlow = 10\nhigh = 120\nresolution = 60\n")
    c = load_campaign(path)
    rounds = []
    run = run_campaign(c, tmp_path / "out", scheduler=external[0],
                       log=lambda s: None,
                       on_result=lambda r: rounds.append(r["push_impulse"]))
    # both ends first (in either order), then the middle
    assert sorted(rounds[:2]) == [10.0, 120.0] and rounds[2:] == [70.0]
    limits = push_limits(c, run.frame)
    assert len(limits) == 1 and limits["done"].all()
    ok = run.frame.set_index("push_impulse")["survived"]
    assert ok[10.0] and not ok[120.0]
    assert limits["limit"][0] == ("70 N s" if ok[70.0] else "10 N s")
    again = run_campaign(c, tmp_path / "out", scheduler=external[0],
                         log=lambda s: None)
    assert (again.ran, again.skipped) == (0, 3)


def test_ready_made_campaigns_parse():
    root = Path(__file__).resolve().parents[1] / "campaigns"
    files = sorted(root.glob("*.toml"))
    assert {f.stem for f in files} >= {"push_map", "gains", "model_errors",
                                       "friction", "noise", "delay"}
    for f in files:
        c = load_campaign(f)
        assert c.name == f.stem and c.groups


@pytest.mark.slow  # a Dask cluster: CI runs it
def test_a_killed_worker_loses_no_result(tiny, local_run, external,
                                         tmp_path):
    address, workers = external
    killed = []

    def kill_the_other(row):
        if killed:
            return
        pid = int(row["worker"].rsplit(":", 1)[1])
        for w in workers:
            kids = {c.pid for c in psutil.Process(w.pid).children(True)}
            if pid not in kids and w.pid != pid:
                os.killpg(w.pid, signal.SIGKILL)  # nanny and worker
                killed.append(w)
                return

    run = run_campaign(tiny, tmp_path, scheduler=address,
                       log=lambda s: None, on_result=kill_the_other)
    assert killed and killed[0].wait(timeout=10) == -signal.SIGKILL
    assert run.ran == 4
    _assert_same(run.frame, local_run[0].frame)
    assert (run.frame["outcome"] != "error").all()


@pytest.mark.slow  # a Dask cluster: CI runs it
def test_ctrl_c_stops_the_cluster_and_the_campaign_resumes(
        tiny, local_run, tmp_path):
    """`wbc campaign` interrupted after its first result: exit 130, no
    process left, the result kept; re-running runs only the rest."""
    cmd = [sys.executable, "-m", "wbc.app.cli", "campaign", tiny.source,
           "--out", str(tmp_path), "--workers", "2", "--no-plots"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if line.startswith("campaign: 1/4 trials"):
            break
    kids = psutil.Process(proc.pid).children(recursive=True)
    assert len(kids) >= 2, lines  # the two workers (and a tracker)
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(lines) + rest
    assert "wbc: interrupted" in rest
    psutil.wait_procs(kids, timeout=10)
    assert not [k for k in kids if k.is_running()
                and k.status() != psutil.STATUS_ZOMBIE]
    done = len(pd.read_parquet(tmp_path / "tiny" / RESULTS_FILE))
    assert 1 <= done < 4
    run = run_campaign(tiny, tmp_path / "tiny", n_workers=1,
                       log=lambda s: None)
    assert (run.skipped, run.ran) == (done, 4 - done)
    _assert_same(run.frame, local_run[0].frame)


@pytest.mark.parametrize("edit, message", [
    (("impulses = [5, 80]", "impulses = [5, 'x']"),
     "tiny.toml [push] impulses: expected a list of finite numbers >= 0, "
     "got [5, 'x'] (list)"),
    (("phases = [\"standing\"]", "phases = [\"sitting\"]"),
     "tiny.toml [push] phases: expected a non-empty list of distinct "
     "phases among"),
    (("horizon = 1.0", "horizn = 1.0"),
     "tiny.toml [walk] horizn: unknown key (did you mean 'horizon'?)"),
    (("impulses = [5, 80]", "impulses = [120, 5]"),
     "tiny.toml [push] impulses: expected increasing values"),
    (("standing_time = 0.3", "standing_time = 0.3\nframe = 'torso'"),
     "tiny.toml [push] frame: expected a frame of talos_reduced, got "
     "'torso' (e.g. torso_1_joint"),
    (("[walk]", "[sweep]\nmass_scale = [0.9, -1.0]\n[walk]"),
     "tiny.toml [sweep] mass_scale: expected a list of finite numbers > "
     "0"),
])
def test_a_malformed_campaign_file_is_one_line_and_exit_2(
        tmp_path, capsys, edit, message):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY.replace(*edit))
    assert main(["campaign", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wbc: error: ")
    assert message in err
    assert not (tmp_path / "tiny").exists()


def test_bisection_finds_the_limit_on_its_grid():
    grid = Grid(10.0, 60.0, 2.0)
    assert grid.size == 26 and grid.impulse(25) == 60.0
    for true in (5.0, 10.0, 23.0, 37.9, 58.0, 60.0, 75.0):
        outcomes: dict[int, bool] = {}
        rounds = 0
        while ks := next_indices(grid, outcomes):
            rounds += 1
            for k in ks:
                assert k not in outcomes
                outcomes[k] = grid.impulse(k) <= true
        assert len(outcomes) <= max_trials(grid)
        ok, bad, text = limit(grid, outcomes)
        if true < 10:
            assert text == "< 10 N s" and ok != ok and bad == 10
        elif true >= 60:
            assert text == ">= 60 N s" and bad != bad
        else:
            assert ok <= true < bad and bad - ok == 2.0


def test_bisection_resumes_from_partial_results():
    grid = Grid(10.0, 60.0, 2.0)
    assert next_indices(grid, {}) == [0, 25]
    assert next_indices(grid, {0: True}) == [25]
    assert next_indices(grid, {0: False}) == []
    assert next_indices(grid, {0: True, 25: False}) == [12]


def test_trial_ids_are_stable_and_distinct(tiny):
    ids = [trial_id(s) for s in tiny.grid_trials()]
    assert len(set(ids)) == 4
    again = load_campaign(tiny.source)
    assert ids == [trial_id(s) for s in again.grid_trials()]


def test_sweep_expands_to_the_product(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[campaign]\nname = "s"\n[sweep]\nmu = [0.3, 0.8]\n'
                    'torque_delay = [0, 2, 4]\nseeds = [1, 2]\n')
    c = load_campaign(path)
    trials = c.grid_trials()
    assert len(trials) == 12 and c.swept() == ["mu", "torque_delay",
                                                "seed"]
    assert {(t["mu"], t["torque_delay"], t["seed"]) for t in trials} == {
        (m, d, s) for m in (0.3, 0.8) for d in (0, 2, 4) for s in (1, 2)}


def test_engine_is_a_walk_key_and_a_sweep_axis(tmp_path):
    import hashlib
    import json

    path = tmp_path / "e.toml"
    path.write_text('[campaign]\nname = "e"\n[walk]\nengine = "mujoco"\n')
    assert [t["engine"] for t in load_campaign(path).grid_trials()] == [
        "mujoco"]
    path.write_text('[campaign]\nname = "e"\n[walk]\nstate = "true"\n'
                    '[sweep]\nengine = ["pinocchio", "mujoco"]\n'
                    'mu = [0.3, 0.8]\n')
    c = load_campaign(path)
    trials = c.grid_trials()
    assert c.swept() == ["mu", "engine"] and len(trials) == 4
    assert len({trial_id(t) for t in trials}) == 4
    # the default engine (and the keys added later, at their defaults)
    # leave the ids of older campaigns unchanged
    later = ("engine", "push_swing_fraction", "push_direction",
             "push_stance_foot", "state", "sensor_noise_scale",
             "sensor_bias_scale", "sensor_latency")
    old = {k: v for k, v in trials[0].items() if k not in later}
    assert trials[0]["engine"] == "pinocchio"
    text = json.dumps(old, sort_keys=True, separators=(",", ":"))
    assert trial_id(trials[0]) == hashlib.sha256(
        text.encode()).hexdigest()[:16]
    # the estimate, today's default state, is not what those trials ran
    assert trial_id(dict(trials[0], state="estimated")) != \
        trial_id(trials[0])
    path.write_text('[campaign]\nname = "e"\n[sweep]\n'
                    'engine = ["bullet"]\n')
    with pytest.raises(InvalidConfig, match=r"\[sweep\] engine"):
        load_campaign(path)


@pytest.mark.slow  # a whole walk: with the walks of the full run
def test_a_trial_runs_on_mujoco(tiny):
    # the tiny campaign's 5 N s standing push, on a shorter standing plan
    spec = dict(tiny.grid_trials()[0], engine="mujoco", standing_time=0.5)
    assert spec["push_impulse"] == 5 and spec["push_time"] == 0.3
    out = run_trial(spec)
    assert out["outcome"] == "survived", out["reason"]
    # judged at the end of the walk, after the push and its horizon
    assert out["simulated_time"] > 0.3 + 0.1 + spec["horizon"]
    assert out["final_tilt_deg"] < 2.0


@pytest.mark.slow  # a Dask cluster: CI runs it
def test_the_results_file_is_replaced_atomically(tiny, local_run):
    _, out, _ = local_run
    assert not [p for p in Path(out).iterdir() if p.name.endswith(".tmp")]


def test_model_errors_change_the_plant_robot_only(talos):
    import pinocchio as pin

    from wbc.app.campaign.trial import perturbed_robot

    assert perturbed_robot(talos) is talos
    mass0 = talos.mass
    heavy = perturbed_robot(talos, mass_scale=1.1)
    assert heavy.mass == pytest.approx(1.1 * mass0)
    q = talos.q_ref
    com0 = pin.centerOfMass(talos.model, talos.model.createData(), q)
    moved = perturbed_robot(talos, torso_com_offset=0.02)
    com1 = pin.centerOfMass(moved.model, moved.model.createData(), q)
    torso = talos.model.frames[talos.frame_id(
        talos.description.torso_frame)].parentJoint
    m = talos.model.inertias[torso].mass
    data = talos.model.createData()
    pin.forwardKinematics(talos.model, data, q)
    shift = data.oMi[torso].rotation @ talos.model.frames[talos.frame_id(
        talos.description.torso_frame)].placement.rotation @ [0.02, 0, 0]
    np.testing.assert_allclose(com1 - com0, m / talos.mass * shift,
                               atol=1e-12)
    assert np.linalg.norm(com1 - com0) > 1e-3
    # the nominal model is untouched
    assert talos.mass == mass0
    np.testing.assert_array_equal(pin.centerOfMass(
        talos.model, talos.model.createData(), q), com0)


def test_push_map_draws_one_polygon_per_engine(tmp_path):
    import pandas as pd
    from matplotlib.figure import Figure

    from wbc.app.campaign import report as campaign_report

    limits = pd.DataFrame([
        {"push_phase": "standing", "push_direction_deg": d, "survived": s,
         "fell": s + 2.0, "engine": e}
        for e, scale in (("pinocchio", 1.0), ("mujoco", 0.8))
        for d, s in ((0.0, 40.0 * scale), (90.0, 50.0 * scale),
                     (180.0, 60.0 * scale))])
    polygons = []
    original = Figure.add_subplot

    def spy(self, *args, **kwargs):
        ax = original(self, *args, **kwargs)
        fill = ax.fill
        ax.fill = lambda *a, **k: polygons.append(a) or fill(*a, **k)
        return ax

    Figure.add_subplot = spy
    try:
        campaign_report.write_push_map(limits, tmp_path / "map.png", 80.0)
    finally:
        Figure.add_subplot = original
    assert (tmp_path / "map.png").stat().st_size > 0
    radii = sorted(tuple(p[1][:3]) for p in polygons)
    assert radii == [(32.0, 40.0, 48.0), (40.0, 50.0, 60.0)]


def test_sweep_plots_draw_one_line_per_engine(tmp_path):
    from wbc.app.campaign.report import write_sweep_plots

    path = tmp_path / "e.toml"
    path.write_text('[campaign]\nname = "e"\n[sweep]\n'
                    'mu = [0.3, 0.8]\nengine = ["pinocchio", "mujoco"]\n')
    c = load_campaign(path)
    rows = [dict(t, outcome="survived", zmp_margin_min=0.05 + 0.01 * k,
                 com_rms_error_x=1e-4, com_rms_error_y=1e-3)
            for k, t in enumerate(c.grid_trials())]
    png = tmp_path / "sweep.png"
    # the engine is not plotted as an axis: a line per (mu, engine) pair
    assert write_sweep_plots(c, pd.DataFrame(rows), png) == ["mu", "engine"]
    assert png.stat().st_size > 10_000


def test_push_limit_table_has_a_row_per_engine_and_delta_v():
    from wbc.app.campaign.report import _limits_table

    limits = pd.DataFrame([
        {"push_phase": "standing", "push_direction_deg": 90.0,
         "engine": e, "survived": s, "limit": f"{s:g} N s", "done": True,
         "reason": ""} for e, s in (("pinocchio", 52.0), ("mujoco", 44.0))])
    text = "\n".join(_limits_table(limits, 90.27))
    assert "| phase | engine | 90 deg |" in text
    assert "| standing (double support) | mujoco | 44 N s (0.49 m/s) |" \
        in text
    assert "| standing (double support) | pinocchio | 52 N s (0.58 m/s) |" \
        in text


# a push judged past the plan's end: the walk is built that long
PAST_THE_END = {**SPEC_KEYS, **LATER_KEYS, "push_phase": "after_touchdown",
                "push_step": 4, "push_impulse": 1.0}


def test_a_trial_walk_lasts_as_long_as_it_is_judged():
    from wbc.app.campaign.trial import push_start, trial_walk
    from wbc.simulation.loop import control_ticks

    walk, (push,) = trial_walk(PAST_THE_END)
    end = push_start(walk.plan, PAST_THE_END) + 0.1 + 2.0
    assert end > walk.plan.duration + 1.0  # past the plan and 1 s
    assert walk.duration == pytest.approx(end, abs=1e-12)
    n, _ = control_ticks(end, 1e-3, 1e-3)
    assert walk.n_ticks == n and walk.recorder().capacity >= n
    with pytest.raises(dataclasses.FrozenInstanceError):
        walk.duration = end + 1.0  # never lengthened after it is built
    with pytest.raises(InvalidConfig, match="expected at most its "
                       "duration"):
        walk.simulate(until=end + 1.0)


@pytest.mark.slow
def test_a_push_judged_past_the_plan_end_is_an_outcome_not_an_error():
    """The issue's reproduction: an 'Expected an empty recorder' error
    before the walk was built as long as it is judged."""
    out = run_trial(PAST_THE_END)
    assert out["outcome"] in ("survived", "fell"), out["reason"]
    assert out["simulated_time"] == pytest.approx(
        out["push_start"] + 0.1 + 2.0, abs=2e-3)


def test_a_trial_spec_is_the_flat_record_of_its_typed_setup():
    from wbc.app.campaign.spec import PushTable, WalkTable
    from wbc.app.campaign.trial_spec import TrialSpec

    record = dict(SPEC_KEYS, gamma=12.0, push_phase="standing",
                  push_impulse=40.0)
    setup = TrialSpec.of(record)
    assert (setup.gamma, setup.push_phase, setup.push_impulse) == (
        12.0, "standing", 40.0)
    assert setup.flat() == record and TrialSpec().flat() == SPEC_KEYS
    assert trial_id(setup.flat()) == trial_id(record)
    with pytest.raises(InvalidConfig, match=r"unknown keys \['gama'\]"):
        TrialSpec.of({"gama": 12.0})
    # the campaign file's tables default to the trial's setup
    walk, push = WalkTable(), PushTable(phases=["standing"])
    assert (walk.steps, walk.mu, walk.max_tilt_deg, walk.horizon) == (
        setup.steps, setup.mu, setup.max_tilt_deg, setup.horizon)
    assert (push.duration, push.step, push.standing_time,
            push.touchdown_delay) == (setup.push_duration, setup.push_step,
                                      setup.push_time, setup.touchdown_delay)
