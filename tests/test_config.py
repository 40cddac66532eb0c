"""Typed configuration: wbc.schema, robot descriptions, controller, walk."""

import dataclasses
import math
import re
from dataclasses import dataclass

import pytest

from wbc.app.config import WalkConfig, read_config_file
from wbc.control.settings import (
    MOVED,
    ControllerConfig,
    QpConfig,
    QpRecoveryConfig,
)
from wbc.exceptions import (
    InvalidConfig,
    InvalidGains,
    InvalidRobotDescription,
)
from wbc.model.robot import (
    find_description,
    known_robots,
    parse_description,
    robots_dirs,
)
from wbc.schema import check_fields, field_from_text, parse, setting


@dataclass(frozen=True)
class Inner:
    """A nested table."""

    n: int = setting(3, ge=1)
    w: float = setting(1.0, ge=0.0)


@dataclass(frozen=True)
class Outer:
    """A table with one field of each kind."""

    gain: float = setting(10.0, gt=0.0)
    on: bool = True
    mode: str = setting("fast", choices=("fast", "slow"))
    span: tuple[float, float] = setting(
        (0.0, 1.0), check=(lambda r: r[0] < r[1], "[min, max] with min < max"))
    names: list[str] = setting(default_factory=list)
    inner: Inner = setting(default_factory=Inner)

    def __post_init__(self):
        check_fields(self, table="outer")


@dataclass(frozen=True)
class Required:
    """A table with a required key."""

    frame: str
    size: float = 1.0


def _raises(table, message, cls=Outer):
    with pytest.raises(InvalidConfig, match="^" + re.escape(message) + "$"):
        parse(cls, table, source="my.toml", table="outer")


# --- the mechanism ---------------------------------------------------------
def test_defaults_and_typed_values():
    assert parse(Outer, {}) == Outer()
    out = parse(Outer, {"gain": 3, "span": [-1, 2], "inner": {"w": 2}})
    assert out.gain == 3.0 and type(out.gain) is float
    assert out.span == (-1.0, 2.0) and type(out.span) is tuple
    assert out.inner == Inner(n=3, w=2.0)


@pytest.mark.parametrize("table, message", [
    ({"gain": "x"}, "my.toml [outer] gain: expected a finite number > 0, "
     "got 'x' (str)"),
    ({"gain": True}, "my.toml [outer] gain: expected a finite number > 0, "
     "got True (bool)"),
    ({"gain": -1.0}, "my.toml [outer] gain: expected a finite number > 0, "
     "got -1.0 (float)"),
    ({"gain": math.inf}, "my.toml [outer] gain: expected a finite number > "
     "0, got inf (float)"),
    ({"on": 1}, "my.toml [outer] on: expected true or false, got 1 (int)"),
    ({"mode": "warp"}, "my.toml [outer] mode: expected one of 'fast', "
     "'slow', got 'warp' (str)"),
    ({"span": [1.0]}, "my.toml [outer] span: expected a list of 2 finite "
     "numbers, got [1.0] (list)"),
    ({"span": [2, 1]}, "my.toml [outer] span: expected [min, max] with min "
     "< max, got [2, 1] (list)"),
    ({"names": "a"}, "my.toml [outer] names: expected a list of strings, "
     "got 'a' (str)"),
    ({"inner": 3}, "my.toml [outer] inner: expected a table "
     "[outer.inner], got 3 (int)"),
])
def test_type_and_range_rules(table, message):
    _raises(table, message)


@pytest.mark.parametrize("value", [2.0, True, "2"])
def test_int_rejects_floats_bools_and_strings(value):
    _raises({"inner": {"n": value}},
            f"my.toml [outer.inner] n: expected an integer >= 1, got "
            f"{value!r} ({type(value).__name__})")


def test_unknown_key_lists_the_allowed_ones():
    _raises({"gian": 1.0},
            "my.toml [outer] gian: unknown key (did you mean 'gain'?); "
            "allowed: gain, mode, names, on, span, [outer.inner]")
    _raises({"inner": {"x": 1}},
            "my.toml [outer.inner] x: unknown key; allowed: n, w")


