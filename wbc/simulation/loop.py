"""The closed loop: a walking controller against the contact plant.

:func:`simulate` runs a controller (:class:`Controller`, the interface
:class:`~wbc.control.walking_controller.WalkingController` offers)
against a plant (:class:`~wbc.simulation.plants.Plant`), one control tick
at a time, records every tick with a
:class:`~wbc.simulation.run_file.Recorder` and stops at a fall
(:class:`FallDetector`). When the controller or the plant raises, the
ticks recorded so far stay in the recorder passed in.

What the controller measures is made in one place: with the state
source ``true``, :func:`_measurement` (the plant's state, with optional
noise on the joints, and its contact forces: a :class:`Measurement`)
handed to :meth:`Controller.step`; with ``estimated`` (``sensors``
given), the robot's sensor models
(:class:`~wbc.simulation.sensors.SensorModel`) read the plant and only
their :class:`~wbc.control.measurement.SensorReadings` reach the
controller (a :class:`SensedController`, e.g.
:class:`~wbc.control.sensed_controller.SensedController`, which
estimates its state from them). Either way the recorder keeps the
plant's true state, and the estimate beside it.

While the loop runs, Python's garbage collector collects its young
generations only (:func:`young_collections_only`): a full collection
walks every object the process holds, some 10-30 ms once the walk's
plans and records have piled up, far longer than a tick.
"""

from __future__ import annotations

import gc
import math
import time
from collections import deque
from contextlib import contextmanager
from typing import (
    Any,
    Callable,
    Iterator,
    NamedTuple,
    Protocol,
    runtime_checkable,
)

import numpy as np

from ..control.estimator import Estimate
from ..control.measurement import SensorReadings
from ..control.outputs import ControlOutput
from ..control.timing import TickTimer
from ..exceptions import InvalidConfig
from ..geometry import tilt_of_quaternion
from .plants import Plant
from .run_file import Recorder
from .sensors import SensorModel

#: Where the controller's state comes from: the plant's (``true``, for
#: judging the controller apart from its estimator) or the robot's
#: sensors' through the state estimator (``estimated``).
TRUE_STATE = "true"
STATE_SOURCES = (TRUE_STATE, "estimated")
#: The state source of a walk, a push and a campaign trial unless told.
DEFAULT_STATE = "estimated"


class Controller(Protocol):
    """What the loop needs of a controller.

    As :class:`~wbc.simulation.plants.Plant` is what it needs of a plant;
    :class:`~wbc.control.walking_controller.WalkingController` offers it.
    """

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from the measured state ``q`` (nq,), ``v`` (nv,)."""

    def step(self, t: float, q: np.ndarray, v: np.ndarray,
             contact_forces: np.ndarray) -> ControlOutput:
        """One tick on a :class:`Measurement`'s fields; the torques."""

    def time_with(self, timer: TickTimer | None) -> None:
        """Time the parts of each tick with ``timer`` (None: untimed)."""


@runtime_checkable
class SensedController(Protocol):
    """What the loop needs of a controller on sensor readings alone.

    Told from a :class:`Controller` by its ``estimate``.
    """

    estimate: Estimate | None  # the last step's (None before one)

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from the walk's known start state."""

    def step(self, t: float, readings: SensorReadings) -> ControlOutput:
        """One tick on the readings; the torques."""

    def time_with(self, timer: TickTimer | None) -> None:
        """Time the parts of each tick with ``timer``."""


class Measurement(NamedTuple):
    """What the controller measures at a tick.

    Attributes:
        q: Configuration, shape (nq,).
        v: Velocity, shape (nv,).
        contact_forces: World-frame forces at the sole corners (left
            corners then right), in [N]. Shape (P, 3).
    """

    q: np.ndarray
    v: np.ndarray
    contact_forces: np.ndarray


class FallDetector:
    """Base below a fraction of its start height, or tilt too large.

    Args:
        base_height0: Base height at the start, in [m].
        min_height_ratio: Fall below this fraction of ``base_height0``.
        max_tilt: Fall beyond this tilt of the base z axis, in [rad].
    """

    def __init__(self, base_height0: float, min_height_ratio: float = 0.6,
                 max_tilt: float = math.radians(30.0)):
        self.h0 = base_height0
        self.ratio = min_height_ratio
        self.max_tilt = max_tilt

    def check(self, q: np.ndarray) -> str:
        """Reason of a fall, or an empty string."""
        if q[2] < self.ratio * self.h0:
            return (f"base height {q[2]:.3f} m below "
                    f"{self.ratio:.0%} of its start {self.h0:.3f} m")
        tilt = tilt_of_quaternion(q[3:7])
        if tilt > self.max_tilt:
            return (f"base tilt {math.degrees(tilt):.1f} deg over "
                    f"{math.degrees(self.max_tilt):.0f} deg")
        return ""


