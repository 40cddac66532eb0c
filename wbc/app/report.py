"""``wbc report``: the walks of Talos and of the other robots.

``wbc report`` writes docs/walking.md (Talos's four walks); ``wbc report
--robot NAME`` runs a robot's walks (a)-(c) at its description's defaults
and rewrites its section of docs/robots.md. :func:`limit_warnings` says
why a finished walk was at its limits.
"""

from __future__ import annotations

import dataclasses
import math
import platform
import re
import shutil
from importlib.metadata import version
from pathlib import Path
from typing import Any

from ..exceptions import InvalidConfig
from ..model.robot import find_description, known_robots, load_robot
from ..planning import gaits
from ..planning.velocity import VelocityCommand
from ..simulation.loop import DEFAULT_STATE, STATE_SOURCES, TRUE_STATE
from ..simulation.metrics import AT_LIMIT_RATIO, joints_at_limit
from .outputs import Output, claim_doc, claim_output
from .walk import WalkConfig, WalkResult, run_walk

#: ZMP margin under which a finished walk gets a warning line, in [m].
WARN_ZMP_MARGIN = 5e-3
#: Fraction of a torque or velocity limit that counts as reaching it.
WARN_LIMIT_RATIO = AT_LIMIT_RATIO

WALKS = {
    "a": ("10 steps straight ahead, 0.25 m steps",
          WalkConfig(gait="straight", steps=10, step_length=0.25)),
    "b": ("90 degree turn over 10 steps",
          WalkConfig(gait="turn", steps=10, turn_angle=math.pi / 2)),
    "c": ("20 s of stepping in place",
          WalkConfig(gait="in-place", duration=20.0)),
    "d": ("the paper's periodic gait (10-13) scaled to Talos",
          WalkConfig(gait="paper", steps=10)),
}

WALK_D_NOTE = (
    "Walk (d) is the paper's periodic footstep and ZMP pattern (10)-(11) "
    "on Talos's real feet (A = half the sole-centre separation, 0.085 m, "
    "ERRATA 10; B = 0.25 m; T0 = 1 s, of which 0.2 s double support where "
    "the paper's ZMP jumps), started and stopped at rest. Its COG "
    "reference comes from the bounded planner, the n -> infinity limit "
    "of the Fourier series (12)-(13) (two-sided exponential kernel) with "
    "start/stop windows, because the truncated series (12)-(13) starts "
    "moving (c_x(0) = -B/2, c_y'(0) != 0) and never stops; the Fourier "
    "planner itself is reproduced on the paper's model in docs/paper.md.")

ROWS = [
    ("fell", "fell", "{}"),
    ("simulated time [s]", "duration_simulated", "{:.2f}"),
    ("COM RMS error x [mm]", "com_rms_error_x", "{:.2f}", 1e3),
    ("COM RMS error y [mm]", "com_rms_error_y", "{:.2f}", 1e3),
    ("final COM error to plan [mm]", "com_final_error", "{:.3f}", 1e3),
    ("measured ZMP RMS distance to reference [mm]", "zmp_rms_distance",
     "{:.1f}", 1e3),
    ("ZMP stability margin, min [mm]", "zmp_margin_min", "{:.1f}", 1e3),
    ("ZMP stability margin, median [mm]", "zmp_margin_median", "{:.1f}",
     1e3),
    ("max stance sole slip [mm]", "max_sole_slip", "{:.3f}", 1e3),
    ("max stance sole tilt [deg]", "max_sole_tilt_deg", "{:.3f}"),
    ("friction cone max excess |f_t| - mu f_n [N]",
     "friction_cone_max_excess", "{:.1e}"),
    ("peak torque / limit", "tau_over_limit_max", "{:.3f}"),
    ("QP failures", "qp_failures", "{}"),
    ("QP cold restarts", "qp_cold_restarts", "{}"),
    ("QP iterations median / p99", ("qp_iterations_median",
                                    "qp_iterations_p99"), "{:.0f} / {:.0f}"),
    ("QP solve time median / p99 [ms]", ("qp_time_median", "qp_time_p99"),
     "{:.3f} / {:.3f}", 1e3),
    ("control tick median / p99 [ms]", ("tick_time_median",
                                        "tick_time_p99"),
     "{:.3f} / {:.3f}", 1e3),
    ("control tick max [ms] / ticks over the control period",
     ("tick_time_max", "ticks_over_period"), "{:.2f} / {:.0f}", (1e3, 1)),
    ("real-time factor (sim time / wall time)", "real_time_factor",
     "{:.2f}"),
]


