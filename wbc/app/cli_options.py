"""The options of each ``wbc`` sub-command (argument parsing only).

Each sub-command's options are added by its own ``_add_<command>``
function; an option that fills a configuration field or a function
parameter takes its default from that declaration (:func:`_option`).
What a sub-command does with them is in :mod:`wbc.app.commands`.
"""

from __future__ import annotations

import argparse
import math
from typing import Any, Callable

from ..control.settings import ControllerConfig
from ..exceptions import InvalidConfig
from ..planning.gaits import MIN_STEPS
from ..schema import declared_default
from ..simulation.plants import ENGINES
from . import commands
from .config import GAITS, Push


class Parser(argparse.ArgumentParser):
    """Argument parser whose errors are one ``wbc: error:`` line."""

    def error(self, message: str) -> Any:  # type: ignore[override]
        """Raise :class:`InvalidConfig` instead of printing the usage."""
        raise InvalidConfig(f"{message} (see {self.prog} --help)")


def _walk_type(name: str) -> Callable[[str], Any]:
    """Argument type checking a value as :class:`WalkConfig` ``name``."""
    from ..schema import field_from_text
    from .config import WalkConfig

    def convert(text: str) -> Any:
        try:
            return field_from_text(WalkConfig, name, text)
        except InvalidConfig as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    convert.__name__ = name
    return convert


