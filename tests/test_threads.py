"""The tick runs with one BLAS thread and leaves the user's setting as it was (mptc.threads)."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (loads SciPy's OpenBLAS, the pool the kernel's products used)
from threadpoolctl import threadpool_info, threadpool_limits

from mptc import JointTask, MPTCLaw, TaskStack, robots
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


def test_a_controller_tick_runs_inside_the_limit(monkeypatch):
    model = robots.load("talos_left_leg")
    stack = TaskStack(model)
    stack.add(JointTask(model, model.joint_names), MPTCLaw(100.0, 10.0))
    ctrl = Controller(stack)
    seen: list[list[int]] = []
    update = model.update

    def spy(q, v):
        seen.append(_blas_threads())
        return update(q, v)

    monkeypatch.setattr(model, "update", spy)
    with threadpool_limits(limits=2, user_api="blas"):
        res = ctrl.compute(model.q_reference, np.zeros(model.nv))
        assert all(n == 2 for n in _blas_threads())
    assert seen and all(n == 1 for n in seen[0])
    assert np.isfinite(res.tau).all()


def test_the_shared_limit_is_found_once_per_process():
    assert one_blas_thread.limit == 1
    assert one_blas_thread.pools  # numpy's and SciPy's OpenBLAS at least