def _cell(result: WalkResult, row: tuple) -> str:
    keys, fmt = row[1], row[2]
    scale = row[3] if len(row) > 3 else 1.0
    s = dict(result.summary, fell=result.fell)
    if isinstance(keys, tuple):
        scales = scale if isinstance(scale, tuple) else (scale,) * len(keys)
        return fmt.format(*(s[k] * f for k, f in zip(keys, scales)))
    value = s[keys]
    if isinstance(value, bool) or scale == 1.0:
        return fmt.format(value)
    return fmt.format(value * scale)


#: Text of the doc :func:`walking_report` writes (how a ``--doc`` file is
#: recognised as one).
WALKING_MARKER = "Regenerate with `wbc report`"


def state_sentence(state: str) -> str:
    """What the controller of a report's walks measured."""
    if state == TRUE_STATE:
        return ("The controller reads the plant's true state "
                "(`--state true`: its q and v, the floating base's "
                "included, and the forces at the sole corners).")
    return ("The controller reads the robot's sensors (the description's "
            "`[sensors]`: IMU, joint encoders, and ankle force/torque "
            "sensors where the robot has them) through the state "
            "estimator (`--state estimated`, the default; "
            "docs/estimation.md); every figure is judged on the plant's "
            "truth.")


def _check_state(state: str) -> None:
    if state not in STATE_SOURCES:
        raise InvalidConfig(f"wbc report --state: expected one of "
                            f"{list(STATE_SOURCES)}, got '{state}'")


def _claim_runs(out_dir: str | Path, keys: list[str], force: bool
                ) -> tuple[Output, dict[str, Output]]:
    """The report's folder and each run's (``out_dir/<key>``), claimed."""
    out = claim_output(out_dir, "report", force=force)
    return out, {k: claim_output(Path(out_dir) / k, "walk", force=force)
                 for k in keys}


def _wrote(out_dir: str | Path, runs: list[str],
           doc: str | Path | None) -> None:
    print(f"wrote the runs in {Path(out_dir)}/ ({', '.join(runs)})"
          + (f" and {doc} (figures in {Path(doc).parent / 'img'}/)"
             if doc is not None else ""), flush=True)


