"""One BLAS thread for the package's small dense problems (docs/command-line.md#one-blas-thread),
through threadpoolctl when installed (the ``identify`` and ``test`` extras); same results."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

__all__ = ["one_blas_thread"]


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Within it, one BLAS thread for NumPy's and SciPy's libraries; usable as a decorator."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    import scipy.linalg  # noqa: F401  (its BLAS loaded, so that the limit reaches it)

    with threadpool_limits(1, "blas"):
        yield
