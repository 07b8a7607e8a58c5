"""``DIR/runs.csv``: one line per run, appended, flushed and synced as runs finish.

Each row is written with one ``write`` of the whole line, its newline last, then flushed
and synced to disk, so that a process killed at any moment leaves complete lines followed
by at most one torn line (no final newline). :func:`open_store` with ``resume`` keeps the
complete lines byte for byte, cuts a torn last line (that run is redone) and says which runs
are done; without ``resume`` it refuses a folder that is not empty. ``DIR/campaign.json``
records the campaign, so that a folder is never resumed with another campaign.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from sfc_pin import outputs
from sfc_pin.errors import CampaignError

__all__ = ["CAMPAIGN_FILE", "RUNS_FILE", "RunStore", "format_row", "open_store", "read_rows"]

RUNS_FILE = "runs.csv"
CAMPAIGN_FILE = "campaign.json"


def format_row(values: Sequence[str]) -> str:
    """One CSV line, newline included."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(values)
    return buffer.getvalue()


@dataclass
class RunStore:
    """The open ``runs.csv`` of a campaign.

    Attributes:
        path: The file.
        columns: Its columns, in order.
        done: Run ids whose rows the file holds.
        repaired: Whether a torn last line was cut when the file was opened.
    """

    path: Path
    columns: tuple[str, ...]
    done: set[str]
    repaired: bool
    _handle: IO[str] | None = None

    def append(self, rows: Iterable[dict[str, str]]) -> None:
        """Write rows (dicts over the columns), each flushed and synced before the next."""
        if self._handle is None:
            self._handle = self.path.open("a", encoding="utf-8", newline="")
        for row in rows:
            if row["run_id"] in self.done:
                continue  # an engine that ran a task twice: keep the first row
            self._handle.write(format_row([row[c] for c in self.columns]))
            self._handle.flush()
            os.fsync(self._handle.fileno())
            self.done.add(row["run_id"])

    def close(self) -> None:
        """Close the file (rows are already on disk)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None


def _campaign_record(campaign: dict[str, Any]) -> str:
    return json.dumps(campaign, indent=2, sort_keys=True) + "\n"


def open_store(folder: str | os.PathLike[str], columns: Sequence[str], campaign: dict[str, Any],
               planned: set[str], *, resume: bool) -> RunStore:
    """Open (or create) ``folder/runs.csv`` for appending.

    Args:
        folder: The output folder.
        columns: The columns of the file.
        campaign: The campaign as plain data (recorded; compared on resume).
        planned: Every run id of the campaign (rows of other ids are refused).
        resume: Continue the campaign the folder holds; otherwise the folder must be empty
            or absent.

    Raises:
        CampaignError: a non-empty folder without ``resume``, another campaign's folder,
            a file whose header or complete lines are not this campaign's.
    """
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise CampaignError(f"--out: {out} is a file, not a folder", field="out")
    runs = out / RUNS_FILE
    record = out / CAMPAIGN_FILE
    if not resume and out.exists() and any(out.iterdir()):
        raise CampaignError(f"--out: {out} is not empty; give --resume to continue the "
                            "campaign it holds, or another folder", field="out")
    header = format_row(list(columns))
    if resume and record.exists():
        if record.read_text() != _campaign_record(campaign):
            raise CampaignError(f"--resume: {out} holds another campaign (its "
                                f"{CAMPAIGN_FILE} differs from this file's); use another "
                                "folder", field="out")
    elif resume and runs.exists() and runs.stat().st_size > 0:
        raise CampaignError(f"--resume: {out} has {RUNS_FILE} but no {CAMPAIGN_FILE}; it "
                            "was not written by this command", field="out")
    else:
        outputs.write_text(record, _campaign_record(campaign))
    done: set[str] = set()
    repaired = False
    if runs.exists():
        done, repaired = _recover(runs, header, len(columns), planned)
    else:
        with runs.open("w", encoding="utf-8", newline="") as handle:
            handle.write(header)
            handle.flush()
            os.fsync(handle.fileno())
    return RunStore(path=runs, columns=tuple(columns), done=done, repaired=repaired)


def _recover(runs: Path, header: str, width: int, planned: set[str]) -> tuple[set[str], bool]:
    """Check the complete lines, cut a torn last one; returns (run ids done, cut)."""
    data = runs.read_bytes()
    end = data.rfind(b"\n") + 1  # end of the last complete line
    repaired = end < len(data)
    if repaired:
        with runs.open("r+b") as handle:
            handle.truncate(end)
            handle.flush()
            os.fsync(handle.fileno())
        data = data[:end]
    if not data:  # killed before the header was complete
        runs.write_text(header, encoding="utf-8")
        return set(), repaired
    text = data.decode("utf-8", errors="strict")
    lines = text.splitlines(keepends=True)
    if lines[0] != header:
        raise CampaignError(f"--resume: {runs} has another header; expected the columns "
                            f"{header.strip()}", field="out")
    done: set[str] = set()
    for number, line in enumerate(lines[1:], start=2):
        fields = next(csv.reader([line]))
        if len(fields) != width or fields[0] not in planned or fields[0] in done:
            raise CampaignError(f"--resume: {runs} line {number} is not a row of this "
                                f"campaign: {line.strip()[:80]!r}", field="out")
        done.add(fields[0])
    return done, repaired


def read_rows(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The complete rows of a ``runs.csv`` as dicts (a torn last line left out)."""
    text = Path(path).read_text(encoding="utf-8")
    text = text[:text.rfind("\n") + 1]
    return list(csv.DictReader(io.StringIO(text)))
