"""The set-up of each worker of a local Dask cluster, run by Dask as the worker starts (a
worker preload: :func:`dask_setup`)."""

from __future__ import annotations

from sfc_pin.campaign.engines import worker_signals

__all__ = ["dask_setup"]


def dask_setup(worker: object) -> None:
    """Give the starting ``worker``'s process a pool worker's signals (Ctrl-C left to the
    calling process, which stops the workers: :func:`~sfc_pin.campaign.engines.worker_signals`)."""
    worker_signals()
