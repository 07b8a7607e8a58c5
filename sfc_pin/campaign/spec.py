"""The campaign file (TOML, docs/campaigns.md) read into a CampaignSpec; refusals name the key."""

from __future__ import annotations

import functools
import math
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Literal

from sfc_pin.control.registry import controller_names
from sfc_pin.errors import SettingsError
from sfc_pin.files import read_input
from sfc_pin.runs.spec import BANK_WORDS, TRAJECTORY_WORDS, RunSpec
from sfc_pin.simulation.budget import MAX_SAMPLES
from sfc_pin.simulation.imperfections import MAX_PAYLOAD, Imperfections
from sfc_pin.simulation.payload_schedule import format_schedule, parse_schedule
from sfc_pin.simulation.sensing import velocity_estimator_names
from sfc_pin.values import integer, is_number

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["FACTORS", "MAX_CAMPAIGN_BYTES", "MAX_ROWS", "PLAIN", "ROBOT_ITSELF", "RUN_FIELDS",
           "RUN_KEYS", "CampaignSpec", "Factor", "RobotEntry", "field_value", "friction_level",
           "friction_text", "load_campaign", "parse_campaign", "with_field"]

#: The named factors of ``[vary]`` in column order, with their unit and what a value must be.
FACTORS: dict[str, str] = {
    "payload": "[kg] at the payload frame (payload_frame, default the tip frame), >= 0",
    "mass_scale": "factor on every body's mass and inertia, > 0",
    "friction_scale": "factor on every friction coefficient, >= 0",
    "initial_error": "[rad] or [m] per joint, random sign, >= 0",
    "encoder": "counts per revolution, integer levels >= 2 (or 'ideal')",
    "delay": "measurement delay [samples], integer levels >= 0",
    "payload_schedule": "payload events at the payload frame, levels 'T:KG[,T:KG...]' [s]:[kg] "
                        "(or 'none'); the payload factor holds before the first event",
    "model": "the controllers' model of the robot, levels of robot names or URDF paths "
             "(relative to the file), 'robot' for the robot itself",
    "extra_friction": "friction the model does not know on every joint, levels 'C,V' (Coulomb "
                      "[N m], viscous [N m s/rad]) or a Coulomb number (viscous 0), each >= 0",
    "jitter": "[s] each torque late by a random time up to it, >= 0 and below dt",
    "drop_rate": "probability that a sample's torque is missed, >= 0 and below 1",
    "velocity_estimator": "how an encoder's positions become the state, levels 'kalman', "
                          "'observer' or 'difference' (samples with ideal sensing have none)",
}
#: The level of the ``model`` factor that is the robot itself.
ROBOT_ITSELF = "robot"
#: The named factors that are plain imperfection fields, each level checked by RunSpec.
PLAIN = {n: f"imperfections.{n}" for n in ("payload", "mass_scale", "friction_scale",
                                             "delay", "jitter", "drop_rate")}
#: The largest campaign file read [bytes].
MAX_CAMPAIGN_BYTES = 1024 * 1024
#: Most rows a campaign may have: runs x robots x controllers.
MAX_ROWS = 1_000_000
#: The keys of ``[run]`` (and a robot's table): RunSpec's fields but robot and controller.
RUN_KEYS = tuple(f for f in RunSpec.__dataclass_fields__ if f not in ("robot", "controller"))
_IMPERFECTIONS = tuple(Imperfections.__dataclass_fields__)
#: The run's fields a ``[vary]`` key may name (``imperfections.FIELD`` for an imperfection).
RUN_FIELDS = (*RUN_KEYS, *(f"imperfections.{k}" for k in _IMPERFECTIONS))
_TOP_KEYS = ("name", "seed", "runs", "robots", "controllers", "run", "vary")
_ROBOT_KEYS = ("lock", "fixed_base")
#: Keys of the former flat file whose field has another name in ``[run]``.
_RENAMED = {"ctc_kp": "kp", "ctc_kv": "kv"}
#: Fields the robot's preparation reads (motion, bank, default design): never varied.
_PREPARED = ("trajectory", "trajectory_kind", "frame", "bank", "duration", "dt",
             "design_payload", "imperfections.payload_frame", "imperfections.velocity_cutoff")
