"""A test oracle: the task-space QP a TaskSpaceQp's handles define,
evaluated independently in NumPy from Pinocchio's Python data.

Not part of the package: the QP is written by the compiled core only
(``src/core``); this module re-derives each task's and
constraint's rows from the formulas of their docstrings, at the tick's
state, reading nothing but the handles' fields (targets, gains, weights,
flags) and Pinocchio's Python bindings. A task or constraint written in
Python is evaluated through its own methods (its definition).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc.control import _assembly as core

BIG = 1e20
LWA = pin.LOCAL_WORLD_ALIGNED


class _Pass:
    """Pinocchio's Python pass at a state, with the frame terms."""

    def __init__(self, model, q, v):
        self.model, self.q, self.v = model, q, v
        d = self.data = model.createData()
        pin.computeAllTerms(model, d, q, v)
        pin.updateFramePlacements(model, d)
        pin.centerOfMass(model, d, pin.KinematicLevel.ACCELERATION, False)
        pin.computeCentroidalMomentumTimeVariation(model, d)

    def J(self, fid):
        return pin.getFrameJacobian(self.model, self.data, fid, LWA)

    def nu(self, fid):
        return pin.getFrameVelocity(self.model, self.data, fid, LWA).vector

    def acc(self, fid):
        return pin.getFrameClassicalAcceleration(self.model, self.data, fid,
                                                 LWA).vector

    def M(self):
        return np.triu(self.data.M) + np.triu(self.data.M, 1).T


def _motion(task, P):
    """(J, drift, reference) of a built-in acceleration task."""
    d, nv = P.data, P.model.nv
    if isinstance(task, core.ComTask):
        c = np.asarray(task.position)
        ref = (task.acceleration + task.kp * (c - d.com[0])
               + task.kd * (task.velocity - d.vcom[0]))
        return d.Jcom.copy(), d.acom[0].copy(), ref
    if isinstance(task, core.FrameTask):
        fid, rows = task.frame_id, list(task.mask)
        oMf = d.oMf[fid]
        e = np.r_[oMf.translation - task.translation,
                  oMf.rotation @ pin.log3(task.rotation.T @ oMf.rotation)]
        ref = (task.acceleration - task.kp * e
               - task.kd * (P.nu(fid) - task.velocity))
        return P.J(fid)[rows], P.acc(fid)[rows], ref[rows]
    if isinstance(task, core.AngularMomentumTask):
        k = d.hg.angular
        return (d.Ag[3:].copy(), d.dhg.angular.copy(),
                -task.kd * (k - task.momentum))
    if isinstance(task, core.PostureTask):
        nj = nv - 6
        J = np.zeros((nj, nv))
        J[:, 6:] = np.eye(nj)
        dq = pin.difference(P.model, P.q, task.q_target)[6:]
        return J, np.zeros(nj), task.kp * dq - task.kd * P.v[6:]
    raise TypeError(type(task))


def _cone_rotation(c, P):
    """The rotation of the frame a contact's cone and metric are in."""
    if isinstance(c, core.PointContact):
        return c.surface_rotation
    return P.data.oMf[c.frame_id].rotation


