"""Fuzzy banks from TOML files and back: per joint ``[joints.<name>]`` with ``error`` [rad] ([m]),
``error_rate`` [rad/s], ``output`` [rad/s^2], optional ``rules`` (docs/command-line.md)."""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from sfc_pin.errors import SettingsError, UnknownNameError
from sfc_pin.files import read_input
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["MAX_FIELD_LENGTH", "MAX_JOINTS", "MAX_MAGNITUDE", "MAX_TOML_BYTES", "bank_to_toml",
           "load_bank_toml", "toml_joint_names"]

MAX_TOML_BYTES = 1024 * 1024  #: Largest bank file read [bytes].
MAX_JOINTS = 1024  #: Most joints one bank file may hold.
MAX_FIELD_LENGTH = 64  #: Most numbers in one field, and rows or columns in a rule table.
MAX_MAGNITUDE = 1e12  #: Largest |breakpoint| or |singleton| [its unit]; the check overflows beyond.

_NUMBER_FIELDS = ("error", "error_rate", "output")
_FIELDS = (*_NUMBER_FIELDS, "rules")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _read(path: str | Path) -> tuple[str, dict[str, Any]]:
    """Parsed TOML document of ``path``; checks the top level holds only ``joints``."""
    where = str(path)
    data = read_input(path, what="configuration file", limit=MAX_TOML_BYTES, error=SettingsError)
    try:
        document = tomllib.loads(data.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SettingsError(f"{where}: invalid TOML: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsError(f"{where}: cannot read the file: {exc}") from exc
    except RecursionError as exc:
        raise SettingsError(f"{where}: invalid TOML: values nested too deep") from exc
    unknown = sorted(set(document) - {"joints"})
    if unknown:
        raise SettingsError(f"{where}: unknown top-level key(s) {', '.join(map(repr, unknown))}; "
                            f"expected only 'joints' (tables [joints.<name>])")
    joints = document.get("joints", {})
    if not isinstance(joints, dict):
        raise SettingsError(f"{where}: 'joints' must be a table of [joints.<name>] tables, "
                            f"received {type(joints).__name__}")
    if len(joints) > MAX_JOINTS:
        raise SettingsError(f"{where}: {len(joints):,} joints; a bank file holds at most "
                          f"{MAX_JOINTS}")
    return where, joints


def toml_joint_names(path: str | Path) -> list[str]:
    """Joint names of a bank file, in the order they appear in it."""
    return list(_read(path)[1])


def _numbers(where: str, joint: str, field: str, value: Any) -> tuple[float, ...]:
    at = f"{where}: joint {joint!r}: field {field!r}"
    if not isinstance(value, list) or len(value) == 0:
        raise SettingsError(f"{at} must be a non-empty list of numbers, received {value!r}")
    if len(value) > MAX_FIELD_LENGTH:
        raise SettingsError(f"{at} has {len(value)} numbers; at most {MAX_FIELD_LENGTH}")
    for item in value:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise SettingsError(f"{at} must be a list of numbers, received {value!r}")
        if not (isinstance(item, int) or math.isfinite(item)) or abs(item) > MAX_MAGNITUDE:
            raise SettingsError(f"{at}: {item!r} is not a finite number of magnitude at most "
                                f"{MAX_MAGNITUDE:g}")
    return tuple(float(item) for item in value)


def _rules(where: str, joint: str, value: Any) -> tuple[tuple[int, ...], ...]:
    if isinstance(value, list) and (len(value) > MAX_FIELD_LENGTH or any(
            isinstance(row, list) and len(row) > MAX_FIELD_LENGTH for row in value)):
        raise SettingsError(f"field 'rules': more than {MAX_FIELD_LENGTH} rows or columns (in "
                            f"{where})", joint=joint, field="rules", value=len(value))
    if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
        raise SettingsError(f"field 'rules': expected a list of rows (lists of integer levels), "
                            f"received {value!r} (in {where})",
                            joint=joint, field="rules", value=value)
    for row in value:
        for level in row:
            if isinstance(level, bool) or not isinstance(level, int):
                raise SettingsError(f"field 'rules': expected integer levels, received {level!r} "
                                    f"in row {row!r} (in {where})",
                                    joint=joint, field="rules", value=value)
    return tuple(tuple(row) for row in value)


def _partition(where: str, name: str, table: Any) -> JointPartition:
    if not isinstance(table, dict):
        raise SettingsError(f"{where}: joint {name!r} must be a table [joints.{name}], "
                            f"received {type(table).__name__}")
    unknown = sorted(set(table) - set(_FIELDS))
    if unknown:
        raise SettingsError(f"{where}: joint {name!r}: unknown key(s) "
                            f"{', '.join(map(repr, unknown))}; valid keys are: "
                            f"{', '.join(_FIELDS)}")
    missing = [field for field in _NUMBER_FIELDS if field not in table]
    if missing:
        raise SettingsError(
            f"{where}: joint {name!r}: missing field(s) {', '.join(map(repr, missing))}; "
            f"required are: {', '.join(_NUMBER_FIELDS)}")
    values = {field: _numbers(where, name, field, table[field]) for field in _NUMBER_FIELDS}
    rules = _rules(where, name, table["rules"]) if "rules" in table else TABLE_1
    try:
        return JointPartition(**values, rules=rules, name=name)
    except SettingsError as exc:  # same error, told where it comes from
        message = str(exc.args[0]).removeprefix(f"joint {name!r}: ")
        raise SettingsError(f"{message} (in {where})", joint=exc.joint, field=exc.field,
                            value=exc.value) from None


def load_bank_toml(path: str | Path, joint_names: Sequence[str],
                   defaults: Mapping[str, JointPartition] | None = None) -> SectorialFuzzyBank:
    """A bank for ``joint_names`` (robot order) from the TOML file ``path``, a joint it lacks taken
    from ``defaults`` (renamed); a joint without either, or not in ``joint_names``, is an error."""
    where, joints = _read(path)
    names = list(joint_names)
    for name in joints:
        if name not in names:
            raise UnknownNameError(f"joint {name!r} not found (in {where}); joints are: "
                                   f"{', '.join(names)}", field="joints", value=name, known=names)
    defaults = dict(defaults or {})
    missing = [name for name in names if name not in joints and name not in defaults]
    if missing:
        raise SettingsError(f"{where}: no partition for joint(s) {', '.join(missing)} and no "
                            "default; add a [joints.<name>] table for each")
    return SectorialFuzzyBank([_partition(where, name, joints[name]) if name in joints
                               else replace(defaults[name], name=name) for name in names])


def bank_to_toml(bank: SectorialFuzzyBank) -> str:
    """The bank in the format of :func:`load_bank_toml` (floats written to full precision)."""
    tables = []
    for part in bank.partitions:
        key = part.name if _BARE_KEY.match(part.name) else json.dumps(part.name)
        numbers = [f"{field} = [{', '.join(repr(float(v)) for v in getattr(part, field))}]"
                   for field in _NUMBER_FIELDS]
        rows = ",\n".join(f"    [{', '.join(str(level) for level in row)}]" for row in part.rules)
        tables.append("\n".join([f"[joints.{key}]", *numbers, f"rules = [\n{rows},\n]"]))
    return "\n\n".join(tables) + "\n"
