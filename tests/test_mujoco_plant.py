"""Physics of the MuJoCo plant (wbc.simulation.mujoco_plant), Talos and G1.

The same (q, v) must mean the same robot in both engines; the MuJoCo
plant must balance a standing robot's weight, change a free-floating
robot's momentum by the impulse applied, rest a dropped foot on the floor
and saturate torques at the description's limits.
"""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from benchmarks.standing_pd import StandingPd
from wbc.exceptions import InvalidConfig, InvalidState, SimulationDiverged
from wbc.model.robot import load_robot
from wbc.simulation.mujoco_model import SOLE_BOX_HEIGHT, StateMap, mujoco_urdf
from wbc.simulation.mujoco_plant import MujocoPlant
from wbc.simulation.plants import make_plant

G = 9.81
#: Joint PD of StandingPd per robot: (kp [N.m/rad], kd [N.m.s/rad]); G1's
#: light links need a softer PD at dt = 1 ms.
PD = {"talos_reduced": (1000.0, 40.0), "g1": (300.0, 10.0)}
#: Sinking of a loaded sole into MuJoCo's soft floor (default solref
#: (0.02 s, 1), solimp (0.9, 0.95, 1 mm)): measured 0.52-0.62 mm for
#: Talos and 0.55-0.58 mm for G1 at rest; bounded by solimp's 1 mm width.
MAX_PENETRATION = 1e-3


@pytest.fixture(scope="module", params=["talos_reduced", "g1"])
def robot(request):
    return load_robot(request.param)


@pytest.fixture(scope="module")
def plant(robot):
    return MujocoPlant(robot)


def random_state(robot, rng):
    q = robot.q_ref.copy()
    q[:3] = rng.standard_normal(3)
    rot = pin.rpy.rpyToMatrix(*rng.uniform(-1.0, 1.0, 3))
    q[3:7] = pin.Quaternion(rot).coeffs()
    q[7:] += 0.3 * rng.standard_normal(robot.nq - 7)
    return q, rng.standard_normal(robot.nv)


def test_model_matches_description(robot, plant):
    m = plant.mj_model
    assert (m.nq, m.nv, m.nu) == (robot.nq, robot.nv, robot.nv - 6)
    assert m.body_mass.sum() == pytest.approx(robot.mass, rel=1e-12)
    # one motor per actuated joint, in Pinocchio's joint order, at the
    # description's torque limits
    for j in range(2, robot.model.njoints):
        a = j - 2
        jid = m.actuator_trnid[a, 0]
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, jid) == \
            robot.model.names[j]
        np.testing.assert_allclose(m.actuator_ctrlrange[a],
                                   [-robot.tau_max[a], robot.tau_max[a]])
    np.testing.assert_allclose(
        m.dof_armature[plant.state_map.dof_of_joint],
        robot.description.actuators.armature)
    # only the two sole boxes and the floor collide
    colliding = np.flatnonzero(m.geom_contype | m.geom_conaffinity)
    names = sorted(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
                   for g in colliding)
    assert names == ["floor", "left_sole_box", "right_sole_box"]


def test_state_map_round_trips_both_ways(robot, plant):
    rng = np.random.default_rng(42)
    smap = plant.state_map
    for _ in range(5):
        q, v = random_state(robot, rng)
        qpos, qvel = smap.to_mujoco(q, v)
        q2, v2 = smap.to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q2, q, atol=1e-15)
        np.testing.assert_allclose(v2, v, atol=1e-14)
        qpos2, qvel2 = smap.to_mujoco(q2, v2)
        np.testing.assert_allclose(qpos2, qpos, atol=1e-15)
        np.testing.assert_allclose(qvel2, qvel, atol=1e-14)
    # the conventions themselves: wxyz and the world-frame linear velocity
    q, v = random_state(robot, rng)
    qpos, qvel = smap.to_mujoco(q, v)
    np.testing.assert_array_equal(qpos[3:7], [q[6], q[3], q[4], q[5]])
    rot = pin.Quaternion(q[3:7]).toRotationMatrix()
    np.testing.assert_allclose(qvel[:3], rot @ v[:3], atol=1e-14)
    # joints by name, whatever the engines' orders
    m = plant.mj_model
    for j in range(2, robot.model.njoints):
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT,
                                robot.model.names[j])
        assert qpos[m.jnt_qposadr[jid]] == q[robot.model.idx_qs[j]]
        assert qvel[m.jnt_dofadr[jid]] == v[robot.model.idx_vs[j]]


