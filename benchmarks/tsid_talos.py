r"""TSID on Talos with the problem of our task-space QP.

The problem is :class:`wbc.control.task_space_qp.TaskSpaceQp`'s.

The peer of the benchmark (issue 5): TSID 1.10.0 (C++ with Python
bindings), built by ``bash benchmarks/build_tsid.sh``, set up on the same
URDF, armature, sole rectangle, weights and gains as our QP and ticked on
given states ``(q, v)``::

    tsid_talos = TsidTalos(load_robot("talos_reduced"), solver="eiquadprog")
    out = tsid_talos.tick(q, v, t, "single_left")   # out.tau, out.t_total

    python benchmarks/tsid_talos.py [--ticks 2000]   # reference posture

Same as ours
    ``InverseDynamicsFormulationAccForce``: variables
    :math:`x = [\dot v, f]`, 3 forces per sole corner (4 corners of
    ``sole_corners_in_sole``), torques eliminated through the equation of
    motion (6 floating-base equalities); stance-sole 6D acceleration as a
    hard equality (priority 0) with ``kp_contact``/``kd_contact``; friction
    pyramid :math:`|f_t| \le \mu' f_n` per corner with our inscribed
    :math:`\mu' = \mu/\sqrt2` (TSID's ``mu`` is the pyramid's slope, so
    it is given :math:`\mu/\sqrt2`); torque bounds from the URDF as
    inequalities (``TaskActuationBounds``, priority 0); joint velocity
    bounds as acceleration bounds over ``velocity_limit_horizon``
    (``TaskJointBounds``, identical formula); CoM, swing sole SE3 (world
    aligned errors), torso and base orientation (angular part of an SE3
    task), posture and centroidal angular momentum damping as weighted
    least squares with our weights and gains; armature 0.1 kg m^2 through
    ``set_rotor_inertias`` with unit gear ratios (TSID adds it to M's
    diagonal, as Pinocchio's ``model.armature`` does for ours).

Different (see ``FORMULATION_DIFFERENCES``)
    variables change size with the contacts (50 in single support, 62 in
    double; ours keeps 62 with the swing forces boxed to zero); forces in
    the sole frame (ours: world frame); an extra row per contact bounds the
    total normal force; force regularisation on each foot's 6D wrench
    (weights ``(1, 1, 1e-3, 2, 2, 2)``; ours: every corner force); no
    joint position limits, no load-share task; bounds and ``l = u`` rows
    go to the solver as general inequalities (no box constraints);
    ProxQP inside TSID is re-initialised (cold) at every solve.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from wbc.control.settings import ControllerConfig, QpConfig
from wbc.exceptions import QpInfeasible, WbcError
from wbc.model.robot import SIDES, RobotModel, package_share_dir

try:
    from benchmarks.tsid_env import TsidUnavailable, import_tsid
except ImportError:  # run as a script: benchmarks/ is sys.path[0]
    from tsid_env import TsidUnavailable, import_tsid  # type: ignore

MODES = ("double", "single_left", "single_right")
SOLVERS = ("eiquadprog", "proxqp")

FORMULATION_DIFFERENCES = {
    "variables": "TSID: [dv, f] with 12 forces per active contact, so 62 "
                 "variables in double support and 50 in single; wbc: 62 "
                 "always, swing-foot forces boxed to 0.",
    "force_frame": "TSID: corner forces in the sole frame, cone about the "
                   "sole normal; wbc: world-frame forces, cone about world "
                   "z (the same for a flat foot).",
    "friction": "Both: 4-sided pyramid per corner with slope mu/sqrt(2) "
                "(TSID's mu is the slope, given mu/sqrt(2)); TSID adds a "
                "row 0 <= sum f_n <= f_max per contact; fz >= 0 per corner "
                "is implied by the pyramid in TSID, a box in wbc.",
    "force_regularization": "TSID: w_force |W (G f)|^2 on each foot's 6D "
                            "wrench G f, W = diag(1, 1, 1e-3, 2, 2, 2); "
                            "wbc: w_force |f|^2 on every corner force.",
    "joint_limits": "Velocity limits: same acceleration bound (v_max - v) "
                    "/ horizon. Position limits: wbc only (TSID's "
                    "TaskJointPosVelAccBounds is a different, viability "
                    "based bound, not used).",
    "load_share": "wbc only (double-support split of the normal force).",
    "constraint_forms": "TSID sends bounds, and equalities of priority 0, "
                        "as dense rows; eiquadprog-fast doubles every "
                        "two-sided inequality; wbc: box constraints and "
                        "two-sided rows in one ProxQP problem.",
    "solver_state": "TSID's ProxQP solver calls init() (cold start, new "
                    "preconditioner) at every tick; wbc update()s one "
                    "ProxQP problem, warm-started.",
    "contact_switch": "TSID removes/adds the contact and swing task (the "
                      "problem changes size); wbc keeps all rows and "
                      "frees the swing sole's rows.",
}


class TsidTickFailed(QpInfeasible):
    """TSID's solver did not return an optimal solution."""


