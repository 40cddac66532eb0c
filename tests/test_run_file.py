"""Run files: the schema, the one writer, the one reader, the recorder."""

import json

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.simulation import run_file
from wbc.simulation.run_file import (
    RUN_ARRAYS,
    RUN_FILE_VERSION,
    RUN_JSON_KEYS,
    Recorder,
    check_run_size,
    load_run,
    tick_bytes,
    write_run,
)

NQ, NV, P = 39, 38, 8


def small_run(n=5):
    """Arrays and meta of an ``n``-tick run following the schema."""
    sizes = {"nq": NQ, "nv": NV, "nj": NV - 6, "P": P}
    rng = np.random.default_rng(42)
    arrays = {}
    for name, spec in RUN_ARRAYS.items():
        shape = tuple(sizes[d] if isinstance(d, str) else d
                      for d in spec.shape)
        shape = ((n,) if spec.per_tick else ()) + shape
        arrays[name] = rng.standard_normal(shape).astype(spec.dtype) \
            if spec.dtype is float else np.zeros(shape, dtype=spec.dtype)
    arrays["t"] = np.arange(n) * 1e-3
    meta = {"robot": "talos_reduced", "dt": 1e-3, "footprints": [],
            "status": "completed", "stop_reason": "", "stop_time": 0.004,
            "ticks": n, "summary": {"zmp_margin_min": float("nan")}}
    return arrays, meta


def test_the_recorded_walk_is_read_back_as_recorded(recorded_walk):
    run = load_run(recorded_walk.run_dir)
    log = recorded_walk.log
    # a walk on the true state records no estimate
    recorded = sorted(k for k, s in RUN_ARRAYS.items() if not s.estimate)
    assert sorted(run.arrays) == recorded
    for name in recorded:
        np.testing.assert_array_equal(run[name], log[name])
        assert run[name].dtype == np.dtype(RUN_ARRAYS[name].dtype), name
    assert run.meta["ticks"] == len(run.t) == len(log["t"])
    assert run.status == "completed" and run.meta["stop_reason"] == ""
    assert run.meta["stop_time"] == pytest.approx(run.t[-1])
    assert run.meta["version"] == RUN_FILE_VERSION
    assert set(run.meta) <= set(RUN_JSON_KEYS)
    # every key the app writes is in the schema, and nothing else
    assert run.meta["summary"]["com_rms_error_x"] == pytest.approx(
        recorded_walk.summary["com_rms_error_x"])


def test_round_trip(tmp_path):
    arrays, meta = small_run()
    assert write_run(tmp_path / "run", arrays, meta) == tmp_path / "run"
    run = load_run(tmp_path / "run")
    assert run.meta == {"version": RUN_FILE_VERSION, **meta} | {
        "summary": run.meta["summary"]}
    # strict JSON: a NaN figure is written as null
    assert run.meta["summary"]["zmp_margin_min"] is None
    json.loads((tmp_path / "run" / "run.json").read_text(),
               parse_constant=lambda c: pytest.fail(f"{c} in run.json"))
    for name, a in arrays.items():
        np.testing.assert_array_equal(run[name], a)
        assert run[name].dtype == a.dtype
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [
        "run.json", "run.npz"]


def test_a_run_without_ticks_round_trips(tmp_path):
    arrays, meta = small_run(0)
    write_run(tmp_path, arrays, dict(meta, stop_time=None, ticks=0))
    run = load_run(tmp_path)
    assert run["q"].shape == (0, NQ) and run.duration == 0.0


@pytest.mark.parametrize("change, message", [
    (lambda a: a.pop("zmp"), r"missing array 'zmp' \(has \["),
    (lambda a: a.update(stance=a["stance"].astype(float)),
     "expected 'stance' of dtype bool, got float64"),
    (lambda a: a.update(qp_status=a["qp_time"]),
     "expected 'qp_status' of dtype int, got float64"),
    (lambda a: a.update(com=a["com"][:, :2]),
     r"expected 'com' of shape \(N, 3\) with N = 5"),
    (lambda a: a.update(v=a["v"][:-1]),
     r"expected 'v' of shape \(N, nv\) with N = 5, nq = 39, got \(4, 38\)"),
    (lambda a: a.update(tau=a["tau"][:, :-1]),
     r"expected 'tau' of shape \(N, nj\) .*nv = 38, nj = 31, got"),
    (lambda a: a.update(contact_forces=a["contact_forces"][:, :4]),
     r"expected 'contact_forces' of shape \(N, P, 3\) .*P = 8, got"),
    (lambda a: a.update(tau_max=a["tau"]),
     r"expected 'tau_max' of shape \(nj\)"),
])
def test_schema_errors_name_the_array(tmp_path, change, message):
    arrays, meta = small_run()
    change(arrays)
    # the writer refuses...
    with pytest.raises(InvalidConfig, match="run.npz: " + message):
        write_run(tmp_path / "w", arrays, meta)
    assert not (tmp_path / "w" / "run.npz").exists()
    # ...and the reader too, on a file written by someone else
    (tmp_path / "r").mkdir()
    np.savez(tmp_path / "r" / "run.npz", **arrays)
    (tmp_path / "r" / "run.json").write_text(json.dumps(meta))
    with pytest.raises(InvalidConfig, match="run.npz: " + message):
        load_run(tmp_path / "r")


