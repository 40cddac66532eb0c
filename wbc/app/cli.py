"""The ``wbc`` command: ``wbc walk``, ``paper``, ``replay``, ``bench``."""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import sys
from typing import Any, Callable, Sequence

from ..exceptions import InvalidConfig, WbcError
from .config import GAITS


class _Parser(argparse.ArgumentParser):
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


def _positive(text: str) -> float:
    """Argument type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(
            f"expected a finite number > 0, got {text!r}")
    return value


def _finite(text: str) -> float:
    """Argument type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(
            f"expected a finite number, got {text!r}")
    return value


def _single_threaded_openmp() -> None:
    """Default ``OMP_NUM_THREADS`` to 1 for this process.

    A 1 kHz control loop wants its QP single-threaded: with OpenMP's
    default of one thread per core, ProxQP's parallel regions wait for a
    descheduled thread whenever the machine is busy (4-6 ms spikes
    measured on 2 cores). ``import wbc`` has already loaded the OpenMP
    runtime (with pinocchio), which read the variable then, so the
    already loaded runtime is told too. A value set by the user wins.
    """
    if "OMP_NUM_THREADS" in os.environ:
        return
    os.environ["OMP_NUM_THREADS"] = "1"
    if not hasattr(os, "RTLD_NOLOAD"):
        return
    try:  # only if already loaded: never load a runtime here
        gomp = ctypes.CDLL("libgomp.so.1", mode=os.RTLD_NOLOAD)
    except OSError:  # not loaded (or not GNU OpenMP): the variable does
        return
    gomp.omp_set_num_threads(1)


def _paper(args: argparse.Namespace) -> int:
    from ..paper.figures import reproduce_paper

    reproduce_paper(args.out)
    return 0


def _walk(args: argparse.Namespace) -> int:
    from .config import WalkConfig, load_config_file
    from .walk import run_walk

    # everything the user wrote is parsed and checked here, before the
    # robot, QP and plant are built (WalkConfig checks itself)
    overrides = load_config_file(args.config) if args.config else {}
    defaults = {"straight": 10, "turn": 10, "paper": 10, "in-place": 0}
    config = WalkConfig(
        robot=args.robot, gait=args.gait,
        steps=args.steps if args.steps is not None else defaults[args.gait],
        step_length=args.step_length,
        turn_angle=math.radians(args.turn_angle), duration=args.duration,
        dt=args.dt, control_dt=args.control_dt or args.dt, mu=args.mu,
        controller=overrides, config_file=args.config or "")
    viewer = None
    on_tick = None
    if args.viewer:
        from .live import viewer_for_walk
        viewer = viewer_for_walk(config, speed=args.speed)
        on_tick = viewer.on_tick
        print(f"meshcat viewer: {viewer.url}", flush=True)
    try:
        result = run_walk(config, out_dir=args.out, progress=True,
                          plots=not args.no_plots,
                          replay=not args.no_replay, on_tick=on_tick)
    finally:
        if viewer is not None:
            viewer.close()
    s = result.summary
    if result.fell:
        print(f"FELL: {result.fall_reason}")
    else:
        print("walk finished without a fall")
    print(f"  COM RMS error x/y: {s['com_rms_error_x'] * 1e3:.1f} / "
          f"{s['com_rms_error_y'] * 1e3:.1f} mm; final COM error "
          f"{s['com_final_error'] * 1e3:.3f} mm")
    print(f"  ZMP RMS distance to reference: "
          f"{s['zmp_rms_distance'] * 1e3:.1f} mm; min margin "
          f"{s['zmp_margin_min'] * 1e3:.1f} mm")
    print(f"  QP failures: {s['qp_failures']}; tick median "
          f"{s['tick_time_median'] * 1e3:.2f} ms; real-time factor "
          f"{s['real_time_factor']:.2f}")
    print(f"results in {result.run_dir}/ (run.npz, run.json"
          f"{', plots' if not args.no_plots else ''}"
          f"{', replay.html' if not args.no_replay else ''})")
    return 1 if result.fell else 0


def _replay(args: argparse.Namespace) -> int:
    from ..views.live import replay_live

    def say(message: str) -> None:
        print(message, flush=True)

    replay_live(args.run_dir, speed=args.speed, hold=args.hold,
                wait_for_browser=not args.no_wait,
                open_browser=args.open, log=say)
    return 0


def _report(args: argparse.Namespace) -> int:
    from .report import walking_report

    results = walking_report(args.out, args.doc, args.walks)
    return 1 if any(r.fell for r in results.values()) else 0


