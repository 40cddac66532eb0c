"""Every robot description is complete and its model loads."""

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import InvalidRobotDescription, UnknownRobot
from wbc.model.robot import (
    SIDES,
    find_description,
    known_robots,
    load_robot,
    measure_sole_rectangle,
    parse_description,
)


@pytest.mark.parametrize("name", known_robots())
def test_description_loads_with_free_flyer(name):
    robot = load_robot(name)
    assert robot.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert robot.q_ref.shape == (robot.model.nq,)
    assert robot.mass > 10.0
    assert np.all(robot.tau_max > 0)
    for side in SIDES:
        assert robot.model.frames[robot.sole_frame_ids[side]].name == \
            robot.description.soles[side].frame


@pytest.mark.parametrize("name", known_robots())
def test_sole_rectangle_matches_collision_mesh(name):
    robot = load_robot(name)
    d = robot.description
    for side in SIDES:
        x0, x1, y0, y1 = measure_sole_rectangle(robot, side)
        np.testing.assert_allclose([x0, x1], d.sole_x, atol=1e-3)
        np.testing.assert_allclose([y0, y1], d.sole_y, atol=1e-3)


def test_talos_facts(talos):
    assert (talos.model.nq, talos.model.nv) == (39, 38)
    assert talos.mass == pytest.approx(90.27, abs=0.01)
    q, v = talos.reference_state()
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, q)
    heights = [data.oMf[i].translation[2]
               for i in talos.sole_frame_ids.values()]
    assert min(heights) == pytest.approx(0.0, abs=1e-12)
    com = pin.centerOfMass(talos.model, data, q)
    assert com[2] == pytest.approx(0.877, abs=0.005)
    ys = sorted(data.oMf[i].translation[1]
                for i in talos.sole_frame_ids.values())
    np.testing.assert_allclose(ys, [-0.085, 0.085], atol=1e-3)


def test_locked_joints_reduce_the_model(talos):
    arms = [n for n in talos.model.names
            if n.startswith(("arm_", "gripper_"))]
    small = load_robot("talos_reduced", locked_joints=arms)
    assert small.model.nv == talos.model.nv - len(arms)
    # the legs keep their half-sitting posture
    j = small.model.getJointId("leg_left_4_joint")
    jf = talos.model.getJointId("leg_left_4_joint")
    assert small.q_ref[small.model.idx_qs[j]] == \
        talos.q_ref[talos.model.idx_qs[jf]]


def test_unknown_robot_lists_known_ones():
    with pytest.raises(UnknownRobot, match=r"expected one of \[.*talos"):
        load_robot("asimo")


def test_unknown_locked_joint():
    with pytest.raises(InvalidRobotDescription, match="unknown joint"):
        load_robot("talos_reduced", locked_joints=["elbow_of_doom"])


def test_malformed_description(tmp_path):
    bad = tmp_path / "bad.toml"
    text = find_description("talos_reduced").path.read_text()
    bad.write_text(text.replace('x = [-0.1134, 0.1003]', 'x = [0.2, 0.1]'))
    with pytest.raises(InvalidRobotDescription, match="min < max"):
        parse_description(bad)
    bad.write_text(text.replace('[soles.left]', '[soles.lft]'))
    with pytest.raises(InvalidRobotDescription,
                       match=r"\[soles.lft\]: unknown table \(did you mean "
                       r"\[soles.left\]\?\)"):
        parse_description(bad)
    bad.write_text(text.replace(
        '[soles.left]\nframe = "left_sole_link"\n'
        'collision_geometry = "leg_left_6_link_0"\n', ''))
    with pytest.raises(InvalidRobotDescription,
                       match=r"bad.toml \[soles\]: missing table "
                       r"\[soles.left\]"):
        parse_description(bad)


@pytest.mark.parametrize("name", known_robots())
def test_nominal_com_height_matches_the_model(name):
    """``[walking] com_height`` (for (19) at parse time) is the model's."""
    robot = load_robot(name)
    q, _ = robot.reference_state()
    data = robot.model.createData()
    com = pin.centerOfMass(robot.model, data, q)
    assert robot.description.walking_limits.com_height == pytest.approx(
        com[2], abs=2e-3)


def test_missing_package_names_it(tmp_path, monkeypatch):
    text = find_description("talos_reduced").path.read_text()
    (tmp_path / "ghost.toml").write_text(text.replace(
        'package = "example-robot-data"', 'package = "ghost-robot-data"'))
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
    from wbc.exceptions import RobotDataMissing
    with pytest.raises(RobotDataMissing, match="pip install ghost-robot"):
        load_robot("ghost")
