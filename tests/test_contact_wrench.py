"""The contact wrench cone equals the span of four corner pyramids."""

import numpy as np
import proxsuite
import pytest

from wbc.control.contact_wrench import (
    corner_map,
    min_norm_force_metric,
    wrench_cone,
)

SX, SY = (-0.1134, 0.1003), (-0.0672, 0.0672)
MU = 0.6 / np.sqrt(2)
CORNERS = np.array([[SX[0], SY[0], 0.0], [SX[1], SY[0], 0.0],
                    [SX[1], SY[1], 0.0], [SX[0], SY[1], 0.0]])
PYRAMID = np.array([[1, 0, -MU], [-1, 0, -MU], [0, 1, -MU], [0, -1, -MU]])


def _corner_forces_for(w):
    """Corner forces in their pyramids exerting wrench w, or None."""
    C = np.kron(np.eye(4), PYRAMID)
    qp = proxsuite.proxqp.dense.QP(12, 6, 16)
    qp.settings.eps_abs = 1e-10
    qp.init(np.eye(12), np.zeros(12), corner_map(CORNERS), w, C,
            np.full(16, -1e20), np.zeros(16))
    qp.solve()
    if qp.results.info.status != proxsuite.proxqp.PROXQP_SOLVED:
        return None
    return qp.results.x


def test_corner_forces_in_pyramids_give_wrenches_in_the_cone():
    rng = np.random.default_rng(42)
    U, G = wrench_cone(SX, SY, MU), corner_map(CORNERS)
    worst = -np.inf
    for _ in range(5000):
        fz = rng.exponential(size=4) * (rng.random(4) < 0.7)
        ft = rng.uniform(-1, 1, (4, 2)) * MU * fz[:, None]
        edge = rng.random((4, 2)) < 0.3  # many on the pyramid's faces
        ft[edge] = np.sign(ft[edge]) * (MU * fz[:, None].repeat(2, 1))[edge]
        worst = max(worst, (U @ (G @ np.c_[ft, fz].ravel())).max())
    assert worst <= 1e-12


def test_every_wrench_in_the_cone_has_corner_forces():
    rng = np.random.default_rng(7)
    U = wrench_cone(SX, SY, MU)
    tested = 0
    while tested < 300:
        w = rng.normal(size=6) * [50, 50, 0, 15, 15, 5]
        w[2] = abs(rng.normal()) * 300 + 1
        if (U @ w).max() > 0:
            continue
        tested += 1
        f = _corner_forces_for(w)
        assert f is not None
        np.testing.assert_allclose(corner_map(CORNERS) @ f, w, atol=1e-6)


def _generators():
    """The 16 extreme rays of the corner pyramids, as wrenches. (16, 6)."""
    G = corner_map(CORNERS)
    rays = []
    for i in range(4):
        for sx in (1, -1):
            for sy in (1, -1):
                f = np.zeros(12)
                f[3 * i:3 * i + 3] = [sx * MU, sy * MU, 1.0]
                rays.append(G @ f)
    return np.array(rays)


@pytest.mark.parametrize("row", range(16))
def test_cone_facets_are_tight(row):
    """Each row is a facet: it holds 5 independent generators, and just
    outside it no corner forces exist."""
    U = wrench_cone(SX, SY, MU)
    gens = _generators()
    values = gens @ U[row]
    assert values.max() <= 1e-12
    on = gens[np.abs(values) < 1e-12]
    assert np.linalg.matrix_rank(on, tol=1e-9) == 5
    centre = on.mean(axis=0)
    assert _corner_forces_for(centre) is not None
    outside = centre + 1e-3 * U[row] / np.linalg.norm(U[row])
    assert _corner_forces_for(outside) is None


def test_min_norm_metric_is_the_least_squared_corner_forces():
    rng = np.random.default_rng(3)
    K = min_norm_force_metric(CORNERS)
    G = corner_map(CORNERS)
    for _ in range(10):
        w = rng.normal(size=6)
        f = np.linalg.lstsq(G, w, rcond=None)[0]  # least-norm solution
        assert w @ K @ w == pytest.approx(f @ f, rel=1e-9)
