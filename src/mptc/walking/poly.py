"""Polynomials with vector coefficients evaluated with their first two derivatives at once.

The walking references evaluate a few polynomials every control tick; one power vector and
one matrix product give value, first and second derivative (numpy's ``polyval`` per
derivative costs several times more in Python overhead).
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as P


class PolyTriple:
    """``p(s), p'(s), p''(s)`` of ``p(s) = sum_k c_k s^k``; ``coeffs`` (n,) or (n, d),
    ascending powers (as :mod:`numpy.polynomial.polynomial`)."""

    def __init__(self, coeffs: np.ndarray) -> None:
        c = np.asarray(coeffs, dtype=float)
        if c.ndim == 1:
            c = c[:, None]
        n, d = c.shape
        self.n, self.d = n, d
        table = np.zeros((n, 3 * d))  # [p | p' | p''], derivatives padded with zeros
        table[:, :d] = c
        if n > 1:
            table[: n - 1, d : 2 * d] = P.polyder(c, 1)
        if n > 2:
            table[: n - 2, 2 * d :] = P.polyder(c, 2)
        self.table = table

    def _values(self, s: float) -> np.ndarray:
        powers = [1.0] * self.n
        for k in range(1, self.n):
            powers[k] = powers[k - 1] * s
        return np.dot(powers, self.table)

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, p', p'')`` at ``s``, each (d,) (views into one new array)."""
        out = self._values(s)
        d = self.d
        return out[:d], out[d : 2 * d], out[2 * d :]

    def scalars(self, s: float) -> tuple[float, float, float]:
        """``(p, p', p'')`` at ``s`` of a scalar polynomial, as floats."""
        a, b, c = self._values(s).tolist()
        return a, b, c