@dataclass
class TsidTargets:
    """Task references of one tick (world frame); None keeps the last one.

    With ``com_position`` and ``com_velocity`` set to the measured CoM, the
    CoM task's desired acceleration is exactly ``com_acceleration``, as in
    wbc's QP (TSID adds ``kp (p_ref - p) + kd (v_ref - v)``).

    Attributes:
        com_position: CoM reference, in [m]. (3,).
        com_velocity: CoM velocity reference, in [m/s]. (3,).
        com_acceleration: CoM feed-forward acceleration, in [m/s^2]. (3,).
        swing_transform: Swing sole target pose (``pin.SE3``).
        swing_velocity: Swing sole target velocity, world aligned. (6,).
        swing_acceleration: Swing sole feed-forward acceleration. (6,).
        torso_rotation: Torso and base orientation target. (3, 3).
        stance_anchor: Pose each sole is held at when its contact is
            (re)added, per side; the sole's current pose if absent.
    """

    com_position: np.ndarray | None = None
    com_velocity: np.ndarray | None = None
    com_acceleration: np.ndarray | None = None
    swing_transform: pin.SE3 | None = None
    swing_velocity: np.ndarray | None = None
    swing_acceleration: np.ndarray | None = None
    torso_rotation: np.ndarray | None = None
    stance_anchor: dict[str, pin.SE3] = field(default_factory=dict)


@dataclass
class TsidTick:
    """Result of one TSID tick.

    Attributes:
        tau: Joint torques, in [N.m]. Shape (nv - 6,).
        dv: Generalized accelerations. Shape (nv,).
        forces: Corner forces of the active contacts in their sole frames,
            in [N]. Shape (P, 3).
        status: TSID's HQP status (0: optimal).
        n_var: Variables of the QP.
        n_eq: Equality rows.
        n_in: Inequality rows (bounds included).
        t_problem: ``computeProblemData`` wall time, in [s].
        t_solve: ``solver.solve`` wall time, in [s].
        t_total: Whole tick (mode switch, targets, both above, torques
            read back), in [s].
    """

    tau: np.ndarray
    dv: np.ndarray
    forces: np.ndarray
    status: int
    n_var: int
    n_eq: int
    n_in: int
    t_problem: float
    t_solve: float
    t_total: float


def stance_to_mode(left: bool, right: bool) -> str:
    """Contact mode from the stance flags of a recorded walk.

    Raises:
        WbcError: Neither foot in contact (TSID's problem needs one).
    """
    if left and right:
        return "double"
    if left:
        return "single_left"
    if right:
        return "single_right"
    raise WbcError("Expected at least one foot in contact, got none")


