"""Type stub of the x86-64-v3 build of the compiled kernel: the same functions as mptc._kernel."""

from mptc._kernel import *  # noqa: F403
