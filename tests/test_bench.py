"""The benchmark harness runs on a tiny walk and writes bench.json.

No timing is asserted (timings are never asserted in tests): only that the
keys are there and the times are finite and positive. The harness's walks
(about 20 s) check plumbing, not physics: marked slow.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks.bench import PHASES, run_bench
from wbc.control.settings import ControllerConfig

ROOT = Path(__file__).resolve().parents[1]

PARTS = ("model_update", "assembly", "assembly_qp", "qp_solve", "total",
         "total_unwrapped")


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    # 2 steps, cut at 1.3 s: 1000 ticks of double support and 300 of
    # single support (the first swing starts at 1.0 s)
    doc = out.parent / f"{out.name}_performance.md"
    doc.write_text("# Performance\n\nText.\n\n<!-- bench:start -->\nold"
                   "\n<!-- bench:end -->\n\nAfter.\n")
    res = run_bench(out, steps=2, duration=1.3, tsid=False, scaling=False,
                    solvers=False, profile=False, replan=False,
                    say=lambda s: None, doc=doc, base=None)
    return out, res


@pytest.mark.slow
def test_bench_json_has_finite_positive_times(bench):
    out, res = bench
    data = json.loads((out / "bench.json").read_text())
    assert data.keys() == res.keys()
    keys = [f"tick_{p}_{ph}_{s}" for p in PARTS for ph in PHASES
            for s in ("median", "p99")]
    keys += ["plant_step_median", "plant_step_p99",
             "walk_a_real_time_factor", "walk_a_real_time_factor_probed",
             "walk_a_real_time_factor_no_recorder", "walk_a_sim_time",
             "walk_a_wall_time", "walk_a_reset_time"]
    missing = [k for k in keys if k not in data]
    assert not missing
    bad = {k: data[k] for k in keys
           if not (isinstance(data[k], float) and math.isfinite(data[k])
                   and data[k] > 0)}
    assert not bad
    assert data["tick_count_double"] > 0 and data["tick_count_single"] > 0
    # the walk cut at 1.3 s lifts one foot once (at 1.0 s), lands none
    assert data["tick_count_liftoff"] == 1
    assert data["tick_count_touchdown"] == 0
    assert math.isfinite(data["tick_total_liftoff_median"])
    assert data["walk_a_fell"] is False
    assert data["walk_a_sim_time"] == pytest.approx(1.301, abs=2e-3)
    for k in ("cpu_model", "python", "version_pin", "version_proxsuite"):
        assert isinstance(data[k], str) and data[k]
    # the walks ran on the controller's default backend, and say which
    assert data["default_qp_backend"] == ControllerConfig().qp_backend


@pytest.mark.slow
def test_engines_side_by_side_in_one_run(bench):
    """Walk (a) on both plant engines and each plant's step on the same
    states: both walk, every time is there (values not asserted)."""
    _, res = bench
    for engine in ("pinocchio", "mujoco"):
        assert res[f"engines_{engine}_fell"] is False
        assert res[f"engines_{engine}_real_time_factor"] > 0
        assert res[f"engines_{engine}_loop_plant_step_median"] > 0
        for run in (1, 2):
            assert res[f"engines_{engine}_{run}_fell"] is False
    for name in ("pinocchio", "mujoco", "mj_step"):
        for ph in PHASES:
            value = res[f"engines_{name}_{ph}_median"]
            assert math.isfinite(value) and value > 0
    assert res["engines_plant_states"] > 100


@pytest.mark.slow
def test_tsid_not_asked_is_said(bench):
    _, res = bench
    assert "tsid_skipped" in res and "ratio_wbc_tsid_double" not in res


@pytest.mark.slow
def test_tables_written(bench):
    out, _ = bench
    text = (out / "tables.md").read_text()
    assert "QP solve" in text and "real-time factor" in text


@pytest.mark.slow
def test_the_doc_section_is_the_run_s_tables_under_its_command(bench):
    """--doc rewrites only the bench's section: this run's tables, the
    targets it measured against this run's figures, the command."""
    out, res = bench
    from benchmarks.bench import DOC_END, DOC_START, TARGETS

    doc = out.parent / f"{out.name}_performance.md"
    text = doc.read_text()
    assert text.startswith("# Performance\n\nText.\n\n" + DOC_START)
    assert text.rstrip().endswith(DOC_END + "\n\nAfter.")
    section = text[text.index(DOC_START):text.index(DOC_END)]
    assert "old" not in section
    # the fixture's run skipped the baseline: the command says so
    assert f"`wbc bench --out {out.as_posix()} --doc {doc.as_posix()} " \
        "--no-base`" in section
    assert (out / "tables.md").read_text().strip() in section
    for label, key, bound, op in TARGETS:
        if key in res:
            met = res[key] >= bound if op == ">=" else res[key] <= bound
            assert f"| {label} |" in section
            assert (f"| {'yes' if met else '**no**'} |" in
                    next(r for r in section.splitlines()
                         if r.startswith(f"| {label} |")))


def test_a_doc_the_bench_did_not_write_is_refused_before_it_runs(
        tmp_path):
    from wbc.exceptions import InvalidConfig

    doc = tmp_path / "notes.md"
    doc.write_text("# Notes\n")
    with pytest.raises(InvalidConfig, match=r"not a file wbc bench wrote"):
        run_bench(tmp_path / "out", steps=2, doc=doc, say=lambda s: None)
    assert not (tmp_path / "out").exists()
    assert doc.read_text() == "# Notes\n"


