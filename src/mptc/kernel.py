"""Loading the optional compiled kernel ``mptc._kernel`` (or its x86-64-v3 variant), and its
status.

``mptc._kernel`` (C++, Eigen; built by ``pip install`` from ``src/mptc/_kernel.cpp``) does the
dense linear algebra of one tick -- the stacked task-space terms and forces of
:class:`mptc.stack.StackedTerms` and the QP cost of :meth:`mptc.weighting.Weighting.qp_cost` --
in two calls instead of ~30 numpy calls. It is the compiled backend of :mod:`mptc.backends`,
chosen per controller (``Controller(..., backend="compiled" | "numpy")``); results agree with
the numpy backend to round-off. This module only loads it (a stale build is refused) and says
which backend new controllers get: the compiled one when built, numpy when not built or when
``MPTC_KERNEL=0`` is set (:func:`mptc.backends.default_name`).

Variants. On x86-64 the same source is built twice (``setup.py``): ``mptc._kernel`` for the
portable baseline (x86-64-v2) and ``mptc._kernel_v3`` (``-march=x86-64-v3``: AVX2, FMA, ...;
no AVX-512). The v3 one is loaded when this CPU and its OS support everything x86-64-v3
needs -- AVX, AVX2, BMI1, BMI2, F16C, FMA, LZCNT, MOVBE, XSAVE and the AVX register state
enabled by the OS -- as read by the portable module's ``cpu_features()`` (CPUID and XGETBV,
what the compiler's own dispatch reads: it works on any OS and in any container, and checks
that the OS saves the AVX registers, which a CPU flag alone does not say), else the
portable one. ``MPTC_KERNEL_VARIANT=portable`` or ``=v3`` forces one; forcing v3 where the
CPU lacks it, or where it is not built, is a ``RuntimeError`` at import (an illegal
instruction would kill the process later). A v3 module built from another source version
is refused (portable used, with a warning). A ``MPTC_NATIVE_KERNEL=1`` build has one variant,
``native``.

:func:`status` says which path runs and why (``mptc doctor`` prints it), with the variant,
why it was chosen and the compiler flags it was built with.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

_SOURCE = Path(__file__).with_name("_kernel.cpp")
#: the variable that forces a variant (module docstring)
VARIANT_ENV = "MPTC_KERNEL_VARIANT"
#: what the v3 variant needs (the names of ``mptc._kernel.cpu_features()``)
V3_FEATURES = (
    "avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "lzcnt", "movbe", "xsave", "os_avx_state",
)  # fmt: skip


#: why the compiled kernel could not be loaded ("" when it was)
_not_loaded = ""
#: the variant loaded ("portable", "v3", "native"; "" when none) and why it was chosen
_variant = ""
_variant_reason = ""


def _import(name: str) -> tuple[ModuleType | None, str]:
    """``mptc.<name>`` if built, loadable and built from the source next to this file (when
    there is one: an editable install), else None and why not."""
    if importlib.util.find_spec(f"mptc.{name}") is None:
        return None, "not built"
    try:
        mod = importlib.import_module(f"mptc.{name}")
    except ImportError as exc:  # built, but this interpreter cannot load it
        return None, f"built but cannot be loaded: {exc}"
    # an editable install keeps the source next to the module: a module built from another
    # version of it (a failed rebuild leaves the old one) is refused, loudly
    if _SOURCE.is_file():
        sha = hashlib.sha256(_SOURCE.read_bytes()).hexdigest()
        if getattr(mod, "source_sha256", "") != sha:
            return None, (
                f"stale: built from another version of {_SOURCE.name}; rebuild with "
                "`pip install -e .`"
            )
    return mod, ""


def _cpu_features(portable: ModuleType) -> dict[str, bool]:
    """What the CPU and OS support of x86-64-v3 (empty off x86-64), from the portable module."""
    return dict(portable.cpu_features()) if hasattr(portable, "cpu_features") else {}


def _load() -> ModuleType | None:
    global _not_loaded, _variant, _variant_reason
    _not_loaded, _variant, _variant_reason = "", "", ""
    forced = os.environ.get(VARIANT_ENV, "").strip().lower()
    if forced not in ("", "auto", "portable", "v3"):
        raise RuntimeError(
            f"{VARIANT_ENV}={forced!r}: expected 'portable', 'v3' or unset (auto: v3 where "
            "the CPU supports it)"
        )
    portable, why = _import("_kernel")
    if portable is None:
        if why == "not built":
            _not_loaded = (
                "not built: mptc was installed without its compiled kernel (no C++17 compiler, "
                "or the compile failed: `pip install -v .` shows why)"
            )
        else:
            _not_loaded = why
            if why.startswith("stale"):
                warnings.warn(
                    f"mptc's compiled kernel was built from another version of {_SOURCE.name}; "
                    "using the numpy path. Rebuild with `pip install -e .` (a compile error "
                    "shows with `pip install -v -e .`).",
                    RuntimeWarning,
                    stacklevel=3,
                )
        if forced == "v3":
            raise RuntimeError(f"{VARIANT_ENV}=v3, but the compiled kernel is {_not_loaded}")
        return None
    # every product runs in the module itself (Eigen, single-threaded: see _kernel.cpp); it
    # binds no BLAS and starts no thread
    if getattr(portable, "variant", "portable") == "native":
        if forced == "v3":
            raise RuntimeError(
                f"{VARIANT_ENV}=v3, but mptc was built with MPTC_NATIVE_KERNEL=1: one "
                "-march=native kernel, no v3 variant"
            )
        _variant, _variant_reason = "native", "MPTC_NATIVE_KERNEL=1 build (one variant)"
        return portable
    if forced == "portable":
        _variant, _variant_reason = "portable", f"forced by {VARIANT_ENV}=portable"
        return portable
    features = _cpu_features(portable)
    missing = [f for f in V3_FEATURES if not features.get(f, False)]
    if not features:
        lacks = "not an x86-64 CPU"
    else:
        lacks = f"the CPU / OS lacks {', '.join(missing)} of x86-64-v3"
    if missing:
        if forced == "v3":
            raise RuntimeError(
                f"{VARIANT_ENV}=v3, but {lacks}: its instructions would fault here; unset it "
                "(or set it to 'portable')"
            )
        _variant, _variant_reason = "portable", lacks
        return portable
    v3, why = _import("_kernel_v3")
    if v3 is not None and getattr(v3, "source_sha256", "") != portable.source_sha256:
        v3, why = None, "stale: built from another source than mptc._kernel; rebuild mptc"
    if v3 is None:
        if forced == "v3":
            raise RuntimeError(f"{VARIANT_ENV}=v3, but the x86-64-v3 kernel is {why}")
        if why.startswith("stale"):
            warnings.warn(
                f"mptc's x86-64-v3 kernel (mptc._kernel_v3) is {why}; using the portable one.",
                RuntimeWarning,
                stacklevel=3,
            )
        _variant = "portable"
        _variant_reason = f"the CPU supports x86-64-v3, but the v3 variant is {why}"
        return portable
    _variant = "v3"
    _variant_reason = (
        f"forced by {VARIANT_ENV}=v3" if forced == "v3" else "the CPU supports x86-64-v3"
    )
    return v3


_compiled: ModuleType | None = _load()


def compiled_module() -> ModuleType | None:
    """The loaded kernel module (``mptc._kernel`` or ``mptc._kernel_v3``, see the module
    docstring), or None (not built, stale, or not loadable)."""
    return _compiled


@dataclass(frozen=True)
class KernelStatus:
    """Which path the control tick runs and why (:func:`status`)."""

    available: bool  # built, current and loaded
    in_use: bool  # the default backend of new controllers is the compiled one
    reason: str  # why it is or is not in use
    build_flags: str  # the compiler flags of the build ("" when not available)
    variant: str = ""  # "portable", "v3" or "native" ("" when not available)
    variant_reason: str = ""  # why that variant was loaded


def status() -> KernelStatus:
    """The compiled kernel's state now: built or not (and why), the default or not (and why)."""
    from mptc import backends

    if _compiled is None:
        return KernelStatus(False, False, _not_loaded, "", "", "")
    flags = _compiled.build_flags() if hasattr(_compiled, "build_flags") else "unknown"
    if in_use():
        why = "in use"
    elif backends._default == "numpy":
        why = "built, but the default backend is numpy (mptc.backends.set_default) (numpy path)"
    else:
        why = "built, but disabled by MPTC_KERNEL=0 (numpy path)"
    return KernelStatus(True, in_use(), why, flags, _variant, _variant_reason)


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
