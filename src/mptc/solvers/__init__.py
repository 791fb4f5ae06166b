"""Solvers turning the stacked task rows into torques: weighted pseudo-inverse (eq. 36)."""

from mptc.solvers.pinv import solve_pinv, solve_pinv_stacked, tradeoff_matrix

__all__ = ["solve_pinv", "solve_pinv_stacked", "tradeoff_matrix"]
