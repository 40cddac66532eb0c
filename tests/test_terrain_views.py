"""Terrain in the views: meshcat boxes, footprints on their patches, plots."""

import json

import meshcat
import numpy as np
import pytest
import umsgpack

from wbc.simulation.run_file import RecordedRun, load_run
from wbc.terrain import Terrain, parse_terrain_spec
from wbc.views.plots import write_walk_plots
from wbc.views.replay import RecordingWindow
from wbc.views.scene import PATHS, WalkScene

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _transform(window, path):
    node = window.tree
    for part in ["meshcat", *path.split("/")]:
        node = node[part]
    m = umsgpack.unpackb(node.transform)["matrix"]
    return np.array(m, dtype=float).reshape(4, 4).T  # column-major


@pytest.mark.parametrize("spec", ["stairs:0.15:0.30:3", "slope:10:1.5"])
def test_scene_draws_each_patch_solid_and_footprints_on_it(talos, spec):
    terrain = parse_terrain_spec(spec).build()
    window = RecordingWindow()
    x = 0.9  # tread 2 of the stairs, the middle of the incline
    WalkScene(meshcat.Visualizer(window=window), talos,
              [{"side": "left", "x": x, "y": 0.1, "yaw": 0.0}],
              terrain=terrain)
    for k, s in enumerate(terrain.surfaces):
        T = _transform(window, f"{PATHS['terrain']}/{k:02d}")
        solid = s.solid()
        assert T[:3, 3] == pytest.approx(solid.centre, abs=1e-6)
        assert T[:3, :3] == pytest.approx(solid.rotation, abs=1e-6)
    T = _transform(window, f"{PATHS['footprints']}/00_left")
    surface = terrain.surface_at(T[:2, 3])
    assert surface.name != "floor"
    # the sole box lies on the surface (its centre 1 mm above it, along the
    # surface's normal), tilted with it
    on = T[:3, 3] - 0.001 * surface.normal
    assert on[2] == pytest.approx(float(surface.z(on[0])), abs=1e-6)
    assert T[:3, 2] == pytest.approx(surface.normal, abs=1e-6)


def test_terrain_round_trips_through_run_json_and_plots(tmp_path,
                                                        fabricated_run_dir):
    terrain = parse_terrain_spec("stairs:0.15:0.30:6").build()
    assert Terrain.from_description(terrain.describe()) == terrain
    assert Terrain.from_description(None).flat
    run = load_run(fabricated_run_dir)
    meta = json.loads(json.dumps({**run.meta,
                                  "terrain": terrain.describe()}))
    terrain_run = RecordedRun(tmp_path, run.arrays, meta)
    assert terrain_run.terrain == terrain
    assert run.terrain.flat  # a run without terrain: the floor
    for p in write_walk_plots(tmp_path, run=terrain_run):
        assert p.read_bytes().startswith(PNG_SIGNATURE)


def test_a_walk_records_its_terrain_in_run_json(recorded_walk):
    meta = json.loads((recorded_walk.run_dir / "run.json").read_text())
    assert meta["terrain"] == {"kind": "flat", "surfaces": []}
    assert meta["plant"]["terrain"] == meta["terrain"]
