"""Control: ZMP controller, tasks, task-space QP, walking controller."""