def test_joint_orders(robot, plant):
    # the case the name map exists for: MuJoCo orders Talos's torso
    # first; G1's orders happen to agree
    smap = StateMap(robot.model, plant.mj_model)
    same = np.array_equal(smap.q_pin, smap.q_mj)
    assert same == (robot.name == "g1")


@pytest.fixture(scope="module")
def urdf_plant(robot):
    """MuJoCo's own parse of the URDF's inertias too (none copied)."""
    return MujocoPlant(robot, inertias="urdf")


def test_same_state_same_kinematics(robot, urdf_plant):
    rng = np.random.default_rng(7)
    plant = urdf_plant
    m, d = plant.mj_model, plant.mj_data
    assert m.body_mass.sum() == pytest.approx(robot.mass, rel=1e-12)
    model = robot.model
    data = model.createData()
    for _ in range(3):
        q, v = random_state(robot, rng)
        qpos, qvel = plant.state_map.to_mujoco(q, v)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        com = pin.centerOfMass(model, data, q, v)
        np.testing.assert_allclose(d.subtree_com[m.jnt_bodyid[0]], com,
                                   atol=1e-9)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for k, side in enumerate(("left", "right")):
            fid = robot.sole_frame_ids[side]
            placement = model.frames[fid].placement
            b = plant._foot_bodies[k]
            body = pin.SE3(d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy())
            sole = body * placement
            np.testing.assert_allclose(sole.translation,
                                       data.oMf[fid].translation, atol=1e-9)
            np.testing.assert_allclose(sole.rotation,
                                       data.oMf[fid].rotation, atol=1e-9)
            # body-frame spatial velocity (MuJoCo: angular first)
            vel = np.zeros(6)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, b,
                                     vel, 1)
            in_sole = placement.actInv(pin.Motion(vel[3:], vel[:3]))
            frame_vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL)
            np.testing.assert_allclose(in_sole.vector, frame_vel.vector,
                                       atol=1e-9)


def test_model_errors_reach_the_mujoco_plant(robot):
    from wbc.app.campaign.trial import perturbed_robot

    heavy = perturbed_robot(robot, mass_scale=1.1, torso_com_offset=0.02)
    plant = MujocoPlant(heavy)
    m, d = plant.mj_model, plant.mj_data
    assert m.body_mass.sum() == pytest.approx(1.1 * robot.mass, rel=1e-12)
    q, v = heavy.reference_state()
    plant.reset(q, v)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    com = pin.centerOfMass(heavy.model, heavy.model.createData(), q)
    np.testing.assert_allclose(d.subtree_com[m.jnt_bodyid[0]], com,
                               atol=1e-9)
    nominal = pin.centerOfMass(robot.model, robot.model.createData(), q)
    assert np.linalg.norm(com - nominal) > 1e-3


def test_sole_boxes_bottom_is_the_sole_rectangle(robot, plant):
    q, v = robot.reference_state()
    plant.reset(q, v)
    d = plant.mj_data
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    corners = robot.description.sole_corners_in_sole
    for side in ("left", "right"):
        g = mujoco.mj_name2id(plant.mj_model, mujoco.mjtObj.mjOBJ_GEOM,
                              f"{side}_sole_box")
        rot, pos = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
        half = plant.mj_model.geom_size[g]
        assert half[2] == pytest.approx(SOLE_BOX_HEIGHT / 2)
        bottom = np.array([[sx * half[0], sy * half[1], -half[2]]
                           for sx, sy in ((-1, -1), (1, -1), (1, 1),
                                          (-1, 1))]) @ rot.T + pos
        expected = corners @ data.oMf[robot.sole_frame_ids[side]] \
            .rotation.T + data.oMf[robot.sole_frame_ids[side]].translation
        np.testing.assert_allclose(bottom, expected, atol=1e-12)


