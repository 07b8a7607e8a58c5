"""A command's output files as one transaction (:class:`OutputSet`): all in place, or none
(docs/reliability.md, **Output files**). JSON never holds NaN or Infinity (``null``)."""

from __future__ import annotations

import json
import math
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sfc_pin.errors import OutputError
from sfc_pin.stops import held_stops

__all__ = ["OutputSet", "atomic_path", "check_target", "dumps_json", "json_safe", "write_json",
           "write_text", "write_with"]

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class _Target:
    """Where a staged file goes: ``path`` as given, ``real`` (links followed), ``in_place``."""

    path: Path
    real: Path
    in_place: bool


def check_target(path: PathLike, *, field: str = "output", make_parents: bool = False) -> _Target:
    """Check that ``path`` can receive an output file (``make_parents``: missing parents ok)."""
    text = os.fspath(path)

    def refused(why: str) -> OutputError:
        return OutputError(f"{field}: {why}", field=field, value=text)

    if not text:
        raise refused("empty path")
    given = Path(text)
    real = Path(os.path.realpath(given))
    try:
        mode = os.stat(real).st_mode
    except FileNotFoundError:
        mode = None
    except NotADirectoryError as exc:
        blocker = next((p for p in reversed(real.parents) if p.exists() and not p.is_dir()),
                       real.parent)
        raise refused(f"cannot write {text}: {blocker} is not a folder") from exc
    except OSError as exc:
        raise refused(f"cannot write {text}: {exc.strerror or exc}") from exc
    if mode is not None:
        if stat.S_ISDIR(mode):
            raise refused(f"{text} is a folder, expected a file name")
        if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
            return _Target(given, real, in_place=True)
        if not stat.S_ISREG(mode):
            raise refused(f"{text} is neither a regular file, a character device nor a FIFO")
    folder = real.parent
    ancestor = next(p for p in (folder, *folder.parents) if p.exists())
    if not ancestor.is_dir() or (ancestor != folder and not make_parents):
        what = "does not exist" if ancestor.is_dir() else "is not a folder" \
            if ancestor == folder else f"is under {ancestor}, which is not a folder"
        raise refused(f"cannot write {text}: the folder {folder} {what}")
    with held_stops():  # a probe, made and removed whole: a file can be made there
        try:
            fd, tmp = tempfile.mkstemp(prefix=".sfc-pin-probe.", dir=ancestor)
        except OSError as exc:
            raise refused(f"cannot write {text}: no file can be created in {ancestor} "
                          f"({exc.strerror or exc})") from exc
        os.close(fd)
        os.unlink(tmp)
    return _Target(given, real, in_place=False)


