r"""Simulated robot: Pinocchio 4 forward dynamics with frictional contacts.

:class:`ContactPlant` steps a floating-base robot on a
:class:`~wbc.terrain.Terrain` (default: the flat floor), raised by
``ground_height``. Each sole touches the ground through point contacts at
the corners of its rectangle (optionally also the edge midpoints). Each
point meets the terrain's solid under it
(:meth:`~wbc.terrain.Terrain.contact`): its gap is measured along that
surface's normal, its normal force acts along the normal and its friction
in the tangent plane (the cone about the normal); a point that has just
crossed a riser meets the riser's wall instead. The contacts are
unilateral and frictional (Coulomb cone of coefficient ``mu``) and are
solved as a nonlinear complementarity problem by Pinocchio's
``ADMMConstraintSolver`` (``solve_ncp``: De Saxce correction, so sliding
contacts obey maximal dissipation). One step of length ``dt`` is:

1. free velocity :math:`v_f = v + dt\, M^{-1} (S^T \tau - b(q, v))`;
2. points whose gap, predicted one step ahead, is below a margin enter the
   solver; the others carry exactly 0 N;
3. the solver finds impulses :math:`\lambda` in the friction cones with
   contact velocities :math:`G \lambda + J v_f + \phi / dt` complementary
   to them (:math:`J` the points' velocity Jacobian in their contact
   frames ``[t1, t2, n]``, :math:`G = J M^{-1} J^T` dense, :math:`\phi`
   the normal gap, scaled by ``penetration_gain`` when negative), so a
   point may close its gap but not cross the ground;
4. :math:`v^+ = v_f + M^{-1} J^T \lambda`, :math:`q^+ = q \oplus v^+ dt`
   (semi-implicit Euler).

Only the soles collide with the ground: other bodies go through it (and
the terrain's patches). The touch points of the settings (a hand) are
point contacts of the same kind against the terrain's walls
(:meth:`~wbc.terrain.Terrain.wall_contact`), solved with the soles'
points in one problem; their forces are :attr:`touch_forces`. Contact
forces, points and the measured ZMP are world-frame.
Joint position and velocity limits are not enforced (a robot that
collapses folds through its joint stops); torques are saturated at the
URDF's ``effortLimit``.

The plant keeps its own Pinocchio model (with the armature added) and data,
created once; the constraint models, datas, solver and result of each set
of active points are built on first use and reused.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidConfig, SimulationDiverged
from ..model.robot import SIDES, RobotModel
from ..terrain import contact_frames
from .plant_base import (
    ExternalWrench,
    PlantOutput,
    PlantSettings,
    PlantState,
    centre_of_pressure,
    check_array,
    checked_state,
    external_wrench,
    plant_model,
    sole_points,
)


class _ActiveSet:
    """Solver objects for one subset of the contact points, kept alive."""

    def __init__(self, plant: ContactPlant, index: np.ndarray):
        self.index = index
        self.rows = (3 * index[:, None] + np.arange(3)).ravel()
        self.models = pin.StdVec_ConstraintModel()
        self.datas = pin.StdVec_ConstraintData()
        for i in index:
            self.models.append(plant._constraint_models[i])
        for cm in self.models:
            self.datas.append(cm.createData())
        self.solver = pin.ADMMConstraintSolver()
        self.result = pin.ADMMSolverResult()


class ContactPlant(PlantState):
    """Floating-base robot with frictional unilateral sole contacts.

    Args:
        robot: Loaded robot; its model is copied, never modified.
        settings: The settings both plants share (time step, friction,
            points per foot, ground height, armature, gravity, terrain;
            see :class:`~wbc.simulation.plant_base.PlantSettings`); None:
            the declared ones.
        contact_margin: A point enters the contact solver when its gap,
            predicted one step ahead at its current velocity, is below this
            margin, in [m].
        penetration_gain: Fraction of a penetration corrected per step
            (Baumgarte position term, in [0, 1]); positive gaps are always
            used in full.
        max_admm_iterations: Iteration budget of the ADMM solver.
        admm_tolerance: Absolute and relative feasibility and
            complementarity tolerance of the ADMM solver (impulses in
            [N.s], velocities in [m/s]).
        **common: Fields of
            :class:`~wbc.simulation.plant_base.PlantSettings` by name
            (``dt``, ``mu``, ``points_per_foot``, ``ground_height``,
            ``armature``, ``gravity``, ``terrain``), replacing those of
            ``settings``.

    Attributes:
        admm_iterations: ADMM iterations of the last step (0 without
            contact).
        admm_converged: Whether the last step's ADMM solve met its
            tolerances (otherwise its last iterate, inside the cones, is
            used).
        unconverged_steps: Steps since the last reset whose ADMM solve did
            not converge.

    Raises:
        InvalidConfig: Out-of-range or unknown option.
    """

    #: Engine name (see :func:`wbc.simulation.plants.make_plant`).
    engine = "pinocchio"

    def __init__(
        self,
        robot: RobotModel,
        settings: PlantSettings | None = None,
        *,
        contact_margin: float = 2e-3,
        penetration_gain: float = 0.2,
        max_admm_iterations: int = 100,
        admm_tolerance: float = 1e-8,
        **common: Any,
    ):
        self._common = PlantSettings.of(
            settings, common, self.engine,
            ("contact_margin", "penetration_gain", "max_admm_iterations",
             "admm_tolerance"))
        if not 0 <= penetration_gain <= 1:
            raise InvalidConfig(
                f"Expected penetration_gain in [0, 1], got "
                f"{penetration_gain}")
        if not contact_margin >= 0:
            raise InvalidConfig(
                f"Expected contact_margin >= 0 in [m], got {contact_margin}")
        if not max_admm_iterations >= 1:
            raise InvalidConfig(
                f"Expected max_admm_iterations >= 1, got "
                f"{max_admm_iterations}")
        self._n_points = 2 * self._common.points_per_foot
        self.robot = robot
        self.contact_margin = float(contact_margin)
        self.penetration_gain = float(penetration_gain)

        model, arm = plant_model(robot, self._common)
        self._model = model
        self._data = model.createData()
        self._armature = arm
        self._tau_max = np.asarray(model.effortLimit[6:], dtype=float).copy()
        self._upper = np.triu(np.ones((model.nv, model.nv), dtype=bool))

        # Contact points: left foot then right foot, in their joint frames.
        corners = robot.description.sole_corners_in_sole
        points_per_foot = self.points_per_foot
        in_sole = sole_points(corners, points_per_foot)
        self._joint_ids: list[int] = []
        self._points_in_joint: list[np.ndarray] = []
        self._point_maps: list[np.ndarray] = []
        self._constraint_models = []
        ground = pin.SE3(np.eye(3),
                         np.array([0.0, 0.0, self.ground_height]))
        touch = self._common.touch_points
        blocks = [(robot.sole_frame_ids[side], in_sole) for side in SIDES]
        blocks += [(t.frame_id(model), np.array([t.offset])) for t in touch]
        for fid, local in blocks:
            frame = model.frames[fid]
            self._joint_ids.append(frame.parentJoint)
            pts = local @ frame.placement.rotation.T + \
                frame.placement.translation
            self._points_in_joint.append(pts)
            maps = np.zeros((len(pts), 3, 6))
            for i, p in enumerate(pts):
                maps[i, :, :3] = np.eye(3)
                maps[i, :, 3:] = -pin.skew(p)
            self._point_maps.append(maps.reshape(-1, 6))
            for p in pts:
                cm = pin.PointContactConstraintModel(
                    model, 0, ground, frame.parentJoint,
                    pin.SE3(np.eye(3), p))
                cm.setFriction(self.mu)
                self._constraint_models.append(pin.ConstraintModel(cm))
        # the points' rows: the soles' (P), then the touch points' (K)
        self._n_touch = len(touch)
        self._n_all = self._n_points + self._n_touch
        starts = np.cumsum([0] + [len(b[1]) for b in blocks])
        self._blocks = [(int(a), int(b)) for a, b in zip(starts[:-1],
                                                         starts[1:])]

        s = pin.ADMMSolverSettings()
        s.max_iterations = int(max_admm_iterations)
        s.absolute_feasibility_tol = admm_tolerance
        s.relative_feasibility_tol = admm_tolerance
        s.absolute_complementarity_tol = admm_tolerance
        s.relative_complementarity_tol = admm_tolerance
        s.admm_update_rule = pin.ADMMUpdateRule.SPECTRAL
        # Lanczos estimate of G's spectrum for the initial rho: a few
        # vectors suffice (the default, the full problem size, costs about
        # 100 us on 8 points per foot for the same iterations)
        s.lanczos_size = 8
        s.solve_ncp = True
        self._settings = s
        self._active_sets: dict[bytes, _ActiveSet] = {}
        self._pushes: list[ExternalWrench] = []
        self._wrench_applied = np.zeros(6)
        q, v = robot.reference_state()
        self.reset(q, v)

    # ------------------------------------------------------------------
    @property
    def contact_points(self) -> np.ndarray:
        """World positions where the last contact forces acted, in [m].

        Shape (P, 3) with ``P = 2 * points_per_foot``, left foot first;
        after :meth:`reset`, the points at the reset configuration.
        """
        return self._points_applied.copy()

    @property
    def in_contact(self) -> np.ndarray:
        """Points with a positive normal force in the last step. (P,)."""
        return self._normal_forces > 0.0

    def settings(self) -> dict[str, Any]:
        """The engine, its version and its settings (for ``run.json``)."""
        return {
            "engine": "pinocchio", "version": pin.__version__,
            "timestep": self.dt, "solver": "admm", "cone": "coulomb",
            "max_admm_iterations": self._settings.max_iterations,
            "admm_tolerance": self._settings.absolute_feasibility_tol,
            "feet": "points", "points_per_foot": self.points_per_foot,
            "contact_margin": self.contact_margin,
            "penetration_gain": self.penetration_gain, "mu": self.mu,
            "ground_height": self.ground_height,
            "terrain": self.terrain.describe(),
        }

    def add_external_wrench(self, frame: str | int, wrench: npt.ArrayLike,
                            t_start: float, duration: float) -> None:
        """Apply a world-aligned wrench to a frame over a time window.

        The wrench enters the dynamics as a generalized force
        :math:`J^T w` (``J`` the frame's ``LOCAL_WORLD_ALIGNED``
        Jacobian) in every step whose start time lies in
        ``[t_start, t_start + duration)``; a push of force ``F`` held
        ``duration`` seconds gives the impulse ``F * duration``.

        Args:
            frame: Frame name or id (e.g. the base frame, a torso link).
            wrench: Force [N] then moment [N.m], world-aligned, at the
                frame origin. Shape (6,) (or (3,) for a pure force).
            t_start: Start time, in [s] of plant time (see :attr:`t`).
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

    def _external_force(self, q: np.ndarray) -> np.ndarray | None:
        """Generalized force of the wrenches active in this step, (nv,).

        Also sets :attr:`external_wrench` (about the world origin).
        """
        t = self.t
        active = [p for p in self._pushes if p.active(t, self._common.dt)]
        self._wrench_applied = np.zeros(6)
        if not active:
            return None
        model, data = self._model, self._data
        # data.J and data.oMi hold the kinematics of q (last step/reset)
        tau_ext = np.zeros(model.nv)
        for p in active:
            J = pin.getFrameJacobian(model, data, p.frame_id,
                                     pin.LOCAL_WORLD_ALIGNED)
            tau_ext += J.T @ p.wrench
            frame = model.frames[p.frame_id]
            origin = (data.oMi[frame.parentJoint]
                      * frame.placement).translation
            self._wrench_applied[:3] += p.wrench[:3]
            self._wrench_applied[3:] += p.wrench[3:] + np.cross(
                origin, p.wrench[:3])
        return tau_ext

    def measured_zmp(self) -> np.ndarray:
        """Centre of pressure of the last step's contact forces, in [m].

        See :func:`~wbc.simulation.plant_base.centre_of_pressure` (flat
        terrain: the normal forces' centre).

        Returns:
            Shape (2,); NaN when the total normal force is below
            :data:`~wbc.simulation.plant_base.MIN_ZMP_NORMAL_FORCE` (1 N).
        """
        return centre_of_pressure(self._points_applied, self._forces,
                                  self._common.terrain.flat)

    # ------------------------------------------------------------------
    def _update_kinematics(self, q: np.ndarray) -> None:
        """Contact points and their Jacobian at ``q``.

        Sets ``_points`` (P, 3), world positions in [m], and ``_jac``
        (3 P, nv), the Jacobian of their world velocities.
        """
        model, data = self._model, self._data
        pin.computeJointJacobians(model, data, q)
        for k, jid in enumerate(self._joint_ids):
            a, b = self._blocks[k]
            oMi = data.oMi[jid]
            rot = oMi.rotation
            self._points[a:b] = \
                self._points_in_joint[k] @ rot.T + oMi.translation
            # point velocity in the joint frame: v + w x p = [I, -[p]x] V,
            # then rotated to the world frame
            jac_local = pin.getJointJacobian(model, data, jid, pin.LOCAL)
            self._jac3[a:b] = np.matmul(
                rot, (self._point_maps[k] @ jac_local).reshape(
                    b - a, 3, model.nv))

    def reset(self, q: npt.ArrayLike, v: npt.ArrayLike) -> None:
        """Set the state, zero the time, forget contact forces and stats.

        External wrenches added before are kept (their windows are in
        plant time, which restarts at 0).

        Args:
            q: Configuration, shape (nq,); the base quaternion is
                normalised.
            v: Velocity, shape (nv,).

        Raises:
            InvalidState: Wrong shape or non-finite values.
        """
        q, v = checked_state(self._model, q, v)
        self._q, self._v = q, v
        self._step_count = 0
        self._wrench_applied = np.zeros(6)
        self.admm_iterations = 0
        self.admm_converged = True
        self.unconverged_steps = 0
        self._tau_applied = np.zeros(self._model.nv - 6)
        self._forces = np.zeros((self.n_points, 3))
        self._normal_forces = np.zeros(self.n_points)
        self._touch_forces = np.zeros((self._n_touch, 3))
        n_all = self._n_all
        # contact frames of the last normals (reused while they hold)
        self._frame_normals = np.zeros((n_all, 3))
        self._frames = np.zeros((n_all, 3, 3))
        self._impulses = np.zeros((n_all, 3))
        self._points = np.zeros((n_all, 3))
        self._jac = np.zeros((3 * n_all, self._model.nv))
        self._jac3 = self._jac.reshape(n_all, 3, self._model.nv)
        self._update_kinematics(q)
        self._points_applied = self._points[:self.n_points].copy()
        self._touch_points_applied = self._points[self.n_points:].copy()

    def _gaps_with_touch(self, points: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        """Gaps and normals of the soles' and the touch points.

        The soles' points against the ground, the touch points against
        the walls (off every wall: an infinite gap and the vertical, whose
        frame is the identity). Shapes (N,), (N, 3).
        """
        terrain, p = self._common.terrain, self._n_points
        local = points - [0.0, 0.0, self._common.ground_height]
        if terrain.flat:
            gap_f = local[:p, 2].copy()
            normals_f = np.tile([0.0, 0.0, 1.0], (p, 1))
        else:
            gap_f, normals_f = terrain.contact(local[:p])
        gap_t, normals_t = terrain.wall_contact(local[p:])
        normals_t[~np.isfinite(gap_t)] = (0.0, 0.0, 1.0)
        return np.r_[gap_f, gap_t], np.vstack([normals_f, normals_t])

    @property
    def touch_points(self) -> np.ndarray:
        """World positions of the touch points at the last step's start.

        In [m]. Shape (K, 3).
        """
        return self._touch_points_applied.copy()

    def _active_set(self, mask: np.ndarray) -> _ActiveSet:
        key = mask.tobytes()
        entry = self._active_sets.get(key)
        if entry is None:
            entry = _ActiveSet(self, np.flatnonzero(mask))
            self._active_sets[key] = entry
        return entry

    def step(self, tau: npt.ArrayLike) -> PlantOutput:
        """Advance the simulation by one timestep ``dt``.

        Args:
            tau: Joint torques, in [N.m]. Shape (nv - 6,); saturated at the
                URDF effort limits.

        Returns:
            State and contact measurements after the step.

        Raises:
            InvalidState: Wrong shape or non-finite torques.
            SimulationDiverged: The new state would be non-finite; the
                plant keeps the state of the start of the step.
        """
        model, data, dt = self._model, self._data, self._common.dt
        tau_arr = check_array("tau", tau, model.nv - 6)
        tau_arr = np.minimum(np.maximum(tau_arr, -self._tau_max),
                             self._tau_max)
        q, v = self._q, self._v
        # The kinematics of q were computed by reset() or the last step.
        points, jac = self._points, self._jac
        minv = pin.computeMinverse(model, data, q)
        minv = np.where(self._upper, minv, minv.T)  # upper part is filled
        bias = pin.nonLinearEffects(model, data, q, v)
        force = -bias
        force[6:] += tau_arr
        if self._pushes:
            ext = self._external_force(q)
            if ext is not None:
                force += ext
        v_free = v + dt * (minv @ force)

        frames = None
        n_all, n_feet = self._n_all, self._n_points
        if self._n_touch:
            gap, normals = self._gaps_with_touch(points)
            if not np.array_equal(normals, self._frame_normals):
                self._frame_normals = normals
                self._frames = contact_frames(normals)
            frames = self._frames
            jac = np.matmul(frames.transpose(0, 2, 1),
                            self._jac3).reshape(3 * n_all, model.nv)
        elif self._common.terrain.flat:
            gap = points[:, 2] - self._common.ground_height
        else:
            gap, normals = self._common.terrain.contact(
                points - [0.0, 0.0, self._common.ground_height])
            if not np.all(normals[:, 2] == 1.0):  # else all frames are I
                if not np.array_equal(normals, self._frame_normals):
                    self._frame_normals = normals
                    self._frames = contact_frames(normals)
                frames = self._frames
                # the points' velocities in their contact frames
                # [t1, t2, n]
                jac = np.matmul(frames.transpose(0, 2, 1),
                                self._jac3).reshape(3 * self._n_points,
                                                    model.nv)
        vz = jac[2::3] @ v
        mask = gap + dt * np.minimum(vz, 0.0) < self.contact_margin
        forces = np.zeros((n_all, 3))
        impulses = np.zeros((n_all, 3))
        v_next = v_free
        if mask.any():
            act = self._active_set(mask)
            jac_a = jac[act.rows]
            minv_jt = minv @ jac_a.T
            delassus = pin.DelassusOperatorDense(jac_a @ minv_jt)
            drift = jac_a @ v_free
            g = gap[act.index]
            drift[2::3] += np.where(
                g > 0.0, g, self.penetration_gain * g) / dt
            act.result.setConstraintImpulseGuess(
                self._impulses[act.index].ravel())
            converged = act.solver.solve(
                delassus, drift, act.models, act.datas, self._settings,
                act.result)
            lam = np.array(act.result.retrieveConstraintImpulses())
            self.admm_iterations = act.result.iterations
            self.admm_converged = bool(converged)
            if not converged:
                self.unconverged_steps += 1
            impulses[act.index] = lam.reshape(-1, 3)
            forces[act.index] = impulses[act.index] / dt
            v_next = v_free + minv_jt @ lam
        else:
            self.admm_iterations = 0
            self.admm_converged = True
        q_next = pin.integrate(model, q, v_next * dt)
        if not (math.isfinite(q_next.sum()) and math.isfinite(v_next.sum())):
            raise SimulationDiverged(
                f"Plant state became non-finite at t = {self.t + dt:.4f} s "
                f"(max |v| before the step {np.max(np.abs(v)):.3g}); the "
                f"state is kept at t = {self.t:.4f} s")
        self._points_applied = points[:n_feet].copy()
        self._touch_points_applied = points[n_feet:].copy()
        self._v = v_next
        self._q = q_next
        self._update_kinematics(self._q)
        # impulses stay in the contact frames (the next step's guess)
        self._impulses = impulses
        self._normal_forces = forces[:n_feet, 2].copy()
        if frames is not None:
            forces = np.matmul(frames, forces[:, :, None])[:, :, 0]
        self._forces = forces[:n_feet]
        self._touch_forces = forces[n_feet:].copy()
        self._tau_applied = tau_arr
        self._step_count += 1
        return PlantOutput(
            t=self.t, q=self._q.copy(), v=self._v.copy(),
            contact_points=self._points_applied.copy(),
            contact_forces=self._forces.copy(),
            zmp=self.measured_zmp(), in_contact=self.in_contact)

