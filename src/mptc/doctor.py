"""``mptc doctor``: what this installation of mptc has and which code path it runs.

Versions of mptc, Python and the core packages, which extras are installed (the missing
ones with the command that installs them), and whether the control tick runs the compiled
kernel (and why not, when it does not) with the flags it was built with. Imports no
optional package (it only looks them up), so it works on the lean core.
"""

from __future__ import annotations

import importlib.metadata
import platform
import sys
from pathlib import Path

import mptc
from mptc import extras, kernel

#: the core packages: (distribution name, import name)
CORE = (("pin", "pinocchio"), ("numpy", "numpy"), ("scipy", "scipy"), ("daqp", "daqp"))


def version_of(dist: str, module: str) -> str:
    """The installed version of a package (its metadata, else its ``__version__``)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        mod = sys.modules.get(module)
        return str(getattr(mod, "__version__", "unknown"))


def kernel_line() -> str:
    """Which path the tick runs, why, and the kernel's build flags."""
    st = kernel.status()
    if not st.available:
        return f"compiled kernel: not used (numpy path): {st.reason}"
    return (
        f"compiled kernel: {st.reason}; variant {st.variant} ({st.variant_reason}); "
        f"build flags: {st.build_flags}"
    )


def dynamics_line() -> str:
    """Whether the compiled backend's model stage (mptc._dynamics) is there, and why not."""
    from mptc import dynamics

    st = dynamics.status()
    if st == "available":
        return "compiled dynamics pass (Pinocchio C++): available"
    return f"compiled dynamics pass (Pinocchio C++): not used (Python pass): {st}"


def threads_line() -> str:
    """The BLAS pools a tick limits to one thread (mptc.threads)."""
    from mptc.threads import one_blas_thread

    pools = one_blas_thread.current()
    if not one_blas_thread.enabled:
        return "BLAS threads in a tick: not limited (MPTC_BLAS_THREADS=keep)"
    from mptc.threads import OPENBLAS_ONE_THREAD_BELOW, needs_limit

    shown = ", ".join(f"{Path(k).name} ({n} threads outside a tick)" for k, n in pools.items())
    how = (
        "the pools set to 1 for every tick"
        if needs_limit(0, numpy_backend=False)
        else "the pools set to 1 for numpy-backend ticks and compiled ones with a matrix of "
        f"{OPENBLAS_ONE_THREAD_BELOW} rows or more; smaller compiled ticks by OpenBLAS's own "
        "one-thread rule"
    )
    return f"BLAS threads in a tick: 1 ({how}; {shown or 'no BLAS library found'})"


def extra_lines() -> list[str]:
    """One line per extra: installed, or the missing packages and the pip command."""
    lines = []
    for name in extras.EXTRAS:
        absent = extras.missing(name)
        state = "installed" if not absent else f"missing {', '.join(absent)}"
        fix = "" if not absent else f": pip install 'mptc[{name}]'"
        lines.append(f"  {name:7s} {state}{fix}  -- {extras.PURPOSE[name]}")
    return lines


def report() -> str:
    """The text ``mptc doctor`` prints."""
    core = ", ".join(f"{mod} {version_of(dist, mod)}" for dist, mod in CORE)
    lines = [
        f"mptc {mptc.__version__} ({Path(mptc.__file__).parent})",
        f"Python {platform.python_version()} ({sys.executable}) on {platform.system()} "
        f"{platform.machine()}",
        f"core: {core}",
        kernel_line(),
        dynamics_line(),
        threads_line(),
        "extras:",
        *extra_lines(),
    ]
    return "\n".join(lines)
