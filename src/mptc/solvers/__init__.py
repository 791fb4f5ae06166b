"""Solvers: the weighted pseudo-inverse (eq. 36) and the QP over torques and wrenches (eq. 50).

Each solver has ``solve(stacked_terms, dynamics_terms, t) -> Solution``; the QP builds its
problem (:meth:`QPSolver.build`) apart from solving it (one path per backend).
"""

from mptc.solvers.actuation import Actuation
from mptc.solvers.limits import JointLimits
from mptc.solvers.pinv import PinvSolver, tradeoff_matrix
from mptc.solvers.qp import BACKENDS, QPProblem, QPSolver
from mptc.solvers.solution import Solution

__all__ = [
    "Actuation",
    "BACKENDS",
    "JointLimits",
    "PinvSolver",
    "QPProblem",
    "QPSolver",
    "Solution",
    "tradeoff_matrix",
]
