"""wbc: whole-body walking control with an indirect ZMP controller."""

import os as _os

# A 1 kHz control loop wants its QP single-threaded: with OpenMP's default
# of one thread per core, ProxQP's parallel regions wait for a descheduled
# thread whenever the machine is busy (4-6 ms spikes measured on 2 cores).
_os.environ.setdefault("OMP_NUM_THREADS", "1")

from .com_reference import (  # noqa: E402
    BoundedComPlanner,
    ExactComReference,
    FourierComReference,
)
from .exceptions import (  # noqa: E402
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
from .footstep_plan import Foothold, Footstep, FootstepPlan  # noqa: E402
from .plant import ContactPlant  # noqa: E402
from .robot_model import RobotModel, known_robots, load_robot  # noqa: E402
from .task_space_qp import QpConfig, QpTargets, TaskSpaceQp  # noqa: E402
from .walking import WalkConfig, WalkResult, run_walk, simulate  # noqa: E402
from .walking_controller import (  # noqa: E402
    ControllerConfig,
    WalkingController,
)
from .zmp_controller import IndirectZmpController, gamma_min  # noqa: E402
from .zmp_reference import PeriodicZmpReference, PlanZmpReference  # noqa

__all__ = [
    "BoundedComPlanner",
    "ContactPlant",
    "ControllerConfig",
    "ExactComReference",
    "Foothold",
    "Footstep",
    "FootstepPlan",
    "FourierComReference",
    "IndirectZmpController",
    "PeriodicZmpReference",
    "PlanZmpReference",
    "QpConfig",
    "QpTargets",
    "TaskSpaceQp",
    "WalkConfig",
    "WalkResult",
    "WalkingController",
    "gamma_min",
    "run_walk",
    "simulate",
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