def test_unknown_table_lists_the_allowed_ones():
    _raises({"iner": {"n": 2}},
            "my.toml [outer.iner]: unknown table (did you mean "
            "[outer.inner]?); allowed: gain, mode, names, on, span, "
            "[outer.inner]")


def test_missing_key():
    _raises({}, "my.toml [outer]: missing key 'frame' (expected a string)",
            cls=Required)


def test_base_is_updated_key_by_key():
    base = Outer(gain=2.0, inner=Inner(n=5, w=3.0))
    out = parse(Outer, {"inner": {"w": 4}}, base=base)
    assert out == Outer(gain=2.0, inner=Inner(n=5, w=4.0))


def test_python_construction_is_checked_too():
    with pytest.raises(InvalidConfig, match=re.escape(
            "Outer [outer] gain: expected a finite number > 0, got 'x' "
            "(str)")):
        Outer(gain="x")
    assert Outer(span=[0, 2]).span == (0.0, 2.0)


def test_field_from_text():
    assert field_from_text(Inner, "n", "4") == 4
    with pytest.raises(InvalidConfig, match=re.escape(
            "expected an integer >= 1, got '4.5'")):
        field_from_text(Inner, "n", "4.5")


# --- robot descriptions ----------------------------------------------------
@pytest.mark.parametrize("path", sorted(
    p for d in robots_dirs() if d.is_dir() for p in d.glob("*.toml")))
def test_every_robot_description_parses(path):
    desc = parse_description(path)
    assert desc.name == path.stem
    assert desc.walking_limits.com_height is not None
    ControllerConfig.for_description(desc).check_gains(
        desc.walking_limits.com_height)


def _bad_copy(tmp_path, old, new):
    text = find_description("talos_reduced").path.read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, message", [
    ("[actuators]", "[actuator]",
     "[actuator]: unknown table (did you mean [actuators]?); allowed: "
     "description, name, [actuators], [controller], [frames], "
     "[posture], [sensors], [sole_rectangle], [soles], [source], [walking]"),
    ("max_step_length", "max_step_lenght",
     "[walking] max_step_lenght: unknown key (did you mean "
     "'max_step_length'?); allowed: com_height, double_support, "
     "max_recovery_step_length, max_step_drop, max_step_length, "
     "max_step_rise, "
     "max_turn_per_step, min_double_support, "
     "min_foot_separation, min_single_support, single_support, "
     "step_height, step_length, terrain_foot_separation"),
    ("step_height = 0.05", 'step_height = "x"',
     "[walking] step_height: expected a finite number > 0, got 'x' (str)"),
    ('torso = "torso_2_link"', "torso = 2",
     "[frames] torso: expected a string, got 2 (int)"),
    ("armature = 0.1", "armature = -0.1",
     "[actuators] armature: expected a finite number >= 0, got -0.1 "
     "(float)"),
])
def test_bad_robot_description_names_the_file(tmp_path, old, new, message):
    path = _bad_copy(tmp_path, old, new)
    with pytest.raises(InvalidRobotDescription,
                       match="^" + re.escape(f"{path} {message}") + "$"):
        parse_description(path)


def test_bad_robot_controller_table_names_the_file(tmp_path):
    path = _bad_copy(tmp_path, "[actuators]",
                     "[controller]\nzeta = \"x\"\n\n[actuators]")
    desc = parse_description(path)
    with pytest.raises(InvalidRobotDescription, match=re.escape(
            f"{path} [controller] zeta: expected a finite number > 0, got "
            f"'x' (str)")):
        ControllerConfig.for_description(desc)


