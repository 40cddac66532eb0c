import math

import numpy as np
import pytest

from wbc.paper.figures import PAPER, reproduce_paper


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    res = reproduce_paper(out)
    return out, res


def test_files_and_gain_condition(result):
    out, res = result
    for name in ("fig4.png", "fig5.png", "fig7.png", "fig8.png"):
        assert (out / name).stat().st_size > 10_000
    assert res["omega2"] == pytest.approx(10.0)  # ERRATA 1
    # (19) with alpha = 1, zeta = 0.707: sqrt(wn^2 / (3 zeta^2 - 1))
    assert res["gamma_min"] == pytest.approx(
        math.sqrt(10.0 / (3 * 0.707 ** 2 - 1)), rel=1e-12)


def test_figures_leave_matplotlib_backend_alone(tmp_path):
    import matplotlib

    before = matplotlib.get_backend()
    reproduce_paper(tmp_path)
    assert matplotlib.get_backend() == before


def test_npz_content_is_physical(result):
    out, _ = result
    d = np.load(out / "paper.npz")
    t = d["t"]
    assert t.shape == (10001,) and t[1] == pytest.approx(1e-3)
    for k in ("p_ref", "c_ref", "dc_ref", "ddc_ref"):
        assert d[k].shape == (10001, 2)
    w2 = 10.0
    dt = t[1]
    far = np.abs(t - np.round(t)) > 0.01
    for g in (5, 10, 20):
        c, dc, p = d[f"c_gamma{g}"], d[f"dc_gamma{g}"], d[f"p_gamma{g}"]
        assert c.shape == dc.shape == p.shape == (10001, 2)
        # starts at rest at 0.9 m (ERRATA 9 mapping)
        np.testing.assert_allclose(c[0], [PAPER["c0"]] * 2)
        np.testing.assert_allclose(dc[0], 0.0)
        m = far & (t > 1.0) & (t < 9.99)
        # the real ZMP is c - c''/wn^2, c'' from the logged velocity
        ddc = np.gradient(dc, dt, axis=0)
        np.testing.assert_allclose((c - ddc / w2)[m], p[m], atol=5e-3)
        # it ends up on the reference (up to delta's response)
        late = t > 3.0
        assert np.abs(c[late] - d["c_ref"][late]).max() < 1e-3


def test_settling_times_follow_zeta_gamma(result):
    _, res = result
    ts = res["settling_time_1mm"]
    e0 = 1.05  # |c_ref_x(0) - 0.9| = 0.15 + 0.9
    for g, t in ts.items():
        assert t == pytest.approx(math.log(e0 / 1e-3) / (0.707 * g),
                                  rel=0.1)
    assert res["settling_time_1mm"][10.0] < 1.5
