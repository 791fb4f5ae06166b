"""mptc: Modular Passive Tracking Control for whole-body torque control on Pinocchio.

Quick start::

    from mptc import robots, JointTask, CartesianTask, MPTCLaw, TaskStack, Controller
    model = robots.load("panda")
    stack = TaskStack(model, weighting="pwow")
    stack.add(CartesianTask(model, "panda_hand", axes=["x", "y", "z"]), MPTCLaw(K=500, D=50))
    stack.add(JointTask(model, model.joint_names), MPTCLaw(K=20, D=2), weight=0.1)
    tau = Controller(stack).compute(q, v, t).tau
"""

from mptc import errors, references, robots
from mptc.controller import Controller, ControlResult, QPController
from mptc.granularity import fully_coupled, fully_decoupled, with_law
from mptc.laws import IDLaw, Law, MPTCLaw
from mptc.model import RobotModel
from mptc.solvers import PinvSolver, QPSolver
from mptc.stack import TaskStack
from mptc.tasks import CartesianTask, JointTask, PostureTask, RowBuffers, Task, TaskEval

__version__ = "0.2.0"

#: closed-loop runs need the simulator extras: imported on first use, not with ``import mptc``
_RUN_API = ("run_scenario", "load_run", "RunResult", "RunRecord")


def __getattr__(name: str) -> object:
    if name in _RUN_API:
        from mptc import run

        return getattr(run, name)
    raise AttributeError(f"module 'mptc' has no attribute {name!r}")


__all__ = [
    "run_scenario",
    "load_run",
    "RunResult",
    "RunRecord",
    "errors",
    "references",
    "robots",
    "RobotModel",
    "Task",
    "TaskEval",
    "RowBuffers",
    "JointTask",
    "PostureTask",
    "CartesianTask",
    "Law",
    "MPTCLaw",
    "IDLaw",
    "TaskStack",
    "Controller",
    "ControlResult",
    "QPController",
    "PinvSolver",
    "QPSolver",
    "fully_coupled",
    "fully_decoupled",
    "with_law",
]
