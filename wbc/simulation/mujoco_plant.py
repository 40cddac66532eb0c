r"""Simulated robot in MuJoCo: a second plant, independent of Pinocchio's.

:class:`MujocoPlant` has the interface of
:class:`~wbc.simulation.plant.ContactPlant` (step with torques, state in
Pinocchio's convention, applied torques, contact points and forces per
foot, measured ZMP, external wrenches) but steps the robot with MuJoCo's
own dynamics, collision detection and soft-contact solver. Its model is
compiled from the robot description alone by
:func:`~wbc.simulation.mujoco_model.build_model` (the modelling choices:
feet, contact, time, rigid bodies, terrain, joints, are written there);
the conversions between the two engines' states live in
:class:`~wbc.simulation.mujoco_model.StateMap`.

MuJoCo's contacts are soft: a loaded foot sinks by a fraction of a
millimetre, so a contact counts only above
:data:`CONTACT_FORCE_THRESHOLD`. Each MuJoCo contact of a foot goes to
the nearest of the foot's slots (the sole rectangle's corners, and edge
midpoints with 8 points per foot). After each ``mj_step`` one compiled call
(:class:`~wbc.simulation._readout.MujocoReadout`, ``src/plant_readout.cpp``)
reads the contacts, the measured ZMP and the state from MuJoCo's arrays.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidConfig, SimulationDiverged
from ..model.robot import SIDES, RobotModel
from ._readout import MujocoReadout, saturate
from .mujoco_model import (
    DEFAULT_SOLREF,
    FEET,
    INERTIAS,
    body_of_joint,
    build_model,
    load_mujoco,
)
from .plant_base import (
    MIN_ZMP_NORMAL_FORCE,
    ExternalWrench,
    PlantOutput,
    PlantSettings,
    PlantState,
    check_array,
    checked_state,
    external_wrench,
    plant_model,
    sole_points,
)

#: Normal force of a contact slot above which it counts as in contact,
#: in [N] (MuJoCo's soft contacts carry tiny forces while they close).
CONTACT_FORCE_THRESHOLD = 1e-3


class MujocoPlant(PlantState):
    """Floating-base robot stepped by MuJoCo, in Pinocchio's convention.

    Args:
        robot: Loaded robot; its model is copied, never modified.
        settings: The settings both plants share (time step, friction of
            floor and feet, contact slots per foot, ground height,
            armature, gravity, terrain as static boxes; see
            :class:`~wbc.simulation.plant_base.PlantSettings`); None: the
            declared ones. MuJoCo raises a friction below its minimum
            (``mjMINMU``, 1e-5) to it.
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
        impratio: MuJoCo's ratio of frictional to normal constraint
            impedance (``opt.impratio``, >= 1). MuJoCo's soft friction
            lets a loaded foot creep under a tangential force (Talos
            standing on a 10 degree slope at ``mu`` 0.8: 2.3 mm/s at 1,
            0.24 mm/s at the default 10); a larger ratio stiffens the
            friction (see docs/engines.md, "Terrain in the plants").
        **common: Fields of
            :class:`~wbc.simulation.plant_base.PlantSettings` by name
            (``dt``, ``mu``, ``points_per_foot``, ``ground_height``,
            ``armature``, ``gravity``, ``terrain``), replacing those of
            ``settings``.

    Attributes:
        mj_model: The compiled ``mujoco.MjModel``.
        mj_data: Its ``mujoco.MjData``.
        state_map: The state conversions.

    Raises:
        InvalidConfig: Out-of-range or unknown option, or a robot MuJoCo
            cannot load (the message says why).
    """

    engine = "mujoco"

    def __init__(
        self,
        robot: RobotModel,
        settings: PlantSettings | None = None,
        *,
        feet: str = "boxes",
        inertias: str = "model",
        substeps: int = 1,
        iterations: int = 100,
        tolerance: float = 1e-10,
        solref: tuple[float, float] = DEFAULT_SOLREF,
        joint_dynamics: bool = True,
        joint_limits: bool = True,
        impratio: float = 10.0,
        **common: Any,
    ):
        self._common = PlantSettings.of(
            settings, common, self.engine,
            ("feet", "inertias", "substeps", "iterations", "tolerance",
             "solref", "joint_dynamics", "joint_limits", "impratio"))
        mujoco = load_mujoco()
        self._mj = mujoco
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
        self._n_points = 2 * self._common.points_per_foot
        self.robot = robot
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
        self.joint_dynamics = bool(joint_dynamics)
        self.joint_limits = bool(joint_limits)

        model, arm = plant_model(robot, self._common)
        self._model = model
        self._armature = arm
        self._tau_max = np.asarray(model.effortLimit[6:], dtype=float).copy()
        built = build_model(
            robot, model, self._common, feet=feet, inertias=inertias,
            substeps=substeps, iterations=iterations,
            tolerance=self.tolerance, solref=self.solref,
            joint_dynamics=self.joint_dynamics,
            joint_limits=self.joint_limits, impratio=self.impratio)
        m = built.model
        self.mj_model = m
        self.mj_data = built.data
        self.state_map = built.state_map
        self._foot_geoms = built.foot_geoms
        # per geometry: its touch point (-1: none)
        self._n_touch = len(built.touch_geoms)
        self._touch_of_geom = np.full(m.ngeom, -1)
        self._touch_of_geom[built.touch_geoms] = np.arange(self._n_touch)

        # contact slots: left foot then right foot, homes in the body
        corners = robot.description.sole_corners_in_sole
        points_per_foot = self.points_per_foot
        in_sole = sole_points(corners, points_per_foot)
        self._foot_bodies = []
        homes = []
        for side in SIDES:
            frame = model.frames[robot.sole_frame_ids[side]]
            self._foot_bodies.append(body_of_joint(
                mujoco, m, model, frame.parentJoint))
            homes.append(in_sole @ frame.placement.rotation.T
                         + frame.placement.translation)
        self._homes_in_body = np.array(homes)  # (2, n, 3)
        # per geometry: its foot (-1: floor or terrain)
        foot_of_geom = np.full(m.ngeom, -1)
        for k, geoms in enumerate(self._foot_geoms):
            foot_of_geom[geoms] = k
        # the floor plane alone: it is every contact's geom[0] (MuJoCo
        # orders a pair by geometry type, a plane first)
        others = [g for g in range(m.ngeom) if foot_of_geom[g] < 0
                  and (m.geom_contype[g] or m.geom_conaffinity[g])]
        floor_only = all(
            m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE for g in others)
        # the step's readout (contacts, ZMP, state) in one compiled call;
        # its arrays are the plant's measurements, rewritten each step
        self._readout = MujocoReadout(
            np.array(self._foot_bodies), self._homes_in_body, foot_of_geom,
            self._touch_of_geom, floor_only, self._common.terrain.flat,
            self.state_map.q_from_mj, self.state_map.v_from_mj,
            MIN_ZMP_NORMAL_FORCE, CONTACT_FORCE_THRESHOLD)
        r = self._readout
        self._forces, self._normal_forces = r.forces, r.normal_forces
        self._in_contact = r.in_contact
        self._points, self._touch_forces, self._zmp = (
            r.points, r.touch_forces, r.zmp)
        self._q, self._v = r.q, r.v
        # MuJoCo's fixed-size arrays, views kept (the per-contact ones
        # change size with the contacts: read each step)
        d = self.mj_data
        self._mj_arrays = (d.xmat, d.xpos, d.qpos, d.qvel)
        self._ctrl = d.ctrl
        # the torques of the step being taken; swapped with _tau_applied
        # once it succeeded
        self._tau_next = np.zeros(self._tau_max.shape[0])
        self._no_wrench = np.zeros(6)
        self._badqacc = self.mj_data.warning[
            mujoco.mjtWarning.mjWARN_BADQACC]
        self._pushes: list[ExternalWrench] = []
        self._wrench_applied = np.zeros(6)
        q, v = robot.reference_state()
        self.reset(q, v)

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
        """Slots whose normal force exceeds the threshold, shape (P,).

        :data:`CONTACT_FORCE_THRESHOLD`.
        """
        return self._in_contact.copy()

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
        active = [p for p in self._pushes if p.active(t, self._common.dt)]
        d.xfrc_applied[:] = 0.0
        self._wrench_applied = np.zeros(6)
        if not active:
            return
        mujoco.mj_kinematics(m, d)
        for p in active:
            frame = self._model.frames[p.frame_id]
            b = body_of_joint(mujoco, m, self._model, frame.parentJoint)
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

        :func:`~wbc.simulation.plant_base.centre_of_pressure` of the slots
        (flat terrain: :math:`\sum_i f_{z,i} p_{xy,i} / \sum_i f_{z,i}`).

        Returns:
            Shape (2,); NaN when the total normal force is below
            :data:`~wbc.simulation.plant_base.MIN_ZMP_NORMAL_FORCE` (1 N).
        """
        return self._zmp.copy()

    # ------------------------------------------------------------------
    def _read_contacts(self) -> bool:
        """Read the step: slot forces and points, the ZMP and the state.

        One compiled call on MuJoCo's arrays
        (:class:`~wbc.simulation._readout.MujocoReadout`), which writes the
        plant's measurement arrays in place. Only foot geometries collide,
        with the floor or a terrain box, and the touch spheres, with the
        walls (their forces go to ``touch_forces``, the others to the sole
        slots). MuJoCo's contact normal points from ``geom[0]`` to
        ``geom[1]``; the floor (a plane) is always ``geom[0]``, a terrain
        box is ``geom[0]`` against a box or mesh foot and ``geom[1]``
        against a sphere: the force on the foot is along the normal, or
        against it when the foot is ``geom[0]``. Each contact goes to the
        nearest home slot of its foot (horizontal distance; the home
        points from the feet's poses); a slot's force is the sum of its
        contacts' world forces, its point their normal-force-weighted
        position (the normal force: the vertical one on flat ground, else
        the contact's own). Every colliding geometry has ``condim`` 3 and
        no margin, so each contact has 3 constraint rows and the contacts'
        rows are the last ``3 ncon`` of ``efc_force`` (MuJoCo orders the
        rows equality, friction, limits, contacts), in contact order; with
        elliptic cones they hold each contact's force in its contact frame
        (normal, tangent 1, tangent 2), as ``mj_contactForce`` returns it.
        The ZMP is :func:`~wbc.simulation.plant_base.centre_of_pressure` of
        the slots, the state :meth:`StateMap.to_pinocchio
        <wbc.simulation.mujoco_model.StateMap.to_pinocchio>` of
        ``(qpos, qvel)``.

        Returns:
            False, with nothing written, when ``qpos`` or ``qvel`` holds a
            non-finite value.
        """
        d = self.mj_data
        con = d.contact
        return self._readout.read(d.ncon, d.nefc, d.efc_force, con.geom,
                                  con.frame, con.pos, *self._mj_arrays)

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
        q, v = checked_state(self._model, q, v)
        mujoco.mj_resetData(m, d)
        qpos, qvel = self.state_map.to_mujoco(q, v)
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        mujoco.mj_forward(m, d)
        self._q[:], self._v[:] = q, v
        self._step_count = 0
        self._wrench_applied = np.zeros(6)
        self._tau_applied = np.zeros(self._model.nv - 6)
        self._readout.clear(d.xmat, d.xpos)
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
        # checked, saturated at the limits and written into ctrl in one
        # compiled call; anything but a finite float64 array of the
        # torques' shape is checked (and refused) by check_array
        try:
            ok = saturate(tau, self._tau_max, self._ctrl,  # type: ignore
                          self._tau_next)
        except TypeError:
            ok = False
        if not ok:
            tau = check_array("tau", tau, self._tau_max.shape[0])
            saturate(tau, self._tau_max, self._ctrl, self._tau_next)
        if self._pushes:
            wrench = np.zeros(6)
            for _ in range(self.substeps):
                self._apply_pushes()
                wrench += self._wrench_applied
                mujoco.mj_step(m, d)
            wrench /= self.substeps
        else:
            for _ in range(self.substeps):
                mujoco.mj_step(m, d)
            wrench = self._no_wrench
        bad = self._badqacc.number
        # contacts of the last substep, at its start configuration
        if bad != self._bad_qacc or not self._read_contacts():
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
        self._wrench_applied = wrench
        self._tau_applied, self._tau_next = self._tau_next, self._tau_applied
        self._step_count += 1
        return PlantOutput(
            t=self.t, q=self._q.copy(), v=self._v.copy(),
            contact_points=self._points.copy(),
            contact_forces=self._forces.copy(),
            zmp=self._zmp.copy(), in_contact=self._in_contact.copy())
