"""Friction the model does not know, the plant's alone (docs/real-conditions.md#friction-per-joint):
the same on every joint, ``(Coulomb [N m], viscous [N m s/rad])``, and per named joint in
its place, given in Python or read from a TOML file."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError, UnknownNameError
from sfc_pin.files import read_input
from sfc_pin.values import is_number, number

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["MAX_FRICTION_FILE_BYTES", "JointFriction", "check_joint_friction",
           "extra_friction_vectors", "is_friction_file", "read_extra_friction"]

#: Per named joint: (joint, Coulomb [N m] or [N], viscous [N m s/rad] or [N s/m]).
JointFriction = tuple[tuple[str, float, float], ...]
#: Largest extra-friction file read [bytes] (a few lines per joint).
MAX_FRICTION_FILE_BYTES = 1 << 20
_KEYS = ("coulomb", "viscous")
_FIELD = "extra_friction_joints"


def _pair(where: str, value: Any) -> tuple[float, float]:
    """(Coulomb, viscous), both finite and >= 0, from ``{"coulomb": C, "viscous": V}`` (either
    may be left out: 0) or ``[C]`` / ``[C, V]``."""
    if isinstance(value, Mapping):
        if unknown := sorted(set(value) - set(_KEYS)):
            raise SettingsError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; "
                                "expected coulomb [N m] and viscous [N m s/rad]", field=_FIELD,
                                value=unknown[0])
        items: tuple[Any, ...] = (value.get("coulomb", 0.0), value.get("viscous", 0.0))
    elif isinstance(value, (list, tuple)) and 1 <= len(value) <= 2:
        items = (*value, 0.0)[:2]
    else:
        raise SettingsError(f"{where}: expected [COULOMB, VISCOUS] or a table of coulomb "
                            f"[N m] and viscous [N m s/rad], got {value!r}", field=_FIELD,
                            value=value)
    coulomb, viscous = (number(f"{where}: {label}", x, low=0, field=_FIELD)
                        for label, x in zip(("Coulomb [N m]", "viscous [N m s/rad]"), items,
                                            strict=True))
    return coulomb, viscous


def check_joint_friction(value: Any, where: str = "extra friction") -> JointFriction:
    """``value`` as ``((joint, Coulomb, viscous), ...)``: from a mapping joint -> ``[C, V]`` or
    ``{"coulomb": C, "viscous": V}``, or from rows ``(joint, C[, V])``; the names distinct
    and not empty, the values finite and >= 0 ([N m], [N m s/rad]); SettingsError else."""
    if isinstance(value, Mapping):
        rows = list(value.items())
    elif isinstance(value, (list, tuple)):
        rows = []
        for row in value:
            if not isinstance(row, (list, tuple)) or not 2 <= len(row) <= 3:
                raise SettingsError(f"{where}: expected rows (joint, COULOMB[, VISCOUS]), got "
                                    f"{row!r}", field=_FIELD, value=row)
            rows.append((row[0], list(row[1:])))
    else:
        raise SettingsError(f"{where}: expected a table of joint -> [COULOMB, VISCOUS], got "
                            f"{value!r}", field=_FIELD, value=value)
    out: list[tuple[str, float, float]] = []
    for name, pair in rows:
        if not isinstance(name, str) or not name:
            raise SettingsError(f"{where}: expected a joint name, got {name!r}", field=_FIELD,
                                value=name)
        if any(name == seen for seen, _, _ in out):
            raise SettingsError(f"{where}: joint {name!r} given twice", field=_FIELD, value=name)
        if is_number(pair):
            pair = [pair]
        out.append((name, *_pair(f"{where}: joint {name!r}", pair)))
    return tuple(out)


def extra_friction_vectors(every: tuple[float, float], joints: JointFriction,
                           names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Per joint of ``names``, the (Coulomb [N m], viscous [N m s/rad]) the plant adds: each
    named joint's own, every other joint ``every``'s; UnknownNameError for a joint not found."""
    known = list(names)
    coulomb, viscous = np.full(len(known), every[0]), np.full(len(known), every[1])
    for name, c, v in joints:
        if name not in known:
            raise UnknownNameError(f"extra friction: joint {name!r} not found; joints are: "
                                   f"{', '.join(known)}", field=_FIELD, value=name, known=known)
        coulomb[known.index(name)], viscous[known.index(name)] = c, v
    return coulomb, viscous


def is_friction_file(text: str) -> bool:
    """Whether an ``--extra-friction`` value names a file (it ends in ``.toml``) not numbers."""
    return text.strip().lower().endswith(".toml")


def read_extra_friction(path: str | Path) -> tuple[tuple[float, float], JointFriction]:
    """The every-joint pair and the per-joint table of an extra-friction file: optional top-level
    ``coulomb`` [N m] and ``viscous`` [N m s/rad] for every joint, and ``[joints.NAME]`` tables
    of the same keys in their place (docs/real-conditions.md#friction-per-joint); SettingsError (or
    RobotFileNotFoundError for a missing file) naming the file."""
    where = str(path)
    data = read_input(path, what="TOML file of extra friction", limit=MAX_FRICTION_FILE_BYTES,
                      error=SettingsError)
    try:
        document = tomllib.loads(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SettingsError(f"{where}: invalid TOML: {exc}", field="extra_friction",
                            value=where) from None
    if unknown := sorted(set(document) - {*_KEYS, "joints"}):
        raise SettingsError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; expected "
                            "coulomb, viscous and [joints.NAME] tables", field="extra_friction",
                            value=unknown[0])
    every = _pair(where, {key: document[key] for key in _KEYS if key in document})
    tables = document.get("joints", {})
    if not isinstance(tables, dict) or not all(isinstance(t, dict) for t in tables.values()):
        raise SettingsError(f"{where}: joints: expected tables [joints.NAME] of coulomb and "
                            "viscous", field="extra_friction", value=where)
    return every, check_joint_friction(tables, where)
