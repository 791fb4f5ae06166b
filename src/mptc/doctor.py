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
    return f"compiled kernel: {st.reason}; build flags: {st.build_flags}"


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
        "extras:",
        *extra_lines(),
    ]
    return "\n".join(lines)
