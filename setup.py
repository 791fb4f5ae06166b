"""Build of the optional compiled modules (everything else is in pyproject.toml):

* ``mptc._kernel``: the dense linear algebra of a tick, C++ (Eigen headers from the
  ``cmeel-eigen`` wheel, bindings by pybind11);
* ``mptc._dynamics``: the per-tick dynamics pass (``src/mptc/_dynamics.cpp``), C++ calling
  Pinocchio directly: headers and ``libpinocchio_default`` from the ``pin`` wheel's
  ``cmeel.prefix`` (libpinocchio, cmeel-boost), linked with an rpath to that folder.

Instruction set. By default it is built for a portable baseline, so that a wheel or a
container image built on one machine runs on any other of the same architecture: on x86-64
``-march=x86-64-v2 -mtune=generic`` (SSE4.2, POPCNT: every x86-64 CPU sold since ~2009,
including the low-end Atom/Celeron/Pentium parts that have no AVX; x86-64-v3 would exclude
them), on other architectures no ``-march`` flag (the compiler's default target).
On x86-64 the same source is built a second time as ``mptc._kernel_v3`` with
``-march=x86-64-v3 -mtune=generic`` (AVX, AVX2, BMI1/2, F16C, FMA, LZCNT, MOVBE: Haswell /
Excavator and later; no AVX-512), which ``mptc.kernel`` loads instead of the portable one
when the CPU and the OS support all of it (``mptc._kernel.cpu_features()``; forced with
``MPTC_KERNEL_VARIANT=portable|v3``). Eigen vectorises with AVX2 + FMA there: ~12% off
``stacked_terms`` and ~35% off ``qp_cost_pwow`` (``bench/kernel_structure.py``). If the
v3 variant does not compile (a compiler without ``-march=x86-64-v3``: GCC < 11, clang <
12) the install goes on with the portable one and prints one warning.

``MPTC_NATIVE_KERNEL=1`` builds one variant only, ``mptc._kernel`` with ``-march=native``,
for the installing machine only (every product of the kernel is Eigen's, no BLAS).
``MPTC_PORTABLE_KERNEL`` (0.1) is no longer read: portable is the default.
``MPTC_BUILD_DYNAMICS=0`` skips ``mptc._dynamics`` (~2 min to compile; for iterating on the
kernel: mptc then makes the Pinocchio Python calls); by default it is built.

The flags and the variant are compiled into each module (``build_flags()``, ``variant``,
shown by ``mptc doctor``). If the kernel cannot be compiled (no C++17 compiler, no Eigen)
the install goes on without it and prints a warning saying so; mptc then runs its numpy code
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
#: the second x86-64 variant, mptc._kernel_v3 (module docstring)
V3_X86 = ["-march=x86-64-v3", "-mtune=generic"]


def eigen_include() -> list[str]:
    """Eigen's header folder: from the cmeel-eigen wheel on sys.path, else the system's."""
    for entry in sys.path:
        p = Path(entry) / "cmeel.prefix" / "include" / "eigen3"
        if (p / "Eigen" / "Dense").is_file():
            return [str(p)]
    return [p for p in ("/usr/include/eigen3", "/usr/local/include/eigen3") if Path(p).is_dir()]


def pinocchio_prefix() -> Path | None:
    """The ``cmeel.prefix`` folder of the ``pin`` wheel (Pinocchio's headers and libraries)."""
    for entry in sys.path:
        p = Path(entry) / "cmeel.prefix"
        if (p / "include" / "pinocchio" / "multibody.hpp").is_file() and (
            p / "lib" / "libpinocchio_default.so"
        ).exists():
            return p
    return None


#: what pinocchio's CMake config (lib/cmake/pinocchio/pinocchioTargets.cmake) gives its users:
#: pinocchio_headers' definitions and pinocchio_default's PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
#: (the algorithms are declared extern and run from libpinocchio_default, as in the Python
#: bindings). PINOCCHIO_WITH_COLLISION / _URDFDOM are left out: they change neither Model nor
#: Data, only pull in coal / urdfdom headers this module does not use.
PINOCCHIO_MACROS = [
    ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
    ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
    ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
    ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
    ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
]


def is_x86_64() -> bool:
    return platform.machine().lower() in ("x86_64", "amd64")


def native() -> bool:
    return os.environ.get("MPTC_NATIVE_KERNEL", "0") == "1"


class KernelBuild(build_ext):
    """pybind11's build_ext choosing the instruction-set flags (module docstring), compiling
    them into the module, and warning loudly when the kernel cannot be built."""

    def target_flags(self) -> list[str]:
        if native():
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
            # _dynamics shares Model / Data objects with libpinocchio: an AVX -march (native)
            # would change Eigen's static alignment and so their layout; it gets the portable
            # baseline at most (its work runs in libpinocchio anyway)
            ext_target = target
            if ext.name == "mptc._dynamics" and target == ["-march=native"]:
                ext_target = []
            if ext.name == "mptc._kernel_v3":
                ext_target = V3_X86  # a compiler without it fails here: build_extension warns
            flags = ["-O3", "-DNDEBUG", *ext_target]
            ext.extra_compile_args = [*ext.extra_compile_args, *flags]
            ext.define_macros = [*ext.define_macros, ("MPTC_KERNEL_FLAGS", f'"{" ".join(flags)}"')]
        # the extensions are independent: compile them side by side (the Pinocchio one takes
        # ~2 min and ~3 GB alone; the two kernels finish beside it)
        if not self.parallel:
            self.parallel = max(1, min(3, os.cpu_count() or 1))
        super().build_extensions()

    def build_extension(self, ext: Pybind11Extension) -> None:
        try:
            super().build_extension(ext)
        except Exception as exc:
            bar = "=" * 78
            if ext.name == "mptc._kernel_v3":
                sys.stderr.write(
                    f"\n{bar}\nWARNING: the x86-64-v3 variant of mptc's compiled kernel "
                    f"({ext.name}, {' '.join(V3_X86)}) could not be built:\n  {exc}\nmptc "
                    "is installed with the portable kernel only (same results, ~10-30% slower "
                    "on\nAVX2 CPUs); `mptc doctor` says which variant runs.\n"
                    f"{bar}\n\n"
                )
                return
            if ext.name == "mptc._dynamics":
                sys.stderr.write(
                    f"\n{bar}\nWARNING: mptc's compiled dynamics pass ({ext.name}) could not be "
                    f"built:\n  {exc}\nmptc is installed without it and makes the Pinocchio "
                    "Python calls instead (same\nresults, slower).\n"
                    f"{bar}\n\n"
                )
                return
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


def kernel_extension(name: str, variant: str) -> Pybind11Extension:
    """``mptc.<name>`` from _kernel.cpp: one source, one hash, the module name and variant
    set by macros (the target flags by KernelBuild)."""
    return Pybind11Extension(
        f"mptc.{name}",
        ["src/mptc/_kernel.cpp"],
        include_dirs=eigen_include(),
        cxx_std=17,
        define_macros=[
            ("MPTC_KERNEL_SOURCE_SHA256", f'"{source_sha256}"'),
            ("MPTC_KERNEL_MODULE", name),
            ("MPTC_KERNEL_VARIANT", f'"{variant}"'),
        ],
    )


ext_modules = [kernel_extension("_kernel", "native" if native() else "portable")]
if is_x86_64() and not native():
    ext_modules.append(kernel_extension("_kernel_v3", "v3"))

DYNAMICS_SOURCE = Path(__file__).parent / "src" / "mptc" / "_dynamics.cpp"
pin_prefix = pinocchio_prefix()
if os.environ.get("MPTC_BUILD_DYNAMICS", "1") == "0":
    sys.stderr.write("MPTC_BUILD_DYNAMICS=0: mptc._dynamics is not built\n")
elif pin_prefix is None:
    sys.stderr.write(
        "WARNING: Pinocchio's headers (the pin wheel's cmeel.prefix) not found on sys.path: "
        "mptc._dynamics is not built (mptc makes the Pinocchio Python calls instead)\n"
    )
else:
    pin_lib = pin_prefix / "lib"
    ext_modules.append(
        Pybind11Extension(
            "mptc._dynamics",
            ["src/mptc/_dynamics.cpp"],
            include_dirs=[
                *eigen_include(),
                str(pin_prefix / "include"),
                str(pin_prefix / "include" / "pinocchio" / "deprecated"),
            ],
            library_dirs=[str(pin_lib)],
            libraries=["pinocchio_default", "boost_serialization"],
            # installed: site-packages/mptc/ next to site-packages/cmeel.prefix/lib; built in
            # place (or the wheel somewhere else): the folder found at build time
            extra_link_args=[
                "-Wl,-rpath,$ORIGIN/../cmeel.prefix/lib",
                f"-Wl,-rpath,{pin_lib}",
            ],
            cxx_std=17,
            define_macros=[
                *PINOCCHIO_MACROS,
                (
                    "MPTC_DYNAMICS_SOURCE_SHA256",
                    f'"{hashlib.sha256(DYNAMICS_SOURCE.read_bytes()).hexdigest()}"',
                ),
            ],
        )
    )

setup(ext_modules=ext_modules, cmdclass={"build_ext": KernelBuild})
