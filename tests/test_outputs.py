"""Output files: a transaction over a set of targets, links followed, devices written in
place, bad targets refused before any work, nothing left behind by a failure."""

from __future__ import annotations

import json
import math
import os
import signal
import stat
import tempfile
import threading

import numpy as np
import pytest

from sfc_pin import outputs
from sfc_pin.errors import OutputError, SfcPinError
from sfc_pin.stops import handled_stops


def _leftovers(folder):
    """Names in ``folder`` that look like staged temporary files."""
    return sorted(p.name for p in folder.rglob(".*"))


def test_regular_file_replaced_atomically_keeps_mode(tmp_path):
    """An existing file is replaced by the new content and keeps its permissions."""
    target = tmp_path / "a.json"
    target.write_text("old")
    target.chmod(0o640)
    outputs.write_json(target, {"x": 1})
    assert json.loads(target.read_text()) == {"x": 1}
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert _leftovers(tmp_path) == []


def test_symlink_is_followed(tmp_path):
    """Writing through a symlink replaces the file it points to; the link stays a link."""
    real = tmp_path / "real.json"
    real.write_text("stale")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    outputs.write_json(link, [1, 2])
    assert link.is_symlink()
    assert os.readlink(link) == str(real)
    assert json.loads(real.read_text()) == [1, 2]
    assert _leftovers(tmp_path) == []


def test_character_device_written_in_place(tmp_path):
    """A character device (same numbers as /dev/null, made here) stays a device."""
    dev = tmp_path / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.stat("/dev/null").st_rdev)
    outputs.write_json(dev, {"x": 1})
    mode = os.stat(dev).st_mode
    assert stat.S_ISCHR(mode)
    assert os.stat(dev).st_rdev == os.stat("/dev/null").st_rdev
    assert _leftovers(tmp_path) == []


def test_symlink_to_device_written_in_place(tmp_path):
    """A link to a character device: the device is written, neither is replaced."""
    dev = tmp_path / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.stat("/dev/null").st_rdev)
    link = tmp_path / "out.json"
    link.symlink_to(dev)
    outputs.write_text(link, "hello")
    assert link.is_symlink()
    assert stat.S_ISCHR(os.stat(dev).st_mode)


def test_fifo_written_in_place(tmp_path):
    """A FIFO receives the bytes through the pipe and stays a FIFO."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
    reader.start()
    outputs.write_text(fifo, "through the pipe\n")
    reader.join()
    assert received == [b"through the pipe\n"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


@pytest.mark.parametrize("case", ["folder", "under_file", "missing_parent", "empty",
                                  "proc", "socket"])
def test_bad_targets_refused(tmp_path, case):
    """Targets that cannot hold a file are refused with OutputError, nothing created."""
    import socket

    if case == "folder":
        path = str(tmp_path)
    elif case == "under_file":
        (tmp_path / "f").write_text("x")
        path = str(tmp_path / "f" / "x.json")
    elif case == "missing_parent":
        path = str(tmp_path / "no" / "x.json")
    elif case == "empty":
        path = ""
    elif case == "proc":
        path = "/proc/sfc-pin-test.json"
    else:
        path = str(tmp_path / "sock")
        sock = socket.socket(socket.AF_UNIX)
        sock.bind(path)
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(OutputError, match="--json") as info:
        outputs.check_target(path, field="--json")
    assert isinstance(info.value, SfcPinError) and isinstance(info.value, OSError)
    assert info.value.value == path
    assert "\n" not in str(info.value)
    assert sorted(os.listdir(tmp_path)) == before
    if case != "missing_parent":  # the one-file helpers create missing folders
        with pytest.raises(OutputError):
            outputs.write_text(path, "x")
    assert sorted(os.listdir(tmp_path)) == before


def test_one_file_helpers_create_missing_folders(tmp_path):
    """write_json into a folder that does not exist yet creates it (library convenience);
    a failing writer leaves neither the file nor the folders."""
    target = tmp_path / "new" / "deeper" / "x.json"

    def fail(path):
        path.write_text("half")
        raise RuntimeError("writer failed")

    with pytest.raises(RuntimeError):
        outputs.write_with(target, fail)
    assert os.listdir(tmp_path) == []
    outputs.write_json(target, {"ok": True})
    assert json.loads(target.read_text()) == {"ok": True}


def test_make_parents_creates_folders_at_commit_and_removes_them_on_failure(tmp_path):
    """make_parents accepts a missing folder; a discarded set leaves no folder behind."""
    target = tmp_path / "a" / "b" / "x.txt"
    with pytest.raises(RuntimeError), outputs.OutputSet() as out:
        out.add(target, make_parents=True)
        out.write_text(target, "x")
        raise RuntimeError("failed")
    assert os.listdir(tmp_path) == []
    with outputs.OutputSet() as out:
        out.add(target, make_parents=True)
        out.write_text(target, "x")
    assert target.read_text() == "x"


def test_set_is_all_or_nothing(tmp_path):
    """A failure (or Ctrl-C) before commit leaves every target as it was and no temp file."""
    a, b = tmp_path / "a.json", tmp_path / "b.png"
    a.write_text("old a")
    for error in (RuntimeError, KeyboardInterrupt):
        with pytest.raises(error), outputs.OutputSet() as out:
            out.add(a)
            out.add(b)
            out.write_json(a, {"new": True})
            raise error()
        assert a.read_text() == "old a"
        assert not b.exists()
        assert _leftovers(tmp_path) == []


def test_set_checks_every_target_before_writing(tmp_path):
    """A bad second target is refused at add time, before the first is written."""
    a = tmp_path / "a.json"
    with pytest.raises(OutputError, match="folder"), outputs.OutputSet() as out:
        out.add(a)
        out.add(tmp_path)
        out.write_text(a, "never reached")
    assert os.listdir(tmp_path) == []


def test_commit_moves_all_files(tmp_path):
    """After the block, every staged file is in place; temp names used a target's suffix."""
    a, b = tmp_path / "a.json", tmp_path / "b.png"
    with outputs.OutputSet() as out:
        out.add(a)
        out.add(b)
        out.write_json(a, {"k": 1})
        tmp = out.path(b)
        assert tmp.suffix == ".png" and tmp.parent == tmp_path
        out.write_with(b, lambda p: p.write_bytes(b"\x89PNG"))
        assert not a.exists()
    assert json.loads(a.read_text()) == {"k": 1}
    assert b.read_bytes() == b"\x89PNG"
    assert _leftovers(tmp_path) == []


