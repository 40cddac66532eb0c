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


_positive = _checked(float, lambda v: math.isfinite(v) and v > 0,
                     "a finite number > 0")
_finite = _checked(float, math.isfinite, "a finite number")
_count = _checked(int, lambda v: v >= 1, "an integer >= 1")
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
    config = WalkConfig(
        robot=args.robot, gait=args.gait,
        steps=args.steps,
        step_length=args.step_length,
        single_support=args.single_support,
        double_support=args.double_support, step_height=args.step_height,
        turn_angle=math.radians(args.turn_angle), duration=args.duration,
        dt=args.dt, control_dt=args.control_dt or args.dt, mu=args.mu,
        controller=overrides, config_file=args.config or "",
        pushes=tuple(args.push), commands=tuple(args.command),
        noise_q=args.noise_q,
        noise_v=args.noise_v, noise_seed=args.noise_seed,
        torque_delay=args.torque_delay)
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
        from .report import limit_warnings

        warnings = limit_warnings(result, config.robot)
        print("WARNING: walk finished without a fall, but "
              + "; ".join(warnings) if warnings
              else "walk finished without a fall")
    print(f"  COM RMS error x/y: {s['com_rms_error_x'] * 1e3:.1f} / "
          f"{s['com_rms_error_y'] * 1e3:.1f} mm; final COM error "
          f"{s['com_final_error'] * 1e3:.3f} mm")
    print(f"  ZMP RMS distance to reference: "
          f"{s['zmp_rms_distance'] * 1e3:.1f} mm; min margin "
          f"{s['zmp_margin_min'] * 1e3:.1f} mm")
    if result.run_dir is not None:
        print(f"  {_certificate_verdict(result.run_dir)}")
    print(f"  QP failures: {s['qp_failures']}; tick median "
          f"{s['tick_time_median'] * 1e3:.2f} ms; real-time factor "
          f"{s['real_time_factor']:.2f}")
    print(f"results in {result.run_dir}/ (run.npz, run.json"
          f"{', plots' if not args.no_plots else ''}"
          f"{', replay.html' if not args.no_replay else ''})")
    return 1 if result.fell else 0


def _certificate_verdict(run_dir: Any) -> str:
    """One-line ISS verdict of a written run (never fails the walk)."""
    from ..paper.certificate import certify_run, verdict

    try:
        return verdict(certify_run(run_dir))
    except WbcError as exc:
        return f"ISS certificate: not computed ({exc})"


def _certify(args: argparse.Namespace) -> int:
    from ..paper.certificate import certify_run, write_certificate

    if args.experiments:
        from .experiments import run_experiments

        run_experiments(args.out or "out/certify", doc=args.doc)
        return 0
    if args.run_dir is None:
        raise InvalidConfig("wbc certify: expected a run folder DIR (or "
                            "--experiments)")
    cert = certify_run(args.run_dir)
    path = write_certificate(cert, args.out or args.run_dir)
    s = cert.summary
    print(f"run {args.run_dir} ({s['status']}, {s['ticks']} ticks, gamma "
          f"{s['gamma']:g}, zeta {s['zeta']:g})")
    print(f"  V' <= corrected (25): {s['holding']}/{s['ticks']} ticks; "
          f"failing by reason: " + ", ".join(
              f"{k} {v}" for k, v in s["failing_by_reason"].items() if v))
    print(f"  outside the proof's assumptions: {s['clamped']} clamped, "
          f"{s['qp_failed']} QP failures, {s['no_zmp']} without ZMP; "
          f"{s['transient']} touchdown/lift-off transient ticks")
    mm = [f"{(v or 0.0) * 1e3:.2f}" for v in s["max_abs_e_c"]]
    ult = [f"{v * 1e3:.3g}" if v is not None else "inf"
           for v in s["ultimate_bound_e_c"]]
    env = [f"{v * 1e3:.3g}" if v is not None else "inf"
           for v in s["max_bound_conv"]]
    print(f"  |e_c| max x/y {'/'.join(mm)} mm; predicted ultimate bound "
          f"{'/'.join(ult)} mm (sup of eta, eta', delta), envelope "
          f"{'/'.join(env)} mm; contained at {s['contained_conv']}/"
          f"{s['bounded_ticks']} ticks")
    print(f"  sup |eta| {s['sup_eta'][0] * 1e3:.1f}/"
          f"{s['sup_eta'][1] * 1e3:.1f} mm, |eta'| {s['sup_deta'][0]:.2f}/"
          f"{s['sup_deta'][1]:.2f} m/s, |delta| "
          f"{s['sup_delta'][0] * 1e3:.1f}/{s['sup_delta'][1] * 1e3:.1f} mm")
    print(f"wrote {path} and certificate.png")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from ..views.live import replay_live

    def say(message: str) -> None:
        print(message, flush=True)

    replay_live(args.run_dir, speed=args.speed, hold=args.hold,
                wait_for_browser=not args.no_wait,
                open_browser=args.open, log=say)
    return 0