class TsidTalos:
    """TSID's inverse dynamics set up like wbc's task-space QP.

    Args:
        robot: Robot (``load_robot("talos_reduced")``); TSID loads the same
            URDF with a free flyer.
        solver: ``"eiquadprog"`` (TSID's eiquadprog-fast) or ``"proxqp"``.
        config: Weights and gains; default: those of wbc's walking
            controller for this robot.
        armature: Joint armature in [kg m^2]; default: the controller's.
        joint_bounds: Add the joint velocity bounds (``TaskJointBounds``).
        proxqp_rho: ProxQP's proximal step ``rho`` (1e-7 avoids false
            "infeasible" reports on this problem).

    Raises:
        TsidUnavailable: TSID is not built (the message says how).
        WbcError: Unknown solver, or ProxQP asked of a build without it.
    """

    def __init__(self, robot: RobotModel, solver: str = "eiquadprog",
                 config: QpConfig | None = None,
                 armature: float | None = None, joint_bounds: bool = True,
                 proxqp_rho: float = 1e-7):
        tsid = import_tsid()
        if solver not in SOLVERS:
            raise WbcError(
                f"Unknown TSID solver '{solver}': expected one of {SOLVERS}")
        if solver == "proxqp" and not hasattr(tsid, "SolverProxQP"):
            raise WbcError("This TSID build has no ProxQP: rebuild with "
                           "`bash benchmarks/build_tsid.sh` (ProxQP ON)")
        ctrl = ControllerConfig.for_robot(robot)
        cfg = config or ctrl.qp
        arm = ctrl.armature if armature is None else float(armature)
        self.robot, self.config, self.solver_name = robot, cfg, solver
        desc = robot.description
        share = package_share_dir(desc)
        rw = tsid.RobotWrapper(str(share / desc.urdf), [str(share)],
                               pin.JointModelFreeFlyer(), False)
        na = rw.na
        rw.set_rotor_inertias(np.full(na, arm))
        rw.set_gear_ratios(np.ones(na))
        self.rw, self.na, self.nv = rw, na, rw.nv
        self.armature = arm
        # our own model/data for sole poses at contact switches
        self._model = robot.model
        self._data = robot.model.createData()
        self.sole_frames = {s: desc.soles[s].frame for s in SIDES}

        form = tsid.InverseDynamicsFormulationAccForce("tsid", rw, False)
        q0, v0 = robot.reference_state()
        form.computeProblemData(0.0, q0, v0)
        self.formulation = form
        poses = self._sole_poses(q0)

        corners = np.ascontiguousarray(desc.sole_corners_in_sole.T)  # 3x4
        normal = np.array([0.0, 0.0, 1.0])
        mu_slope = cfg.mu / np.sqrt(2.0)
        self.contacts = {}
        for side in SIDES:
            c = tsid.Contact6d(f"contact_{side}", rw, self.sole_frames[side],
                               corners, normal, mu_slope, 0.0, 1e6)
            c.setKp(cfg.kp_contact * np.ones(6))
            c.setKd(cfg.kd_contact * np.ones(6))
            c.setReference(poses[side])
            self.contacts[side] = c

        def se3_task(name, frame, kp, kd, mask=None):
            task = tsid.TaskSE3Equality(name, rw, frame)
            task.setKp(kp * np.ones(6))
            task.setKd(kd * np.ones(6))
            task.useLocalFrame(False)
            if mask is not None:
                task.setMask(np.asarray(mask, float))
            return task

        self.swing_tasks = {
            s: se3_task(f"swing_{s}", self.sole_frames[s], cfg.kp_swing,
                        cfg.kd_swing) for s in SIDES}
        self._swing_traj = {s: tsid.TrajectorySE3Constant(
            f"traj_swing_{s}", poses[s]) for s in SIDES}
        self._swing_sample = {s: self._swing_traj[s].computeNext()
                              for s in SIDES}
        for s in SIDES:
            self.swing_tasks[s].setReference(self._swing_sample[s])

        self.com_task = tsid.TaskComEquality("com", rw)
        self.com_task.setKp(cfg.kp_com * np.ones(3))
        self.com_task.setKd(cfg.kd_com * np.ones(3))
        self._com_sample = tsid.TrajectorySample(3)
        self._com_sample.value(np.array(rw.com(form.data())))
        self._com_sample.derivative(np.zeros(3))
        self._com_sample.second_derivative(np.zeros(3))
        self.com_task.setReference(self._com_sample)
        form.addMotionTask(self.com_task, cfg.w_com, 1, 0.0)

        ang = [0, 0, 0, 1, 1, 1]
        self.orientation_tasks = {}
        self._orientation_traj = {}
        for name, frame, w in (("torso", desc.torso_frame, cfg.w_torso),
                               ("base", desc.base_frame, cfg.w_base)):
            task = se3_task(name, frame, cfg.kp_torso, cfg.kd_torso, ang)
            traj = tsid.TrajectorySE3Constant(f"traj_{name}",
                                              pin.SE3.Identity())
            task.setReference(traj.computeNext())
            form.addMotionTask(task, w, 1, 0.0)
            self.orientation_tasks[name] = task
            self._orientation_traj[name] = traj

        self.posture_task = tsid.TaskJointPosture("posture", rw)
        self.posture_task.setKp(cfg.kp_posture * np.ones(na))
        self.posture_task.setKd(cfg.kd_posture * np.ones(na))
        posture_ref = tsid.TrajectorySample(na)
        posture_ref.value(robot.q_ref[7:].copy())
        posture_ref.derivative(np.zeros(na))
        posture_ref.second_derivative(np.zeros(na))
        self.posture_task.setReference(posture_ref)
        form.addMotionTask(self.posture_task, cfg.w_posture, 1, 0.0)

        # TSID: dL_des = -Kp (L - L_ref) + dL_ref, i.e. our damping kd
        self.am_task = tsid.TaskAMEquality("angular_momentum", rw)
        self.am_task.setKp(cfg.kd_angular_momentum * np.ones(3))
        self.am_task.setKd(np.zeros(3))
        am_ref = tsid.TrajectorySample(3)
        self.am_task.setReference(am_ref)
        form.addMotionTask(self.am_task, cfg.w_angular_momentum, 1, 0.0)

        self.torque_bounds = tsid.TaskActuationBounds("torque_bounds", rw)
        tau_max = robot.tau_max
        self.torque_bounds.setBounds(-tau_max, tau_max)
        form.addActuationTask(self.torque_bounds, 1.0, 0, 0.0)

        if joint_bounds:
            self.joint_bounds = tsid.TaskJointBounds(
                "joint_bounds", rw, cfg.velocity_limit_horizon)
            v_max = np.asarray(robot.model.velocityLimit[6:], float)
            self.joint_bounds.setVelocityBounds(-v_max, v_max)
            form.addMotionTask(self.joint_bounds, 1.0, 0, 0.0)

        self.mode: str | None = None
        self._set_mode("double", q0)

        if solver == "eiquadprog":
            self.solver = tsid.SolverHQuadProgFast("eiquadprog-fast")
        else:
            self.solver = tsid.SolverProxQP("proxqp")
            self.solver.set_rho(proxqp_rho)
            self.solver.set_epsilon_absolute(cfg.eps_abs)
            self.solver.set_epsilon_relative(0.0)
            self.solver.set_maximum_iterations(cfg.max_iter)
        self.solver.resize(form.nVar, form.nEq, form.nIn)

    # ------------------------------------------------------------------
    def _sole_poses(self, q: np.ndarray) -> dict[str, pin.SE3]:
        pin.framesForwardKinematics(self._model, self._data, q)
        return {s: self._data.oMf[self.robot.sole_frame_ids[s]].copy()
                for s in SIDES}

    def _set_mode(self, mode: str, q: np.ndarray,
                  anchors: dict[str, pin.SE3] | None = None) -> None:
        """Add/remove contacts and the swing task for a contact mode."""
        if mode not in MODES:
            raise WbcError(
                f"Unknown contact mode '{mode}': expected one of {MODES}")
        if mode == self.mode:
            return
        cfg, form = self.config, self.formulation
        want = {"left": mode != "single_right",
                "right": mode != "single_left"}
        had = ({s: True for s in SIDES} if self.mode is None else
               {"left": self.mode != "single_right",
                "right": self.mode != "single_left"})
        poses = None
        for side in SIDES:
            c = self.contacts[side]
            if want[side] and (self.mode is None or not had[side]):
                if self.mode is not None:
                    form.removeTask(self.swing_tasks[side].name, 0.0)
                anchor = (anchors or {}).get(side)
                if anchor is None:
                    poses = poses or self._sole_poses(q)
                    anchor = poses[side]
                c.setReference(anchor)
                form.addRigidContact(c, cfg.w_force, 1.0, 0)
            elif not want[side] and had[side]:
                if self.mode is not None:
                    form.removeRigidContact(c.name, 0.0)
                poses = poses or self._sole_poses(q)
                self._swing_traj[side].setReference(poses[side])
                self._swing_sample[side] = \
                    self._swing_traj[side].computeNext()
                self.swing_tasks[side].setReference(self._swing_sample[side])
                form.addMotionTask(self.swing_tasks[side], cfg.w_swing, 1,
                                   0.0)
        self.mode = mode

    def set_targets(self, targets: TsidTargets) -> None:
        """Update the task references (fields left None are kept)."""
        s = self._com_sample
        if targets.com_position is not None:
            s.value(np.asarray(targets.com_position, float))
        if targets.com_velocity is not None:
            s.derivative(np.asarray(targets.com_velocity, float))
        if targets.com_acceleration is not None:
            s.second_derivative(
                np.asarray(targets.com_acceleration, float))
        self.com_task.setReference(s)
        swing = None if self.mode == "double" else (
            "right" if self.mode == "single_left" else "left")
        if swing is not None and (targets.swing_transform is not None
                                  or targets.swing_velocity is not None
                                  or targets.swing_acceleration is not None):
            sample = self._swing_sample[swing]
            if targets.swing_transform is not None:
                self._swing_traj[swing].setReference(targets.swing_transform)
                sample = self._swing_traj[swing].computeNext()
            if targets.swing_velocity is not None:
                sample.derivative(np.asarray(targets.swing_velocity, float))
            if targets.swing_acceleration is not None:
                sample.second_derivative(
                    np.asarray(targets.swing_acceleration, float))
            self._swing_sample[swing] = sample
            self.swing_tasks[swing].setReference(sample)
        if targets.torso_rotation is not None:
            ref = pin.SE3(np.asarray(targets.torso_rotation, float),
                          np.zeros(3))
            for name, task in self.orientation_tasks.items():
                traj = self._orientation_traj[name]
                traj.setReference(ref)
                task.setReference(traj.computeNext())

    # ------------------------------------------------------------------
    def tick(self, q: np.ndarray, v: np.ndarray, t: float, mode: str,
             targets: TsidTargets | None = None) -> TsidTick:
        """One control tick: problem data, solve, torques.

        Args:
            q: Configuration. Shape (nq,).
            v: Velocity. Shape (nv,).
            t: Time, in [s].
            mode: ``"double"``, ``"single_left"`` (left foot in support,
                right foot swinging) or ``"single_right"``.
            targets: New task references, if any.

        Returns:
            Torques, accelerations, forces, sizes and timings.

        Raises:
            TsidTickFailed: The solver did not find the optimum.
        """
        t0 = time.perf_counter()
        self._set_mode(mode, q, targets.stance_anchor if targets else None)
        if targets is not None:
            self.set_targets(targets)
        form = self.formulation
        t1 = time.perf_counter()
        hqp = form.computeProblemData(t, q, v)
        t2 = time.perf_counter()
        sol = self.solver.solve(hqp)
        t3 = time.perf_counter()
        status = int(sol.status)
        if status != 0:
            raise TsidTickFailed(
                f"TSID {self.solver_name} failed with status {status} in "
                f"mode {mode} at t = {t:.3f} s", status=status,
                details=f"n_var {form.nVar}, n_eq {form.nEq}, "
                        f"n_in {form.nIn}")
        tau = np.array(form.getActuatorForces(sol))
        dv = np.array(form.getAccelerations(sol))
        t4 = time.perf_counter()
        forces = np.array(form.getContactForces(sol)).reshape(-1, 3)
        return TsidTick(tau=tau, dv=dv, forces=forces, status=status,
                        n_var=form.nVar, n_eq=form.nEq, n_in=form.nIn,
                        t_problem=t2 - t1, t_solve=t3 - t2,
                        t_total=(t1 - t0) + (t4 - t1))


