"""wbc: whole-body walking control with an indirect ZMP controller."""

from .exceptions import (
    InvalidConfig,
    InvalidFootstepPlan,
    InvalidGains,
    InvalidRobotDescription,
    InvalidState,
    QpInfeasible,
    RobotDataMissing,
    RobotFell,
    UnknownRobot,
    WbcError,
)
from .robot_model import RobotModel, known_robots, load_robot

__all__ = [
    "InvalidConfig",
    "InvalidFootstepPlan",
    "InvalidGains",
    "InvalidRobotDescription",
    "InvalidState",
    "QpInfeasible",
    "RobotDataMissing",
    "RobotFell",
    "RobotModel",
    "UnknownRobot",
    "WbcError",
    "known_robots",
    "load_robot",
]
