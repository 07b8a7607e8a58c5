"""One BLAS thread for the package's small dense problems.

The default design (its low-gravity posture's least squares, its SVDs and linear programs)
and identification solve matrices of tens to a few hundred rows. OpenBLAS gives them a
thread per core, which on a shared machine (other processes, test workers) makes each call
tens of times slower: a 95 x 101 SVD took 0.39 s with two threads on two busy cores against
9 ms with one. :func:`one_blas_thread` limits them through threadpoolctl when it is
installed (the ``identify`` and ``test`` extras); results are the same either way.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

__all__ = ["one_blas_thread"]


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Within it, one BLAS thread for NumPy's and SciPy's libraries (nothing changes
    without threadpoolctl). SciPy's linear algebra is loaded first: a limit reaches only
    the libraries loaded when it is set. Usable as a decorator."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    import scipy.linalg  # noqa: F401  (its BLAS loaded, so that the limit reaches it)

    with threadpool_limits(1, "blas"):
        yield
