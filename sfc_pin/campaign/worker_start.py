"""The set-up of each worker of a local Dask cluster (a worker preload: :func:`dask_setup`)."""

from __future__ import annotations

from sfc_pin.campaign.engines import worker_signals

__all__ = ["dask_setup"]


def dask_setup(worker: object) -> None:
    """Give the starting ``worker``'s process a pool worker's signals."""
    worker_signals()
