"""Backends of the control tick: who computes the dense stages, chosen once per Controller.

A backend sits behind the stages' interface (:class:`mptc.stack.StackedTerms`,
:meth:`mptc.weighting.Weighting.qp_cost`): the stages ask it for their compiled form and run
their own numpy code when it has none. Two exist:

* ``"numpy"`` -- :class:`NumpyBackend`: the readable reference (``mptc.taskspace``,
  ``mptc.laws``, ``mptc.weighting``); what runs where no C++ compiler was found at install.
* ``"compiled"`` -- :class:`CompiledBackend`: ``mptc._dynamics`` (Pinocchio's C++) makes the
  model stage -- M^-1, C, tau_g, the frames' kinematics, the contacts' Jacobians, the
  centroidal terms -- in one call (:class:`mptc.dynamics.DynamicsPass`; ``MPTC_DYNAMICS=0``
  switches this part off), and ``mptc._kernel`` (C++, Eigen, single-threaded) computes the
  joint-limit bounds and checks (:class:`mptc.solvers.limits.JointLimits`) and stages 2 and 3 (task space, eqs. 5-12, and the laws with a
  :attr:`~mptc.laws.Law.compiled_form`, eqs. 17, 52) in one call and the QP cost of eq.
  (50) in another. Results agree with numpy to round-off (tests/test_kernel.py); a task block
  that needs damping (near a singularity) is handed back to the numpy stage, which damps it.

``Controller(stack, solver, backend=...)`` takes a name or a :class:`Backend`; ``None`` is
:func:`default_backend`: compiled when built, numpy when not built or when ``MPTC_KERNEL=0``
is set (read when the controller is made). :func:`set_default` changes what ``None`` means
for controllers made afterwards (tests use it); a controller keeps the backend it was made
with, and every stage of its tick gets that backend explicitly
(``StackedTerms.backend``), never through a module global.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from mptc import kernel
from mptc.errors import ConfigurationError

if TYPE_CHECKING:
    from mptc.dynamics import DynamicsPass
    from mptc.model import RobotModel

NAMES = ("compiled", "numpy")


class Backend:
    """What a stage may ask of a backend; ``None`` from a method means "run your numpy code"."""

    name: str = ""

    def stacked_terms(
        self,
        Minv: np.ndarray,
        C: np.ndarray,
        tau_g: np.ndarray,
        v: np.ndarray,
        JJ: np.ndarray,
        buf: np.ndarray,
        sizes: Sequence[int],
        gains: np.ndarray,
        pmask: np.ndarray,
        eps_rel: float,
    ) -> tuple[Any, ...] | None:
        """Stages 2 and 3 (see ``_kernel.cpp: stacked_terms``), or None."""
        return None

    def qp_cost(
        self, T: np.ndarray, U: np.ndarray, W: np.ndarray, f_des: np.ndarray, eps: float
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """(H, g) of eq. (50) for any weighting, or None."""
        return None

    def qp_cost_pwow(
        self,
        JMinv: np.ndarray,
        Lc: np.ndarray,
        sizes: Sequence[int],
        psi_rows: np.ndarray,
        L: np.ndarray,
        n_base: int,
        f_des: np.ndarray,
        eps: float,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """(H, g) of eq. (50) for PWOW from the Cholesky factors of the task blocks, or None."""
        return None

    def joint_acceleration_bounds(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_min: np.ndarray,
        q_max: np.ndarray,
        v_max: np.ndarray,
        a_max: np.ndarray,
        dt: float,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """(lo, hi) of :func:`mptc.solvers.limits.acceleration_bounds`, or None."""
        return None

    def joint_limit_excess(
        self,
        qdd: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        q_min: np.ndarray,
        q_max: np.ndarray,
        v_max: np.ndarray,
        inv_2a: np.ndarray,
        dt: float,
        any_position: bool,
    ) -> np.ndarray | None:
        """:meth:`mptc.solvers.limits.JointLimits.excess` of the limited joints, or None."""
        return None

    def dynamics_pass(self, model: RobotModel) -> DynamicsPass | None:
        """The model stage for ``model`` (a :class:`mptc.dynamics.DynamicsPass`), or None:
        ``model.update`` (Pinocchio through its Python bindings)."""
        return None

    def __repr__(self) -> str:
        return f"<mptc backend {self.name!r}>"


class NumpyBackend(Backend):
    """The numpy stages themselves (module docstring)."""

    name = "numpy"


class CompiledBackend(Backend):
    """``mptc._kernel`` (module docstring)."""

    name = "compiled"

    def __init__(self) -> None:
        mod = kernel.compiled_module()
        if mod is None:
            raise ConfigurationError(
                f"the compiled backend is not available ({kernel.status().reason}); reinstall "
                "mptc where a C++17 compiler is found (pip install -e .), or use "
                "backend='numpy'"
            )
        # bound once: the tick calls them directly
        self.stacked_terms = mod.stacked_terms  # type: ignore[method-assign]
        self.qp_cost = mod.qp_cost  # type: ignore[method-assign]
        self.qp_cost_pwow = mod.qp_cost_pwow  # type: ignore[method-assign]
        self.joint_acceleration_bounds = mod.joint_acceleration_bounds  # type: ignore[method-assign]
        self.joint_limit_excess = mod.joint_limit_excess  # type: ignore[method-assign]

    def dynamics_pass(self, model: RobotModel) -> DynamicsPass | None:
        """``mptc._dynamics`` (Pinocchio's C++, one call per tick) when it is built and not
        switched off by ``MPTC_DYNAMICS=0``; else None (the Python pass)."""
        from mptc import dynamics

        if not dynamics.available() or os.environ.get("MPTC_DYNAMICS", "1") == "0":
            return None
        return dynamics.DynamicsPass(model)


NUMPY = NumpyBackend()
_compiled: CompiledBackend | None = None
#: what ``backend=None`` means (set_default); None: decided by default_backend()
_default: str | None = None


def compiled_available() -> bool:
    """True when the compiled backend was built and loads."""
    return kernel.available()


def default_name() -> str:
    """The backend ``backend=None`` selects now (module docstring)."""
    if _default is not None:
        return _default
    if not compiled_available() or os.environ.get("MPTC_KERNEL", "1") == "0":
        return "numpy"
    return "compiled"


def set_default(name: str | None) -> str:
    """Make ``backend=None`` mean ``name`` ("compiled", "numpy", or None for the automatic
    choice) for controllers made from now on; returns the previous default's name."""
    global _default
    before = default_name()
    if name is not None:
        get(name)  # validates, and fails now if the compiled one is not built
    _default = name
    return before


def get(spec: str | Backend | None = None) -> Backend:
    """A backend from a name of :data:`NAMES`, a :class:`Backend`, or None (the default)."""
    global _compiled
    if isinstance(spec, Backend):
        return spec
    name = default_name() if spec is None else spec
    if name == "numpy":
        return NUMPY
    if name == "compiled":
        if _compiled is None:
            _compiled = CompiledBackend()
        return _compiled
    raise ConfigurationError(f"unknown backend {spec!r}; use one of {', '.join(NAMES)}")


__all__ = [
    "NAMES",
    "Backend",
    "CompiledBackend",
    "NumpyBackend",
    "compiled_available",
    "default_name",
    "get",
    "set_default",
]
