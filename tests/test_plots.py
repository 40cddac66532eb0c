"""Recorded runs and their PNG plots."""

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.simulation.run_file import load_run
from wbc.views.plots import sole_rectangle_in_world, write_walk_plots

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(fabricated_run_dir):
    return fabricated_run_dir


def test_load_run(run_dir):
    run = load_run(run_dir)
    assert run.robot_name == "talos_reduced"
    assert run["q"].shape == (len(run.t), 39)
    assert run.duration == pytest.approx(1.0)
    assert run.footprints[0]["side"] == "left"


def test_load_run_errors(tmp_path, run_dir):
    with pytest.raises(InvalidConfig, match="run.npz is missing"):
        load_run(tmp_path)
    arrays = dict(np.load(run_dir / "run.npz"))
    arrays["zmp"] = arrays["zmp"][:, :1]
    np.savez(tmp_path / "run.npz", **arrays)
    (tmp_path / "run.json").write_text((run_dir / "run.json").read_text())
    with pytest.raises(InvalidConfig,
                       match=r"expected 'zmp' of shape \(N, 2\)"):
        load_run(tmp_path)


def test_sole_rectangle_in_world():
    corners = sole_rectangle_in_world(
        {"x": 1.0, "y": 2.0, "yaw": np.pi / 2}, (-0.1, 0.2), (-0.05, 0.05))
    np.testing.assert_allclose(
        corners, [[1.05, 1.9], [1.05, 2.2], [0.95, 2.2], [0.95, 1.9]],
        atol=1e-12)


def test_write_walk_plots(run_dir):
    paths = write_walk_plots(run_dir)
    assert [p.name for p in paths] == [
        "zmp_com.png", "top_view.png", "torques.png", "qp_time.png"]
    for p in paths:
        data = p.read_bytes()
        assert data.startswith(PNG_SIGNATURE), p
        assert len(data) > 10_000, p


def test_plots_without_optional_arrays(tmp_path, run_dir):
    arrays = dict(np.load(run_dir / "run.npz"))
    for k in ("tau", "tau_max", "qp_time", "qp_status"):
        del arrays[k]
    np.savez(tmp_path / "run.npz", **arrays)
    (tmp_path / "run.json").write_text((run_dir / "run.json").read_text())
    names = [p.name for p in write_walk_plots(tmp_path)]
    assert names == ["zmp_com.png", "top_view.png"]


def test_envelope_keeps_every_peak_of_a_long_series():
    from wbc.views.plots import envelope

    rng = np.random.default_rng(42)
    t = np.arange(100_000) * 1e-3
    y = rng.standard_normal((100_000, 2))
    y[31_337, 0] = 50.0  # one spike, one tick long
    y[77_000, 1] = -40.0
    tt, yy = envelope(t, y, max_samples=1000)
    assert len(tt) == 1000 and yy.shape == (1000, 2)
    assert yy[:, 0].max() == 50.0 and yy[:, 1].min() == -40.0
    assert np.all(np.diff(tt) >= 0) and tt[0] == t[0] and tt[-1] == t[-1]
    short_t, short_y = envelope(t[:10], y[:10])
    np.testing.assert_array_equal(short_t, t[:10])
    np.testing.assert_array_equal(short_y, y[:10])