# ----------------------------------------------------------------------
def perturbed_states(robot: RobotModel, n: int, seed: int = 42,
                     scale_q: float = 0.03, scale_v: float = 0.2
                     ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Reference posture and ``n - 1`` random perturbations of it."""
    rng = np.random.default_rng(seed)
    q0, v0 = robot.reference_state()
    out = [(q0, v0)]
    for _ in range(n - 1):
        dq = rng.normal(size=robot.nv) * scale_q
        dq[:6] *= 0.3
        out.append((pin.integrate(robot.model, q0, dq),
                    rng.normal(size=robot.nv) * scale_v))
    return out


def bench(robot: RobotModel, solver: str, mode: str, ticks: int,
          states: list[tuple[np.ndarray, np.ndarray]] | None = None
          ) -> dict[str, float]:
    """Median and p99 of TSID ticks on the given states (cycled).

    Returns:
        Flat dict of sizes and timings, in [s].
    """
    tt = TsidTalos(robot, solver=solver)
    states = states or [robot.reference_state()]
    res = []
    for k in range(ticks):
        q, v = states[k % len(states)]
        res.append(tt.tick(q, v, 1e-3 * k, mode))
    last = res[-1]
    out: dict[str, float] = {"n_var": last.n_var, "n_eq": last.n_eq,
                             "n_in": last.n_in}
    for key in ("t_problem", "t_solve", "t_total"):
        x = np.array([getattr(r, key) for r in res])
        out[f"{key}_median"] = float(np.median(x))
        out[f"{key}_p99"] = float(np.percentile(x, 99))
    return out


def compare_with_wbc(robot: RobotModel, q: np.ndarray, v: np.ndarray,
                     mode: str, solver: str = "eiquadprog",
                     com_acceleration: np.ndarray | None = None
                     ) -> dict[str, float]:
    """Solve one state with TSID and with wbc's QP on the same targets.

    Targets: CoM acceleration (default zero), soles held where they are,
    swing sole held where it is, torso upright, no load share (TSID has
    none).

    Returns:
        ``tau_max_abs_diff`` in [N.m], ``dv_max_abs_diff``,
        ``fz_sum_tsid`` and ``fz_sum_wbc`` in [N].
    """
    from wbc.control.biped_tasks import BipedTasks
    from wbc.control.task_space_qp import TaskSpaceQp

    acc = np.zeros(3) if com_acceleration is None else np.asarray(
        com_acceleration, float)
    ctrl = ControllerConfig.for_robot(robot)
    # TSID's SE3 task has one weight for its six rows: ours the same
    qp_cfg = dataclasses.replace(ctrl.qp,
                                 w_swing_orientation=ctrl.qp.w_swing)
    ours = TaskSpaceQp(robot, qp_cfg, dt=1e-3, armature=ctrl.armature,
                       backend=ctrl.qp_backend)
    tasks = BipedTasks(ours)
    tt = TsidTalos(robot, solver=solver)
    anchors = tt._sole_poses(q)
    stance = {"left": mode != "single_right", "right": mode != "single_left"}
    swing = None if mode == "double" else (
        "right" if mode == "single_left" else "left")
    ours.update_state(q, v)
    com, vcom = ours.data.com[0].copy(), ours.data.vcom[0].copy()
    for side in SIDES:
        if stance[side]:
            tasks.land(side, anchors[side])
        else:
            tasks.lift(side)
    if swing:
        tasks.track_swing(swing, anchors[swing], np.zeros(6), np.zeros(6))
    tasks.track_com(np.array([com, vcom, acc]))  # asks exactly acc
    sol = ours.solve()
    out = tt.tick(q, v, 0.0, mode, TsidTargets(
        com_position=com, com_velocity=vcom, com_acceleration=acc,
        stance_anchor=anchors))
    return {"tau_max_abs_diff": float(np.max(np.abs(out.tau - sol.tau))),
            "dv_max_abs_diff": float(np.max(np.abs(out.dv - sol.dv))),
            "fz_sum_tsid": float(out.forces[:, 2].sum()),
            "fz_sum_wbc": float(sol.w.reshape(-1, 6)[:, 2].sum())}


def main() -> None:
    """Tick TSID on Talos's reference posture, both modes, both solvers."""
    from wbc.model.robot import load_robot

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--perturbed", type=int, default=0,
                        help="cycle over this many perturbed states")
    args = parser.parse_args()
    try:
        import_tsid(reexec=True)
    except TsidUnavailable as exc:
        print(f"skipping TSID: {exc}")
        return
    robot = load_robot("talos_reduced")
    states = (perturbed_states(robot, args.perturbed) if args.perturbed
              else None)
    for k, (q, v) in enumerate(perturbed_states(robot, 3)):
        for mode in ("double", "single_left"):
            c = compare_with_wbc(robot, q, v, mode)
            print(f"state {k} {mode:12} TSID vs wbc: max|dtau| "
                  f"{c['tau_max_abs_diff']:7.2f} N.m, max|ddv| "
                  f"{c['dv_max_abs_diff']:7.2f}, sum fz "
                  f"{c['fz_sum_tsid']:7.1f} / {c['fz_sum_wbc']:7.1f} N")
    print(f"{'solver':11} {'mode':13} {'nvar':>4} {'neq':>4} {'nin':>4} "
          f"{'problem us':>10} {'solve us':>9} {'total us':>9} "
          f"{'p99 us':>7}")
    for solver in SOLVERS:
        for mode in ("double", "single_left"):
            try:
                r = bench(robot, solver, mode, args.ticks, states)
            except WbcError as exc:
                print(f"{solver:11} {mode:13} failed: {exc}")
                continue
            print(f"{solver:11} {mode:13} {r['n_var']:4.0f} "
                  f"{r['n_eq']:4.0f} {r['n_in']:4.0f} "
                  f"{1e6 * r['t_problem_median']:10.1f} "
                  f"{1e6 * r['t_solve_median']:9.1f} "
                  f"{1e6 * r['t_total_median']:9.1f} "
                  f"{1e6 * r['t_total_p99']:7.1f}")


if __name__ == "__main__":
    main()