def _report(args: argparse.Namespace) -> int:
    from .report import robot_report, walking_report

    if args.robot:
        per_robot = robot_report(args.robot, args.out,
                                 args.doc or "docs/robots.md",
                                 args.walks or "abc")
        return 1 if any(r.fell for rs in per_robot.values()
                        for r in rs.values()) else 0
    results = walking_report(args.out, args.doc or "docs/walking.md",
                             args.walks or "abcd")
    return 1 if any(r.fell for r in results.values()) else 0


def _robots(args: argparse.Namespace) -> int:
    from ..model.robot import robot_table, robots_dirs

    rows = robot_table()
    print("robot descriptions searched in (WBC_ROBOTS_PATH first): "
          + ", ".join(str(d) for d in robots_dirs()))
    header = f"{'name':<16} {'nq':>4} {'nv':>4} {'joints':>6} " \
        f"{'mass kg':>8}  description"
    print(header)
    bad = 0
    for r in rows:
        if r["error"]:
            bad += 1
            print(f"{r['name']:<16} {'-':>4} {'-':>4} {'-':>6} {'-':>8}  "
                  f"{r['path']} ({r['origin']}): does not load: "
                  f"{r['error']}")
            continue
        print(f"{r['name']:<16} {r['nq']:>4} {r['nv']:>4} "
              f"{r['actuated']:>6} {r['mass']:>8.2f}  {r['path']} "
              f"({r['origin']}; {r['urdf']})")
    return 2 if bad else 0


