"""What a careless user types: one exact line before anything runs.

Every case asserts the exact error line, the exit code, that nothing ran
(the walk's loop, the campaign engine, the paper's figures, the URDF
analysis and the benchmark are replaced by tripwires), and that no file
of the sandbox changed. The sandbox is the current folder of the test
(with a parent holding a file of the user's) and the home folder.
"""

import functools
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import wbc.app.campaign.runner
import wbc.app.push
import wbc.app.robot_new
import wbc.app.walk
import wbc.paper.figures
from wbc.app.cli import main
from wbc.app.outputs import MARKER, read_marker

ROOT = Path(__file__).resolve().parents[1]
SCALE = str(ROOT / "campaigns" / "scale.toml")


class Ran(AssertionError):
    """A tripwire: something ran that should not have."""


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """cwd ``base/p/q``, a file of the user's in ``p`` and in ``q``'s
    ``mydata/``, home ``base/home``; the long parts are tripwires."""
    base = tmp_path / "base"
    here = base / "p" / "q"
    (here / "mydata").mkdir(parents=True)
    (here / "mydata" / "thesis.tex").write_text("my thesis")
    (base / "p" / "keep.txt").write_text("keep me")
    (here / "notes.txt").write_text("notes")
    (base / "home").mkdir()
    (base / "home" / ".bashrc").write_text("# mine")
    monkeypatch.chdir(here)
    monkeypatch.setenv("HOME", str(base / "home"))

    def tripwire_for(original):
        @functools.wraps(original)  # declared defaults stay readable
        def tripwire(*args, **kwargs):
            raise Ran("ran")
        return tripwire

    for module, name in ((wbc.app.walk, "simulate"),
                         (wbc.app.campaign.runner, "run_campaign"),
                         (wbc.app.campaign.runner, "dask_client"),
                         (wbc.app.push, "run_campaign"),
                         (wbc.app.push, "dask_client"),
                         (wbc.paper.figures, "reproduce_paper"),
                         (wbc.app.robot_new, "analyze_urdf")):
        monkeypatch.setattr(module, name,
                            tripwire_for(getattr(module, name)))
    return base


def _state(base: Path) -> dict[str, str]:
    return {p.relative_to(base).as_posix():
            hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(base.rglob("*")) if p.is_file()}


def _refused(capsys, base, argv, line, code=2):
    """``wbc argv``: exactly ``line`` on stderr, exit ``code``, nothing
    run, nothing of the sandbox changed."""
    before = _state(base)
    got = main(argv)
    err = capsys.readouterr().err
    assert err == f"wbc: error: {line}\n"
    assert got == code
    assert _state(base) == before
    return err


