"""The ``wbc`` command: bad input is one error line and exit code 2."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fakes import unsimulated_walk

import wbc.app.walk
import wbc.model.robot
from wbc.app.cli import main
from wbc.model.robot import find_description


@pytest.fixture(autouse=True)
def _omp_threads(monkeypatch):
    """main() leaves a set OMP_NUM_THREADS alone: no leak between tests."""
    monkeypatch.setenv("OMP_NUM_THREADS",
                       os.environ.get("OMP_NUM_THREADS", "1"))


@pytest.fixture
def built(monkeypatch):
    """Calls of run_walk and load_robot (faked: nothing is simulated)."""
    calls = []

    def fake_run_walk(config, **kwargs):
        calls.append(("run_walk", config))
        return unsimulated_walk(Path("out"))

    def fake_load_robot(name, *args, **kwargs):
        calls.append(("load_robot", name))
        raise AssertionError("load_robot called")

    monkeypatch.setattr(wbc.app.walk, "run_walk", fake_run_walk)
    monkeypatch.setattr(wbc.app.walk, "load_robot", fake_load_robot)
    monkeypatch.setattr(wbc.model.robot, "load_robot", fake_load_robot)
    return calls


def _fails(capsys, built, argv, message):
    """``wbc argv`` exits 2 with one stderr line, before building."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1, err
    assert re.fullmatch(r"wbc: error: " + message + r"\n", err), err
    assert built == []


def _config(tmp_path, text):
    path = tmp_path / "my.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("text, message", [
    ('[controller]\ngamma = "x"\n',
     r"[controller] gamma: expected a finite number > 0, got 'x' (str)"),
    ('[controller]\nstep_height = "x"\n',
     r"[controller] step_height: expected a finite number > 0, got 'x' "
     r"(str)"),
    ('[controller.qp_recovery]\nmax_failures = "twenty"\n',
     r"[controller.qp_recovery] max_failures: expected an integer >= 0, "
     r"got 'twenty' (str)"),
    ('[controller]\nangular_momentum_gain = 3.0\n',
     r"[controller] angular_momentum_gain: moved to "
     r"[controller.angular_momentum] gain"),
    ('[controller]\nstep_adaptation = false\n',
     r"[controller] step_adaptation: moved to [controller.step_adaptation] "
     r"enabled"),
    ("[controller]\ngamma = true\n",
     r"[controller] gamma: expected a finite number > 0, got True (bool)"),
    ("[controler]\ngamma = 12.0\n",
     r"[controler]: unknown table (did you mean [controller]?); allowed: "
     r"[controller]"),
    ("[controller.qp]\nw_cmo = 1.0\n",
     r"[controller.qp] w_cmo: unknown key (did you mean 'w_com'?); "
     r"allowed: eps_abs, "),
    ("[controller]\ngamma = 3.0\n",
     r"[controller] gamma: gains outside (19): expected gamma > gamma_min "
     r"= 4.7320 1/s (omega2 = g / com_height = 11.186 1/s^2, com_height = "
     r"0.877 m), got gamma = 3.0, zeta = 0.707, alpha = 1.0; set "
     r"check_gain_condition = false in [controller] to opt out ((19) is "
     r"only sufficient)"),
    ("[controller\ngamma = 3.0\n", r": not valid TOML: "),
])
def test_bad_config_file(tmp_path, capsys, built, text, message):
    path = _config(tmp_path, text)
    _fails(capsys, built, ["walk", "--config", path],
           re.escape(path + " " * (not message.startswith(":"))
                     + message) + ".*")


def test_missing_config_file(tmp_path, capsys, built):
    path = str(tmp_path / "none.toml")
    _fails(capsys, built, ["walk", "--config", path],
           re.escape(f"{path}: no such file"))


@pytest.mark.parametrize("old, new, message", [
    ("max_step_length", "max_step_lenght",
     "[walking] max_step_lenght: unknown key (did you mean "
     "'max_step_length'?); allowed: com_height, double_support, "
     "max_recovery_step_length, max_step_drop, max_step_length, "
     "max_step_rise, "
     "max_turn_per_step, min_double_support, "
     "min_foot_separation, min_single_support, single_support, "
     "step_height, step_length, terrain_foot_separation"),
    ("[actuators]", "[actuator]",
     "[actuator]: unknown table (did you mean [actuators]?); allowed: "
     "description, name, [actuators], [controller], [frames], "
     "[posture], [sensors], [sole_rectangle], [soles], [source], [walking]"),
    ("[actuators]", "[controller]\ngama = 3.0\n\n[actuators]",
     "[controller] gama: unknown key (did you mean 'gamma'?); allowed: "),
])
def test_bad_robot_description(tmp_path, monkeypatch, capsys, built, old,
                               new, message):
    text = find_description("talos_reduced").path.read_text()
    path = tmp_path / "mybot.toml"
    path.write_text(text.replace(old, new))
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
    _fails(capsys, built, ["walk", "--robot", "mybot"],
           re.escape(f"{path} {message}") + ".*")