class StateNoise(NamedTuple):
    """Gaussian noise on the joint state the controller measures.

    The plant's own state is untouched: only the copy given to the
    controller is perturbed, by independent zero-mean normal draws on
    every joint position and velocity at every tick (the free-flyer part
    of ``q`` and ``v`` is left exact).

    Attributes:
        q_std: Standard deviation on joint positions, in [rad].
        v_std: Standard deviation on joint velocities, in [rad/s].
        seed: Seed of the generator (``numpy.random.default_rng``).
    """

    q_std: float = 0.0
    v_std: float = 0.0
    seed: int = 0

    def active(self) -> bool:
        """Whether any noise is added."""
        return self.q_std > 0.0 or self.v_std > 0.0


def control_ticks(duration: float, control_dt: float,
                  plant_dt: float) -> tuple[int, int]:
    """Control ticks of a run and plant substeps per tick.

    Args:
        duration: Simulated time, in [s].
        control_dt: Control period, in [s]; a multiple of ``plant_dt``.
        plant_dt: Plant time step, in [s].

    Returns:
        ``(n_ticks, substeps)``: ticks at ``0, control_dt, ...,
        duration`` and plant steps per tick.

    Raises:
        InvalidConfig: ``control_dt`` is not a multiple of ``plant_dt``.
    """
    sub = int(round(control_dt / plant_dt))
    if sub < 1 or abs(sub * plant_dt - control_dt) > 1e-9:
        raise InvalidConfig(
            f"control_dt {control_dt} s must be a multiple of the plant's "
            f"dt {plant_dt} s")
    return int(round(duration / control_dt)) + 1, sub


#: Collections of the middle generation between two automatic full ones
#: while :func:`young_collections_only` holds: never, in practice.
NO_FULL_COLLECTION = 2**30


@contextmanager
def young_collections_only() -> Iterator[None]:
    """Python's collector without its automatic full collections.

    The young generations are still collected as usual (0.1-0.3 ms each,
    rare: a tick allocates few container objects); the oldest one, whose
    collection walks everything the process holds, only when the block
    ends (one full collection then, outside the loop), the thresholds
    restored. Reference cycles that reach the oldest generation during
    the block wait until then.
    """
    threshold = gc.get_threshold()
    gc.set_threshold(threshold[0], threshold[1], NO_FULL_COLLECTION)
    try:
        yield
    finally:
        gc.set_threshold(*threshold)
        if gc.isenabled():
            gc.collect()


