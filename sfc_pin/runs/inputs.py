"""A run's input files by role, with SHA-256: what ``track --json`` records, ``--rerun`` checks."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sfc_pin.errors import RobotFileNotFoundError, SettingsError
from sfc_pin.files import read_input
from sfc_pin.model.friction_file import sidecar_path
from sfc_pin.model.loading import robot_file
from sfc_pin.model.trajectory import MAX_CSV_BYTES
from sfc_pin.runs.spec import BANK_WORDS, TRAJECTORY_WORDS, RunSpec

__all__ = ["MAX_HASHED_BYTES", "changed_inputs", "file_entry", "input_files", "record_inputs",
           "sha256"]

#: The largest input file hashed [bytes]: the largest a run's readers accept (a motion CSV).
MAX_HASHED_BYTES = MAX_CSV_BYTES


def sha256(path: str | os.PathLike[str], what: str = "input file") -> str:
    """The SHA-256 (hex) of the regular file ``path`` (``what``), read by :func:`read_input`."""
    data = read_input(path, what=what, limit=MAX_HASHED_BYTES, error=SettingsError)
    return hashlib.sha256(data).hexdigest()


def file_entry(path: str | os.PathLike[str], what: str = "input file") -> dict[str, str]:
    """``{"path": path, "sha256": ...}``: what a record holds of one input file."""
    return {"path": os.fspath(path), "sha256": sha256(path, what)}


def input_files(spec: RunSpec) -> dict[str, Path]:
    """The files ``spec`` reads, by role, as absolute paths."""
    files: dict[str, Path] = {}
    if spec.trajectory not in TRAJECTORY_WORDS:
        files["trajectory"] = Path(os.path.abspath(spec.trajectory))
    if spec.bank not in BANK_WORDS:
        files["bank"] = Path(os.path.abspath(spec.bank))
    for role, source in (("robot", spec.robot.source), ("model", spec.model)):
        urdf = None if source is None else robot_file(source)
        if urdf is not None:
            files[role] = urdf
            if sidecar_path(urdf).is_file():
                files[f"{role} friction"] = sidecar_path(urdf)
    return files


def record_inputs(spec: RunSpec) -> dict[str, dict[str, str]]:
    """The path and SHA-256 of each file ``spec`` reads, by role (:func:`input_files`)."""
    return {role: file_entry(path, f"{role} file") for role, path in input_files(spec).items()}


def changed_inputs(spec: RunSpec, recorded: Any, *, record: str) -> list[str]:
    """The files ``spec`` reads that are not the ``recorded`` ones of the file ``record``, as
    ``"the ROLE file PATH"``; RobotFileNotFoundError for a missing one."""
    entries = recorded if isinstance(recorded, Mapping) else {}
    changed = []
    for role, path in input_files(spec).items():
        if not path.exists():
            raise RobotFileNotFoundError(str(path), f"{role} file named by {record}", field=role)
        if entries.get(role) != file_entry(path, f"{role} file named by {record}"):
            changed.append(f"the {role} file {path}")
    return changed
