"""``wbc robots new``: a URDF turned into a walking description, checked.

Synthetic URDFs written here (a biped of boxes, the same with massless
fingers, a quadruped and a one-legged robot of the same boxes) and the
shipped robots' URDFs, compared with their hand-written descriptions.
"""

import math
import re

import numpy as np
import pinocchio as pin
import pytest

from wbc.app.cli import main
from wbc.app.robot_new import new_robot
from wbc.exceptions import InvalidRobotDescription, NotABiped
from wbc.model.generate import COM_HEIGHT_FRACTION, analyze_urdf
from wbc.model.loading import package_share_dir
from wbc.model.reach import recovery_reach
from wbc.model.robot import check_simulable, find_description, load_robot

FOOT = (0.22, 0.10, 0.03)      # foot box size, in m
FOOT_X = 0.03                  # foot box centre ahead of the ankle, in m
FOOT_Z = -0.05                 # foot box centre below the ankle, in m


def _link(name, mass, box=None, at=(0, 0, 0)):
    if mass <= 0:
        inertial = ""
    else:
        inertial = (f'<inertial><origin xyz="{at[0]} {at[1]} {at[2]}"/>'
                    f'<mass value="{mass}"/><inertia ixx="{0.01 * mass}" '
                    f'iyy="{0.01 * mass}" izz="{0.01 * mass}" ixy="0" '
                    f'ixz="0" iyz="0"/></inertial>')
    geom = "" if box is None else (
        f'<collision><origin xyz="{at[0]} {at[1]} {at[2]}"/><geometry>'
        f'<box size="{box[0]} {box[1]} {box[2]}"/></geometry></collision>')
    return f'<link name="{name}">{inertial}{geom}</link>'


def _joint(name, parent, child, axis, xyz=(0, 0, 0), lim=(-1.0, 1.0),
           effort=200.0, velocity=10.0):
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz[0]} {xyz[1]} '
            f'{xyz[2]}"/><axis xyz="{axis}"/><limit lower="{lim[0]}" '
            f'upper="{lim[1]}" effort="{effort}" velocity="{velocity}"/>'
            f'</joint>')


def box_robot(legs=((0.0, 0.1), (0.0, -0.1)), fingers=False):
    """URDF text: a pelvis, legs of boxes at (x, y), a torso and arms."""
    parts = [_link("pelvis", 8.0, (0.2, 0.3, 0.1))]
    for i, (x, y) in enumerate(legs):
        p = f"leg{i}_"
        chain = [("hip_yaw", "0 0 1", (x, y, -0.05), (-0.5, 0.5)),
                 ("hip_roll", "1 0 0", (0, 0, 0), (-0.5, 0.5)),
                 ("hip_pitch", "0 1 0", (0, 0, 0), (-1.5, 1.5)),
                 ("knee", "0 1 0", (0, 0, -0.35), (0.0, 2.5)),
                 ("ankle_pitch", "0 1 0", (0, 0, -0.35), (-1.0, 1.0)),
                 ("ankle_roll", "1 0 0", (0, 0, 0), (-0.5, 0.5))]
        parent = "pelvis"
        for name, axis, xyz, lim in chain:
            child = p + name + "_link"
            if name == "hip_pitch":
                link = _link(child, 3.0, (0.06, 0.06, 0.3), (0, 0, -0.175))
            elif name == "knee":
                link = _link(child, 2.0, (0.05, 0.05, 0.3), (0, 0, -0.175))
            elif name == "ankle_roll":
                link = _link(child, 1.0, FOOT, (FOOT_X, 0, FOOT_Z))
            else:
                link = _link(child, 0.5)
            parts += [link, _joint(p + name, parent, child, axis, xyz, lim)]
            parent = child
    parts += [_link("torso", 10.0, (0.2, 0.3, 0.4), (0, 0, 0.2)),
              _joint("waist", "pelvis", "torso", "0 0 1", (0, 0, 0.05))]
    for side, y in (("l", 0.2), ("r", -0.2)):
        arm = f"{side}_arm"
        parts += [_link(arm, 1.5, (0.05, 0.05, 0.4), (0, 0, -0.2)),
                  _joint(f"{side}_shoulder", "torso", arm, "0 1 0",
                         (0, y, 0.35), (-2.0, 2.0))]
        if fingers:
            parts += [_link(f"{side}_finger", 0.0),
                      _joint(f"{side}_finger_joint", arm, f"{side}_finger",
                             "0 1 0", (0, 0, -0.4), (0.0, 1.0), effort=0.0,
                             velocity=0.0)]
    return '<robot name="boxbot">' + "".join(parts) + "</robot>"