def test_a_base_that_is_no_commit_is_refused_before_it_runs(tmp_path):
    from wbc.exceptions import InvalidConfig

    with pytest.raises(InvalidConfig,
                       match=r"^--base no-such-ref: not a commit of the "
                       r"checkout .* \(expected a hash, branch or tag\)$"):
        run_bench(tmp_path / "out", steps=2, base="no-such-ref",
                  say=lambda s: None)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_the_tree_against_itself_walks_the_same_on_both_plants():
    """The comparison with a base commit measures both trees on the same
    walk: this checkout as its own base gives the same walk (every walk
    figure equal, the walks being deterministic across processes) on
    both plants, and tick ratios near one."""
    from benchmarks.compare import compare

    res = compare("HEAD", steps=2, rounds=1, base_tree=ROOT,
                  plants=("pinocchio", "mujoco"), say=lambda s: None)
    assert set(res["plants"]) == {"pinocchio", "mujoco"}
    for plant, r in res["plants"].items():
        base, this = r["medians"]["base"], r["medians"]["this"]
        for k in ("com_rms_error_x", "com_rms_error_y",
                  "zmp_rms_distance", "zmp_margin_min", "falls"):
            assert base[k] == this[k], (plant, k)
        assert base["falls"] == 0
        assert base["zmp_margin_min"] > 0.02
        # timings: only that both were measured (no timed assertion)
        assert math.isfinite(r["ratio_this_over_base"]["double"])


def test_missing_tsid_is_skipped_with_the_build_command(monkeypatch,
                                                        tmp_path):
    from benchmarks.bench import tsid_side_by_side, walk_a

    monkeypatch.setenv("WBC_TSID_PREFIX", str(tmp_path))
    said = []
    res = tsid_side_by_side(None, walk_a(2), {}, None, say=said.append)
    assert list(res) == ["tsid_skipped"]
    assert "bash benchmarks/build_tsid.sh" in res["tsid_skipped"]
    assert said == [res["tsid_skipped"]]


def test_bench_walks_are_wired_by_the_app(talos):
    """The bench's walks come from wbc.app.walk.build_walk, as wbc walk."""
    from benchmarks.bench import build_walk, walk_a
    from wbc.app.walk import build_walk as app_build_walk

    cfg = walk_a(2)
    ctrl, plant, duration = build_walk(talos, cfg, points_per_foot=8,
                                       controller_points=8)
    app = app_build_walk(cfg, robot=talos)
    assert duration == app.duration == app.plan.duration + cfg.settle_time
    assert plant.contact_points.shape == (16, 3)
    assert ctrl.robot.description.sole_corners_in_sole.shape == (8, 3)
    assert app.plant.contact_points.shape == (8, 3)
    assert ctrl.config == app.controller_config
    np.testing.assert_array_equal(plant.q, app.plant.q)


@pytest.mark.slow
def test_replans_during_a_walk_need_no_correction():
    """Replanning a velocity walk every 50 ms with its own command (the
    same footsteps) while it walks in the plant: the walk goes on, no step
    is adapted, and the online COM reference, started from the old one's
    state, needs a ZMP correction (|lambda| bounds the residual (14)) of
    at most 1 cm: what is left of the previous replan's own correction
    (measured 6 mm), against 9 cm for the start from rest; no timing is
    asserted."""
    from benchmarks.replan import replan_timings

    res = replan_timings(duration=3.0, every=50)
    assert not res["fell"]
    assert res["replans"] >= 20
    assert res["lambda_max"] < 0.01
    assert res["step_adaptations"] == 0
    assert res["replan_total_max"] >= res["replan_total_median"] > 0.0


def test_wbc_bench_runs_the_benchmarks_of_this_checkout(capfd,
                                                       monkeypatch):
    """``wbc bench ARGS`` is ``python -m benchmarks ARGS`` from the
    checkout's root: the benchmark's own options (none restated)."""
    from wbc.app.cli import main

    monkeypatch.chdir(ROOT)
    assert main(["bench", "--help"]) == 0
    out = capfd.readouterr().out
    assert out.startswith("usage: python -m benchmarks")
    for option in ("--steps", "--no-tsid", "--no-replan"):
        assert option in out


def test_wbc_bench_outside_a_checkout_says_so(capsys, monkeypatch,
                                              tmp_path):
    from wbc.app.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["bench", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "wbc: error: wbc bench is a development command: run it from the "
        f"root of a source checkout of wbc (no benchmarks/bench.py in "
        f"{tmp_path})\n")
    assert not (tmp_path / "x").exists()


def test_bench_defaults_are_run_bench_s():
    from benchmarks.bench import build_parser
    from wbc.schema import declared_default

    args = build_parser().parse_args([])
    for name in ("steps", "scaling_steps", "solver_repeats", "base",
                 "base_rounds"):
        assert getattr(args, name) == declared_default(run_bench, name)


def test_the_campaign_rate_refuses_a_base_that_is_no_commit(tmp_path,
                                                            capsys):
    from benchmarks.campaign_rate import main as rate_main

    out = tmp_path / "out"
    assert rate_main(["--base", "no-such-ref", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--base no-such-ref: not a commit" in err
    assert not out.exists()


def test_the_worst_tick_walks_are_walks_the_cli_accepts():
    """Every walk of benchmarks.worst_tick is a WalkConfig `wbc walk`
    builds (checked, nothing run)."""
    from benchmarks.worst_tick import WALKS
    from wbc.app.cli import build_parser
    from wbc.app.commands import walk_config

    parser = build_parser()
    for name, argv in WALKS.items():
        config = walk_config(parser.parse_args(["walk", *argv]))
        assert config.state == "estimated", name


def test_the_worst_tick_refuses_a_folder_of_the_users(tmp_path, capsys):
    from benchmarks.worst_tick import main as worst_main

    mine = tmp_path / "notes.txt"
    mine.write_text("mine")
    assert worst_main(["--out", str(tmp_path), "--walk", "a"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert mine.read_text() == "mine" and len(list(tmp_path.iterdir())) == 1