def test_a_moved_key_in_a_robot_description_says_where_it_went(tmp_path):
    path = _bad_copy(tmp_path, "[actuators]",
                     "[controller]\ncom_servo_lag = 0.1\n\n[actuators]")
    desc = parse_description(path)
    with pytest.raises(InvalidRobotDescription, match="^" + re.escape(
            f"{path} [controller] com_servo_lag: moved to "
            f"[controller.servo_lag] time_constant") + "$"):
        ControllerConfig.for_description(desc)


@pytest.mark.parametrize("old", sorted(MOVED))
def test_every_moved_key_is_refused_with_its_new_place(old):
    """Each flat key of MOVED is refused with one line naming the
    sub-table and key it moved to; that key exists there, and a value
    given there is the one used."""
    sub, new = MOVED[old]
    with pytest.raises(InvalidConfig, match="^" + re.escape(
            f"my.toml [controller] {old}: moved to [controller.{sub}] "
            f"{new}") + "$"):
        ControllerConfig().updated({old: 1}, source="my.toml")
    table = type(getattr(ControllerConfig(), sub))
    assert new in {f.name for f in dataclasses.fields(table)}
    value = getattr(getattr(ControllerConfig(), sub), new)
    given = (not value) if isinstance(value, bool) else (
        type(value)(value + 1) if value < 1 else type(value)(value / 2))
    cfg = ControllerConfig().updated({sub: {new: given}})
    assert getattr(getattr(cfg, sub), new) == given


def test_the_sub_tables_are_the_strategies_the_adapter_the_estimator():
    tables = {f.name for f in dataclasses.fields(ControllerConfig)
              if dataclasses.is_dataclass(f.default_factory)}
    assert tables == {"qp", "angular_momentum", "orientation_recovery",
                      "servo_lag", "qp_recovery", "step_adaptation",
                      "estimator"}
    assert not set(MOVED) & {f.name for f in dataclasses.fields(
        ControllerConfig) if f.name not in tables}


def test_invalid_toml_names_the_file(tmp_path):
    path = _bad_copy(tmp_path, "[frames]", "[frames")
    with pytest.raises(InvalidRobotDescription,
                       match=re.escape(f"{path}: not valid TOML")):
        parse_description(path)


# --- controller settings ---------------------------------------------------
def test_controller_config_from_robot_tables():
    desc = find_description("talos_reduced")
    cfg = ControllerConfig.for_description(desc, {"qp": {"mu": 0.5}})
    assert cfg.armature == 0.1          # [actuators]
    assert cfg.step_height == 0.05      # [walking]
    assert cfg.qp == dataclasses.replace(QpConfig(), mu=0.5)


@pytest.mark.parametrize("table, message", [
    ({"gamma": "x"}, "[controller] gamma: expected a finite number > 0, "
     "got 'x' (str)"),
    ({"gamma": True}, "[controller] gamma: expected a finite number > 0, "
     "got True (bool)"),
    ({"qp_recovery": {"max_failures": "twenty"}},
     "[controller.qp_recovery] max_failures: expected an integer >= 0, "
     "got 'twenty' (str)"),
    ({"step_adaptation": {"threshold": 0.0}},
     "[controller.step_adaptation] threshold: expected a finite number "
     "> 0 and <= 10, got 0.0 (float)"),
    ({"angular_momentum": 5.0}, "[controller] angular_momentum: expected "
     "a table [controller.angular_momentum], got 5.0 (float)"),
    ({"max_qp_failures": 3}, "[controller] max_qp_failures: moved to "
     "[controller.qp_recovery] max_failures"),
    ({"step_adaptation": False}, "[controller] step_adaptation: moved to "
     "[controller.step_adaptation] enabled"),
    ({"orientation_recovery_weight": 0.0}, "[controller] "
     "orientation_recovery_weight: moved to "
     "[controller.orientation_recovery] weight"),
    ({"step_height": "x"}, "[controller] step_height: expected a finite "
     "number > 0, got 'x' (str)"),
    ({"qp_backend": "osqp"}, "[controller] qp_backend: expected one of "
     "'proxqp', 'daqp_core', 'daqp', got 'osqp' (str)"),
    ({"qp": {"max_iter": 2.5}}, "[controller.qp] max_iter: expected an "
     "integer >= 1, got 2.5 (float)"),
])
def test_controller_table_errors(table, message):
    desc = find_description("talos_reduced")
    with pytest.raises(InvalidConfig,
                       match="^" + re.escape(f"my.toml {message}") + "$"):
        ControllerConfig.for_description(desc, table, source="my.toml")


