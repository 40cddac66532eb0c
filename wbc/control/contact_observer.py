r"""The soles' contact forces from the dynamics, without foot sensors.

A robot without ankle force/torque sensors (G1) still knows the torques
it applies and how it moves. The floating-base dynamics
:math:`M(q)\dot v + h(q, v) = S^T\tau + \sum_s J_s^T f_s` say what the
ground's wrenches :math:`f_s` on the soles must have been: over one
control period the residual

.. math::
    r_k = M_{k-1} \frac{v_k - v_{k-1}}{\Delta t} + h_{k-1}
          - S^T\tau_{k-1}

is :math:`\sum_s J_{s,k-1}^T f_s`, first-order filtered with the gain
``observer_gain`` (the discrete momentum observer of De Luca and
Mattone, "Sensorless robot collision detection and hybrid force/motion
control", ICRA 2005, used for the legs' contacts by Bledt et al.,
"Contact model fusion for event-based locomotion in unstructured
terrains", ICRA 2018, on a robot without foot sensors). Each sole's
wrench is read from its own leg's joints, where no other contact acts:
:math:`J_{s,\mathrm{leg}}^T f_s = r_{\mathrm{leg}}` (least squares for a
leg of more than six joints). The base's rows are left out: they carry
the base's acceleration times the whole mass, the estimate's noisiest
term (on G1 walk (a) the soles' force noise in the air halves, about
4 N against 7 N).

The observer reads the controller's own tick of the previous period
(its :math:`M`, :math:`h` and sole Jacobians, at the estimated state),
the torques it sent and the velocity estimated now: no plant quantity.
The estimator uses the normal forces to confirm a swing sole's touchdown
(:meth:`wbc.control.estimator.StateEstimator.contacts`).
"""

from __future__ import annotations

import numpy as np

from ..model.description import SIDES
from ..model.robot import RobotModel
from .tick import Tick


class ContactObserver:
    """The soles' world-frame wrenches from the dynamics' residual.

    Args:
        robot: The controller's robot.
        gain: Bandwidth of the residual's first-order filter, in [1/s].
        dt: The control period, in [s].
    """

    def __init__(self, robot: RobotModel, gain: float, dt: float):
        model = robot.model
        self._fids = [robot.sole_frame_ids[s] for s in SIDES]
        # each sole's leg: the velocity indices of its joints, free flyer
        # excluded
        self._legs = [
            np.array([model.joints[j].idx_v for j in
                      model.supports[model.frames[f].parentJoint].tolist()
                      if model.joints[j].idx_v >= 6])
            for f in self._fids]
        self._alpha = min(1.0, gain * dt)
        self._dt = float(dt)
        self._residual = np.zeros(robot.nv)
        self._wrenches = np.zeros((len(SIDES), 6))
        self._generalized = np.zeros(robot.nv)

    def reset(self) -> None:
        """Forget the filtered residual (the walk's start)."""
        self._residual[:] = 0.0
        self._wrenches[:] = 0.0

    @property
    def wrenches(self) -> np.ndarray:
        """Per sole (left, right) the ground's wrench on it.

        World axes, ``[fx, fy, fz, tx, ty, tz]`` about the sole frame, in
        [N], [N.m]. Shape (2, 6).
        """
        return self._wrenches

    def normal_forces(self) -> dict[str, float]:
        """Per side the observed vertical force on the sole, in [N]."""
        return {s: float(self._wrenches[k, 2]) for k, s in enumerate(SIDES)}

    def update(self, tick: Tick, v_prev: np.ndarray, v_now: np.ndarray,
               tau_prev: np.ndarray) -> None:
        """One period: the residual of the previous tick's dynamics.

        Args:
            tick: The controller's tick, still at the previous state
                (its ``M``, ``nle`` and sole Jacobians).
            v_prev: The velocity that tick was computed at, (nv,).
            v_now: The velocity estimated now, (nv,).
            tau_prev: The joint torques sent at the previous tick, in
                [N.m], (nv - 6,).
        """
        gen = self._generalized
        gen[:6] = 0.0
        gen[6:] = tau_prev
        res = tick.M @ ((v_now - v_prev) / self._dt) + tick.nle - gen
        self._residual += self._alpha * (res - self._residual)
        for k, (fid, leg) in enumerate(zip(self._fids, self._legs)):
            # J_leg^T f = r_leg: the leg's joints feel only its sole
            JT = tick.frame_jacobian(fid)[:, leg].T
            self._wrenches[k] = np.linalg.lstsq(
                JT, self._residual[leg], rcond=None)[0]


__all__ = ["ContactObserver"]