def simulate(controller: Controller | SensedController, plant: Plant,
             duration: float, *, control_dt: float | None = None,
             progress: bool = False,
             on_tick: Callable[[int, dict[str, np.ndarray]], None]
             | None = None,
             recorder: Recorder | None = None,
             noise: StateNoise | None = None,
             torque_delay: int = 0,
             timer: TickTimer | None = None,
             sensors: SensorModel | None = None,
             ) -> tuple[dict[str, np.ndarray], str]:
    """Run the closed loop from the plant's current state.

    The recorder holds the plant's true state; with ``noise`` the
    controller sees a perturbed copy of it, and with ``torque_delay`` the
    plant applies, during tick ``i``, the torques the controller computed
    at tick ``i - torque_delay`` (the first torques before that). The
    external wrench recorded at tick ``i`` is the plant's applied
    wrench (about the world origin) averaged over the tick's substeps.

    Args:
        controller: The walking controller (reset on the plant's state).
        plant: The contact plant, already reset.
        duration: Simulated time, in [s].
        control_dt: Control period, a multiple of ``plant.dt``; default
            ``plant.dt``.
        progress: Show a progress bar.
        on_tick: Called after each control tick with the tick index and
            the recorder's arrays (e.g. a live viewer).
        recorder: Empty recorder of at least the run's ticks, e.g. to
            keep what was recorded when the loop raises; default a new
            one.
        noise: Gaussian noise on the measured joint state; default none.
        torque_delay: Delay of the torques, in [ticks] (>= 0).
        timer: Times the parts of each tick (:mod:`wbc.control.timing`):
            given to the controller for the run, and charged by the loop
            with ``reset`` (before the first tick) and ``plant_step``
            (the tick's plant steps); default untimed.
        sensors: The robot's sensors on the plant: the state source is
            then ``estimated`` and ``controller`` a
            :class:`SensedController` given only their readings (no
            ``noise``); None: the controller measures the plant's state.

    Returns:
        ``(log, fall_reason)``: the per-tick log and an empty string, or
        the reason of the fall that stopped the run.

    Raises:
        InvalidConfig: ``control_dt`` is not a multiple of ``plant.dt``,
            the log would be too large, ``recorder`` does not fit, or
            ``controller`` is not of the state source's interface.
        WbcError: Raised by the controller (e.g. ``QpInfeasible``) or the
            plant (e.g. ``SimulationDiverged``); the ticks recorded until
            then stay in ``recorder``.
    """
    dt = plant.dt
    control_dt = control_dt or dt
    n, sub = control_ticks(duration, control_dt, dt)
    robot = plant.robot
    n_points = plant.contact_points.shape[0]
    if sensors is not None and noise is not None and noise.active():
        raise InvalidConfig(
            "Expected state noise or sensors, not both: the sensors' noise "
            "is their [sensors] table's")
    if recorder is None:
        recorder = Recorder(n, robot.nq, robot.nv, n_points,
                            estimated=sensors is not None)
    else:
        got = (recorder.capacity, recorder.arrays["q"].shape[1],
               recorder.arrays["contact_points"].shape[1])
        if recorder.i or got[0] < n or got[1:] != (robot.nq, n_points):
            raise InvalidConfig(
                f"Expected an empty recorder of >= {n} ticks, nq = "
                f"{robot.nq}, {n_points} contact points; got {got[0]} "
                f"ticks ({recorder.i} used), nq = {got[1]}, {got[2]} "
                f"points")
    if not (isinstance(torque_delay, int) and torque_delay >= 0):
        raise InvalidConfig(
            f"Expected a torque delay in ticks >= 0, got {torque_delay!r}")
    if isinstance(controller, SensedController) != (sensors is not None):
        want = ("SensedController (the sensors given)" if sensors is not None
                else "Controller (no sensors given)")
        raise InvalidConfig(
            f"Expected a {want}, got a {type(controller).__name__}")
    rec = recorder
    q, v = plant.q, plant.v
    if timer is not None:
        controller.time_with(timer)
    t0 = time.perf_counter()
    controller.reset(q, v)
    if sensors is not None:
        sensors.reset(q, v)
    if timer is not None:
        timer.record("reset", time.perf_counter() - t0)
    measure = _measurement(noise, robot.nq, robot.nv)
    # the tick's measurement (the robot's side: sensors or the plant's
    # state, not timed as the controller's) and its control on it, on the
    # state source (narrowed once)
    sensed: SensedController | None = None
    sense: Callable[[float, np.ndarray, np.ndarray, np.ndarray], Any]
    control: Callable[[float, Any], ControlOutput]
    if isinstance(controller, SensedController):
        sensed = on_readings = controller
        assert sensors is not None  # paired above
        model = sensors

        def sense(t: float, q: np.ndarray, v: np.ndarray,
                  forces: np.ndarray) -> SensorReadings:
            return model.read(t, q, v, plant.contact_points, forces)

        def control(t: float, readings: Any) -> ControlOutput:
            return on_readings.step(t, readings)
    else:
        on_state = controller

        def sense(t: float, q: np.ndarray, v: np.ndarray,
                  forces: np.ndarray) -> Measurement:
            return measure(q, v, forces)

        def control(t: float, m: Any) -> ControlOutput:
            return on_state.step(t, m.q, m.v, m.contact_forces)
    delayed: deque[np.ndarray] = deque(maxlen=torque_delay + 1)
    falls = FallDetector(float(q[2]))
    forces = plant.contact_forces
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n, unit="tick", desc="walk", mininterval=0.5)
    reason = ""
    with young_collections_only():
        try:
            for i in range(n):
                t = i * control_dt
                measured = sense(t, q, v, forces)
                t0 = time.perf_counter()
                out = control(t, measured)
                tick = time.perf_counter() - t0
                points = plant.contact_points
                rec.add(t, q, v, out, points, forces, plant.measured_zmp(),
                        tick)
                if sensed is not None:
                    est = sensed.estimate
                    assert est is not None  # set by the step
                    rec.add_estimate(est.q, est.v, est.contact, est.trusted)
                if on_tick is not None:
                    on_tick(i, rec.arrays)
                if not delayed:  # before the first delayed torques arrive
                    delayed.extend([out.tau] * torque_delay)
                delayed.append(out.tau)
                tau = delayed[0]
                wrench = np.zeros(6)
                t0 = time.perf_counter()
                for _ in range(sub):
                    res = plant.step(tau)
                    wrench += plant.external_wrench
                if timer is not None:
                    timer.record("plant_step", time.perf_counter() - t0)
                rec.arrays["external_wrench"][rec.i - 1] = wrench / sub
                q, v, forces = res.q, res.v, res.contact_forces
                if bar is not None:
                    bar.update(1)
                reason = falls.check(q)
                if reason:
                    reason = f"fell at t = {t:.3f} s: {reason}"
                    break
        finally:
            if bar is not None:
                bar.close()
            if timer is not None:
                controller.time_with(None)
    return rec.trimmed(), reason


def _measurement(noise: StateNoise | None, nq: int, nv: int
                 ) -> Callable[[np.ndarray, np.ndarray, np.ndarray],
                               Measurement]:
    """What the controller measures.

    The state, exact or with noise on the joints, and the contact forces.
    """
    if noise is None or not noise.active():
        return Measurement
    if not (math.isfinite(noise.q_std) and math.isfinite(noise.v_std)
            and noise.q_std >= 0 and noise.v_std >= 0):
        raise InvalidConfig(
            f"Expected finite noise standard deviations >= 0, got "
            f"q_std = {noise.q_std}, v_std = {noise.v_std}")
    rng = np.random.default_rng(noise.seed)

    def measure(q: np.ndarray, v: np.ndarray, forces: np.ndarray
                ) -> Measurement:
        q_meas, v_meas = q.copy(), v.copy()
        q_meas[7:] += noise.q_std * rng.standard_normal(nq - 7)
        v_meas[6:] += noise.v_std * rng.standard_normal(nv - 6)
        return Measurement(q_meas, v_meas, forces)

    return measure
