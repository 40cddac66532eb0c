"""Every robot description is complete and its model loads."""

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import InvalidRobotDescription, UnknownRobot
from wbc.model.reach import recovery_reach, straight_leg_reach
from wbc.model.robot import (
    SIDES,
    find_description,
    known_robots,
    load_robot,
    measure_sole_rectangle,
    parse_description,
)


@pytest.mark.parametrize("name", known_robots())
def test_description_loads_with_free_flyer(name, loaded):
    robot = loaded(name)
    assert robot.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert robot.q_ref.shape == (robot.model.nq,)
    assert robot.mass > 10.0
    assert np.all(robot.tau_max > 0)
    for side in SIDES:
        assert robot.model.frames[robot.sole_frame_ids[side]].name == \
            robot.description.soles[side].frame


@pytest.mark.parametrize("name", known_robots())
def test_sole_rectangle_matches_collision_mesh(name, loaded):
    robot = loaded(name)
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
    # a recovery reach shorter than the plan's reach
    bad.write_text(text.replace("max_recovery_step_length = 0.55",
                                "max_recovery_step_length = 0.3"))
    with pytest.raises(InvalidRobotDescription,
                       match=r"bad.toml \[walking\] max_recovery_step_length:"
                       r" expected a recovery reach of at least "
                       r"max_step_length \(0.4 m\), got 0.3 m"):
        parse_description(bad)
    bad.write_text(text.replace("max_recovery_step_length = 0.55",
                                'max_recovery_step_length = "far"'))
    with pytest.raises(InvalidRobotDescription,
                       match=r"\[walking\] max_recovery_step_length"):
        parse_description(bad)


@pytest.mark.parametrize("name", known_robots())
def test_nominal_com_height_matches_the_model(name, loaded):
    """``[walking] com_height`` (for (19) at parse time) is the model's."""
    robot = loaded(name)
    q, _ = robot.reference_state()
    data = robot.model.createData()
    com = pin.centerOfMass(robot.model, data, q)
    assert robot.description.walking_limits.com_height == pytest.approx(
        com[2], abs=2e-3)


def test_straight_leg_reach_is_where_straight_legs_put_the_ankles(loaded):
    """The rule of wbc.model.reach against forward kinematics: Talos with
    both knees and ankles straight and the hips pitched by +-asin(r / l),
    the hips at their reference height, has its ankles at the reference
    ankle height and 2 r apart along x; with the lateral distance, the
    straight-leg reach; the declared recovery reach is 90 % of it."""
    robot = loaded("talos_reduced")
    model, q_ref = robot.model, robot.q_ref
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_ref)
    hip = {s: model.getJointId(f"leg_{s}_3_joint") for s in ("left", "right")}
    ankle = {s: model.getJointId(f"leg_{s}_5_joint")
             for s in ("left", "right")}
    h = float(data.oMi[hip["left"]].translation[2]
              - data.oMi[ankle["left"]].translation[2])
    q0 = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    length = float(np.linalg.norm(data.oMi[hip["left"]].translation
                                  - data.oMi[ankle["left"]].translation))
    theta = math.asin(math.sqrt(length ** 2 - h ** 2) / length)
    q = q0.copy()
    for side, sign in (("left", -1.0), ("right", 1.0)):  # left forward
        q[model.idx_qs[hip[side]]] = sign * theta
    pin.framesForwardKinematics(model, data, q)
    a = {s: data.oMi[ankle[s]].translation for s in ("left", "right")}
    for s in ("left", "right"):  # both ankles h below the hips
        assert float(data.oMi[hip[s]].translation[2] - a[s][2]) \
            == pytest.approx(h, abs=1e-9)
    r = 0.5 * float(a["left"][0] - a["right"][0])
    assert r == pytest.approx(math.sqrt(length ** 2 - h ** 2), abs=1e-9)
    pin.framesForwardKinematics(model, data, q_ref)
    soles = [data.oMf[i].translation for i in robot.sole_frame_ids.values()]
    w = abs(float(soles[0][1] - soles[1][1]))
    reach = straight_leg_reach(model, q_ref, robot.sole_frame_ids)
    assert reach == pytest.approx(math.hypot(2 * r, w), abs=1e-9)
    assert reach == pytest.approx(0.610, abs=1e-3)
    assert (robot.description.walking_limits.max_recovery_step_length
            == recovery_reach(reach) == 0.55)