def test_controller_config_checks_python_values():
    with pytest.raises(InvalidConfig, match=re.escape(
            "ControllerConfig [controller] max_touchdown_delay: expected a "
            "finite number >= 0, got -1.0 (float)")):
        ControllerConfig(max_touchdown_delay=-1.0)
    with pytest.raises(InvalidConfig, match=re.escape(
            "QpRecoveryConfig [controller.qp_recovery] max_failures: "
            "expected an integer >= 0, got 2.0 (float)")):
        QpRecoveryConfig(max_failures=2.0)
    with pytest.raises(InvalidConfig, match=re.escape(
            "QpConfig [controller.qp] w_com: expected a finite number >= "
            "0, got -1.0 (float)")):
        QpConfig(w_com=-1.0)


def test_gain_condition_at_parse_time():
    cfg = ControllerConfig(gamma=3.0)
    gmin = cfg.gamma_min(0.877)
    with pytest.raises(InvalidGains, match=re.escape(
            f"my.toml [controller] gamma: gains outside (19): expected "
            f"gamma > gamma_min = {gmin:.4f} 1/s (omega2 = g / com_height "
            f"= 11.186 1/s^2, com_height = 0.877 m), got gamma = 3.0, zeta "
            f"= 0.707, alpha = 1.0; set check_gain_condition = false in "
            f"[controller] to opt out ((19) is only sufficient)")):
        cfg.check_gains(0.877, source="my.toml")
    with pytest.raises(InvalidGains, match=r"zeta: gains outside \(19\)"):
        ControllerConfig(zeta=1.5).check_gains(None)
    ControllerConfig(gamma=3.0, check_gain_condition=False).check_gains(0.877)


# --- the walk configuration ------------------------------------------------
def test_walk_config_checks_itself():
    with pytest.raises(InvalidConfig, match=re.escape(
            "WalkConfig gait: expected one of 'straight', 'turn', "
            "'in-place', 'paper', 'velocity', got 'fly' (str)")):
        WalkConfig(gait="fly")
    with pytest.raises(InvalidConfig, match=re.escape(
            "WalkConfig steps: expected an integer >= 2, got 2.0 (float)")):
        WalkConfig(steps=2.0)
    with pytest.raises(InvalidConfig, match=re.escape(
            "WalkConfig control_dt: expected a multiple of dt = 0.001 s, "
            "got 0.0015 s")):
        WalkConfig(control_dt=0.0015)
    with pytest.raises(InvalidConfig, match=re.escape(
            "WalkConfig.controller [controller] gamm: unknown key (did you "
            "mean 'gamma'?)")):
        WalkConfig(controller={"gamm": 3.0})
    with pytest.raises(InvalidGains, match=re.escape(
            "WalkConfig.controller [controller] gamma: gains outside (19)")):
        WalkConfig(controller={"gamma": 3.0})
    ok = WalkConfig(controller={"gamma": 3.0, "check_gain_condition": False},
                    control_dt=0.002, state="true")
    # the estimate reads every sample: a tick longer than the sensors'
    # period is refused, naming the description's table
    with pytest.raises(InvalidConfig, match=r"control_dt: .*talos_reduced"
                       r".toml \[sensors\] imu rate: expected a period "
                       r"that is a multiple of the control tick 0.002 s"):
        WalkConfig(control_dt=0.002)
    assert ok.controller_config().gamma == 3.0
    with pytest.raises(InvalidConfig, match="mu: expected a finite number"):
        dataclasses.replace(ok, mu=0.0)


