"""Helpers of the campaign tests (no tests here): tiny campaign files, row comparisons and a
TCP server that is not a Dask scheduler."""

from __future__ import annotations

import contextlib
import csv
import io
import socket
import threading
from pathlib import Path
from typing import Any

from sfc_pin.app.cli import main
from sfc_pin.campaign.spec import RUN_KEYS

#: A campaign small enough for a test: 2 robots, 2 controllers, 2 samples of 0.5 s.
TINY: dict[str, Any] = {
    "name": "tiny", "seed": 3, "runs": 2, "robots": ["cicese_arm2", "ur5"],
    "controllers": ["sfc", "ctc"], "run": {"duration": 0.5, "dt": 0.001, "transient": 0.2},
    "vary": {"payload": [0.0, 1.0], "mass_scale": [0.9, 1.1], "friction_scale": [0.5, 1.5],
             "initial_error": [0.0, 0.2], "encoder": [4096, 16384, 65536]},
}
#: TINY's factors but the encoder, whose velocity estimator costs a run of the arm about
#: three times its simulation: the factors of the campaigns that test processes, signals
#: and files rather than the runs.
CHEAP_VARY: dict[str, Any] = {k: v for k, v in TINY["vary"].items() if k != "encoder"}
#: The arm alone, 2 controllers x 40 samples of 1 s, CHEAP_VARY: 80 runs, a few seconds on
#: two workers, long enough to be stopped or joined half-way (rows reach the file a batch at
#: a time: the first 15 or 20 at once, then fewer).
LONG: dict[str, Any] = {"robots": ["cicese_arm2"], "runs": 40,
                        "run": {"duration": 1.0, "transient": 0.5}, "vary": CHEAP_VARY}


def _value(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(x, list):
        return "[" + ", ".join(_value(v) for v in x) + "]"
    if isinstance(x, dict):
        return "{" + ", ".join(f"{k} = {_value(v)}" for k, v in x.items()) + "}"
    return repr(x)


def toml_text(document: dict[str, Any]) -> str:
    """A campaign document as TOML (top-level values, then one level of tables)."""
    lines = [f"{k} = {_value(v)}" for k, v in document.items() if not isinstance(v, dict)]
    for table, values in document.items():
        if isinstance(values, dict):
            lines.append(f"[{table}]")
            lines += [f"{k} = {_value(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def tiny(**changes: Any) -> dict[str, Any]:
    """TINY with ``changes``: top-level keys, or keys of its ``[run]`` table (a RunSpec
    field's name); None removes a key."""
    document = {**TINY, "run": dict(TINY["run"])}
    for key, value in changes.items():
        table = document["run"] if key in RUN_KEYS else document
        if value is None:
            table.pop(key, None)
        else:
            table[key] = value
    return document


def write_campaign(folder: Path, name: str = "campaign.toml", **changes: Any) -> Path:
    """TINY with ``changes`` (:func:`tiny`) written to ``folder/name``."""
    document = tiny(**changes)
    path = folder / name
    path.write_text(toml_text(document))
    return path


def campaign(*argv: str) -> int:
    """``sfc-pin campaign ARGV`` in this process; returns the exit status."""
    return main(["campaign", *argv])


def rows_without_wall(path: Path) -> list[list[str]]:
    """The data rows of a runs.csv, ``wall_s`` left out, sorted by run id."""
    reader = csv.reader(io.StringIO(path.read_text()))
    header = next(reader)
    wall = header.index("wall_s")
    return sorted([v for i, v in enumerate(row) if i != wall] for row in reader)

#: How long [s] a server's thread may take to end once its socket is shut down.
SERVER_JOIN = 120.0


class NotDaskServer:
    """A TCP server on 127.0.0.1 in a thread that is not Dask: on each connection it says
    nothing (``silent``), answers as HTTP does (``http``) or closes it at once (``close``)."""

    def __init__(self, kind: str) -> None:
        self.socket = socket.socket()
        self.socket.bind(("127.0.0.1", 0))
        self.socket.listen(8)
        self.kind = kind
        self.connections: list[socket.socket] = []
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    @property
    def address(self) -> str:
        return f"tcp://127.0.0.1:{self.socket.getsockname()[1]}"

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.socket.accept()
            except OSError:  # closed
                return
            if self.kind == "close":
                conn.close()
                continue
            self.connections.append(conn)
            if self.kind == "http":
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.socket.shutdown(socket.SHUT_RDWR)  # wakes the accept up (Linux)
        self.socket.close()
        self.thread.join(timeout=SERVER_JOIN)
        for conn in self.connections:
            conn.close()
