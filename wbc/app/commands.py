"""What each ``wbc`` sub-command does, and the report it prints.

One function per sub-command (``walk``, ``paper``, ``certify``, ...),
called by :func:`wbc.app.cli.main` with the parsed options
(:mod:`wbc.app.cli_options`). Each claims its outputs before anything
runs (:mod:`wbc.app.outputs`), runs, prints what it measured, and ends
by saying what it wrote and where.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..exceptions import InvalidConfig, WbcError
from ..schema import declared_default
from .outputs import claim_doc, claim_output


def walk_config(args: argparse.Namespace) -> Any:
    """The :class:`~wbc.app.config.WalkConfig` of ``wbc walk`` options.

    Everything the user wrote is parsed and checked here, before the
    robot, QP and plant are built (WalkConfig checks itself); a refusal
    names the option as typed (:func:`named_options`).
    """
    from ..terrain import TerrainConfig, parse_terrain_spec
    from .config import ConfigFile, WalkConfig, read_config_file

    # the --config file read and parsed once
    file = read_config_file(args.config) if args.config else ConfigFile()
    # --terrain, else the file's [terrain] table, else flat
    terrain = parse_terrain_spec(args.terrain) \
        if args.terrain is not None else file.terrain
    # --plant, else the file's [plant] engine, else WalkConfig's default
    engine = args.plant or (file.plant.engine if file.plant is not None
                            else None) \
        or declared_default(WalkConfig, "plant")
    # --state, else the file's [state] source, else WalkConfig's default
    state = args.state or (file.state.source if file.state is not None
                           else None) \
        or declared_default(WalkConfig, "state")
    turn = None if args.turn_angle is None else math.radians(
        args.turn_angle)
    try:
        return WalkConfig(
            robot=args.robot, gait=args.gait,
            steps=args.steps,
            step_length=args.step_length,
            single_support=args.single_support,
            double_support=args.double_support,
            step_height=args.step_height,
            turn_angle=turn, duration=args.duration,
            dt=args.dt, control_dt=args.control_dt or args.dt, mu=args.mu,
            controller=file.controller, config_file=args.config or "",
            pushes=tuple(args.push), commands=tuple(args.command),
            noise_q=args.noise_q,
            noise_v=args.noise_v, noise_seed=args.noise_seed,
            torque_delay=args.torque_delay, plant=engine,
            terrain=terrain if terrain is not None else TerrainConfig(),
            state=state)
    except InvalidConfig as exc:
        raise named_options(exc, args) from None


#: ``WalkConfig`` fields whose ``wbc walk`` option is not ``--field``.
_FLAGS = {"commands": "--command", "pushes": "--push"}


def named_options(exc: InvalidConfig, args: argparse.Namespace
                  ) -> InvalidConfig:
    """``exc`` with each ``WalkConfig <field>`` named as the user gave it.

    ``--steps`` for ``WalkConfig steps``; the terrain and the controller
    table of a ``--config`` file by that file and table.
    """
    import re

    def name(match: re.Match) -> str:
        field = match.group(1)
        if field == "terrain" and args.terrain is None and args.config:
            return f"{args.config} [terrain]"
        if field == "controller" and args.config:
            return f"{args.config} [controller]"
        return _FLAGS.get(field, "--" + field.replace("_", "-"))

    text = re.sub(r"WalkConfig (\w+)", name, str(exc))
    out = type(exc)(text, file=exc.file, table=exc.table, key=exc.key)
    return out


def paper(args: argparse.Namespace) -> int:
    """``wbc paper``: the paper's figures."""
    from ..paper.figures import reproduce_paper

    out = claim_output(args.out, "paper", force=args.force)
    with out.open() as folder:
        made = reproduce_paper(folder)
    names = ", ".join(sorted(Path(f).name for f in made["files"].values()))
    print(f"wrote {names} in {folder}/")
    return 0