@pytest.fixture
def urdf(tmp_path):
    """Write a box robot's URDF; returns its path."""
    def write(name="boxbot", **kw):
        path = tmp_path / f"{name}.urdf"
        path.write_text(box_robot(**kw))
        return path
    return write


def test_box_biped_legs_feet_soles_and_frames(urdf):
    """The legs, the feet, a new sole frame at the foot box's bottom and
    the rectangle of the box's footprint."""
    path = urdf()
    a = analyze_urdf(path, path.parent)
    assert a.base_frame == "pelvis"
    assert a.torso_frame == "torso"
    assert a.feet["left"].joint == "leg0_ankle_roll"  # y > 0
    assert a.feet["right"].joint == "leg1_ankle_roll"
    assert a.feet["left"].leg == [f"leg0_{n}" for n in (
        "hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch",
        "ankle_roll")]
    assert a.knees == {"left": "leg0_knee", "right": "leg1_knee"}
    for side in ("left", "right"):
        foot = a.feet[side]
        assert not foot.sole_existing
        assert foot.sole_frame == f"{side}_sole"
        np.testing.assert_allclose(foot.translation,
                                   (0, 0, FOOT_Z - FOOT[2] / 2), atol=1e-9)
        np.testing.assert_allclose(foot.rectangle, (
            FOOT_X - FOOT[0] / 2, FOOT_X + FOOT[0] / 2, -FOOT[1] / 2,
            FOOT[1] / 2), atol=1e-9)
    assert a.findings == []
    # leg length: hip joint above the sole with straight legs
    assert a.leg_length == pytest.approx(0.05 + 0.35 + 0.35 + 0.065 - 0.05)


def test_box_biped_standing_posture_is_flat_level_and_over_the_support(
        urdf, tmp_path, monkeypatch):
    """The written description loads and its posture stands: both soles
    on z = 0 and level, the COM over the middle of the two rectangles at
    the stated fraction of its straight-leg height, the knees bent within
    their limits (checked on the loaded model, not the solver's)."""
    made = new_robot(urdf(), name="boxbot", out_dir=tmp_path / "robots")
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path / "robots"))
    robot = load_robot("boxbot")
    assert robot.description.urdf_file
    q, _ = robot.reference_state()
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    centres = []
    for side in ("left", "right"):
        oMs = data.oMf[robot.sole_frame_ids[side]]
        assert oMs.translation[2] == pytest.approx(0.0, abs=1e-4)
        np.testing.assert_allclose(oMs.rotation, np.eye(3), atol=1e-4)
        centres.append(oMs * robot.description.sole_center_in_sole)
    com = pin.centerOfMass(model, data, q)
    np.testing.assert_allclose(com[:2], np.mean(centres, axis=0)[:2],
                               atol=1e-4)
    a = made.analysis
    assert com[2] == pytest.approx(
        COM_HEIGHT_FRACTION * a.straight_com_height, abs=1e-4)
    assert robot.description.walking_limits.com_height == pytest.approx(
        com[2], abs=1e-3)
    knee = q[model.idx_qs[model.getJointId("leg0_knee")]]
    assert 0.1 < knee < 2.5
    assert np.all(q[7:] >= model.lowerPositionLimit[7:])
    assert np.all(q[7:] <= model.upperPositionLimit[7:])


def test_walking_defaults_and_gains_follow_their_rules(urdf, tmp_path):
    """Step length 0.25 L, swing 2.5 / omega, gamma above 1.5 gamma_min
    of (19), each written with the rule in the comment."""
    made = new_robot(urdf(), out_dir=tmp_path)
    a, w = made.analysis, made.defaults
    omega = math.sqrt(9.81 / a.com_height)
    assert w.omega == pytest.approx(omega, rel=1e-3)
    assert w.step_length == pytest.approx(round(0.25 * a.leg_length, 2))
    assert abs(w.single_support - 2.5 / omega) <= 0.025 + 1e-9
    gamma, zeta, alpha, gmin = made.gains
    assert gmin == pytest.approx(omega / math.sqrt(3 * zeta ** 2 - 1),
                                 rel=1e-3)
    assert gamma >= 1.5 * gmin
    text = made.path.read_text()
    assert re.search(r"step_length = [0-9.]+    # 0\.25 L", text)
    assert re.search(r"single_support = [0-9.]+    # 2\.5 / omega", text)
    assert "gamma_min of (19)" in text
    assert re.search(r"max_recovery_step_length = [0-9.]+    # 90 % of the "
                     r"straight-leg reach", text)
    desc = find_description_at(made.path)
    assert desc.walking_limits.single_support == w.single_support
    assert desc.walking_limits.max_recovery_step_length == max(
        w.max_step_length, recovery_reach(w.straight_leg_reach))
    assert recovery_reach(w.straight_leg_reach) == round(
        0.9 * w.straight_leg_reach, 2)


