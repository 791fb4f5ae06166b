"""Tasks: one kind per module. A task knows its geometry and reference, not gains or weights."""

from mptc.tasks.base import Task, TaskEval
from mptc.tasks.cartesian import CartesianTask
from mptc.tasks.joint import JointTask, PostureTask

__all__ = ["Task", "TaskEval", "JointTask", "PostureTask", "CartesianTask"]
