"""A meshcat server and its client, stopped however the program ends (docs/viewer.md#the-server)."""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import subprocess
import sys
import threading
import types
import weakref
from typing import Any

from sfc_pin.errors import MissingDependencyError, OutputError

__all__ = ["STOP_TIMEOUT", "MeshcatServer", "meshcat_modules", "start_meshcat"]

STOP_TIMEOUT = 5.0  #: how long a server may take to exit after SIGTERM before it is killed [s]
_SERVERS: weakref.WeakSet[MeshcatServer] = weakref.WeakSet()
_lock = threading.RLock()  # re-entrant: __del__ may close a server inside
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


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
    return types.SimpleNamespace(meshcat=meshcat, umsgpack=umsgpack, Visualizer=MeshcatVisualizer)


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
        for pipe in filter(None, (proc.stdin, proc.stdout, proc.stderr)):
            with contextlib.suppress(OSError):
                pipe.close()


def _stop_all_servers() -> None:  # at exit
    for server in list(_SERVERS):
        server.close()


def _die_with_parent(parent: int) -> Any:
    """A ``preexec_fn`` tying the server to its starting thread's life (None off Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)

    def preexec() -> None:
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        if os.getppid() != parent:
            os._exit(1)

    return preexec


def _spawn_server() -> tuple[subprocess.Popen[bytes], str]:
    """Start ``meshcat.servers.zmqserver`` as meshcat does: the process, its zmq address."""
    from meshcat.servers.zmqserver import match_zmq_url

    proc = subprocess.Popen([sys.executable, "-u", "-m", "meshcat.servers.zmqserver"],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=_die_with_parent(os.getpid()))
    assert proc.stdout is not None
    try:
        line = ""
        while "zmq_url" not in line:
            raw = proc.stdout.readline()
            if not raw and proc.poll() is not None:
                _, err = proc.communicate()
                last = (err.decode("utf-8", "replace").strip().splitlines() or [""])[-1]
                raise OutputError(f"the meshcat server exited with status {proc.returncode}"
                                  + (f": {last}" if last else ""), field="meshcat")
            line = raw.decode("utf-8", "replace").strip()
        proc.stdout.readline()  # the web URL, asked again through zmq by the client
        return proc, str(match_zmq_url(line))
    except BaseException:
        _stop_process(proc)
        raise


class MeshcatServer(contextlib.AbstractContextManager["MeshcatServer"]):
    """A running meshcat server and its client ``vis`` (a ``meshcat.Visualizer``)."""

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
        """Stop the server (terminate, kill after ``STOP_TIMEOUT`` [s]); idempotent."""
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

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def __repr__(self) -> str:
        return f"MeshcatServer({'closed' if self.closed else self.url}, pid={self.pid})"


def start_meshcat() -> MeshcatServer:
    """Start a meshcat server process on free ports and connect a client to it."""
    mods = meshcat_modules()
    proc, zmq_url = _spawn_server()
    try:  # ViewerWindow(zmq_url, start_server=False) without the two lines it prints
        window = object.__new__(mods.meshcat.visualizer.ViewerWindow)
        window.server_proc, window.zmq_url = proc, zmq_url
        window.connect_zmq()
        window.web_url = window.request_web_url()
        window.connect_zmq()  # meshcat reconnects after asking the URL: its receiver needs it
        vis = mods.meshcat.Visualizer(window=window)
    except BaseException as exc:
        _stop_process(proc)
        if isinstance(exc, Exception):
            raise OutputError(f"cannot connect to the meshcat server: {exc}",
                              field="meshcat") from exc
        raise
    server = MeshcatServer(vis)
    with _lock:
        _SERVERS.add(server)
        atexit.unregister(_stop_all_servers)  # one registration, the latest: run before zmq's
        atexit.register(_stop_all_servers)
    return server
