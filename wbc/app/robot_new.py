r"""``wbc robots new``: a walking robot description written from a URDF.

:func:`new_robot` analyses the URDF (:func:`wbc.model.generate.analyze_urdf`:
legs, feet, soles, checks, standing posture), derives the walking
defaults from the leg length and the LIPM's natural frequency and the
gains from (19) (:func:`walking_defaults`, :func:`gains`), and writes the
description TOML with every value commented by how it was found
(:func:`description_text`). The check that follows is
:func:`wbc.app.robot_check.check_robot`.

Rules, with :math:`L` the leg length (hip joint above the sole, straight
legs) and :math:`\omega = \sqrt{g / z_c}` (:math:`z_c` the COM height of
the standing posture):

- single support :math:`2.5 / \omega` and double support 0.4 of it
  (rounded to 0.05 s): a swing of 2.5 LIPM time constants;
- step length :math:`0.25 L`, reach :math:`0.5 L` (rounded down to 5 cm),
  step height :math:`0.06 L` (to 1 cm);
- recovery reach (``max_recovery_step_length``, the longest step after a
  push): 90 % of the straight-leg reach of the standing posture
  (:func:`wbc.model.reach.recovery_reach`), at least the plan's reach;
- least foot separation: the sole's width plus 2 cm (the feet never
  touch), at most 0.8 of the standing one (to 1 cm);
- gains: zeta 0.707, alpha 1, gamma the controller's default 10 1/s when
  it is at least 1.5 gamma_min of (19), else 1.5 gamma_min rounded up;
- a stiffer posture task (``w_posture`` :data:`STIFF_POSTURE`) when a
  joint off the legs has a torque limit under :data:`WEAK_JOINT` of
  :math:`m g L` (weight times leg length): the QP otherwise uses such
  light joints (a head, wrists) to absorb angular momentum until they
  reach their limits (Romeo: robots/romeo/romeo_reduced.toml).
"""

from __future__ import annotations

import importlib.metadata
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..control.settings import ControllerConfig
from ..control.zmp_controller import gamma_min
from ..exceptions import InvalidConfig
from ..geometry import GRAVITY
from ..model.description import SIDES
from ..model.generate import BipedAnalysis, analyze_urdf, imu_frame
from ..model.loading import package_root
from ..model.reach import recovery_reach, straight_leg_reach
from .outputs import claim_description, keep_backup, stamped

#: Ratio of the gain gamma to gamma_min of (19) kept at least.
GAMMA_MARGIN = 1.5
#: A joint off the legs is weak below this fraction of m g L.
WEAK_JOINT = 0.01
#: ``[controller.qp] w_posture`` of a robot with weak joints.
STIFF_POSTURE = 10.0


def weak_joints(analysis: BipedAnalysis) -> list[str]:
    """Joints off the legs whose torque limit is under WEAK_JOINT m g L."""
    model = analysis.model
    limit = WEAK_JOINT * analysis.mass * GRAVITY * analysis.leg_length
    legs = analysis.leg_joints
    out = []
    for j in range(2, model.njoints):
        name = model.names[j]
        if name in legs or not model.nvs[j]:
            continue
        tau = analysis.torque_limits.get(
            name, float(model.effortLimit[model.idx_vs[j]]))
        if tau < limit:
            out.append(name)
    return out


@dataclass(frozen=True)
class WalkingDefaults:
    """The ``[walking]`` values derived for a robot.

    Attributes:
        omega: LIPM natural frequency, in [1/s].
        step_length: Default step length, in [m].
        max_step_length: Reach of a footstep plan, in [m].
        max_recovery_step_length: Reach of a step adapted to a push, in
            [m].
        straight_leg_reach: The straight-leg reach it is a share of, in
            [m].
        step_height: Swing-foot clearance, in [m].
        single_support: Swing duration, in [s].
        double_support: Double support between steps, in [s].
        min_foot_separation: Least lateral distance of the sole centres,
            in [m].
        com_height: COM height of the standing posture, in [m].
        separation: Lateral distance of the sole centres standing, in [m].
    """

    omega: float
    step_length: float
    max_step_length: float
    max_recovery_step_length: float
    straight_leg_reach: float
    step_height: float
    single_support: float
    double_support: float
    min_foot_separation: float
    com_height: float
    separation: float