class OutputSet:
    """Output files written together: ``add`` every target first, then write each to
    :meth:`path` (or a ``write_*`` method); leaving the block commits, an exception discards."""

    def __init__(self) -> None:
        self._targets: dict[Path, _Target] = {}
        self._fields: dict[Path, str] = {}
        self._staged: dict[Path, Path] = {}
        self._scratch: Path | None = None
        self._created: list[Path] = []
        self._done = False

    def add(self, path: PathLike, *, field: str = "output", make_parents: bool = False,
            suffixes: tuple[str, ...] = ()) -> Path:
        """Check ``path`` and add it (returned as a Path); one file for two ``field``s is
        refused. ``suffixes``: the file name endings the writer can make (``(".png",)``)."""
        target = check_target(path, field=field, make_parents=make_parents)
        if suffixes and target.path.suffix.lower() not in suffixes:
            raise OutputError(f"{field}: {os.fspath(path)}: expected a file name ending in "
                              f"{' or '.join(suffixes)}", field=field, value=os.fspath(path))
        other = self._fields.setdefault(target.real, field)
        if other != field:
            raise OutputError(f"{field}: {os.fspath(path)} is also the {other} file; give "
                              "each output its own file", field=field, value=os.fspath(path))
        self._targets.setdefault(target.real, target)
        return target.path

    def path(self, path: PathLike) -> Path:
        """The temporary path (the same each time, with its suffix) for target ``path``."""
        key = Path(os.path.realpath(os.fspath(path)))
        target = self._targets.get(key)
        if target is None:
            raise OutputError(f"{os.fspath(path)} was not added to the output set",
                              field="output", value=os.fspath(path))
        if key in self._staged:
            return self._staged[key]
        folder = key.parent
        if target.in_place:  # staged in a scratch folder, removed whole with what it holds
            with held_stops():  # a stop between its making and its record would leave it
                self._scratch = self._scratch or Path(tempfile.mkdtemp(prefix="sfc-pin-out."))
            folder = self._scratch
        elif not folder.is_dir():  # the missing folders are removed again by discard
            missing = [p for p in (folder, *folder.parents) if not p.exists()]
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputError(f"cannot create the folder {folder} for {target.path}: "
                                  f"{exc.strerror or exc}", field="output",
                                  value=str(target.path)) from exc
            self._created.extend(missing)
        with held_stops():  # a stop between the file's making and its record would leave it
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{key.name}.", suffix=key.suffix,
                                           dir=folder)
            except OSError as exc:
                raise OutputError(f"cannot write {target.path}: {exc.strerror or exc}",
                                  field="output", value=str(target.path)) from exc
            self._staged[key] = Path(tmp)
            os.close(fd)
        return Path(tmp)

    def write_text(self, path: PathLike, text: str) -> None:
        """Stage ``text`` (UTF-8) for target ``path``."""
        self.path(path).write_text(text, encoding="utf-8")

    def write_json(self, path: PathLike, data: Any) -> None:
        """Stage ``data`` as indented JSON (non-finite numbers as null) for ``path``."""
        self.write_text(path, dumps_json(data))

    def write_with(self, path: PathLike, writer: Callable[[Path], None]) -> None:
        """Call ``writer(tmp)`` to stage the file for target ``path``."""
        writer(self.path(path))

    def commit(self) -> list[Path]:
        """Move every staged file into place (in-place ones first); returns the targets."""
        if self._done:
            raise OutputError("the output set was already committed or discarded")
        missing = [str(t.path) for k, t in self._targets.items() if k not in self._staged]
        if missing:
            self.discard()
            raise OutputError(f"no file was written for {', '.join(missing)}",
                              field="output", value=missing)
        try:
            for key, tmp in self._staged.items():
                if self._targets[key].in_place:
                    with open(tmp, "rb") as src, open(key, "wb") as dst:
                        shutil.copyfileobj(src, dst)
        except BaseException as exc:  # an interrupt too, while a FIFO waits for its reader
            self.discard()
            if not isinstance(exc, OSError):
                raise
            raise OutputError(f"cannot write {exc.filename or 'an output'}: "
                              f"{exc.strerror or exc}", field="output", value=exc.filename) from exc
        pending: BaseException | None = None
        written = []
        for key, tmp in self._staged.items():
            while not self._targets[key].in_place and tmp.exists():
                try:
                    _replace(tmp, key)
                except (KeyboardInterrupt, SystemExit) as exc:
                    pending = exc
                except OSError as exc:
                    self.discard()
                    raise OutputError(f"cannot write {self._targets[key].path}: "
                                      f"{exc.strerror or exc}", field="output",
                                      value=str(self._targets[key].path)) from exc
            written.append(self._targets[key].path)
        self._created.clear()  # they now hold the outputs
        self.discard()
        if pending is not None:
            raise pending
        return written

    def discard(self) -> None:
        """Remove every staged file; the targets are left as they were. Idempotent."""
        self._done = True
        for tmp in self._staged.values():
            with suppress(FileNotFoundError):
                os.unlink(tmp)
        self._staged.clear()
        if self._scratch is not None:
            shutil.rmtree(self._scratch, ignore_errors=True)
            self._scratch = None
        for folder in self._created:  # deepest first
            with suppress(OSError):
                folder.rmdir()
        self._created.clear()

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, kind: type[BaseException] | None, *rest: object) -> None:
        if kind is None and not self._done:
            self.commit()
        else:
            self.discard()


def _replace(tmp: Path, key: Path) -> None:
    """Rename ``tmp`` onto ``key``, keeping the mode of a file it replaces."""
    try:
        os.chmod(tmp, stat.S_IMODE(os.stat(key).st_mode))
    except FileNotFoundError:
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
    os.replace(tmp, key)


@contextmanager
def atomic_path(path: PathLike) -> Iterator[Path]:
    """Yield a temporary path for ``path``, put in place only on success (parents made)."""
    with OutputSet() as out:
        out.add(path, make_parents=True)
        yield out.path(path)


def write_text(path: PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(path: PathLike, data: Any) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically; non-finite numbers as null."""
    write_text(path, dumps_json(data))


def write_with(path: PathLike, writer: Callable[[Path], None]) -> None:
    """Call ``writer(tmp_path)`` and move the file it wrote to ``path`` atomically."""
    with atomic_path(path) as tmp:
        writer(tmp)


def json_safe(data: Any) -> Any:
    """``data`` with NumPy values made plain and every NaN or infinity replaced by None."""
    if isinstance(data, dict):
        return {str(k): json_safe(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [json_safe(v) for v in data]
    if isinstance(data, np.ndarray):
        return json_safe(data.tolist())
    if isinstance(data, np.generic):
        return json_safe(data.item())
    if isinstance(data, float) and not math.isfinite(data):
        return None
    return data


def dumps_json(data: Any) -> str:
    """Indented JSON text of ``data`` with a final newline; never NaN or Infinity."""
    return json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n"
