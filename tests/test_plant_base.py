"""The settings both plants share: one declaration, one check, both engines.

``PlantSettings`` (wbc.simulation.plant_base) holds the defaults of the
settings the two plants share and their one check; both plants and
``make_plant`` take it, or its fields by name.
"""

import dataclasses
import math

import numpy as np
import pytest

from wbc.exceptions import InvalidConfig
from wbc.model.robot import load_robot
from wbc.simulation.plant_base import PlantSettings, TouchPoint, checked_state
from wbc.simulation.plants import ENGINES, make_plant
from wbc.terrain import parse_terrain_spec


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos_reduced")


@pytest.mark.parametrize("name,value,message", [
    ("dt", 0.0, r"Expected dt > 0 in \[s\], got 0.0"),
    ("dt", math.inf, r"Expected dt > 0 in \[s\], got inf"),
    ("mu", -0.1, r"Expected mu >= 0, got -0.1"),
    ("mu", math.nan, r"Expected mu >= 0, got nan"),
    ("points_per_foot", 5, r"Expected points_per_foot 4 or 8, got 5"),
    ("points_per_foot", True, r"Expected points_per_foot 4 or 8, got True"),
    ("ground_height", math.nan, r"Expected a finite ground_height"),
    ("gravity", (0.0, -9.81), r"Expected gravity of shape \(3,\)"),
    ("armature", "heavy", r"Expected armature a float or an array"),
    ("terrain", "stairs", r"Expected terrain a Terrain, got str"),
])
def test_both_engines_refuse_the_same_settings_alike(talos, name, value,
                                                     message):
    with pytest.raises(InvalidConfig, match=message) as direct:
        PlantSettings(**{name: value})
    assert direct.value.key == name
    for engine in ENGINES:  # the same check, before any model is built
        with pytest.raises(InvalidConfig, match=message):
            make_plant(engine, talos, **{name: value})


def test_a_wrong_armature_shape_is_refused_by_both(talos):
    for engine in ENGINES:
        with pytest.raises(InvalidConfig, match=r"armature a float or "
                           rf"shape \({talos.nv - 6},\)"):
            make_plant(engine, talos, armature=np.ones(3))


def test_frictionless_ground_is_accepted_by_both(talos):
    for engine in ENGINES:
        plant = make_plant(engine, talos, mu=0.0)
        assert plant.mu == 0.0 and plant.settings()["mu"] == 0.0


def test_settings_object_and_keywords_build_the_same_plant(talos):
    stairs = parse_terrain_spec("stairs:0.10:0.30:2").build()
    given = PlantSettings(dt=2e-3, mu=0.5, points_per_foot=8,
                          armature=0.05, terrain=stairs)
    assert PlantSettings().dt == 1e-3 and PlantSettings().terrain.flat
    for engine in ENGINES:
        a = make_plant(engine, talos, given)
        b = make_plant(engine, talos, dt=2e-3, mu=0.5, points_per_foot=8,
                       armature=0.05, terrain=stairs)
        assert a.common == b.common == given
        assert a.settings() == b.settings()
        assert (a.dt, a.mu, a.points_per_foot, a.terrain) == \
            (2e-3, 0.5, 8, stairs)
        np.testing.assert_array_equal(a.armature, np.full(talos.nv - 6,
                                                          0.05))
        assert a.contact_points.shape == (16, 3)
        # a keyword replaces the field of the settings given
        c = make_plant(engine, talos, given, mu=0.3)
        assert c.common == dataclasses.replace(given, mu=0.3)


def test_an_unknown_option_names_the_allowed_ones(talos):
    with pytest.raises(InvalidConfig, match=r"Unknown pinocchio plant "
                       r"option 'feet': expected one of \['dt', 'mu'.*"
                       r"'penetration_gain'\]"):
        make_plant("pinocchio", talos, feet="urdf")
    with pytest.raises(InvalidConfig, match=r"Unknown mujoco plant option "
                       r"'contact_margin'.*'impratio'"):
        make_plant("mujoco", talos, contact_margin=1e-3)


def test_checked_state_normalises_the_quaternion(talos):
    q, v = talos.reference_state()
    q[3:7] *= 2.0
    q2, v2 = checked_state(talos.model, q, v)
    assert np.linalg.norm(q2[3:7]) == pytest.approx(1.0, abs=1e-15)
    assert q2 is not q and v2 is not v
    q[3:7] = 0.0
    with pytest.raises(Exception, match="unit base quaternion"):
        checked_state(talos.model, q, v)


@pytest.mark.parametrize("engine", ENGINES)
def test_touch_points_are_checked_by_both(talos, engine):
    """A touch point on no frame of the model, a bad offset or radius:
    one line naming it, before any plant is built; off every wall a
    touch point carries nothing."""
    with pytest.raises(InvalidConfig, match="has no frame 'no_such_hand'"):
        make_plant(engine, talos, touch_points=(TouchPoint("no_such_hand"),))
    with pytest.raises(InvalidConfig, match="expected an offset of 3"):
        TouchPoint("gripper_right_base_link", offset=(0.0, 1.0))
    with pytest.raises(InvalidConfig, match="expected a radius > 0"):
        TouchPoint("gripper_right_base_link", radius=0.0)
    plant = make_plant(engine, talos,
                       touch_points=(TouchPoint("gripper_right_base_link"),))
    plant.step(np.zeros(talos.nv - 6))
    assert plant.touch_forces.shape == (1, 3)
    assert np.all(plant.touch_forces == 0.0)
    assert plant.contact_forces.shape == (plant.n_points, 3)