def _round(value: float, step: float, how: str = "nearest") -> float:
    n = value / step
    k = math.floor(n) if how == "down" else math.ceil(n) if how == "up" \
        else round(n)
    return float(round(k * step, 10))


def sole_separation(analysis: BipedAnalysis) -> float:
    """Lateral distance of the sole rectangles' centres standing, in [m]."""
    model, q = analysis.model, analysis.posture
    assert q is not None
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    ys = []
    for side in SIDES:
        foot = analysis.feet[side]
        oMf = data.oMf[model.getFrameId(foot.sole_frame)]
        x0, x1, y0, y1 = foot.rectangle
        ys.append(float((oMf * np.array([0.5 * (x0 + x1),
                                         0.5 * (y0 + y1), 0.0]))[1]))
    return abs(ys[0] - ys[1])


def walking_defaults(analysis: BipedAnalysis) -> WalkingDefaults:
    """The walking defaults of the module's rules."""
    L, zc = analysis.leg_length, analysis.com_height
    omega = math.sqrt(GRAVITY / zc)
    ss = max(0.3, _round(2.5 / omega, 0.05))
    sep = sole_separation(analysis)
    width = max(f.rectangle[3] - f.rectangle[2]
                for f in analysis.feet.values())
    model, q = analysis.model, analysis.posture
    assert q is not None
    soles = {s: model.getFrameId(f.sole_frame)
             for s, f in analysis.feet.items()}
    reach = max(0.05, _round(0.5 * L, 0.05, "down"))
    straight = straight_leg_reach(model, q, soles)
    return WalkingDefaults(
        omega=omega, step_length=_round(0.25 * L, 0.01),
        max_step_length=reach,
        max_recovery_step_length=max(reach, recovery_reach(straight)),
        straight_leg_reach=straight,
        step_height=max(0.01, _round(0.06 * L, 0.01)),
        single_support=ss, double_support=max(0.1, _round(0.4 * ss, 0.05)),
        min_foot_separation=_round(min(width + 0.02, 0.8 * sep), 0.01),
        com_height=round(zc, 3), separation=sep)


def gains(com_height: float) -> tuple[float, float, float, float]:
    """``(gamma, zeta, alpha, gamma_min)`` for a COM height in [m]."""
    zeta, alpha = 0.707, 1.0
    gmin = gamma_min(GRAVITY / com_height, zeta, alpha)
    gamma = ControllerConfig().gamma
    if gamma < GAMMA_MARGIN * gmin:
        gamma = _round(GAMMA_MARGIN * gmin, 0.5, "up")
    return gamma, zeta, alpha, gmin


def urdf_source(urdf: Path, out_dir: Path) -> dict[str, str]:
    """The ``[source]`` keys that find ``urdf`` again.

    An installed distribution's file is named by its distribution, the
    folder its ``package://`` URIs resolve against (relative to the
    distribution) and its path there; any other file by ``urdf_file``,
    relative to the description's folder when it can be.
    """
    urdf = Path(urdf).resolve()
    root = package_root(urdf)
    for dist in importlib.metadata.distributions():
        base = Path(str(dist.locate_file(""))).resolve()
        if not root.is_relative_to(base):
            continue
        rel = urdf.relative_to(base)
        if any(Path(str(f)) == rel for f in dist.files or ()):
            return {"package": dist.metadata["Name"],
                    "share": str(root.relative_to(base).as_posix()),
                    "urdf": str(urdf.relative_to(root).as_posix())}
    try:
        where = urdf.relative_to(Path(out_dir).resolve()).as_posix()
    except ValueError:
        where = str(urdf)
    return {"urdf_file": where}


