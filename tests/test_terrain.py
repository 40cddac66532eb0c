"""Terrain patches: heights, normals, edges and the [terrain] table."""

import math

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.schema import parse
from wbc.terrain import TerrainConfig, parse_terrain_spec


def test_stairs_go_up_and_down_by_their_rise():
    cfg = parse_terrain_spec("stairs:0.15:0.30:6")
    t = cfg.build()
    xs = cfg.start + cfg.tread * (np.arange(5) + 0.5)
    assert np.allclose(t.heights(np.c_[xs, np.zeros(5)]),
                       0.15 * np.arange(1, 6))
    landing = cfg.start + 5 * cfg.tread + cfg.landing / 2
    assert t.height([landing, 0.0]) == pytest.approx(0.9)
    after = cfg.start + 5 * cfg.tread + cfg.landing + 0.5 * cfg.tread
    assert t.height([after, 0.0]) == pytest.approx(0.75)
    end = cfg.start + 10 * cfg.tread + cfg.landing + 0.1
    assert t.height([end, 0.0]) == 0.0 and t.height([0.0, 0.0]) == 0.0
    assert cfg.top == pytest.approx(0.9)


def test_a_slope_normal_is_tilted_by_its_angle():
    t = parse_terrain_spec("slope:10:2.0").build()
    n = t.normals(np.array([[1.0, 0.0]]))[0]
    assert math.degrees(math.acos(n[2])) == pytest.approx(10.0)
    assert n[0] < 0  # the normal leans back against the rise
    assert t.height([0.5 + 2.0, 0.0]) == pytest.approx(2 * math.tan(
        math.radians(10)))
    assert t.normals(np.array([[-1.0, 0.0]]))[0] == pytest.approx([0, 0, 1])


def test_a_sole_across_an_edge_has_no_patch():
    t = parse_terrain_spec("stairs:0.15:0.30:6").build()
    on_tread = [[0.55, 0.1], [0.75, 0.1], [0.55, -0.1], [0.75, -0.1]]
    assert t.patch_fits(on_tread, margin=0.01).name == "tread 1"
    across = [[0.45, 0.1], [0.65, 0.1], [0.45, -0.1], [0.65, -0.1]]
    assert t.patch_fits(across) is None
    assert t.patch_fits([[0.0, 0.1], [0.2, 0.1]], margin=0.01).name == "floor"
    assert t.patch_fits([[0.3, 0.1], [0.49, 0.1]], margin=0.02) is None


def test_boxes_from_a_table_and_bad_terrain_named():
    t = parse(TerrainConfig, {"kind": "boxes", "boxes": [
        {"x": 1.0, "height": 0.1}]}, source="w.toml", table="terrain").build()
    assert t.height([1.0, 0.0]) == pytest.approx(0.1)
    assert t.height([1.2, 0.0]) == 0.0
    for bad in ("stairs:0.15", "hill:3", "stairs:a:0.3:6", "stairs:0.9:0.3:6"):
        with pytest.raises(InvalidConfig, match="terrain"):
            parse_terrain_spec(bad)
    with pytest.raises(InvalidConfig, match="w.toml.*kind"):
        parse(TerrainConfig, {"kind": "hill"}, source="w.toml",
              table="terrain")
