"""Configuration of a walk: what to walk and how to simulate it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..planning.footstep_plan import FootstepPlan

GAITS = ("straight", "turn", "in-place", "paper")


@dataclass
class WalkConfig:
    """What to walk and how to simulate it.

    Attributes:
        robot: Robot description name.
        gait: One of ``straight``, ``turn``, ``in-place``, ``paper``
            (ignored when ``plan`` is given).
        steps: Number of steps (straight, turn, paper).
        step_length: Step length, in [m] (straight, paper).
        turn_angle: Total heading change of the turn gait, in [rad].
        duration: Stepping duration of the in-place gait, in [s].
        plan: A custom footstep plan (overrides gait).
        dt: Plant time step, in [s].
        control_dt: Control period, in [s]; a multiple of ``dt``
            (plant substeps).
        mu: Ground friction coefficient of the plant.
        settle_time: Time simulated at rest after the plan ends, in [s].
        controller: Controller setting overrides (see
            :class:`~wbc.walking_controller.ControllerConfig`).
    """

    robot: str = "talos_reduced"
    gait: str = "straight"
    steps: int = 10
    step_length: float = 0.25
    turn_angle: float = math.pi / 2
    duration: float = 20.0
    plan: FootstepPlan | None = None
    dt: float = 1e-3
    control_dt: float = 1e-3
    mu: float = 0.8
    settle_time: float = 1.0
    controller: dict[str, Any] = field(default_factory=dict)
