"""The ``wbc`` command: bad input is one error line and exit code 2."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import wbc.app.walk
import wbc.model.robot
from wbc.app.cli import main
from wbc.app.walk import WalkResult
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
        summary = dict.fromkeys(
            ["com_rms_error_x", "com_rms_error_y", "com_final_error",
             "zmp_rms_distance", "zmp_margin_min", "tick_time_median",
             "tick_time_p99", "tick_time_max", "real_time_factor",
             "com_final_speed", "duration_simulated"], 0.0)
        summary.update(qp_failures=0, qp_fallbacks=0, qp_torque_holds=0)
        return WalkResult(fell=False, fall_reason="", summary=summary,
                          log={}, run_dir=Path("out"))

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
    ('[controller]\nmax_qp_failures = "twenty"\n',
     r"[controller] max_qp_failures: expected an integer >= 0, got "
     r"'twenty' (str)"),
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
     "max_step_length, max_turn_per_step, min_foot_separation, "
     "single_support, "
     "step_height, step_length"),
    ("[actuators]", "[actuator]",
     "[actuator]: unknown table (did you mean [actuators]?); allowed: "
     "description, name, [actuators], [controller], [frames], "
     "[posture], [sole_rectangle], [soles], [source], [walking]"),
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
     "argument --steps: expected an integer >= 0, got '-3'"),
    (["walk", "--steps", "2.5"],
     "argument --steps: expected an integer >= 0, got '2.5'"),
    (["walk", "--dt", "0"],
     "argument --dt: expected a finite number > 0, got '0'"),
    (["walk", "--mu", "nan"],
     "argument --mu: expected a finite number > 0, got 'nan'"),
    (["walk", "--speed", "0"],
     "argument --speed: expected a finite number > 0, got '0'"),
    (["walk", "--gait", "fly"], "argument --gait: invalid choice: 'fly'"),
    (["walk", "--control-dt", "0.0015"],
     "WalkConfig control_dt: expected a multiple of dt = 0.001 s, got "
     "0.0015 s"),
    (["walk", "--gait", "turn", "--steps", "1"],
     "WalkConfig steps: expected an integer >= 2 for the turn gait"),
    (["walk", "--robot", "asimo"], "Unknown robot 'asimo'"),
    (["walk", "--gait", "velocity"],
     "WalkConfig commands: the velocity gait needs at least one command"),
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
