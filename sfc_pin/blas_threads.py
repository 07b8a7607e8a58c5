"""One BLAS thread for the package's small dense problems (tens to a few hundred rows: the
default design's least squares, SVDs and linear programs, identification), which OpenBLAS's
thread per core makes many times slower on a shared machine
(docs/command-line.md#one-blas-thread). :func:`one_blas_thread` limits them through
threadpoolctl when it is installed (the ``identify`` and ``test`` extras); results are the
same either way.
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
