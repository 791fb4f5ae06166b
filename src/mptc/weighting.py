"""The weighting stage: W of the stack cost G = 1/2 f_err^T W f_err (eq. 34) and its QP cost.

Chosen once per stack (:func:`make_weighting`):

* ``"pwow"`` (default) -- :class:`PWOW`, the Passivity Warranting Optimization Weight
  W = Lambda^-1 Psi, block W_k = psi_k M_k^-1 (eqs. 41, 45).
* ``"identity"`` -- :class:`IdentityWeighting`, W_k = psi_k I on the task forces (the paper's
  "arbitrary W", eq. 40).
* ``"acceleration"`` -- :class:`AccelerationWeighting`, W_k = psi_k M_k^-2: identity
  weighting of the task *acceleration* residuals, the classic Inverse Dynamics / TSID cost.
* an SPD matrix (n_T,all x n_T,all) -- :class:`MatrixWeighting`, a user weighting in
  task-force space over all rows in stack order.

Each gives :meth:`Weighting.matrix` (W at one tick) and :meth:`Weighting.qp_cost`, the cost
of the QP of eq. (50) over u with tau = U u: H = 2 (T U)^T W (T U) + R, g = -2 (T U)^T W f_des
(the cost doubled, same minimiser; R the QP's regularisation).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mptc.errors import ConfigurationError, GainError
from mptc.formulation import regularise
from mptc.linalg import eye

if TYPE_CHECKING:
    from mptc.solvers.actuation import Actuation
    from mptc.stack import StackedTerms

NAMES = ("pwow", "identity", "acceleration")


class Weighting:
    """A weighting of the task-force residual (module docstring)."""

    name: str = ""

    def matrix(self, st: StackedTerms) -> np.ndarray:
        """W (n_T,all x n_T,all) at this tick."""
        raise NotImplementedError

    def qp_cost(
        self, st: StackedTerms, act: Actuation, eps: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(H, g) of eq. (50), regularised (module docstring)."""
        W, T, f = self.matrix(st), st.T, st.f_des
        plain = act.n_base == 0 and act.L.shape[0] == 0  # U = I: T_u = T
        if not plain:
            out = st.backend.qp_cost(T, act.U, W, f, eps)  # the same products, compiled
            if out is not None:
                return out
        Tu = T if plain else T.dot(act.U)  # T_u = T U (eq. 24)
        TuW = Tu.T.dot(W)
        H = TuW.dot(Tu)
        H += H.T  # 2 H, exactly symmetric
        g = TuW.dot(f)
        g *= -2.0
        if eps > 0.0:  # the QP's regularisation (mptc.formulation.regularise, the only rule)
            H = regularise(H, g, None, eps_floor=eps).H
        return H, g

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class PWOW(Weighting):
    """W_k = psi_k M_k^-1 = psi_k J_k M^-1 J_k^T (eq. 41)."""

    name = "pwow"

    def matrix(self, st: StackedTerms) -> np.ndarray:
        return st.ts.Li * st.layout.psi_mask

    def qp_cost(
        self, st: StackedTerms, act: Actuation, eps: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """On the compiled backend, from the Cholesky factors Lc_k of Li_k: H = 2 B^T B,
        B_k = sqrt(psi_k) Lc_k^-1 J_k M^-1 U (T^T W T = sum psi_k J_k^T M_k J_k M^-1 ...),
        without forming T^T W T; else the generic products."""
        Lc = st.ts.Lc
        out = None
        if Lc is not None:
            out = st.backend.qp_cost_pwow(
                st.ts.JMinv, Lc, st.layout.sizes, st.layout.psi_rows, act.L, act.n_base,
                st.f_des, eps,
            )  # fmt: skip
        return out if out is not None else super().qp_cost(st, act, eps)


class IdentityWeighting(Weighting):
    """W_k = psi_k I (eq. 40)."""

    name = "identity"

    def matrix(self, st: StackedTerms) -> np.ndarray:
        return st.layout.psi_mask * eye(st.layout.n)


class AccelerationWeighting(Weighting):
    """W_k = psi_k M_k^-2: the acceleration residual a = M_k^-1 f weighted by psi_k I."""

    name = "acceleration"

    def matrix(self, st: StackedTerms) -> np.ndarray:
        Li = st.ts.Li
        return Li.dot(Li) * st.layout.psi_mask


class MatrixWeighting(Weighting):
    """A user SPD matrix W over all task rows in stack order (task-force space)."""

    name = "matrix"

    def __init__(self, W: object) -> None:
        try:
            if isinstance(W, (str, bytes)) or np.asarray(W).dtype.kind not in "biufO":
                raise TypeError
            arr = np.array(W, dtype=float)
        except (TypeError, ValueError):
            raise GainError(
                f"user weighting matrix must be a square SPD matrix of numbers, got {W!r:.200}"
            ) from None
        if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
            raise GainError(f"user weighting matrix must be square, got shape {arr.shape}")
        if not np.isfinite(arr).all():
            raise GainError("user weighting matrix has non-finite entries")
        if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12):
            raise GainError("user weighting matrix must be symmetric")
        try:
            lowest = np.linalg.eigvalsh(0.5 * (arr + arr.T))[0]
        except np.linalg.LinAlgError:
            lowest = np.nan
        if not lowest > 0:
            raise GainError("user weighting matrix must be positive definite")
        arr.setflags(write=False)
        self.W = arr

    def check_size(self, n: int) -> None:
        """GainError unless W fits a stack of n rows."""
        if self.W.shape != (n, n):
            raise GainError(
                f"user weighting matrix must be {n}x{n} (the stack's rows), got {self.W.shape}"
            )

    def matrix(self, st: StackedTerms) -> np.ndarray:
        self.check_size(st.layout.n)
        return self.W

    def __repr__(self) -> str:
        return f"MatrixWeighting({self.W.shape[0]}x{self.W.shape[1]})"


def make_weighting(spec: str | np.ndarray | Weighting) -> Weighting:
    """A :class:`Weighting` from a name of :data:`NAMES`, an SPD matrix or a Weighting."""
    if isinstance(spec, Weighting):
        return spec
    if isinstance(spec, str):
        kinds: dict[str, type[Weighting]] = {
            "pwow": PWOW,
            "identity": IdentityWeighting,
            "acceleration": AccelerationWeighting,
        }
        if spec not in kinds:
            raise ConfigurationError(
                f"unknown weighting {spec!r}; use one of {', '.join(NAMES)} or an SPD matrix"
            )
        return kinds[spec]()
    return MatrixWeighting(spec)