#: Fields of one value per joint, given in ``[run]`` (a factor's levels are single values).
_PER_JOINT = ("kp", "kv", "imperfections.payload_com", "imperfections.payload_inertia",
              "imperfections.extra_friction_joints")

FactorKind = Literal["range", "levels", "fixed"]


@dataclass(frozen=True)
class Factor:
    """How a factor is drawn per sample: ``range`` uniform on [``low``, ``high``] (its unit),
    ``levels`` one of ``levels`` (as RunSpec holds them), ``fixed`` ``levels[0]``."""

    name: str
    kind: FactorKind
    low: float | None = None
    high: float | None = None
    levels: tuple[float | int | str | None, ...] = ()


@dataclass(frozen=True)
class RobotEntry:
    """One robot: ``name`` (its rows' label) and ``run``, its run as :meth:`RunSpec.to_dict`."""

    name: str
    run: dict[str, Any]

    @property
    def source(self) -> str:
        """What :func:`sfc_pin.model.loading.load_robot` is given."""
        return str(self.run["robot"]["source"])

    @property
    def model(self) -> str | None:
        """The controllers' model (a robot name or an absolute URDF path); None: itself."""
        return self.run["model"]

    @property
    def imperfections(self) -> Imperfections:
        """The robot's real conditions where the campaign varies nothing."""
        return Imperfections(**self.run["imperfections"])

    def spec(self, controller: str) -> RunSpec:
        """The run under ``controller``: ``kp``, ``kv`` for ``ctc`` only (others: fuzzy bank)."""
        data = {**self.run, "controller": controller}
        if controller != "ctc":
            data.update(kp=[], kv=[])
        return RunSpec.from_dict(data)


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign: ``name``, ``seed`` (>= 0), ``runs`` samples per robot (>= 1),
    ``robots``, ``controllers`` and the varied ``factors`` (:data:`FACTORS` order first)."""

    name: str
    seed: int
    runs: int
    robots: tuple[RobotEntry, ...]
    controllers: tuple[str, ...]
    factors: tuple[Factor, ...] = ()

    def factor(self, name: str) -> Factor | None:
        """The varied factor called ``name``, or None when it is not varied."""
        return next((f for f in self.factors if f.name == name), None)

    @property
    def varied_fields(self) -> tuple[str, ...]:
        """The run's varied fields not in :data:`FACTORS` (their columns follow the named ones)."""
        return tuple(f.name for f in self.factors if f.name not in FACTORS)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-ready): what ``DIR/campaign.json`` holds and resume compares."""
        return asdict(self)

    def with_changes(self, **changes: Any) -> CampaignSpec:
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    def __post_init__(self) -> None:
        if not self.robots:
            raise _error("robots", "expected at least one robot")
        _check_controllers(self.controllers)
        names = [r.name for r in self.robots]
        if len(set(names)) != len(names):
            raise _error("robots", f"names repeat in {names}", names)
        name = self.name  # it names the folder out/<name>: one plain path component
        if not isinstance(name, str) or not name:
            raise _error("name", f"expected a non-empty string, got {name!r}", name)
        bad = next((c for c in name if not c.isprintable()), None)
        if bad is not None:
            raise _error("name", f"expected printable characters, got {bad!r} in {name[:40]!r}",
                         name)
        if "/" in name or "\\" in name or name in (".", "..") or len(name.encode()) > 200:
            raise _error("name", "expected a plain name (it names the folder out/<name>): no '/', "
                         f"no '\\', not '.' or '..', at most 200 bytes; got {name[:60]!r}", name)
        rows = self.runs * len(self.robots) * len(self.controllers)
        if rows > MAX_ROWS:
            raise _error("runs", f"{self.runs:,} runs x {len(self.robots)} robot(s) x "
                         f"{len(self.controllers)} controller(s) = {rows:,} rows; at most "
                         f"{MAX_ROWS:,} rows are allowed", self.runs)
        for entry in self.robots:  # RunSpec checks the steps only up to MAX_SAMPLES
            duration, dt = entry.run["duration"], entry.run["dt"]
            if not duration / dt <= MAX_SAMPLES:
                raise SettingsError(f"run.duration, run.dt: a run of {duration:g} s at dt = "
                                    f"{dt:g} s has {duration / dt:.4g} samples; at most "
                                    f"{MAX_SAMPLES:,} are allowed (shorten the runs or raise "
                                    "dt)", field="run.dt", value=dt)


def _check_controllers(controllers: tuple[str, ...]) -> None:
    if not controllers:
        raise _error("controllers", "expected at least one controller")
    if len(set(controllers)) != len(controllers):
        raise _error("controllers", f"names repeat in {list(controllers)}", list(controllers))
    known = controller_names()
    for name in controllers:
        if name not in known:
            raise _error("controllers", f"unknown controller {name!r}; controllers are: "
                         f"{', '.join(known)}", name)


def load_campaign(path: str | os.PathLike[str]) -> CampaignSpec:
    """Read and validate the campaign file ``path``; its relative paths are from its folder."""
    file = Path(path)
    data = read_input(file, what="campaign file", limit=MAX_CAMPAIGN_BYTES, error=SettingsError)
    try:
        document = tomllib.loads(data.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SettingsError(f"{path}: invalid TOML: {exc}") from exc
    except RecursionError as exc:
        raise SettingsError(f"{path}: invalid TOML: nested too deeply") from exc
    except UnicodeDecodeError as exc:
        raise SettingsError(f"{path}: byte {exc.start} is not UTF-8 text") from exc
    return parse_campaign(document, base=file.resolve().parent, default_name=file.stem)


def parse_campaign(document: Mapping[str, Any], *, base: str | os.PathLike[str] = ".",
                   default_name: str = "campaign") -> CampaignSpec:
    """Validate a parsed campaign document; ``base`` resolves relative paths."""
    folder = Path(base)
    for key in document:
        if key not in _TOP_KEYS:
            raise SettingsError(_moved(key, "", "a key of [run] (run.{})") or
                                f"unknown key(s) {key!r}; keys are: {', '.join(_TOP_KEYS)}",
                                field=key)
    for key in ("runs", "robots", "controllers"):
        if key not in document:
            raise _error(key, "missing (required)")
    controllers = tuple(_string_list(document["controllers"], "controllers"))
    _check_controllers(controllers)
    run = _run_table(document.get("run", {}), folder, "run")
    robots = _robots(document["robots"], folder, run, controllers)
    return CampaignSpec(name=document.get("name", default_name),
                        seed=integer("seed", document.get("seed", 0), low=0),
                        runs=integer("runs", document["runs"], low=1), robots=robots,
                        controllers=controllers,
                        factors=_factors(document.get("vary", {}), folder, robots, controllers))


def _moved(key: str, where: str, form: str) -> str | None:
    """Where a key of the former flat form (``key`` in ``where``) now goes, or None."""
    name = _RENAMED.get(key, key)
    field = name if name in RUN_KEYS else "imperfections." + name if name in _IMPERFECTIONS \
        else None
    return None if field is None else f"{where}{key}: now {form.format(field)}"


def _run_table(table: Any, folder: Path, where: str) -> dict[str, Any]:
    """``table`` of RunSpec's keys only, relative paths made absolute against ``folder``."""
    if not isinstance(table, dict):
        raise _error(where, f"expected a table of the run's keys, got {_kind(table)}", table)
    unknown = sorted(set(table) - set(RUN_KEYS))
    if unknown:
        given = {"robot": "the robots come from robots", "controller":
                 "the controllers come from controllers"}.get(unknown[0], "unknown key")
        raise SettingsError(f"{where}.{unknown[0]}: {given}; keys are: {', '.join(RUN_KEYS)}",
                            field=f"{where}.{unknown[0]}", value=table[unknown[0]])
    out = dict(table)
    if isinstance(out.get("imperfections"), dict):
        out["imperfections"] = dict(out["imperfections"])
    for key, words in (("trajectory", TRAJECTORY_WORDS), ("bank", BANK_WORDS)):
        value = out.get(key)
        if isinstance(value, str) and value and "\0" not in value and value not in words:
            path = folder / value
            if not path.is_file():
                what = "a CSV file" if key == "trajectory" else "a TOML file of partitions"
                raise SettingsError(f"{where}.{key}: {value!r} is not a file; expected "
                                    f"{', '.join(map(repr, words))} or {what}",
                                    field=f"{where}.{key}", value=value)
            out[key] = str(path.resolve())
    if isinstance(out.get("model"), str) and out["model"]:
        out["model"] = _robot_source(folder, out["model"])
    return out