def find_description_at(path):
    """Parse a written description."""
    from wbc.model.description import parse_description
    return parse_description(path)


def test_model_checks_set_armature_and_missing_limits(urdf, tmp_path,
                                                      monkeypatch):
    """Massless fingers with no torque or velocity limit: found, limits
    and armature written, and the plant's check then accepts the model
    (a positive-definite mass matrix)."""
    made = new_robot(urdf(fingers=True), name="fingers", out_dir=tmp_path)
    kinds = {f.kind: f.joints for f in made.analysis.findings}
    assert kinds["massless"] == ("l_finger_joint", "r_finger_joint")
    assert kinds["torque_limit"] == ("l_finger_joint", "r_finger_joint")
    assert kinds["velocity_limit"] == ("l_finger_joint", "r_finger_joint")
    assert made.analysis.torque_limits == {"l_finger_joint": 200.0,
                                           "r_finger_joint": 200.0}
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
    robot = load_robot("fingers")  # check_simulable passes
    arm = robot.description.actuators.armature
    assert arm == made.analysis.armature > 0
    M = pin.crba(robot.model, robot.model.createData(), robot.q_ref)
    np.linalg.cholesky(M + arm * np.diag([0.0] * 6 + [1.0] * (robot.nv - 6)))
    with pytest.raises(InvalidRobotDescription, match="without mass"):
        check_simulable(robot, armature=0.0)  # the finding was real
    assert robot.tau_max.min() > 0 and robot.velocity_max.min() > 0


@pytest.mark.parametrize("legs, found", [
    (((0.2, 0.1), (0.2, -0.1), (-0.2, 0.1), (-0.2, -0.1)),
     "found 4 (leg0_ankle_roll, leg1_ankle_roll, leg2_ankle_roll, "
     "leg3_ankle_roll)"),
    (((0.0, 0.0),), "found 1 (leg0_ankle_roll)"),
])
def test_not_a_biped_is_one_clear_error(urdf, legs, found):
    """Four legs or one: NotABiped, saying what was found."""
    path = urdf(legs=legs)
    with pytest.raises(NotABiped, match=re.escape(
            "not a biped: expected 2 feet (joints whose collision geometry "
            "reaches the lowest 1 cm of the robot at its neutral "
            "configuration, at least 3 joints below the base), " + found)):
        analyze_urdf(path, path.parent)


def test_cli_new_writes_or_refuses(urdf, tmp_path, capsys):
    """``wbc robots new``: exit 0 and the file; a quadruped: exit 2 and
    one error line, nothing written."""
    out = tmp_path / "out"
    assert main(["robots", "new", str(urdf()), "--out", str(out),
                 "--name", "boxbot", "--no-check"]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out / 'boxbot.toml'}" in text
    assert (out / "boxbot.toml").is_file()
    quad = urdf("quad", legs=((0.2, 0.1), (0.2, -0.1), (-0.2, 0.1),
                               (-0.2, -0.1)))
    assert main(["robots", "new", str(quad), "--out", str(tmp_path / "q")]
                ) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wbc: error: not a "
                                                   "biped: expected 2 feet")
    assert not (tmp_path / "q").exists()


def _shipped(name):
    desc = find_description(name)
    share = package_share_dir(desc)
    srdf = share / desc.srdf if desc.srdf else None
    return desc, share / desc.urdf, srdf


@pytest.mark.parametrize("name", ["talos_reduced", "g1", "romeo_reduced"])
def test_shipped_robots_regenerated_match_their_descriptions(name,
                                                             tmp_path):
    """From the URDF alone (and the SRDF's arms): the same frames, sole
    rectangles within 2 mm, the posture's COM height within 2 cm of the
    hand-written descriptions."""
    desc, urdf, srdf = _shipped(name)
    made = new_robot(urdf, srdf, name="gen", out_dir=tmp_path)
    a = made.analysis
    assert a.base_frame == desc.base_frame
    assert a.torso_frame == desc.torso_frame
    for side in ("left", "right"):
        hand = desc.soles[side]
        if not hand.parent:
            assert a.feet[side].sole_frame == hand.frame
        else:
            np.testing.assert_allclose(a.feet[side].translation,
                                       hand.translation, atol=2e-3)
        x = hand.x or desc.raw["sole_rectangle"]["x"]
        y = hand.y or desc.raw["sole_rectangle"]["y"]
        np.testing.assert_allclose(a.feet[side].rectangle, [*x, *y],
                                   atol=2e-3)
    assert a.com_height == pytest.approx(desc.walking_limits.com_height,
                                         abs=0.02)
    if desc.walking_limits.max_recovery_step_length is not None:  # Talos
        assert made.defaults.max_recovery_step_length == pytest.approx(
            desc.walking_limits.max_recovery_step_length, abs=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["talos_reduced", "g1"])