def test_standing_carries_the_weight_zmp_under_com(robot):
    mu = 0.8
    plant = MujocoPlant(robot, mu=mu)
    q0, v0 = robot.reference_state()
    plant.reset(q0, v0)
    kp, kd = PD[robot.name]
    ctrl = StandingPd(robot, plant.model, q0, kp=kp, kd=kd)
    weight = robot.mass * G
    fz, depth, cone = [], [], []
    for _ in range(1500):
        out = plant.step(ctrl(plant.q, plant.v))
        fz.append(out.contact_forces[:, 2].sum())
        f = out.contact_forces
        cone.append(np.max(np.linalg.norm(f[:, :2], axis=1) - mu * f[:, 2]))
        depth.append(-min(plant.mj_data.contact.dist[:plant.mj_data.ncon]))
    fz = np.array(fz)
    # after 0.5 s of settling the contact forces carry m g within 0.5 %
    assert np.all(np.abs(fz[500:] / weight - 1.0) < 5e-3)
    assert max(cone) <= 1e-9
    assert 0.0 < max(depth[500:]) < MAX_PENETRATION
    assert out.in_contact.all()
    assert np.max(np.abs(plant.v)) < 1e-2
    # the ZMP at rest is the CoM's ground projection (measured: 0.9 mm
    # for Talos, 0.1 mm for G1, what is left of the settling sway)
    data = plant.model.createData()
    com = pin.centerOfMass(plant.model, data, plant.q)
    np.testing.assert_allclose(out.zmp, com[:2], atol=2e-3)
    np.testing.assert_allclose(out.zmp, plant.measured_zmp())
    # the slots are the sole corners: loaded points on the floor
    assert np.abs(out.contact_points[:, 2]).max() < MAX_PENETRATION


def _momentum(model, data, q, v):
    """Linear momentum and angular momentum about the world origin."""
    h = pin.computeCentroidalMomentum(model, data, q, v)
    return np.r_[h.linear, h.angular + np.cross(data.com[0], h.linear)]


@pytest.mark.parametrize("substeps", [1, 4])
def test_push_changes_free_momentum_by_its_impulse(robot, substeps):
    # gravity off, 1 m above the floor: only the push acts from outside;
    # a joint PD (internal torques) holds the posture
    plant = MujocoPlant(robot, gravity=[0.0, 0.0, 0.0], substeps=substeps)
    q, v = robot.reference_state()
    q[2] += 1.0
    plant.reset(q, v)
    kp, kd = PD[robot.name]
    ctrl = StandingPd(robot, plant.model, q, kp=kp, kd=kd)
    model, data = plant.model, plant.model.createData()
    wrench = np.array([300.0, -200.0, 100.0, 5.0, -3.0, 2.0])
    plant.add_external_wrench(robot.description.base_frame, wrench,
                              t_start=0.01, duration=0.1)
    h0 = _momentum(model, data, plant.q, plant.v)
    impulse = np.zeros(6)
    for _ in range(150):
        plant.step(ctrl(plant.q, plant.v))
        impulse += plant.external_wrench * plant.dt
    dh = _momentum(model, data, plant.q, plant.v) - h0
    # the push's impulse, as asked (force x duration)
    np.testing.assert_allclose(impulse[:3], wrench[:3] * 0.1, rtol=1e-12)
    # momentum changes by the impulse; what is left is the semi-implicit
    # integrator's O(dt) error on a moving robot (measured at 1 ms: 4e-6
    # of the impulse for Talos, 3e-4 for G1; it shrinks with substeps)
    err = np.abs(dh - impulse) / np.linalg.norm(impulse[:3])
    assert err.max() < 1e-3 / substeps
    assert plant.mj_data.ncon == 0


