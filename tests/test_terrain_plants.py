"""Terrain in both plants: a sole on a step edge, Talos on a slope, geoms.

Physics: the robot stands in the plant under a joint PD with static
torques (``StandingPd``), on the terrain's patches.
"""

import math

import numpy as np
import pinocchio as pin
import pytest
from mujoco_contacts import slots_per_contact

from benchmarks.standing_pd import StandingPd
from wbc.exceptions import InvalidConfig
from wbc.model.robot import SIDES
from wbc.simulation.plants import ENGINES, make_plant
from wbc.simulation.stance import stance_on_terrain, start_state
from wbc.terrain import TerrainConfig, parse_terrain_spec

G = 9.81


def _soles(robot, q):
    """World placements of both sole frames at q."""
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, q)
    return [d.oMf[robot.sole_frame_ids[s]].copy() for s in SIDES]


def _edge_terrain(robot, q, fraction, rise=0.05):
    """A box whose front edge lies ``fraction`` of the sole length from
    the heel, under both soles at q; returns (terrain, edge x)."""
    (x0, x1) = robot.description.sole_x
    heel = _soles(robot, q)[0].translation[0] + x0
    edge = heel + fraction * (x1 - x0)
    cfg = TerrainConfig(kind="boxes", boxes=[
        {"x": edge + 0.5, "y": 0.0, "length": 1.0, "width": 1.0,
         "height": rise}])
    return cfg.build(), edge


def test_stance_puts_both_soles_flat_on_a_slope(talos):
    t = parse_terrain_spec("slope:10:2.0").build()
    q0, _ = talos.reference_state()
    q = q0.copy()
    q[0] += 1.5
    q = stance_on_terrain(talos, q, t)
    centre = talos.description.sole_center_in_sole
    for oMf in _soles(talos, q):
        c = oMf.act(centre)
        assert c[2] == pytest.approx(t.height(c[:2]), abs=1e-7)
        assert oMf.rotation[:, 2] == pytest.approx(
            t.surface_at(c[:2]).normal, abs=1e-7)
    # the reference state starts over the floor: unchanged
    q_start, _ = start_state(talos, t)
    assert np.array_equal(q_start, q0)


def test_pinocchio_sole_on_a_step_edge_carries_only_the_points_over_it(
        talos):
    q, v = talos.reference_state()
    rise = 0.05
    t, edge = _edge_terrain(talos, q, 0.6, rise)
    q = q.copy()
    q[2] += rise  # the toes rest on the box, the heels 5 cm over the floor
    plant = make_plant("pinocchio", talos, terrain=t, points_per_foot=8)
    plant.reset(q, v)
    ctrl = StandingPd(talos, plant.model, q)
    fz = []
    for _ in range(100):
        out = plant.step(ctrl(plant.q, plant.v))
        over = out.contact_points[:, 0] >= edge
        assert over.any() and not over.all()
        assert np.all(out.contact_forces[~over] == 0.0)
        assert np.all(out.contact_forces[over, 2] >= 0.0)
        fz.append(out.contact_forces.sum(axis=0)[2])
    assert np.mean(fz) == pytest.approx(talos.mass * G, rel=0.05)
    assert np.all(out.contact_points[out.in_contact, 2] == pytest.approx(
        rise, abs=1e-3))


@pytest.mark.parametrize("mu, holds", [(0.8, True), (0.05, False)])
@pytest.mark.parametrize("engine", ENGINES)
def test_talos_on_a_10_degree_slope_holds_with_friction_slips_without(
        talos, engine, mu, holds):
    angle = 10.0
    t = parse_terrain_spec(f"slope:{angle}:2.0").build()
    slope = t.surfaces[0]
    q0, _ = talos.reference_state()
    q = q0.copy()
    q[0] += 1.5  # feet in the middle of the incline
    q = stance_on_terrain(talos, q, t)
    # MuJoCo's soft friction creeps at its own impratio 1 (2.3 mm/s
    # here, see docs/engines.md); the plant's default 10 stiffens it to
    # 0.24 mm/s
    plant = make_plant(engine, talos, mu=mu, terrain=t, armature=0.1)
    plant.reset(q, np.zeros(talos.nv))
    ctrl = StandingPd(talos, plant.model, q)
    start = np.array([s.translation for s in _soles(talos, q)])
    down = -np.array([math.cos(math.radians(angle)), 0.0,
                      math.sin(math.radians(angle))])
    n = slope.normal
    duration = 1.0 if holds else 0.4  # sliding: still on the incline
    worst = 0.0
    for _ in range(round(duration / plant.dt)):
        out = plant.step(ctrl(plant.q, plant.v))
        f = out.contact_forces
        fn = f @ n
        ft = np.linalg.norm(f - np.outer(fn, n), axis=1)
        loaded = fn > 1.0
        assert np.all(fn > -1e-6)
        if loaded.any():
            worst = max(worst, float(np.max(ft[loaded] / fn[loaded])))
    slip = (np.array([s.translation for s in _soles(talos, plant.q)])
            - start) @ down
    if holds:
        assert np.max(np.abs(slip)) < 1e-3  # [m] over 1 s
        # static: friction carries the weight's component along the slope
        assert f.sum(axis=0) == pytest.approx([0, 0, talos.mass * G],
                                              abs=0.02 * talos.mass * G)
        assert worst < mu
    else:
        # sliding down: a = g (sin - mu cos) gives 0.5 a t^2 = 0.098 m
        a = G * (math.sin(math.radians(angle))
                 - mu * math.cos(math.radians(angle)))
        assert np.min(slip) > 0.5 * (0.5 * a * duration ** 2)
        # sliding friction on the cone about the slope's normal
        assert worst == pytest.approx(mu, rel=0.05)