def test_a_recovery_reach_beyond_the_legs_is_refused_at_load(
        tmp_path, monkeypatch):
    """0.7 m for Talos, whose straight legs reach 0.61 m: one error naming
    file, table and key, before anything runs."""
    text = find_description("talos_reduced").path.read_text()
    (tmp_path / "long_legs.toml").write_text(text.replace(
        "max_recovery_step_length = 0.55", "max_recovery_step_length = 0.7"))
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
    with pytest.raises(InvalidRobotDescription,
                       match=r"long_legs.toml \[walking\] "
                       r"max_recovery_step_length: expected at most the "
                       r"legs' straight-leg reach 0.610 m .*got 0.7 m"):
        load_robot("long_legs")


def test_missing_package_names_it(tmp_path, monkeypatch):
    text = find_description("talos_reduced").path.read_text()
    (tmp_path / "ghost.toml").write_text(text.replace(
        'package = "example-robot-data"', 'package = "ghost-robot-data"'))
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
    from wbc.exceptions import RobotDataMissing
    with pytest.raises(RobotDataMissing, match="pip install ghost-robot"):
        load_robot("ghost")


# ---------------------------------------------------------------------------
# Every description: per-foot rectangles, standing, a short walk


@pytest.mark.parametrize("name", known_robots())
def test_each_foot_matches_its_own_rectangle(name, loaded):
    """Each foot's rectangle as written (its URDF or defined sole frame)."""
    robot = loaded(name)
    d = robot.description
    for side in SIDES:
        sole = d.soles[side]
        own = (sole.x, sole.y) if sole.x is not None else (d.sole_x, d.sole_y)
        x0, x1, y0, y1 = measure_sole_rectangle(robot, side)
        off = d.sole_offsets[side]
        np.testing.assert_allclose([x0 + off[0], x1 + off[0]], own[0],
                                   atol=1e-3)
        np.testing.assert_allclose([y0 + off[1], y1 + off[1]], own[1],
                                   atol=1e-3)


@pytest.mark.parametrize("name", known_robots())
def test_reference_posture_stands_on_both_feet(name):
    """1 s in the plant: no fall, weight m g split evenly, within 2 %."""
    from wbc.app.config import WalkConfig
    from wbc.app.walk import build_walk
    from wbc.planning.footstep_plan import FootstepPlan
    from wbc.planning.gaits import initial_footholds

    robot = load_robot(name)
    feet = initial_footholds(robot)
    d = robot.description
    plan = FootstepPlan(feet["left"], feet["right"], [],
                        single_support=0.8, double_support=0.3,
                        initial_double_support=0.5,
                        final_double_support=0.5, sole_x=d.sole_x,
                        sole_y=d.sole_y)
    walk = build_walk(WalkConfig(robot=name, plan=plan, settle_time=0.0),
                      robot=robot)
    log, fall = walk.simulate()
    assert fall == ""
    assert log["t"][-1] == pytest.approx(1.0, abs=2e-3)
    fn = log["contact_forces"][..., 2]
    npf = fn.shape[1] // 2
    last = log["t"] > 0.5
    weight = robot.mass * 9.81
    left = fn[last, :npf].sum(axis=1) / weight
    right = fn[last, npf:].sum(axis=1) / weight
    np.testing.assert_allclose(left + right, 1.0, atol=0.02)
    np.testing.assert_allclose(left, 0.5, atol=0.02)
    np.testing.assert_allclose(right, 0.5, atol=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("name", known_robots())
def test_walks_four_steps(name):
    """4 steps straight at the robot's defaults: no fall, Talos's
    acceptance criteria, a ZMP margin of 10 mm and torques under 95 %.

    On the true state, as ``wbc robots check``: the description judged
    apart from the estimator (G1 and Romeo miss the margin and the
    torque criterion on the estimate, docs/robots.md)."""
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk

    r = run_walk(WalkConfig(robot=name, gait="straight", steps=4,
                            state="true"),
                 out_dir=None, plots=False, replay=False)
    s = r.summary
    assert not r.fell, r.fall_reason
    assert s["com_rms_error_x"] < 0.02 and s["com_rms_error_y"] < 0.02
    assert s["max_sole_slip"] < 0.005
    assert s["max_sole_tilt_deg"] < 2.0
    assert s["friction_cone_max_excess"] < 1e-6
    assert s["qp_failures"] == 0
    assert s["zmp_margin_min"] >= 0.010
    assert s["tau_over_limit_max"] <= 0.95


# ---------------------------------------------------------------------------
# The description format


def _write(tmp_path, monkeypatch, name, text):
    (tmp_path / f"{name}.toml").write_text(text)
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))


