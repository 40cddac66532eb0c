r"""The MuJoCo model of a robot: compiled from its URDF, states mapped.

:func:`build_model` compiles what the MuJoCo plant
(:class:`~wbc.simulation.mujoco_plant.MujocoPlant`) steps, from the robot
description alone: the same example-robot-data URDF the Pinocchio model
comes from, read by ``mujoco.MjSpec`` with ``package://`` resolved
(:func:`mujoco_urdf`), a free joint on the root body, one motor per
actuated joint (control range = the description's torque limits) and the
description's armature.
:class:`StateMap` converts states between the two engines (quaternion
order, base linear velocity frame, joint order by name).

Modelling choices (see docs/walking.md, "The MuJoCo plant"):

- **Feet.** ``feet="boxes"`` (default): each sole is a thin box whose
  bottom face is the description's sole rectangle, in the sole frame, on
  the body that carries the sole frame. It is the cheap, well-defined
  choice and the very rectangle the controller assumes (MuJoCo's
  box-plane collision puts one contact at each loaded bottom corner).
  ``feet="urdf"`` uses the foot collision geometries the description
  names (Talos: the foot meshes, G1: its four contact spheres). Every
  other geometry of the URDF is dropped (``discardvisual``, collisions
  removed), so only the feet touch the floor, and the feet do not touch
  each other (as in the Pinocchio plant).
- **Contact.** Elliptic friction cones (Coulomb's cone, as in the
  Pinocchio plant; ``condim`` 3: no torsional or rolling friction),
  Newton solver, up to 100 iterations, tolerance 1e-10; floor and feet
  friction ``mu``. MuJoCo's contacts are soft (default ``solref``
  (0.02 s, 1), ``solimp`` (0.9, 0.95, 1 mm)): a loaded foot sinks by a
  fraction of a millimetre.
- **Time.** One ``mj_step`` of ``dt / substeps`` (default 1 ms, the
  control period), ``implicitfast`` integrator (joint damping integrated
  implicitly).
- **Rigid bodies.** The kinematics are MuJoCo's own parse of the URDF;
  the inertias are the robot model's (``inertias="model"``, default):
  each Pinocchio joint's composite inertia is set on the MuJoCo body of
  that joint (its fixed children carry none), so a plant robot with
  model errors (a campaign's mass scale or CoM offset) is the same robot
  here. ``inertias="urdf"`` keeps MuJoCo's own URDF inertias.
- **Terrain.** The floor plane plus one static box per terrain patch
  (:meth:`~wbc.terrain.Surface.solid`: a tread or box from the floor up to
  its height, so risers are solid walls; a tilted slab under an incline),
  with the floor's friction and ``solref``; only the feet collide with
  them.
- **Joints.** Joint position limits of the URDF are enforced by MuJoCo
  (the Pinocchio plant enforces none), and the URDF's joint damping and
  friction act (``joint_dynamics``; Talos's torso and arms); torques are
  saturated at the description's limits (``ctrlrange``).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidConfig
from ..model.loading import urdf_location
from ..model.robot import SIDES, RobotModel
from . import _readout
from .plant_base import PlantSettings

#: Foot collision geometries offered.
FEET = ("boxes", "urdf")

#: Sources of the rigid-body inertias.
INERTIAS = ("model", "urdf")

#: MuJoCo's contact ``solref`` (time constant in [s], damping ratio):
#: MuJoCo's default.
DEFAULT_SOLREF = (0.02, 1.0)

#: Height of a sole box, in [m]: thin, inside the foot.
SOLE_BOX_HEIGHT = 0.01

_FOOT_GROUP, _FLOOR_GROUP = 2, 1
#: Walls and touch spheres collide only with each other (as in the
#: Pinocchio plant: feet meet the ground, touch points the walls).
_WALL_GROUP = 4


def load_mujoco() -> Any:
    """The ``mujoco`` module.

    Raises:
        InvalidConfig: It is not installed.
    """
    try:
        import mujoco
    except ImportError:  # pragma: no cover - a declared dependency
        raise InvalidConfig(
            "The MuJoCo plant needs the 'mujoco' package: pip install "
            "mujoco") from None
    return mujoco


class StateMap:
    """Conversions between Pinocchio's and MuJoCo's states of one robot.

    Pinocchio: ``q = [xyz, quat xyzw, joints]``, ``v = [linear, angular]``
    of the base in the base frame, then joints, in Pinocchio's joint order.
    MuJoCo: ``qpos = [xyz, quat wxyz, joints]``, ``qvel = [linear in the
    world frame, angular in the base frame]``, then joints in MuJoCo's
    order. Joints are matched by name.

    Args:
        pin_model: The Pinocchio model (free-flyer root).
        mj_model: The MuJoCo model (free joint on the root body).

    Raises:
        InvalidConfig: A Pinocchio joint has no MuJoCo joint of its name
            or of its size, or the sizes differ.
    """

    def __init__(self, pin_model: pin.Model, mj_model: Any):
        mujoco = load_mujoco()
        if (pin_model.nq, pin_model.nv) != (mj_model.nq, mj_model.nv):
            raise InvalidConfig(
                f"Expected MuJoCo nq, nv = {pin_model.nq}, {pin_model.nv} "
                f"(Pinocchio's), got {mj_model.nq}, {mj_model.nv}")
        if int(mj_model.jnt_type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
            raise InvalidConfig(
                "Expected MuJoCo's first joint to be the free joint of "
                f"the root body, got type {mj_model.jnt_type[0]}")
        q_pin, q_mj, v_pin, v_mj = [], [], [], []
        for j in range(2, pin_model.njoints):
            name = pin_model.names[j]
            jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT,
                                    name)
            if jid < 0:
                raise InvalidConfig(
                    f"Pinocchio joint '{name}' has no MuJoCo joint of that "
                    "name")
            if pin_model.nqs[j] != 1 or pin_model.nvs[j] != 1 or \
                    int(mj_model.jnt_type[jid]) not in (
                        int(mujoco.mjtJoint.mjJNT_HINGE),
                        int(mujoco.mjtJoint.mjJNT_SLIDE)):
                raise InvalidConfig(
                    f"Expected one-degree-of-freedom joint '{name}' in "
                    f"both engines, got nq {pin_model.nqs[j]} (Pinocchio), "
                    f"type {mj_model.jnt_type[jid]} (MuJoCo)")
            q_pin.append(pin_model.idx_qs[j])
            q_mj.append(mj_model.jnt_qposadr[jid])
            v_pin.append(pin_model.idx_vs[j])
            v_mj.append(mj_model.jnt_dofadr[jid])
        #: Pinocchio and MuJoCo indices of the joints in q / qpos.
        self.q_pin, self.q_mj = np.array(q_pin), np.array(q_mj)
        #: Pinocchio and MuJoCo indices of the joints in v / qvel.
        self.v_pin, self.v_mj = np.array(v_pin), np.array(v_mj)
        #: MuJoCo dof of each actuated joint in Pinocchio's joint order,
        #: shape (nv - 6,).
        self.dof_of_joint = self.v_mj.copy()
        self.nq, self.nv = pin_model.nq, pin_model.nv
        # q = qpos[q_from_mj] (position, quaternion x y z w, joints), and
        # qpos = q[mj_from_q]; likewise for the velocities (whose base
        # linear part is rotated besides)
        self.q_from_mj = np.r_[0, 1, 2, 4, 5, 6, 3, np.zeros(
            self.nq - 7, dtype=int)]
        self.q_from_mj[self.q_pin] = self.q_mj
        self.mj_from_q = np.argsort(self.q_from_mj)
        self.v_from_mj = np.r_[np.arange(6), np.zeros(self.nv - 6,
                                                      dtype=int)]
        self.v_from_mj[self.v_pin] = self.v_mj
        self.mj_from_v = np.argsort(self.v_from_mj)
        self._lin = np.empty(3)
        self._mujoco = mujoco

    def to_mujoco(self, q: np.ndarray, v: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo ``(qpos, qvel)`` of a Pinocchio ``(q, v)``.

        Args:
            q: Pinocchio configuration, shape (nq,).
            v: Pinocchio velocity, shape (nv,).

        Returns:
            ``qpos`` shape (nq,), ``qvel`` shape (nv,).
        """
        qpos = np.asarray(q, dtype=float)[self.mj_from_q]
        qvel = np.asarray(v, dtype=float)[self.mj_from_v]
        # base linear velocity: local (Pinocchio) -> world (MuJoCo)
        self._mujoco.mju_rotVecQuat(self._lin, qvel[:3], qpos[3:7])
        qvel[:3] = self._lin
        return qpos, qvel

    def to_pinocchio(self, qpos: np.ndarray, qvel: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio ``(q, v)`` of a MuJoCo ``(qpos, qvel)``.

        Args:
            qpos: MuJoCo configuration, shape (nq,).
            qvel: MuJoCo velocity, shape (nv,).

        Returns:
            ``q`` shape (nq,), ``v`` shape (nv,).
        """
        # the index maps, and the base's linear velocity from the world
        # frame to the base frame (by the conjugate of the base quaternion,
        # w x y z): compiled, the plant's readout of every step
        return _readout.to_pinocchio(qpos, qvel, self.q_from_mj,
                                     self.v_from_mj)


def _foot_links(robot: RobotModel) -> dict[str, set[tuple[str, int]]]:
    """URDF (link, collision index) of each foot's collision geometries.

    Pinocchio names a link's k-th collision geometry ``<link>_<k>``.
    """
    out: dict[str, set[tuple[str, int]]] = {}
    for side in SIDES:
        names = robot.description.soles[side].geometries
        if not names:
            raise InvalidConfig(
                f"Robot '{robot.name}': feet='urdf' needs the foot's "
                f"collision geometries, but [soles.{side}] names none; "
                "use feet='boxes'")
        pairs = set()
        for name in names:
            m = re.fullmatch(r"(.+)_(\d+)", name)
            if m is None:
                raise InvalidConfig(
                    f"Robot '{robot.name}': collision geometry '{name}' "
                    "is not named <link>_<index>")
            pairs.add((m.group(1), int(m.group(2))))
        out[side] = pairs
    return out


def mujoco_urdf(robot: RobotModel, feet: str = "boxes") -> str:
    """The robot's URDF prepared for ``mujoco.MjSpec.from_string``.

    Visuals are removed, and every collision geometry but the feet's
    (``feet="urdf"``) or all of them (``feet="boxes"``); ``package://``
    is resolved to the installed share folder; a ``<mujoco>`` element sets
    the compiler (visuals discarded, static bodies kept, inertias
    balanced, mesh paths kept).

    Args:
        robot: The robot (its description names the URDF).
        feet: ``boxes`` or ``urdf``.

    Returns:
        The URDF text.
    """
    desc = robot.description
    # the same file the Pinocchio model was built from (a package's URDF
    # or a description's own urdf_file), and its package:// root
    urdf, share = urdf_location(desc)
    tree = ET.parse(urdf)
    root = tree.getroot()
    keep = set().union(*_foot_links(robot).values()) \
        if feet == "urdf" else set()
    for link in root.iter("link"):
        for vis in link.findall("visual"):
            link.remove(vis)
        for k, col in enumerate(link.findall("collision")):
            if (link.get("name"), k) not in keep:
                link.remove(col)
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", discardvisual="true", fusestatic="false",
                  balanceinertia="true", strippath="false")
    text = ET.tostring(root, encoding="unicode")
    return text.replace("package://", str(share) + "/")


def body_of_joint(mujoco: Any, mj_model: Any, pin_model: pin.Model,
                   joint: int) -> int:
    """MuJoCo body moved by Pinocchio joint ``joint`` (1: the root)."""
    if joint == 1:
        return int(mj_model.jnt_bodyid[0])
    jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT,
                            pin_model.names[joint])
    return int(mj_model.jnt_bodyid[jid])


def _principal(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (3,) and orientation quaternion wxyz (4,)."""
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    quat = pin.Quaternion(axes)
    return moments, np.array([quat.w, quat.x, quat.y, quat.z])


class MujocoModel(NamedTuple):
    """A robot's compiled MuJoCo model, its data and its state map.

    Attributes:
        model: The ``mujoco.MjModel``.
        data: Its ``mujoco.MjData``.
        state_map: The state conversions between the engines.
        foot_geoms: Per foot (left, right), the ids of its colliding
            geometries.
        touch_geoms: Per touch point of the settings, its sphere's id.
    """

    model: Any
    data: Any
    state_map: StateMap
    foot_geoms: list[np.ndarray]
    touch_geoms: np.ndarray


def build_model(robot: RobotModel, model: pin.Model, common: PlantSettings,
                *, feet: str, inertias: str, substeps: int, iterations: int,
                tolerance: float, solref: tuple[float, float],
                joint_dynamics: bool, joint_limits: bool, impratio: float
                ) -> MujocoModel:
    """Compile a robot's MuJoCo model (the options checked by the plant).

    Args:
        robot: The robot (its URDF, sole frames, torque limits).
        model: The plant's Pinocchio model (armature and inertias).
        common: The plants' shared settings (time step, friction, ground
            height, gravity, terrain).
        feet: ``boxes`` or ``urdf``.
        inertias: ``model`` or ``urdf``.
        substeps: MuJoCo steps per plant step.
        iterations: Iteration budget of MuJoCo's Newton solver.
        tolerance: MuJoCo solver tolerance.
        solref: Contact ``solref`` of floor and feet.
        joint_dynamics: Keep the URDF's joint damping and friction.
        joint_limits: Enforce the URDF's joint position limits.
        impratio: MuJoCo's ``opt.impratio``.

    Raises:
        InvalidConfig: A robot MuJoCo cannot load (the message says why).
    """
    mujoco = load_mujoco()
    m, foot_geoms, touch_geoms = _compile(
        mujoco, robot, common, feet, substeps, iterations, tolerance,
        solref, impratio)
    data = mujoco.MjData(m)
    state_map = StateMap(model, m)
    m.dof_armature[state_map.dof_of_joint] = \
        np.asarray(model.armature[6:])
    if inertias == "model":
        _set_inertias(mujoco, m, model)
    if not joint_dynamics:
        m.dof_damping[:] = 0.0
        m.dof_frictionloss[:] = 0.0
    if not joint_limits:
        m.jnt_limited[:] = 0
    mujoco.mj_setConst(m, data)
    return MujocoModel(m, data, state_map, foot_geoms, touch_geoms)


def _compile(mujoco: Any, robot: RobotModel, common: PlantSettings,
             feet: str, substeps: int, iterations: int, tolerance: float,
             solref: tuple[float, float], impratio: float
             ) -> tuple[Any, list[np.ndarray], np.ndarray]:
    """Compile the MuJoCo model: URDF, free joint, feet, terrain, motors.

    The terrain's patches and walls are static boxes, each touch point a
    sphere on its body.

    Returns:
        The ``mujoco.MjModel``, each foot's geometry ids and each touch
        point's sphere id.
    """
    try:
        spec = mujoco.MjSpec.from_string(mujoco_urdf(robot, feet))
        spec.worldbody.first_body().add_freejoint(name="root_joint")
    except Exception as exc:
        raise InvalidConfig(
            f"Robot '{robot.name}': MuJoCo cannot read its URDF "
            f"({type(exc).__name__}: {exc})") from None
    opt = spec.option
    opt.timestep = common.dt / substeps
    opt.gravity = np.asarray(common.gravity)
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.iterations = iterations
    opt.tolerance = tolerance
    opt.impratio = impratio
    friction = [common.mu, 0.005, 0.0001]
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 1.0], pos=[0.0, 0.0, common.ground_height],
        contype=_FLOOR_GROUP, conaffinity=_FOOT_GROUP, condim=3,
        friction=friction, solref=list(solref))
    for k, surface in enumerate(common.terrain.surfaces):
        solid = surface.solid()
        quat = pin.Quaternion(solid.rotation)
        spec.worldbody.add_geom(
            name=f"terrain_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=solid.half_extents,
            pos=solid.centre + [0.0, 0.0, common.ground_height],
            quat=[quat.w, quat.x, quat.y, quat.z],
            contype=_FLOOR_GROUP, conaffinity=_FOOT_GROUP, condim=3,
            friction=friction, solref=list(solref))
    for k, wall in enumerate(common.terrain.walls):
        solid = wall.solid()
        quat = pin.Quaternion(wall.rotation)
        spec.worldbody.add_geom(
            name=f"wall_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=solid.half_extents,
            pos=solid.centre + [0.0, 0.0, common.ground_height],
            quat=[quat.w, quat.x, quat.y, quat.z],
            contype=_WALL_GROUP, conaffinity=_WALL_GROUP, condim=3,
            friction=friction, solref=list(solref))
    # geoms without collision are visual for MuJoCo and discarded
    # (discardvisual): only the feet's and the floor remain
    foot_geom_names: list[list[str]] = [[], []]
    links = _foot_links(robot) if feet == "urdf" else {}
    for geom in spec.geoms:
        if (geom.name == "floor" or geom.name.startswith("terrain_")
                or geom.name.startswith("wall_")):
            continue
        geom.contype, geom.conaffinity = 0, 0
        for k, side in enumerate(SIDES):
            if any(geom.parent.name == link
                   for link, _ in links.get(side, ())):
                geom.name = f"{side}_foot_{len(foot_geom_names[k])}"
                geom.contype, geom.conaffinity = _FOOT_GROUP, \
                    _FLOOR_GROUP
                geom.condim = 3
                geom.friction = friction
                geom.solref = list(solref)
                foot_geom_names[k].append(geom.name)
    pin_model = robot.model
    if feet == "boxes":
        (x0, x1), (y0, y1) = robot.description.sole_x, \
            robot.description.sole_y
        half = [0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * SOLE_BOX_HEIGHT]
        centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1),
                           0.5 * SOLE_BOX_HEIGHT])
        for k, side in enumerate(SIDES):
            frame = pin_model.frames[robot.sole_frame_ids[side]]
            body = spec.body(_joint_body_name(
                spec, pin_model, frame.parentJoint))
            pos = frame.placement.rotation @ centre + \
                frame.placement.translation
            quat = pin.Quaternion(frame.placement.rotation)
            name = f"{side}_sole_box"
            body.add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
                pos=pos, quat=[quat.w, quat.x, quat.y, quat.z],
                contype=_FOOT_GROUP, conaffinity=_FLOOR_GROUP,
                condim=3, friction=friction, solref=list(solref),
                mass=0.0, density=0.0,
                group=3)
            foot_geom_names[k].append(name)
    touch_names = []
    for k, touch in enumerate(common.touch_points):
        frame = pin_model.frames[touch.frame_id(pin_model)]
        body = spec.body(_joint_body_name(spec, pin_model,
                                          frame.parentJoint))
        name = f"touch_{k}"
        body.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[touch.radius, 0.0, 0.0],
            pos=frame.placement.act(np.array(touch.offset)),
            contype=_WALL_GROUP, conaffinity=_WALL_GROUP, condim=3,
            friction=friction, solref=list(solref), mass=0.0, density=0.0,
            group=3)
        touch_names.append(name)
    for i in range(len(spec.actuators) - 1, -1, -1):
        spec.delete(spec.actuators[i])
    for j in range(2, pin_model.njoints):
        limit = float(pin_model.effortLimit[pin_model.idx_vs[j]])
        spec.add_actuator(
            name=f"{pin_model.names[j]}_motor",
            target=pin_model.names[j],
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrllimited=True, ctrlrange=[-limit, limit])
    try:
        m = spec.compile()
    except Exception as exc:
        text = str(exc).strip().replace("\n", "; ")
        why = ""
        if ".dae" in text:
            why = (": MuJoCo reads no COLLADA (.dae) meshes; the "
                   "sole boxes (feet='boxes') need none")
        elif "mass and inertia" in text:
            why = (": MuJoCo needs mass and inertia on every moving "
                   "body (e.g. use the robot's reduced model)")
        raise InvalidConfig(
            f"Robot '{robot.name}': MuJoCo cannot compile its URDF "
            f"with feet='{feet}' ({type(exc).__name__}: "
            f"{text}){why}") from None
    foot_geoms: list[np.ndarray] = []
    for names in foot_geom_names:
        foot_geoms.append(np.array([mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names], dtype=int))
    touch_geoms = np.array([mujoco.mj_name2id(
        m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in touch_names], dtype=int)
    return m, foot_geoms, touch_geoms


def _joint_body_name(spec: Any, pin_model: pin.Model,
                     joint: int) -> str:
    """Name of the MuJoCo body moved by Pinocchio joint ``joint``."""
    if joint == 1:
        return str(spec.worldbody.first_body().name)
    name = pin_model.names[joint]
    for j in spec.joints:
        if j.name == name:
            return str(j.parent.name)
    raise InvalidConfig(f"No MuJoCo joint '{name}'")


def _set_inertias(mujoco: Any, m: Any, model: pin.Model) -> None:
    """Each Pinocchio joint's composite inertia on its MuJoCo body."""
    moved = np.zeros(m.nbody, dtype=bool)
    for j in range(1, model.njoints):
        b = body_of_joint(mujoco, m, model, j)
        moved[b] = True
        inertia = model.inertias[j]
        moments, quat = _principal(np.asarray(inertia.inertia))
        m.body_mass[b] = inertia.mass
        m.body_ipos[b] = np.asarray(inertia.lever)
        m.body_iquat[b] = quat
        m.body_inertia[b] = np.maximum(moments, 0.0)
    # fixed children of a joint's body: their inertia is in Pinocchio's
    # composite of that joint
    static = ~moved
    static[0] = False
    m.body_mass[static] = 0.0
    m.body_inertia[static] = 0.0
