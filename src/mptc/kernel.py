"""Loading the optional compiled kernel ``mptc._kernel``, and its status.

``mptc._kernel`` (C++, Eigen; built by ``pip install`` from ``src/mptc/_kernel.cpp``) does the
dense linear algebra of one tick -- the stacked task-space terms and forces of
:class:`mptc.stack.StackedTerms` and the QP cost of :meth:`mptc.weighting.Weighting.qp_cost` --
in two calls instead of ~30 numpy calls. It is the compiled backend of :mod:`mptc.backends`,
chosen per controller (``Controller(..., backend="compiled" | "numpy")``); results agree with
the numpy backend to round-off. This module only loads it (a stale build is refused) and says
which backend new controllers get: the compiled one when built, numpy when not built or when
``MPTC_KERNEL=0`` is set (:func:`mptc.backends.default_name`).

:func:`status` says which path runs and why (``mptc doctor`` prints it), with the compiler
flags the kernel was built with (portable by default, see ``setup.py``).
"""

from __future__ import annotations

import hashlib
import importlib.util
import warnings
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


def compiled_module() -> ModuleType | None:
    """The loaded ``mptc._kernel`` module, or None (not built, stale, or not loadable)."""
    return _compiled


@dataclass(frozen=True)
class KernelStatus:
    """Which path the control tick runs and why (:func:`status`)."""

    available: bool  # built, current and loaded
    in_use: bool  # the default backend of new controllers is the compiled one
    reason: str  # why it is or is not in use
    build_flags: str  # the compiler flags of the build ("" when not available)


def status() -> KernelStatus:
    """The compiled kernel's state now: built or not (and why), the default or not (and why)."""
    from mptc import backends

    if _compiled is None:
        return KernelStatus(False, False, _not_loaded, "")
    flags = _compiled.build_flags() if hasattr(_compiled, "build_flags") else "unknown"
    if in_use():
        why = "in use"
    elif backends._default == "numpy":
        why = "built, but the default backend is numpy (mptc.backends.set_default) (numpy path)"
    else:
        why = "built, but disabled by MPTC_KERNEL=0 (numpy path)"
    return KernelStatus(True, in_use(), why, flags)


def available() -> bool:
    """True when the compiled kernel was built and imports."""
    return _compiled is not None


def in_use() -> bool:
    """True when controllers made now run the compiled backend (``backend=None``)."""
    from mptc import backends

    return backends.default_name() == "compiled"


def use_kernel(flag: bool = True) -> bool:
    """Make the compiled (True) or the numpy (False) backend the default of controllers made
    from now on (:func:`mptc.backends.set_default`); returns the previous state. A controller
    keeps the backend it was made with. Switching on when it is not built raises
    ``RuntimeError`` (reinstall with a C++ compiler: ``pip install -e .``)."""
    from mptc import backends

    if flag and _compiled is None:
        raise RuntimeError(
            "mptc's compiled kernel is not built; reinstall mptc where a C++17 compiler "
            "is available (pip install -e .), or run on the numpy path"
        )
    before = in_use()
    backends.set_default("compiled" if flag else "numpy")
    return before