def _wrench_jacobian(task, P, nv, nw):
    if isinstance(task, core.LoadShareTask):
        J = np.zeros((1, nw))
        J[0, task.first.column - nv + 2] = 1.0 - task.share
        J[0, task.second.column - nv + 2] = -task.share
        return J
    if isinstance(task, core.WrenchRegularizationTask):
        J = np.zeros((task.dim, nw))
        o = 0
        for c, K in zip(task.contacts, task.metrics):
            Lt = np.linalg.cholesky(K).T
            R = _cone_rotation(c, P)
            B = np.kron(np.eye(c.dim // 3), R)
            k = c.column - nv
            J[o:o + c.dim, k:k + c.dim] = Lt @ B.T
            o += c.dim
        return J
    raise TypeError(type(task))


def _engaged(task):
    if isinstance(task, core.LoadShareTask):
        return (task.active and task.share is not None
                and task.first.active and task.second.active)
    if isinstance(task, core.ContactForceTask):
        return task.active and task.contact.active
    return task.active


def reference_problem(qp):
    """H, g, A, b, C, l, u, l_box, u_box the handles of ``qp`` define at
    its tick's state, and ``g_scale`` (the size of g's terms)."""
    model = qp.model
    q, v = np.array(qp.tick.q), np.array(qp.tick.v)
    P = _Pass(model, q, v)
    nv, nj = model.nv, model.nv - 6
    contacts = list(qp.contacts.values())
    n = nv + sum(c.dim for c in contacts)
    H, g = np.zeros((n, n)), np.zeros(n)
    g_scale = np.zeros(n)
    for task in qp.tasks:
        if not _engaged(task):
            continue
        w = task.weight
        if isinstance(task, core.ContactForceTask):
            k = task.contact.column
            H[k:k + task.dim, k:k + task.dim] += w * np.eye(task.dim)
            g[k:k + task.dim] -= w * task.target
            continue
        if task.kind == core.WRENCHES:
            J = _wrench_jacobian(task, P, nv, n - nv)
            H[nv:, nv:] += w * J.T @ J
            continue
        if isinstance(task, (core.ComTask, core.FrameTask,
                             core.AngularMomentumTask, core.PostureTask)):
            J, drift, ref = _motion(task, P)
        elif isinstance(task, core.InertialTorqueTask):
            # M_jJ / tau_max_j in the joints' columns, target zero
            cols = np.asarray(task.columns)
            J = np.zeros((task.dim, nv))
            J[:, cols] = P.M()[np.ix_(cols, cols)] / np.asarray(
                task.tau_max)[:, None]
            drift = ref = np.zeros(task.dim)
        else:  # written in Python: its own definition, on the tick
            J = task.compute_jacobian(qp.tick)
            drift = task.compute_drift(qp.tick)
            ref = task.compute_reference(qp.tick)
        r = ref - drift
        if isinstance(task, core.FrameTask):  # rotation rows: their weight
            w = np.where(np.asarray(task.mask) < 3, w,
                         task.orientation_weight)[:, None]
            H[:nv, :nv] += J.T @ (w * J)
            g[:nv] -= J.T @ (w[:, 0] * r)
            g_scale[:nv] += np.abs(J).T @ (w[:, 0] * np.abs(r))
            continue
        H[:nv, :nv] += w * J.T @ J
        g[:nv] -= w * J.T @ r
        g_scale[:nv] += w * np.abs(J).T @ np.abs(r)
    M, h = P.M(), P.data.nle
    rows_eq, rows_in = [], []
    l_box, u_box = np.full(n, -BIG), np.full(n, BIG)
    for c in qp.constraints:
        if isinstance(c, core.FloatingBaseDynamics):
            A = np.zeros((6, n))
            A[:, :nv] = M[:6]
            for s in contacts:
                if s.active:
                    A[:, s.column:s.column + s.dim] = -P.J(
                        s.frame_id)[:s.dim, :6].T
            rows_eq.append((A, -h[:6]))
        elif isinstance(c, core.TorqueLimits):
            C = np.zeros((nj, n))
            C[:, :nv] = M[6:]
            for s in contacts:
                if s.active:
                    C[:, s.column:s.column + s.dim] = -P.J(
                        s.frame_id)[:s.dim, 6:].T
            rows_in.append((C, -c.tau_max - h[6:], c.tau_max - h[6:]))
        elif isinstance(c, core.SoleContact):
            A, C = np.zeros((6, n)), np.zeros((16, n))
            col = c.column
            if c.active:
                fid = c.frame_id
                oMf = P.data.oMf[fid]
                R = oMf.rotation
                a = -c.kd * P.nu(fid) - P.acc(fid)
                if c.kp > 0.0:
                    a[:3] -= c.kp * (oMf.translation - c.anchor_translation)
                    a[3:] -= c.kp * (R @ pin.log3(c.anchor_rotation.T @ R))
                A[:, :nv] = P.J(fid)
                B = np.zeros((6, 6))
                B[:3, :3] = B[3:, 3:] = R
                C[:, col:col + 6] = c.wrench_cone @ B.T
                rows_eq.append((A, a))
                rows_in.append((C, np.full(16, -BIG), np.zeros(16)))
            else:
                A[:, col:col + 6] = np.eye(6)
                rows_eq.append((A, np.zeros(6)))
                rows_in.append((C, np.full(16, -BIG), np.full(16, BIG)))
        elif isinstance(c, core.PointContact):
            m = len(c.friction_cone)
            A, C = np.zeros((3, n)), np.zeros((m, n))
            col = c.column
            if c.active:
                fid = c.frame_id
                a = -c.kd * P.nu(fid)[:3] - P.acc(fid)[:3]
                if c.kp > 0.0:
                    a -= c.kp * (P.data.oMf[fid].translation
                                 - c.anchor_translation)
                A[:, :nv] = P.J(fid)[:3]
                C[:, col:col + 3] = c.friction_cone @ c.surface_rotation.T
                rows_eq.append((A, a))
                rows_in.append((C, np.full(m, -BIG), np.zeros(m)))
            else:
                A[:, col:col + 3] = np.eye(3)
                rows_eq.append((A, np.zeros(3)))
                rows_in.append((C, np.full(m, -BIG), np.full(m, BIG)))
        elif isinstance(c, core.JointLimits):
            Tp, Tv = c.position_horizon, c.velocity_horizon
            qj, vj = q[7:], v[6:]
            hi = np.minimum(2 * (c.q_max[7:] - qj - vj * Tp) / Tp**2,
                            (c.v_max - vj) / Tv)
            lo = np.maximum(2 * (c.q_min[7:] - qj - vj * Tp) / Tp**2,
                            (-c.v_max - vj) / Tv)
            u_box[6:nv] = hi
            l_box[6:nv] = np.minimum(lo, hi)
        else:  # written in Python: its own definition
            A = np.zeros((c.n_eq(), n))
            b = np.zeros(c.n_eq())
            C = np.zeros((c.n_in(), n))
            lo, up = np.zeros(c.n_in()), np.zeros(c.n_in())
            c.fill(qp.tick, A, b, C, lo, up, l_box, u_box)
            rows_eq.append((A, b))
            rows_in.append((C, lo, up))
    A = np.vstack([r[0] for r in rows_eq] or [np.zeros((0, n))])
    b = np.concatenate([r[1] for r in rows_eq] or [np.zeros(0)])
    C = np.vstack([r[0] for r in rows_in] or [np.zeros((0, n))])
    lo = np.concatenate([r[1] for r in rows_in] or [np.zeros(0)])
    up = np.concatenate([r[2] for r in rows_in] or [np.zeros(0)])
    return {"H": H, "g": g, "A": A, "b": b, "C": C, "l": lo, "u": up,
            "l_box": l_box, "u_box": u_box,
            "g_scale": np.maximum(g_scale + np.abs(g), 1.0)}


def differences(got, want):
    """Largest difference of each array, relative to its scale (the
    +-1e20 bounds compared exactly; g entrywise to its terms' size)."""
    out = {}
    for k in ("H", "g", "A", "b", "C", "l", "u", "l_box", "u_box"):
        x, y = got[k], want[k]
        assert x.shape == y.shape, (k, x.shape, y.shape)
        inf = np.abs(y) >= 1e19
        assert np.array_equal(x[inf], y[inf]), k
        if k == "g":
            d = np.abs(x - y) / want["g_scale"]
        else:
            d = np.abs(x - y) / max(1.0, np.abs(y[~inf]).max(initial=0.0))
        out[k] = float(d[~inf].max(initial=0.0))
    return out