def test_unstaged_target_is_an_error(tmp_path):
    """Committing a set with a target nobody wrote is refused and nothing is written."""
    a, b = tmp_path / "a", tmp_path / "b"
    out = outputs.OutputSet()
    out.add(a)
    out.add(b)
    out.write_text(a, "x")
    with pytest.raises(OutputError, match="no file was written"):
        out.commit()
    assert not a.exists() and _leftovers(tmp_path) == []


def test_json_never_nan_or_infinity(tmp_path):
    """NaN and infinities (float and NumPy) are written as null; the file is strict JSON."""
    data = {"a": math.inf, "b": [np.nan, 1.0, -np.inf], "c": np.float64(np.inf),
            "d": np.array([1.0, np.nan]), "e": np.int64(3)}
    target = tmp_path / "x.json"
    outputs.write_json(target, data)
    text = target.read_text()
    assert "NaN" not in text and "Infinity" not in text

    def strict(token: str) -> None:
        raise AssertionError(f"non-standard token {token}")

    parsed = json.loads(text, parse_constant=strict)
    assert parsed == {"a": None, "b": [None, 1.0, None], "c": None, "d": [1.0, None],
                      "e": 3}


@pytest.mark.parametrize("call", [1, 2])  # the folder's probe, then the staged file
def test_a_stop_as_a_temporary_file_is_made_leaves_nothing(tmp_path, monkeypatch, call):
    """Ctrl-C landing just after a temporary file is made, before it is removed or recorded
    (the window a SIGTERM hit under load while `reproduce` wrote its figures): the stop is
    held until the file is removed or recorded, so nothing is left in the folder."""
    real, made = tempfile.mkstemp, []

    def make_then_stop(*args, **kwargs):
        made.append(real(*args, **kwargs))
        if len(made) == call:
            os.kill(os.getpid(), signal.SIGINT)  # its handler runs before this returns
        return made[-1]

    monkeypatch.setattr(tempfile, "mkstemp", make_then_stop)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # as a command has it
    try:
        with pytest.raises(KeyboardInterrupt), handled_stops():
            outputs.write_text(tmp_path / "a.txt", "never")
    finally:
        signal.signal(signal.SIGINT, before)
    assert len(made) == call
    assert list(tmp_path.iterdir()) == []