def test_generated_descriptions_stand_and_walk(name, tmp_path, monkeypatch):
    """The generated Talos and G1, with no hand edit, stand 2 s and walk
    4 steps on the contact plant meeting the acceptance criteria."""
    from wbc.app.robot_check import check_robot

    desc, urdf, srdf = _shipped(name)
    new_robot(urdf, srdf, name=f"gen_{name}", out_dir=tmp_path)
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
    result = check_robot(f"gen_{name}")
    assert not result.stand.fell and not result.walk.fell
    assert result.missed == {"stand": [], "walk": []}, result.advice
    assert result.walk.summary["zmp_margin_min"] >= 0.01


def test_ladder_keeps_its_fastest_gait_in_the_description(urdf, tmp_path):
    """``--walk`` writes the rung it kept into ``[walking]``; the file
    still parses, with those values."""
    from wbc.app.robot_check import Rung, fastest, keep_gait

    made = new_robot(urdf(), out_dir=tmp_path)
    rungs = [Rung(0.2, 0.6, 0.25, True, []), Rung(0.25, 0.6, 0.25, True, []),
             Rung(0.3, 0.6, 0.25, False, ["ZMP margin >= 10 mm"])]
    best = fastest(rungs)
    assert best is rungs[1]
    keep_gait(made.path, best)
    w = find_description_at(made.path).walking_limits
    assert (w.step_length, w.single_support, w.double_support) == (
        0.25, 0.6, 0.25)


def test_advice_for_a_leg_at_its_torque_limit_and_a_small_margin():
    """A leg joint over 95 % and a 5 mm margin: a slower swing first,
    then shorter steps."""
    from wbc.app.robot_check import CheckResult, advice
    from wbc.app.walk import WalkResult

    ok = WalkResult(fell=False, fall_reason="", summary={}, log={})
    walk = WalkResult(fell=False, fall_reason="", log={}, summary={
        "tau_over_limit_max": 0.99, "zmp_margin_min": 0.005})
    result = CheckResult(
        name="x", stand=ok, walk=walk, peak_joint="knee",
        missed={"stand": [], "walk": ["torque <= 95 % of limit",
                                      "ZMP margin >= 10 mm"]},
        timing=(0.2, 0.7, 0.3))
    lines = advice(result, {"knee"})
    assert lines[0].startswith("knee peaks at 99% of its torque limit: "
                               "slow the swing first ([walking] "
                               "single_support = 0.9)")
    assert lines[1].startswith("ZMP margin 5.0 mm: shorten the steps first "
                               "(step_length = 0.14)")
    arm = advice(CheckResult(
        name="x", stand=ok, walk=walk, peak_joint="wrist",
        missed={"stand": [], "walk": ["torque <= 95 % of limit"]},
        timing=(0.2, 0.7, 0.3)), {"knee"})
    assert "w_posture = 10" in arm[0]


def test_cli_check_of_an_unknown_robot_is_one_error(capsys):
    """``wbc robots check`` of a name with no description: exit 2."""
    assert main(["robots", "check", "no_such_robot"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("wbc: error: Unknown robot 'no_such_robot'")


def test_romeo_full_fingers_are_found_and_made_simulable(tmp_path,
                                                         monkeypatch):
    """Romeo's full URDF: 24 massless finger joints without limits and
    22 mimic joints found; the written armature and limits make the
    model one the plant accepts."""
    desc, urdf, srdf = _shipped("romeo_full")
    made = new_robot(urdf, srdf, name="gen_full", out_dir=tmp_path)
    kinds = {f.kind: f.joints for f in made.analysis.findings}
    assert len(kinds["massless"]) == 24
    assert set(kinds["torque_limit"]) == set(kinds["massless"])
    assert set(kinds["velocity_limit"]) == set(kinds["massless"])
    assert len(kinds["mimic"]) == 22
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(tmp_path))
    robot = load_robot("gen_full")
    assert robot.tau_max.min() > 0 and robot.velocity_max.min() > 0
    with pytest.raises(InvalidRobotDescription, match="without mass"):
        check_simulable(robot, armature=0.0)


@pytest.mark.slow
def test_generated_box_biped_stands_and_walks(urdf, tmp_path, monkeypatch):
    """The biped of boxes, from its URDF file alone (``urdf_file``),
    stands and walks 4 steps meeting the acceptance criteria."""
    from wbc.app.robot_check import check_robot

    path = urdf()
    new_robot(path, name="boxbot", out_dir=path.parent)
    monkeypatch.setenv("WBC_ROBOTS_PATH", str(path.parent))
    result = check_robot("boxbot")
    assert result.missed == {"stand": [], "walk": []}, result.advice
