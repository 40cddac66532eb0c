"""A task-space QP with the biped's tasks, as the walking controller has it.

For the tests of the QP, its tasks and its fallback: :class:`BipedQp` is
a :class:`~wbc.control.task_space_qp.TaskSpaceQp` with the
:class:`~wbc.control.biped_tasks.BipedTasks` added to it (``biped``).
"""

from wbc.control.biped_tasks import BipedTasks
from wbc.control.settings import QpConfig
from wbc.control.task_space_qp import TaskSpaceQp


class BipedQp(TaskSpaceQp):
    """A :class:`TaskSpaceQp` with :class:`BipedTasks` (``biped``).

    The QP takes every setting; the tests' are the declared QP weights,
    a 1 ms period, no armature and ProxQP unless given.
    """

    def __init__(self, robot, config=None, *, dt=1e-3, armature=0.0,
                 backend="proxqp"):
        super().__init__(robot, config if config is not None
                         else QpConfig(), dt=dt, armature=armature,
                         backend=backend)
        self.biped = BipedTasks(self)
