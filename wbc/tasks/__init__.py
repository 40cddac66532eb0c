"""Tasks of the task-space QP."""