def test_mujoco_sole_on_a_step_edge_touches_only_the_tread(talos):
    q, v = talos.reference_state()
    rise = 0.05
    t, edge = _edge_terrain(talos, q, 0.6, rise)
    q = q.copy()
    q[2] += rise
    plant = make_plant("mujoco", talos, terrain=t)
    plant.reset(q, v)
    ctrl = StandingPd(talos, plant.model, q)
    d = plant.mj_data
    fz = []
    for _ in range(100):
        out = plant.step(ctrl(plant.q, plant.v))
        pos = d.contact.pos[:d.ncon]
        assert d.ncon > 0 and np.all(pos[:, 0] >= edge - 1e-6)
        assert pos[:, 2] == pytest.approx(rise, abs=2e-3)
        fz.append(out.contact_forces.sum(axis=0)[2])
    # the weight, on average over the 0.1 s the soft contact settles
    assert np.mean(fz) == pytest.approx(talos.mass * G, rel=0.05)


@pytest.mark.parametrize("spec", ["stairs:0.15:0.30:3", "slope:10:1.5"])
def test_mujoco_terrain_heights_equal_the_terrain(talos, spec):
    import mujoco

    t = parse_terrain_spec(spec).build()
    plant = make_plant("mujoco", talos, terrain=t)
    m, d = plant.mj_model, plant.mj_data
    geom = np.zeros(1, dtype=np.int32)
    xs = np.linspace(0.55, 4.5, 60)
    for x in xs:
        for y in (-0.6, 0.0, 0.6):
            dist = mujoco.mj_ray(m, d, np.array([x, y, 3.0]),
                                 np.array([0.0, 0.0, -1.0]), None, 1, -1,
                                 geom)
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, geom[0])
            assert name == "floor" or name.startswith("terrain_")
            assert 3.0 - dist == pytest.approx(t.height([x, y]), abs=1e-9)
    if t.surfaces[0].flat:  # a ray along the floor hits the first riser
        dist = mujoco.mj_ray(m, d, np.array([0.3, 0.0, 0.07]),
                             np.array([1.0, 0.0, 0.0]), None, 1, -1, geom)
        assert 0.3 + dist == pytest.approx(t.surfaces[0].x_range[0])


def test_walk_config_passes_the_terrain_to_the_plant(tmp_path):
    from wbc.app.cli import main
    from wbc.app.config import WalkConfig, read_config_file
    from wbc.app.walk import build_walk

    cfg = WalkConfig(terrain=parse_terrain_spec("stairs:0.1:0.3:2"))
    walk = build_walk(cfg)
    assert walk.plant.terrain == cfg.terrain.build()
    assert walk.plant.settings()["terrain"]["kind"] == "stairs"
    assert WalkConfig().terrain.build().flat
    f = tmp_path / "w.toml"
    f.write_text('[terrain]\nkind = "slope"\nangle = 5.0\n')
    assert read_config_file(f).terrain.angle == 5.0
    f.write_text('[terrain]\nkind = "slope"\nangle = 60.0\n')
    with pytest.raises(InvalidConfig, match="w.toml.*terrain.*angle"):
        read_config_file(f)
    assert main(["walk", "--terrain", "stairs:0.1", "--out",
                 str(tmp_path / "o")]) == 2


