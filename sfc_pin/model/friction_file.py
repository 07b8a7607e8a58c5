"""The friction sidecar ``NAME.friction.toml`` beside ``NAME.urdf`` (docs/models.md#friction)."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from sfc_pin.errors import SettingsError, UnknownNameError
from sfc_pin.files import read_input
from sfc_pin.values import number

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["DEFAULT_STRIBECK_VELOCITY", "StaticFriction", "read_static_friction", "sidecar_path"]

#: Largest friction sidecar read [bytes] (a few lines per joint).
MAX_FRICTION_BYTES = 1 << 20
#: Speed over which dry friction falls from its break-away to its Coulomb value [rad/s].
DEFAULT_STRIBECK_VELOCITY = 0.05
_JOINT_KEYS = ("static_pos", "static_neg")


@dataclass(frozen=True)
class StaticFriction:
    """Break-away ``joints``, name -> (pos, neg) [N m] or [N]; ``stribeck_velocity`` [rad/s]."""

    joints: tuple[tuple[str, tuple[float, float]], ...]
    stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY

    def of(self, name: str) -> tuple[float, float] | None:
        """(static_pos, static_neg) of joint ``name``, or None when the file leaves it out."""
        return dict(self.joints).get(name)


def sidecar_path(urdf: str | Path) -> Path:
    """Where the friction sidecar of a URDF lives: ``NAME.friction.toml`` beside it."""
    path = Path(urdf)
    return path.with_name(f"{path.stem}.friction.toml")


def read_static_friction(path: str | Path, joint_names: list[str]) -> StaticFriction:
    """Parse and check a friction sidecar; ``joint_names`` are every joint of the URDF."""
    where = str(path)
    data = read_input(path, what="friction file", limit=MAX_FRICTION_BYTES, error=SettingsError)
    try:
        document = tomllib.loads(data.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SettingsError(f"{where}: invalid TOML: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsError(f"{where}: cannot read the file: {exc}") from exc
    if unknown := sorted(set(document) - {"joints", "stribeck_velocity"}):
        raise SettingsError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; "
                          "expected stribeck_velocity and [joints.NAME] tables")
    vs = document.get("stribeck_velocity", DEFAULT_STRIBECK_VELOCITY)
    if number(f"{where}: stribeck_velocity", vs, low=0, field="stribeck_velocity") <= 0:
        raise SettingsError(f"{where}: stribeck_velocity: expected > 0, got {vs!r}")
    tables = document.get("joints", {})
    if not isinstance(tables, dict):
        raise SettingsError(f"{where}: joints: expected tables [joints.NAME]")
    joints = []
    for name, table in tables.items():
        if name not in joint_names:
            raise UnknownNameError(f"joint {name!r} not found ({where}); joints are: "
                                   f"{', '.join(joint_names)}", field="joints", value=name,
                                   known=joint_names)
        if not isinstance(table, dict) or set(table) != set(_JOINT_KEYS):
            raise SettingsError(f"{where}: joints.{name}: expected exactly the keys "
                              f"{', '.join(_JOINT_KEYS)}")
        pos, neg = (number(f"{where}: joints.{name}.{key}", table[key], low=0,
                           field=f"joints.{name}.{key}") for key in _JOINT_KEYS)
        joints.append((name, (pos, neg)))
    return StaticFriction(joints=tuple(joints), stribeck_velocity=float(vs))
