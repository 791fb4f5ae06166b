"""Shared pieces of the bench scripts: a machine-speed gauge, the timing summary (p50, p99,
max: a 1 kHz controller is judged by its worst ticks, not its median), the clean environment
the tick benches run in, the BLAS thread pools seen, and a second mptc process as load.

Environment. This machine sets ``OPENBLAS_CORETYPE`` and ``OPENBLAS_L2_SIZE`` as a local
workaround; a user's environment has neither, and no thread variables either
(``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``, ...). :func:`reexec_clean` restarts the bench
without the two OpenBLAS variables (before anything is timed); :data:`REMOVED_VARS` lists
them. The load process gets the same environment.

Load (:class:`Load`). ``python bench/_timing.py --load-worker`` is a second mptc process
that runs the Talos QP tick of ``bench_qp_tick.py`` (QPController.compute, daqp, SciPy's
OpenBLAS) in an endless loop; :class:`Load` starts it beside the measurement, waits until it
ticks, and kills it (by its own pid) at the end. This is the situation of a controller
beside a second controller, a campaign worker or the test suite.

The worker can also be run by hand: ``python bench/_timing.py --load-worker``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: set on this machine only as a workaround; removed for the measured process and the load
REMOVED_VARS = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
#: thread variables a user's environment does not have (reported when present)
THREAD_VARS = (
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)
_REEXEC_MARK = "MPTC_BENCH_CLEAN_ENV"


def calibration_ms() -> float:
    """A fixed pure-Python loop [ms] (best of 5): shows how fast the machine is right now."""
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        s = 0
        for i in range(200_000):
            s += i
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def summary(samples: list[np.ndarray], medians: list[float] | None = None) -> dict[str, float]:
    """Over all rounds' samples [us]: p50, p99, max (the latency figures), and for older
    callers median (= p50), p90, mean and the best round's median; n = number of samples."""
    all_ = np.concatenate([np.asarray(s, float).ravel() for s in samples])
    if medians is None:
        medians = [float(np.median(s)) for s in samples if len(s)]
    p50, p90, p99 = np.percentile(all_, [50, 90, 99])
    return {
        "p50": float(p50),
        "p99": float(p99),
        "max": float(all_.max()),
        "median": float(p50),
        "p90": float(p90),
        "mean": float(all_.mean()),
        "best_round_median": min(medians),
        "n": int(all_.size),
    }


def fmt_latency(r: dict[str, float]) -> str:
    """'p50 / p99 / max' of a :func:`summary` [us], fixed width."""
    return f"{r['p50']:8.1f} {r['p99']:8.1f} {r['max']:9.1f}"


LATENCY_HEADER = f"{'p50':>8s} {'p99':>8s} {'max':>9s}"


# ------------------------------------------------------------------ environment
def clean_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """``base`` (default os.environ) without :data:`REMOVED_VARS`."""
    env = dict(os.environ if base is None else base)
    for k in REMOVED_VARS:
        env.pop(k, None)
    return env


def reexec_clean(keep: bool = False) -> None:
    """Restart this script (same interpreter and arguments) without :data:`REMOVED_VARS`
    when any is set: OpenBLAS reads them when it is loaded, so they must be gone before
    numpy starts. Call it first in ``main``; ``keep`` (``--keep-env``) skips it."""
    if keep or os.environ.get(_REEXEC_MARK) or not any(k in os.environ for k in REMOVED_VARS):
        return
    env = clean_env()
    env[_REEXEC_MARK] = "1"
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, *sys.argv], env)


def blas_report(import_scipy: bool = True) -> str:
    """The BLAS/OpenMP thread pools loaded in this process (threadpoolctl) with their thread
    counts, the removed and thread variables seen, and nproc. ``import_scipy``: load SciPy's
    own OpenBLAS first (the one mptc's tick uses)."""
    try:
        if import_scipy:
            import scipy.linalg  # noqa: F401
        from threadpoolctl import threadpool_info

        pools = ", ".join(
            f"{p.get('internal_api')} {p.get('version') or ''} ({Path(p['filepath']).parent.name}"
            f"/{Path(p['filepath']).name.split('-')[0]}): {p['num_threads']} threads".replace(
                "  ", " "
            )
            for p in threadpool_info()
        )
    except ImportError:
        pools = "threadpoolctl not installed"
    seen = [f"{k}={os.environ[k]}" for k in (*REMOVED_VARS, *THREAD_VARS) if k in os.environ]
    return (
        f"BLAS pools: {pools or 'none'}; nproc {os.cpu_count()}; "
        f"env: {', '.join(seen) if seen else 'no thread or OPENBLAS_* variables'}"
    )


