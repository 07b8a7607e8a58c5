"""``DIR/runs.csv``, a synced line per run, and the folder's lock (docs/campaigns.md)."""

from __future__ import annotations

import contextlib
import csv
import errno
import fcntl
import io
import json
import os
from collections.abc import Callable, Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from sfc_pin import outputs
from sfc_pin.campaign.row import COLUMNS, CampaignRow
from sfc_pin.errors import SettingsError

__all__ = ["CAMPAIGN_FILE", "LOCK_FILE", "RUNS_FILE", "FolderLock", "RowCheck", "RunStore",
           "format_row", "lock_folder", "open_store", "read_rows"]

RUNS_FILE = "runs.csv"
CAMPAIGN_FILE = "campaign.json"
#: The lock file of a campaign folder (removed when the campaign ends).
LOCK_FILE = ".sfc-pin.lock"

#: ``check_row(row)``: why a kept row is not the row of its run id, or None when it is.
RowCheck = Callable[[CampaignRow], "str | None"]


def _out_error(message: str) -> SettingsError:
    return SettingsError(message, field="out")


def _not_a_folder(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise _out_error(f"--out: {out} is a file, not a folder")


def format_row(values: Sequence[str]) -> str:
    """One CSV line, newline included."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(values)
    return buffer.getvalue()


def _synced(handle: IO[Any]) -> None:
    handle.flush()
    os.fsync(handle.fileno())


@dataclass
class FolderLock:
    """A campaign ``folder`` held by this process; ``created`` the folders made for it."""

    folder: Path
    created: list[Path] = field(default_factory=list)
    _fd: int | None = None

    def release(self, *, remove_created: bool = False) -> None:
        """Remove the lock file, and with ``remove_created`` the empty folders it made."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.folder / LOCK_FILE)  # while still held: nobody took it meanwhile
        os.close(self._fd)
        self._fd = None
        if remove_created:
            for made in self.created:
                with contextlib.suppress(OSError):
                    made.rmdir()


def lock_folder(folder: str | os.PathLike[str]) -> FolderLock:
    """Make ``folder`` (created if missing) this process's until released, else a SettingsError."""
    out = Path(folder)
    _not_a_folder(out)
    created = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _out_error(f"--out: cannot create {out}: {exc.strerror or exc}") from exc
    path = out / LOCK_FILE
    for _ in range(10):  # the lock file may be replaced between open and flock: again
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise _out_error(f"--out: cannot create {path}: {exc.strerror or exc}") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise _out_error(f"--out: cannot lock {path}: {exc.strerror or exc}") from exc
            holder = ""  # what the lock file says of its holder
            with contextlib.suppress(OSError):
                holder = path.read_text(encoding="utf-8", errors="replace").strip()
            holder = f" (process {holder})" if holder.isdigit() else ""
            raise _out_error(f"--out: {out} is in use by another campaign{holder}; wait "
                             "for it to end, or use another folder") from None
        with contextlib.suppress(FileNotFoundError):
            if os.fstat(fd).st_ino == os.stat(path).st_ino:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                return FolderLock(out, created, fd)
        os.close(fd)  # released and removed by its holder meanwhile: take the new one
    raise _out_error(f"--out: cannot lock {path}: it keeps being replaced")


@contextlib.contextmanager
def _reading(path: Path, what: str) -> Iterator[None]:
    """Turn a file that cannot be read or decoded into a one-line SettingsError."""
    try:
        yield
    except UnicodeDecodeError as exc:
        raise _out_error(f"--resume: {path} is not a UTF-8 text file ({what}): byte "
                         f"{exc.start} cannot be decoded") from exc
    except OSError as exc:
        raise _out_error(f"--resume: cannot read {path}: {exc.strerror or exc}") from exc


@dataclass
class RunStore:
    """The open ``runs.csv`` ``path``: ids ``done``, torn line ``repaired``, files ``created``."""

    path: Path
    done: set[str]
    repaired: bool
    created: tuple[Path, ...] = ()
    columns: tuple[str, ...] = COLUMNS
    _handle: IO[str] | None = None

    def append(self, rows: Iterable[CampaignRow]) -> None:
        """Write rows (:meth:`CampaignRow.to_csv`), each flushed and synced before the next."""
        if self._handle is None:
            self._handle = self.path.open("a", encoding="utf-8", newline="")
        for row in rows:
            if row.run_id in self.done:
                continue  # an engine that ran a task twice: keep the first row
            self._handle.write(format_row(list(row.to_csv(self.columns).values())))
            _synced(self._handle)
            self.done.add(row.run_id)

    def close(self) -> None:
        """Close the file (rows are already on disk)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def remove_created(self) -> None:
        """Remove the files this store created (a campaign that wrote no row)."""
        self.close()
        for path in self.created:
            with contextlib.suppress(OSError):
                path.unlink()


def _campaign_record(campaign: dict[str, Any]) -> str:
    return json.dumps(campaign, indent=2, sort_keys=True) + "\n"


def _check_record(out: Path, record: Path, campaign: dict[str, Any]) -> None:
    """Refuse a folder whose ``campaign.json`` is not ``campaign`` (a changed input named)."""
    with _reading(record, "a campaign record"):
        text = record.read_text(encoding="utf-8")
    try:
        held = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise _out_error(f"--resume: {record} is not a campaign record (not JSON); use "
                         "another folder") from exc
    wanted = json.loads(_campaign_record(campaign))
    if held == wanted:
        return
    if isinstance(held, dict) and isinstance(wanted, dict) and "inputs" in wanted:
        if "inputs" not in held:
            raise _out_error(f"--resume: {out} was written by an older sfc-pin, whose "
                             f"{CAMPAIGN_FILE} records no input hashes; run the campaign "
                             "again in another folder")
        if held.get("campaign") == wanted.get("campaign"):
            before, now = held.get("inputs"), wanted["inputs"]
            if isinstance(before, dict):
                for role, entry in now.items():
                    if before.get(role) != entry:
                        path = entry.get("path") if isinstance(entry, dict) else None
                        raise _out_error(
                            f"--resume: the {role} file {path} changed since the campaign "
                            f"started (its sha256 differs from the one {CAMPAIGN_FILE} "
                            "records); restore it or use another folder")
            raise _out_error(f"--resume: {out} records other input files; use another folder")
    raise _out_error(f"--resume: {out} holds another campaign (its {CAMPAIGN_FILE} differs "
                     "from this file's); use another folder")


def open_store(folder: str | os.PathLike[str], campaign: dict[str, Any], planned: Collection[str],
               *, resume: bool, check_row: RowCheck | None = None,
               columns: Sequence[str] = COLUMNS) -> RunStore:
    """Open (or create) ``folder/runs.csv`` and ``campaign.json``, a kept one checked on resume."""
    out = Path(folder)
    _not_a_folder(out)
    runs = out / RUNS_FILE
    record = out / CAMPAIGN_FILE
    if not resume and out.exists() and any(p.name != LOCK_FILE for p in out.iterdir()):
        raise _out_error(f"--out: {out} is not empty; give --resume to continue the campaign "
                         "it holds, or another folder")
    created: list[Path] = []
    if resume and record.exists():
        _check_record(out, record, campaign)
    elif resume and runs.exists() and runs.stat().st_size > 0:
        raise _out_error(f"--resume: {out} has {RUNS_FILE} but no {CAMPAIGN_FILE}; it was "
                         "not written by this command")
    else:
        outputs.write_text(record, _campaign_record(campaign))
        created.append(record)
    done: set[str] = set()
    repaired = False
    if runs.exists():
        done, repaired = _recover(runs, tuple(columns), planned, check_row)
    else:
        with runs.open("w", encoding="utf-8", newline="") as handle:
            handle.write(format_row(columns))
            _synced(handle)
        created.append(runs)
    return RunStore(path=runs, done=done, repaired=repaired, created=tuple(created),
                    columns=tuple(columns))


def _recover(runs: Path, columns: tuple[str, ...], planned: Collection[str],
             check_row: RowCheck | None) -> tuple[set[str], bool]:
    """Check the complete lines, cut a torn last one; returns (run ids done, cut)."""
    header = format_row(columns)
    with _reading(runs, "rows"):
        data = runs.read_bytes()
    end = data.rfind(b"\n") + 1  # end of the last complete line
    repaired = end < len(data)
    if repaired:
        with runs.open("r+b") as handle:
            handle.truncate(end)
            _synced(handle)
        data = data[:end]
    if not data:  # killed before the header was complete
        runs.write_text(header, encoding="utf-8")
        return set(), repaired
    done: set[str] = set()
    for number, chunk in enumerate(data[:-1].split(b"\n"), start=1):
        try:
            line = chunk.decode("utf-8", errors="strict")
        except UnicodeDecodeError as exc:
            raise _out_error(f"--resume: {runs} line {number} is not UTF-8 text (byte "
                             f"{exc.start} of the line cannot be decoded)") from exc
        if number == 1:
            if line + "\n" != header:
                raise _out_error(f"--resume: {runs} has another header; expected the columns "
                                 f"{header.strip()}")
            continue
        try:
            fields = next(csv.reader([line + "\n"]), [])
        except csv.Error:  # a NUL byte, an unclosed quote
            fields = []
        if len(fields) != len(columns) or fields[0] not in planned or fields[0] in done:
            raise _out_error(f"--resume: {runs} line {number} is not a row of this campaign: "
                             f"{line.strip()[:80]!r}")
        try:
            row = CampaignRow.from_csv(dict(zip(columns, fields, strict=True)))
        except SettingsError as exc:
            why: str | None = str(exc)
        else:
            why = None if check_row is None else check_row(row)
        if why is not None:
            raise _out_error(f"--resume: {runs} line {number} is not the row of run "
                             f"{fields[0]!r}: {why}")
        done.add(fields[0])
    return done, repaired


def read_rows(path: str | os.PathLike[str]) -> list[CampaignRow]:
    """The complete rows of a ``runs.csv``; a SettingsError naming a bad row's line and column."""
    text = Path(path).read_text(encoding="utf-8")
    text = text[:text.rfind("\n") + 1]
    reader = csv.DictReader(io.StringIO(text))
    rows = []
    for cells in reader:
        try:
            rows.append(CampaignRow.from_csv(cells))
        except SettingsError as exc:
            raise SettingsError(f"{path} line {reader.line_num}: {exc}", field=exc.field,
                                value=exc.value) from exc
    return rows