def test_sub_folder_descriptions_are_found():
    names = known_robots()
    assert {"g1", "romeo_reduced", "talos_reduced"} <= set(names)
    assert find_description("g1").path.parent.name == "g1"


def test_sole_frame_defined_in_the_description(loaded):
    g1 = loaded("g1")
    fid = g1.sole_frame_ids["left"]
    data = g1.model.createData()
    q, _ = g1.reference_state()
    pin.framesForwardKinematics(g1.model, data, q)
    parent = g1.model.getFrameId("left_ankle_roll_link")
    offset = data.oMf[parent].actInv(data.oMf[fid])
    np.testing.assert_allclose(offset.translation, [0, 0, -0.035],
                               atol=1e-12)


def test_posture_table_and_its_errors(tmp_path, monkeypatch, loaded):
    text = find_description("g1").path.read_text()
    g1 = loaded("g1")
    j = g1.model.getJointId("left_knee_joint")
    assert g1.q_ref[g1.model.idx_qs[j]] == pytest.approx(0.669)
    _write(tmp_path, monkeypatch, "bad", text.replace(
        "left_knee_joint = 0.669", "left_knee = 0.669"))
    with pytest.raises(InvalidRobotDescription,
                       match=r"bad.toml \[posture\] left_knee: expected a "
                       r"joint of the URDF, got 'left_knee'"):
        load_robot("bad")
    _write(tmp_path, monkeypatch, "bad", text.replace(
        "left_knee_joint = 0.669", 'left_knee_joint = "x"'))
    with pytest.raises(InvalidRobotDescription,
                       match=r"\[posture\] left_knee_joint: expected a "
                       r"finite number, got 'x'"):
        parse_description(tmp_path / "bad.toml")
    talos = find_description("talos_reduced").path.read_text()
    (tmp_path / "both.toml").write_text(
        talos + "\n[posture]\narm_left_1_joint = 0.1\n")
    with pytest.raises(InvalidRobotDescription,
                       match=r"\[posture\]: expected the reference posture "
                       r"from exactly one place.*got both"):
        parse_description(tmp_path / "both.toml")


def test_srdf_file_relative_to_the_description(tmp_path, monkeypatch,
                                               loaded):
    import shutil

    from wbc.model.robot import package_share_dir

    desc = find_description("talos_reduced")
    shutil.copy(package_share_dir(desc) / desc.srdf, tmp_path / "my.srdf")
    text = desc.path.read_text().replace(
        f'srdf = "{desc.srdf}"', 'srdf_file = "my.srdf"')
    _write(tmp_path, monkeypatch, "talos_copy", text)
    copy = load_robot("talos_copy")
    np.testing.assert_array_equal(copy.q_ref, loaded("talos_reduced").q_ref)