def _campaign(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from .campaign.report import robustness_doc, write_campaign_plots
    from .campaign.runner import dask_client, run_campaign
    from .campaign.scale import measure_scale
    from .campaign.spec import load_campaign

    # every file is checked before anything runs
    campaigns = [load_campaign(f) for f in args.files]
    scale_campaign = load_campaign(args.scale) if args.scale else None
    names = [c.name for c in campaigns]
    if len(set(names)) != len(names):
        raise InvalidConfig(f"campaign names must differ, got {names}")
    out = Path(args.out)
    entries = []
    with dask_client(args.scheduler, args.workers) as client:
        for c in campaigns:
            run = run_campaign(c, out / c.name, client=client)
            frame = run.frame[run.frame["campaign"] == c.name]
            print(f"campaign {c.name}: {len(frame)} trials in "
                  f"{out / c.name}/results.parquet ({run.ran} run now, "
                  f"{run.skipped} done before, "
                  f"{run.trials_per_minute:.1f} trials/min on "
                  f"{run.n_workers} workers)", flush=True)
            if not args.no_plots:
                for p in write_campaign_plots(c, frame, out / c.name):
                    print(f"  plot {p}", flush=True)
            entries.append((c, frame))
    scale = None
    scale_file = out / "scale.json"
    if scale_campaign is not None:
        scale = measure_scale(scale_campaign, scale_file)
    elif scale_file.is_file():
        scale = json.loads(scale_file.read_text())
    if args.doc:
        if scale is not None:
            walks = [f[f["scenario"] == "walk"]["wall_time"]
                     for _, f in entries if len(f)]
            walk_times = [t for w in walks for t in w.dropna()]
            if walk_times:
                scale["walk_trial_time"] = float(
                    sorted(walk_times)[len(walk_times) // 2])
        command = "wbc campaign " + " ".join(args.files) + (
            f" --scale {args.scale}" if args.scale else "") + \
            f" --doc {args.doc}"
        note = ""
        if scale is not None and not args.scale:
            note = (f"the scale figures are those of `{scale_file}`, "
                    f"measured by a run with `--scale FILE` on the "
                    f"`{scale['campaign']}` campaign")
        doc = robustness_doc(entries, args.doc, scale, command, note)
        print(f"report {doc}", flush=True)
    return 0


def _push_limits(args: argparse.Namespace) -> int:
    from .push import PushSpec, run_push, text_table

    spec = PushSpec(
        robot=args.robot, phase=args.phase, point=args.point,
        directions=args.directions, duration=args.duration,
        resolution=args.resolution, min_impulse=args.min_impulse,
        max_impulse=args.max_impulse, horizon=args.horizon)
    result = run_push(spec, args.out, scheduler=args.scheduler,
                      workers=args.workers)
    print(f"push limits of {spec.robot}, {spec.phase}, {spec.point} "
          f"({spec.duration:g} s pushes, {spec.min_impulse:g}-"
          f"{spec.max_impulse:g} N s at {spec.resolution:g} N s; "
          f"{sum(len(d['trials']) for d in result.limits)} trials, "
          f"{result.run.ran} run now):")
    print(text_table(spec, result.limits))
    print(f"results in {args.out}/ ("
          + ", ".join(p.name for p in result.paths) + ", results.parquet)")
    return 0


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
                   help="robot description name (default: talos_reduced; "
                   "`wbc robots` lists them; WBC_ROBOTS_PATH, a "
                   "os.pathsep-separated list of folders, adds "
                   "descriptions <name>.toml found there or in their "
                   "sub-folders)")
    w.add_argument("--gait", default="straight",
                   choices=GAITS,
                   help="which walk (default: straight)")
    w.add_argument("--steps", type=_walk_type("steps"), default=None,
                   help="number of steps (default 10; for the turn, as "
                   "many as the robot's [walking] max_turn_per_step needs)")
    w.add_argument("--step-length", type=_walk_type("step_length"),
                   default=None,
                   help="distance between consecutive footholds in m "
                   "(straight, paper; default: the robot's [walking] "
                   "step_length, else 0.25)")
    w.add_argument("--single-support", type=_walk_type("single_support"),
                   default=None,
                   help="swing duration in s (default: the robot's "
                   "[walking] single_support, else 0.8)")
    w.add_argument("--double-support", type=_walk_type("double_support"),
                   default=None,
                   help="double support between steps in s (default: the "
                   "robot's [walking] double_support, else 0.3)")
    w.add_argument("--step-height", type=_walk_type("step_height"),
                   default=None,
                   help="swing-foot clearance in m (default: the robot's "
                   "[walking] step_height, else 0.05)")
    w.add_argument("--turn-angle", type=_finite, default=90.0,
                   help="total turn in degrees (turn; default 90)")
    w.add_argument("--duration", type=_walk_type("duration"), default=20.0,
                   help="stepping time in s (in-place, velocity; default 20)")
    w.add_argument("--mu", type=_walk_type("mu"), default=0.8,
                   help="ground friction coefficient (default 0.8)")
    w.add_argument("--dt", type=_walk_type("dt"), default=1e-3,
                   help="plant time step in s (default 0.001)")
    w.add_argument("--control-dt", type=_walk_type("control_dt"),
                   default=None,
                   help="control period in s, a multiple of --dt")
    w.add_argument("--config", default=None,
                   help="TOML file with a [controller] table of overrides")
    w.add_argument("--push", type=_push, action="append", default=[],
                   metavar="T:IMPULSE:DIRECTION_DEG[:DURATION[:FRAME]]",
                   help="push the robot: a horizontal world-frame force of "
                   "IMPULSE/DURATION N along DIRECTION_DEG (0 = forward, "
                   "90 = left) from T s, held DURATION s (default 0.1) on "
                   "FRAME (default: the base, the pelvis); repeatable")
    w.add_argument("--command", type=_command, action="append", default=[],
                   metavar="T:VX,VY,WZ",
                   help="velocity command of --gait velocity from T s on: "
                   "forward VX and lateral VY in m/s, yaw rate WZ in "
                   "rad/s, clipped to the robot's limits; repeatable "
                   "(the walk lasts --duration s)")
    w.add_argument("--noise-q", type=_walk_type("noise_q"), default=0.0,
                   help="std of Gaussian noise on the measured joint "
                   "positions in rad (default 0)")
    w.add_argument("--noise-v", type=_walk_type("noise_v"), default=0.0,
                   help="std of Gaussian noise on the measured joint "
                   "velocities in rad/s (default 0)")
    w.add_argument("--noise-seed", type=_walk_type("noise_seed"),
                   default=0, help="seed of the state noise (default 0)")
    w.add_argument("--torque-delay", type=_walk_type("torque_delay"),
                   default=0, help="torque delay in control ticks "
                   "(default 0)")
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
        "docs/walking.md (--robot NAME: walks (a)-(c) of a robot, its "
        "section of docs/robots.md)")
    rep.add_argument("--out", default="out/report", help="runs folder")
    rep.add_argument("--doc", default=None,
                     help="markdown file to write (default "
                     "docs/walking.md, with --robot docs/robots.md)")
    rep.add_argument("--walks", default=None,
                     help="which walks, letters among abcd (with --robot "
                     "among abc; default all)")
    rep.add_argument("--robot", default=None,
                     help="a robot's walks (a)-(c) at its description's "
                     "defaults, or 'all': every robot with a section in "
                     "the doc")
    rep.set_defaults(func=_report)

    rb = sub.add_parser(
        "robots", help="list the robot descriptions found",
        description="List every robot description found (WBC_ROBOTS_PATH "
        "folders first, then the shipped robots/), where it came from, "
        "its model size (nq, nv, actuated joints) and mass.")
    rb.set_defaults(func=_robots)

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
    b.add_argument("--no-replan", action="store_true",
                   help="skip the replan timings (benchmarks/replan.py)")
    b.set_defaults(func=_bench)

    c = sub.add_parser(
        "certify", help="the paper's ISS certificate of a recorded run",
        description="Per tick: e_c, e_p, eta, delta, V of (24), V' and "
        "the corrected (25); where it holds, why not, and the ultimate "
        "bound on |e_c|. Writes certificate.json and certificate.png to "
        "DIR (or --out). --experiments runs the whole-body experiments "
        "and writes the section 'On the whole body' of --doc.")
    c.add_argument("run_dir", nargs="?", default=None,
                   help="folder written by wbc walk")
    c.add_argument("--out", default=None,
                   help="output folder (default: DIR; with --experiments "
                   "out/certify)")
    c.add_argument("--experiments", action="store_true",
                   help="run the Talos experiments (initial errors, "
                   "gains, servo lag)")
    c.add_argument("--doc", default="docs/paper.md",
                   help="markdown file whose 'On the whole body' section "
                   "--experiments rewrites")
    c.set_defaults(func=_certify)

    c = sub.add_parser(
        "campaign", help="run campaigns of trials (push maps, sweeps) on "
        "a Dask cluster",
        description="Run each campaign file's trials on an embedded Dask "
        "cluster (one single-threaded worker per core, dashboard on "
        "127.0.0.1) or on --scheduler; results in OUT/<name>/"
        "results.parquet, re-running skips the trials done; summary "
        "plots; with --doc, the robustness report.")
    c.add_argument("files", nargs="+", help="campaign TOML files")
    c.add_argument("--out", default="out/campaigns",
                   help="output folder (default: out/campaigns)")
    c.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="an existing Dask scheduler (default: embedded "
                   "LocalCluster)")
    c.add_argument("--workers", type=_count, default=None,
                   help="workers of the embedded cluster (default: one "
                   "per core)")
    c.add_argument("--no-plots", action="store_true",
                   help="skip the summary plots")
    c.add_argument("--scale", default=None, metavar="FILE",
                   help="measure throughput with a plain loop, 1 and 2 "
                   "workers on this small grid campaign (OUT/scale.json)")
    c.add_argument("--doc", default=None, metavar="MD",
                   help="write the robustness report (e.g. "
                   "docs/robustness.md) with figures in its img/ folder")
    c.set_defaults(func=_campaign)

    pu = sub.add_parser(
        "push", help="push-recovery limits in N directions by bisection "
        "on the impulse",
        description="The largest push survived per direction (evenly "
        "spaced from 0 deg = forward, counter-clockwise; 90 = left), by "
        "bisection on the impulse, at one phase: standing (in-place "
        "plan, push at 1 s), mid-single (middle of the swing of step 3 "
        "of walk (a), the right foot), after-touchdown (50 ms after the "
        "touchdown of step 3). Survived: no fall detected and, --horizon "
        "after the push, tilt < 15 deg and base height >= 80 %%. Trials "
        "run on the campaign engine (embedded Dask cluster, --scheduler, "
        "or --workers 0 in this process); writes push.json, push.md, "
        "push_polar.png and results.parquet to --out (re-running skips "
        "the trials done).")
    pu.add_argument("--out", default="out/push",
                    help="output folder (default: out/push)")
    pu.add_argument("--robot", default="talos_reduced",
                    help="robot description name (default: talos_reduced)")
    pu.add_argument("--phase", default="standing",
                    choices=("standing", "mid-single", "after-touchdown"),
                    help="when the push starts (default: standing)")
    pu.add_argument("--point", default="pelvis", choices=("pelvis", "torso"),
                    help="pushed frame: the base (pelvis) or the robot "
                    "description's torso frame (default: pelvis)")
    pu.add_argument("--directions", type=_count, default=8,
                    help="number of directions (default 8: every 45 deg)")
    pu.add_argument("--duration", type=_positive, default=0.1,
                    help="push duration in s, force = impulse / duration "
                    "(default 0.1)")
    pu.add_argument("--resolution", type=_positive, default=2.0,
                    help="impulse resolution of the bisection in N s "
                    "(default 2)")
    pu.add_argument("--min-impulse", type=_nonnegative, default=0.0,
                    help="lowest impulse tried in N s (default 0)")
    pu.add_argument("--max-impulse", type=_positive, default=80.0,
                    help="highest impulse tried in N s (default 80)")
    pu.add_argument("--horizon", type=_positive, default=2.0,
                    help="survival judged this long after the push, in s "
                    "(default 2)")
    pu.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="an existing Dask scheduler (default: embedded "
                    "LocalCluster)")
    pu.add_argument("--workers", type=_workers, default=None,
                    help="workers of the embedded cluster (default: one "
                    "per core; 0: in this process, one trial at a time)")
    pu.set_defaults(func=_push_limits)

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
