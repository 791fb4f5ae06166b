"""Tasks: one kind per module. A task knows its geometry and reference, not gains or weights."""

from mptc.tasks.base import RowBuffers, Task, TaskEval
from mptc.tasks.cartesian import CartesianTask
from mptc.tasks.com import CoMTask
from mptc.tasks.joint import JointTask, PostureTask
from mptc.tasks.momentum import AngularMomentumTask

__all__ = [
    "Task",
    "TaskEval",
    "RowBuffers",
    "JointTask",
    "PostureTask",
    "CartesianTask",
    "CoMTask",
    "AngularMomentumTask",
]
