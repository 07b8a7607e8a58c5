"""The stop handler of the command line (sfc_pin.stops), in this process."""

from __future__ import annotations

import os
import signal
import sys

import pytest

from sfc_pin.stops import handled_stops


class _SignalsWhenCollected:
    """Sends this process SIGINT from its ``__del__``, where Python swallows an exception."""

    def __del__(self) -> None:
        os.kill(os.getpid(), signal.SIGINT)


def test_a_stop_swallowed_in_a_finaliser_is_raised_when_the_block_ends():
    """Ctrl-C landing in a ``__del__`` (as in a Dask future's, collected in a campaign):
    Python ignores the KeyboardInterrupt there, so the block raises it when it ends instead
    of letting the command finish as if none came; without a stop it ends quietly."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # as a command has it
    try:
        with pytest.raises(KeyboardInterrupt), handled_stops():
            finaliser = _SignalsWhenCollected()
            del finaliser
            reached = True
        assert reached  # the block ran to its end: the exception did not come from the del
        with handled_stops():
            pass
    finally:
        signal.signal(signal.SIGINT, before)


class _FailsWhenCollected:
    """Raises ValueError from its ``__del__``: an unraisable exception of its own."""

    def __del__(self) -> None:
        raise ValueError("not a stop")


def test_a_swallowed_stop_is_not_reported_as_ignored():
    """The stop a finaliser swallowed is not reported ("Exception ignored in ...", the
    traceback a Dask future's ``__del__`` printed under SIGTERM), while another exception a
    finaliser swallows still reaches the hook the host had; the host's hook is back after."""
    reported = []

    def host(unraisable):
        reported.append(type(unraisable.exc_value))

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    hook, sys.unraisablehook = sys.unraisablehook, host
    try:
        with pytest.raises(KeyboardInterrupt), handled_stops():
            finaliser = _SignalsWhenCollected()
            del finaliser
            failing = _FailsWhenCollected()
            del failing
        assert reported == [ValueError]
        assert sys.unraisablehook is host
    finally:
        sys.unraisablehook = hook
        signal.signal(signal.SIGINT, before)
