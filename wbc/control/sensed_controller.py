"""The walking controller on sensor readings alone.

:class:`SensedController` takes the robot's
:class:`~wbc.control.measurement.SensorReadings` (IMU, encoders, ankle
force/torque sensors, with their time stamps) and nothing else: the
:class:`~wbc.control.estimator.StateEstimator` turns them into the state
and the per-foot contact forces the
:class:`~wbc.control.walking_controller.WalkingController` controls with.
Without ankle sensors the estimator's contacts come from the controller's
own gait state (the plan's stance, and the swing sole's landing height)
and from a :class:`~wbc.control.contact_observer.ContactObserver` on the
dynamics of the controller's previous tick and the torques it sent.
"""

from __future__ import annotations

import numpy as np

from ..model.description import SIDES
from .contact_observer import ContactObserver
from .estimator import Estimate, StateEstimator
from .measurement import SensorReadings
from .outputs import ControlOutput
from .settings import EstimatorConfig
from .timing import TickTimer
from .walking_controller import WalkingController


class SensedController:
    """A walking controller fed by a state estimator.

    Args:
        controller: The walking controller.
        estimator: The state estimator of the same robot.
        observer: The soles' loads from the dynamics, for a robot
            without ankle sensors (None: the kinematics alone).
        land_from_stance: Swings land at the plan's height above the
            stance sole's estimated pose (the estimate's floor), not at
            the plan's world height
            (:meth:`~wbc.control.walking_controller.WalkingController.
            land_relative_to_stance`; ``[controller.estimator]
            land_from_stance``; None: its default).
    """

    def __init__(self, controller: WalkingController,
                 estimator: StateEstimator,
                 observer: ContactObserver | None = None,
                 land_from_stance: bool | None = None):
        if land_from_stance is None:
            land_from_stance = EstimatorConfig().land_from_stance
        controller.land_relative_to_stance(land_from_stance)
        self.controller = controller
        self.estimator = estimator
        self.observer = observer
        self.estimate: Estimate | None = None
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from the walk's known start state ``q``, ``v``."""
        self.estimator.reset(q, v)
        self.controller.reset(q, v)
        if self.observer is not None:
            self.observer.reset()
        self.estimate = None
        self._last = None

    def _planned(self) -> dict[str, tuple[bool, float]]:
        """Per side: in the plan's stance, and its landing height.

        The height of the surface it lands on above the other sole's, in
        [m] (0 in stance).
        """
        state = self.controller.state
        out = {}
        swing = state.swing
        for side, other in zip(SIDES, SIDES[::-1]):
            if state.stance[side] or swing is None:
                out[side] = (True, 0.0)
            else:
                out[side] = (False, float(
                    swing.end[2] - state.anchor[other].translation[2]))
        return out

    def step(self, t: float, readings: SensorReadings) -> ControlOutput:
        """One tick on the readings: estimate, then control.

        Args:
            t: Time since the start of the plan, in [s].
            readings: The tick's sensor readings.
        """
        planned = (None if readings.wrenches is not None
                   else self._planned())
        observer = self.observer
        observed = (observer.normal_forces()
                    if observer is not None and self._last is not None
                    else None)
        est = self.estimator.update(readings, planned, observed)
        self.estimate = est
        if observer is not None and self._last is not None:
            # the previous tick's dynamics, before the controller's pass
            # moves its tick to the new estimate: read at the next tick
            v_prev, tau_prev = self._last
            observer.update(self.controller.tick, v_prev, est.v, tau_prev)
        out = self.controller.step(t, est.q, est.v, est.foot_forces)
        if observer is not None:
            self._last = (est.v, np.array(out.tau))
        return out

    def time_with(self, timer: TickTimer | None) -> None:
        """Time the controller's ticks with ``timer`` (None: untimed)."""
        self.controller.time_with(timer)


__all__ = ["SensedController"]
