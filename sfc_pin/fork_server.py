"""The campaign fork server's first import: the run code, while a thread ends the server once its
starter is gone (docs/command-line.md#the-fork-servers-watch)."""

from __future__ import annotations

import atexit
import importlib
import os
import threading

__all__ = ["RUN_CODE", "STARTER_VARIABLE", "WATCH_PERIOD"]

#: The modules the workers run, imported here under watch.
RUN_CODE = ("sfc_pin.campaign.run",)
#: How often the thread checks that the starting process is alive [s].
WATCH_PERIOD = 0.05
#: The environment variable in which the starting process gives its process id.
STARTER_VARIABLE = "SFC_PIN_FORK_SERVER_STARTER"

_starter = os.environ.get(STARTER_VARIABLE, "")
_imported = threading.Event()


def _watch() -> None:
    """End this process (no clean-up: it has nothing to keep) once its starter is gone."""
    while True:
        if str(os.getppid()) != _starter:
            os._exit(0)
        if _imported.wait(WATCH_PERIOD):
            return


_watcher = threading.Thread(target=_watch, name="sfc-pin fork-server watch", daemon=True)
if _starter:  # started by start_method (not imported by another program)
    _watcher.start()
    atexit.register(os._exit, 0)  # no tear-down once the starter is gone: it would outlive it
try:
    for _name in RUN_CODE:
        importlib.import_module(_name)
finally:
    _imported.set()
    if _watcher.is_alive():
        _watcher.join()