def _checked(kind: type, ok: Callable[[Any], bool], expected: str
             ) -> Callable[[str], Any]:
    """An argument type: ``kind(text)`` that ``ok`` accepts."""
    def convert(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not ok(value):
            raise argparse.ArgumentTypeError(
                f"expected {expected}, got {text!r}")
        return value

    return convert


def at_least(n: int) -> Callable[[str], Any]:
    """An argument type: an integer >= ``n``."""
    return _checked(int, lambda v: v >= n, f"an integer >= {n}")


_positive = _checked(float, lambda v: math.isfinite(v) and v > 0,
                     "a finite number > 0")
_finite = _checked(float, math.isfinite, "a finite number")
_count = at_least(1)
_nonnegative = _checked(float, lambda v: math.isfinite(v) and v >= 0,
                        "a finite number >= 0")
_workers = _checked(int, lambda v: v >= 0, "an integer >= 0")


def _push(text: str) -> Any:
    """Argument type: one push (see ``Push.from_text``)."""
    from .config import Push

    try:
        return Push.from_text(text)
    except InvalidConfig as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _command(text: str) -> Any:
    """Argument type: one velocity command (see ``parse_command``)."""
    from ..planning.velocity import parse_command

    try:
        return parse_command(text)
    except InvalidConfig as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None



def _sub_command(sub: Any, only: str | None, name: str, **kwargs: Any
                 ) -> argparse.ArgumentParser | None:
    """Add sub-command ``name``; its parser to fill, or None.

    None when only the sub-command ``only`` is being parsed: the others
    are listed (name and help) but get no options, so that their imports
    are not made.
    """
    p = sub.add_parser(name, **kwargs)
    return p if only in (None, name) else None


#: ``--state`` of ``wbc walk`` and ``wbc push``: what it means.
STATE_HELP = ("what the controller measures: true (the plant's state) or "
              "estimated (the robot's sensors through the state estimator)")


def _option(p: argparse.ArgumentParser, flag: str, source: Any, name: str,
            help: str, **kwargs: Any) -> None:
    """An option whose default is what ``source`` declares for ``name``.

    ``source`` is a configuration dataclass (its field ``name``) or the
    function the option is passed to (its parameter ``name``): the
    default is written once, there. ``%(default)s`` in ``help`` shows it.
    """
    p.add_argument(flag, default=declared_default(source, name), help=help,
                   **kwargs)


def _force(p: argparse.ArgumentParser, command: str) -> None:
    """``--force``: replace an earlier output of ``command`` in --out."""
    p.add_argument("--force", action="store_true",
                   help=f"replace an earlier output of {command} in --out: "
                   f"only the files {command} wrote there are removed or "
                   "overwritten (without it a folder holding one is "
                   "refused; a folder holding anything else always is)")


def _add_paper(sub: Any, only: str | None) -> None:
    p = _sub_command(
        sub, only, "paper",
        help="reproduce the paper's Figures 4, 5, 7 and 8",
        description="Write fig4.png, fig5.png, fig7.png, fig8.png and "
        "paper.npz (the paper's simplified model) to --out.")
    if p is None:
        return
    p.add_argument("--out", default="out/paper",
                   help="output folder, new or empty (default: "
                   "%(default)s)")
    _force(p, "wbc paper")
    p.set_defaults(func=commands.paper)


def _add_walk(sub: Any, only: str | None) -> None:
    from .walk import DEFAULT_STEPS

    w = _sub_command(
        sub, only, "walk",
        help=f"simulate a walk of the robot (default: "
        f"{DEFAULT_STEPS} steps straight ahead)",
        description="Closed-loop walk: footsteps -> ZMP reference -> COG "
        "reference -> indirect ZMP controller -> task-space QP -> torques "
        "-> Pinocchio contact plant. Writes run.npz, run.json, plots and "
        "replay.html to --out.")
    if w is None:
        return

    from ..planning import gaits
    from ..simulation.loop import STATE_SOURCES
    from .config import DEFAULT_DURATION, DEFAULT_TURN_ANGLE, WalkConfig

    def config(flag: str, name: str, help: str, **kw: Any) -> None:
        kw.setdefault("type", _walk_type(name))
        _option(w, flag, WalkConfig, name, help, **kw)

    w.add_argument("--out", default="out/walk",
                   help="output folder, new or empty (default: "
                   "%(default)s)")
    _force(w, "wbc walk")
    config("--robot", "robot", type=str,
           help="robot description name (default: %(default)s; "
           "`wbc robots` lists them; WBC_ROBOTS_PATH, a "
           "os.pathsep-separated list of folders, adds descriptions "
           "<name>.toml found there or in their sub-folders)")
    config("--gait", "gait", type=str, choices=GAITS,
           help="which walk (default: %(default)s)")
    config("--steps", "steps",
           help=f"number of steps of the straight, turn and paper gaits "
           f"(default {DEFAULT_STEPS}; for the turn, as many as the "
           "robot's [walking] max_turn_per_step needs; at least "
           + ", ".join(f"{n} ({g})" for g, n in MIN_STEPS.items())
           + ", and for the turn as many as its angle needs: 7 for 90 "
           "deg on Talos; on a terrain the straight gait takes the steps "
           "the terrain needs)")
    config("--step-length", "step_length",
           help="distance between consecutive footholds in m (straight, "
           "paper; default: the robot's [walking] step_length, else "
           f"{gaits.STEP_LENGTH:g})")
    config("--single-support", "single_support",
           help="swing duration in s (default: the robot's [walking] "
           f"single_support, else {gaits.SINGLE_SUPPORT:g})")
    config("--double-support", "double_support",
           help="double support between steps in s (default: the robot's "
           f"[walking] double_support, else {gaits.DOUBLE_SUPPORT:g})")
    config("--step-height", "step_height",
           help="swing-foot clearance in m, at most half the leg's length "
           "(default: the robot's [walking] step_height, else the "
           "controller's step_height, "
           f"{declared_default(ControllerConfig, 'step_height'):g})")
    w.add_argument("--turn-angle", type=_finite,
                   default=declared_default(WalkConfig, "turn_angle"),
                   help="total turn in degrees (the turn gait only; "
                   f"default {math.degrees(DEFAULT_TURN_ANGLE):g})")
    config("--duration", "duration",
           help="stepping time in s (the in-place and velocity gaits "
           f"only; default {DEFAULT_DURATION:g})")
    config("--mu", "mu", help="ground friction coefficient (default "
           "%(default)g)")
    config("--dt", "dt", help="plant time step in s (default %(default)g)")
    w.add_argument("--control-dt", type=_walk_type("control_dt"),
                   default=None,
                   help="control period in s, a multiple of --dt (default: "
                   "--dt)")
    w.add_argument("--plant", default=None, choices=ENGINES,
                   help="plant engine: pinocchio (wbc's contact plant) or "
                   "mujoco (default: [plant] engine of --config, else "
                   f"{declared_default(WalkConfig, 'plant')})")
    w.add_argument("--state", default=None, choices=STATE_SOURCES,
                   help=STATE_HELP + " (default: [state] source of "
                   f"--config, else {declared_default(WalkConfig, 'state')})")
    w.add_argument("--terrain", default=None, metavar="SPEC",
                   help="ground: flat, stairs:RISE:TREAD:COUNT (e.g. "
                   "stairs:0.15:0.30:6; a tread holds a sole and 2 cm at "
                   "each edge: at least 0.254 m for Talos) or "
                   "slope:DEGREES[:LENGTH] (default: [terrain] of "
                   "--config, else flat); the straight gait follows it "
                   "(with as many steps as it needs) and the velocity gait "
                   "places its footholds on it (forward commands only), "
                   "the turn, in-place and paper gaits refuse it")
    w.add_argument("--config", default=None,
                   help="TOML file with a [controller] table of overrides "
                   "and a [plant] table (engine)")
    w.add_argument("--push", type=_push, action="append", default=[],
                   metavar="T:IMPULSE:DIRECTION_DEG[:DURATION[:FRAME]]",
                   help="push the robot: a horizontal world-frame force of "
                   "IMPULSE/DURATION N along DIRECTION_DEG (0 = forward, "
                   "90 = left) from T s, held DURATION s (default "
                   f"{declared_default(Push, 'duration'):g}) on FRAME "
                   "(default: the base, the pelvis); repeatable")
    w.add_argument("--command", type=_command, action="append", default=[],
                   metavar="T:VX,VY,WZ",
                   help="velocity command of --gait velocity from T s on: "
                   "forward VX and lateral VY in m/s, yaw rate WZ in "
                   "rad/s, clipped to the robot's limits; repeatable "
                   "(the walk lasts --duration s); on a --terrain forward "
                   "only (T:VX,0,0)")
    config("--noise-q", "noise_q",
           help="std of Gaussian noise on the measured joint positions in "
           "rad (default %(default)g)")
    config("--noise-v", "noise_v",
           help="std of Gaussian noise on the measured joint velocities "
           "in rad/s (default %(default)g)")
    config("--noise-seed", "noise_seed",
           help="seed of the state noise (default %(default)s)")
    config("--torque-delay", "torque_delay",
           help="torque delay in control ticks (default %(default)s)")
    w.add_argument("--viewer", action="store_true",
                   help="stream the simulation to a meshcat browser view")
    w.add_argument("--speed", type=_positive, default=None,
                   help="with --viewer: live-view speed factor, 1 = real "
                   "time (default: the viewer's, "
                   "wbc.app.live.viewer_for_walk)")
    w.add_argument("--no-plots", action="store_true",
                   help="skip the PNG plots")
    w.add_argument("--no-replay", action="store_true",
                   help="skip replay.html")
    w.set_defaults(func=commands.walk)


def _add_report(sub: Any, only: str | None) -> None:
    rep = _sub_command(
        sub, only, "report",
        help="run the walks (a)-(d) of Talos and write "
        "docs/walking.md (--robot NAME: walks (a)-(c) of a robot, its "
        "section of docs/robots.md)")
    if rep is None:
        return

    from .report import robot_report, walking_report
    _option(rep, "--out", walking_report, "out_dir",
            help="runs folder, new or empty (default: %(default)s)")
    _force(rep, "wbc report")
    rep.add_argument(
        "--doc", default=None,
        help=f"markdown file to write (default "
        f"{declared_default(walking_report, 'doc')}, with --robot "
        f"{declared_default(robot_report, 'doc')})")
    rep.add_argument(
        "--walks", default=None,
        help=f"which walks, letters among "
        f"{declared_default(walking_report, 'walks')} (with --robot "
        f"among {declared_default(robot_report, 'walks')}; default all)")
    rep.add_argument("--robot", default=None,
                     help="a robot's walks (a)-(c) at its description's "
                     "defaults, or 'all': every robot with a section in "
                     "the doc")
    from ..simulation.loop import STATE_SOURCES
    rep.add_argument("--state", default=None, choices=STATE_SOURCES,
                     help=STATE_HELP + " (default: "
                     f"{declared_default(walking_report, 'state')})")
    rep.add_argument("--engines", action="store_true",
                     help="the walks of Talos and G1 on both plant "
                     "engines, side by side: a section of the doc "
                     "(runs in --out/engines)")
    rep.set_defaults(func=commands.report)


def _add_robots(sub: Any, only: str | None) -> None:
    rb = _sub_command(
        sub, only, "robots",
        help="list the robot descriptions found; new: write one from a "
        "URDF; check: stand and walk one",
        description="List every robot description found (WBC_ROBOTS_PATH "
        "folders first, then the shipped robots/), where it came from, "
        "its model size (nq, nv, actuated joints) and mass. `wbc robots "
        "new URDF` writes a walking description from a URDF and checks "
        "it; `wbc robots check NAME` checks any description.")
    if rb is None:
        return
    rb.set_defaults(func=commands.robots)

    from .robot_check import CHECK_STEPS, STAND_TIME, check_robot
    from .robot_new import new_robot
    acts = rb.add_subparsers(dest="robots_command", metavar="{new,check}")
    new = acts.add_parser(
        "new", help="write a walking description from a URDF, and check it",
        description="Analyse a URDF as a biped (floating base, legs, feet "
        "and soles from the kinematic tree and the collision geometry; "
        "model checks; a standing posture solved with Pinocchio), derive "
        "the walking defaults from the leg length and the LIPM frequency "
        "and the gains from (19), write OUT/NAME.toml with every value "
        "commented by how it was found, then check it (stand "
        f"{STAND_TIME:g} s, walk {CHECK_STEPS} steps) unless --no-check. "
        "Exit 2 when the URDF is not a biped.")
    new.add_argument("urdf", help="the URDF file")
    new.add_argument("--srdf", default=None,
                     help="an SRDF whose --reference configuration puts "
                     "the arms at rest (default: none, neutral arms)")
    _option(new, "--reference", new_robot, "reference",
            help="the SRDF's configuration (default: %(default)s)")
    _option(new, "--name", new_robot, "name",
            help="description name (default: the URDF's file name)")
    _option(new, "--out", new_robot, "out_dir",
            help="folder of the description (default: %(default)s); put "
            "it on WBC_ROBOTS_PATH to walk the robot")
    new.add_argument("--force", action="store_true",
                     help="write over an existing OUT/NAME.toml (one "
                     "edited since wbc robots new wrote it is kept as "
                     "NAME.toml.~N~); without it an existing one is "
                     "refused")
    new.add_argument("--no-check", action="store_true",
                     help="write the description only")
    new.add_argument("--walk", action="store_true",
                     help="after the check, try a short ladder of faster "
                     "step lengths and timings and report the fastest "
                     "that meets the criteria")
    new.set_defaults(func=commands.robots_new)
    chk = acts.add_parser(
        "check", help="stand and walk a description, and say what to "
        "change",
        description=f"Stand {STAND_TIME:g} s and walk straight steps at "
        "the description's defaults on the Pinocchio plant; print the ZMP "
        "margin, the torque peak and the COM error, the acceptance "
        "criteria of docs/robots.md missed and what to change first.")
    chk.add_argument("name", help="robot description name")
    _option(chk, "--steps", check_robot, "steps",
            type=at_least(MIN_STEPS["straight"]),
            help="straight steps walked (default %(default)s)")
    chk.set_defaults(func=commands.robots_check)


def _add_bench(sub: Any, only: str | None) -> None:
    # every argument goes to the benchmark's own parser (no prefix
    # characters: --help and the options are passed on, not parsed here)
    b = _sub_command(
        sub, only, "bench", add_help=False, prefix_chars="\0",
        help="development: the benchmarks of a source checkout (python -m "
        "benchmarks; wbc bench --help lists their options)",
        description="Run `python -m benchmarks ARGS` from the root of a "
        "source checkout: the control tick, the plant, TSID, scaling and "
        "QP solvers during real walks (see benchmarks/bench.py).")
    if b is None:
        return
    b.add_argument("args", nargs=argparse.REMAINDER,
                   help="options of python -m benchmarks")
    b.set_defaults(func=commands.bench)


def _add_certify(sub: Any, only: str | None) -> None:
    c = _sub_command(
        sub, only, "certify",
        help="the paper's ISS certificate of a recorded run",
        description="Per tick: e_c, e_p, eta, delta, V of (24), V' and "
        "the corrected (25); where it holds, why not, and the ultimate "
        "bound on |e_c|. Writes certificate.json and certificate.png to "
        "DIR (or --out). --experiments runs the whole-body experiments "
        "and writes the section 'On the whole body' of --doc.")
    if c is None:
        return

    from .experiments import run_experiments
    c.add_argument("run_dir", nargs="?", default=None,
                   help="folder written by wbc walk")
    c.add_argument("--out", default=None,
                   help=f"output folder, new or empty (default: DIR, the "
                   f"run's folder; with --experiments "
                   f"{declared_default(run_experiments, 'out_dir')})")
    _force(c, "wbc certify")
    c.add_argument("--experiments", action="store_true",
                   help="run the Talos experiments (initial errors, "
                   "gains, servo lag)")
    _option(c, "--doc", run_experiments, "doc",
            help="markdown file whose 'On the whole body' section "
            "--experiments rewrites (default: %(default)s)")
    c.set_defaults(func=commands.certify)


def _add_campaign(sub: Any, only: str | None) -> None:
    c = _sub_command(
        sub, only, "campaign",
        help="run campaigns of trials (push maps, sweeps) on "
        "a Dask cluster",
        description="Run each campaign file's trials on an embedded Dask "
        "cluster (one single-threaded worker per core, dashboard on "
        "127.0.0.1) or on --scheduler; results in OUT/<name>/"
        "results.parquet, re-running skips the trials done; summary "
        "plots; with --doc, the robustness report; with --section, each "
        "campaign's table in a Markdown file.")
    if c is None:
        return

    from .campaign.runner import dask_client
    c.add_argument("files", nargs="+", help="campaign TOML files")
    c.add_argument("--out", default="out/campaigns",
                   help="output folder, new, empty or an earlier wbc "
                   "campaign output (resumed) (default: %(default)s)")
    _option(c, "--scheduler", dask_client, "scheduler",
            metavar="tcp://HOST:PORT",
            help="an existing Dask scheduler (default: embedded "
            "LocalCluster)")
    _option(c, "--workers", dask_client, "n_workers", type=_workers,
            help="workers of the embedded cluster (default: one per core; "
            "0: in this process, one trial at a time)")
    c.add_argument("--no-plots", action="store_true",
                   help="skip the summary plots")
    c.add_argument("--scale", default=None, metavar="FILE",
                   help="measure throughput with a plain loop, 1 and 2 "
                   "workers on this small grid campaign (OUT/scale.json)")
    c.add_argument("--doc", default=None, metavar="MD",
                   help="write the robustness report (e.g. "
                   "docs/robustness.md) with figures in its img/ folder")
    c.add_argument("--section", default=None, metavar="MD",
                   help="(re)write each campaign's trial table (with the "
                   "estimate's errors where a trial ran on it) as its own "
                   "section of this Markdown file, between <!-- campaign:"
                   "NAME:start/end --> lines; the rest is kept")
    c.set_defaults(func=commands.campaign)


def _add_push(sub: Any, only: str | None) -> None:
    pu = _sub_command(
        sub, only, "push",
        help="push-recovery limits in N directions by bisection "
        "on the impulse")
    if pu is None:
        return

    from . import push, push_ihmc
    from .push import PHASES, POINTS, PROTOCOLS, PushSpec, run_push

    pu.description = (
        "The largest push survived per direction (evenly spaced from 0 "
        "deg = forward, counter-clockwise; 90 = left), by bisection on the "
        "impulse, at one phase: standing (in-place plan, push at "
        f"{push.STANDING_PUSH_TIME:g} s), mid-single (middle of the swing "
        f"of step {push.PUSH_STEP} of walk (a), the right foot), "
        f"after-touchdown ({push.TOUCHDOWN_DELAY * 1e3:g} ms after the "
        f"touchdown of step {push.PUSH_STEP}). Survived: no fall detected "
        f"to the end of the walk (at least --horizon after the push), then "
        f"tilt < {push.SURVIVAL.max_tilt_deg:g} deg and base height >= "
        f"{push.SURVIVAL.min_height_ratio * 100:g} %. Trials "
        "run on the campaign engine (embedded Dask cluster, --scheduler, "
        "or --workers 0 in this process); writes "
        f"{', '.join(push.OUTPUT_FILES)} and results.parquet to --out "
        "(re-running skips the trials done).")

    def spec(flag: str, name: str, help: str, **kw: Any) -> None:
        _option(pu, flag, PushSpec, name, help, **kw)

    _option(pu, "--out", run_push, "out_dir",
            help="output folder, new, empty or an earlier wbc push output "
            "(resumed) (default: %(default)s)")
    spec("--robot", "robot",
         help="robot description name (default: %(default)s)")
    spec("--phase", "phase", choices=tuple(PHASES),
         help="when the push starts (default: %(default)s)")
    spec("--point", "point", choices=POINTS,
         help="pushed frame: the base (pelvis) or the robot description's "
         "torso frame (default: %(default)s)")
    spec("--directions", "directions", type=_count,
         help="number of directions (default %(default)s, evenly spaced)")
    spec("--duration", "duration", type=_positive,
         help="push duration in s, force = impulse / duration (default "
         "%(default)g)")
    spec("--resolution", "resolution", type=_positive,
         help="impulse resolution of the bisection in N s (default "
         "%(default)g)")
    spec("--min-impulse", "min_impulse", type=_nonnegative,
         help="lowest impulse tried in N s (default %(default)g)")
    spec("--max-impulse", "max_impulse", type=_positive,
         help="highest impulse tried in N s (default %(default)g)")
    spec("--horizon", "horizon", type=_positive,
         help="survival judged at the end of the walk and at least this "
         "long after the push, in s (default %(default)g)")
    spec("--plant", "engine", choices=ENGINES,
         help="plant engine (default: %(default)s)")
    from ..simulation.loop import STATE_SOURCES
    spec("--state", "state", choices=STATE_SOURCES,
         help=STATE_HELP + "; survival is judged on the plant's state "
         "(default: %(default)s)")
    spec("--protocol", "protocol", choices=PROTOCOLS,
         help="wbc: the options above, in N s; ihmc: IHMC's quick push "
         f"recovery protocol: {push_ihmc.DURATION:g} s pushes on the origin "
         "of the description's torso frame (IHMC pushes Atlas's chest 0.3 "
         "m above its joint), sized in velocity change delta_v = impulse "
         "/ the model's mass (both printed and stored), starting at 20, "
         f"50, 80 %% of the swing of step {push.PUSH_STEP} of walk (a) "
         "(swing-20, swing-50, swing-80), centred on the double support "
         "before it (transfer) and standing; directions forward, "
         "backward, outward (away from the stance foot of that step) and "
         "inward (toward it), printed with their world degrees and the "
         "stance foot; each an increasing scan of the delta_v grid "
         "(survival is not monotonic), the largest base tilt after the "
         "push recorded (default: %(default)s)")
    pu.add_argument("--ihmc-phase", action="append", default=[],
                    choices=tuple(push_ihmc.PHASES),
                    help="IHMC protocol: a phase to measure (repeatable; "
                    "default: all five)")
    spec("--world-directions", "world_directions", type=_workers,
         help="IHMC protocol: world directions besides the relative ones, "
         "evenly spaced from 0 deg (default %(default)s)")
    spec("--delta-v-step", "delta_v_step", type=_positive,
         help="IHMC protocol: delta_v grid step and first point in m/s "
         "(default %(default)g)")
    spec("--max-delta-v", "max_delta_v", type=_positive,
         help="IHMC protocol: last delta_v of the grid in m/s (default "
         "%(default)g)")
    spec("--scan-beyond", "scan_beyond", type=_workers,
         help="IHMC protocol: grid points tried past the first fall "
         "(default %(default)s)")
    _option(pu, "--doc", run_push, "doc", metavar="MD",
            help="IHMC protocol: (re)write this robot's and engine's map "
            "section in this Markdown file (e.g. docs/robustness.md), store "
            "the map in data/ beside it and rewrite the file's summary "
            "from every stored map")
    spec("--scan", "scan", action="store_true",
         help="try every impulse of the grid instead of bisecting "
         "(survival is not monotonic in the impulse: the table lists the "
         "impulses survived above the first that fell)")
    _option(pu, "--scheduler", run_push, "scheduler",
            metavar="tcp://HOST:PORT",
            help="an existing Dask scheduler (default: embedded "
            "LocalCluster)")
    _option(pu, "--workers", run_push, "workers", type=_workers,
            help="workers of the embedded cluster (default: one per core; "
            "0: in this process, one trial at a time)")
    pu.set_defaults(func=commands.push_limits)


def _add_replay(sub: Any, only: str | None) -> None:
    r = _sub_command(
        sub, only, "replay",
        help="show a recorded run in the live meshcat viewer",
        description="Serve a live meshcat page on 127.0.0.1 (URL printed), "
        "wait for a browser to open it, play the run to its last frame, "
        "then exit (with --hold: serve the page until Ctrl-C).")
    if r is None:
        return

    from ..views.live import replay_live
    r.add_argument("run_dir", help="folder written by wbc walk")
    _option(r, "--speed", replay_live, "speed", type=_nonnegative,
            help="playback rate relative to real time (default "
            "%(default)g; 0: as fast as possible)")
    r.add_argument("--hold", action="store_true",
                   help="after the last frame, keep serving the page "
                   "until Ctrl-C")
    r.add_argument("--no-wait", action="store_true",
                   help="play at once, without waiting for a browser")
    r.add_argument("--open", action="store_true",
                   help="open the page in the default web browser")
    r.set_defaults(func=commands.replay)


#: The sub-commands, in the order of ``wbc --help``.
SUBCOMMANDS: tuple[Callable[[Any, str | None], None], ...] = (
    _add_paper, _add_walk, _add_report, _add_robots, _add_bench,
    _add_certify, _add_campaign, _add_push, _add_replay)