# ---------------------------------------------------------------- outputs
@pytest.mark.parametrize("argv, line", [
    (["walk", "--out", "mydata"],
     "--out mydata: holds files wbc did not write (thesis.tex); give a new "
     "or empty folder"),
    (["walk", "--out", "."],
     "--out .: refusing the current folder: wbc walk writes into a folder "
     "of its own (a new one, e.g. --out out/walk)"),
    (["walk", "--out", "mydata/.."],
     "--out mydata/..: refusing the current folder: wbc walk writes into a "
     "folder of its own (a new one, e.g. --out out/walk)"),
    (["walk", "--out", "/"],
     "--out /: refusing the root folder: wbc walk writes into a folder of "
     "its own (a new one, e.g. --out out/walk)"),
    (["paper", "--out", "mydata"],
     "--out mydata: holds files wbc did not write (thesis.tex); give a new "
     "or empty folder"),
    (["paper", "--out", "mydata/thesis.tex"],
     "--out mydata/thesis.tex: expected a folder, got an existing file"),
    (["certify", "--experiments", "--out", "mydata"],
     "--out mydata: holds files wbc did not write (thesis.tex); give a new "
     "or empty folder"),
    (["report", "--walks", "a", "--out", "mydata"],
     "--out mydata: holds files wbc did not write (thesis.tex); give a new "
     "or empty folder"),
    (["report", "--walks", "a", "--doc", "mydata/thesis.tex/x.md"],
     "--doc mydata/thesis.tex/x.md: expected a folder path, but "
     "mydata/thesis.tex is a file"),
    (["report", "--walks", "a", "--doc", "mydata/thesis.tex"],
     "--doc mydata/thesis.tex: not a file wbc report wrote (no 'Regenerate "
     "with `wbc report`' in it); give a new file or one wbc report wrote"),
    (["report", "--robot", "g1", "--walks", "a", "--doc", "notes.txt"],
     "--doc notes.txt: not a file wbc report --robot wrote (no '<!-- wbc "
     "report --robot ' in it); give a new file or one wbc report --robot "
     "wrote"),
    (["report", "--engines", "--doc", "mydata"],
     "--doc mydata: expected a Markdown file, got a folder"),
    (["campaign", SCALE, "--out", "mydata/thesis.tex"],
     "--out mydata/thesis.tex: expected a folder, got an existing file"),
    (["campaign", SCALE, "--out", "mydata"],
     "--out mydata: holds files wbc did not write (thesis.tex); give a new "
     "or empty folder"),
    (["campaign", SCALE, "--out", "new", "--doc", "notes.txt"],
     "--doc notes.txt: not a file wbc campaign wrote (no '*Generated by "
     "`wbc campaign' in it); give a new file or one wbc campaign wrote"),
    (["push", "--out", "mydata"],
     "--out mydata: holds files wbc did not write (thesis.tex); give a new "
     "or empty folder"),
    (["push", "--out", "new", "--protocol", "ihmc", "--doc", "notes.txt"],
     "--doc notes.txt: not a file wbc push wrote (no '<!-- sections below "
     "are written by other commands -->' in it); give a new file or one "
     "wbc push wrote"),
    (["certify", "mydata"],
     "Run folder mydata should hold run.npz and run.json; run.npz is "
     "missing"),
])
def test_an_output_that_holds_the_users_files_is_refused(
        capsys, sandbox, argv, line):
    _refused(capsys, sandbox, argv, line)


def test_parents_home_and_root_are_refused(capsys, sandbox):
    p = sandbox / "p"
    for out, what in (("..", f"{p}, a parent of the current folder"),
                      ("../../p", f"{p}, a parent of the current folder"),
                      (str(sandbox), f"{sandbox}, a parent of the current "
                       "folder"),
                      (str(sandbox / "home"), "the home folder")):
        for command in ("walk", "paper", "report"):
            kind = {"walk": "walk", "paper": "paper",
                    "report": "report"}[command]
            _refused(capsys, sandbox, [command, "--out", out],
                     f"--out {out}: refusing {what}: wbc {command} writes "
                     f"into a folder of its own (a new one, e.g. --out "
                     f"out/{kind})")
    assert (p / "keep.txt").read_text() == "keep me"


def test_robots_new_refuses_a_file_and_an_existing_description(
        capsys, sandbox):
    urdf = sandbox / "bot.urdf"
    urdf.write_text("<robot name='bot'/>")
    _refused(capsys, sandbox, ["robots", "new", str(urdf), "--no-check",
                               "--out", "mydata/thesis.tex"],
             "--out mydata/thesis.tex: expected a folder, got an existing "
             "file")
    (sandbox / "p" / "q" / "mydata" / "bot.toml").write_text("name = 'x'\n")
    _refused(capsys, sandbox, ["robots", "new", str(urdf), "--no-check",
                               "--out", "mydata"],
             "--out mydata: bot.toml exists (edited since wbc robots new "
             "wrote it, or not written by it); give --name another name, "
             "or --force to write it again (the edited file kept as a "
             "backup)")


def test_robots_new_keeps_an_edited_description_as_a_backup(tmp_path):
    from wbc.app.outputs import (
        claim_description,
        edited,
        keep_backup,
        stamped,
    )

    path = tmp_path / "bot.toml"
    path.write_text(stamped("name = 'bot'\n"))
    assert not edited(path.read_text())
    assert claim_description(tmp_path, "bot", force=True) == path
    assert keep_backup(path) is None  # unedited: simply written again
    path.write_text(path.read_text() + "step_length = 0.3\n")  # an edit
    assert edited(path.read_text())
    backup = keep_backup(path)
    assert backup == tmp_path / "bot.toml.~1~" and not path.exists()
    assert backup.read_text().endswith("step_length = 0.3\n")


