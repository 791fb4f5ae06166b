"""The optional compiled kernel of the control tick, and the switch between it and numpy.

``mptc._kernel`` (C++, Eigen; built by ``pip install`` from ``src/mptc/_kernel.cpp``) does the
dense linear algebra of one tick -- the stacked task-space terms and forces of
:class:`mptc.stack.StackedTerms` and the QP cost of :meth:`mptc.weighting.Weighting.qp_cost` -- in
two calls instead of ~30 numpy calls. Results agree with the numpy path to round-off; the
numpy path stays the reference, is what runs when a task block needs damping, and is what
runs everywhere when the kernel is not built or is switched off:

* ``MPTC_KERNEL=0`` in the environment (read at import), or
* :func:`use_kernel` ``(False)`` at run time.

:data:`stacked_terms` and :data:`qp_cost` are the kernel's functions while it is in use,
``None`` otherwise (the callers test for ``None``); so is :data:`qp_cost_pwow`, the QP cost
for the default PWOW weighting from a Cholesky factor (no T^T W T).

:func:`status` says which path runs and why (``mptc doctor`` prints it), with the compiler
flags the kernel was built with (portable by default, see ``setup.py``).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

_SOURCE = Path(__file__).with_name("_kernel.cpp")


#: why the compiled kernel could not be loaded ("" when it was)
_not_loaded = ""


def _load() -> ModuleType | None:
    global _not_loaded
    if importlib.util.find_spec("mptc._kernel") is None:  # not built: numpy path
        _not_loaded = (
            "not built: mptc was installed without its compiled kernel (no C++17 compiler, "
            "or the compile failed: `pip install -v .` shows why)"
        )
        return None
    try:
        from mptc import _kernel
    except ImportError as exc:  # built, but this interpreter cannot load it
        _not_loaded = f"built but cannot be loaded: {exc}"
        return None
    # an editable install keeps the source next to the module: a module built from another
    # version of it (a failed rebuild leaves the old one) is refused, loudly
    if _SOURCE.is_file():
        sha = hashlib.sha256(_SOURCE.read_bytes()).hexdigest()
        if getattr(_kernel, "source_sha256", "") != sha:
            _not_loaded = (
                f"stale: built from another version of {_SOURCE.name}; rebuild with "
                "`pip install -e .`"
            )
            warnings.warn(
                f"mptc's compiled kernel was built from another version of {_SOURCE.name}; "
                "using the numpy path. Rebuild with `pip install -e .` (a compile error "
                "shows with `pip install -v -e .`).",
                RuntimeWarning,
                stacklevel=3,
            )
            return None
    # every product runs in the module itself (Eigen, single-threaded: see _kernel.cpp); it
    # binds no BLAS and starts no thread
    return _kernel


_compiled: ModuleType | None = _load()

#: the kernel's functions while it is in use, else None
stacked_terms: Callable | None = None
qp_cost: Callable | None = None
qp_cost_pwow: Callable | None = None
#: True after use_kernel(False) (status() tells it from MPTC_KERNEL=0)
_off_by_call = False


@dataclass(frozen=True)
class KernelStatus:
    """Which path the control tick runs and why (:func:`status`)."""

    available: bool  # built, current and loaded
    in_use: bool
    reason: str  # why it is or is not in use
    build_flags: str  # the compiler flags of the build ("" when not available)


def status() -> KernelStatus:
    """The compiled kernel's state now: built or not (and why), in use or not (and why)."""
    if _compiled is None:
        return KernelStatus(False, False, _not_loaded, "")
    flags = _compiled.build_flags() if hasattr(_compiled, "build_flags") else "unknown"
    if in_use():
        why = "in use"
    elif _off_by_call:
        why = "built, but switched off by mptc.kernel.use_kernel(False) (numpy path)"
    else:
        why = "built, but disabled by MPTC_KERNEL=0 (numpy path)"
    return KernelStatus(True, in_use(), why, flags)


def available() -> bool:
    """True when the compiled kernel was built and imports."""
    return _compiled is not None


def in_use() -> bool:
    """True when the control tick uses the compiled kernel."""
    return stacked_terms is not None


def use_kernel(flag: bool = True) -> bool:
    """Switch the compiled kernel on or off for every controller; returns the previous state.

    Switching on when it is not built raises ``RuntimeError`` (reinstall with a C++
    compiler: ``pip install -e .``).
    """
    global stacked_terms, qp_cost, qp_cost_pwow, _off_by_call
    before = in_use()
    if flag:
        if _compiled is None:
            raise RuntimeError(
                "mptc's compiled kernel is not built; reinstall mptc where a C++17 compiler "
                "is available (pip install -e .), or run on the numpy path"
            )
        stacked_terms, qp_cost = _compiled.stacked_terms, _compiled.qp_cost
        qp_cost_pwow = _compiled.qp_cost_pwow
    else:
        stacked_terms = qp_cost = qp_cost_pwow = None
    _off_by_call = not flag
    return before


if _compiled is not None and os.environ.get("MPTC_KERNEL", "1") != "0":
    use_kernel(True)
