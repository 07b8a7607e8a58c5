"""The command line's stop signals (Ctrl-C, SIGTERM, SIGHUP): noted in :func:`held_stops` and
raised at its end, else raised at once as :class:`Terminated` or KeyboardInterrupt
(docs/command-line.md#held-imports)."""

from __future__ import annotations

import contextlib
import importlib
import signal
import sys
import threading
import types
from collections.abc import Iterable, Iterator
from typing import Any

__all__ = ["STOP_SIGNALS", "Terminated", "handled_stops", "held_stops", "hold_from_start",
           "import_quietly"]

#: The signals that stop a command: Ctrl-C, SIGTERM and, where there is one, SIGHUP.
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, n))


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP received: unwinds like Ctrl-C; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def stop_exception(signum: int) -> KeyboardInterrupt:
    """The exception a stop signal raises: KeyboardInterrupt for Ctrl-C, else Terminated."""
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


#: Whether a stop is only noted (in :func:`held_stops`), and the first one noted.
_holding = False
_held: int | None = None
#: The handlers before :func:`hold_from_start`, and whether its hold awaits the first block.
_before_start: dict[int, Any] = {}
_from_start = False
#: The last stop raised in :func:`handled_stops`; still set at the end if it was swallowed.
_raised: BaseException | None = None


def _on_stop(signum: int, frame: types.FrameType | None) -> None:
    """The handler of every stop signal: note it while the imports run, else raise it."""
    global _held, _raised
    if _holding:
        _held = signum if _held is None else _held
        return
    _raised = stop_exception(signum)
    raise _raised


def _default(signum: int) -> bool:
    """Whether ``signum`` still has the action it starts with (not set by a host program)."""
    current = signal.getsignal(signum)
    return current is signal.SIG_DFL or current is signal.default_int_handler


def hold_from_start() -> None:
    """Hold the default stop signals until the first :func:`held_stops` ends (main thread)."""
    global _holding, _from_start
    if threading.current_thread() is not threading.main_thread():
        return  # signals are the host's
    _holding = _from_start = True  # before the first handler: a stop meanwhile is noted
    try:
        for signum in STOP_SIGNALS:
            if _default(signum):
                _before_start[signum] = signal.signal(signum, _on_stop)
    finally:
        _holding = _from_start = bool(_before_start)


@contextlib.contextmanager
def handled_stops() -> Iterator[None]:
    """Inside, stop signals at their default action raise (main thread only); a stop swallowed
    where it landed (a ``__del__``) is raised again at the end, without "Exception ignored"."""
    global _raised
    hook = sys.unraisablehook
    main = threading.current_thread() is threading.main_thread()
    saved: dict[int, Any] = dict(_before_start) if main else {}

    def quiet(unraisable: Any) -> None:  # silent on the stop _on_stop raised
        if _raised is None or unraisable.exc_value is not _raised:
            hook(unraisable)

    if main:
        _before_start.clear()
        for signum in STOP_SIGNALS:
            if signum not in saved and _default(signum):
                saved[signum] = signal.signal(signum, _on_stop)
        sys.unraisablehook = quiet
    _raised = None
    try:
        yield
        if _raised is not None:
            raise _raised
    finally:
        _raised = None
        for signum, old in saved.items():
            signal.signal(signum, old)
        if main:
            sys.unraisablehook = hook


@contextlib.contextmanager
def held_stops() -> Iterator[None]:
    """Inside the block a stop is noted; the first one is raised when it ends."""
    global _holding, _held, _from_start
    outer = _holding and not _from_start  # the first block takes over the hold from start
    _from_start = False
    _holding = True
    try:
        yield
    finally:
        _holding = outer
        if not outer and _held is not None:
            signum, _held = _held, None
            raise stop_exception(signum)


def import_quietly(modules: Iterable[str]) -> None:
    """Import ``modules`` now, leaving out those not installed."""
    for name in modules:
        with contextlib.suppress(ImportError):
            importlib.import_module(name)
