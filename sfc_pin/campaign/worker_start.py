"""What the fork server of a local Dask cluster imports before it forks the workers.

Importing this module imports the run code (so that a forked worker has it, and
pinocchio, without importing anything) and sets the signals as the process pool's workers
have them (:func:`~sfc_pin.campaign.engines.worker_signals`: Ctrl-C left to the calling
process, which stops the workers). The fork server passes them on to every worker it forks.
"""

from __future__ import annotations

from sfc_pin.campaign.engines import worker_signals

__all__: list[str] = []

worker_signals()
