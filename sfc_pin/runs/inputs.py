"""The files a run reads, by role (``trajectory``, ``bank``, ``robot``, ``robot friction``,
``model``, ``model friction``): paths and SHA-256 (``track --json``; ``--rerun`` checks)."""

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

#: The largest input file hashed [bytes]: the largest any reader of a run accepts (a motion
#: CSV, :data:`sfc_pin.model.trajectory.MAX_CSV_BYTES`).
MAX_HASHED_BYTES = MAX_CSV_BYTES


def sha256(path: str | os.PathLike[str], what: str = "input file") -> str:
    """The SHA-256 of the regular file ``path`` as hex digits (errors as
    :func:`~sfc_pin.files.read_input`'s, ``what`` naming it, at :data:`MAX_HASHED_BYTES`)."""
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
    """The files ``spec`` reads whose path and SHA-256 are not those the ``recorded`` inputs
    (:func:`record_inputs` as read back from the file ``record``) hold, each as ``"the ROLE
    file PATH"``; a missing one raises RobotFileNotFoundError naming its role and ``record``."""
    entries = recorded if isinstance(recorded, Mapping) else {}
    changed = []
    for role, path in input_files(spec).items():
        if not path.exists():
            raise RobotFileNotFoundError(str(path), f"{role} file named by {record}", field=role)
        if entries.get(role) != file_entry(path, f"{role} file named by {record}"):
            changed.append(f"the {role} file {path}")
    return changed