def walk(args: argparse.Namespace) -> int:
    """``wbc walk``: one walk, its summary and its run folder."""
    from ..simulation.metrics import AT_REST_SPEED
    from .report import fixed as _num
    from .walk import run_walk

    if args.speed is not None and not args.viewer:
        raise InvalidConfig(
            f"--speed {args.speed:g}: the speed of the live view, given "
            "without --viewer (a walk without it runs as fast as it can)")
    # before anything runs
    out = claim_output(args.out, "walk", force=args.force)
    config = walk_config(args)
    viewer = None
    on_tick = None
    if args.viewer:
        from .live import viewer_for_walk
        # --speed not given: the viewer's own default
        speed = {} if args.speed is None else {"speed": args.speed}
        viewer = viewer_for_walk(config, **speed)
        on_tick = viewer.on_tick
        print(f"meshcat viewer: {viewer.url}", flush=True)
    try:
        result = run_walk(config, out_dir=out, progress=True,
                          plots=not args.no_plots,
                          replay=not args.no_replay, on_tick=on_tick)
    except InvalidConfig as exc:  # refused before the walk
        raise named_options(exc, args) from None
    finally:
        if viewer is not None:
            viewer.close()
    s = result.summary
    if result.fell:
        print(f"FELL: {result.fall_reason}")
    else:
        from .report import limit_warnings

        warnings = limit_warnings(result, config.robot)
        speed = s.get("com_final_speed", 0.0)
        if speed > AT_REST_SPEED:
            warnings.insert(0, f"it was cut off while still moving (CoM "
                            f"at {_num(speed, 2)} m/s at "
                            f"{_num(s['duration_simulated'], 2)} s: "
                            f"raise --duration to see it stop)")
        print("WARNING: walk finished without a fall, but "
              + "; ".join(warnings) if warnings
              else "walk finished without a fall, at rest")
    if "velocity_held" in s:
        print(f"  the velocity command stopped at the last safe foothold "
              f"{s['velocity_held']}")
    print(f"  COM RMS error x/y: {_num(s['com_rms_error_x'] * 1e3, 1)} / "
          f"{_num(s['com_rms_error_y'] * 1e3, 1)} mm; final COM error "
          f"{_num(s['com_final_error'] * 1e3, 3)} mm")
    print(f"  ZMP RMS distance to reference: "
          f"{_num(s['zmp_rms_distance'] * 1e3, 1)} mm; min margin "
          f"{_num(s['zmp_margin_min'] * 1e3, 1)} mm")
    if "estimate" in s:
        e = s["estimate"]
        print(f"  state estimate against the truth over "
              f"{_num(e['distance'], 2)} m: drift x/y "
              f"{_num(e['drift_x'], 3)} / {_num(e['drift_y'], 3)} % of the "
              f"distance, z {_num(e['drift_z'] * 1e3, 1)} mm, yaw "
              f"{_num(e['yaw_drift'], 2)} deg; velocity RMS error "
              f"{_num(e['velocity_rms'] * 1e3, 1)} mm/s; tilt error max "
              f"{_num(e['tilt_error'], 3)} deg")
    if result.fell:
        print("  ISS certificate: none for a run that fell (the proof "
              "assumes the contacts hold)")
    elif result.run_dir is not None:
        print(f"  {_certificate_verdict(result.run_dir)}")
    print(f"  QP failures: {s['qp_failures']} ({s['qp_fallbacks']} solved "
          f"by the fallback QP, {s['qp_torque_holds']} held the last "
          f"torques); tick median / p99 / max "
          f"{_num(s['tick_time_median'] * 1e3, 2)} / "
          f"{_num(s['tick_time_p99'] * 1e3, 2)} / "
          f"{_num(s['tick_time_max'] * 1e3, 2)} ms, "
          f"{s['ticks_over_period']} ticks over the control period; "
          f"real-time factor "
          f"{_num(s['real_time_factor'], 2)}")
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