def walking_report(out_dir: str | Path = "out/report",
                   doc: str | Path | None = "docs/walking.md",
                   walks: str = "abcd", *, force: bool = False,
                   state: str = DEFAULT_STATE) -> dict[str, Any]:
    """Run the walks, write each run to ``out_dir/<walk>`` and the table.

    The runs' folders and ``doc`` are claimed before the first walk
    (:mod:`~wbc.app.outputs`).

    Args:
        out_dir: Folder of the runs.
        doc: Markdown file to write, or None.
        walks: Which walks, letters among ``abcd``.
        force: Replace earlier runs of the walks.
        state: What the controller measures (``wbc walk --state``).

    Returns:
        The results per walk letter.

    Raises:
        InvalidConfig: A letter of ``walks`` names no walk, or an output
            that may not be written.
    """
    _check_state(state)
    unknown = sorted(set(walks) - set(WALKS))
    if unknown or not walks:
        raise InvalidConfig(
            f"Expected walks among {''.join(WALKS)}, got '{walks}'")
    claimed, runs = _claim_runs(out_dir, list(walks), force)
    if doc is not None:
        claim_doc(doc, (WALKING_MARKER, _ENGINES_BEGIN), "wbc report",
                  figures=tuple(f"walk_{k}_zmp_com.png" for k in walks))
    out = Path(out_dir)
    results = {}
    with claimed.open():
        for key in walks:
            title, config = WALKS[key]
            print(f"walk ({key}): {title}", flush=True)
            results[key] = run_walk(
                dataclasses.replace(config, state=state),
                out_dir=runs[key], progress=True, replay=False)
    if doc is not None:
        img = Path(doc).parent / "img"
        img.mkdir(parents=True, exist_ok=True)
        for key in walks:
            src = out / key / "zmp_com.png"
            if src.is_file():
                shutil.copyfile(src, img / f"walk_{key}_zmp_com.png")
        lines = [
            "# Walks of Talos",
            "",
            "Closed loop at 1 kHz: footstep plan -> ZMP reference -> "
            "bounded COG reference -> indirect ZMP controller (gamma 10, "
            "zeta 0.707, commanded ZMP clamped to the support polygon) -> "
            "task-space QP (ProxQP) -> torques -> Pinocchio 4 contact "
            "plant (ADMM, 4 corner contacts per sole, mu 0.8, dt 1 ms). "
            + state_sentence(state) + " " + WALKING_MARKER
            + f" (`--state {state}`; writes this file and the runs in "
            "out/report/).",
            "",
            WALK_D_NOTE,
            "",
            "| | " + " | ".join(f"({k}) {WALKS[k][0]}" for k in walks)
            + " |",
            "|---|" + "---|" * len(walks),
        ]
        for row in ROWS:
            lines.append(f"| {row[0]} | " + " | ".join(
                _cell(results[k], row) for k in walks) + " |")
        lines += [
            "",
            "Definitions: COM errors are real minus planned reference "
            "COG; the ZMP is measured from the plant's contact forces; "
            "the stability margin is the signed distance from the "
            "measured ZMP to the edge of the convex hull of the loaded "
            "soles; slip is the largest horizontal drift of a loaded "
            "sole's centre while it stays loaded; tilt is from the "
            "height spread of its corners.",
            "",
            f"Machine: {platform.machine()}, {platform.processor() or ''} "
            f"Python {platform.python_version()}, pin {version('pin')}, "
            f"proxsuite {version('proxsuite')}, numpy {version('numpy')}. "
            "Timings are from a single run on a shared 2-core machine: "
            "compare them only within a run.",
            "",
        ]
        for k in walks:
            lines.append(f"![walk ({k})](img/walk_{k}_zmp_com.png)")
        # keep the engine comparison (wbc report --engines) and the notes
        # on the velocity mode (written by hand)
        old = Path(doc).read_text() if Path(doc).is_file() else ""
        for begin, end in ((_ENGINES_BEGIN, _ENGINES_END),
                           (_VELOCITY_BEGIN, _VELOCITY_END),
                           (TERRAIN_BEGIN, TERRAIN_END)):
            kept = re.search(re.escape(begin) + ".*?" + re.escape(end), old,
                             re.S)
            if kept:
                lines += ["", kept.group(0)]
        Path(doc).write_text("\n".join(lines) + "\n")
    _wrote(out_dir, list(walks), doc)
    return results