#: Dropped from 2 cm: (solref time constant [s], deepest sinking at the
#: impact [m], at rest [m]). Measured: 4.5 / 0.62 mm (Talos) and 4.7 /
#: 0.64 mm (G1) with MuJoCo's default 0.02 s; 1.13 / 0.064 mm and 1.17 /
#: 0.068 mm with 0.005 s (the sinking scales with the time constant).
DROPS = [(0.02, 5e-3, MAX_PENETRATION), (0.005, 1.5e-3, 1e-4)]


@pytest.mark.parametrize("solref, max_impact, max_rest", DROPS)
def test_dropped_robot_comes_to_rest_on_the_floor(robot, solref,
                                                  max_impact, max_rest):
    plant = MujocoPlant(robot, solref=(solref, 1.0))
    q, v = robot.reference_state()
    q[2] += 0.02
    plant.reset(q, v)
    kp, kd = PD[robot.name]
    ctrl = StandingPd(robot, plant.model, q, kp=kp, kd=kd)
    d = plant.mj_data
    depth, points = [], []
    for _ in range(2000):
        plant.step(ctrl(plant.q, plant.v))
        depth.append(-min(d.contact.dist[:d.ncon], default=-0.0))
        points.append(plant.contact_points)
    # the impact sinks the soles less than the stated depth, and the
    # soles come to rest at their static sinking (the body above them
    # keeps a slow sway of the joint PD, in both plants)
    assert depth[0] == 0.0
    assert 0.0 < max(depth) < max_impact
    assert 0.0 < max(depth[-500:]) < max_rest
    last = np.ptp(np.array(points[-500:]), axis=0)  # (P, 3)
    assert last[:, 2].max() < 5e-5
    # soft friction lets a loaded sole creep under the sway (measured:
    # 0.13 mm in 0.5 s for Talos; the Pinocchio plant holds it exactly)
    assert last[:, :2].max() < 5e-4
    assert plant.in_contact.all()
    assert plant.contact_forces[:, 2].sum() == pytest.approx(
        robot.mass * G, rel=5e-3)


def test_torques_saturate_at_the_limits(robot, plant):
    plant.reset(*robot.reference_state())
    rng = np.random.default_rng(3)
    tau = 3.0 * robot.tau_max * rng.choice([-1.0, 1.0], robot.nv - 6)
    tau[0] = 0.5 * robot.tau_max[0]
    plant.step(tau)
    expected = np.clip(tau, -robot.tau_max, robot.tau_max)
    np.testing.assert_array_equal(plant.tau_applied, expected)
    # what MuJoCo applied on each joint's dof
    np.testing.assert_allclose(plant.mj_data.actuator_force, expected)
    np.testing.assert_allclose(
        plant.mj_data.qfrc_actuator[plant.state_map.dof_of_joint], expected)
    # a strided view and a list are the same torques
    wide = np.zeros((robot.nv - 6, 2))
    wide[:, 0] = tau
    plant.step(wide[:, 0])
    np.testing.assert_array_equal(plant.tau_applied, expected)
    plant.step(list(-tau))
    np.testing.assert_array_equal(plant.tau_applied, -expected)
    np.testing.assert_allclose(plant.mj_data.actuator_force, -expected)
    plant.reset(*robot.reference_state())


def test_non_finite_torques_are_refused_before_the_step(robot, plant):
    plant.reset(*robot.reference_state())
    tau = 0.1 * robot.tau_max
    plant.step(tau)
    ctrl, t = plant.mj_data.ctrl.copy(), plant.t
    bad = tau.copy()
    bad[4] = np.nan
    with pytest.raises(InvalidState, match=r"non-finite entries at \[4\]"):
        plant.step(bad)
    # nothing of the refused step reached MuJoCo or the plant
    np.testing.assert_array_equal(plant.mj_data.ctrl, ctrl)
    np.testing.assert_array_equal(plant.tau_applied, tau)
    assert plant.t == t
    plant.reset(*robot.reference_state())