def test_massless_bodies_say_what_to_set(tmp_path, monkeypatch):
    text = find_description("romeo_full").path.read_text()
    _write(tmp_path, monkeypatch, "romeo0", text.replace(
        "armature = 0.1", "armature = 0.0"))
    with pytest.raises(InvalidRobotDescription,
                       match=r"romeo0.toml \[actuators\] armature: the plant "
                       r"cannot simulate robot 'romeo0': 24 joints move "
                       r"bodies without mass.*expected armature > 0"):
        load_robot("romeo0")


def test_missing_limits_say_what_to_set(tmp_path, monkeypatch):
    text = find_description("romeo_full").path.read_text()
    _write(tmp_path, monkeypatch, "romeo1", text.replace(
        '"?Finger*" = 1.0\n', ""))
    with pytest.raises(InvalidRobotDescription,
                       match=r"\[actuators.torque_limits\] LFinger21: "
                       r"expected a torque limit > 0 for every joint"):
        load_robot("romeo1")


def test_actuator_limits_override_the_urdf(loaded):
    romeo = loaded("romeo_full")
    j = romeo.model.getJointId("LFinger21")
    assert romeo.model.effortLimit[romeo.model.idx_vs[j]] == 1.0
    assert romeo.model.velocityLimit[romeo.model.idx_vs[j]] == 2.0
    j = romeo.model.getJointId("LHipYaw")
    assert romeo.model.effortLimit[romeo.model.idx_vs[j]] == \
        pytest.approx(9.2)


def test_primitive_geometries_are_measured(loaded):
    g1 = loaded("g1")
    np.testing.assert_allclose(measure_sole_rectangle(g1, "right"),
                               [-0.05, 0.12, -0.03, 0.03], atol=1e-9)


def test_mirror_feet_share_one_rectangle():
    d = find_description("romeo_reduced")
    assert d.soles["left"].y == (-0.0559, 0.0706)
    np.testing.assert_allclose(d.sole_y, (-0.06325, 0.06325))
    np.testing.assert_allclose(d.sole_offsets["left"], [0, 0.00735])
    np.testing.assert_allclose(d.sole_offsets["right"], [0, -0.00735])


def test_walking_defaults_reach_the_plans(loaded):
    from wbc.planning.gaits import straight_plan

    g1 = loaded("g1")
    plan = straight_plan(g1, n_steps=2)
    d = g1.description.walking_limits
    assert plan.single_support == d.single_support
    assert plan.double_support == d.double_support
    talos_plan = straight_plan(loaded("talos_reduced"), n_steps=2)
    assert (talos_plan.single_support, talos_plan.double_support) == \
        (0.8, 0.3)


@pytest.mark.parametrize("name", ["talos_reduced", "g1", "romeo_reduced"])
def test_the_leg_joints_are_those_that_move_a_sole(name, loaded):
    """A joint is a leg joint exactly when turning it moves a sole frame
    (forward kinematics, each actuated joint turned 0.1 rad alone)."""
    robot = loaded(name)
    model, data = robot.model, robot.model.createData()
    q0 = robot.q_ref.copy()

    def soles(q):
        pin.framesForwardKinematics(model, data, q)
        return np.concatenate([data.oMf[i].translation
                               for i in robot.sole_frame_ids.values()])

    base = soles(q0)
    moved = []
    for j in range(2, model.njoints):  # the actuated joints (after the base)
        q = q0.copy()
        q[model.joints[j].idx_q] += 0.1
        moved.append(np.abs(soles(q) - base).max() > 1e-6)
    legs = robot.leg_joints
    assert legs.shape == (robot.n_actuated,) == (len(robot.joint_names),)
    assert list(legs) == moved
    assert 0 < legs.sum() < robot.n_actuated