def test_json_schema_errors_name_the_key(tmp_path):
    arrays, meta = small_run()
    with pytest.raises(InvalidConfig, match="unknown key 'gaits', "
                       r"expected one of \['com_height'"):
        write_run(tmp_path, arrays, dict(meta, gaits="straight"))
    with pytest.raises(InvalidConfig,
                       match="expected 'dt' of type float or int, got str"):
        write_run(tmp_path, arrays, dict(meta, dt="1ms"))
    with pytest.raises(InvalidConfig,
                       match="expected 'ticks' of type int, got bool"):
        write_run(tmp_path, arrays, dict(meta, ticks=True))
    with pytest.raises(InvalidConfig, match="unknown array"):
        write_run(tmp_path, dict(arrays, extra=arrays["t"]), meta)
    write_run(tmp_path, arrays, meta)
    js = tmp_path / "run.json"
    # the reader needs the required keys, tolerates unknown ones
    js.write_text(json.dumps({"dt": 1e-3, "footprints": [], "new": 1}))
    with pytest.raises(InvalidConfig,
                       match=r"run.json: missing key\(s\) \['robot'\]"):
        load_run(tmp_path)
    js.write_text(json.dumps(dict(meta, later_key=1)))
    assert load_run(tmp_path).meta["later_key"] == 1
    js.write_text("[1, 2]")
    with pytest.raises(InvalidConfig, match="expected a JSON object"):
        load_run(tmp_path)
    js.write_text("{")
    with pytest.raises(InvalidConfig, match="not a readable JSON file"):
        load_run(tmp_path)
    (tmp_path / "run.npz").write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(InvalidConfig, match="not a readable npz file"):
        load_run(tmp_path)


@pytest.mark.parametrize("error", [OSError("disk full"), KeyboardInterrupt])
def test_a_failed_write_leaves_no_partial_file(tmp_path, monkeypatch,
                                               error):
    arrays, meta = small_run()
    write_run(tmp_path, arrays, meta)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def failing_savez(fh, **kwds):
        fh.write(b"PK\x03\x04 half an archive")
        raise error

    monkeypatch.setattr(run_file.np, "savez_compressed", failing_savez)
    arrays["t"] = arrays["t"] + 1.0
    with pytest.raises(type(error) if isinstance(error, OSError)
                       else error):
        write_run(tmp_path, arrays, dict(meta, robot="other"))
    # the old files untouched, no temporary file left over
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    load_run(tmp_path)
    # in a new folder: nothing at all
    with pytest.raises(type(error) if isinstance(error, OSError)
                       else error):
        write_run(tmp_path / "new", arrays, meta)
    assert list((tmp_path / "new").iterdir()) == []


def test_tick_bytes_is_what_the_recorder_takes():
    for estimated in (False, True):
        rec = Recorder(10, NQ, NV, P, estimated=estimated)
        assert sum(a.nbytes for a in rec.arrays.values()) == \
            10 * tick_bytes(NQ, NV, P, estimated)
        assert sorted(rec.arrays) == sorted(
            k for k, s in RUN_ARRAYS.items()
            if s.per_tick and (estimated or not s.estimate))


def test_a_log_over_the_cap_is_refused_before_allocating(monkeypatch):
    # 100000 s at 1 kHz: refused with the size and the limit, instantly
    n = 100_001_501
    size = n * tick_bytes(NQ, NV, P)
    with pytest.raises(InvalidConfig) as info:
        Recorder(n, NQ, NV, P)
    msg = str(info.value)
    assert f"about {size / 2**30:.3g} GiB ({n} ticks x " in msg
    assert "over the limit of 2 GiB" in msg
    assert "WBC_MAX_RUN_BYTES" in msg
    assert check_run_size(1000, NQ, NV, P) == 1000 * tick_bytes(NQ, NV, P)
    with pytest.raises(InvalidConfig, match="over the limit of"):
        check_run_size(1000, NQ, NV, P, max_bytes=1000)
    monkeypatch.setenv("WBC_MAX_RUN_BYTES", "1e4")
    with pytest.raises(InvalidConfig, match="over the limit of 9.31e-06 GiB"):
        Recorder(100, NQ, NV, P)
    Recorder(100, NQ, NV, P, max_bytes=10**6)  # an explicit cap wins
    monkeypatch.setenv("WBC_MAX_RUN_BYTES", "lots")
    with pytest.raises(InvalidConfig,
                       match="Expected WBC_MAX_RUN_BYTES > 0 in .bytes., "
                       "got 'lots'"):
        Recorder(100, NQ, NV, P)
