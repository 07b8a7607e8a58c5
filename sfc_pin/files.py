"""Reading an input file the user named (every path the package reads): a regular file only,
never more than a stated size, never a read that blocks (docs/reliability.md, **Limits**)."""

from __future__ import annotations

import os
import stat

from sfc_pin.errors import RobotFileNotFoundError, SfcPinError

__all__ = ["file_kind", "read_input"]

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def file_kind(mode: int) -> str | None:
    """What a file of ``st_mode`` ``mode`` is ("a directory", ...); None for a regular file."""
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def read_input(path: str | os.PathLike[str], *, what: str, limit: int,
               error: type[SfcPinError]) -> bytes:
    """The bytes of the regular file ``path`` (``what``: "URDF"), at most ``limit`` [bytes], read
    without blocking; RobotFileNotFoundError when missing, ``error`` for any other failure."""
    where = os.fspath(path)
    try:
        kind = file_kind(os.stat(where).st_mode)
        if kind is None:
            fd = os.open(where, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
            with os.fdopen(fd, "rb") as handle:
                info = os.fstat(handle.fileno())
                kind = file_kind(info.st_mode)
                if kind is None and info.st_size <= limit:
                    data = handle.read(limit + 1)
                    if len(data) <= limit:
                        return data
    except FileNotFoundError:
        raise RobotFileNotFoundError(where, what) from None
    except OSError as exc:
        raise error(f"{where}: cannot read the {what}: {exc.strerror or exc}",
                    field=what, value=where) from None
    if kind is not None:
        raise error(f"{where} is {kind}, not a regular file; expected a {what}", field=what,
                    value=where)
    raise error(f"{where}: the {what} is larger than {limit:,} bytes, the most that is read",
                field=what, value=where)