def certify(args: argparse.Namespace) -> int:
    """``wbc certify``: a run's ISS certificate, or the experiments."""
    from ..paper.certificate import (
        certify_run,
        pair_text,
        write_certificate,
    )

    if args.experiments:
        from .experiments import run_experiments

        # DIR's default (the run folder) is not the experiments': an
        # --out not given leaves run_experiments its own
        outs: dict[str, Any] = {"out_dir": args.out} if args.out else {}
        if args.force:
            outs["force"] = True
        run_experiments(doc=args.doc, **outs)
        return 0
    if args.run_dir is None:
        raise InvalidConfig("wbc certify: expected a run folder DIR (or "
                            "--experiments)")
    # the run read and judged (a fall has no certificate), the output
    # folder claimed: all before anything is written
    cert = certify_run(args.run_dir)
    out = claim_output(args.out or args.run_dir, "certificate",
                       force=args.force,
                       option="--out" if args.out else "DIR")
    with out.open() as folder:
        path = write_certificate(cert, folder)
    s = cert.summary
    i = s["iss"]
    print(f"run {args.run_dir} ({s['status']}, {s['ticks']} ticks, gamma "
          f"{s['gamma']:g}, zeta {s['zeta']:g}, omega_n^2 "
          f"{s['omega2']:.4g} 1/s^2)")
    print(f"  linear ISS bound (docs/paper.md): |e_c| <= |free response| "
          f"+ ||g||_1 W + Gamma_T J on {i['ticks']} ticks where (18) "
          f"acted")
    print(f"    ||g||_1 = {i['l1_gain']:.6g} s^2; x/y: W = sup |w| off "
          f"the impacts = {pair_text(i['sup_w_flow'], 1.0, '.4g')} m/s^2, "
          f"J = largest running integral of w in a window = "
          f"{pair_text(i['impact_l1'], 1.0, '.4g')} m/s, "
          f"{pair_text(i['impact_windows'], 1.0, 'g')} windows of "
          f"{pair_text(i['window'], 1.0, '.3g')} s at least T = "
          f"{pair_text(i['dwell_time'], 1.0, '.3g')} s apart, Gamma_T = "
          f"{pair_text(i['impact_gain'], 1.0, '.4g')} s")
    print(f"    ultimate bound x/y {pair_text(i['ultimate_bound'])} mm; |e_c| "
          f"max {pair_text(i['max_abs_e_c'])} mm (bound / measured "
          f"{pair_text(i['ratio_to_measured'], 1.0, '.3g')}); contained at "
          f"{i['contained']}/{i['ticks']} ticks")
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
    print(f"  |e_c| max x/y {'/'.join(mm)} mm; (25)'s ultimate bound "
          f"{'/'.join(ult)} mm (sup of eta, eta', delta), envelope "
          f"{'/'.join(env)} mm; contained at {s['contained_conv']}/"
          f"{s['bounded_ticks']} ticks")
    print(f"  sup |eta| {s['sup_eta'][0] * 1e3:.1f}/"
          f"{s['sup_eta'][1] * 1e3:.1f} mm, |eta'| {s['sup_deta'][0]:.2f}/"
          f"{s['sup_deta'][1]:.2f} m/s, |delta| "
          f"{s['sup_delta'][0] * 1e3:.1f}/{s['sup_delta'][1] * 1e3:.1f} mm")
    print(f"wrote {path} and {path.with_name('certificate.png')}")
    return 0


def replay(args: argparse.Namespace) -> int:
    """``wbc replay``: a recorded run in the live viewer."""
    from ..views.live import replay_live

    def say(message: str) -> None:
        print(message, flush=True)

    replay_live(args.run_dir, speed=args.speed, hold=args.hold,
                wait_for_browser=not args.no_wait,
                open_browser=args.open, log=say)
    return 0


def report(args: argparse.Namespace) -> int:
    """``wbc report``: the walks of a doc, and the doc."""
    from .report import engines_report, robot_report, walking_report

    # --doc and --walks not given: each report's own defaults
    given = {k: v for k, v in (("doc", args.doc), ("walks", args.walks),
                               ("state", args.state)) if v is not None}
    if args.force:
        given["force"] = True
    if args.engines:
        given.pop("walks", None)
        both = engines_report(args.out + "/engines", **given)
        return 1 if any(r.fell for r in both.values()) else 0
    if args.robot:
        per_robot = robot_report(args.robot, args.out, **given)
        return 1 if any(r.fell for rs in per_robot.values()
                        for r in rs.values()) else 0
    results = walking_report(args.out, **given)
    return 1 if any(r.fell for r in results.values()) else 0


def robots(args: argparse.Namespace) -> int:
    """``wbc robots``: every robot description found."""
    from ..model.registry import missing_robots_dirs
    from ..model.robot import robot_table, robots_dirs

    rows = robot_table()
    print("robot descriptions searched in (WBC_ROBOTS_PATH first): "
          + ", ".join(str(d) for d in robots_dirs()))
    missing = missing_robots_dirs()
    if missing:
        print("warning: WBC_ROBOTS_PATH names folders that do not exist "
              "(nothing found there): " + ", ".join(map(str, missing)))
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


