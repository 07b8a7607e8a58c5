"""The ``sfc-pin`` command line.

Every subcommand prints a one-line ``error: ...`` and exits with status 2 on bad input, and
writes its output files only when it succeeds: all of them, checked before the run and moved
into place together at its end (:class:`sfc_pin.outputs.OutputSet`). Each subcommand lives in
its own module of :mod:`sfc_pin.app.commands`; this module assembles the parser and runs the
chosen one.

While a command runs, SIGTERM and SIGHUP are handled like Ctrl-C (:class:`Terminated`, a
KeyboardInterrupt): staged files are removed, a meshcat server is stopped, and the exit
status is 128 + the signal number (130 for Ctrl-C). A stop that arrives while a module is
being imported is held until the import is over (libraries such as trimesh catch
BaseException around their optional imports, which would swallow it), then raised; before
the handlers are installed (the first imports of the package) the signal's default action
ends the process, with the same status to a shell. Output into a closed pipe
(``sfc-pin robots | head -3``) ends the command quietly with status 141, as SIGPIPE would.
Warnings are printed as one ``warning: ...`` line each.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import types
import warnings
from collections.abc import Iterator, Sequence
from typing import Any, TextIO

from sfc_pin.errors import SfcPinError

__all__ = ["EXIT_BAD_INPUT", "EXIT_BROKEN_PIPE", "Terminated", "build_parser", "main",
           "raise_pending_stop", "stop_handled", "stop_signals_raise", "version_text"]

#: Exit status of a command refused for bad input (argparse's own).
EXIT_BAD_INPUT = 2
#: Exit status when standard output was closed by its reader: 128 + SIGPIPE.
EXIT_BROKEN_PIPE = 128 + 13
#: Signals handled like Ctrl-C while a command runs.
_STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))
#: Seconds between two looks at whether an import that holds back a stop is over.
_RETRY_S = 0.05


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP received: unwinds like Ctrl-C; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: The stop signal not yet delivered for good (None: none is): held while an import ran,
#: or raised but possibly swallowed; sent again every _RETRY_S until it is handled.
_held: int | None = None
#: The stop exception last raised (to tell it on its way from swallowed).
_raised: BaseException | None = None


#: Folder of this package: its modules' imports never swallow a stop.
_PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _importing(frame: types.FrameType | None) -> bool:
    """Whether ``frame`` runs inside the import of a module from outside this package (a
    module's top-level code run by the import machinery), where a library's guard around
    an optional import may catch BaseException."""
    while frame is not None:
        outer = frame.f_back
        if frame.f_code.co_name == "<module>" and outer is not None \
                and outer.f_code.co_filename.startswith("<frozen importlib") \
                and not os.path.abspath(frame.f_code.co_filename).startswith(_PACKAGE):
            return True
        frame = outer
    return False


def _on_its_way(stop: BaseException | None) -> bool:
    """Whether ``stop`` is being handled (an ``except``, ``finally`` or ``__exit__`` that it
    runs, or one of an exception raised while it does): it is unwinding, not lost."""
    if stop is None:
        return False
    current = sys.exc_info()[1]
    seen = 0
    while current is not None and seen < 100:
        if current is stop:
            return True
        current = current.__context__
        seen += 1
    return False


def _stop(signum: int) -> KeyboardInterrupt:
    """The exception a stop signal raises: KeyboardInterrupt for Ctrl-C, else Terminated."""
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


def _retry_held(signum: int, main: int) -> None:
    """Send the stop again to the main thread every _RETRY_S until it is handled (a
    signal, not a simulated one, so that a blocking call returns too)."""
    import time

    while _held == signum:
        time.sleep(_RETRY_S)
        if _held == signum:
            with contextlib.suppress(OSError, ValueError):
                signal.pthread_kill(main, signum)


def _raise_terminated(signum: int, frame: types.FrameType | None) -> None:
    """The handler of the stop signals: raise the stop, and make sure it is not lost.

    Some code swallows exceptions: libraries' guards around optional imports catch
    BaseException (trimesh, yourdfpy), and Python ignores what an at-fork hook, a
    ``__del__`` or a weakref callback raises. So during the import of a module from outside
    this package the stop is held (not raised) until the import is over; and a raised stop
    is sent again every _RETRY_S until :func:`stop_handled` says it arrived (or the block of
    :func:`stop_signals_raise` ends), raised again each time it is found neither unwinding
    nor handled."""
    global _held, _raised
    if _held is None or _held != signum:
        import threading

        _held = signum
        threading.Thread(target=_retry_held, args=(signum, threading.get_ident()),
                         daemon=True, name="sfc-pin pending stop").start()
    if _importing(frame) or _on_its_way(_raised):
        return
    _raised = _stop(signum)
    raise _raised


def stop_handled() -> None:
    """Say that the stop raised by a signal has been handled (caught where the command
    ends): it is not sent again."""
    global _held, _raised
    _held, _raised = None, None


def raise_pending_stop() -> None:
    """Raise a stop signal that arrived during an import and is still held (a safe point:
    call it once the imports are done)."""
    if _held is not None and not _on_its_way(_raised):
        signum = _held
        stop_handled()
        raise _stop(signum)


@contextlib.contextmanager
def stop_signals_raise() -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`Terminated` inside the block, SIGINT
    KeyboardInterrupt (main thread only, and only where they still have their default
    action); a signal that arrives while a module is imported is raised once the import is
    over, and one whose exception was swallowed is raised again. The old handlers come
    back after."""
    import threading

    saved: dict[int, Any] = {}
    previous_hook = sys.unraisablehook

    def unraisable(info: Any) -> None:
        """A stop that Python ignores (raised in an at-fork hook, a ``__del__``): not
        printed, since it is sent again."""
        if info.exc_value is None or info.exc_value is not _raised:
            previous_hook(info)

    if threading.current_thread() is threading.main_thread():
        sys.unraisablehook = unraisable
        for sig in _STOP_SIGNALS:
            if signal.getsignal(sig) is signal.SIG_DFL:
                saved[sig] = signal.signal(sig, _raise_terminated)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            saved[signal.SIGINT] = signal.signal(signal.SIGINT, _raise_terminated)
    try:
        yield
        raise_pending_stop()
    finally:
        stop_handled()  # the stop, if any, leaves the block: it is not lost
        for sig, old in saved.items():
            signal.signal(sig, old)
        if sys.unraisablehook is unraisable:
            sys.unraisablehook = previous_hook




def _one_line(message: Warning | str, category: type[Warning], filename: str, lineno: int,
              file: TextIO | None = None, line: str | None = None) -> None:
    """``warnings.showwarning`` for the command line: ``warning: <message>``."""
    from sfc_pin.app.arguments import warn

    warn(_flat(str(message)), file)


def _flat(text: str) -> str:
    """``text`` on one line."""
    return "; ".join(part.strip() for part in text.strip().splitlines() if part.strip())


def _silence_stdout() -> None:
    """Point standard output at /dev/null, so that the final flush of a closed pipe does
    not fail again at exit."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def version_text() -> str:
    """``sfc-pin --version``: the version and which hot path runs."""
    from sfc_pin import __version__
    from sfc_pin.kernels import describe

    return f"sfc-pin {__version__}, hot path: {describe()}"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sfc-pin`` with all its subcommands."""
    from sfc_pin.app.commands import COMMANDS

    parser = argparse.ArgumentParser(
        prog="sfc-pin",
        description="Sectorial fuzzy motion-tracking control (Santibanez, Kelly & Llama) for "
                    "any fixed-base robot, on Pinocchio.")
    parser.add_argument("--version", action="version", version=version_text())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sfc-pin``; returns the exit status (0 success, 2 bad input, 128 + N for
    signal N, 141 for a closed output pipe)."""
    try:
        with stop_signals_raise(), warnings.catch_warnings():
            warnings.showwarning = _one_line
            parser = build_parser()
            raise_pending_stop()
            args = parser.parse_args(argv)
            status = int(args.func(args))
            sys.stdout.flush()
            return status
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except (SfcPinError, OSError, MemoryError) as exc:
        # OSError: a file the command reads or writes; MemoryError: more than the machine has
        print(f"error: {_flat(str(exc)) or type(exc).__name__}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated as exc:
        print(f"terminated ({signal.Signals(exc.signum).name})", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 128 + signal.SIGINT


if __name__ == "__main__":
    sys.exit(main())
