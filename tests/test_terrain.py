"""Terrain patches: heights, normals, edges and the [terrain] table."""

import math

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.schema import parse
from wbc.terrain import (
    Terrain,
    TerrainConfig,
    Wall,
    contact_frames,
    parse_terrain_spec,
)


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


def test_a_point_gets_the_normal_of_the_surface_under_it():
    t = parse_terrain_spec("stairs:0.15:0.30:6").build()
    # over tread 2 (x in [0.8, 1.1]), 1 cm above it; over the floor
    gap, n = t.contact([[0.9, 0.0, 0.31], [0.2, 0.0, 0.004]])
    assert gap == pytest.approx([0.01, 0.004])
    assert n == pytest.approx(np.array([[0, 0, 1], [0, 0, 1.0]]))
    s = parse_terrain_spec("slope:10:2.0").build()
    g = math.tan(math.radians(10))
    above = 0.02  # vertically above the incline at x = 1.5
    gap, n = s.contact([[1.5, 0.3, g * 1.0 + above]])
    assert n[0] == pytest.approx(s.surfaces[0].normal)
    # the gap is the distance along the normal, not the vertical one
    assert gap[0] == pytest.approx(above * math.cos(math.radians(10)))


def test_a_toe_past_a_riser_meets_the_riser_not_the_tread_top():
    t = parse_terrain_spec("stairs:0.15:0.30:6").build()
    # 2 mm past the first riser (x = 0.5), 1 cm above the floor: inside
    # tread 1's solid, 14 cm below its top
    gap, n = t.contact([[0.502, 0.0, 0.01]])
    assert gap[0] == pytest.approx(-0.002)
    assert n[0] == pytest.approx([-1.0, 0.0, 0.0])
    # just below the tread top, the top is nearer: pushed up
    gap, n = t.contact([[0.6, 0.0, 0.148]])
    assert gap[0] == pytest.approx(-0.002) and n[0] == pytest.approx(
        [0, 0, 1])
    # at the riser's foot, 1 mm under the floor: on the floor
    gap, n = t.contact([[0.5005, 0.0, -0.001]])
    assert gap[0] == pytest.approx(-0.001) and n[0] == pytest.approx(
        [0, 0, 1])
    # against the next riser up (tread 2 is higher: tread 1's far side is
    # not exposed), the point under tread 2's front gets tread 2's riser
    gap, n = t.contact([[0.801, 0.0, 0.2]])
    assert gap[0] == pytest.approx(-0.001)
    assert n[0] == pytest.approx([-1.0, 0.0, 0.0])


def test_contact_frames_are_rotations_about_the_normal():
    normals = np.array([[0, 0, 1.0], [-math.sin(0.2), 0, math.cos(0.2)],
                        [-1.0, 0, 0], [0, 1.0, 0]])
    frames = contact_frames(normals)
    for r, n in zip(frames, normals):
        assert r.T @ r == pytest.approx(np.eye(3))
        assert np.linalg.det(r) == pytest.approx(1.0)
        assert r[:, 2] == pytest.approx(n)
    assert frames[0] == pytest.approx(np.eye(3))


def test_each_solid_has_its_surface_as_top_face():
    for spec in ("stairs:0.15:0.30:3", "slope:10:2.0"):
        t = parse_terrain_spec(spec).build()
        for s in t.surfaces:
            b = s.solid()
            up = b.rotation[:, 2]
            assert up == pytest.approx(s.normal)
            top = b.centre + up * b.half_extents[2]
            x = top[0]
            assert top[2] == pytest.approx(float(s.z(x)))
            if s.flat:  # from the floor up: the riser is solid
                assert b.centre[2] - b.half_extents[2] == pytest.approx(0.0)
            # the top face spans the patch along x
            along = b.rotation[:, 0] * b.half_extents[0]
            assert top[0] - along[0] == pytest.approx(s.x_range[0])
            assert top[0] + along[0] == pytest.approx(s.x_range[1])


def test_wall_gap_is_the_distance_along_its_normal():
    """A wall's face: the signed distance along its normal in front of it
    and behind it (inside its slab), infinite off its extent; the nearest
    of two walls wins; walls are not under the feet."""
    wall = Wall(x=0.0, y=-0.5, yaw=math.pi / 2, width=1.0, height=1.5,
                thickness=0.2)
    np.testing.assert_allclose(wall.normal, [0.0, 1.0, 0.0], atol=1e-15)
    pts = np.array([[0.1, -0.4, 1.0],    # 10 cm in front
                    [0.1, -0.55, 1.0],   # 5 cm into the slab
                    [0.6, -0.45, 1.0],   # beside the face's width
                    [0.1, -0.45, 1.6],   # above its top
                    [0.1, -0.75, 1.0]])  # behind the slab
    gap, normal = wall.contact(pts)
    np.testing.assert_allclose(gap[:2], [0.1, -0.05], atol=1e-12)
    assert np.all(np.isinf(gap[2:]))
    other = Wall(x=0.0, y=-0.3, yaw=math.pi / 2, width=1.0, height=1.5)
    terrain = Terrain(walls=(wall, other))
    gap, normal = terrain.wall_contact(pts[:1])
    np.testing.assert_allclose(gap, [-0.1])  # the nearer face, 10 cm in
    assert terrain.flat and np.all(terrain.heights(pts[:, :2]) == 0.0)
    back = Terrain.from_description(terrain.describe())
    assert back.walls == terrain.walls
    assert "walls" not in Terrain().describe()
    with pytest.raises(InvalidConfig, match="expected a finite width > 0"):
        Wall(x=0.0, y=0.0, yaw=0.0, width=-1.0)