def blas_limit(threads: int | None):
    """A context limiting every BLAS/OpenMP pool to ``threads`` (threadpoolctl), or doing
    nothing for None: for the ``--blas-threads`` option of the benches."""
    import contextlib

    if threads is None:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=threads)


def provenance() -> str:
    """What made a result: the git commit of mptc's tree (``+dirty`` with uncommitted
    changes outside bench/results), the compiled kernel (variant, flags), the compiled dynamics pass, and the
    versions of Pinocchio, MuJoCo and NumPy."""
    import mptc
    from mptc import dynamics, kernel

    root = Path(mptc.__file__).resolve().parents[2]
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short=10", "HEAD"],
            capture_output=True, text=True, check=True, timeout=10,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            # the results a bench writes (tracked) do not make the tree dirty
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--",
             ".", ":!bench/results"],
            capture_output=True, text=True, check=True, timeout=10,
        ).stdout.strip()  # fmt: skip
        commit = sha + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        commit = "unknown (not a git checkout)"
    ks = kernel.status()
    build = f"kernel {ks.variant} [{ks.build_flags}]" if ks.available else f"kernel: {ks.reason}"
    import pinocchio

    try:
        import mujoco

        mj = mujoco.__version__
    except ImportError:
        mj = "not installed"
    return (
        f"commit {commit}; {build}; _dynamics {dynamics.status()}; pin {pinocchio.__version__}, "
        f"mujoco {mj}, numpy {np.__version__}"
    )


def header(argv: list[str] | None) -> None:
    """The lines every tick bench starts with: command, versions and build, speed gauge, BLAS
    pools."""
    import platform

    import mptc

    args = argv if argv is not None else sys.argv[1:]
    print("command: python " + " ".join([sys.argv[0], *args]))
    print(f"mptc {mptc.__file__}  python {platform.python_version()}  numpy {np.__version__}")
    print(provenance())
    print(blas_report())
    print(f"calibration loop: {calibration_ms():.2f} ms (smaller = faster machine right now)")


# ------------------------------------------------------------------ load
class Load:
    """A second mptc process beside the measurement (module docstring), as a context
    manager: ``with Load(): ...`` starts it, returns once it ticks, kills it on exit."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None

    def __enter__(self) -> Load:
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / "_timing.py"), "--load-worker"],
            env=clean_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()  # "ready" once built and warmed up
        if not line.startswith("ready"):
            self.__exit__(None, None, None)
            raise RuntimeError(f"the load process did not start (said {line!r})")
        return self

    def __exit__(self, *exc: object) -> None:
        p = self.proc
        if p is None:
            return
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        if p.stdout is not None:
            p.stdout.close()
        self.proc = None

    @property
    def description(self) -> str:
        return "a second process running the Talos QP tick (bench_qp_tick) in an endless loop"


def idle_and_loaded(run, load: bool) -> list[tuple[str, object]]:
    """``[("idle", run())]``, and with ``load`` also ``("loaded", run())`` measured beside a
    :class:`Load` (started after the idle run, killed before returning)."""
    out: list[tuple[str, object]] = [("idle", run())]
    if load:
        with Load():
            out.append(("loaded", run()))
    return out


def _load_worker() -> int:
    sys.path.insert(0, str(HERE))
    from bench_qp_tick import build, states

    model, ctrl = build()
    sts = states(model, q_scale=0.005, v_scale=0.05)
    for i in range(200):
        ctrl.compute(*sts[i % len(sts)], 1e-3 * i)
    parent = os.getppid()
    print("ready", flush=True)
    i = 0
    while True:
        q, v = sts[i % len(sts)]
        ctrl.compute(q, v, 1e-3 * i)
        i += 1
        if i % 1000 == 0 and os.getppid() != parent:  # the bench died without killing us
            return 0


if __name__ == "__main__":
    if sys.argv[1:] == ["--load-worker"]:
        raise SystemExit(_load_worker())
    print(__doc__)