def _run_spec(run: Mapping[str, Any], name: str, robot: Mapping[str, Any], controller: str,
              where: str) -> RunSpec:
    """``run`` as the RunSpec of ``controller`` on ``robot``, its error named ``where.FIELD``."""
    data = {**{k: v for k, v in run.items() if controller == "ctc" or k not in ("kp", "kv")},
            "robot": {"source": name, **robot}, "controller": controller}
    try:
        return RunSpec.from_dict(data)
    except SettingsError as exc:
        if not exc.field:
            raise _error(where, str(exc), exc.value) from None
        own = exc.field in _IMPERFECTIONS and exc.field not in RUN_KEYS  # RunSpec's jitter check
        text = str(exc) if own else str(exc).removeprefix(f"{exc.field}: ")
        field = f"{where}.{'imperfections.' * own}{exc.field}"
        raise SettingsError(f"{field}: {text}", field=field, value=exc.value) from None


def _robots(value: Any, folder: Path, run: dict[str, Any],
            controllers: tuple[str, ...]) -> tuple[RobotEntry, ...]:
    """The robots, each with ``run`` (the ``[run]`` table) and its table's own keys."""
    if isinstance(value, list):
        tables: dict[str, Any] = {n: {} for n in _string_list(value, "robots")}
    elif isinstance(value, dict) and value:
        tables = value
    else:
        raise _error("robots", f"expected a list of names or a table [robots.NAME], got "
                     f"{value!r}", value)
    _check_gains(run, "run", controllers)
    for controller in controllers:  # the [run] table's own errors, named run.FIELD
        _run_spec(run, next(iter(tables)), {}, controller, "run")
    entries = []
    for name, options in tables.items():
        where = f"robots.{name}"
        if not isinstance(options, dict):
            raise _error(where, "expected a table (lock, fixed_base and keys of [run]), got "
                         f"{_kind(options)}", options)
        for key in options:
            if key not in (*_ROBOT_KEYS, *RUN_KEYS):
                raise SettingsError(_moved(key, f"{where}.", f"{where}.{{}}") or
                                    f"{where}: unknown key(s) {key!r}; keys are: "
                                    f"{', '.join(_ROBOT_KEYS)} and those of [run]",
                                    field=f"{where}.{key}")
        robot = {"source": _robot_source(folder, name), "lock": options.get("lock"),
                 "fixed_base": options.get("fixed_base", False)}
        own = _run_table({k: v for k, v in options.items() if k not in _ROBOT_KEYS}, folder, where)
        _check_gains(own, where, controllers)
        merged = {**run, **own}
        if isinstance(run.get("imperfections"), dict) and \
                isinstance(own.get("imperfections"), dict):
            merged["imperfections"] = {**run["imperfections"], **own["imperfections"]}
        specs = {c: _run_spec(merged, name, robot, c, where) for c in controllers}
        data = {k: v for k, v in specs[controllers[0]].to_dict().items() if k != "controller"}
        if "ctc" in specs:
            data.update(kp=list(specs["ctc"].kp), kv=list(specs["ctc"].kv))
        entries.append(RobotEntry(name, data))
    return tuple(entries)