def test_errors(robot, plant):
    with pytest.raises(InvalidConfig, match="Unknown frame 'nope'"):
        plant.add_external_wrench("nope", np.zeros(6), 0.0, 0.1)
    with pytest.raises(InvalidConfig, match="duration >= dt"):
        plant.add_external_wrench(robot.description.base_frame,
                                  np.zeros(3), 0.0, 1e-5)
    with pytest.raises(InvalidState, match=r"Expected tau of shape"):
        plant.step(np.zeros(3))
    with pytest.raises(InvalidConfig, match="Expected feet one of"):
        MujocoPlant(robot, feet="spheres")
    with pytest.raises(InvalidConfig, match="plant engine"):
        make_plant("bullet", robot)


def test_diverged_state_is_refused_and_kept(robot):
    plant = MujocoPlant(robot)
    plant.reset(*robot.reference_state())
    plant.add_external_wrench(robot.description.base_frame,
                              [1e300, 0.0, 0.0], 0.0, 0.1)
    q = plant.q
    with pytest.raises(SimulationDiverged, match="kept at t = 0.0000"):
        plant.step(np.zeros(robot.nv - 6))
    np.testing.assert_array_equal(plant.q, q)


def test_urdf_feet_collide_through_the_foot_geometries(robot):
    plant = MujocoPlant(robot, feet="urdf")
    m = plant.mj_model
    colliding = np.flatnonzero(m.geom_contype | m.geom_conaffinity)
    # the floor and the description's foot geometries only
    n_feet = sum(len(robot.description.soles[s].geometries)
                 for s in ("left", "right"))
    assert len(colliding) == 1 + n_feet
    assert "<visual" not in mujoco_urdf(robot, "urdf")


def test_factory_builds_both_engines(robot):
    for engine in ("pinocchio", "mujoco"):
        plant = make_plant(engine, robot, mu=0.5)
        assert plant.engine == engine
        settings = plant.settings()
        assert settings["engine"] == engine and settings["mu"] == 0.5
        assert plant.contact_points.shape == (8, 3)


@pytest.mark.slow  # loads both Romeo models (about 10 s)
def test_romeo_builds_with_box_feet_only():
    romeo = load_robot("romeo_reduced")
    plant = MujocoPlant(romeo)
    assert plant.mj_model.body_mass.sum() == pytest.approx(romeo.mass)
    with pytest.raises(InvalidConfig, match=r"romeo_reduced.*feet='urdf'"
                       r".*no COLLADA \(.dae\) meshes"):
        MujocoPlant(romeo, feet="urdf")
    with pytest.raises(InvalidConfig, match=r"romeo_full.*mass and inertia "
                       r"on every moving body"):
        MujocoPlant(load_robot("romeo_full"))


def test_joint_limits_and_dynamics_of_the_urdf(robot, plant):
    m = plant.mj_model
    dofs = plant.state_map.dof_of_joint
    # MuJoCo enforces the URDF's position limits, the same as Pinocchio's
    jnt = m.dof_jntid[dofs]
    assert m.jnt_limited[jnt].all()
    np.testing.assert_allclose(m.jnt_range[jnt, 0],
                               robot.model.lowerPositionLimit[7:])
    np.testing.assert_allclose(m.jnt_range[jnt, 1],
                               robot.model.upperPositionLimit[7:])
    # and applies the URDF's joint damping and friction (Pinocchio reads
    # them too; its plant ignores them)
    np.testing.assert_allclose(m.dof_damping[dofs], robot.model.damping[6:])
    np.testing.assert_allclose(m.dof_frictionloss[dofs],
                               robot.model.friction[6:])
    free = MujocoPlant(robot, joint_limits=False, joint_dynamics=False)
    assert not free.mj_model.jnt_limited.any()
    assert not free.mj_model.dof_damping.any()
    assert not free.mj_model.dof_frictionloss.any()
