r"""Simulated robot in MuJoCo: a second plant, independent of Pinocchio's.

:class:`MujocoPlant` has the interface of
:class:`~wbc.simulation.plant.ContactPlant` (step with torques, state in
Pinocchio's convention, applied torques, contact points and forces per
foot, measured ZMP, external wrenches) but steps the robot with MuJoCo's
own dynamics, collision detection and soft-contact solver. It is built
from the robot description alone: the same example-robot-data URDF the
Pinocchio model comes from, read by ``mujoco.MjSpec`` with ``package://``
resolved, a free joint on the root body, one motor per actuated joint
(control range = the description's torque limits) and the description's
armature.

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
  fraction of a millimetre, so a contact counts only above
  :data:`CONTACT_FORCE_THRESHOLD`.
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

The conversions between the two engines' states (quaternion order, base
linear velocity frame, joint order by name) live in :class:`StateMap`.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidConfig, InvalidState, SimulationDiverged
from ..geometry import GRAVITY_VECTOR
from ..model.loading import urdf_location
from ..model.robot import SIDES, RobotModel
from ..terrain import Terrain
from .plant import (
    ExternalWrench,
    PlantOutput,
    PlantState,
    _sole_points,
    centre_of_pressure,
    check_array,
    external_wrench,
    plant_model,
)

#: Normal force of a contact slot above which it counts as in contact,
#: in [N] (MuJoCo's soft contacts carry tiny forces while they close).
CONTACT_FORCE_THRESHOLD = 1e-3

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


def _mujoco() -> Any:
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
        mujoco = _mujoco()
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
        self._quat = np.empty(4)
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
        q = np.asarray(qpos, dtype=float)[self.q_from_mj]
        v = np.asarray(qvel, dtype=float)[self.v_from_mj]
        # base linear velocity: world (MuJoCo) -> local (Pinocchio), by
        # the conjugate of the base quaternion (w, x, y, z)
        self._mujoco.mju_negQuat(self._quat, np.asarray(qpos[3:7],
                                                        dtype=float))
        self._mujoco.mju_rotVecQuat(self._lin, v[:3], self._quat)
        v[:3] = self._lin
        return q, v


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


def _body_of_joint(mujoco: Any, mj_model: Any, pin_model: pin.Model,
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


class MujocoPlant(PlantState):
    """Floating-base robot stepped by MuJoCo, in Pinocchio's convention.

    Args:
        robot: Loaded robot; its model is copied, never modified.
        dt: Plant time step (one call of :meth:`step`), in [s].
        mu: Coulomb friction coefficient of floor and feet.
        points_per_foot: Contact slots per foot: 4 (the sole rectangle's
            corners) or 8 (corners and edge midpoints). Each MuJoCo
            contact of a foot goes to the slot nearest to it.
        ground_height: Vertical offset of the whole terrain, in [m] (the
            floor plane at ``z = ground_height``).
        armature: Reflected rotor inertia added to each joint, in
            [kg m^2]: a float or shape (nv - 6,). ``None`` reads
            ``[actuators] armature`` of the robot description, 0 if absent.
        gravity: Gravity vector in the world frame, in [m/s^2].
        feet: Foot collision geometry, ``boxes`` (default) or ``urdf``.
        inertias: ``model`` (the robot model's, default) or ``urdf``
            (MuJoCo's own parse of the URDF's).
        substeps: MuJoCo steps per plant step (timestep ``dt /
            substeps``).
        iterations: Iteration budget of MuJoCo's Newton solver.
        tolerance: MuJoCo solver tolerance (relative cost decrease).
        solref: MuJoCo contact ``solref`` of floor and feet: time
            constant in [s] (at least two MuJoCo steps) and damping
            ratio.
        joint_dynamics: Keep the joint damping and friction
            (``<dynamics damping friction>``) of the URDF, which MuJoCo
            reads and the Pinocchio plant ignores (Talos: 1 N.m.s/rad and
            1 N.m on the torso and arm joints); False zeroes them.
        joint_limits: Enforce the URDF's joint position limits (MuJoCo
            does by default; the Pinocchio plant does not); False frees
            the joints, as in the Pinocchio plant.
        terrain: The ground's patches, as static boxes (default: the flat
            floor only).
        impratio: MuJoCo's ratio of frictional to normal constraint
            impedance (``opt.impratio``, >= 1). MuJoCo's soft friction
            lets a loaded foot creep under a tangential force (Talos
            standing on a 10 degree slope at ``mu`` 0.8: 2.3 mm/s at 1,
            0.24 mm/s at the default 10); a larger ratio stiffens the
            friction (see docs/engines.md, "Terrain in the plants").

    Attributes:
        mj_model: The compiled ``mujoco.MjModel``.
        mj_data: Its ``mujoco.MjData``.
        state_map: The state conversions.

    Raises:
        InvalidConfig: Out-of-range option, or a robot MuJoCo cannot load
            (the message says why).
    """

    engine = "mujoco"

    def __init__(
        self,
        robot: RobotModel,
        *,
        dt: float = 1e-3,
        mu: float = 0.8,
        points_per_foot: int = 4,
        ground_height: float = 0.0,
        armature: float | npt.ArrayLike | None = None,
        gravity: npt.ArrayLike = GRAVITY_VECTOR,
        feet: str = "boxes",
        inertias: str = "model",
        substeps: int = 1,
        iterations: int = 100,
        tolerance: float = 1e-10,
        solref: tuple[float, float] = DEFAULT_SOLREF,
        joint_dynamics: bool = True,
        joint_limits: bool = True,
        terrain: Terrain | None = None,
        impratio: float = 10.0,
    ):
        mujoco = _mujoco()
        self._mj = mujoco
        if not dt > 0:
            raise InvalidConfig(f"Expected dt > 0 in [s], got {dt}")
        if not mu > 0:
            raise InvalidConfig(f"Expected mu > 0, got {mu}")
        if points_per_foot not in (4, 8):
            raise InvalidConfig(
                f"Expected points_per_foot 4 or 8, got {points_per_foot}")
        if feet not in FEET:
            raise InvalidConfig(
                f"Expected feet one of {list(FEET)}, got {feet!r}")
        if inertias not in INERTIAS:
            raise InvalidConfig(
                f"Expected inertias one of {list(INERTIAS)}, got "
                f"{inertias!r}")
        if not (isinstance(substeps, int) and substeps >= 1):
            raise InvalidConfig(
                f"Expected substeps an integer >= 1, got {substeps!r}")
        if not (isinstance(iterations, int) and iterations >= 1):
            raise InvalidConfig(
                f"Expected iterations an integer >= 1, got {iterations!r}")
        self.robot = robot
        self.dt = float(dt)
        self.mu = float(mu)
        self.ground_height = float(ground_height)
        self.terrain = terrain if terrain is not None else Terrain()
        if not (math.isfinite(impratio) and impratio >= 1.0):
            raise InvalidConfig(
                f"Expected impratio >= 1 (finite), got {impratio!r}")
        self.impratio = float(impratio)
        self.feet = feet
        self.inertias = inertias
        self.substeps = substeps
        self.iterations = iterations
        self.tolerance = float(tolerance)
        if not (len(solref) == 2 and solref[0] >= 2 * self.dt / substeps
                and solref[1] > 0):
            raise InvalidConfig(
                f"Expected solref (time constant >= 2 MuJoCo steps = "
                f"{2 * self.dt / substeps:g} s, damping ratio > 0), got "
                f"{solref!r}")
        self.solref = (float(solref[0]), float(solref[1]))

        model, arm = plant_model(robot, armature, gravity)
        grav = np.asarray(gravity, dtype=float)
        self._model = model
        self.armature = arm
        self._tau_max = np.asarray(model.effortLimit[6:], dtype=float).copy()

        m = self._build(robot, grav)
        self.mj_model = m
        self.mj_data = mujoco.MjData(m)
        self.state_map = StateMap(model, m)
        m.dof_armature[self.state_map.dof_of_joint] = \
            np.asarray(model.armature[6:])
        if inertias == "model":
            self._set_inertias(model)
        self.joint_dynamics = bool(joint_dynamics)
        if not joint_dynamics:
            m.dof_damping[:] = 0.0
            m.dof_frictionloss[:] = 0.0
        self.joint_limits = bool(joint_limits)
        if not joint_limits:
            m.jnt_limited[:] = 0
        mujoco.mj_setConst(m, self.mj_data)

        # contact slots: left foot then right foot, homes in the body
        corners = robot.description.sole_corners_in_sole
        in_sole = _sole_points(corners, points_per_foot)
        self.points_per_foot = points_per_foot
        self.n_points = 2 * points_per_foot
        self._foot_bodies = []
        homes = []
        for side in SIDES:
            frame = model.frames[robot.sole_frame_ids[side]]
            self._foot_bodies.append(_body_of_joint(
                mujoco, m, model, frame.parentJoint))
            homes.append(in_sole @ frame.placement.rotation.T
                         + frame.placement.translation)
        self._homes_in_body = np.array(homes)  # (2, n, 3)
        self._ar3 = np.arange(3)
        self._slots = np.arange(self.n_points)
        self._foot_of_geom = np.full(m.ngeom, -1)
        for k, geoms in enumerate(self._foot_geoms):
            self._foot_of_geom[geoms] = k
        self._pushes: list[ExternalWrench] = []
        self._wrench_applied = np.zeros(6)
        q, v = robot.reference_state()
        self.reset(q, v)

    # ------------------------------------------------------------------
    def _build(self, robot: RobotModel, grav: np.ndarray) -> Any:
        """Compile the MuJoCo model: URDF, free joint, feet, motors."""
        mujoco = self._mj
        try:
            spec = mujoco.MjSpec.from_string(mujoco_urdf(robot, self.feet))
            spec.worldbody.first_body().add_freejoint(name="root_joint")
        except Exception as exc:
            raise InvalidConfig(
                f"Robot '{robot.name}': MuJoCo cannot read its URDF "
                f"({type(exc).__name__}: {exc})") from None
        opt = spec.option
        opt.timestep = self.dt / self.substeps
        opt.gravity = grav
        opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
        opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        opt.iterations = self.iterations
        opt.tolerance = self.tolerance
        opt.impratio = self.impratio
        friction = [self.mu, 0.005, 0.0001]
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 1.0], pos=[0.0, 0.0, self.ground_height],
            contype=_FLOOR_GROUP, conaffinity=_FOOT_GROUP, condim=3,
            friction=friction, solref=list(self.solref))
        for k, surface in enumerate(self.terrain.surfaces):
            solid = surface.solid()
            quat = pin.Quaternion(solid.rotation)
            spec.worldbody.add_geom(
                name=f"terrain_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                size=solid.half_extents,
                pos=solid.centre + [0.0, 0.0, self.ground_height],
                quat=[quat.w, quat.x, quat.y, quat.z],
                contype=_FLOOR_GROUP, conaffinity=_FOOT_GROUP, condim=3,
                friction=friction, solref=list(self.solref))
        # geoms without collision are visual for MuJoCo and discarded
        # (discardvisual): only the feet's and the floor remain
        foot_geom_names: list[list[str]] = [[], []]
        links = _foot_links(robot) if self.feet == "urdf" else {}
        for geom in spec.geoms:
            if geom.name == "floor" or geom.name.startswith("terrain_"):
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
                    geom.solref = list(self.solref)
                    foot_geom_names[k].append(geom.name)
        pin_model = robot.model
        if self.feet == "boxes":
            (x0, x1), (y0, y1) = robot.description.sole_x, \
                robot.description.sole_y
            half = [0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * SOLE_BOX_HEIGHT]
            centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1),
                               0.5 * SOLE_BOX_HEIGHT])
            for k, side in enumerate(SIDES):
                frame = pin_model.frames[robot.sole_frame_ids[side]]
                body = spec.body(self._joint_body_name(
                    spec, pin_model, frame.parentJoint))
                pos = frame.placement.rotation @ centre + \
                    frame.placement.translation
                quat = pin.Quaternion(frame.placement.rotation)
                name = f"{side}_sole_box"
                body.add_geom(
                    name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
                    pos=pos, quat=[quat.w, quat.x, quat.y, quat.z],
                    contype=_FOOT_GROUP, conaffinity=_FLOOR_GROUP,
                    condim=3, friction=friction, solref=list(self.solref),
                    mass=0.0, density=0.0,
                    group=3)
                foot_geom_names[k].append(name)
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
                f"with feet='{self.feet}' ({type(exc).__name__}: "
                f"{text}){why}") from None
        self._foot_geoms: list[np.ndarray] = []
        for names in foot_geom_names:
            self._foot_geoms.append(np.array([mujoco.mj_name2id(
                m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names], dtype=int))
        return m

    @staticmethod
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

    def _set_inertias(self, model: pin.Model) -> None:
        """Each Pinocchio joint's composite inertia on its MuJoCo body."""
        mujoco, m = self._mj, self.mj_model
        moved = np.zeros(m.nbody, dtype=bool)
        for j in range(1, model.njoints):
            b = _body_of_joint(mujoco, m, model, j)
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

    # ------------------------------------------------------------------
    @property
    def contact_points(self) -> np.ndarray:
        """World positions where the last contact forces acted, in [m].

        Shape (P, 3), left foot's slots first. A slot that carried force
        holds the force-weighted position of its MuJoCo contacts, an
        empty slot its home point on the sole.
        """
        return self._points.copy()

    @property
    def in_contact(self) -> np.ndarray:
        """Slots whose normal force exceeds the threshold. Shape (P,)."""
        return self._normal_forces > CONTACT_FORCE_THRESHOLD

    def settings(self) -> dict[str, Any]:
        """The engine, its version and its settings (for ``run.json``)."""
        return {
            "engine": "mujoco", "version": self._mj.__version__,
            "timestep": self.mj_model.opt.timestep,
            "substeps": self.substeps, "cone": "elliptic",
            "solver": "newton", "integrator": "implicitfast",
            "iterations": self.iterations, "tolerance": self.tolerance,
            "feet": self.feet, "inertias": self.inertias, "mu": self.mu,
            "joint_dynamics": self.joint_dynamics,
            "joint_limits": self.joint_limits,
            "joint_damping_max": float(self.mj_model.dof_damping.max()),
            "joint_friction_max": float(
                self.mj_model.dof_frictionloss.max()),
            "condim": 3, "solref": list(self.solref),
            "impratio": self.impratio,
            "points_per_foot": self.points_per_foot,
            "contact_force_threshold": CONTACT_FORCE_THRESHOLD,
            "ground_height": self.ground_height,
            "terrain": self.terrain.describe(),
        }

    def add_external_wrench(self, frame: str | int, wrench: npt.ArrayLike,
                            t_start: float, duration: float) -> None:
        """Apply a world-aligned wrench to a frame over a time window.

        The same semantics as
        :meth:`~wbc.simulation.plant.ContactPlant.add_external_wrench`:
        the wrench acts at the frame origin in every step whose start
        lies in ``[t_start, t_start + duration)``; here it enters MuJoCo
        as ``xfrc_applied`` on the frame's body, its moment moved to the
        body's centre of mass.

        Args:
            frame: Pinocchio frame name or id.
            wrench: Force [N] then moment [N.m], world-aligned, at the
                frame origin. Shape (6,) (or (3,) for a pure force).
            t_start: Start time, in [s] of plant time.
            duration: Window length, in [s], at least one step.

        Raises:
            InvalidConfig: Unknown frame, bad shape, non-finite values or
                a window shorter than a step.
        """
        self._pushes.append(external_wrench(
            self._model, frame, wrench, t_start, duration, self.dt))

    def clear_external_wrenches(self) -> None:
        """Remove every external wrench added."""
        self._pushes.clear()
        self.mj_data.xfrc_applied[:] = 0.0

    def _apply_pushes(self) -> None:
        """Set ``xfrc_applied`` for the wrenches active in this step.

        Needs the kinematics of the current state (``mj_kinematics``).
        """
        mujoco, m, d = self._mj, self.mj_model, self.mj_data
        t = self.t
        active = [p for p in self._pushes if p.active(t, self.dt)]
        d.xfrc_applied[:] = 0.0
        self._wrench_applied = np.zeros(6)
        if not active:
            return
        mujoco.mj_kinematics(m, d)
        for p in active:
            frame = self._model.frames[p.frame_id]
            b = _body_of_joint(mujoco, m, self._model, frame.parentJoint)
            rot = d.xmat[b].reshape(3, 3)
            origin = rot @ frame.placement.translation + d.xpos[b]
            force, moment = p.wrench[:3], p.wrench[3:]
            d.xfrc_applied[b, :3] += force
            d.xfrc_applied[b, 3:] += moment + np.cross(
                origin - d.xipos[b], force)
            self._wrench_applied[:3] += force
            self._wrench_applied[3:] += moment + np.cross(origin, force)

    def measured_zmp(self) -> np.ndarray:
        r"""Centre of pressure of the last step's contact forces, in [m].

        :func:`~wbc.simulation.plant.centre_of_pressure` of the slots
        (flat terrain: :math:`\sum_i f_{z,i} p_{xy,i} / \sum_i f_{z,i}`).

        Returns:
            Shape (2,); NaN when the total normal force is below
            :data:`~wbc.simulation.plant.MIN_ZMP_NORMAL_FORCE` (1 N).
        """
        return self._zmp.copy()

    def _centre_of_pressure(self) -> np.ndarray:
        return centre_of_pressure(self._points, self._forces,
                                  self.terrain.flat)

    # ------------------------------------------------------------------
    def _homes(self) -> np.ndarray:
        """World positions of the slots' home points, (P, 3).

        Needs the kinematics of the state (``d.xpos``, ``d.xmat``).
        """
        d, fb = self.mj_data, self._foot_bodies
        rot = d.xmat[fb].reshape(2, 3, 3)
        return (np.matmul(self._homes_in_body, rot.transpose(0, 2, 1))
                + d.xpos[fb][:, None, :]).reshape(self.n_points, 3)

    def _read_contacts(self) -> None:
        """Slot forces and points from MuJoCo's contacts of the step.

        Only foot geometries collide, with the floor or a terrain box.
        MuJoCo's contact normal points from ``geom[0]`` to ``geom[1]``;
        the floor (a plane) is always ``geom[0]``, a terrain box is
        ``geom[0]`` against a box or mesh foot and ``geom[1]`` against a
        sphere: the force on the foot is along the normal, or against it
        when the foot is ``geom[0]``. Each contact goes to the nearest
        home slot of its foot; a slot's force is the sum of its contacts'
        world forces, its point their normal-force-weighted position.
        """
        d = self.mj_data
        points = self._homes()
        ncon = d.ncon
        if not ncon:
            self._forces = np.zeros((self.n_points, 3))
            self._normal_forces = np.zeros(self.n_points)
            self._points = points
            return
        con = d.contact
        foot = self._foot_of_geom[con.geom[:ncon, 1]]
        # elliptic cones: efc_force holds each contact's force in its
        # contact frame (normal, tangent 1, tangent 2), as
        # mj_contactForce returns it
        f_local = d.efc_force[con.efc_address[:ncon, None] + self._ar3]
        frame = con.frame[:ncon].reshape(ncon, 3, 3)
        first = foot < 0  # the foot is geom[0]
        if first.any():
            foot = np.where(first, self._foot_of_geom[con.geom[:ncon, 0]],
                            foot)
            frame = np.where(first[:, None, None], -frame, frame)
        f = np.einsum("kij,ki->kj", frame, f_local)
        pos = con.pos[:ncon]
        n = self.points_per_foot
        home = points.reshape(2, n, 3)[foot, :, :2]
        slot = foot * n + np.argmin(
            np.sum((home - pos[:, None, :2]) ** 2, axis=2), axis=1)
        onehot = (slot[:, None] == self._slots).astype(float)  # (k, P)
        forces = onehot.T @ f
        # a slot's normal force: the vertical one on flat ground, else the
        # sum of its contacts' normal forces (a riser's is horizontal)
        normal = f[:, 2] if self.terrain.flat else f_local[:, 0]
        fn = onehot.T @ normal
        loaded = fn > 0.0
        if loaded.any():
            moments = onehot.T @ (normal[:, None] * pos)
            points[loaded] = moments[loaded] / fn[loaded, None]
        self._forces = forces
        self._normal_forces = fn
        self._points = points

    def _read_state(self) -> None:
        d = self.mj_data
        self._q, self._v = self.state_map.to_pinocchio(d.qpos, d.qvel)

    def reset(self, q: npt.ArrayLike, v: npt.ArrayLike) -> None:
        """Set the state, zero the time, forget contact forces.

        External wrenches added before are kept (their windows are in
        plant time, which restarts at 0).

        Args:
            q: Configuration (Pinocchio's), shape (nq,); the base
                quaternion is normalised.
            v: Velocity (Pinocchio's), shape (nv,).

        Raises:
            InvalidState: Wrong shape or non-finite values.
        """
        mujoco, m, d = self._mj, self.mj_model, self.mj_data
        q = check_array("q", q, self._model.nq).copy()
        v = check_array("v", v, self._model.nv).copy()
        quat_norm = np.linalg.norm(q[3:7])
        if not quat_norm > 1e-9:
            raise InvalidState(
                f"Expected a unit base quaternion q[3:7], got {q[3:7]}")
        q[3:7] /= quat_norm
        mujoco.mj_resetData(m, d)
        qpos, qvel = self.state_map.to_mujoco(q, v)
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        mujoco.mj_forward(m, d)
        self._q, self._v = q, v
        self._step_count = 0
        self._wrench_applied = np.zeros(6)
        self._tau_applied = np.zeros(self._model.nv - 6)
        self._forces = np.zeros((self.n_points, 3))
        self._normal_forces = np.zeros(self.n_points)
        self._points = self._homes()
        self._zmp = np.full(2, np.nan)
        self._bad_qacc = d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number

    def step(self, tau: npt.ArrayLike) -> PlantOutput:
        """Advance the simulation by one plant step ``dt``.

        Args:
            tau: Joint torques in Pinocchio's joint order, in [N.m].
                Shape (nv - 6,); saturated at the description's limits.

        Returns:
            State and contact measurements after the step; the contacts
            are those of the step's last MuJoCo substep.

        Raises:
            InvalidState: Wrong shape or non-finite torques.
            SimulationDiverged: MuJoCo's state became non-finite or its
                accelerations were rejected (``mjWARN_BADQACC``); the
                plant keeps the state of the start of the step.
        """
        mujoco, m, d = self._mj, self.mj_model, self.mj_data
        tau_arr = check_array("tau", tau, self._model.nv - 6)
        tau_arr = np.minimum(np.maximum(tau_arr, -self._tau_max),
                             self._tau_max)
        d.ctrl[:] = tau_arr
        wrench = np.zeros(6)
        for _ in range(self.substeps):
            if self._pushes:
                self._apply_pushes()
                wrench += self._wrench_applied
            mujoco.mj_step(m, d)
        bad = d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        if bad != self._bad_qacc or not (
                math.isfinite(d.qpos.sum()) and math.isfinite(d.qvel.sum())):
            self._bad_qacc = bad
            vmax = float(np.max(np.abs(self._v)))
            # back to the start of the step (MuJoCo may have reset it)
            d.qpos[:], d.qvel[:] = self.state_map.to_mujoco(self._q,
                                                            self._v)
            d.time = self.t
            mujoco.mj_forward(m, d)
            raise SimulationDiverged(
                f"MuJoCo state became non-finite or its accelerations "
                f"were rejected at t = {self.t + self.dt:.4f} s (max |qvel| "
                f"before the step {vmax:.3g}); the state is kept at t = "
                f"{self.t:.4f} s")
        self._wrench_applied = wrench / self.substeps
        # contacts of the last substep, at its start configuration
        self._read_contacts()
        self._zmp = self._centre_of_pressure()
        self._read_state()
        self._tau_applied = tau_arr
        self._step_count += 1
        return PlantOutput(
            t=self.t, q=self._q.copy(), v=self._v.copy(),
            contact_points=self._points.copy(),
            contact_forces=self._forces.copy(),
            zmp=self._zmp.copy(), in_contact=self.in_contact)