def _check_gains(table: Mapping[str, Any], where: str, controllers: tuple[str, ...]) -> None:
    """Refuse ``kp`` or ``kv`` in ``table`` when no controller is ``ctc`` (none reads them)."""
    if ("kp" in table or "kv" in table) and "ctc" not in controllers:
        raise SettingsError(f"{where}.kp, {where}.kv: the gains of the ctc law, and no "
                            "controller is ctc", field=f"{where}.kp", value=table.get("kp"))


def with_field(run: RunSpec, name: str, value: Any) -> RunSpec:
    """``run`` with its field ``name`` set to ``value``; ``kp`` and ``kv`` only for ``ctc``."""
    if name.startswith("imperfections."):
        imperfections = replace(run.imperfections, **{name.split(".", 1)[1]: value})
        return run.with_changes(imperfections=imperfections)
    if name in ("kp", "kv") and run.controller != "ctc":
        return run
    return run.with_changes(**{name: value})


def field_value(run: RunSpec, name: str) -> Any:
    """The value of ``run``'s field ``name`` (``imperfections.FIELD``)."""
    owner = run.imperfections if name.startswith("imperfections.") else run
    return getattr(owner, name.removeprefix("imperfections."))


def _string_list(value: Any, key: str) -> list[str]:
    if not isinstance(value, list) or not value or \
            not all(isinstance(x, str) and x for x in value):
        raise _error(key, f"expected a non-empty list of names, got {value!r}", value)
    return list(value)


