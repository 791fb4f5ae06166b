"""What a solver returns: u = [tau_j; wrenches], tau = U u, and how the solve went."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mptc.solvers.actuation import Actuation


@dataclass
class Solution:
    """One solve. ``tau`` (nv) the generalized force, ``tau_j`` (n_act) the joint torques,
    ``wrenches`` the contact wrenches (contact frames, in the solver's contact order),
    ``status`` "ok" or "failed (...)" (what was commanded instead), ``regularization`` rho of
    the pseudo-inverse (0 when exact, eq. 36)."""

    tau: np.ndarray
    tau_j: np.ndarray
    wrenches: list[np.ndarray] = field(default_factory=list)
    status: str = "ok"
    regularization: float = 0.0
    u: np.ndarray | None = None
    actuation: Actuation | None = field(default=None, repr=False)

    @property
    def U(self) -> np.ndarray:
        """U of eq. (48) (formed on first access)."""
        assert self.actuation is not None, "a pseudo-inverse solution has no actuation map"
        return self.actuation.U
