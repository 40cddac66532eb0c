"""A campaign trial's setup, typed: its flat record is the trial's spec.

:class:`TrialSpec` declares every key of a trial specification with its
default; a spec is its :meth:`~TrialSpec.flat` record (hashed into the
trial's id by :func:`~wbc.app.campaign.spec.trial_id`), and
:meth:`~TrialSpec.of` reads a record back for the trial to run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

from ...exceptions import InvalidConfig
from ...schema import declared_default
from ...simulation.plant_base import PlantSettings
from ...simulation.survival import SurvivalRule
from ..config import WalkConfig


@dataclass(frozen=True)
class TrialSpec:
    """The setup of one campaign trial, typed; its flat record is its spec.

    A trial's specification is :meth:`flat` (a flat dict of JSON
    scalars, the record stored with its outcome), and its id a hash of
    that record (:func:`trial_id`); :meth:`of` reads a record back. The
    defaults here are the trial's (no push, nominal robot), and the
    campaign file's ``[walk]`` and ``[push]`` tables take theirs from
    them.

    Attributes:
        robot: Robot description name.
        scenario: ``walk`` or ``standing`` (see :class:`WalkTable`).
        steps: Steps of the straight walk.
        step_length: Step length, in [m].
        single_support: Swing duration, in [s].
        double_support: Double support between steps, in [s].
        standing_time: Initial double support of the standing plan, in
            [s].
        mu: Plant friction coefficient (default the plants').
        gamma: Controller gain gamma of (18), in [1/s] (None: the
            robot's).
        zeta: Controller damping zeta of (18) (None: the robot's).
        mass_scale: Factor on the plant robot's masses and inertias.
        torso_com_offset: Shift of the plant's torso CoM, in [m].
        noise_q: Std of the joint position noise, in [rad].
        noise_v: Std of the joint velocity noise, in [rad/s].
        torque_delay: Torque delay, in [ticks].
        seed: Seed of the state noise.
        push_phase: Phase of the push (empty: no push).
        push_direction_deg: World direction of the push, in [deg].
        push_impulse: Impulse, in [N.s].
        push_duration: How long the push is held, in [s].
        push_frame: Frame pushed (empty: the base).
        push_step: Step (1-based) of the walking phases.
        push_time: Start of a standing push, in [s].
        touchdown_delay: Delay of an ``after_touchdown`` push after the
            planned touchdown, in [s].
        horizon: Survival is judged at least this long after the push
            ends, in [s].
        max_tilt_deg: Survival: base tilt below this at the end, in [deg]
            (default :class:`~wbc.simulation.survival.SurvivalRule`'s).
        min_height_ratio: Survival: base height at least this fraction of
            its start at the end (default the rule's).
        engine: Plant engine.
        push_swing_fraction: Start of a ``swing`` push, as a fraction of
            the swing.
        push_direction: A direction named relative to the stance foot
            (empty: ``push_direction_deg`` as given).
        push_stance_foot: The stance foot that name refers to.
        state: What the controller measures: ``true`` or ``estimated``
            (see :class:`~wbc.app.config.WalkConfig`).
        sensor_noise_scale: Factor on the sensors' white noises and bias
            random walks (``estimated`` only).
        sensor_bias_scale: Factor on the sensors' constant biases
            (``estimated`` only).
        sensor_latency: Latency added to every sensor's, in [s]
            (``estimated`` only).
    """

    robot: str = "talos_reduced"
    scenario: str = "walk"
    steps: int = 4
    step_length: float = 0.2
    single_support: float = 0.8
    double_support: float = 0.3
    standing_time: float = 6.0
    mu: float = declared_default(PlantSettings, "mu")
    gamma: float | None = None
    zeta: float | None = None
    mass_scale: float = 1.0
    torso_com_offset: float = 0.0
    noise_q: float = 0.0
    noise_v: float = 0.0
    torque_delay: int = 0
    seed: int = 0
    push_phase: str = ""
    push_direction_deg: float = 0.0
    push_impulse: float = 0.0
    push_duration: float = 0.1
    push_frame: str = ""
    push_step: int = 3
    push_time: float = 1.0
    touchdown_delay: float = 0.05
    horizon: float = 2.0
    max_tilt_deg: float = declared_default(SurvivalRule, "max_tilt_deg")
    min_height_ratio: float = declared_default(SurvivalRule,
                                               "min_height_ratio")
    engine: str = "pinocchio"
    push_swing_fraction: float = 0.5
    push_direction: str = ""
    push_stance_foot: str = ""
    state: str = declared_default(WalkConfig, "state")
    sensor_noise_scale: float = declared_default(WalkConfig,
                                                 "sensor_noise_scale")
    sensor_bias_scale: float = declared_default(WalkConfig,
                                                "sensor_bias_scale")
    sensor_latency: float = declared_default(WalkConfig, "sensor_latency")

    def flat(self) -> dict[str, Any]:
        """The flat record: field -> value (what :func:`trial_id` hashes)."""
        return asdict(self)

    @classmethod
    def of(cls, spec: Mapping[str, Any] | TrialSpec) -> TrialSpec:
        """The typed setup of a flat record (its values as they are).

        Raises:
            InvalidConfig: A key that is no field of a trial's setup.
        """
        if isinstance(spec, TrialSpec):
            return spec
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(spec) - names)
        if unknown:
            raise InvalidConfig(
                f"trial spec: unknown keys {unknown}; expected keys among "
                f"{sorted(names)}")
        return cls(**spec)

    @property
    def survival(self) -> SurvivalRule:
        """The rule the trial is judged by."""
        return SurvivalRule(self.max_tilt_deg, self.min_height_ratio)


__all__ = ["TrialSpec"]
