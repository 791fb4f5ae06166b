"""Small dense linear algebra used every tick: damped SPD inverses and regularised solves.

Both helpers take a fast Cholesky path when a cheap bound proves the matrix well
conditioned, and an eigen-decomposition path otherwise. The damping switches on
continuously (no torque jump) as the smallest eigenvalue drops below ``eps_rel`` times
the largest, following the damped least-squares rule of Nakamura and Chiaverini:

    sigma / (sigma^2 + lambda^2),   lambda^2 = eps^2 (1 - (sigma_min / eps)^2)  if sigma_min < eps
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

#: relative eigenvalue floor below which a task inertia inverse is damped
TASK_INERTIA_EPS = 1e-8
#: relative eigenvalue floor below which the stack's normal matrix is regularised
STACK_EPS = 1e-9


#: eigenvalues below this fraction of the largest are round-off: treated as exact zeros
ROUNDOFF_REL = 1e-13


_EYE: dict[int, np.ndarray] = {}


def eye(n: int) -> np.ndarray:
    """A cached, read-only n x n identity (np.eye costs ~1 us per call on small sizes)."""
    out = _EYE.get(n)
    if out is None:
        out = np.eye(n)
        out.setflags(write=False)
        _EYE[n] = out
    return out


_dposv = lapack.dposv
_dpotrf = lapack.dpotrf
_dtrtri = lapack.dtrtri


def _cholesky_inverse(A: np.ndarray) -> np.ndarray | None:
    """A^-1 by Cholesky (LAPACK posv), or None when A is not numerically positive definite."""
    _, inv, info = _dposv(A, eye(A.shape[0]))
    return inv if info == 0 else None


def _trace(A: np.ndarray) -> float:
    """trace(A) as a Python float (cheaper than ndarray.trace on small matrices)."""
    return sum(A.diagonal().tolist())


def damped_spd_inverse(A: np.ndarray, eps_rel: float = TASK_INERTIA_EPS) -> tuple[np.ndarray, bool]:
    """Inverse of a symmetric positive semi-definite ``A``, damped near singularity.

    Returns ``(A_inv, damped)``. Where cond(A) < 1/eps_rel the result is the exact inverse;
    where A is rank deficient the singular directions get zero (as in a pseudo-inverse),
    with the damped least-squares blend in between. Never returns NaN or inf.
    """
    n = A.shape[0]
    inv = _cholesky_inverse(A)
    if inv is not None:
        # cond(A) <= trace(A) * trace(A^-1): proves good conditioning cheaply
        if _trace(A) * _trace(inv) * eps_rel < 1.0:
            return inv, False
    sigma, V = np.linalg.eigh(0.5 * (A + A.T))
    smax = max(float(sigma[-1]), 0.0)
    if smax == 0.0 or not np.isfinite(smax):
        return np.zeros((n, n)), True
    eps = eps_rel * smax
    sigma = np.where(sigma < ROUNDOFF_REL * smax, 0.0, sigma)
    smin = float(sigma[0])
    if smin >= eps:
        return (V / sigma) @ V.T, False
    lam2 = eps * eps * (1.0 - (smin / eps) ** 2)
    return (V * (sigma / (sigma * sigma + lam2))) @ V.T, True


def regularized_spd_solve(
    H: np.ndarray, rhs: np.ndarray, prior: np.ndarray, eps_rel: float = STACK_EPS
) -> tuple[np.ndarray, float]:
    """Minimise 1/2 x^T H x - rhs^T x + rho/2 |x - prior|^2 for a symmetric PSD ``H``.

    ``rho`` is 0 whenever cond(H) < 1/eps_rel (the exact solution H^-1 rhs is returned);
    it grows continuously to ``eps_rel * lambda_max(H)`` as H loses rank, so directions no
    row of H covers are pulled to ``prior`` instead of producing NaN/inf. Returns (x, rho).
    """
    inv = _cholesky_inverse(H)
    if inv is not None and _trace(H) * _trace(inv) * eps_rel < 1.0:
        return inv.dot(rhs), 0.0
    sigma, V = np.linalg.eigh(0.5 * (H + H.T))
    smax = max(float(sigma[-1]), 0.0)
    if smax == 0.0 or not np.isfinite(smax):
        return prior.copy(), float("inf")
    eps = eps_rel * smax
    smin = max(float(sigma[0]), 0.0)
    rho = 0.0 if smin >= eps else eps * (1.0 - (smin / eps) ** 2)
    sigma = np.maximum(sigma, 0.0) + rho
    x = V @ ((V.T @ (rhs + rho * prior)) / sigma)
    return x, rho


def block_diag(blocks: list[np.ndarray]) -> np.ndarray:
    """Block-diagonal matrix of square blocks."""
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    i = 0
    for b in blocks:
        k = b.shape[0]
        out[i : i + k, i : i + k] = b
        i += k
    return out


def real_array(value: object, *, allow_bool: bool = True) -> np.ndarray:
    """``value`` as a float array; TypeError for strings, None, complex numbers, objects that
    are not numbers (and bools unless ``allow_bool``). Callers turn it into their typed error."""
    arr = value if isinstance(value, np.ndarray) else None
    if arr is None:
        if value is None or isinstance(value, (str, bytes)):
            raise TypeError(f"not numbers: {value!r:.100}")
        arr = np.asarray(value)
    kinds = "biuf" if allow_bool else "iuf"
    if arr.dtype.kind not in kinds:
        bad = (str, bytes, complex) if allow_bool else (str, bytes, complex, bool)
        if arr.dtype.kind != "O" or any(x is None or isinstance(x, bad) for x in arr.flat):
            raise TypeError(f"not real numbers: dtype {arr.dtype}")
    return np.asarray(arr, dtype=float)
