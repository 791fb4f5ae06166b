"""Build of the optional compiled kernel ``mptc._kernel`` (everything else is in pyproject.toml).

The kernel is C++ (Eigen headers from the ``cmeel-eigen`` wheel, bindings by pybind11), built
with ``-O3 -march=native`` for the machine that installs the package; set
``MPTC_PORTABLE_KERNEL=1`` to build without ``-march=native`` (e.g. for a wheel that runs on
other CPUs). If it cannot be compiled the install goes on without it and mptc uses its numpy
code path (same results, slower): see ``mptc.kernel``.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension, build_ext
from setuptools import setup


def eigen_include() -> list[str]:
    """Eigen's header folder: from the cmeel-eigen wheel on sys.path, else the system's."""
    for entry in sys.path:
        p = Path(entry) / "cmeel.prefix" / "include" / "eigen3"
        if (p / "Eigen" / "Dense").is_file():
            return [str(p)]
    return [p for p in ("/usr/include/eigen3", "/usr/local/include/eigen3") if Path(p).is_dir()]


flags = ["-O3", "-DNDEBUG"]
if os.environ.get("MPTC_PORTABLE_KERNEL", "0") != "1":
    flags.append("-march=native")

SOURCE = Path(__file__).parent / "src" / "mptc" / "_kernel.cpp"
# mptc.kernel compares this with the source next to it: a stale build is never used
source_sha256 = hashlib.sha256(SOURCE.read_bytes()).hexdigest()

kernel = Pybind11Extension(
    "mptc._kernel",
    ["src/mptc/_kernel.cpp"],
    include_dirs=eigen_include(),
    cxx_std=17,
    extra_compile_args=flags,
    define_macros=[("MPTC_KERNEL_SOURCE_SHA256", f'"{source_sha256}"')],
)
kernel.optional = True  # a failed compile leaves mptc on its numpy path (see mptc.kernel)

setup(ext_modules=[kernel], cmdclass={"build_ext": build_ext})
