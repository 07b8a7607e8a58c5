"""A meshcat server process and the client connected to it, stopped however the program ends.

A meshcat server is a separate process. :func:`start_meshcat` returns a :class:`MeshcatServer`
that stops it on ``close()`` or at the end of a ``with`` block, and at interpreter exit or on
SIGTERM / SIGHUP for servers still running. meshcat (the ``viz`` extra) is imported only when
:func:`meshcat_modules` runs.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import signal
import subprocess
import threading
import types
import weakref
from typing import Any

from sfc_pin.errors import MissingDependencyError

__all__ = [
    "STOP_TIMEOUT",
    "MeshcatServer",
    "meshcat_modules",
    "start_meshcat"
]

STOP_TIMEOUT = 5.0
"""How long a server may take to exit after SIGTERM before it is killed [s]."""


def meshcat_modules() -> types.SimpleNamespace:
    """The meshcat modules and Pinocchio's visualizer; MissingDependencyError when absent."""
    try:
        import meshcat
        import meshcat.animation
        import meshcat.commands
        import meshcat.geometry
        import umsgpack
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        raise MissingDependencyError("meshcat", extra="viz") from exc
    return types.SimpleNamespace(meshcat=meshcat, animation=meshcat.animation,
                                 commands=meshcat.commands, geometry=meshcat.geometry,
                                 umsgpack=umsgpack, Visualizer=MeshcatVisualizer)


_SERVERS: weakref.WeakSet[MeshcatServer] = weakref.WeakSet()
_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))
_lock = threading.RLock()  # re-entrant: __del__ or a signal may close a server inside
_atexit_registered = False


def _stop_process(proc: subprocess.Popen[bytes] | None, timeout: float = STOP_TIMEOUT) -> None:
    """Terminate ``proc`` and wait for it; kill it if it does not exit within ``timeout`` [s]."""
    if proc is None:
        return
    try:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    finally:
        for pipe in (proc.stdin, proc.stdout, proc.stderr):
            if pipe is not None:
                with contextlib.suppress(OSError):
                    pipe.close()


def _stop_all_servers() -> None:
    """Stop every server still running."""
    for server in list(_SERVERS):
        server.close()


def _on_signal(signum: int, frame: types.FrameType | None) -> None:
    """Stop the servers, then die of the signal as the default action would."""
    _stop_all_servers()
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _watch_exit() -> None:
    """Stop servers at interpreter exit and on SIGTERM / SIGHUP (when left at the default)."""
    global _atexit_registered
    if not _atexit_registered:
        atexit.register(_stop_all_servers)
        _atexit_registered = True
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in _SIGNALS:
        if signal.getsignal(sig) == signal.SIG_DFL:
            signal.signal(sig, _on_signal)


def _unwatch_signals() -> None:
    """Restore the default signal actions once no server is left."""
    if _SERVERS or threading.current_thread() is not threading.main_thread():
        return
    for sig in _SIGNALS:
        if signal.getsignal(sig) is _on_signal:
            signal.signal(sig, signal.SIG_DFL)


class MeshcatServer:
    """A running meshcat server and a client connected to it; a context manager.

    Attributes:
        vis: The ``meshcat.Visualizer`` client, rooted at ``/meshcat``.
    """

    def __init__(self, vis: Any) -> None:
        self.vis = vis
        self._closed = False

    @property
    def url(self) -> str:
        """Address of the viewer page (open it in a browser)."""
        return str(self.vis.url())

    @property
    def proc(self) -> subprocess.Popen[bytes] | None:
        """The server process."""
        return getattr(self.vis.window, "server_proc", None)

    @property
    def pid(self) -> int | None:
        """Process id of the server."""
        return None if self.proc is None else self.proc.pid

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    def close(self) -> None:
        """Stop the server process (terminate, then kill after ``STOP_TIMEOUT``); idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            with contextlib.suppress(Exception):
                self.vis.window.zmq_socket.close(linger=0)
            _stop_process(self.proc, STOP_TIMEOUT)
        finally:
            with _lock:
                _SERVERS.discard(self)
                _unwatch_signals()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else self.url
        return f"MeshcatServer({state}, pid={self.pid})"


def start_meshcat() -> MeshcatServer:
    """Start a meshcat server on free ports and connect a client to it.

    Use it as a context manager, or call ``close()``: the server is a separate process.
    """
    mods = meshcat_modules()
    output = io.StringIO()
    try:
        with contextlib.redirect_stdout(output):
            vis = mods.meshcat.Visualizer()
    except RuntimeError as exc:
        raise RuntimeError(f"{exc}\n{output.getvalue()}".strip()) from exc
    server = MeshcatServer(vis)
    with _lock:
        _SERVERS.add(server)
        _watch_exit()
    return server
