"""Constraints of the task-space QP."""