def _kind(value: Any) -> str:
    return "boolean" if isinstance(value, bool) else type(value).__name__


def _error(where: str, text: str, value: Any = None) -> SettingsError:
    """``where: text`` as a SettingsError naming the key ``where`` (its ``value``)."""
    return SettingsError(f"{where}: {text}", field=where, value=value)


def _robot_source(folder: Path, name: str) -> str:
    """A name that is a file (relative to ``folder``) as an absolute path, else as it is."""
    path = folder / name
    return str(path.resolve()) if "\0" not in name and path.is_file() else name


def _factors(vary: Any, folder: Path, robots: tuple[RobotEntry, ...],
             controllers: tuple[str, ...]) -> tuple[Factor, ...]:
    """The factors of ``vary``, each level checked by RunSpec on every robot and controller."""
    if not isinstance(vary, dict):
        raise _error("vary", f"expected a table, got {_kind(vary)}")
    flat: dict[str, Any] = {}
    for key, value in vary.items():
        nested = key == "imperfections" and isinstance(value, dict)
        flat.update({f"imperfections.{k}": v for k, v in value.items()} if nested else {key: value})
    for name in flat:
        where, short = f"vary.{name}", name.split(".", 1)[-1]
        if name not in FACTORS and name not in RUN_FIELDS:
            raise SettingsError(f"vary: unknown factor(s) {name!r}; factors are: "
                                f"{', '.join(FACTORS)}, and the keys of [run]", field=where)
        if name != short and short in FACTORS:
            raise _error(where, f"a named factor; vary it as vary.{short}")
        if name == "imperfections.seed":
            raise _error(where, "not a factor (each sample's own, drawn from the campaign's seed)")
        why = "the robot is prepared with it: motion, bank, default design" \
            if name in _PREPARED else "a value per joint, or a table" \
            if name in (*_PER_JOINT, "imperfections") else None
        if why is not None:
            raise _error(where, f"not a factor ({why}); give it in [run] (run.{name})")
    runs = [entry.spec(c) for entry in robots for c in controllers]

    def level(name: str, x: Any) -> Any:
        key = PLAIN.get(name, name)
        if isinstance(x, (list, dict)):
            raise _error(f"vary.{name}", "expected single values (numbers, true or false, "
                         f"names) as levels, got {x!r}", x)
        held = x
        for run in runs:
            try:
                held = field_value(with_field(run, key, x), key)
            except SettingsError as exc:
                raise _error(f"vary.{name}", str(exc), x) from None
        return held

    def ranged(name: str) -> bool:
        key = PLAIN.get(name, name)
        table = Imperfections if key.startswith("imperfections.") else RunSpec
        return "float" in str(table.__dataclass_fields__[key.split(".", 1)[-1]].type)

    special = functools.partial(_special, folder=folder)
    named = tuple(_factor(n, flat[n], level if n in PLAIN else special,
                          ranged(n) if n in PLAIN else n == "initial_error")
                  for n in FACTORS if n in flat)
    return named + tuple(_factor(n, v, level, ranged(n)) for n, v in flat.items()
                         if n not in FACTORS)


