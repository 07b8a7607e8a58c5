"""The package's small dense problems run on one BLAS thread (sfc_pin.blas_threads)."""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import sfc_pin.control.design as design
from sfc_pin.blas_threads import one_blas_thread


def _blas_threads() -> list[int]:
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_one_blas_thread_limits_every_blas_and_restores_them():
    """Inside, every BLAS library NumPy and SciPy load (SciPy's included) runs one thread;
    after, each has the count it had before."""
    with threadpool_limits(2, "blas"):
        with one_blas_thread():
            inside = _blas_threads()
        after = _blas_threads()
    assert inside and all(n == 1 for n in inside), inside
    assert all(n == 2 for n in after), after


def test_default_motion_designs_on_one_blas_thread(arm, monkeypatch):
    """The default design's work (its trajectories, banks and least squares) runs inside
    the limit."""
    seen: list[list[int]] = []

    class Stop(Exception):
        pass

    def trajectory(*args, **kwargs):
        seen.append(_blas_threads())
        raise Stop

    monkeypatch.setattr(design, "default_trajectory", trajectory)
    with threadpool_limits(2, "blas"), pytest.raises(Stop):
        design.default_motion(arm, 1.0)
    assert seen and all(n == 1 for n in seen[0]), seen
