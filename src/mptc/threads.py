"""One BLAS thread for the duration of a control tick, without touching the user's setting.

Why: SciPy's and NumPy's OpenBLAS start one thread per core. A tick's matrices are small
(<= ~100 x 100), so threads never help it; beside a second process whose pool also spins
(a second controller, a campaign worker, a test run) they wait for cores they cannot get,
and the Talos tick went from ~0.2 ms to several ms (issue 20, DESIGN.md). A tick must not
depend on a pool it does not control, so :meth:`mptc.controller.Controller.compute` runs
inside :data:`one_blas_thread`:

    with one_blas_thread:      # every loaded BLAS pool at 1 thread
        ...                    # the tick
    # each pool back at the size it had before (the user's OPENBLAS_NUM_THREADS, or what
    # threadpoolctl / numpy set) -- the process's global setting is never changed

The pools are found once per process with `threadpoolctl
<https://github.com/joblib/threadpoolctl>`_ (the libraries loaded at the first tick; call
:meth:`BlasThreadLimit.rescan` after loading another BLAS). OpenBLAS pools are switched
through their own C API (``openblas_get_num_threads`` / ``openblas_set_num_threads``, under
the symbol names SciPy's and NumPy's builds export), four C calls per library and tick
(~1 us); any other BLAS (MKL, BLIS) through threadpoolctl's controller. Nested and
concurrent uses (two controllers in two Python threads) share one counter: the outermost
entry sets the limit, the last exit restores it.

Where the limit is not taken. Switching a pool costs more than the call suggests: the Talos
QP tick of the compiled backend read ~10 % faster at the median without it, beside a busy
second process (``python bench/tick_ratios.py --only blas``), because
``openblas_set_num_threads`` touches the pool's worker threads, which then compete for the
cores. The compiled backend does its dense products itself, and the small ones left in
Python stay below OpenBLAS's own threshold for using more than one thread (its interface
runs gemm single-threaded up to m n k = 65536 x 4 and gemv up to m n = 2304 x 4):
:func:`needs_limit` says whether a tick whose largest matrix dimension is ``max_dim`` must
still take the limit -- always on the numpy backend, for any non-OpenBLAS pool (MKL, BLIS,
an OpenBLAS on OpenMP: their thresholds are their own), and from ``max_dim`` =
:data:`OPENBLAS_ONE_THREAD_BELOW` on.

``MPTC_BLAS_THREADS=keep`` in the environment switches the limit off (for measuring what it
does; nothing else should need it).
"""

from __future__ import annotations

import ctypes
import itertools
import os
import threading
from collections.abc import Callable
from typing import Any

#: OpenBLAS's exported names of its thread API: SciPy's wheels prefix them, NumPy's
#: 64-bit-integer build suffixes them
_PREFIXES = ("", "scipy_")
_SUFFIXES = ("", "64_", "_64")


class _Pool:
    """One library's thread pool: get and set its size."""

    __slots__ = ("name", "get", "set", "openblas")

    def __init__(
        self,
        name: str,
        get: Callable[[], int | None],
        set_: Callable[[int], Any],
        openblas: bool = False,
    ):
        self.name, self.get, self.set = name, get, set_
        #: a pthreads OpenBLAS driven through its own C API (:func:`needs_limit`)
        self.openblas = openblas


def _openblas_pool(filepath: str, dynlib: ctypes.CDLL) -> _Pool | None:
    """The pool of an OpenBLAS library through its C API, or None when it exports none."""
    for pre, suf in itertools.product(_PREFIXES, _SUFFIXES):
        get = getattr(dynlib, f"{pre}openblas_get_num_threads{suf}", None)
        set_ = getattr(dynlib, f"{pre}openblas_set_num_threads{suf}", None)
        if get is not None and set_ is not None:
            get.restype, get.argtypes = ctypes.c_int, []
            set_.restype, set_.argtypes = None, [ctypes.c_int]
            return _Pool(filepath, get, set_, openblas=True)
    return None


def _find_pools() -> list[_Pool]:
    """Every BLAS pool loaded in this process (threadpoolctl's scan)."""
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # a core dependency; without it the tick runs unlimited
        return []
    pools: list[_Pool] = []
    for lc in ThreadpoolController().lib_controllers:
        if lc.user_api != "blas":  # OpenMP pools (libgomp ...): no tick code runs on them
            continue
        pool = None
        if lc.internal_api == "openblas" and getattr(lc, "threading_layer", "") != "openmp":
            pool = _openblas_pool(lc.filepath, lc.dynlib)
        if pool is None:  # MKL, BLIS, an OpenBLAS on OpenMP: threadpoolctl's API
            pool = _Pool(lc.filepath, lc.get_num_threads, lc.set_num_threads)
        pools.append(pool)
    return pools


class BlasThreadLimit:
    """A re-entrant, thread-safe context manager: every BLAS pool at ``limit`` threads
    inside, restored on the outermost exit (module docstring)."""

    def __init__(self, limit: int = 1) -> None:
        self.limit = int(limit)
        self._lock = threading.Lock()
        self._depth = 0
        self._saved: list[tuple[_Pool, int]] = []
        self._pools: list[_Pool] | None = None
        self._pid = -1
        self.enabled = os.environ.get("MPTC_BLAS_THREADS", "") != "keep"

    @property
    def pools(self) -> list[_Pool]:
        """The pools found (scanned on first use in each process: a fork has its own)."""
        if self._pools is None or self._pid != os.getpid():
            self._pools, self._pid = _find_pools(), os.getpid()
        return self._pools

    def rescan(self) -> None:
        """Find the loaded pools again (after another BLAS library was loaded)."""
        with self._lock:
            self._pools = None

    def __enter__(self) -> BlasThreadLimit:
        if not self.enabled:
            return self
        with self._lock:
            self._depth += 1
            if self._depth == 1:
                limit, saved = self.limit, self._saved
                for p in self.pools:
                    n = p.get()
                    if n is not None and n != limit:
                        p.set(limit)
                        saved.append((p, n))
        return self

    def __exit__(self, *exc: object) -> None:
        if not self.enabled:
            return
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                for p, n in self._saved:
                    p.set(n)
                self._saved.clear()

    def current(self) -> dict[str, int | None]:
        """Each pool's thread count now (library path -> threads), e.g. for ``mptc doctor``."""
        return {p.name: p.get() for p in self.pools}


#: the limit every control tick runs under (:meth:`mptc.controller.Controller.compute`)
one_blas_thread = BlasThreadLimit(1)

#: a tick whose matrices all have fewer rows and columns than this runs every OpenBLAS call
#: single-threaded by OpenBLAS's own rule (gemm: m n k <= 262144 = 64^3; gemv: m n < 9216)
OPENBLAS_ONE_THREAD_BELOW = 64


def needs_limit(max_dim: int, numpy_backend: bool) -> bool:
    """Whether a tick must run inside :data:`one_blas_thread` (module docstring): on the
    numpy backend always; on the compiled one unless every loaded BLAS pool is a pthreads
    OpenBLAS (the ones this module drives through its C API) and ``max_dim`` (the largest
    matrix dimension of the tick: task rows, nv, QP variables, rows) is below
    :data:`OPENBLAS_ONE_THREAD_BELOW`."""
    if numpy_backend or max_dim >= OPENBLAS_ONE_THREAD_BELOW:
        return True
    return not all(p.openblas for p in one_blas_thread.pools)


__all__ = ["BlasThreadLimit", "OPENBLAS_ONE_THREAD_BELOW", "needs_limit", "one_blas_thread"]