def _q(text: str) -> str:
    """A TOML basic string."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _num(value: float, digits: int = 4) -> str:
    return f"{round(float(value), digits):g}"


def description_text(analysis: BipedAnalysis, name: str,
                     source: dict[str, str]) -> str:
    """The description TOML, each value commented by how it was found."""
    a = analysis
    assert a.posture is not None
    w = walking_defaults(a)
    gamma, zeta, alpha, gmin = gains(w.com_height)
    model = a.model
    mass = a.mass
    lines = [
        f"# Written by `wbc robots new` from {a.urdf.name}: {model.nv - 6} "
        f"actuated joints, nv {model.nv}, {mass:.1f} kg.",
        "# Every value says how it was found; edit any of them, then "
        f"`wbc robots check {name}`.",
        f"name = {_q(name)}",
        f"description = {_q(f'{name}: generated from {a.urdf.name}')}",
        "",
        "[source]",
    ]
    for key, value in source.items():
        lines.append(f"{key} = {_q(value)}")
    lines += [
        "# reference posture: the [posture] table below (computed)",
        "",
        "[frames]",
        f"base = {_q(a.base_frame)}    # root link of the URDF (the first "
        "with mass)",
        f"torso = {_q(a.torso_frame)}    # where the single chain from the "
        "base to the arms and head branches",
    ]
    rects = {s: a.feet[s].rectangle for s in SIDES}
    same = np.allclose(rects["left"], rects["right"], atol=5e-4)
    for side in SIDES:
        f = a.feet[side]
        lines += ["", f"# {side} foot: joint {f.joint} (leg "
                  f"{' -> '.join(f.leg)}), the lowest body of its leg",
                  f"[soles.{side}]"]
        if f.sole_existing:
            lines.append(f"frame = {_q(f.sole_frame)}    # the URDF's "
                         "sole frame (level, on the foot's bottom)")
        else:
            lines += [
                f"frame = {_q(f.sole_frame)}    # new: under the ankle "
                "joint, on the foot's lowest point, level, x forward",
                f"parent = {_q(f.body)}",
                "translation = [" + ", ".join(_num(v, 5)
                                              for v in f.translation)
                + "]    # in parent, in m",
                "rpy = [" + ", ".join(_num(v, 5) for v in f.rpy) + "]",
            ]
        geoms = ", ".join(_q(g) for g in f.geometries)
        lines.append(f"collision_geometries = [{geoms}]    # every "
                     "collision geometry of the foot")
        if not same:
            x0, x1, y0, y1 = f.rectangle
            lines += [
                f"x = [{_num(x0)}, {_num(x1)}]    # bottom 10 mm of the "
                "foot's geometry in the sole frame, in m",
                f"y = [{_num(y0)}, {_num(y1)}]    # (measure_rectangle)"]
    if same:
        x0, x1, y0, y1 = rects["left"]
        lines += ["", "# Contact rectangle in the sole frame, in m: "
                  "bounding box of the bottom 10 mm",
                  "# of each foot's collision geometry "
                  "(wbc.model.soles.measure_rectangle), the same for both",
                  "[sole_rectangle]",
                  f"x = [{_num(x0)}, {_num(x1)}]",
                  f"y = [{_num(y0)}, {_num(y1)}]"]
    legs = a.leg_joints
    lines += [
        "",
        "# Standing posture, in rad (wbc.model.generate.standing_posture): "
        "damped least",
        "# squares on Pinocchio with the base level, both soles flat and "
        "level under the",
        f"# hips, the COM over the support's centre at "
        f"{a.com_height / a.straight_com_height:.3f} of its straight-leg "
        f"height ({a.straight_com_height:.3f} m)",
        f"# = {a.com_height:.3f} m, knees ({', '.join(a.knees.values())}) "
        f"bent forward, joints {0.02:g} rad inside their",
        f"# limits; the joints off the legs at rest: {a.rest_rule}. "
        "Joints not listed: 0.",
        "[posture]",
    ]
    for j in range(2, model.njoints):
        if model.nqs[j] != 1:
            continue
        angle = float(a.posture[model.idx_qs[j]])
        if abs(angle) < 1e-5:
            continue
        tag = "leg" if model.names[j] in legs else "rest"
        lines.append(f"{model.names[j]} = {angle:.5f}    # {tag}")
    speed = w.step_length / (w.single_support + w.double_support)
    lines += [
        "",
        f"# Walking defaults from the leg length L = {a.leg_length:.3f} m "
        f"(hip joint above the sole,",
        f"# straight legs) and the LIPM frequency omega = sqrt(g / "
        f"com_height) = {w.omega:.3f} 1/s",
        f"# ({speed:.2f} m/s); see wbc/app/robot_new.py for the rules.",
        "[walking]",
        f"step_length = {_num(w.step_length)}    # 0.25 L, to 1 cm",
        f"max_step_length = {_num(w.max_step_length)}    # 0.5 L, rounded "
        "down to 5 cm",
        f"max_recovery_step_length = {_num(w.max_recovery_step_length)}    "
        f"# 90 % of the straight-leg reach {w.straight_leg_reach:.3f} m "
        "(wbc.model.reach), at least max_step_length",
        f"step_height = {_num(w.step_height)}    # 0.06 L, to 1 cm",
        f"single_support = {_num(w.single_support)}    # 2.5 / omega, to "
        "0.05 s",
        f"double_support = {_num(w.double_support)}    # 0.4 single "
        "support, to 0.05 s",
        f"min_foot_separation = {_num(w.min_foot_separation)}    # sole "
        f"width + 2 cm, at most 0.8 of the standing {w.separation:.3f} m",
        f"com_height = {_num(w.com_height, 3)}    # the standing posture's "
        "COM height, in m",
        "",
        f"# Gains of (18): gamma_min of (19) = omega / sqrt((4 - alpha^2) "
        f"zeta^2 - 1) = {gmin:.3f} 1/s;",
        f"# gamma the controller's default when >= {GAMMA_MARGIN:g} "
        f"gamma_min, else {GAMMA_MARGIN:g} gamma_min rounded up to 0.5",
        "[controller]",
        f"gamma = {_num(gamma)}    # {gamma / gmin:.2f} gamma_min",
        f"zeta = {_num(zeta)}",
        f"alpha = {_num(alpha)}",
        "",
    ]
    weak = weak_joints(a)
    if weak:
        limit = WEAK_JOINT * a.mass * GRAVITY * a.leg_length
        lines += [
            f"# {len(weak)} joints off the legs have torque limits under "
            f"{WEAK_JOINT:g} m g L = {limit:.2f} N m",
            f"# ({', '.join(weak[:5])}{', ...' if len(weak) > 5 else ''}):"
            " a stiffer posture task keeps the QP from",
            "# absorbing angular momentum with them",
            "[controller.qp]",
            f"w_posture = {_num(STIFF_POSTURE)}",
            ""]
    lines += [
        "[actuators]",
        f"armature = {_num(a.armature)}    # 1e-3 kg m^2 per kg of robot "
        "(at least 0.01), 1 digit",
    ]
    for table, values, unit in (
            ("torque_limits", a.torque_limits, "N m"),
            ("velocity_limits", a.velocity_limits, "rad/s")):
        if values:
            lines += ["", f"# no {table.replace('_', ' ')[:-1]} in the "
                      f"URDF: the model's smallest ({unit})",
                      f"[actuators.{table}]"]
            lines += [f"{_q(k)} = {_num(v)}" for k, v in values.items()]
    lines += [
        "",
        "# Sensors (wbc/model/sensor_specs.py): an IMU at the base (a frame",
        "# named *imu* on the base if the URDF has one), figures of a",
        "# consumer MEMS IMU class (Bosch BMI088 datasheet noise densities;",
        "# bias walks representative), encoder positions exact, velocities",
        "# differenced, no foot F/T sensor: replace them with your robot's",
        "# datasheet values",
        "[sensors.imu]",
        f"frame = {_q(imu_frame(model, a.base_frame))}",
        "gyro_noise = 2.4e-4    # [rad/s/sqrt(Hz)]",
        "gyro_bias_walk = 2.0e-5    # [rad/s^2/sqrt(Hz)]",
        "accel_noise = 1.7e-3    # [m/s^2/sqrt(Hz)]",
        "accel_bias_walk = 1.0e-4    # [m/s^3/sqrt(Hz)]",
        "",
        "[sensors.encoders]",
        "resolution = 0.0    # [rad]",
        "velocity = \"difference\"",
    ]
    notes = [f for f in a.findings if f.kind in ("mimic", "continuous")]
    if notes:
        lines += ["", "# Model checks (nothing set for these):"]
        lines += [f"# - {f.message}" for f in notes]
    return "\n".join(lines) + "\n"


@dataclass
class NewRobot:
    """What :func:`new_robot` wrote.

    Attributes:
        name: Description name.
        path: The description file.
        analysis: The URDF's analysis.
        defaults: The walking defaults.
        gains: ``(gamma, zeta, alpha, gamma_min)``.
        backup: Where an edited description it wrote over was kept, or
            None.
    """

    name: str
    path: Path
    analysis: BipedAnalysis
    defaults: WalkingDefaults
    gains: tuple[float, float, float, float]
    backup: Path | None = None


def new_robot(urdf: str | Path, srdf: str | Path | None = None,
              name: str = "", out_dir: str | Path = "out/robots",
              reference: str = "half_sitting", *,
              force: bool = False) -> NewRobot:
    """Write ``out_dir/<name>.toml`` from a URDF (see the module).

    The file is claimed before the analysis
    (:func:`~wbc.app.outputs.claim_description`): an existing one is
    written over only with ``force``, and then kept as a backup when it
    was edited since (or not written by ``wbc robots new``). The file's
    first line is the digest of the rest (:func:`~wbc.app.outputs.stamped`),
    so that an edit shows.

    Args:
        urdf: The URDF file.
        srdf: An SRDF whose ``reference`` configuration puts the arms at
            rest (None: neutral).
        name: Description name (empty: the URDF's stem).
        out_dir: Folder of the description (put it on
            ``WBC_ROBOTS_PATH`` to walk it).
        reference: The SRDF's configuration name.
        force: Write over an existing description.

    Returns:
        What was written.

    Raises:
        InvalidConfig: A missing URDF or SRDF, a bad name, or a
            description that may not be written.
        RobotDataMissing: Pinocchio cannot build the model.
        NotABiped: Not two legs and feet.
        InvalidRobotDescription: No standing posture.
    """
    urdf = Path(urdf)
    for label, path in (("URDF", urdf), ("SRDF", srdf)):
        if path is not None and not Path(path).is_file():
            raise InvalidConfig(f"wbc robots new: {label} {path} not found")
    name = name or urdf.stem
    if not name.replace("_", "").replace("-", "").isalnum():
        raise InvalidConfig(f"wbc robots new --name: expected letters, "
                            f"digits, '_' and '-', got {name!r}")
    out = Path(out_dir)
    path = claim_description(out, name, force=force)
    analysis = analyze_urdf(urdf, package_root(urdf),
                            Path(srdf) if srdf else None,
                            reference if srdf else "")
    text = description_text(analysis, name, urdf_source(urdf, out))
    out.mkdir(parents=True, exist_ok=True)
    backup = keep_backup(path)
    path.write_text(stamped(text))
    w = walking_defaults(analysis)
    return NewRobot(name=name, path=path, analysis=analysis, defaults=w,
                    gains=gains(w.com_height), backup=backup)