@pytest.mark.parametrize("argv, message", [
    (["walk", "--steps", "-3"],
     "argument --steps: expected an integer >= 2, got '-3'"),
    (["walk", "--steps", "2.5"],
     "argument --steps: expected an integer >= 2, got '2.5'"),
    (["walk", "--dt", "0"],
     "argument --dt: expected a finite number > 0, got '0'"),
    (["walk", "--mu", "nan"],
     "argument --mu: expected a finite number > 0, got 'nan'"),
    (["walk", "--speed", "0"],
     "argument --speed: expected a finite number > 0, got '0'"),
    (["walk", "--gait", "fly"], "argument --gait: invalid choice: 'fly'"),
    (["walk", "--control-dt", "0.0015"],
     "--control-dt: expected a multiple of dt = 0.001 s, got 0.0015 s"),
    (["walk", "--gait", "turn", "--steps", "1"],
     "argument --steps: expected an integer >= 2, got '1'"),
    (["walk", "--robot", "asimo"], "Unknown robot 'asimo'"),
    (["walk", "--gait", "velocity"],
     "--command: the velocity gait needs at least one command"),
    (["walk", "--gait", "velocity", "--command", "1:0.3,0"],
     "argument --command: command '1:0.3,0': expected T:VX,VY,WZ"),
    (["walk", "--gait", "velocity", "--command=-1:0.3,0,0"],
     "argument --command: command '-1:0.3,0,0': expected T:VX,VY,WZ"),
    (["fly"], "argument command: invalid choice: 'fly'"),
])
def test_bad_arguments(capsys, built, argv, message):
    _fails(capsys, built, argv, re.escape(message) + ".*")


def test_good_config_changes_the_controller(tmp_path, capsys, built):
    path = _config(tmp_path, "[controller]\ngamma = 12\n"
                   "qp_backend = \"proxqp\"\n[controller.qp]\nmu = 0.5\n")
    code = main(["walk", "--config", path, "--steps", "2", "--no-plots",
                 "--no-replay", "--out", str(tmp_path / "out")])
    assert code == 0, capsys.readouterr().err
    ((what, config),) = built
    assert what == "run_walk"
    assert config.config_file == path
    cfg = config.controller_config()
    assert (cfg.gamma, cfg.qp.mu, cfg.armature) == (12.0, 0.5, 0.1)
    assert type(cfg.gamma) is float


def test_main_defaults_omp_threads_import_does_not(monkeypatch, built):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    out = subprocess.run(
        [sys.executable, "-c", "import os, wbc; "
         "print(os.environ.get('OMP_NUM_THREADS'))"],
        env=env, capture_output=True, text=True, check=True).stdout
    assert out == "None\n"
    assert main(["walk", "--steps", "2"]) == 0
    assert os.environ["OMP_NUM_THREADS"] == "1"
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    assert main(["walk", "--steps", "2"]) == 0
    assert os.environ["OMP_NUM_THREADS"] == "2"


