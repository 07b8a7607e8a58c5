"""Stop signals of the command line: Ctrl-C (SIGINT), SIGTERM and SIGHUP.

While a command imports what it will use (:func:`held_stops`) a stop is only noted, and
raised once the imports are over; otherwise one plain handler raises :class:`Terminated`
(SIGTERM, SIGHUP) or KeyboardInterrupt (SIGINT) in the main thread: the command unwinds as for
Ctrl-C and exits with 128 + the signal number. No thread re-sends a signal, nothing is forked.
Why: docs/command-line.md#held-imports.
"""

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


#: Whether a stop is only noted (while :func:`held_stops` runs), and the first one noted.
_holding = False
_held: int | None = None
#: The handlers the stop signals had before :func:`hold_from_start`, and whether its hold
#: is still to be taken over by the first :func:`held_stops` block.
_before_start: dict[int, Any] = {}
_from_start = False
#: The last stop raised inside :func:`handled_stops`: still set when the block ends without
#: it, the exception was swallowed where it landed (a ``__del__``, a finaliser), which
#: Python reports as "Exception ignored".
_raised: BaseException | None = None


def _on_stop(signum: int, frame: types.FrameType | None) -> None:
    """The handler of every stop signal: note it while the imports run, else raise it."""
    global _held, _raised
    if _holding:
        _held = signum if _held is None else _held
        return
    _raised = stop_exception(signum)
    raise _raised


def _quiet_about_stops(hook: Any) -> Any:
    """``sys.unraisablehook`` that stays silent on the stop :func:`_on_stop` raised (a
    finaliser swallowed it; :func:`handled_stops` raises it again) and passes the rest on."""
    def quiet(unraisable: Any) -> None:
        if _raised is None or unraisable.exc_value is not _raised:
            hook(unraisable)
    return quiet


def _default(signum: int) -> bool:
    """Whether ``signum`` still has the action it starts with (not set by a host program)."""
    current = signal.getsignal(signum)
    return current is signal.SIG_DFL or current is signal.default_int_handler


def hold_from_start() -> None:
    """Hold the stop signals from now on (the console script's first call): a stop during the
    first imports is raised by the first :func:`held_stops` block, never inside an import.
    Only signals still at their default action are taken, none outside the main thread."""
    global _holding, _from_start
    if threading.current_thread() is not threading.main_thread():
        return  # signals are the host's
    # holding before the first handler is set: a stop while the others are set is noted
    _holding = _from_start = True
    try:
        for signum in STOP_SIGNALS:
            if _default(signum):
                _before_start[signum] = signal.signal(signum, _on_stop)
    finally:
        _holding = _from_start = bool(_before_start)


@contextlib.contextmanager
def handled_stops() -> Iterator[None]:
    """Inside the block the stop signals raise (in the main thread, those still at their
    default action: a host program's handlers stay), the old handlers back after; signals
    held since :func:`hold_from_start` keep this handler, then get back their own. A stop
    whose exception was swallowed where it landed (a ``__del__``) is raised again at the end,
    without Python's "Exception ignored" report of it (``sys.unraisablehook`` for the block)."""
    global _raised
    saved: dict[int, Any] = {}
    hook = sys.unraisablehook
    main = threading.current_thread() is threading.main_thread()
    if main:
        saved.update(_before_start)
        _before_start.clear()
        for signum in STOP_SIGNALS:
            if signum not in saved and _default(signum):
                saved[signum] = signal.signal(signum, _on_stop)
        sys.unraisablehook = _quiet_about_stops(hook)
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
    """Inside the block a stop signal is noted, not raised; the first one noted is raised
    when the block ends (also in place of an exception leaving it)."""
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
    """Import ``modules`` now, leaving out those not installed (the command that needs one
    says which extra brings it)."""
    for name in modules:
        with contextlib.suppress(ImportError):
            importlib.import_module(name)