def test_bench_steps_zero_is_one_line(capsys, sandbox, monkeypatch):
    import benchmarks.bench as bench

    monkeypatch.setattr(bench, "_run_bench", lambda *a, **k: (
        _ for _ in ()).throw(Ran("ran")))
    before = _state(sandbox)
    assert bench.main(["--steps", "0"]) == 2
    assert capsys.readouterr().err == (
        "wbc: error: argument --steps: expected an integer >= 2, got '0' "
        "(see python -m benchmarks --help)\n")
    assert bench.main(["--out", "mydata"]) == 2
    assert capsys.readouterr().err == (
        "wbc: error: --out mydata: holds files wbc did not write "
        "(thesis.tex); give a new or empty folder\n")
    assert _state(sandbox) == before


def test_an_earlier_output_needs_force_and_keeps_the_users_files(
        capsys, sandbox, monkeypatch):
    """The earlier output of the same command: refused, or with --force
    replaced (only its files); the user's file in it survives."""
    made = []

    def fake_paper(folder):
        for name in ("fig4.png", "paper.npz"):
            (Path(folder) / name).write_text(str(len(made)))
        made.append(folder)
        return {"files": {"fig4": str(Path(folder) / "fig4.png")}}

    monkeypatch.setattr(wbc.paper.figures, "reproduce_paper", fake_paper)
    assert main(["paper", "--out", "figs"]) == 0
    assert capsys.readouterr().out == "wrote fig4.png in figs/\n"
    out = sandbox / "p" / "q" / "figs"
    (out / "mine.txt").write_text("mine")
    _refused(capsys, sandbox, ["paper", "--out", "figs"],
             "--out figs: holds an earlier wbc paper output; give --force "
             "to replace it (only the files wbc paper wrote there), or a "
             "new folder")
    # another command's output is not this one's
    _refused(capsys, sandbox, ["walk", "--out", "figs", "--force"],
             "--out figs: holds a wbc paper output, not a wbc walk one; "
             "give another folder")
    assert main(["paper", "--out", "figs", "--force"]) == 0
    assert (out / "mine.txt").read_text() == "mine"
    assert (out / "fig4.png").read_text() == "1"
    assert read_marker(out)["paper"]["files"] == ["fig4.png", "paper.npz"]
    assert sorted(p.name for p in out.iterdir()) == [
        MARKER, "fig4.png", "mine.txt", "paper.npz"]


