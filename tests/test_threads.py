"""The tick runs with one BLAS thread and leaves the user's setting as it was (mptc.threads)."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (loads SciPy's OpenBLAS, the pool the kernel's products used)
from threadpoolctl import threadpool_info, threadpool_limits

from mptc import JointTask, MPTCLaw, TaskStack, kernel, robots, threads
from mptc.controller import Controller
from mptc.threads import BlasThreadLimit, one_blas_thread


def _blas_threads() -> list[int]:
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_inside_every_pool_has_one_thread_and_after_the_users_setting_is_back():
    lim = BlasThreadLimit(1)
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        assert before and all(n == 2 for n in before)
        with lim:
            assert all(n == 1 for n in _blas_threads())
            with lim:  # nested: still one thread, and the inner exit restores nothing
                pass
            assert all(n == 1 for n in _blas_threads())
        assert _blas_threads() == before


def test_concurrent_ticks_restore_the_setting_once():
    """Two Python threads in overlapping ticks: the last exit restores the user's count."""
    lim = BlasThreadLimit(1)
    inside, release = threading.Barrier(2), threading.Event()

    def tick() -> None:
        with lim:
            inside.wait(timeout=10)
            release.wait(timeout=10)

    with threadpool_limits(limits=2, user_api="blas"):
        workers = [threading.Thread(target=tick) for _ in range(2)]
        for w in workers:
            w.start()
        release.set()
        for w in workers:
            w.join(timeout=10)
        assert all(n == 2 for n in _blas_threads())


def test_an_exception_inside_restores_the_setting():
    lim = BlasThreadLimit(1)
    with threadpool_limits(limits=2, user_api="blas"):
        with pytest.raises(ZeroDivisionError), lim:
            _ = 1 / 0
        assert all(n == 2 for n in _blas_threads())


def _threads_seen_in_a_tick(monkeypatch, backend: str) -> list[int]:
    """The BLAS pools' thread counts inside a talos_left_leg tick (the user's setting: 2)."""
    model = robots.load("talos_left_leg")
    stack = TaskStack(model)
    stack.add(JointTask(model, model.joint_names), MPTCLaw(100.0, 10.0))
    ctrl = Controller(stack, backend=backend)
    seen: list[list[int]] = []
    update = model.update

    def spy(q, v):
        seen.append(_blas_threads())
        return update(q, v)

    monkeypatch.setattr(model, "update", spy)  # the first tick runs the Python pass
    with threadpool_limits(limits=2, user_api="blas"):
        res = ctrl.compute(model.q_reference, np.zeros(model.nv))
        assert all(n == 2 for n in _blas_threads())
    assert np.isfinite(res.tau).all()
    assert seen
    return seen[0]


def test_a_numpy_tick_runs_inside_the_limit(monkeypatch):
    assert all(n == 1 for n in _threads_seen_in_a_tick(monkeypatch, "numpy"))


@pytest.mark.skipif(not kernel.available(), reason="compiled kernel not built")
def test_a_small_compiled_tick_skips_the_switch_and_a_large_one_takes_it(monkeypatch):
    assert all(p.openblas for p in one_blas_thread.pools)  # this machine: numpy's, SciPy's
    assert all(n == 2 for n in _threads_seen_in_a_tick(monkeypatch, "compiled"))
    monkeypatch.setattr(threads, "OPENBLAS_ONE_THREAD_BELOW", 4)  # the leg's 6 DoF: "large"
    assert all(n == 1 for n in _threads_seen_in_a_tick(monkeypatch, "compiled"))


def test_needs_limit_follows_backend_size_and_library(monkeypatch):
    assert threads.needs_limit(3, numpy_backend=True)
    assert threads.needs_limit(threads.OPENBLAS_ONE_THREAD_BELOW, numpy_backend=False)
    assert not threads.needs_limit(threads.OPENBLAS_ONE_THREAD_BELOW - 1, numpy_backend=False)
    other = threads._Pool("libmkl_rt.so", lambda: 2, lambda n: None)  # its own thresholds
    monkeypatch.setattr(one_blas_thread, "_pools", [*one_blas_thread.pools, other])
    assert threads.needs_limit(3, numpy_backend=False)


def test_the_shared_limit_is_found_once_per_process():
    assert one_blas_thread.limit == 1
    assert one_blas_thread.pools  # numpy's and SciPy's OpenBLAS at least