def test_real_command_bad_config(tmp_path):
    path = _config(tmp_path, '[controller]\ngamma = "x"\n')
    exe = shutil.which("wbc")
    cmd = [exe] if exe else [sys.executable, "-m", "wbc.app.cli"]
    proc = subprocess.run(cmd + ["walk", "--config", path, "--out",
                                 str(tmp_path / "out")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr == (
        f"wbc: error: {path} [controller] gamma: expected a finite number "
        f"> 0, got 'x' (str)\n")
    assert proc.stdout == ""
    assert not (tmp_path / "out").exists()


def test_plant_option_and_config_table_choose_the_engine(tmp_path, capsys,
                                                         built):
    out = ["--no-plots", "--no-replay", "--out", str(tmp_path / "out")]
    path = _config(tmp_path, '[plant]\nengine = "mujoco"\n')
    assert main(["walk"] + out) == 0
    assert main(["walk", "--config", path] + out) == 0
    # the command line wins over the file
    assert main(["walk", "--config", path, "--plant", "pinocchio"]
                + out) == 0
    assert [c.plant for _, c in built] == ["pinocchio", "mujoco",
                                           "pinocchio"]
    built.clear()
    _fails(capsys, built, ["walk", "--plant", "bullet"],
           re.escape("argument --plant: invalid choice: 'bullet'") + ".*")


def _subcommands():
    import argparse

    from wbc.app.cli import build_parser

    action = next(a for a in build_parser()._actions
                  if isinstance(a, argparse._SubParsersAction))
    out = dict(action.choices)
    for name, parser in action.choices.items():
        # sub-commands of a sub-command (wbc robots new, wbc robots check)
        for a in parser._actions:
            if isinstance(a, argparse._SubParsersAction):
                out.update({f"{name} {k}": v for k, v in a.choices.items()})
    return out


def _declared_defaults():
    """Option -> (declaration, name) of each sub-command, written here
    independently of the CLI's code."""
    from wbc.app.campaign.runner import dask_client
    from wbc.app.config import WalkConfig
    from wbc.app.experiments import run_experiments
    from wbc.app.push import PushSpec, run_push
    from wbc.app.report import walking_report
    from wbc.app.robot_check import check_robot
    from wbc.app.robot_new import new_robot
    from wbc.views.live import replay_live

    walk = {name: (WalkConfig, name) for name in (
        "robot", "gait", "steps", "step_length", "single_support",
        "double_support", "step_height", "duration", "turn_angle", "mu",
        "dt",
        "noise_q", "noise_v", "noise_seed", "torque_delay")}
    push = {name: (PushSpec, name) for name in (
        "robot", "phase", "point", "directions", "duration", "resolution",
        "min_impulse", "max_impulse", "horizon", "protocol",
        "world_directions", "delta_v_step", "max_delta_v", "scan_beyond",
        "state")}
    push.update(out=(run_push, "out_dir"), scheduler=(run_push, "scheduler"),
                doc=(run_push, "doc"),
                workers=(run_push, "workers"), plant=(PushSpec, "engine"))
    return {
        "walk": walk,
        "push": push,
        "report": {"out": (walking_report, "out_dir")},
        "certify": {"doc": (run_experiments, "doc")},
        "campaign": {"scheduler": (dask_client, "scheduler"),
                     "workers": (dask_client, "n_workers")},
        "replay": {"speed": (replay_live, "speed")},
        "robots new": {"name": (new_robot, "name"),
                       "out": (new_robot, "out_dir"),
                       "reference": (new_robot, "reference")},
        "robots check": {"steps": (check_robot, "steps")},
    }, {
        # defaults that exist only on the command line, or None: not
        # given, the callee's own default applies
        "walk": {"out": "out/walk", "control_dt": None, "config": None,
                 "speed": None, "plant": None, "terrain": None,
                 "state": None},
        "paper": {"out": "out/paper"},
        "report": {"doc": None, "walks": None, "robot": None, "state": None},
        "certify": {"run_dir": None, "out": None},
        "campaign": {"files": None, "out": "out/campaigns", "scale": None,
                     "doc": None, "section": None},
        "bench": {"args": None},
        "replay": {"run_dir": None},
        "robots": {"robots_command": None},
        "robots new": {"urdf": None, "srdf": None},
        "robots check": {"name": None},
    }, {}


def test_every_option_default_is_the_declared_one():
    """Each option's default is the one its configuration field or target
    parameter declares; options with a default of their own are listed
    (a literal written into the parser that disagrees fails here)."""
    from wbc.schema import declared_default

    declared, cli_only, converted = _declared_defaults()
    checked = 0
    for command, parser in _subcommands().items():
        for action in parser._actions:
            if action.dest in ("help",) or action.const is True \
                    or action.default == []:
                continue  # --help, flags (False), repeatable options
            if action.dest in declared.get(command, {}):
                source, name = declared[command][action.dest]
                want = declared_default(source, name)
            elif action.dest in converted.get(command, {}):
                source, name, f = converted[command][action.dest]
                want = f(declared_default(source, name))
            else:
                own = cli_only.get(command, {})
                assert action.dest in own, (
                    f"wbc {command} --{action.dest}: default "
                    f"{action.default!r} has no declared source")
                assert action.default == own[action.dest], (command,
                                                            action.dest)
                continue
            assert action.default == want, (command, action.dest)
            assert type(action.default) is type(want), (command, action.dest)
            checked += 1
    assert checked == sum(map(len, declared.values()))


def test_report_and_certify_leave_their_defaults_to_the_callee(
        monkeypatch):
    """Options not given are not restated: the report and the experiments
    get their own declared defaults."""
    import functools

    import wbc.app.experiments
    import wbc.app.report

    calls = []

    def fake(module, name, returns):
        original = getattr(module, name)

        @functools.wraps(original)  # the declared defaults stay readable
        def record(*args, **kwargs):
            calls.append((name, args, kwargs))
            return returns

        monkeypatch.setattr(module, name, record)

    fake(wbc.app.report, "walking_report", {})
    fake(wbc.app.report, "robot_report", {})
    fake(wbc.app.experiments, "run_experiments", None)
    assert main(["report"]) == 0
    assert main(["report", "--robot", "g1", "--walks", "a"]) == 0
    assert main(["certify", "--experiments"]) == 0
    assert calls == [
        ("walking_report", ("out/report",), {}),
        ("robot_report", ("g1", "out/report"), {"walks": "a"}),
        ("run_experiments", (), {"doc": "docs/paper.md"}),
    ]


def test_wbc_walk_defaults_are_the_walk_config_defaults():
    """``wbc walk`` with no option walks ``WalkConfig()``."""
    from wbc.app.cli import build_parser, walk_config
    from wbc.app.config import WalkConfig

    assert walk_config(build_parser().parse_args(["walk"])) == WalkConfig()


def test_only_the_named_sub_command_gets_its_options():
    """``wbc walk ...`` builds the walk's options only (the others are
    listed, so that --help still names them)."""
    import argparse

    from wbc.app.cli import build_parser

    parser = build_parser("walk")
    action = next(a for a in parser._actions
                  if isinstance(a, argparse._SubParsersAction))
    assert set(action.choices) == {k for k in _subcommands() if " " not in k}
    sizes = {name: len(p._actions) for name, p in action.choices.items()}
    assert sizes["walk"] > 20
    assert all(n <= 1 for name, n in sizes.items() if name != "walk")
