r"""Task-space inverse dynamics as one ProxQP problem kept alive.

Decision variables :math:`x = [\dot v, w_l, w_r]`: generalized
accelerations (nv) and one contact wrench per foot (6 each: force and
moment about the sole frame's origin, world-aligned). Joint torques are
not variables: they are recovered from the equation of motion,

.. math:: \tau = (M \dot v + h - J_l^T w_l - J_r^T w_r)_{6:},

so that torque limits become linear inequalities on x. On
``talos_reduced`` the problem has nv + 12 = 50 variables.

Constraints
    * floating-base rows of the equation of motion (6 equalities);
    * stance soles: zero 6D acceleration with drift correction
      :math:`J \dot v + \dot J v = -K_d \nu - K_p e` (6 equalities per
      foot; for a foot in the air the same 6 rows pin its wrench to zero,
      so the problem keeps its size across contact switches);
    * the contact wrench cone of each stance sole (16 rows,
      :mod:`wbc.contact_wrench`): exactly the wrenches that four corner
      forces inside friction pyramids :math:`|f_x|, |f_y| \le \mu' f_z`
      (:math:`\mu' = \mu/\sqrt 2`, inscribed in the cone) can exert:
      unilateral, frictional, CoP inside the sole (a swing foot's cone
      rows are freed and its wrench is out of the dynamics);
    * joint torque limits from the URDF;
    * joint position and velocity limits as acceleration box bounds.

Tasks (weighted least squares on accelerations)
    CoM (x, y from the indirect ZMP controller, z height), swing sole
    pose, torso and base orientation, posture, centroidal angular momentum
    damping, and the load share between the feet in double support. The
    wrenches are regularised with the metric of the least sum of squared
    corner forces (:func:`~wbc.contact_wrench.min_norm_force_metric`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

import numpy as np
import pinocchio as pin
import proxsuite

from ..exceptions import InvalidConfig, InvalidState, QpInfeasible
from ..model.robot import SIDES, RobotModel
from .contact_wrench import min_norm_force_metric, wrench_cone

BIG = 1e20
_EYE6 = np.eye(6)


@dataclass(frozen=True)
class QpConfig:
    """Weights and gains of the task-space QP.

    Gains are PD gains on task errors (``kp`` in [1/s^2], ``kd`` in
    [1/s]); weights are dimensionless relative weights.
    """

    w_com: float = 1e4
    w_swing: float = 1e4
    w_torso: float = 50.0
    w_base: float = 50.0
    w_posture: float = 0.1
    w_angular_momentum: float = 0.1
    w_force: float = 1e-4
    w_load: float = 1e-2
    kp_com: float = 100.0
    kd_com: float = 20.0
    kp_swing: float = 900.0
    kd_swing: float = 60.0
    kp_torso: float = 100.0
    kd_torso: float = 20.0
    kp_posture: float = 25.0
    kd_posture: float = 10.0
    kd_angular_momentum: float = 10.0
    kp_contact: float = 0.0
    kd_contact: float = 20.0
    mu: float = 0.6
    position_limit_horizon: float = 0.1
    velocity_limit_horizon: float = 0.02
    eps_abs: float = 1e-6
    max_iter: int = 200

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "QpConfig":
        """Build from a mapping (e.g. a robot description's table).

        Raises:
            InvalidConfig: Unknown key or non-numeric value.
        """
        known = {f.name: f.type for f in fields(cls)}
        out: dict[str, Any] = {}
        for key, value in values.items():
            if key not in known:
                raise InvalidConfig(
                    f"Unknown QP setting '{key}': expected one of "
                    f"{sorted(known)}")
            if not isinstance(value, (int, float)) or isinstance(
                    value, bool):
                raise InvalidConfig(
                    f"QP setting '{key}' should be a number, got {value!r}")
            if known[key] in (int, "int"):
                if int(value) != value or value < 1:
                    raise InvalidConfig(
                        f"QP setting '{key}' should be a positive integer, "
                        f"got {value!r}")
                value = int(value)
            elif not math.isfinite(value) or value < 0:
                raise InvalidConfig(
                    f"QP setting '{key}' should be finite and >= 0, got "
                    f"{value!r}")
            out[key] = value
        return replace(cls(), **out)


@dataclass
class QpTargets:
    """Per-tick targets of the QP (world frame unless said otherwise).

    Attributes:
        com_acceleration: Desired CoM acceleration, in [m/s^2]. (3,).
        stance: Whether each foot is in contact, keys ``left``/``right``.
        stance_anchor: Sole pose each stance foot is held at (``pin.SE3``).
        swing_side: Side of the swing foot, or None.
        swing_transform: Swing sole target pose (``pin.SE3``).
        swing_velocity: Swing sole target velocity (6,), world-aligned.
        swing_acceleration: Swing sole feed-forward acceleration (6,).
        torso_rotation: Desired torso and base orientation, (3, 3).
        left_load_share: Desired fraction of the vertical force on the
            left foot in double support, in [0, 1]; None disables the
            task.
    """

    com_acceleration: np.ndarray
    stance: dict[str, bool]
    stance_anchor: dict[str, pin.SE3]
    swing_side: str | None = None
    swing_transform: pin.SE3 | None = None
    swing_velocity: np.ndarray = field(default_factory=lambda: np.zeros(6))
    swing_acceleration: np.ndarray = field(
        default_factory=lambda: np.zeros(6))
    torso_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    left_load_share: float | None = None


@dataclass
class QpSolution:
    """Result of one solve.

    Attributes:
        tau: Joint torques, in [N.m]. Shape (nv - 6,).
        dv: Generalized accelerations. Shape (nv,).
        wrenches: Contact wrench per foot (left, right): force in [N] and
            moment about the sole frame origin in [N.m], world-aligned.
            Shape (2, 6).
        status: ProxQP status code (0: solved).
        iterations: Solver iterations.
        solve_time: Wall time of ``solve()``, in [s].
    """

    tau: np.ndarray
    dv: np.ndarray
    wrenches: np.ndarray
    status: int
    iterations: int
    solve_time: float


class TaskSpaceQp:
    """Task-space inverse dynamics on one dense ProxQP problem.

    The controller's own Pinocchio model and data are created once; each
    call of :meth:`solve` runs one ``computeAllTerms`` pass, fills the
    preallocated matrices in place, ``update()``-s the QP and solves it
    warm-started from the previous solution.

    Args:
        robot: Robot whose model to control (the model is copied).
        config: Weights and gains.
        dt: Control period, in [s] (used for the limit horizons only).
        armature: Joint armature (reflected rotor inertia) in [kg m^2],
            shape (nv - 6,) or scalar, added to the controller's model.
    """

    BACKENDS = ("proxqp", "daqp")

    def __init__(self, robot: RobotModel, config: QpConfig | None = None,
                 dt: float = 1e-3, armature: Any = 0.0,
                 backend: str = "proxqp"):
        if backend not in self.BACKENDS:
            raise InvalidConfig(
                f"Unknown QP backend '{backend}': expected one of "
                f"{list(self.BACKENDS)}")
        if backend == "daqp":
            try:
                import daqp  # noqa: F401
            except ImportError:
                raise InvalidConfig(
                    "QP backend 'daqp' needs the daqp package: pip install "
                    "daqp (or pip install -e '.[bench]')") from None
        self.backend = backend
        self.robot = robot
        self.config = config or QpConfig()
        self.model = pin.Model(robot.model)
        nv = self.model.nv
        arm = np.broadcast_to(np.asarray(armature, dtype=float), (nv - 6,))
        self.model.armature[6:] = self.model.armature[6:] + arm
        self.data = self.model.createData()
        self.dt = dt
        self.nv = nv
        self.nj = nv - 6
        desc = robot.description
        self.corners_in_sole = desc.sole_corners_in_sole
        self.n = nv + 12
        # equalities: 6 floating-base rows, then 6 contact rows per foot
        # (zero rows with b = 0 for a foot in the air)
        self.n_eq = 6 + 12
        self.n_in = self.nj + 2 * 16
        self.sole_fids = [robot.sole_frame_ids[s] for s in SIDES]
        self.torso_fid = robot.frame_id(desc.torso_frame)
        self.base_fid = robot.frame_id(desc.base_frame)
        self.q_ref = robot.q_ref.copy()
        self.tau_max = np.asarray(self.model.effortLimit[6:], float).copy()
        self.q_lo = self.model.lowerPositionLimit.copy()
        self.q_hi = self.model.upperPositionLimit.copy()
        self.v_max = np.asarray(self.model.velocityLimit[6:], float).copy()
        self.com_height: float | None = None
        self.mass = float(sum(i.mass for i in self.model.inertias))
        # preallocated problem
        self.H = np.zeros((self.n, self.n))
        self.g = np.zeros(self.n)
        self.A = np.zeros((self.n_eq, self.n))
        self.b = np.zeros(self.n_eq)
        self.C = np.zeros((self.n_in, self.n))
        self.lo = np.zeros(self.n_in)
        self.up = np.zeros(self.n_in)
        self.l_box = np.full(self.n, -BIG)
        self.u_box = np.full(self.n, BIG)
        # contact wrench cone (sole frame, about its origin) and the
        # corner-force metric regularising the wrenches
        mu = self.config.mu / np.sqrt(2.0)
        self._cwc = wrench_cone(desc.sole_x, desc.sole_y, mu)
        self._force_metric = min_norm_force_metric(self.corners_in_sole)
        # stacked weighted task rows (CoM 3, swing 6, torso 3, base 3,
        # angular momentum 3)
        self.Jt = np.zeros((18, nv))
        self.rt = np.zeros(18)
        self._rows = 0
        # J^T of the two sole frames, (nv, 12)
        self.Jc_T = np.zeros((nv, 12))
        self._H_diag = self.H.reshape(-1)[::self.n + 1]  # view
        self._load_row = np.zeros(12)
        self._B = np.zeros((6, 6))  # blockdiag(R, R) of a sole
        self.assemble_time = 0.0
        self.qp = proxsuite.proxqp.dense.QP(
            self.n, self.n_eq, self.n_in, True,
            proxsuite.proxqp.dense.HessianType.Dense)
        self.qp.settings.eps_abs = self.config.eps_abs
        self.qp.settings.eps_rel = 0.0
        self.qp.settings.max_iter = self.config.max_iter
        self.qp.settings.verbose = False
        self._initialized = False
        self.cold_restarts = 0  # solves retried without warm start
        self.last: QpSolution | None = None

    # ------------------------------------------------------------------
    # ------------------------------------------------------------------
    def problem(self) -> dict[str, np.ndarray]:
        r"""Copy of the last assembled QP (for recording and comparison).

        Returns:
            ``H, g, A, b, C, l, u, l_box, u_box`` of
            :math:`\min \tfrac12 x^T H x + g^T x` s.t. :math:`A x = b`,
            :math:`l \le C x \le u`, :math:`l_{box} \le x \le u_{box}`
            (``BIG`` = 1e20 stands for infinity).
        """
        return {"H": self.H.copy(), "g": self.g.copy(), "A": self.A.copy(),
                "b": self.b.copy(), "C": self.C.copy(), "l": self.lo.copy(),
                "u": self.up.copy(), "l_box": self.l_box.copy(),
                "u_box": self.u_box.copy()}

    def update_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Run the tick's single Pinocchio pass on the measured state.

        ``computeAllTerms`` (mass matrix, nonlinear effects, Jacobians,
        CoM and its Jacobian, centroidal map, bias accelerations), frame
        placements and the CoM bias acceleration. Afterwards
        ``data.com[0]`` and ``data.vcom[0]`` hold the measured CoM.

        Args:
            q: Configuration. Shape (nq,).
            v: Velocity. Shape (nv,).

        Raises:
            InvalidState: Non-finite q or v.
        """
        if not (math.isfinite(q.sum()) and math.isfinite(v.sum())):
            raise InvalidState("Expected finite q and v, got NaN or inf")
        pin.computeAllTerms(self.model, self.data, q, v)
        pin.updateFramePlacements(self.model, self.data)
        pin.centerOfMass(self.model, self.data,
                         pin.KinematicLevel.ACCELERATION, False)
        self._q = q
        self._v = v

    def solve(self, targets: QpTargets) -> QpSolution:
        """Assemble and solve the QP at the state of :meth:`update_state`.

        Args:
            targets: Task targets of this tick.

        Returns:
            The solution, with torques recovered from the dynamics.

        Raises:
            QpInfeasible: ProxQP did not solve the problem.
        """
        t0 = time.perf_counter()
        self.assemble(targets)
        t1 = time.perf_counter()
        sol = self._solve_assembled(targets)
        self.assemble_time = t1 - t0
        return sol

    def _task(self, J: np.ndarray, drift: np.ndarray, a_ref: np.ndarray,
              w: float) -> None:
        """Stack rows sqrt(w) J and sqrt(w) (a_ref - drift) of a task."""
        k, m = self._rows, J.shape[0]
        sw = math.sqrt(w)
        np.multiply(J, sw, out=self.Jt[k:k + m])
        r = self.rt[k:k + m]
        np.subtract(a_ref, drift, out=r)
        r *= sw
        self._rows = k + m

    def assemble(self, targets: QpTargets) -> None:
        """Fill the preallocated QP matrices for this tick's targets.

        Task rows are stacked into one weighted matrix :math:`W^{1/2} J`
        so that the Hessian block is a single product
        :math:`J^T W J`; the posture task is diagonal and added directly.
        """
        q, v = self._q, self._v
        cfg = self.config
        model, data = self.model, self.data
        nv, nj = self.nv, self.nj
        H, g, C = self.H, self.g, self.C
        self._rows = 0

        # --- CoM -------------------------------------------------------
        self._task(data.Jcom, data.acom[0], targets.com_acceleration,
                   cfg.w_com)

        # --- soles: contact rows, swing task, corner Jacobians -----------
        JcT = self.Jc_T
        for k, (side, fid) in enumerate(zip(SIDES, self.sole_fids)):
            J6 = pin.getFrameJacobian(model, data, fid,
                                      pin.LOCAL_WORLD_ALIGNED)
            nu = pin.getFrameVelocity(model, data, fid,
                                      pin.LOCAL_WORLD_ALIGNED).vector
            acc = pin.getFrameClassicalAcceleration(
                model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
            oMf = data.oMf[fid]
            R = oMf.rotation
            JcT[:, 6 * k:6 * k + 6] = J6.T
            rows = slice(6 + 6 * k, 12 + 6 * k)
            if targets.stance[side]:
                a_des = -cfg.kd_contact * nu - acc
                if cfg.kp_contact > 0.0:
                    anchor = targets.stance_anchor[side]
                    a_des[:3] -= cfg.kp_contact * (
                        oMf.translation - anchor.translation)
                    a_des[3:] -= cfg.kp_contact * (
                        R @ pin.log3(anchor.rotation.T @ R))
                self.A[rows, :nv] = J6
                self.b[rows] = a_des
            else:
                # a foot in the air: its 6 rows pin its wrench to zero
                # (full-rank rows, no zero equality the solver must absorb)
                self.A[rows, :nv] = 0.0
                self.A[rows, nv + 6 * k:nv + 6 * k + 6] = _EYE6
                self.b[rows] = 0.0
                if side == targets.swing_side:
                    if targets.swing_transform is None:
                        raise InvalidConfig(
                            f"QpTargets: swing_side '{side}' needs a "
                            f"swing_transform (pin.SE3), got None")
                    tgt = targets.swing_transform
                    err = np.empty(6)
                    err[:3] = oMf.translation - tgt.translation
                    err[3:] = R @ pin.log3(tgt.rotation.T @ R)
                    a_ref = (targets.swing_acceleration
                             - cfg.kp_swing * err
                             - cfg.kd_swing * (nu - targets.swing_velocity))
                    self._task(J6, acc, a_ref, cfg.w_swing)

        # --- torso and base orientation ----------------------------------
        Rd = targets.torso_rotation
        for fid, w in ((self.torso_fid, cfg.w_torso),
                       (self.base_fid, cfg.w_base)):
            J6 = pin.getFrameJacobian(model, data, fid,
                                      pin.LOCAL_WORLD_ALIGNED)
            R = data.oMf[fid].rotation
            om = pin.getFrameVelocity(model, data, fid,
                                      pin.LOCAL_WORLD_ALIGNED).angular
            dom = pin.getFrameClassicalAcceleration(
                model, data, fid, pin.LOCAL_WORLD_ALIGNED).angular
            err = Rd @ pin.log3(Rd.T @ R)
            self._task(J6[3:], dom, -cfg.kp_torso * err - cfg.kd_torso * om,
                       w)

        # --- centroidal angular momentum damping ---------------------------
        pin.computeCentroidalMomentumTimeVariation(model, data)
        self._task(data.Ag[3:], data.dhg.angular,
                   -cfg.kd_angular_momentum * data.hg.angular,
                   cfg.w_angular_momentum)

        # --- Hessian and gradient of the acceleration tasks ----------------
        Jt, rt = self.Jt[:self._rows], self.rt[:self._rows]
        H[:nv, :nv] = Jt.T @ Jt
        g[:nv] = -(Jt.T @ rt)
        # posture (joints): diagonal
        dq = pin.difference(model, q, self.q_ref)[6:]
        a_post = cfg.kp_posture * dq - cfg.kd_posture * v[6:]
        self._H_diag[6:nv] += cfg.w_posture
        g[6:nv] -= cfg.w_posture * a_post

        # --- wrenches: corner-force metric and load share ------------------
        Hf = H[nv:, nv:]
        Hf[6:, :6] = 0.0  # the load share's cross terms of the last tick
        Hf[:6, 6:] = 0.0
        B = self._B
        wreg = cfg.w_force
        for k, fid in enumerate(self.sole_fids):
            R = data.oMf[fid].rotation
            B[:3, :3] = R
            B[3:, 3:] = R
            Hf[6 * k:6 * k + 6, 6 * k:6 * k + 6] = wreg * (
                B @ self._force_metric @ B.T)
        if targets.left_load_share is not None and all(
                targets.stance.values()):
            c = self._load_row
            c[2] = 1.0 - targets.left_load_share
            c[8] = -targets.left_load_share
            c *= math.sqrt(cfg.w_load)
            Hf += np.multiply.outer(c, c)

        # --- dynamics: floating base rows and torque rows -------------------
        # A swing foot's wrench is decoupled: zero columns in the dynamics
        # and free cone rows, so only its regularisation acts on it (its
        # optimum is exactly 0 and no constraint is active on it).
        M, h = data.M, data.nle
        JcT = self.Jc_T
        self.A[:6, :nv] = M[:6]
        self.A[:6, nv:] = -JcT[:6]
        self.b[:6] = -h[:6]
        tr = slice(0, nj)
        C[tr, :nv] = M[6:]
        C[tr, nv:] = -JcT[6:]
        self.lo[tr] = -self.tau_max - h[6:]
        self.up[tr] = self.tau_max - h[6:]
        U = self._cwc
        for k, (side, fid) in enumerate(zip(SIDES, self.sole_fids)):
            cols = slice(nv + 6 * k, nv + 6 * k + 6)
            rows = slice(nj + 16 * k, nj + 16 * k + 16)
            if targets.stance[side]:
                self.A[6 + 6 * k:12 + 6 * k, cols] = 0.0
                R = data.oMf[fid].rotation
                # world-aligned wrench -> sole frame: blockdiag(R^T, R^T)
                C[rows, nv + 6 * k:nv + 6 * k + 3] = U[:, :3] @ R.T
                C[rows, nv + 6 * k + 3:nv + 6 * k + 6] = U[:, 3:] @ R.T
                self.lo[rows] = -BIG
                self.up[rows] = 0.0
            else:
                self.A[:6, cols] = 0.0
                C[tr, cols] = 0.0
                C[rows, cols] = 0.0
                self.lo[rows] = -BIG
                self.up[rows] = BIG

        # --- boxes: joint limits as accelerations ----------------------
        Tp, Tv = cfg.position_limit_horizon, cfg.velocity_limit_horizon
        qj, vj = q[7:], v[6:]
        a_hi = np.minimum(2 * (self.q_hi[7:] - qj - vj * Tp) / Tp**2,
                          (self.v_max - vj) / Tv)
        a_lo = np.maximum(2 * (self.q_lo[7:] - qj - vj * Tp) / Tp**2,
                          (-self.v_max - vj) / Tv)
        # a joint beyond a limit (a_lo > a_hi) gets the decelerating bound
        np.minimum(a_lo, a_hi, out=a_lo)
        self.l_box[6:nv] = a_lo
        self.u_box[6:nv] = a_hi
        self._stance = dict(targets.stance)

    def _cold_solve(self, initial_guess: Any = None) -> None:
        """``init`` (new preconditioner) and solve without warm start.

        Args:
            initial_guess: ProxQP initial guess of this solve; None keeps
                ProxQP's default. Warm starting is switched on only
                afterwards, once a previous result exists (setting it
                before the first solve crashes proxsuite 0.8).
        """
        if initial_guess is not None:
            self.qp.settings.initial_guess = initial_guess
        self.qp.init(self.H, self.g, self.A, self.b, self.C, self.lo,
                     self.up, self.l_box, self.u_box)
        self.qp.solve()
        self.qp.settings.initial_guess = (
            proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT)

    def _solve_assembled(self, targets: QpTargets) -> QpSolution:
        """Solve the assembled problem (warm-started) and recover tau."""
        H, g, C = self.H, self.g, self.C
        t0 = time.perf_counter()
        if self.backend == "daqp":
            return self._solve_daqp(targets, t0)
        if not self._initialized:
            self._cold_solve()
            self._initialized = True
        else:
            self.qp.update(H, g, self.A, self.b, C, self.lo, self.up,
                           self.l_box, self.u_box, False)
            self.qp.solve()
        res = self.qp.results
        status = int(res.info.status.value)
        if status != 0:
            # A warm start from a far-away previous solution (contact
            # switch) can make ProxQP report a false infeasibility: retry
            # once from scratch, preconditioner recomputed, and count it.
            self.cold_restarts += 1
            self._cold_solve(proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS)
            res = self.qp.results
            status = int(res.info.status.value)
        solve_time = time.perf_counter() - t0
        x = res.x
        if status != 0 or not math.isfinite(x.sum()):
            raise QpInfeasible(
                f"ProxQP failed with status {res.info.status} after "
                f"{res.info.iter} iterations (primal residual "
                f"{res.info.pri_res:.2e}, dual {res.info.dua_res:.2e})",
                status=status,
                details=f"stance={targets.stance} swing="
                f"{targets.swing_side}")
        return self._solution(x, status, int(res.info.iter), solve_time)

    def _solution(self, x: np.ndarray, status: int, iterations: int,
                  solve_time: float) -> QpSolution:
        """Torques and wrenches of a solution x."""
        nv = self.nv
        dv = x[:nv].copy()
        # a swing foot carries no wrench (its decoupled variables sit at
        # the solver's 1e-10 residue around 0: set them to 0)
        w = x[nv:].copy()
        for k, side in enumerate(SIDES):
            if not self._stance[side]:
                w[6 * k:6 * k + 6] = 0.0
        # tau = (M dv + h - J^T w)[6:]: the torque rows of C times x (a
        # swing foot's columns there are zero, so its residue drops out)
        tau = self.C[:self.nj] @ x
        tau += self.data.nle[6:]
        sol = QpSolution(tau=tau, dv=dv, wrenches=w.reshape(2, 6),
                         status=status, iterations=iterations,
                         solve_time=solve_time)
        self.last = sol
        return sol

    def _solve_daqp(self, targets: QpTargets, t0: float) -> QpSolution:
        """Same problem with DAQP, warm-started from the last solution.

        Constraint stack: simple bounds on x, then the equalities (sense 5)
        and the two-sided rows of C; 1e20 stands for infinity.
        """
        import daqp

        n, ne, ni = self.n, self.n_eq, self.n_in
        if not self._initialized:
            self._daqp_A = np.zeros((ne + ni, n))
            self._daqp_up = np.zeros(n + ne + ni)
            self._daqp_lo = np.zeros(n + ne + ni)
            self._daqp_sense = np.zeros(n + ne + ni, dtype=np.int32)
            self._daqp_x: np.ndarray | None = None
            self._initialized = True
        Ad, up, lo = self._daqp_A, self._daqp_up, self._daqp_lo
        Ad[:ne] = self.A
        Ad[ne:] = self.C
        up[:n], lo[:n] = self.u_box, self.l_box
        up[n:n + ne] = self.b
        lo[n:n + ne] = self.b
        up[n + ne:], lo[n + ne:] = self.up, self.lo
        sense = self._daqp_sense
        sense[:] = 0
        sense[n:n + ne] = 5
        kw = {} if self._daqp_x is None else {"primal_start": self._daqp_x}
        x, _, exitflag, info = daqp.solve(self.H, self.g, Ad, up, lo, sense,
                                          **kw)
        solve_time = time.perf_counter() - t0
        if exitflag != 1 or not math.isfinite(float(np.sum(x))):
            self._daqp_x = None
            raise QpInfeasible(
                f"DAQP failed with exit flag {exitflag}", status=-exitflag
                if exitflag != 1 else -1,
                details=f"stance={targets.stance}")
        self._daqp_x = x
        return self._solution(x, 0, int(info.get("iterations", -1)),
                              solve_time)
