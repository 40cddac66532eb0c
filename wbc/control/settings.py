"""Settings of the controller: QP weights and gains, walking controller.

Frozen dataclasses declared with :func:`wbc.schema.setting`: the
``[controller]`` table of a robot description or of ``wbc walk --config``
and its sub-tables (``[controller.qp]``, one per recovery behaviour and
``[controller.step_adaptation]``) are parsed into them by
:func:`wbc.schema.parse` (types and ranges checked, unknown keys
rejected), and so are values given from Python (checked in
``__post_init__``). A key of the flat ``[controller]`` table that moved
into a sub-table is refused with its new place (:data:`MOVED`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

from ..exceptions import InvalidConfig, InvalidGains, InvalidRobotDescription
from ..geometry import GRAVITY
from ..model.robot import RobotDescription, RobotModel
from ..schema import check_fields, parse, setting
from .zmp_controller import gamma_min as _gamma_min
from .zmp_controller import zeta_range

QP_BACKENDS = ("proxqp", "daqp_core", "daqp")
#: ProxQP's primal infeasibility tolerance (``[controller.qp]
#: eps_primal_inf``): how closely a certificate of infeasibility must hold
#: before ProxQP reports one. At ProxQP's own default, 1e-4, it reported
#: feasible problems of the walks infeasible (17 of walk (a)'s 7101 ticks
#: on the estimate, 144 of a pushed walk's 5451), each then solved again
#: from scratch: the longest ticks.
PROXQP_EPS_PRIMAL_INF = 1e-8
GAIN_KEYS = ("gamma", "zeta", "alpha", "check_gain_condition")



@dataclass(frozen=True)
class QpConfig:
    """Weights and gains of the task-space QP (``[controller.qp]``).

    Gains are PD gains on task errors (``kp`` in [1/s^2], ``kd`` in
    [1/s]); weights are dimensionless relative weights; all finite and
    >= 0. ``mu`` is the friction coefficient used by the controller,
    horizons are in [s], ``eps_abs`` is the QP solver's absolute tolerance
    (ProxQP's, and DAQP's primal tolerance in the core),
    ``max_iter`` its iteration limit and ``eps_primal_inf`` ProxQP's
    primal infeasibility tolerance (:data:`PROXQP_EPS_PRIMAL_INF`).
    ``w_swing_orientation`` weighs the swing sole task's rotation rows
    (None: ``w_swing``, like its position rows).
    """

    w_com: float = setting(1e4, ge=0.0)
    w_swing: float = setting(1e4, ge=0.0)
    w_swing_orientation: float | None = setting(None, ge=0.0)
    w_torso: float = setting(50.0, ge=0.0)
    w_base: float = setting(50.0, ge=0.0)
    w_posture: float = setting(0.1, ge=0.0)
    w_angular_momentum: float = setting(0.1, ge=0.0)
    w_force: float = setting(1e-4, ge=0.0)
    w_load: float = setting(1e-2, ge=0.0)
    w_inertial_torque: float = setting(30.0, ge=0.0)
    kp_com: float = setting(100.0, ge=0.0)
    kd_com: float = setting(20.0, ge=0.0)
    kp_swing: float = setting(900.0, ge=0.0)
    kd_swing: float = setting(60.0, ge=0.0)
    kp_torso: float = setting(100.0, ge=0.0)
    kd_torso: float = setting(20.0, ge=0.0)
    kp_posture: float = setting(25.0, ge=0.0)
    kd_posture: float = setting(10.0, ge=0.0)
    kd_angular_momentum: float = setting(10.0, ge=0.0)
    kp_contact: float = setting(0.0, ge=0.0)
    kd_contact: float = setting(20.0, ge=0.0)
    mu: float = setting(0.6, gt=0.0)
    position_limit_horizon: float = setting(0.1, ge=0.0)
    velocity_limit_horizon: float = setting(0.02, ge=0.0)
    eps_abs: float = setting(1e-6, gt=0.0)
    max_iter: int = setting(200, ge=1)
    eps_primal_inf: float = setting(PROXQP_EPS_PRIMAL_INF, gt=0.0)

    def __post_init__(self) -> None:
        """Check types and ranges (see :func:`wbc.schema.check_fields`)."""
        check_fields(self, table="controller.qp")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *,
                     source: str = "") -> "QpConfig":
        """Parse a ``[controller.qp]`` table over the defaults.

        Args:
            values: The table.
            source: File named in error messages.

        Raises:
            InvalidConfig: Unknown key, wrong type or value out of range.
        """
        return parse(cls, values, source=source, table="controller.qp")


@dataclass(frozen=True)
class AngularMomentumConfig:
    r"""The angular-momentum recovery (``[controller.angular_momentum]``).

    While the horizontal centroidal angular momentum :math:`L` exceeds
    the deadband :math:`|L_0|`, the ZMP input of (18) is clamped so that
    the ZMP plus the offset of the moment :math:`-k_L (L - L_0)` stays in
    the support polygon (see "Saturation" in ``docs/paper.md`` and
    :class:`~wbc.control.recovery.AngularMomentumOffset`).

    Attributes:
        enabled: Damp the angular momentum through the contact moment.
        gain: :math:`k_L`, in [1/s].
        deadband: :math:`|L_0|`, horizontal centroidal angular momentum
            left alone, in [kg m^2/s].
        max_offset: Largest ZMP offset of that moment, in [m].
    """

    enabled: bool = True
    gain: float = setting(5.0, ge=0.0)
    deadband: float = setting(5.0, ge=0.0)
    max_offset: float = setting(0.05, ge=0.0)

    def __post_init__(self) -> None:
        """Check types and ranges (see :func:`wbc.schema.check_fields`)."""
        check_fields(self, table="controller.angular_momentum")


@dataclass(frozen=True)
class OrientationRecoveryConfig:
    """The torso orientation recovery (``[controller.orientation_recovery]``).

    Attributes:
        weight: Weight of the torso and base orientation tasks on ticks
            where the measured capture point is inside the support
            polygon; outside it they keep their ``[controller.qp]``
            weights, which leave the QP the hip strategy. 0: off (the
            ``qp`` weights on every tick). Dimensionless. See
            :class:`~wbc.control.recovery.OrientationRecovery`.
    """

    weight: float = setting(500.0, ge=0.0)

    def __post_init__(self) -> None:
        """Check types and ranges (see :func:`wbc.schema.check_fields`)."""
        check_fields(self, table="controller.orientation_recovery")


@dataclass(frozen=True)
class ServoLagConfig:
    r"""A lag put into the robot's CoM servo (``[controller.servo_lag]``).

    Attributes:
        time_constant: :math:`\tau`, in [s] (0: none): the CoM task
            tracks :math:`c_l` with :math:`\tau \dot c_l = c_d - c_l`
            instead of the desired CoM :math:`c_d`, the servo-lag model of
            ERRATA 8 (experiments; :class:`~wbc.control.recovery.ServoLag`).
    """

    time_constant: float = setting(0.0, ge=0.0, le=1.0)

    def __post_init__(self) -> None:
        """Check types and ranges (see :func:`wbc.schema.check_fields`)."""
        check_fields(self, table="controller.servo_lag")


@dataclass(frozen=True)
class QpRecoveryConfig:
    """What a failed QP leads to (``[controller.qp_recovery]``).

    Attributes:
        max_failures: Consecutive ticks tolerated with neither the full
            nor the reduced (fallback) QP solved, the last torques held,
            before giving up (:class:`~wbc.control.recovery.QpRecovery`).
    """

    max_failures: int = setting(20, ge=0)

    def __post_init__(self) -> None:
        """Check types and ranges (see :func:`wbc.schema.check_fields`)."""
        check_fields(self, table="controller.qp_recovery")


@dataclass(frozen=True)
class StepAdaptationConfig:
    r"""The step adapter (``[controller.step_adaptation]``).

    See :mod:`~wbc.control.step_adaptation`.

    Attributes:
        enabled: Move the next footholds (and shorten the swing) when the
            measured capture point leaves what the support can recover;
            a recovery step from standing.
        threshold: Capture-point error that triggers a step, as a
            fraction of the distance from the reference ZMP to the
            support polygon's edge in the error's direction.
        min_error: Smallest capture-point error that triggers a step, in
            [m].
        min_swing_time: Shortest remaining swing after a step adaptation
            shortens it, in [s].
        recovery_single_support: Swing duration of a recovery step, in
            [s].
        recovery_double_support: Weight shift before a recovery step from
            standing and the double support after it, in [s].
        recovery_speed_up: A recovery step from standing swings faster
            (down to ``min_swing_time``) when its foothold is beyond reach
            at ``recovery_single_support`` (swing speed-up).
        recovery_reach: A step the adapter moves may reach the robot's
            ``[walking] max_recovery_step_length`` (the whole leg);
            off: the plan's ``max_step_length``, like a planned step.
        max_swing_speed: Largest average horizontal speed of an adapted
            swing (distance left over time left), in [m/s]; 0 (default):
            no limit.
        timing_lag: An adapted foothold that is reached sooner (or later)
            than planned moves back by the reference capture point's
            travel over the time skipped (never back along the error),
            and when the whole shift is refused, the shift across the
            error is kept whole while the one along it is cut. Off: the
            plan's footholds move by the grown error alone, and a refused
            shift is cut as a whole.
        measured_growth: In single support, the stance ankle's share in
            an adapted step's prediction (what the sole holds of the
            error: ``ANKLE_SHARE`` of its room) is cut to what the error's
            measured growth shows it holds,
            :math:`(e - \dot e / \omega_n) \cdot e / |e|` (the error
            rate low-passed over ``GROWTH_TIME``, restarted with each
            plan), never more than the model's share.
    """

    enabled: bool = True
    threshold: float = setting(0.6, gt=0.0, le=10.0)
    min_error: float = setting(0.02, ge=0.0)
    min_swing_time: float = setting(0.25, gt=0.0)
    recovery_single_support: float = setting(0.5, gt=0.0)
    recovery_double_support: float = setting(0.1, gt=0.0)
    recovery_speed_up: bool = False
    recovery_reach: bool = True
    max_swing_speed: float = setting(0.0, ge=0.0)
    timing_lag: bool = True
    measured_growth: bool = True

    def __post_init__(self) -> None:
        """Check types and ranges (see :func:`wbc.schema.check_fields`)."""
        check_fields(self, table="controller.step_adaptation")


#: Keys of the flat ``[controller]`` table that moved into a sub-table:
#: old key -> (sub-table, key there).
MOVED: dict[str, tuple[str, str]] = {
    "angular_momentum_recovery": ("angular_momentum", "enabled"),
    "angular_momentum_gain": ("angular_momentum", "gain"),
    "angular_momentum_deadband": ("angular_momentum", "deadband"),
    "angular_momentum_max_offset": ("angular_momentum", "max_offset"),
    "orientation_recovery_weight": ("orientation_recovery", "weight"),
    "com_servo_lag": ("servo_lag", "time_constant"),
    "max_qp_failures": ("qp_recovery", "max_failures"),
    "step_adaptation": ("step_adaptation", "enabled"),
    "adaptation_threshold": ("step_adaptation", "threshold"),
    "adaptation_min_error": ("step_adaptation", "min_error"),
    "min_swing_time": ("step_adaptation", "min_swing_time"),
    "recovery_single_support": ("step_adaptation",
                                "recovery_single_support"),
    "recovery_double_support": ("step_adaptation",
                                "recovery_double_support"),
    "recovery_speed_up": ("step_adaptation", "recovery_speed_up"),
    "recovery_reach": ("step_adaptation", "recovery_reach"),
    "max_swing_speed": ("step_adaptation", "max_swing_speed"),
    "adaptation_timing_lag": ("step_adaptation", "timing_lag"),
    "adaptation_measured_growth": ("step_adaptation", "measured_growth"),
}


def _refuse_moved(table: Mapping[str, Any], source: str,
                  error: type[InvalidConfig]) -> None:
    """Raise on the first key of ``table`` that moved (see :data:`MOVED`).

    ``step_adaptation`` is both a moved key (a boolean) and the name of
    its sub-table (a table): only the former is refused.
    """
    if not isinstance(table, Mapping):
        return  # parse() says what a table must be
    for key, value in table.items():
        if key in MOVED and not isinstance(value, Mapping):
            sub, new = MOVED[key]
            where = f"{source} [controller]" if source else "[controller]"
            raise error(f"{where} {key}: moved to [controller.{sub}] {new}",
                        file=source, table="controller", key=key)


@dataclass(frozen=True)
class EstimatorConfig:
    """The state estimator's settings (``[controller.estimator]``).

    The sensors' own noise comes from the description's ``[sensors]``;
    these are the filter's models of what the sensors do not say
    (:class:`~wbc.control.estimator.StateEstimator`).

    Attributes:
        contact_noise: White noise density of a stance sole's velocity
            (the contact's slip model), in [m/s/sqrt(Hz)].
        kinematic_noise: Standard deviation of a sole's position from
            the encoders (link lengths, joint flexibility), in [m].
        initial_position: Standard deviation of the start position, [m].
        initial_velocity: Of the start velocity, in [m/s].
        initial_tilt: Of the start roll and pitch, in [rad].
        initial_yaw: Of the start yaw, in [rad].
        initial_gyro_bias: Of the gyroscope's start bias about the
            horizontal axes, in [rad/s].
        initial_yaw_rate_bias: Of its start bias about the vertical (the
            yaw rate's), in [rad/s]: gravity does not show it, so the
            filter learns it from the soles' contact points alone, and a
            prior wider than the gyroscope's own bias lets their
            sub-millimetre disagreements steer the yaw (and, through it,
            the position far from the start).
        initial_accel_bias: Of the accelerometer's start bias, [m/s^2].
        contact_force: Normal force on an ankle sensor above which its
            foot is in contact, as a fraction of the robot's weight.
        contact_height: Without foot force sensors: a swing sole within
            this height above its landing surface is in contact, in [m],
            once the dynamics also show its load (``observer_force``).
        observer_gain: Without foot force sensors: bandwidth of the
            contact observer's filter on the dynamics' residual
            (:mod:`~wbc.control.contact_observer`), in [1/s].
        observer_force: Without foot force sensors: the observed
            vertical force on a landing sole above which it is in
            contact, as a fraction of the robot's weight.
        slip_speed: A stance sole whose kinematic velocity (the IMU's
            velocity predicted were the sole still, against the filter's)
            disagrees by more than this is not trusted, in [m/s].
        slip_gate: A stance sole's innovation beyond this Mahalanobis
            distance squared (chi-square, 3 degrees of freedom) is not
            trusted.
        land_from_stance: Swings land at the plan's height above the
            stance sole's estimated pose, not at the plan's world height
            (:meth:`~wbc.control.gait_state.GaitState.
            land_relative_to_stance`): the estimate's height drift then
            neither delays nor hastens a touchdown.
    """

    contact_noise: float = setting(0.01, gt=0.0)
    kinematic_noise: float = setting(0.003, gt=0.0)
    initial_position: float = setting(1e-3, gt=0.0)
    initial_velocity: float = setting(1e-2, gt=0.0)
    initial_tilt: float = setting(1e-2, gt=0.0)
    initial_yaw: float = setting(1e-3, gt=0.0)
    initial_gyro_bias: float = setting(1e-2, gt=0.0)
    initial_yaw_rate_bias: float = setting(1e-3, gt=0.0)
    initial_accel_bias: float = setting(0.1, gt=0.0)
    contact_force: float = setting(0.1, gt=0.0, le=1.0)
    contact_height: float = setting(0.005, gt=0.0)
    observer_gain: float = setting(100.0, gt=0.0)
    observer_force: float = setting(0.03, gt=0.0, le=1.0)
    slip_speed: float = setting(0.15, gt=0.0)
    slip_gate: float = setting(16.27, gt=0.0)
    land_from_stance: bool = setting(True)

    def __post_init__(self) -> None:
        """Check types and ranges (see :func:`wbc.schema.check_fields`)."""
        check_fields(self, table="controller.estimator")


@dataclass(frozen=True)
class ControllerConfig:
    r"""Settings of the walking controller (``[controller]``).

    Attributes:
        gamma: Indirect ZMP controller gain gamma of (18), in [1/s].
        zeta: Damping ratio zeta of (18).
        alpha: Parameter alpha of the gain condition (19).
        check_gain_condition: Reject gains outside (19) (only sufficient:
            set False to opt out explicitly).
        clamp_zmp_to_support: Keep the commanded ZMP inside the support
            polygon (see
            :class:`~wbc.control.zmp_controller.IndirectZmpController`).
        initial_com_offset: Start of the desired CoM generator and of the
            ZMP/CoM references relative to the real CoM (x, y), in [m]:
            an initial CoM error :math:`e_c(0)`. Default zero.
        step_height: Swing-foot clearance, in [m].
        terrain_com_lowering: How much lower the CoM walks on terrain
            than at rest (a deeper crouch: the trailing leg reaches the
            lower tread), in [m]; not used on the floor.
        swing_heel_off: Heel-off of the terrain swings, in [rad]: the
            sole pitches toe-down about its toe edge while
            it lifts and flattens again before it comes down
            (:class:`~wbc.planning.swing_foot.TerrainSwing`), so that the
            trailing ankle does not bend to its limit; not used on the
            floor.
        terrain_step_down_dip: How far the CoM dips on a step down, as a
            fraction of the support level's height above the lower sole
            (1: the level reaches the lower sole at touchdown, then
            returns over the double support; see
            :class:`~wbc.planning.com_reference.ComHeightReference`).
        touchdown_force: Normal force on the swing foot that confirms a
            touchdown, as a fraction of the robot's weight.
        early_touchdown_phase: Fraction of the swing after which an
            early contact is accepted.
        max_touchdown_delay: Longest wait for a late touchdown, in [s].
        descent_speed: Speed at which a late swing foot keeps going down,
            in [m/s].
        armature: Joint armature of the controller's model, in [kg m^2]
            (must match the plant's).
        qp_backend: ``"proxqp"`` (default), ``"daqp_core"`` (DAQP in the
            compiled core) or ``"daqp"`` (DAQP's Python package), see
            :mod:`wbc.control.qp_backends`.
        qp: Weights and gains of the task-space QP.
        replan_window: Length of the ZMP correction that starts a
            replanned CoM reference at the current state, in [s] (see
            :class:`~wbc.planning.dcm.OnlineComPlanner`).
        generator_anti_windup: While the ZMP of (18) is clamped, restart
            the desired CoM generator (16) at the real CoM state every
            tick (see "Saturation" in ``docs/paper.md``).
        generator_bound: While the ZMP of (18) is clamped, keep the
            desired CoM generator's state (16) between the real CoM's
            and the reference's, axis by axis, position and velocity
            (see "Saturation" in ``docs/paper.md``).
        angular_momentum: The angular-momentum recovery.
        orientation_recovery: The torso orientation recovery.
        servo_lag: A lag put into the CoM servo (experiments).
        qp_recovery: What a failed QP leads to.
        step_adaptation: The step adapter.
        estimator: The state estimator (used when the state is
            estimated from the sensors).
    """

    gamma: float = setting(10.0, gt=0.0)
    zeta: float = setting(0.707, gt=0.0)
    alpha: float = setting(1.0, gt=0.0)
    check_gain_condition: bool = True
    clamp_zmp_to_support: bool = True
    initial_com_offset: tuple[float, float] = setting(
        (0.0, 0.0), check=(lambda o: max(map(abs, o)) <= 0.2,
                           "an offset of at most 0.2 m per axis"))
    step_height: float = setting(0.05, gt=0.0)
    terrain_com_lowering: float = setting(0.05, ge=0.0, le=0.3)
    terrain_step_down_dip: float = setting(1.0, ge=0.0, le=1.0)
    swing_heel_off: float = setting(0.25, ge=0.0, le=0.6)
    touchdown_force: float = setting(0.05, gt=0.0, le=1.0)
    early_touchdown_phase: float = setting(0.8, ge=0.0, le=1.0)
    max_touchdown_delay: float = setting(0.15, ge=0.0)
    descent_speed: float = setting(0.1, ge=0.0)
    armature: float = setting(0.0, ge=0.0)
    qp_backend: str = setting("proxqp", choices=QP_BACKENDS)
    qp: QpConfig = setting(default_factory=QpConfig)
    replan_window: float = setting(0.4, gt=0.0, le=5.0)
    generator_anti_windup: bool = False
    generator_bound: bool = True
    angular_momentum: AngularMomentumConfig = setting(
        default_factory=AngularMomentumConfig)
    orientation_recovery: OrientationRecoveryConfig = setting(
        default_factory=OrientationRecoveryConfig)
    servo_lag: ServoLagConfig = setting(default_factory=ServoLagConfig)
    qp_recovery: QpRecoveryConfig = setting(
        default_factory=QpRecoveryConfig)
    step_adaptation: StepAdaptationConfig = setting(
        default_factory=StepAdaptationConfig)
    estimator: EstimatorConfig = setting(default_factory=EstimatorConfig)

    def __post_init__(self) -> None:
        """Check types and ranges (see :func:`wbc.schema.check_fields`)."""
        check_fields(self, table="controller")

    @classmethod
    def for_description(cls, desc: RobotDescription,
                        overrides: Mapping[str, Any] | None = None, *,
                        source: str = "") -> "ControllerConfig":
        """Defaults, updated by the robot's tables, then by overrides.

        Needs only the parsed description (no model is built). The
        robot's ``[walking] step_height`` and ``[actuators] armature`` are
        used unless its ``[controller]`` table sets them; the
        ``[controller]`` table and ``overrides`` use the same keys, with
        sub-tables (``qp`` for QP weights, one per recovery behaviour,
        ``step_adaptation``) merged key by key.

        Args:
            desc: The robot description.
            overrides: A ``[controller]`` table of overrides.
            source: Where ``overrides`` come from, for error messages.

        Raises:
            InvalidConfig: Unknown key, a key that moved into a sub-table
                (:data:`MOVED`), wrong type or value out of range
                (InvalidRobotDescription for the robot's own table).
        """
        cfg = cls()
        if desc.walking_limits.step_height is not None:
            cfg = replace(cfg, step_height=desc.walking_limits.step_height)
        cfg = replace(cfg, armature=desc.actuators.armature)
        _refuse_moved(desc.controller, str(desc.path),
                      InvalidRobotDescription)
        cfg = parse(cls, desc.controller, source=str(desc.path),
                    table="controller", base=cfg,
                    error=InvalidRobotDescription)
        return cfg.updated(overrides or {}, source=source)

    @classmethod
    def for_robot(cls, robot: RobotModel,
                  overrides: Mapping[str, Any] | None = None, *,
                  source: str = "") -> "ControllerConfig":
        """:meth:`for_description` of ``robot.description``."""
        return cls.for_description(robot.description, overrides,
                                   source=source)

    def updated(self, table: Mapping[str, Any], *,
                source: str = "") -> "ControllerConfig":
        """Copy with the values of a ``[controller]`` table.

        Its sub-tables (``qp``, ``angular_momentum``, ...) are merged key
        by key.

        Raises:
            InvalidConfig: Unknown key, a key that moved into a sub-table
                (:data:`MOVED`), wrong type or value out of range.
        """
        _refuse_moved(table, source, InvalidConfig)
        return parse(type(self), table, source=source, table="controller",
                     base=self)

    def gamma_min(self, com_height: float) -> float:
        """gamma_min of (19) for a CoM height in [m], in [1/s]."""
        return _gamma_min(GRAVITY / com_height, self.zeta, self.alpha)

    def check_gains(self, com_height: float | None, *,
                    source: str = "") -> None:
        """Check the gains against the paper's condition (19).

        Nothing is checked when ``check_gain_condition`` is False (the
        explicit opt-out: (19) is only sufficient). Without a CoM height
        only the ranges of zeta and alpha are checked.

        Args:
            com_height: Nominal CoM height of the robot, in [m], or None.
            source: Where the gains come from, for error messages.

        Raises:
            InvalidGains: Gains outside (19); the message gives the gains,
                gamma_min and how to opt out.
        """
        if not self.check_gain_condition:
            return
        where = f"{source} [controller]" if source else "[controller]"
        opt_out = ("set check_gain_condition = false in [controller] to "
                   "opt out ((19) is only sufficient)")
        gains = (f"gamma = {self.gamma}, zeta = {self.zeta}, "
                 f"alpha = {self.alpha}")
        if not 0.0 < self.alpha < math.sqrt(3.0):
            raise InvalidGains(
                f"{where} alpha: gains outside (19): expected 0 < alpha < "
                f"sqrt(3) = {math.sqrt(3.0):.4f}, got {gains}; {opt_out}",
                file=source, table="controller", key="alpha")
        lo, hi = zeta_range(self.alpha)
        if not lo < self.zeta <= hi:
            raise InvalidGains(
                f"{where} zeta: gains outside (19): expected {lo:.4f} < "
                f"zeta <= {hi:g} for alpha = {self.alpha}, got {gains}; "
                f"{opt_out}", file=source, table="controller", key="zeta")
        if com_height is None:
            return
        gmin = self.gamma_min(com_height)
        if not self.gamma > gmin:
            raise InvalidGains(
                f"{where} gamma: gains outside (19): expected gamma > "
                f"gamma_min = {gmin:.4f} 1/s (omega2 = g / com_height = "
                f"{GRAVITY / com_height:.3f} 1/s^2, com_height = "
                f"{com_height} m), got {gains}; {opt_out}",
                file=source, table="controller", key="gamma")


__all__ = ["AngularMomentumConfig", "ControllerConfig", "EstimatorConfig",
           "GAIN_KEYS",
           "MOVED", "OrientationRecoveryConfig", "QP_BACKENDS", "QpConfig",
           "QpRecoveryConfig", "ServoLagConfig", "StepAdaptationConfig"]