def _factor(name: str, value: Any, check: Callable[[str, Any], Any], ranged: bool) -> Factor:
    """The factor ``name`` of ``value`` (a range, levels or fixed), ``check`` giving each level."""
    where = f"vary.{name}"
    kind: FactorKind = "levels"
    if isinstance(value, dict):
        if set(value) == {"low", "high"}:
            kind, value = "range", [value["low"], value["high"]]
        elif set(value) == {"levels"}:
            value = value["levels"]
        else:
            raise _error(where, "expected a table {levels = [...]} or {low = ..., high = ...}, "
                         f"got keys {sorted(value)}", value)
    elif isinstance(value, list):
        if not value:
            raise _error(where, "empty list; expected [low, high] or levels "
                         f"({FACTORS.get(name, 'values of the field')})", value)
        numeric = not any(isinstance(x, (str, bool)) for x in value)
        if len(value) < 3 and numeric and ranged:
            if len(value) != 2:
                raise _error(where, "expected [low, high], 3+ levels or {levels = [...]}, "
                             f"got {value!r}", value)
            kind = "range"
    else:
        kind, value = "fixed", [value]
    if kind == "range":
        if not ranged:
            raise _error(where, "expected levels, not a range "
                         f"({FACTORS.get(name, 'a field that is not a real number')})", value)
        low, high = (check(name, x) for x in value)
        if not isinstance(low, (int, float)) or not isinstance(high, (int, float)):
            raise _error(where, f"expected numbers as the range's ends, got {value!r}", value)
        if low > high:
            raise _error(where, f"low > high in {value!r}", value)
        if low == high:
            raise _error(where, f"empty range {value!r}; give one number for a fixed value", value)
        return Factor(name, "range", low=float(low), high=float(high))
    if not isinstance(value, list) or not value:
        raise _error(where, f"expected a non-empty list of levels, got {value!r}", value)
    levels = tuple(check(name, x) for x in value)
    if len(set(levels)) != len(levels):
        raise _error(where, f"levels repeat in {value!r}", value)
    return Factor(name, kind, levels=levels)


def friction_text(friction: tuple[float, float]) -> str:
    """An extra friction (Coulomb [N m], viscous [N m s/rad]) as ``C,V`` of reprs (``1.0,0.5``)."""
    return f"{float(friction[0])!r},{float(friction[1])!r}"


def friction_level(x: Any) -> tuple[float, float]:
    """A level of ``extra_friction``, ``"C,V"`` (Coulomb [N m], viscous [N m s/rad]) or ``C``."""
    where = "vary.extra_friction"
    try:
        values: Any = tuple(float(p) for p in x.split(",")) if isinstance(x, str) else x
        return Imperfections(extra_friction=values).extra_friction
    except SettingsError as exc:
        raise _error(where, str(exc), x) from None
    except ValueError:
        raise _error(where, "expected 'C,V' (Coulomb [N m], viscous [N m s/rad]) or a Coulomb "
                     f"number, got {x!r}", x) from None


def _special(name: str, x: Any, folder: Path) -> float | int | str | None:
    """A level of a named factor not in :data:`PLAIN` (model paths made absolute)."""
    text = isinstance(x, str) and x and "\0" not in x
    if name == "model" and text:
        return None if x == ROBOT_ITSELF else _robot_source(folder, x)
    if name == "velocity_estimator" and x in velocity_estimator_names():
        return str(x)
    if name == "extra_friction":
        return friction_text(friction_level(x))
    if (name, x) in (("payload_schedule", "none"), ("encoder", "none"), ("encoder", "ideal")):
        return None
    if name == "payload_schedule" and text:
        try:
            return format_schedule(parse_schedule(x, max_mass=MAX_PAYLOAD))
        except SettingsError as exc:
            raise _error(f"vary.{name}", str(exc), x) from None
    if is_number(x) and math.isfinite(x) and x >= 0:
        if name == "initial_error":
            return float(x)
        if name == "encoder" and float(x).is_integer() and x >= 2:
            return int(x)
    raise _error(f"vary.{name}", f"{x!r} is not a level: expected {FACTORS[name]}", x)
