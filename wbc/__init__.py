"""wbc: whole-body walking control with an indirect ZMP controller."""

# OMP_NUM_THREADS is defaulted to 1 by the ``wbc`` command (see
# wbc.app.cli.main); importing wbc leaves the process environment alone.

from .app.config import WalkConfig  # noqa: E402
from .app.walk import WalkResult, run_walk  # noqa: E402
from .control.settings import ControllerConfig, QpConfig  # noqa: E402
from .control.task_space_qp import TaskSpaceQp  # noqa: E402
from .control.walking_controller import WalkingController  # noqa: E402
from .control.zmp_controller import IndirectZmpController, gamma_min  # noqa: E402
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
from .model.robot import RobotModel, known_robots, load_robot  # noqa: E402
from .planning.com_reference import (  # noqa: E402
    BoundedComPlanner,
    ExactComReference,
    FourierComReference,
)
from .planning.footstep_plan import Foothold, Footstep, FootstepPlan  # noqa: E402
from .planning.zmp_reference import PeriodicZmpReference, PlanZmpReference  # noqa
from .simulation.loop import simulate  # noqa: E402
from .simulation.plant import ContactPlant  # noqa: E402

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
