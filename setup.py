"""Build of the optional compiled kernel ``mptc._kernel`` (everything else is in pyproject.toml).

The kernel is C++ (Eigen headers from the ``cmeel-eigen`` wheel, bindings by pybind11).

Instruction set. By default it is built for a portable baseline, so that a wheel or a
container image built on one machine runs on any other of the same architecture: on x86-64
``-march=x86-64-v2 -mtune=generic`` (SSE4.2, POPCNT: every x86-64 CPU sold since ~2009,
including the low-end Atom/Celeron/Pentium parts that have no AVX; x86-64-v3 would exclude
them), on other architectures no ``-march`` flag (the compiler's default target).
``MPTC_NATIVE_KERNEL=1`` builds it with ``-march=native`` for the installing machine only
(faster where Eigen vectorises, see ``bench/kernel_flags.py`` and
``bench/kernel_structure.py --v3``: every product of the kernel is Eigen's, no BLAS). ``MPTC_PORTABLE_KERNEL`` (0.1) is
no longer read: portable is the default.

The flags are compiled into the module (``mptc._kernel.build_flags()``, shown by
``mptc doctor``). If the kernel cannot be compiled (no C++17 compiler, no Eigen) the
install goes on without it and prints a warning saying so; mptc then runs its numpy code
path (same results, slower) and ``mptc.kernel.status()`` / ``mptc doctor`` say why.
"""

from __future__ import annotations

import hashlib
import os
import platform
import sys
from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension, build_ext, has_flag
from setuptools import setup

#: the portable x86-64 baseline (module docstring); the first the compiler accepts is used
PORTABLE_X86 = (["-march=x86-64-v2", "-mtune=generic"], ["-mtune=generic"])


def eigen_include() -> list[str]:
    """Eigen's header folder: from the cmeel-eigen wheel on sys.path, else the system's."""
    for entry in sys.path:
        p = Path(entry) / "cmeel.prefix" / "include" / "eigen3"
        if (p / "Eigen" / "Dense").is_file():
            return [str(p)]
    return [p for p in ("/usr/include/eigen3", "/usr/local/include/eigen3") if Path(p).is_dir()]


def is_x86_64() -> bool:
    return platform.machine().lower() in ("x86_64", "amd64")


class KernelBuild(build_ext):
    """pybind11's build_ext choosing the instruction-set flags (module docstring), compiling
    them into the module, and warning loudly when the kernel cannot be built."""

    def target_flags(self) -> list[str]:
        if os.environ.get("MPTC_NATIVE_KERNEL", "0") == "1":
            return ["-march=native"]
        if not is_x86_64():
            return []
        for candidate in PORTABLE_X86:
            if all(has_flag(self.compiler, f) for f in candidate):
                return candidate
        return []

    def build_extensions(self) -> None:
        try:
            target = self.target_flags()
        except Exception:  # no working compiler: build_extension below fails and warns
            target = []
        for ext in self.extensions:
            flags = ["-O3", "-DNDEBUG", *target]
            ext.extra_compile_args = [*ext.extra_compile_args, *flags]
            ext.define_macros = [*ext.define_macros, ("MPTC_KERNEL_FLAGS", f'"{" ".join(flags)}"')]
        super().build_extensions()

    def build_extension(self, ext: Pybind11Extension) -> None:
        try:
            super().build_extension(ext)
        except Exception as exc:
            bar = "=" * 78
            sys.stderr.write(
                f"\n{bar}\nWARNING: mptc's compiled kernel ({ext.name}) could not be built:\n"
                f"  {exc}\nmptc is installed without it and runs its numpy code path (same "
                "results, ~40 us\nslower per tick). Install a C++17 compiler (e.g. Debian's g++) "
                "and reinstall to\nbuild it; `mptc doctor` says which path runs.\n"
                f"{bar}\n\n"
            )


SOURCE = Path(__file__).parent / "src" / "mptc" / "_kernel.cpp"
# mptc.kernel compares this with the source next to it: a stale build is never used
source_sha256 = hashlib.sha256(SOURCE.read_bytes()).hexdigest()

kernel = Pybind11Extension(
    "mptc._kernel",
    ["src/mptc/_kernel.cpp"],
    include_dirs=eigen_include(),
    cxx_std=17,
    define_macros=[("MPTC_KERNEL_SOURCE_SHA256", f'"{source_sha256}"')],
)

setup(ext_modules=[kernel], cmdclass={"build_ext": KernelBuild})