def robots_new(args: argparse.Namespace) -> int:
    """``wbc robots new``: a description from a URDF, checked."""
    from .robot_check import robots_path
    from .robot_new import new_robot

    made = new_robot(args.urdf, args.srdf, args.name, args.out,
                     args.reference, force=args.force)
    a, w = made.analysis, made.defaults
    feet = a.feet
    if made.backup is not None:
        print(f"kept the edited {made.path.name} as {made.backup}")
    print(f"wrote {made.path}: base {a.base_frame}, torso "
          f"{a.torso_frame}, feet {feet['left'].joint} / "
          f"{feet['right'].joint}, soles {feet['left'].sole_frame} / "
          f"{feet['right'].sole_frame} ("
          + ("the URDF's" if feet["left"].sole_existing else "new") + ")")
    for side in ("left", "right"):
        x0, x1, y0, y1 = feet[side].rectangle
        print(f"  {side} sole rectangle x [{x0:.4f}, {x1:.4f}] y "
              f"[{y0:.4f}, {y1:.4f}] m")
    print(f"  leg length {a.leg_length:.3f} m; standing COM height "
          f"{a.com_height:.3f} m; step {w.step_length:g} m, "
          f"{w.single_support:g} s + {w.double_support:g} s; gamma "
          f"{made.gains[0]:g} 1/s (gamma_min {made.gains[3]:.2f})")
    for finding in a.findings:
        print(f"  model check: {finding.message}")
    from ..model.registry import shipped_robots_dirs
    if any(list(d.glob(f"{made.name}.toml")) + list(d.glob(
            f"*/{made.name}.toml")) for d in shipped_robots_dirs()):
        print(f"  note: while {made.path.parent} is on WBC_ROBOTS_PATH, "
              f"{made.name} is this description, not the shipped one "
              "(--name gives another)")
    if args.no_check:
        print(f"walk it with WBC_ROBOTS_PATH={made.path.parent} wbc walk "
              f"--robot {made.name}")
        return 0
    with robots_path(made.path.parent):
        result = _check_and_print(made.name)
        code = 0 if result.passed else 1
        if args.walk:
            code = _ladder(made.name, made.path, result)
    print(f"walk it with WBC_ROBOTS_PATH={made.path.parent} wbc walk "
          f"--robot {made.name}")
    return code


def _check_and_print(name: str, steps: int | None = None) -> Any:
    """Check a description and print it; the check's result."""
    from .robot_check import check_robot, summary_lines

    result = check_robot(name) if steps is None else \
        check_robot(name, steps=steps)
    for line in summary_lines(result):
        print(line, flush=True)
    return result


def _ladder(name: str, path: Any, first: Any) -> int:
    from .robot_check import fastest, keep_gait, walk_ladder

    rungs = walk_ladder(name, first=first)
    for r in rungs:
        figures = "" if math.isnan(r.zmp_margin) else (
            f"ZMP margin {r.zmp_margin * 1e3:.1f} mm, torque peak "
            f"{r.torque_peak:.0%}: ")
        print(f"  ladder: {r.step_length:g} m, {r.single_support:g} s + "
              f"{r.double_support:g} s ({r.speed:.2f} m/s): {figures}"
              + ("meets the criteria" if r.passed
                 else "misses " + ", ".join(r.missed)), flush=True)
    best = fastest(rungs)
    if best is None:
        print("no gait of the ladder meets the criteria")
        return 1
    keep_gait(path, best)
    print(f"kept in {path}: step_length = {best.step_length:g}, "
          f"single_support = {best.single_support:g}, double_support = "
          f"{best.double_support:g} ({best.speed:.2f} m/s)")
    return 0


def robots_check(args: argparse.Namespace) -> int:
    """``wbc robots check``: stand and walk a description."""
    from ..model.robot import find_description

    find_description(args.name)  # an unknown robot: one error line
    return 0 if _check_and_print(args.name, args.steps).passed else 1