def fixed(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, never ``-0.0``.

    A value that rounds to zero prints without its sign.
    """
    text = f"{value:.{digits}f}"
    if text.startswith("-") and float(text) == 0.0:
        return text[1:]
    return text


def limit_warnings(result: WalkResult, robot: str) -> list[str]:
    """Why a finished walk was at its limits, one phrase each (or none).

    A ZMP margin below :data:`WARN_ZMP_MARGIN` and a joint at
    :data:`WARN_LIMIT_RATIO` of its torque or velocity limit.

    Args:
        result: The walk.
        robot: Its robot description name (for the velocity limits).

    Returns:
        Phrases such as ``"min ZMP margin 0.0 mm < 5 mm"``.
    """
    s = result.summary
    out = []
    margin = s.get("zmp_margin_min", float("nan"))
    if math.isfinite(margin) and margin < WARN_ZMP_MARGIN:
        out.append(f"min ZMP margin {fixed(margin * 1e3, 1)} mm < "
                   f"{WARN_ZMP_MARGIN * 1e3:g} mm")
    tau, v = result.log.get("tau"), result.log.get("v")
    if tau is None or v is None or not len(tau):
        return out
    model = load_robot(robot)
    names = model.joint_names
    if len(tau):
        hit, peak = joints_at_limit(tau, model.tau_max, names,
                                    WARN_LIMIT_RATIO)
        if hit:
            out.append(f"torque limit reached ({peak:.0%}) by "
                       f"{', '.join(hit)}")
    if len(v):
        hit, peak = joints_at_limit(v[:, 6:], model.velocity_max, names,
                                    WARN_LIMIT_RATIO)
        if hit:
            out.append(f"velocity limit reached ({peak:.0%}) by "
                       f"{', '.join(hit)}")
    return out


def robot_walks(name: str) -> dict[str, tuple[str, WalkConfig]]:
    """Walks (a)-(c) of a robot, at its description's defaults.

    Args:
        name: Robot description name.

    Returns:
        Letter -> (title, configuration).
    """
    desc = find_description(name)
    length = desc.walking_limits.step_length
    ss = desc.walking_limits.single_support
    ds = desc.walking_limits.double_support
    pace = f"{ss:g} s + {ds:g} s per step"
    return {
        "a": (f"10 steps straight ahead, {length:g} m steps, {pace} "
              f"({length / (ss + ds):.2f} m/s)",
              WalkConfig(robot=name, gait="straight", steps=10)),
        "b": (f"90 degree turn over "
              f"{gaits.default_turn_steps(desc, math.pi / 2)} steps, {pace}",
              WalkConfig(robot=name, gait="turn", turn_angle=math.pi / 2)),
        "c": (f"20 s of stepping in place, {pace}",
              WalkConfig(robot=name, gait="in-place", duration=20.0)),
    }


#: The acceptance criteria of a robot's walks: row key -> (test, text).
CRITERIA = {
    "fell": (lambda v: v is False, "no fall"),
    "com_rms_error_x": (lambda v: v < 0.02, "COM RMS x < 20 mm"),
    "com_rms_error_y": (lambda v: v < 0.02, "COM RMS y < 20 mm"),
    "max_sole_slip": (lambda v: v < 0.005, "slip < 5 mm"),
    "max_sole_tilt_deg": (lambda v: v < 2.0, "tilt < 2 deg"),
    "friction_cone_max_excess": (lambda v: v < 1e-6, "friction cones"),
    "zmp_margin_min": (lambda v: v >= 0.01, "ZMP margin >= 10 mm"),
    "tau_over_limit_max": (lambda v: v <= 0.95, "torque <= 95 % of limit"),
}


def missed_criteria(result: WalkResult) -> list[str]:
    """The acceptance criteria a walk misses (see :data:`CRITERIA`)."""
    s = dict(result.summary, fell=result.fell)
    return [text for key, (ok, text) in CRITERIA.items()
            if not (isinstance(s.get(key), (bool, int, float))
                    and ok(s[key]))]


_BEGIN = "<!-- wbc report --robot {} -->"
_END = "<!-- end of wbc report --robot {} -->"


def robot_section(name: str, results: dict[str, WalkResult],
                  walks: dict[str, tuple[str, WalkConfig]],
                  img: str, state: str = DEFAULT_STATE) -> str:
    """The markdown table of a robot's walks, between its markers."""
    desc = find_description(name)
    keys = list(results)
    lines = [
        _BEGIN.format(name),
        f"### {desc.title or name}: measured walks",
        "",
        f"`wbc report --robot {name} --state {state}` (description "
        f"`{desc.path.parent.name}/{desc.path.name}`). "
        + state_sentence(state),
        "",
        "| | " + " | ".join(f"({k}) {walks[k][0]}" for k in keys) + " |",
        "|---|" + "---|" * len(keys),
    ]
    for row in ROWS:
        lines.append(f"| {row[0]} | " + " | ".join(
            _cell(results[k], row) for k in keys) + " |")
    lines.append("| criteria missed | " + " | ".join(
        ", ".join(missed_criteria(results[k])) or "none" for k in keys)
        + " |")
    lines.append("")
    for k in keys:
        lines.append(f"![{name} walk ({k})]({img}/{name}_walk_{k}_"
                     "zmp_com.png)")
    lines.append(_END.format(name))
    return "\n".join(lines)


def robot_report(robot: str, out_dir: str | Path = "out/report",
                 doc: str | Path | None = "docs/robots.md",
                 walks: str = "abc", *, force: bool = False,
                 state: str = DEFAULT_STATE
                 ) -> dict[str, dict[str, WalkResult]]:
    """Run a robot's walks (a)-(c) and update its section of ``doc``.

    The runs' folders and ``doc`` are claimed before the first walk
    (:mod:`~wbc.app.outputs`).

    Args:
        robot: Robot description name, or ``all``: every robot that has
            a section in ``doc`` already.
        out_dir: Folder of the runs (``out_dir/<robot>/<walk>``).
        doc: Markdown file whose section of the robot (between its
            ``<!-- wbc report --robot NAME -->`` markers) is replaced, or
            appended when missing; None: no file written.
        walks: Which walks, letters among ``abc``.
        force: Replace earlier runs of the walks.
        state: What the controller measures (``wbc walk --state``).

    Returns:
        Robot -> walk letter -> result.

    Raises:
        InvalidConfig: Unknown walk letter, ``all`` without a doc, or an
            output that may not be written.
    """
    _check_state(state)
    unknown = sorted(set(walks) - set("abc"))
    if unknown or not walks:
        raise InvalidConfig(
            f"Expected walks among abc for a robot, got '{walks}'")
    text = Path(doc).read_text() if doc is not None and Path(
        doc).is_file() else ""
    if robot == "all":
        names = [n for n in known_robots() if _BEGIN.format(n) in text]
        if not names:
            raise InvalidConfig(
                f"wbc report --robot all: no robot section in {doc} "
                "(run --robot NAME first)")
    else:
        find_description(robot)
        names = [robot]
    keys = [f"{n}/{k}" for n in names for k in walks]
    claimed, runs = _claim_runs(out_dir, keys, force)
    if doc is not None:
        claim_doc(doc, (_BEGIN.split("{")[0],), "wbc report --robot",
                  figures=tuple(f"{n}_walk_{k}_zmp_com.png" for n in names
                                for k in walks))
    out: dict[str, dict[str, WalkResult]] = {}
    for name in names:
        plan = robot_walks(name)
        results = {}
        with claimed.open():
            for key in walks:
                title, config = plan[key]
                print(f"{name} walk ({key}): {title}", flush=True)
                results[key] = run_walk(
                    dataclasses.replace(config, state=state),
                    out_dir=runs[f"{name}/{key}"], progress=True,
                    replay=False)
        out[name] = results
        if doc is None:
            continue
        img = Path(doc).parent / "img"
        img.mkdir(parents=True, exist_ok=True)
        for key in walks:
            src = Path(out_dir) / name / key / "zmp_com.png"
            if src.is_file():
                shutil.copyfile(src, img / f"{name}_walk_{key}_zmp_com.png")
        section = robot_section(name, results, plan, "img", state)
        pattern = re.compile(re.escape(_BEGIN.format(name)) + ".*?"
                             + re.escape(_END.format(name)), re.S)
        if pattern.search(text):
            text = pattern.sub(lambda _: section, text)
        else:
            text = text.rstrip("\n") + "\n\n" + section + "\n"
        Path(doc).write_text(text)
    _wrote(out_dir, keys, doc)
    return out


#: The velocity walk of the README (``wbc walk --gait velocity ...``).
VELOCITY_WALK = (
    "README's velocity walk (0.3 m/s from 0.5 s, turning at 0.2 rad/s "
    "from 6 s, stopping at 10 s; 14 s)",
    WalkConfig(gait="velocity", single_support=0.7, double_support=0.2,
               duration=14.0, commands=(
                   (0.5, VelocityCommand(0.3, 0.0, 0.0)),
                   (6.0, VelocityCommand(0.0, 0.0, 0.2)),
                   (10.0, VelocityCommand(0.0, 0.0, 0.0)))))

#: Columns of the engine comparison: (header, summary key, format,
#: scale).
ENGINE_COLUMNS = [
    ("COM RMS x / y [mm]", ("com_rms_error_x", "com_rms_error_y"),
     "{:.2f} / {:.2f}", 1e3),
    ("ZMP RMS [mm]", "zmp_rms_distance", "{:.1f}", 1e3),
    ("ZMP margin min [mm]", "zmp_margin_min", "{:.1f}", 1e3),
    ("slip [mm]", "max_sole_slip", "{:.3f}", 1e3),
    ("tilt [deg]", "max_sole_tilt_deg", "{:.3f}"),
    ("cone excess [N]", "friction_cone_max_excess", "{:.0e}"),
    ("peak torque / limit", "tau_over_limit_max", "{:.3f}"),
    ("real-time factor", "real_time_factor", "{:.2f}"),
]

#: docs/walking.md's notes on the MuJoCo plant (written with the engine
#: table by :func:`engines_report`).
MUJOCO_NOTES = """## The MuJoCo plant

`wbc walk --plant mujoco` (or `[plant] engine = "mujoco"` in a `--config`
file, `engine` in a campaign's `[walk]` or `[sweep]`, `wbc push --plant
mujoco`) steps the robot in MuJoCo instead of wbc's Pinocchio contact
plant; the controller, its gains and timing are the same. The MuJoCo model
is built from the robot description alone (`wbc/simulation/mujoco_model.py`):

- **Model.** The same example-robot-data URDF, read by `mujoco.MjSpec`
  with `package://` resolved and `<compiler discardvisual="true"
  fusestatic="false" balanceinertia="true" strippath="false"/>`, a free
  joint on the root body, one motor per actuated joint (control range =
  the description's torque limits, so torques saturate there), the
  description's armature (the controller's value). The kinematics are
  MuJoCo's own parse (they equal Pinocchio's to 1e-15 m, tested to 1e-9);
  each Pinocchio joint's composite inertia is set on its MuJoCo body, so a
  campaign's plant with model errors (mass scale, torso CoM offset) is the
  same robot in both engines (`inertias="urdf"` keeps MuJoCo's own).
  MuJoCo keeps what the URDF says and the Pinocchio plant ignores: joint
  position limits, and Talos's joint damping (1 N.m.s/rad) and friction
  (1 N.m) on the torso and arm joints (`joint_dynamics=False` drops them).
- **Feet.** Default: a 1 cm box per sole whose bottom face is the
  description's sole rectangle in the sole frame, on the body carrying
  the sole frame (G1: 35 mm below `*_ankle_roll_link`, as its description
  defines the sole). It is the cheap, well-defined choice and exactly the
  rectangle the controller assumes: MuJoCo's box-plane collision puts one
  contact at each loaded bottom corner, the four points of the Pinocchio
  plant. `feet="urdf"` uses the foot collision geometries the description
  names instead (Talos's foot meshes, G1's four 5 mm spheres). Every other
  geometry is dropped, so only the soles touch the floor, and the feet do
  not touch each other (as in the Pinocchio plant). Romeo (reduced) loads
  with box feet (its `.dae` meshes are never read); `romeo_full` does not
  (massless finger bodies: MuJoCo refuses them, an `InvalidConfig` says so).
- **Contact.** Elliptic cones (Coulomb's cone, as the Pinocchio plant and
  the controller's cone check), `condim` 3 (no torsional or rolling
  friction), Newton solver, at most 100 iterations, tolerance 1e-10;
  floor and feet friction `--mu`. MuJoCo's default soft contact (`solref`
  0.02 s, 1; `solimp` 0.9, 0.95, 1 mm): a standing robot sinks 0.5-0.6 mm,
  a 2 cm drop 4.5 mm at the impact (`solref` (0.005, 1) gives 0.06 and
  1.1 mm), and soft friction lets a loaded sole creep (0.1 mm per 0.5 s
  standing, about 0.9 mm over walk (a)); a slot counts as in contact above
  1 mN.
- **Time.** One `mj_step` of 1 ms (the control period; `substeps` for
  less), integrator `implicitfast` (damping implicit).
- **Measurements.** Each foot has 4 contact slots at the sole corners (8
  with the edge midpoints); every MuJoCo contact of a foot goes to its
  nearest slot, with its world-frame force (MuJoCo's contact-frame force
  rotated out); a slot's point is the force-weighted contact position,
  else its corner. The measured ZMP, the slip, tilt and cone figures and
  `run.npz` are then the same as on the Pinocchio plant.
- **State.** `StateMap` converts MuJoCo's quaternion (w, x, y, z), world
  base linear velocity and joint order (Talos: torso first) to
  Pinocchio's (x, y, z, w), base-frame velocity and order, by joint name.
- **Pushes.** The push limits on both engines, and why they differ where
  they do: [engines.md](engines.md)."""

#: docs/walking.md's notes on the velocity mode, kept by walking_report.
_VELOCITY_BEGIN = "<!-- velocity mode -->"
_VELOCITY_END = "<!-- end of velocity mode -->"
#: docs/walking.md's terrain walks (kept by ``wbc report``).
TERRAIN_BEGIN = "<!-- terrain walks -->"
TERRAIN_END = "<!-- end of terrain walks -->"
_ENGINES_BEGIN = "<!-- wbc report --engines -->"
_ENGINES_END = "<!-- end of wbc report --engines -->"


def engine_walks() -> dict[str, tuple[str, WalkConfig]]:
    """Every walk of the engine comparison: key -> (title, config).

    Talos's walks (a)-(d) of :data:`WALKS` and the README's velocity
    walk, G1's walks (a)-(c) at its defaults (:func:`robot_walks`).
    """
    out = {f"talos ({k})": v for k, v in WALKS.items()}
    out["talos (velocity)"] = VELOCITY_WALK
    out.update({f"g1 ({k})": v for k, v in robot_walks("g1").items()})
    return out


def engines_report(out_dir: str | Path = "out/report/engines",
                   doc: str | Path | None = "docs/walking.md",
                   engines: tuple[str, ...] = ("pinocchio", "mujoco"), *,
                   force: bool = False, state: str = DEFAULT_STATE,
                   ) -> dict[tuple[str, str], WalkResult]:
    """Run every walk of :func:`engine_walks` on each engine, side by side.

    The same walk (gains, timing, plan) on each plant, one after the
    other in this process, so that the real-time factors compare. The
    table (one row per walk and engine) replaces the section between
    the ``<!-- wbc report --engines -->`` markers of ``doc`` (appended
    when missing).

    Args:
        out_dir: Folder of the runs (``out_dir/<engine>/<walk>``).
        doc: Markdown file to update, or None.
        engines: The plant engines.
        force: Replace earlier runs of the walks.
        state: What the controller measures (``wbc walk --state``).

    Returns:
        (walk, engine) -> result.
    """
    import os

    _check_state(state)
    results: dict[tuple[str, str], WalkResult] = {}
    walks = engine_walks()
    folders = {(k, e): e + "/" + re.sub(r"\W+", "_", k) for k in walks
               for e in engines}
    claimed, runs = _claim_runs(out_dir, list(folders.values()), force)
    if doc is not None:
        claim_doc(doc, (_ENGINES_BEGIN, WALKING_MARKER), "wbc report")
    load0 = os.getloadavg()[0]
    with claimed.open():
        for key, (title, config) in walks.items():
            for engine in engines:
                print(f"{key} on {engine}: {title}", flush=True)
                results[key, engine] = run_walk(
                    dataclasses.replace(config, plant=engine, state=state),
                    out_dir=runs[folders[key, engine]], progress=True,
                    replay=False)
    if doc is None:
        _wrote(out_dir, list(folders.values()), None)
        return results
    lines = [
        _ENGINES_BEGIN, "## Both engines",
        "",
        "The same controller, gains, timing and plans on wbc's Pinocchio "
        "contact plant and on MuJoCo (`--plant mujoco`: MuJoCo "
        f"{_version_of('mujoco')}, box soles, elliptic cones, Newton "
        "solver, dt 1 ms, default soft contacts; see \"The MuJoCo "
        "plant\" below). " + state_sentence(state) + " `wbc report "
        f"--engines --state {state}`; walks run one after the other in "
        "one process, so real-time factors compare.",
        "",
        "| walk | engine | fell | " + " | ".join(
            str(c[0]) for c in ENGINE_COLUMNS) + " | criteria missed |",
        "|---|---|---|" + "---|" * len(ENGINE_COLUMNS) + "---|",
    ]
    for (key, engine), result in results.items():
        cells = [_cell(result, (c[0],) + tuple(c[1:]))
                 for c in ENGINE_COLUMNS]
        lines.append(f"| {key} | {engine} | {result.fell} | "
                     + " | ".join(cells) + " | "
                     + (", ".join(missed_criteria(result)) or "none")
                     + " |")
    lines.append("")
    lines.append("Criteria: " + ", ".join(t for _, t in CRITERIA.values())
                 + f". Machine: {platform.machine()}, Python "
                 f"{platform.python_version()}, {os.cpu_count()} cores, "
                 f"shared: load average {load0:.1f} at the start of the "
                 f"runs, {os.getloadavg()[0]:.1f} at the end (real-time "
                 "factors drop with the load).")
    lines += ["", MUJOCO_NOTES, _ENGINES_END]
    section = "\n".join(lines)
    path = Path(doc)
    text = path.read_text() if path.is_file() else ""
    pattern = re.compile(re.escape(_ENGINES_BEGIN) + ".*?"
                         + re.escape(_ENGINES_END), re.S)
    if pattern.search(text):
        text = pattern.sub(lambda _: section, text)
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    path.write_text(text)
    _wrote(out_dir, list(folders.values()), doc)
    return results


def _version_of(package: str) -> str:
    try:
        return version(package)
    except Exception:  # pragma: no cover - not installed
        return "?"
