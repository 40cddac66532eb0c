"""Configuration of a walk: what to walk and how to simulate it.

:class:`WalkConfig` checks itself when built (types, ranges, gait, control
period, controller overrides, and the gain condition (19) on the robot's
nominal CoM height), so the Python API and ``wbc walk`` fail the same way
before any model is built; the ``[controller]`` overrides are resolved
there, once, into the typed :class:`ControllerConfig` the walk carries
(:meth:`WalkConfig.controller_config`). :func:`read_config_file` reads the
``--config`` file of ``wbc walk``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..control.settings import GAIN_KEYS, ControllerConfig
from ..exceptions import InvalidConfig
from ..model.robot import find_description
from ..planning.footstep_plan import FootstepPlan
from ..planning.gaits import MIN_STEPS
from ..planning.velocity import VelocityCommand
from ..schema import check_fields, declared_default, load_toml, parse, setting
from ..simulation.loop import DEFAULT_STATE, STATE_SOURCES
from ..simulation.plant_base import PlantSettings
from ..simulation.plants import ENGINES
from ..simulation.sensors import sensor_periods
from ..terrain import TerrainConfig

GAITS = ("straight", "turn", "in-place", "paper", "velocity")
#: Gaits whose length is a step count (the others take a duration).
STEPPED_GAITS = tuple(MIN_STEPS)
#: Stepping time of the in-place and velocity gaits when none is given,
#: in [s].
DEFAULT_DURATION = 20.0
#: Heading change of the turn gait when none is given, in [rad].
DEFAULT_TURN_ANGLE = math.pi / 2
#: Largest swing-foot clearance, as a share of the leg's length (hip to
#: ankle, straight; :func:`~wbc.model.reach.leg_length`): a swing ankle
#: that high under a hip at about 0.9 of the leg's length folds the knee
#: by some 130 deg, the end of a walking leg's range (Talos 0.35 m).
MAX_STEP_HEIGHT_SHARE = 0.5


#: The :class:`WalkConfig` fields that scale the sensor models
#: (:meth:`~wbc.model.sensor_specs.SensorsTable.scaled`).
SENSOR_SCALES = ("sensor_noise_scale", "sensor_bias_scale",
                 "sensor_latency")
#: Keys of the Gaussian noise on the true state (:class:`~wbc.simulation.
#: loop.StateNoise`): meaningless on the estimate, whose sensors are noisy.
TRUE_STATE_NOISE = ("noise_q", "noise_v")


@dataclass(frozen=True)
class PlantTable:
    """``[plant]`` of a ``--config`` file: which plant steps the robot.

    Attributes:
        engine: ``pinocchio`` (wbc's contact plant) or ``mujoco``.
    """

    engine: str = setting("pinocchio", choices=ENGINES)


@dataclass(frozen=True)
class StateTable:
    """``[state]`` of a ``--config`` file: what the controller measures.

    Attributes:
        source: ``true`` (the plant's state) or ``estimated`` (the
            robot's sensors through the state estimator).
    """

    source: str = setting(DEFAULT_STATE, choices=STATE_SOURCES)


@dataclass(frozen=True)
class ConfigFile:
    """Schema of the ``wbc walk --config`` file.

    A ``[controller]`` table (with ``[controller.qp]``), keys of
    :class:`ControllerConfig`, a ``[plant]`` table (:class:`PlantTable`)
    and a ``[terrain]`` table (:class:`~wbc.terrain.TerrainConfig`).
    """

    controller: dict[str, Any] = setting(default_factory=dict)
    plant: PlantTable | None = None
    terrain: TerrainConfig | None = None
    state: StateTable | None = None


#: Push points named by their role, accepted by every command: the key of
#: the robot description's frame each one stands for.
FRAME_ALIASES = {"pelvis": "base_frame", "base": "base_frame",
                 "torso": "torso_frame"}

#: Largest push accepted, as the velocity change it gives the whole robot
#: (impulse / mass), in [m/s]: 3.75 times the 0.8 m/s IHMC's Atlas
#: recovers from; beyond it a walk is not a push-recovery experiment.
MAX_PUSH_DELTA_V = 3.0


def push_frame(description: Any, name: str) -> str:
    """The frame a push names: an alias resolved, or the name itself.

    Args:
        description: The robot's
            :class:`~wbc.model.robot.RobotDescription`.
        name: ``""`` or ``pelvis``/``base`` (the base frame), ``torso``
            (the description's torso frame), or a frame name.
    """
    key = FRAME_ALIASES.get(name or "pelvis")
    return getattr(description, key) if key else name


@dataclass(frozen=True)
class Push:
    """A horizontal push on a frame of the robot during a walk.

    A world-frame force of ``impulse / duration`` along the heading
    ``direction_deg`` (0 = +x forward, 90 = +y left), held ``duration``
    seconds from ``t`` (see
    :meth:`~wbc.simulation.plant.ContactPlant.add_external_wrench`).

    Attributes:
        t: Start of the push, in [s].
        impulse: Impulse, in [N.s].
        direction_deg: Direction in the horizontal plane, in [deg].
        duration: How long the force is held, in [s].
        frame: Frame pushed (at its origin); empty: the robot's base
            frame (the pelvis).
    """

    t: float = setting(ge=0.0)
    impulse: float = setting(ge=0.0)
    direction_deg: float = setting(0.0)
    duration: float = setting(0.1, gt=0.0)
    frame: str = ""

    def __post_init__(self) -> None:
        """Check the fields (as a parsed table would be)."""
        check_fields(self, source="Push")

    def force(self) -> tuple[float, float, float]:
        """The world-frame force, in [N]."""
        a = math.radians(self.direction_deg)
        f = self.impulse / self.duration
        return (f * math.cos(a), f * math.sin(a), 0.0)

    @staticmethod
    def from_text(text: str) -> Push:
        """Parse ``T:IMPULSE:DIRECTION_DEG[:DURATION[:FRAME]]``.

        Raises:
            InvalidConfig: Wrong number of fields or a wrong value.
        """
        parts = text.split(":")
        if not 3 <= len(parts) <= 5:
            raise InvalidConfig(
                f"push: expected T:IMPULSE:DIRECTION_DEG[:DURATION[:FRAME]]"
                f", got {text!r}")
        names = ("t", "impulse", "direction_deg", "duration")
        values: dict[str, Any] = {}
        for name, part in zip(names, parts[:4]):
            try:
                values[name] = float(part)
            except ValueError:
                raise InvalidConfig(
                    f"push {text!r} {name}: expected a number, got "
                    f"{part!r}") from None
        if len(parts) == 5:
            values["frame"] = parts[4]
        try:
            return Push(**values)
        except InvalidConfig as exc:
            raise InvalidConfig(f"push {text!r}: {exc}") from None


def read_config_file(path: str | Path) -> ConfigFile:
    """Read and parse a ``--config`` file, once.

    Its ``[plant]`` and ``[terrain]`` tables are parsed into their types;
    its ``[controller]`` table is kept as given: the overrides of the
    robot's own settings, resolved (and checked) once by
    :class:`WalkConfig` over the robot description's table.

    Args:
        path: The TOML file.

    Raises:
        InvalidConfig: Missing file, invalid TOML, an unknown table, or a
            wrong value in ``[plant]`` or ``[terrain]`` (the message names
            the file, table and key).
    """
    return parse(ConfigFile, load_toml(path), source=str(path))


@dataclass(frozen=True)
class WalkConfig:
    """What to walk and how to simulate it.

    Checked when built (and by :func:`dataclasses.replace`): a wrong
    value raises :class:`~wbc.exceptions.InvalidConfig`, gains outside
    (19) :class:`~wbc.exceptions.InvalidGains`, an unknown robot
    :class:`~wbc.exceptions.UnknownRobot`.

    Attributes:
        robot: Robot description name.
        gait: One of ``straight``, ``turn``, ``in-place``, ``paper``,
            ``velocity`` (ignored when ``plan`` is given).
        steps: Number of steps (straight, turn, paper; None: 10, or for
            the turn the robot's ``[walking] max_turn_per_step``; at least
            :data:`~wbc.planning.gaits.MIN_STEPS`, and for the turn as
            many as its angle needs). On a terrain the straight gait takes
            the steps the terrain needs: leave it None.
        step_length: Step length, in [m] (straight, paper; None: the
            robot's ``[walking] step_length``, else 0.25).
        single_support: Swing duration, in [s] (straight, turn, in
            place; None: the robot's ``[walking] single_support``, else
            0.8).
        double_support: Double-support duration between steps, in [s]
            (None: the robot's ``[walking] double_support``, else 0.3).
        step_height: Swing-foot clearance, in [m] (None: the robot's
            ``[walking] step_height``, else the controller's default);
            overrides ``controller`` ``step_height``.
        turn_angle: Total heading change of the turn gait, in [rad]
            (None: :data:`DEFAULT_TURN_ANGLE`; the other gaits refuse
            one).
        duration: Stepping duration of the in-place gait, in [s]; the
            velocity gait's walk lasts this long (then ``settle_time``)
            (None: :data:`DEFAULT_DURATION`; the gaits of a step count
            refuse one).
        commands: ``(t, VelocityCommand)`` pairs of the velocity gait:
            the command from t in [s] on (before the first: standing).
        plan: A custom footstep plan (overrides gait).
        dt: Plant time step, in [s] (default the plants' own,
            :class:`~wbc.simulation.plant_base.PlantSettings`).
        control_dt: Control period, in [s]; a multiple of ``dt``
            (plant substeps; default the plant's time step).
        mu: Ground friction coefficient of the plant (default the
            plants' own; a walk needs friction: > 0).
        settle_time: Time simulated at rest after the plan ends, in [s].
        controller: Controller setting overrides, a ``[controller]``
            table (see :class:`~wbc.control.settings.ControllerConfig`).
        config_file: File the overrides were read from, named in error
            messages (empty: given from Python).
        pushes: Pushes applied during the walk.
        noise_q: Std of the Gaussian noise on the measured joint
            positions, in [rad].
        noise_v: Std of the Gaussian noise on the measured joint
            velocities, in [rad/s].
        noise_seed: Seed of that noise.
        torque_delay: Delay of the torques applied by the plant, in
            [ticks] of the control period.
        plant: Plant engine, ``pinocchio`` (wbc's contact plant) or
            ``mujoco`` (see :func:`~wbc.simulation.plants.make_plant`).
        terrain: The ground the robot walks on, a ``[terrain]`` table
            (default flat; both plants simulate it). The straight gait
            follows it; the turn, in-place and paper gaits refuse one.
        state: What the controller measures: ``true`` (the plant's
            state) or ``estimated`` (the robot's ``[sensors]`` through
            :class:`~wbc.control.estimator.StateEstimator`).
        sensor_noise_scale: Factor on the sensors' white noises and bias
            random walks (``estimated`` only; the estimator keeps the
            description's noise model), see
            :meth:`~wbc.model.sensor_specs.SensorsTable.scaled`.
        sensor_bias_scale: Factor on the sensors' constant biases (the
            IMU's start biases, the force/torque offsets; ``estimated``
            only).
        sensor_latency: Latency added to every sensor's, in [s]
            (``estimated`` only; rounded to each sensor's samples).
    """

    robot: str = "talos_reduced"
    gait: str = setting("straight", choices=GAITS)
    steps: int | None = setting(None, ge=min(MIN_STEPS.values()))
    step_length: float | None = setting(None, ge=0.0)
    single_support: float | None = setting(None, gt=0.0)
    double_support: float | None = setting(None, gt=0.0)
    step_height: float | None = setting(None, gt=0.0)
    turn_angle: float | None = None
    duration: float | None = setting(None, gt=0.0)
    plan: FootstepPlan | None = None
    dt: float = setting(declared_default(PlantSettings, "dt"), gt=0.0)
    control_dt: float = setting(declared_default(PlantSettings, "dt"),
                                gt=0.0)
    mu: float = setting(declared_default(PlantSettings, "mu"), gt=0.0)
    settle_time: float = setting(1.0, ge=0.0)
    controller: dict[str, Any] = setting(default_factory=dict)
    config_file: str = ""
    pushes: tuple[Push, ...] = ()
    commands: tuple[tuple[float, VelocityCommand], ...] = ()
    noise_q: float = setting(0.0, ge=0.0)
    noise_v: float = setting(0.0, ge=0.0)
    noise_seed: int = setting(0, ge=0)
    torque_delay: int = setting(0, ge=0)
    plant: str = setting("pinocchio", choices=ENGINES)
    terrain: TerrainConfig = setting(default_factory=TerrainConfig)
    state: str = setting(DEFAULT_STATE, choices=STATE_SOURCES)
    sensor_noise_scale: float = setting(1.0, ge=0.0)
    sensor_bias_scale: float = setting(1.0, ge=0.0)
    sensor_latency: float = setting(0.0, ge=0.0)

    def __post_init__(self) -> None:
        """Check every field, the robot's tables and the gains (19).

        Raises:
            InvalidConfig: Wrong type or value (InvalidGains: gains outside
                (19), InvalidRobotDescription: a bad robot file).
            UnknownRobot: No description of that name.
        """
        check_fields(self)
        self._check_gait_options()
        self._check_sensor_scales()
        for item in self.commands:
            if not (isinstance(item, tuple) and len(item) == 2
                    and isinstance(item[1], VelocityCommand)
                    and isinstance(item[0], (int, float))
                    and math.isfinite(item[0]) and item[0] >= 0.0):
                raise InvalidConfig(
                    f"WalkConfig commands: expected (t >= 0 s, "
                    f"VelocityCommand) pairs, got {item!r}", key="commands")
        if self.gait == "velocity" and self.plan is None \
                and not self.commands:
            raise InvalidConfig(
                "WalkConfig commands: the velocity gait needs at least one "
                "command (wbc walk --command T:VX,VY,WZ)", key="commands")
        self._check_commands()
        sub = round(self.control_dt / self.dt)
        if sub < 1 or abs(sub * self.dt - self.control_dt) > 1e-9:
            raise InvalidConfig(
                f"WalkConfig control_dt: expected a multiple of dt = "
                f"{self.dt:g} s, got {self.control_dt:g} s",
                key="control_dt")
        object.__setattr__(self, "_controller_config",
                           self._resolve_controller())

    def _check_sensor_scales(self) -> None:
        """Sensor scales on the estimate only, state noise on the truth.

        Raises:
            InvalidConfig: A sensor scale or latency away from its
                default with ``state = "true"`` (no sensor is read), or
                ``noise_q`` / ``noise_v`` with ``state = "estimated"``.
        """
        keys: tuple[str, ...]
        if self.state == "estimated":
            keys, why = TRUE_STATE_NOISE, (
                "the joint-state noise is of the true state only (the "
                "sensors have their own: sensor_noise_scale)")
        else:
            keys, why = SENSOR_SCALES, (
                "the sensors are read on the estimated state only")
        for name in keys:
            value = getattr(self, name)
            if value != declared_default(WalkConfig, name):
                raise InvalidConfig(
                    f"WalkConfig {name}: {why}, got {value:g} with state "
                    f"'{self.state}'", key=name)

    def _check_commands(self) -> None:
        """Velocity commands: only for the velocity gait, in time order.

        Raises:
            InvalidConfig: Commands with another gait (or a custom plan),
                times not strictly increasing, a time at or after the
                walk's ``duration``, or on a terrain a lateral, turning or
                backward command.
        """
        if not self.commands:
            return
        if self.gait != "velocity" or self.plan is not None:
            what = "a custom plan" if self.plan is not None \
                else f"the {self.gait} gait"
            raise InvalidConfig(
                f"WalkConfig commands: velocity commands drive the velocity "
                f"gait only (--gait velocity), got {len(self.commands)} "
                f"with {what}", key="commands")
        times = [float(t) for t, _ in self.commands]
        for a, b in zip(times, times[1:]):
            if not b > a:
                raise InvalidConfig(
                    f"WalkConfig commands: expected strictly increasing "
                    f"times, got {b:g} s after {a:g} s (a duplicate or out "
                    f"of order)", key="commands")
        if times[-1] >= self.stepping_duration:
            raise InvalidConfig(
                f"WalkConfig commands: expected every command before the "
                f"walk's duration {self.stepping_duration:g} s, got one at "
                f"{times[-1]:g} s (raise the duration)", key="commands")
        if self.terrain.kind != "flat":
            # the velocity gait's footholds are placed along the terrain
            # (+x), as the straight gait's (planning.velocity)
            for t, c in self.commands:
                if c.vy != 0.0 or c.wz != 0.0 or c.vx < 0.0:
                    raise InvalidConfig(
                        f"WalkConfig commands: on a terrain the velocity "
                        f"gait walks forward along it: expected "
                        f"T:VX,0,0 with VX >= 0, got "
                        f"'{t:g}:{c.vx:g},{c.vy:g},{c.wz:g}'",
                        key="commands")

    def _check_gait_options(self) -> None:
        """Each option the gait uses, and none it would ignore.

        Raises:
            InvalidConfig: A step count for a gait that takes a duration
                (or on a terrain), below the gait's minimum; a duration
                or a turn angle for a gait that does not use it; a
                terrain for a gait that cannot follow it (one line
                naming the field, as ``key``).
        """
        what = "a custom plan" if self.plan is not None \
            else f"the {self.gait} gait"
        stepped = self.plan is None and self.gait in STEPPED_GAITS
        terrain = self.terrain.kind != "flat"
        if self.steps is not None:
            if not stepped:
                raise InvalidConfig(
                    f"WalkConfig steps: {what} takes no step count "
                    + ("(its plan is given)" if self.plan is not None
                       else "(it steps for a duration)")
                    + f", got {self.steps}", key="steps")
            if self.gait == "straight" and terrain:
                raise InvalidConfig(
                    f"WalkConfig steps: on a terrain the straight gait "
                    f"takes as many steps as the terrain needs; leave it "
                    f"unset, got {self.steps}", key="steps")
            minimum = MIN_STEPS[self.gait]
            if self.steps < minimum:
                raise InvalidConfig(
                    f"WalkConfig steps: expected an integer >= {minimum} "
                    f"for the {self.gait} gait, got {self.steps}",
                    key="steps")
        if self.duration is not None and (stepped or self.plan is not None):
            raise InvalidConfig(
                f"WalkConfig duration: {what} lasts as long as its "
                + ("plan" if self.plan is not None else "steps")
                + f" (a duration is for the in-place and velocity gaits), "
                f"got {self.duration:g} s", key="duration")
        if self.turn_angle is not None and (
                self.plan is not None or self.gait != "turn"):
            raise InvalidConfig(
                f"WalkConfig turn_angle: only the turn gait turns by an "
                f"angle, got {math.degrees(self.turn_angle):g} deg with "
                f"{what}", key="turn_angle")
        if terrain and self.plan is None and self.gait in (
                "turn", "in-place", "paper"):
            raise InvalidConfig(
                f"WalkConfig terrain: the {self.gait} gait walks on flat "
                f"ground only (the straight and velocity gaits follow a "
                f"terrain), got {self.terrain.kind}", key="terrain")

    def check_reach(self, robot: Any, controller: ControllerConfig) -> None:
        """The ranges that need the robot's model, before anything runs.

        The swing clearance (``step_height``, from this configuration,
        its ``controller`` table or the robot's ``[walking]`` table)
        within :data:`MAX_STEP_HEIGHT_SHARE` of the leg's length.

        Args:
            robot: The loaded :class:`~wbc.model.robot.RobotModel`.
            controller: This walk's controller settings.

        Raises:
            InvalidConfig: A value outside its range (``key`` names it).
        """
        from ..model.reach import leg_length

        length = leg_length(robot.model, robot.sole_frame_ids)
        top = MAX_STEP_HEIGHT_SHARE * length
        if controller.step_height > top:
            if self.step_height is not None:
                where = "WalkConfig step_height"
            elif "step_height" in self.controller:
                where = f"{self._source} [controller] step_height"
            else:
                where = (f"{robot.description.path} [walking] "
                         "step_height")
            raise InvalidConfig(
                f"{where}: expected at most {top:.3g} m for {robot.name} "
                f"(half its {length:.3g} m leg, hip to ankle: the reach "
                f"of a swing), got {controller.step_height:g} m",
                key="step_height")

    @property
    def stepping_duration(self) -> float:
        """:attr:`duration`, or :data:`DEFAULT_DURATION`, in [s]."""
        return DEFAULT_DURATION if self.duration is None else self.duration

    @property
    def turn(self) -> float:
        """:attr:`turn_angle`, or :data:`DEFAULT_TURN_ANGLE`, in [rad]."""
        return DEFAULT_TURN_ANGLE if self.turn_angle is None \
            else self.turn_angle

    def controller_overrides(self) -> dict[str, Any]:
        """:attr:`controller` with :attr:`step_height` when it is set."""
        table = dict(self.controller)
        if self.step_height is not None:
            table["step_height"] = self.step_height
        return table

    @property
    def _source(self) -> str:
        return self.config_file or "WalkConfig.controller"

    def controller_config(self) -> ControllerConfig:
        """The controller settings of this walk, resolved when it was built.

        See :meth:`_resolve_controller`.
        """
        return self._controller_config  # type: ignore[attr-defined]

    def _resolve_controller(self) -> ControllerConfig:
        """The controller settings of this walk, gains checked.

        The robot description's settings updated by :attr:`controller`
        (see :meth:`ControllerConfig.for_description`), then checked
        against (19) with the robot's nominal CoM height
        (``[walking] com_height``); no model is built.

        Raises:
            InvalidConfig: Unknown key or wrong value, or the estimated
                state for a robot without a ``[sensors]`` table.
            InvalidGains: Gains outside (19), unless
                ``check_gain_condition = false``.
        """
        desc = find_description(self.robot)
        if self.state == "estimated" and desc.sensors is None:
            raise InvalidConfig(
                f"WalkConfig state: robot '{self.robot}' has no [sensors] "
                f"table in {desc.path} (the estimate reads them; state "
                f"'true', --state true, runs on the plant's state)",
                key="state")
        if self.state == "estimated" and desc.sensors is not None:
            try:
                sensor_periods(desc.sensors, self.control_dt)
            except InvalidConfig as exc:
                raise InvalidConfig(
                    f"WalkConfig control_dt: {desc.path} {exc} (the "
                    f"estimate reads every sample of its sensors; state "
                    f"'true' runs at any control tick)",
                    key="control_dt") from None
        cfg = ControllerConfig.for_description(
            desc, self.controller_overrides(), source=self._source)
        if any(k in self.controller for k in GAIN_KEYS):
            source = self._source
        elif any(k in desc.controller for k in GAIN_KEYS):
            source = str(desc.path)
        else:
            source = "defaults"
        cfg.check_gains(desc.walking_limits.com_height, source=source)
        return cfg