def _bench(args: argparse.Namespace) -> int:
    import importlib.util
    from pathlib import Path

    if importlib.util.find_spec("benchmarks") is None:
        # an editable install does not put the repository root on sys.path
        root = Path(__file__).resolve().parents[2]
        if not (root / "benchmarks" / "bench.py").is_file():
            raise WbcError(
                "wbc bench needs the benchmarks/ folder of a source "
                f"checkout (not found in {root}): clone the repository and "
                "`pip install -e .`")
        sys.path.insert(0, str(root))
    from benchmarks.bench import run_from_args

    return run_from_args(args)


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of the ``wbc`` command."""
    parser = _Parser(
        prog="wbc",
        description="Whole-body walking controller: indirect ZMP control "
        "and a task-space inverse-dynamics QP, simulated in Pinocchio's "
        "frictional contact dynamics.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser(
        "paper", help="reproduce the paper's Figures 4, 5, 7 and 8",
        description="Write fig4.png, fig5.png, fig7.png, fig8.png and "
        "paper.npz (the paper's simplified model) to --out.")
    p.add_argument("--out", default="out/paper", help="output folder")
    p.set_defaults(func=_paper)

    w = sub.add_parser(
        "walk", help="simulate a walk of the robot (default: 10 steps "
        "straight ahead)",
        description="Closed-loop walk: footsteps -> ZMP reference -> COG "
        "reference -> indirect ZMP controller -> task-space QP -> torques "
        "-> Pinocchio contact plant. Writes run.npz, run.json, plots and "
        "replay.html to --out.")
    w.add_argument("--out", default="out/walk", help="output folder "
                   "(default: out/walk)")
    w.add_argument("--robot", default="talos_reduced",
                   help="robot description name (default: talos_reduced)")
    w.add_argument("--gait", default="straight",
                   choices=GAITS,
                   help="which walk (default: straight)")
    w.add_argument("--steps", type=_walk_type("steps"), default=None,
                   help="number of steps (default 10)")
    w.add_argument("--step-length", type=_walk_type("step_length"),
                   default=0.25,
                   help="distance between consecutive footholds in m "
                   "(straight, paper; default 0.25)")
    w.add_argument("--turn-angle", type=_finite, default=90.0,
                   help="total turn in degrees (turn; default 90)")
    w.add_argument("--duration", type=_walk_type("duration"), default=20.0,
                   help="stepping time in s (in-place; default 20)")
    w.add_argument("--mu", type=_walk_type("mu"), default=0.8,
                   help="ground friction coefficient (default 0.8)")
    w.add_argument("--dt", type=_walk_type("dt"), default=1e-3,
                   help="plant time step in s (default 0.001)")
    w.add_argument("--control-dt", type=_walk_type("control_dt"),
                   default=None,
                   help="control period in s, a multiple of --dt")
    w.add_argument("--config", default=None,
                   help="TOML file with a [controller] table of overrides")
    w.add_argument("--viewer", action="store_true",
                   help="stream the simulation to a meshcat browser view")
    w.add_argument("--speed", type=_positive, default=1.0,
                   help="live-view speed factor (default 1.0 = real time)")
    w.add_argument("--no-plots", action="store_true",
                   help="skip the PNG plots")
    w.add_argument("--no-replay", action="store_true",
                   help="skip replay.html")
    w.set_defaults(func=_walk)

    rep = sub.add_parser(
        "report", help="run the walks (a)-(d) of Talos and write "
        "docs/walking.md")
    rep.add_argument("--out", default="out/report", help="runs folder")
    rep.add_argument("--doc", default="docs/walking.md",
                     help="markdown file to write")
    rep.add_argument("--walks", default="abcd",
                     help="which walks, letters among abcd")
    rep.set_defaults(func=_report)

    b = sub.add_parser(
        "bench", help="benchmark the control tick, the plant, TSID, "
        "scaling and QP solvers during real walks",
        description="Walk (a) of Talos at 1 kHz, probed: tick breakdown "
        "(model update, assembly, QP solve, total) in double and single "
        "support, plant step, real-time factor; TSID on the same states "
        "(when built by `bash benchmarks/build_tsid.sh`); scaling with "
        "DoF, contact points and control rate; QP solvers on recorded "
        "QPs. Writes bench.json, tables.md, scaling.png, profile.txt to "
        "--out (see benchmarks/bench.py).")
    b.add_argument("--out", default="out/bench", help="output folder "
                   "(default: out/bench)")
    b.add_argument("--steps", type=_walk_type("steps"), default=10,
                   help="steps of walk (a) (default 10)")
    b.add_argument("--scaling-steps", type=int, default=2,
                   help="steps of each scaling walk (default 2)")
    b.add_argument("--solver-repeats", type=int, default=20,
                   help="cold solves per recorded QP and solver")
    b.add_argument("--no-tsid", action="store_true",
                   help="skip the TSID comparison")
    b.add_argument("--no-scaling", action="store_true",
                   help="skip the scaling walks and scaling.png")
    b.add_argument("--no-solvers", action="store_true",
                   help="skip the QP solver comparison")
    b.add_argument("--no-profile", action="store_true",
                   help="skip the cProfile of a short walk")
    b.set_defaults(func=_bench)

    r = sub.add_parser(
        "replay", help="show a recorded run in the live meshcat viewer",
        description="Serve a live meshcat page on 127.0.0.1 (URL printed), "
        "wait for a browser to open it, play the run to its last frame, "
        "then exit (with --hold: serve the page until Ctrl-C).")
    r.add_argument("run_dir", help="folder written by wbc walk")
    r.add_argument("--speed", type=float, default=1.0,
                   help="playback rate relative to real time (default 1; "
                   "0: as fast as possible)")
    r.add_argument("--hold", action="store_true",
                   help="after the last frame, keep serving the page "
                   "until Ctrl-C")
    r.add_argument("--no-wait", action="store_true",
                   help="play at once, without waiting for a browser")
    r.add_argument("--open", action="store_true",
                   help="open the page in the default web browser")
    r.set_defaults(func=_replay)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wbc`` console script.

    Returns:
        0 on success, 1 if the robot fell, 2 on a wbc error (bad
        arguments, configuration, robot description: one ``wbc: error:``
        line on stderr, nothing simulated), 130 on Ctrl-C.
    """
    _single_threaded_openmp()
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except WbcError as exc:
        print(f"wbc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wbc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