def test_pinocchio_toe_into_a_riser_is_pushed_back_not_up(talos):
    """A toe 2 mm into a 15 cm riser: the riser's wall, not the tread top.

    Taking the tread top as the surface would correct a 0.15 m
    penetration (0.2 x 0.15 m per 1 ms step: 30 m/s).
    """
    q, v = talos.reference_state()
    (x0, x1) = talos.description.sole_x
    toe = _soles(talos, q)[0].translation[0] + x1
    start = toe - 0.002
    t = TerrainConfig(kind="stairs", start=start, rise=0.15, count=2
                      ).build()
    plant = make_plant("pinocchio", talos, terrain=t)
    plant.reset(q, v)
    ctrl = StandingPd(talos, plant.model, q)
    out = plant.step(ctrl(q, v))
    # the toe corners above the floor are in the riser (the reference
    # sole rolls by 1.7 mrad: the outer corners are 0.1 mm under the
    # floor, at the riser's foot, and stand on the floor)
    p, f = out.contact_points, out.contact_forces
    wall = (p[:, 0] > start) & (p[:, 2] > 0.0)
    assert wall.sum() == 2
    assert np.all(f[wall, 0] < 0.0)  # pushed back, off the riser
    assert np.all(np.hypot(f[wall, 1], f[wall, 2]) <= 0.8 * -f[wall, 0]
                  + 1e-6)  # friction in the riser's tangent plane
    # the correction of 2 mm (0.4 mm per step), not of 0.15 m
    assert np.max(np.abs(f)) < 5000.0
    assert np.max(np.abs(out.v[:3])) < 0.05  # [m/s]


def _toe_on_a_riser(talos, ticks=20):
    """MuJoCo, the toes 2 mm into a 0.15 m riser, standing ``ticks``
    steps under the PD; (plant, riser's x, last output, q before it)."""
    q, v = talos.reference_state()
    (x0, x1) = talos.description.sole_x
    start = _soles(talos, q)[0].translation[0] + x1 - 0.002
    t = TerrainConfig(kind="stairs", start=start, rise=0.15, count=2
                      ).build()
    plant = make_plant("mujoco", talos, terrain=t)
    plant.reset(q, v)
    ctrl = StandingPd(talos, plant.model, q)
    for _ in range(ticks):
        q_before = plant.q
        out = plant.step(ctrl(plant.q, plant.v))
    return plant, start, out, q_before


def test_mujoco_toe_into_a_riser_meets_the_riser_face(talos):
    import mujoco

    plant, start, out, _ = _toe_on_a_riser(talos)
    m, d = plant.mj_model, plant.mj_data
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
             for g in d.contact.geom[:d.ncon, 0]]
    riser = np.array([n == "terrain_0" for n in names])
    assert riser.sum() >= 2 and (~riser).sum() >= 4  # riser and floor
    # the riser's contacts: normal along -x, at the riser's face
    assert d.contact.frame[:d.ncon][riser, :3] == pytest.approx(
        np.tile([-1.0, 0.0, 0.0], (riser.sum(), 1)), abs=1e-9)
    assert d.contact.pos[:d.ncon][riser, 0] == pytest.approx(start,
                                                             abs=2e-3)
    assert np.max(np.abs(out.v[:3])) < 0.05  # [m/s]


def test_mujoco_readout_on_terrain_is_mujocos_per_contact_force(talos):
    # the plant's compiled readout against MuJoCo's mj_contactForce
    # contact by contact, on a riser and the floor: the force on the foot
    # (against the normal when the foot is the contact's geom[0]), each
    # contact to the nearest slot of its foot, the slot's point weighted
    # by the contacts' own normal forces
    # (not the vertical ones: a riser's normal is horizontal), and the ZMP
    # of the slots on non-flat ground
    plant, _, out, q_before = _toe_on_a_riser(talos)
    d = plant.mj_data
    on_riser = sum(abs(d.contact[i].frame[0]) > 0.99 for i in range(d.ncon))
    assert on_riser >= 2
    forces, points = slots_per_contact(plant, q_before, flat=False)
    np.testing.assert_allclose(out.contact_forces, forces, rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(out.contact_points, points, rtol=0,
                               atol=1e-9)
    fz = forces[:, 2]
    z_bar = fz @ points[:, 2] / fz.sum()
    zmp = (fz @ points[:, :2] - (points[:, 2] - z_bar) @ forces[:, :2]
           ) / fz.sum()
    np.testing.assert_allclose(out.zmp, zmp, rtol=0, atol=1e-12)
