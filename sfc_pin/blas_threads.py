"""One BLAS thread for small dense problems (threadpoolctl if installed; docs/command-line.md)."""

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