def test_walk_config_known_robots():
    for name in known_robots():
        assert WalkConfig(robot=name).controller_config().gamma == 10.0


def test_config_file(tmp_path):
    path = tmp_path / "my.toml"
    path.write_text("[controller]\ngamma = 12\n[controller.qp]\nmu = 0.5\n")
    assert read_config_file(path).controller == {"gamma": 12,
                                                 "qp": {"mu": 0.5}}
    path.write_text("[controler]\ngamma = 12\n")
    with pytest.raises(InvalidConfig, match="^" + re.escape(
            f"{path} [controler]: unknown table (did you mean "
            f"[controller]?); allowed: [controller], [plant], [state], "
            f"[terrain]") + "$"):
        read_config_file(path)
    with pytest.raises(InvalidConfig, match=re.escape(
            f"{tmp_path / 'none.toml'}: no such file")):
        read_config_file(tmp_path / "none.toml")


def test_config_file_plant_engine(tmp_path):
    path = tmp_path / "plant.toml"
    path.write_text("[plant]\nengine = 'mujoco'\n")
    assert read_config_file(path).plant.engine == "mujoco"
    assert read_config_file(path).controller == {}
    path.write_text("[controller]\ngamma = 12\n")
    assert read_config_file(path).plant is None
    path.write_text("[plant]\nengine = 'bullet'\n")
    with pytest.raises(InvalidConfig, match=re.escape(
            f"{path} [plant] engine")):
        read_config_file(path)
    assert WalkConfig(plant="mujoco").plant == "mujoco"
    with pytest.raises(InvalidConfig, match="plant"):
        WalkConfig(plant="bullet")


def test_declared_default_of_a_field_and_of_a_parameter():
    from dataclasses import dataclass

    from wbc.schema import declared_default

    @dataclass(frozen=True)
    class Table:
        c: int = setting()
        a: float = setting(2.5, gt=0.0)
        b: list = setting(default_factory=lambda: [1])

    def f(x, y=3, *, z="z"):
        return x

    assert declared_default(Table, "a") == 2.5
    assert declared_default(Table, "b") == [1]
    assert declared_default(f, "y") == 3 and declared_default(f, "z") == "z"
    for owner, name in ((Table, "c"), (Table, "d"), (f, "x"), (f, "w")):
        with pytest.raises(TypeError, match=f"no .*'{name}' with a default"):
            declared_default(owner, name)


def test_config_file_and_controller_table_parsed_once(tmp_path, monkeypatch,
                                                      talos):
    """``wbc walk --config``: the file read and parsed once, its
    ``[controller]`` table parsed once into the walk's typed settings."""
    import wbc.app.config
    import wbc.control.settings
    from wbc.app.cli import build_parser
    from wbc.app.commands import walk_config
    from wbc.app.walk import build_walk

    path = tmp_path / "my.toml"
    path.write_text("[controller]\ngamma = 12\n[controller.qp]\nmu = 0.5\n"
                    "[plant]\nengine = 'pinocchio'\n")
    reads, parses = [], []
    load_toml, parse = wbc.app.config.load_toml, wbc.control.settings.parse

    def counted_load(p, *args, **kwargs):
        reads.append(str(p))
        return load_toml(p, *args, **kwargs)

    def counted_parse(cls, values, **kwargs):
        if kwargs.get("source") == str(path):
            parses.append(kwargs.get("table"))
        return parse(cls, values, **kwargs)

    monkeypatch.setattr(wbc.app.config, "load_toml", counted_load)
    monkeypatch.setattr(wbc.control.settings, "parse", counted_parse)
    args = build_parser().parse_args(
        ["walk", "--config", str(path), "--steps", "2"])
    config = walk_config(args)
    walk = build_walk(config, robot=talos)
    assert reads == [str(path)]
    assert parses == ["controller"]
    assert walk.controller_config is config.controller_config()
    assert (walk.controller_config.gamma,
            walk.controller_config.qp.mu) == (12.0, 0.5)