# ---------------------------------------------------------------- options
@pytest.mark.parametrize("argv, line", [
    (["walk", "--terrain", "stairs:0.15:0.30:6", "--steps", "4"],
     "--steps: on a terrain the straight gait takes as many steps as the "
     "terrain needs; leave it unset, got 4"),
    (["walk", "--terrain", "slope:10:0.5", "--steps", "2"],
     "--steps: on a terrain the straight gait takes as many steps as the "
     "terrain needs; leave it unset, got 2"),
    (["walk", "--gait", "turn", "--terrain", "stairs:0.15:0.30:6"],
     "--terrain: the turn gait walks on flat ground only (the straight "
     "and velocity gaits follow a terrain), got stairs"),
    (["walk", "--gait", "in-place", "--terrain", "slope:10"],
     "--terrain: the in-place gait walks on flat ground only (the straight "
     "and velocity gaits follow a terrain), got slope"),
    (["walk", "--gait", "paper", "--terrain", "stairs:0.15:0.30:6"],
     "--terrain: the paper gait walks on flat ground only (the straight "
     "and velocity gaits follow a terrain), got stairs"),
    (["walk", "--gait", "velocity", "--terrain", "stairs:0.15:0.30:6",
      "--command", "0:0.3,0.1,0"],
     "--command: on a terrain the velocity gait walks forward along it: "
     "expected T:VX,0,0 with VX >= 0, got '0:0.3,0.1,0'"),
    (["walk", "--gait", "velocity", "--terrain", "slope:10", "--command",
      "0:0.3,0,0", "--command", "5:0,0,0.2"],
     "--command: on a terrain the velocity gait walks forward along it: "
     "expected T:VX,0,0 with VX >= 0, got '5:0,0,0.2'"),
    (["walk", "--gait", "velocity", "--terrain", "stairs:0.12:0.25:4",
      "--command", "0:0.3,0,0"],
     "--terrain: a 0.25 m tread is shorter than talos_reduced's 0.214 m "
     "sole plus the planner's 0.02 m margin at each edge: expected a tread "
     "of at least 0.254 m"),
    (["walk", "--duration", "30"],
     "--duration: the straight gait lasts as long as its steps (a duration "
     "is for the in-place and velocity gaits), got 30 s"),
    (["walk", "--gait", "turn", "--duration", "5"],
     "--duration: the turn gait lasts as long as its steps (a duration is "
     "for the in-place and velocity gaits), got 5 s"),
    (["walk", "--turn-angle", "45"],
     "--turn-angle: only the turn gait turns by an angle, got 45 deg with "
     "the straight gait"),
    (["walk", "--gait", "in-place", "--turn-angle", "45"],
     "--turn-angle: only the turn gait turns by an angle, got 45 deg with "
     "the in-place gait"),
    (["walk", "--gait", "in-place", "--steps", "4"],
     "--steps: the in-place gait takes no step count (it steps for a "
     "duration), got 4"),
    (["walk", "--gait", "velocity", "--command", "0:0.3,0,0", "--steps",
      "4"],
     "--steps: the velocity gait takes no step count (it steps for a "
     "duration), got 4"),
    (["walk", "--speed", "3"],
     "--speed 3: the speed of the live view, given without --viewer (a "
     "walk without it runs as fast as it can)"),
    (["walk", "--terrain", ""],
     "--terrain: expected flat, stairs:RISE:TREAD:COUNT or "
     "slope:DEGREES[:LENGTH], got ''"),
    (["walk", "--steps", "1"],
     "argument --steps: expected an integer >= 2, got '1' (see wbc walk "
     "--help)"),
    (["walk", "--steps", "0"],
     "argument --steps: expected an integer >= 2, got '0' (see wbc walk "
     "--help)"),
    (["walk", "--gait", "turn", "--steps", "4"],
     "--steps: a turn of 90 deg needs at least 7 steps on talos_reduced "
     "(fewer make the soles overlap or turn more than 90 deg a step), got "
     "4"),
    (["walk", "--gait", "turn", "--turn-angle", "360", "--steps", "2"],
     "--steps: a turn of 360 deg needs at least 22 steps on talos_reduced "
     "(fewer make the soles overlap or turn more than 90 deg a step), got "
     "2"),
    (["walk", "--gait", "turn", "--turn-angle", "270"],
     "--turn-angle: a turn of 270 deg needs at least 17 steps on "
     "talos_reduced (fewer make the soles overlap or turn more than 90 deg "
     "a step), more than its default 10; give the steps"),
    (["walk", "--step-height", "2"],
     "--step-height: expected at most 0.353 m for talos_reduced (half its "
     "0.705 m leg, hip to ankle: the reach of a swing), got 2 m"),
    (["walk", "--terrain", "stairs:0.12:0.25:4"],
     "--terrain: a 0.25 m tread is shorter than talos_reduced's 0.214 m "
     "sole plus the planner's 0.02 m margin at each edge: expected a tread "
     "of at least 0.254 m"),
    (["walk", "--control-dt", "0.0015"],
     "--control-dt: expected a multiple of dt = 0.001 s, got 0.0015 s"),
    (["walk", "--command", "0.5:0.2,0,0"],
     "--command: velocity commands drive the velocity gait only (--gait "
     "velocity), got 1 with the straight gait"),
    (["replay", "x", "--speed", "-1"],
     "argument --speed: expected a finite number >= 0, got '-1' (see wbc "
     "replay --help)"),
    (["push", "--ihmc-phase", "standing"],
     "wbc push --ihmc-phase standing: an option of --protocol ihmc, given "
     "with --protocol wbc"),
    (["push", "--protocol", "ihmc", "--phase", "mid-single"],
     "wbc push --phase mid-single: an option of --protocol wbc, given with "
     "--protocol ihmc"),
    (["push", "--protocol", "ihmc", "--max-impulse", "40"],
     "wbc push --max-impulse 40: an option of --protocol wbc, given with "
     "--protocol ihmc"),
    (["push", "--world-directions", "4"],
     "wbc push --world-directions 4: an option of --protocol ihmc, given "
     "with --protocol wbc"),
    (["push", "--workers", "0", "--scheduler", "tcp://127.0.0.1:1"],
     "--workers: for the embedded cluster, not with --scheduler"),
    (["campaign", SCALE, "--workers", "0", "--scheduler",
      "tcp://127.0.0.1:1"],
     "--workers: for the embedded cluster, not with --scheduler"),
    (["campaign", SCALE, "--workers", "-1"],
     "argument --workers: expected an integer >= 0, got '-1' (see wbc "
     "campaign --help)"),
    (["robots", "check", "talos_reduced", "--steps", "1"],
     "argument --steps: expected an integer >= 2, got '1' (see wbc robots "
     "check --help)"),
])
def test_an_option_is_used_or_refused(capsys, sandbox, argv, line):
    _refused(capsys, sandbox, argv, line)