def campaign(args: argparse.Namespace) -> int:
    """``wbc campaign``: campaigns of trials, their plots and report."""
    import json

    from .campaign import section
    from .campaign.report import (
        GENERATED_MARKER,
        no_plots_reason,
        robustness_doc,
        write_campaign_plots,
    )
    from .campaign.runner import check_cluster, dask_client, run_campaign
    from .campaign.scale import measure_scale
    from .campaign.spec import load_campaign

    # every file and the outputs are checked before anything runs
    campaigns = [load_campaign(f) for f in args.files]
    scale_campaign = load_campaign(args.scale) if args.scale else None
    names = [c.name for c in campaigns]
    if len(set(names)) != len(names):
        raise InvalidConfig(f"campaign names must differ, got {names}")
    check_cluster(args.scheduler, args.workers)
    claimed = claim_output(args.out, "campaign")
    if args.doc:
        claim_doc(args.doc, (GENERATED_MARKER,), "wbc campaign")
    if args.section:
        claim_doc(args.section, (section.MARKER,), "wbc campaign",
                  option="--section")
    entries = []
    with claimed.open() as out, \
            dask_client(args.scheduler, args.workers) as client:
        for c in campaigns:
            run = run_campaign(c, out / c.name, client=client)
            frame = run.frame[run.frame["campaign"] == c.name]
            print(f"campaign {c.name}: {len(frame)} trials in "
                  f"{out / c.name}/results.parquet ({run.ran} run now, "
                  f"{run.skipped} done before, "
                  f"{run.trials_per_minute:.1f} trials/min on "
                  f"{run.n_workers} workers)", flush=True)
            if args.no_plots:
                print("  no plots (--no-plots)", flush=True)
            else:
                plots = write_campaign_plots(c, frame, out / c.name)
                for p in plots:
                    print(f"  plot {p}", flush=True)
                if not plots:
                    print(f"  no plots: {no_plots_reason(c, frame)}",
                          flush=True)
            entries.append((c, frame))
        scale = None
        scale_file = out / "scale.json"
        if scale_campaign is not None:
            scale = measure_scale(scale_campaign, scale_file)
            print(f"scale figures in {scale_file}", flush=True)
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
        print(f"report {doc} (figures in {Path(doc).parent / 'img'}/)",
              flush=True)
    if args.section:
        command = ("wbc campaign " + " ".join(args.files)
                   + f" --section {args.section}")
        for c, frame in entries:
            section.write_section(args.section, c, frame, command)
        print(f"tables of {', '.join(names)} in {args.section}", flush=True)
    return 0


def push_limits(args: argparse.Namespace) -> int:
    """``wbc push``: push-recovery limits, by bisection or scan."""
    from . import push_ihmc
    from .push import PushSpec, run_push, text_table

    spec = PushSpec(
        robot=args.robot, phase=args.phase, point=args.point,
        directions=args.directions, duration=args.duration,
        resolution=args.resolution, min_impulse=args.min_impulse,
        max_impulse=args.max_impulse, horizon=args.horizon,
        scan=args.scan, engine=args.plant, protocol=args.protocol,
        ihmc_phases=tuple(args.ihmc_phase) if args.ihmc_phase
        else PushSpec.ihmc_phases,
        world_directions=args.world_directions,
        delta_v_step=args.delta_v_step, max_delta_v=args.max_delta_v,
        scan_beyond=args.scan_beyond, state=args.state)
    result = run_push(spec, args.out, scheduler=args.scheduler,
                      workers=args.workers, doc=args.doc)
    if spec.ihmc:
        print(f"IHMC-protocol push map of {spec.robot} on {spec.engine} "
              f"({push_ihmc.DURATION:g} s pushes on {spec.frame()}, mass "
              f"{spec.campaign().mass:.2f} kg; "
              f"{sum(len(d['trials']) for d in result.limits)} trials, "
              f"{result.run.ran} run now):")
        print(push_ihmc.text_table(result.limits))
        print("\n".join(push_ihmc.summary(result.limits)))
        print(f"results in {args.out}/ (push.json, push.md, "
              "results.parquet)" + (f"; map section in {args.doc}"
                                    if args.doc else ""))
        return 0
    print(f"push limits of {spec.robot}, {spec.phase}, {spec.point} "
          f"({spec.duration:g} s pushes, {spec.min_impulse:g}-"
          f"{spec.max_impulse:g} N s at {spec.resolution:g} N s; "
          f"{sum(len(d['trials']) for d in result.limits)} trials, "
          f"{result.run.ran} run now):")
    print(text_table(spec, result.limits))
    print(f"results in {args.out}/ ("
          + ", ".join(p.name for p in result.paths) + ", results.parquet)")
    return 0


def bench(args: argparse.Namespace) -> int:
    """``wbc bench ARGS``: ``python -m benchmarks ARGS`` of this checkout.

    The benchmarks are not part of the installed package: they run from
    the root of a source checkout, where ``python -m`` finds
    ``benchmarks/`` in the current folder.
    """
    import subprocess

    here = Path.cwd()
    if not (here / "benchmarks" / "bench.py").is_file():
        raise WbcError(
            "wbc bench is a development command: run it from the root of "
            f"a source checkout of wbc (no benchmarks/bench.py in {here})")
    return subprocess.call([sys.executable, "-m", "benchmarks", *args.args])