def test_workers_zero_means_the_same_for_push_and_campaign():
    from wbc.app.cli import build_parser

    for argv in (["push", "--workers", "0"],
                 ["campaign", SCALE, "--workers", "0"]):
        assert build_parser(argv[0]).parse_args(argv).workers == 0


def test_the_turn_minimum_is_the_smallest_valid_plan(talos):
    from wbc.exceptions import InvalidFootstepPlan
    from wbc.planning import gaits

    for deg, need in ((30, 3), (90, 7), (180, 12)):
        angle = deg * 3.141592653589793 / 180
        assert gaits.min_turn_steps(talos, angle) == need
        gaits.turn_plan(talos, angle, need)
        with pytest.raises(InvalidFootstepPlan):
            gaits.turn_plan(talos, angle, need - 1)


def test_a_missing_robots_path_entry_is_flagged(capsys, monkeypatch,
                                               sandbox):
    missing = str(sandbox / "nonexistent")
    monkeypatch.setenv("WBC_ROBOTS_PATH", missing)
    main(["robots"])
    out = capsys.readouterr().out.splitlines()
    assert out[1] == ("warning: WBC_ROBOTS_PATH names folders that do not "
                      f"exist (nothing found there): {missing}")
    assert main(["walk", "--robot", "nosuch"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.endswith(f"; WBC_ROBOTS_PATH names folders that do not "
                        f"exist: {missing})\n")


# ------------------------------------------------------------- no traceback
def test_an_internal_error_is_one_line_and_a_traceback_file(
        capsys, sandbox, monkeypatch):
    import wbc.app.commands

    def broken(args):
        raise ValueError("a bug")

    monkeypatch.setattr(wbc.app.commands, "paper", broken)
    assert main(["paper", "--out", "x"]) == 1
    err = capsys.readouterr().err
    head, _, path = err.rstrip("\n").rpartition(" (full traceback in ")
    assert head == "wbc paper: internal error: ValueError: a bug"
    assert err.count("\n") == 1 and path.endswith(".traceback.txt)")
    text = Path(path[:-1]).read_text()
    assert "ValueError: a bug" in text and "Traceback" in text
    Path(path[:-1]).unlink()


@pytest.mark.slow  # a whole walk: with the walks of the full run
def test_a_fall_has_no_certificate(capsys, tmp_path, recorded_walk):
    import shutil

    run = tmp_path / "fell"
    shutil.copytree(recorded_walk.run_dir, run)
    meta = json.loads((run / "run.json").read_text())
    meta.update(status="fell", fell=True, fall_reason="base tilt 31 deg")
    (run / "run.json").write_text(json.dumps(meta))
    before = sorted(p.name for p in run.iterdir())
    assert main(["certify", str(run)]) == 1
    assert capsys.readouterr().err == (
        f"wbc: error: no ISS certificate for the run in {run}: it fell "
        "(base tilt 31 deg); the proof assumes the contacts hold\n")
    assert sorted(p.name for p in run.iterdir()) == before


@pytest.mark.slow  # a whole walk: with the walks of the full run
def test_certify_joins_a_run_folder_and_keeps_the_users_file(
        capsys, tmp_path, recorded_walk):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(recorded_walk.run_dir, run)
    (run / "mine.txt").write_text("mine")
    assert main(["certify", str(run)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == (f"wrote {run / 'certificate.json'} and "
                       f"{run / 'certificate.png'}")
    assert (run / "mine.txt").read_text() == "mine"
    assert main(["certify", str(run)]) == 2  # an earlier certificate
    assert "give --force" in capsys.readouterr().err
    assert main(["certify", str(run), "--force"]) == 0


def test_strict_json_has_no_nan(tmp_path):
    from wbc.simulation.run_file import json_text

    text = json_text({"mass": float("nan"), "x": [1.0, float("inf")]})
    assert json.loads(text) == {"mass": None, "x": [1.0, None]}


def test_no_dashboard_port_warning_in_this_process(recwarn):
    import socket

    from wbc.app.campaign.runner import dask_client

    with socket.socket() as s:  # 8787 taken, as by another cluster
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("0.0.0.0", 8787))
            s.listen()
        except OSError:
            pass  # already taken
        with dask_client(None, 0, log=lambda _: None) as client:
            assert len(client.scheduler_info()["workers"]) == 1
    assert not [w for w in recwarn if "8787" in str(w.message)]


@pytest.mark.parametrize("kind", ["push", "campaign", "report"])
def test_a_resumed_output_keeps_the_users_file(tmp_path, kind):
    """push and campaign resume their earlier output (and a report's
    folder holds its runs): no --force, and the user's file stays."""
    from wbc.app.outputs import claim_output

    out = tmp_path / "out"
    with claim_output(out, kind).open() as folder:
        (folder / "results.parquet").write_text("1")
    (out / "mine.txt").write_text("mine")
    with claim_output(out, kind).open() as folder:
        assert (folder / "results.parquet").read_text() == "1"  # resumed
        (folder / "results.parquet").write_text("2")
    assert (out / "mine.txt").read_text() == "mine"
    assert read_marker(out)[kind]["files"] == ["results.parquet"]


def test_ctrl_c_says_the_run_is_being_written(capsys, tmp_path,
                                              monkeypatch):
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk
    from wbc.simulation.plant import ContactPlant

    real, calls = ContactPlant.step, []

    def step(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 20:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(ContactPlant, "step", step)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_walk(WalkConfig(steps=2, settle_time=0.0), out, progress=True,
                 plots=False, replay=False)
    err = capsys.readouterr().err
    assert (f"walk interrupted at t = 0.019 s: writing the run in {out}/ "
            "(Ctrl-C again skips the views)\n") in err
    assert json.loads((out / "run.json").read_text())["stop_reason"] == \
        "KeyboardInterrupt"


# ------------------------------------------------------------ long ones
@pytest.mark.slow
def test_sigterm_keeps_the_run(tmp_path):
    """SIGTERM (what ``timeout`` and a cluster scheduler send) stops the
    walk as Ctrl-C does: the run is kept and says why it stopped."""
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "wbc.app.cli", "walk", "--steps", "4",
         "--no-plots", "--no-replay", "--out", str(out)],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    err = ""
    while time.monotonic() < deadline:  # until the loop has started
        line = proc.stderr.readline()
        err += line
        if "tick/s" in line or "walk:" in line:
            break
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, rest = proc.communicate(timeout=120)
    assert proc.returncode == 143, err + rest
    assert rest.rstrip().endswith("wbc: terminated (SIGTERM)")
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "interrupted"
    assert meta["stop_reason"] == "SIGTERM"
    assert meta["ticks"] > 0


@pytest.mark.slow
def test_walk_force_replaces_only_the_runs_files(capsys, tmp_path,
                                                 monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["walk", "--steps", "2", "--no-replay", "--out", "run"]
    assert main(argv) == 0
    first = read_marker(tmp_path / "run")["walk"]["files"]
    assert "run.npz" in first and "zmp_com.png" in first
    (tmp_path / "run" / "mine.txt").write_text("mine")
    capsys.readouterr()
    assert main(argv) == 2
    assert main(argv + ["--no-plots", "--force"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == "results in run/ (run.npz, run.json)"
    # the earlier plots went with the earlier run; the user's file stays
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [
        MARKER, "mine.txt", "run.json", "run.npz"]
