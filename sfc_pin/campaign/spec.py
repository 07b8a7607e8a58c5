"""The campaign file (TOML): what to run, read and checked before anything runs.

A campaign runs ``runs`` Monte Carlo samples per robot; each sample is one perturbed plant
(payload, mass and friction errors, starting error, sensing) that every controller meets.
:func:`load_campaign` reads a file into a :class:`CampaignSpec`, a frozen value whose every
field has been validated; :func:`parse_campaign` does the same from a parsed document.
Unknown keys, wrong types, empty ranges and low > high are refused with a
:class:`~sfc_pin.errors.CampaignError` naming the key, and so is a campaign too large to
run (more than :data:`MAX_ROWS` rows, runs of more than the simulator's ``MAX_SAMPLES``
samples or :data:`MAX_STEPS` integration steps) or whose name is not a plain folder name.
Robot, controller and plant names are checked against the registries by
:func:`sfc_pin.campaign.run.check_campaign`.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from sfc_pin.errors import CampaignError, SettingsError
from sfc_pin.files import read_input
from sfc_pin.runs.spec import DEFAULT_TOLERANCE
from sfc_pin.simulation.actuation import check_jitter
from sfc_pin.simulation.budget import MAX_SAMPLES, MAX_STEPS, MAX_SUBSTEPS, check_steps
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.values import integer, number, numbers

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["CONDITION_KEYS", "FACTORS", "MAX_CAMPAIGN_BYTES", "MAX_ROWS", "MAX_STEPS",
           "MAX_SUBSTEPS", "NOMINAL", "ROBOT_ITSELF", "CampaignSpec", "Factor", "RobotEntry",
           "friction_level", "friction_text", "load_campaign", "parse_campaign"]

#: The factors a ``[vary]`` table may hold, in the order of the result columns, with their
#: unit and what a value must be.
FACTORS: dict[str, str] = {
    "payload": "[kg] at the payload frame (payload_frame, default the tip frame), >= 0",
    "mass_scale": "factor on every body's mass and inertia, > 0",
    "friction_scale": "factor on every friction coefficient, >= 0",
    "initial_error": "[rad] or [m] per joint, random sign, >= 0",
    "encoder": "counts per revolution, integer levels >= 2 (or 'ideal')",
    "delay": "measurement delay [samples], integer levels >= 0",
    "payload_schedule": "payload events at the payload frame, levels 'T:KG[,T:KG...]' "
                        "[s]:[kg] (or 'none'); the payload factor holds before the first "
                        "event",
    "model": "the controllers' model of the robot, levels of robot names or URDF paths "
             "(relative to the file), 'robot' for the robot itself",
    "extra_friction": "friction the model does not know on every joint, levels 'C,V' "
                      "(Coulomb [N m], viscous [N m s/rad]) or a Coulomb number (viscous 0), "
                      "each >= 0",
    "jitter": "[s] each torque late by a random time up to it, >= 0 and below dt",
    "drop_rate": "probability that a sample's torque is missed, >= 0 and below 1",
    "velocity_estimator": "how an encoder's positions become the state, levels 'kalman' or "
                          "'difference' (samples with ideal sensing have none)",
}
#: The value of a factor the campaign does not vary (encoder None: ideal sensing).
#: None where the robot's key (or its default) holds: ``payload``, ``extra_friction``,
#: ``jitter``, ``drop_rate``; and for ``velocity_estimator``, the encoder's default estimator.
NOMINAL: dict[str, float | int | str | None] = {"payload": None, "mass_scale": 1.0,
                                          "friction_scale": 1.0, "initial_error": 0.0,
                                          "encoder": None, "delay": 0,
                                          "payload_schedule": None, "model": None,
                                          "extra_friction": None, "jitter": None,
                                          "drop_rate": None, "velocity_estimator": None}
#: Factors whose values are integer levels (never a uniform range).
_INTEGER_LEVELS = ("encoder", "delay")
#: Factors whose values are text levels (never a uniform range).
_TEXT_LEVELS = ("payload_schedule", "model", "extra_friction", "velocity_estimator")
#: The level of the ``model`` factor that is the robot itself.
ROBOT_ITSELF = "robot"
#: Lower bound of each numeric factor and whether the bound itself is allowed.
_LOWER: dict[str, tuple[float, bool]] = {"payload": (0.0, True), "mass_scale": (0.0, False),
                                         "friction_scale": (0.0, True),
                                         "initial_error": (0.0, True),
                                         "encoder": (2.0, True), "delay": (0.0, True),
                                         "jitter": (0.0, True), "drop_rate": (0.0, True)}
#: Upper bound of the numeric factors that have one (never reached).
_UPPER: dict[str, float] = {"drop_rate": 1.0}
#: The largest campaign file read [bytes].
MAX_CAMPAIGN_BYTES = 1024 * 1024
#: Most rows a campaign may have: runs x robots x controllers.
MAX_ROWS = 1_000_000
#: The keys of the real robot's conditions, top level (every robot) or in a robot's table
#: (that robot): :class:`~sfc_pin.simulation.imperfections.Imperfections` fields.
CONDITION_KEYS = ("payload", "payload_frame", "payload_com", "payload_radius", "extra_friction",
                  "jitter", "drop_rate")
_TOP_KEYS = ("name", "seed", "runs", "duration", "dt", "robots", "controllers", "trajectory",
             "plant", "transient", "bank", "substeps", "ctc_kp", "ctc_kv", "tolerance",
             "design_payload", "trajectory_kind", "frame", "compensate_friction", "model",
             *CONDITION_KEYS, "vary")
_ROBOT_KEYS = ("lock", "fixed_base", "model", *CONDITION_KEYS)

FactorKind = Literal["range", "levels", "fixed"]


@dataclass(frozen=True)
class Factor:
    """How one factor is drawn for each sample.

    Attributes:
        name: One of :data:`FACTORS`.
        kind: ``"range"`` (uniform on [low, high]), ``"levels"`` (one of ``levels``, each
            equally likely) or ``"fixed"`` (always ``levels[0]``).
        low: Lower end of a range (in the factor's unit), else None.
        high: Upper end of a range, else None.
        levels: The levels of a ``levels`` or ``fixed`` factor; None stands for ideal
            sensing in ``encoder`` and for no events in ``payload_schedule`` (whose levels
            are schedules as :func:`~sfc_pin.simulation.payload_schedule.format_schedule`
            writes them).
    """

    name: str
    kind: FactorKind
    low: float | None = None
    high: float | None = None
    levels: tuple[float | int | str | None, ...] = ()


@dataclass(frozen=True)
class RobotEntry:
    """One robot of the campaign.

    Attributes:
        name: The name or path as the campaign file gives it (the label of its rows).
        source: What :func:`sfc_pin.model.loading.load_robot` is given: the name, or the
            path made absolute against the campaign file's folder.
        lock: Joints held fixed; None for the robot's default locks.
        fixed_base: Weld a floating root to the world.
        model: The controllers' model of the robot (:attr:`sfc_pin.runs.spec.RunSpec.model`):
            a robot name or an absolute URDF path; None for the robot itself.
        conditions: The robot's conditions the keys of :data:`CONDITION_KEYS` give (payload
            [kg], its frame, centre of mass [m] and radius [m], extra friction [N m, N m s/rad],
            jitter [s], drop rate), every other imperfection nominal: what each sample of
            it perturbs (a varied factor overrides its key).
    """

    name: str
    source: str
    lock: tuple[str, ...] | None = None
    fixed_base: bool = False
    model: str | None = None
    conditions: Imperfections = field(default_factory=Imperfections)


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign.

    Attributes:
        name: Campaign name.
        seed: Seed of the paired design (an integer >= 0).
        runs: Monte Carlo samples per robot, >= 1.
        duration: Length of each run [s].
        dt: Control sample period [s].
        robots: The robots, in file order.
        controllers: Controller names (registry names), in file order.
        trajectory: ``"default"``, ``"paper"`` or an absolute CSV path.
        plant: Plant name (registry name).
        transient: Start of the error window [s], 0 <= transient < duration.
        bank: Fuzzy bank: ``"design"`` (the default design for the trajectory), ``"paper"``
            (the paper's bank, 2 joints) or an absolute TOML path.
        substeps: Plant integration steps per control sample, >= 1.
        ctc_kp: Position gains [1/s^2] of the ``ctc`` law, one value for every joint or one
            per joint; empty for its default.
        ctc_kv: Velocity gains [1/s] of the ``ctc`` law, likewise.
        design_payload: The unknown payload [kg] at the tip frame that the default design
            sizes its bounds to reject (0: none); None (the key absent) for what ``track``
            does without ``--design-payload``: the heaviest payload the motion can carry,
            none for the laws that estimate it (:attr:`sfc_pin.runs.spec.RunSpec.design_payload`).
        trajectory_kind: How a trajectory CSV is read: ``joints`` (a spline), ``waypoints``
            (ruckig's jerk-limited segments) or ``cartesian`` (poses of ``frame``, pink's
            IK); see :class:`sfc_pin.runs.spec.RunSpec`.
        frame: The frame of a ``cartesian`` trajectory.
        compensate_friction: Add each robot's nominal friction at the desired velocity to
            every law's torque (:mod:`sfc_pin.control.friction_compensation`).
        tolerance: RMS error [rad] a rotational joint may keep and its run be ``ok``
            (:mod:`sfc_pin.runs.verdict`); prismatic joints keep the default in metres.
        factors: The varied factors, in :data:`FACTORS` order.
    """

    name: str
    seed: int
    runs: int
    duration: float
    dt: float
    robots: tuple[RobotEntry, ...]
    controllers: tuple[str, ...]
    trajectory: str = "default"
    plant: str = "native"
    transient: float = 0.0
    bank: str = "design"
    substeps: int = 1
    ctc_kp: tuple[float, ...] = ()
    ctc_kv: tuple[float, ...] = ()
    tolerance: float = DEFAULT_TOLERANCE
    design_payload: float | None = None
    trajectory_kind: str = "joints"
    frame: str | None = None
    compensate_friction: bool = False
    factors: tuple[Factor, ...] = ()

    def gains(self, controller: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(kp [1/s^2], kv [1/s]) of ``controller`` as :class:`sfc_pin.runs.spec.RunSpec`
        takes them: the file's computed-torque gains for ``ctc``, empty (the law's default)
        otherwise."""
        return (self.ctc_kp, self.ctc_kv) if controller == "ctc" else ((), ())

    def factor(self, name: str) -> Factor | None:
        """The varied factor called ``name``, or None when it is not varied."""
        return next((f for f in self.factors if f.name == name), None)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-ready): what ``DIR/campaign.json`` holds and resume compares."""
        return asdict(self)

    def with_changes(self, **changes: Any) -> CampaignSpec:
        """A copy with some fields replaced (validated again)."""
        data = {**self.__dict__, **changes}
        return CampaignSpec(**data)

    def __post_init__(self) -> None:
        if not self.robots:
            raise CampaignError("robots: expected at least one robot", field="robots")
        if not self.controllers:
            raise CampaignError("controllers: expected at least one controller",
                                field="controllers")
        if len(set(self.controllers)) != len(self.controllers):
            raise CampaignError(f"controllers: names repeat in {list(self.controllers)}",
                                field="controllers", value=list(self.controllers))
        names = [r.name for r in self.robots]
        if len(set(names)) != len(names):
            raise CampaignError(f"robots: names repeat in {names}", field="robots",
                                value=names)
        _check_name(self.name)
        _check_sizes(self)


def _check_name(name: Any) -> None:
    """A campaign name names the folder ``out/<name>``: one plain path component."""
    if not isinstance(name, str) or not name:
        raise CampaignError(f"name: expected a non-empty string, got {name!r}", field="name",
                            value=name)
    bad = next((c for c in name if not c.isprintable()), None)
    if bad is not None:
        raise CampaignError(f"name: expected printable characters, got {bad!r} in "
                            f"{name[:40]!r}", field="name", value=name)
    if "/" in name or "\\" in name or name in (".", "..") or len(name.encode()) > 200:
        raise CampaignError(f"name: expected a plain name (it names the folder out/<name>): "
                            f"no '/', no '\\', not '.' or '..', at most 200 bytes; got "
                            f"{name[:60]!r}", field="name", value=name)


def _check_sizes(spec: CampaignSpec) -> None:
    """Refuse a campaign too large to run: too many rows, runs of too many samples or
    integration steps (every run would fail or never end)."""
    rows = spec.runs * len(spec.robots) * len(spec.controllers)
    if rows > MAX_ROWS:
        raise CampaignError(f"runs: {spec.runs:,} runs x {len(spec.robots)} robot(s) x "
                            f"{len(spec.controllers)} controller(s) = {rows:,} rows; at most "
                            f"{MAX_ROWS:,} rows are allowed", field="runs", value=spec.runs)
    samples = spec.duration / spec.dt
    if not samples <= MAX_SAMPLES:
        raise CampaignError(f"duration, dt: a run of {spec.duration:g} s at dt = {spec.dt:g} s "
                            f"has {samples:.4g} samples; at most {MAX_SAMPLES:,} are allowed "
                            "(shorten the runs or raise dt)", field="dt", value=spec.dt)
    try:
        check_steps(round(samples), spec.substeps)
    except SettingsError as exc:
        raise CampaignError(str(exc), field="substeps", value=spec.substeps) from None


def load_campaign(path: str | os.PathLike[str]) -> CampaignSpec:
    """Read and validate the campaign file ``path`` (a regular file of at most
    :data:`MAX_CAMPAIGN_BYTES`, :func:`sfc_pin.files.read_input`); relative paths in it
    (robots, trajectory, bank) are taken from the file's folder."""
    file = Path(path)
    data = read_input(file, what="campaign file", limit=MAX_CAMPAIGN_BYTES,
                      error=CampaignError)
    try:
        document = tomllib.loads(data.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{path}: invalid TOML: {exc}") from exc
    except RecursionError as exc:
        raise CampaignError(f"{path}: invalid TOML: nested too deeply") from exc
    except UnicodeDecodeError as exc:
        raise CampaignError(f"{path}: byte {exc.start} is not UTF-8 text") from exc
    return parse_campaign(document, base=file.resolve().parent, default_name=file.stem)


def parse_campaign(document: Mapping[str, Any], *, base: str | os.PathLike[str] = ".",
                   default_name: str = "campaign") -> CampaignSpec:
    """Validate a parsed campaign document; ``base`` resolves relative paths."""
    folder = Path(base)
    unknown = sorted(set(document) - set(_TOP_KEYS))
    if unknown:
        raise CampaignError(f"unknown key(s) {', '.join(map(repr, unknown))}; keys are: "
                            f"{', '.join(_TOP_KEYS)}", field=unknown[0])
    for key in ("runs", "robots", "controllers"):
        if key not in document:
            raise CampaignError(f"{key}: missing (required)", field=key)
    duration = _number(document, "duration", 4.0, positive=True)
    dt = _number(document, "dt", 1e-3, positive=True)
    if dt > duration:
        raise CampaignError(f"dt: expected <= duration ({duration:g} s), got {dt:g}",
                            field="dt", value=dt)
    transient = _number(document, "transient", 0.5 * duration, positive=False)
    if not 0 <= transient < duration:
        raise CampaignError(f"transient: expected 0 <= transient < duration ({duration:g} s), "
                            f"got {transient:g}", field="transient", value=transient)
    trajectory = _string(document, "trajectory", "default")
    if trajectory not in ("default", "paper"):
        trajectory = _path(folder, trajectory, "trajectory")
    bank = _string(document, "bank", "design")
    if bank not in ("design", "paper"):
        bank = _path(folder, bank, "bank")
    conditions = _conditions(document, "", Imperfections(), dt)
    factors = tuple(_with_sources(f, folder) for f in _factors(document.get("vary", {})))
    _check_jitter_factor(factors, dt)
    return CampaignSpec(
        name=_string(document, "name", default_name),
        seed=_integer(document, "seed", 0, minimum=0),
        runs=_integer(document, "runs", 1, minimum=1),
        duration=duration, dt=dt,
        robots=_robots(document["robots"], folder, _model(document, "model", folder),
                       conditions, dt),
        controllers=tuple(_string_list(document["controllers"], "controllers")),
        trajectory=trajectory, plant=_string(document, "plant", "native"),
        trajectory_kind=_kind_of_trajectory(document, trajectory),
        frame=None if document.get("frame") is None else _string(document, "frame", ""),
        transient=transient, bank=bank,
        substeps=_integer(document, "substeps", 1, minimum=1),
        ctc_kp=_gains(document, "ctc_kp"), ctc_kv=_gains(document, "ctc_kv"),
        design_payload=None if "design_payload" not in document else _number(
            document, "design_payload", 0.0, positive=False, unit="[kg]", minimum=0.0),
        compensate_friction=_boolean(document, "compensate_friction", False),
        tolerance=_number(document, "tolerance", DEFAULT_TOLERANCE, positive=True,
                          unit="[rad]"),
        factors=factors)


def _with_sources(factor: Factor, folder: Path) -> Factor:
    """The ``model`` factor with each level that names a file made an absolute path
    (against the campaign file's ``folder``); any other factor as it is."""
    if factor.name != "model":
        return factor
    levels = tuple(None if x is None else _robot_source(folder, str(x))
                   for x in factor.levels)
    if len(set(levels)) != len(levels):
        raise CampaignError(f"vary.model: levels repeat in {list(factor.levels)}",
                            field="vary.model", value=list(factor.levels))
    return Factor(factor.name, factor.kind, levels=levels)


def _boolean(document: Mapping[str, Any], key: str, default: bool) -> bool:
    """A true/false key."""
    value = document.get(key, default)
    if not isinstance(value, bool):
        raise CampaignError(f"{key}: expected true or false, got {value!r}", field=key,
                            value=value)
    return value


def _kind_of_trajectory(document: Mapping[str, Any], trajectory: str) -> str:
    """The ``trajectory_kind`` key: one of the kinds RunSpec reads, a file's only; a
    ``cartesian`` one with a ``frame``."""
    from sfc_pin.runs.spec import TRAJECTORY_KINDS, TRAJECTORY_WORDS

    kind = _string(document, "trajectory_kind", "joints")
    if kind not in TRAJECTORY_KINDS:
        raise CampaignError(f"trajectory_kind: expected one of {', '.join(TRAJECTORY_KINDS)}, "
                            f"got {kind!r}", field="trajectory_kind", value=kind)
    if kind != "joints" and trajectory in TRAJECTORY_WORDS:
        raise CampaignError(f"trajectory_kind: a {kind} trajectory is a CSV file, got "
                            f"{trajectory!r}", field="trajectory_kind", value=kind)
    if (kind == "cartesian") != ("frame" in document):
        raise CampaignError("frame: give it with trajectory_kind = \"cartesian\" (the frame "
                            "the poses move), and only then", field="frame",
                            value=document.get("frame"))
    return kind


def _gains(document: Mapping[str, Any], key: str) -> tuple[float, ...]:
    """A gain (or one per joint) of the ``ctc`` law: positive finite numbers; () if absent."""
    value = document.get(key)
    if value is None:
        return ()
    if value == []:
        raise CampaignError(f"{key}: expected a number or a list of them, got []", field=key,
                            value=value)
    return numbers(key, value, low=0, above=True, error=CampaignError)


def _kind(value: Any) -> str:
    return "boolean" if isinstance(value, bool) else type(value).__name__


def _number(document: Mapping[str, Any], key: str, default: float, *, positive: bool,
            unit: str = "[s]", minimum: float | None = None) -> float:
    """The file's number ``key`` (``default`` when absent): > 0 with ``positive``, >=
    ``minimum`` where given."""
    low = minimum if minimum is not None else (0.0 if positive else None)
    return number(key, document.get(key, default), low=low, above=minimum is None,
                  unit=unit, error=CampaignError)


def _integer(document: Mapping[str, Any], key: str, default: int, *, minimum: int) -> int:
    return integer(key, document.get(key, default), low=minimum, error=CampaignError)


def _string(document: Mapping[str, Any], key: str, default: str) -> str:
    value = document.get(key, default)
    if not isinstance(value, str) or not value:
        raise CampaignError(f"{key}: expected a non-empty string, got {value!r}", field=key,
                            value=value)
    return value


def _string_list(value: Any, key: str) -> list[str]:
    if not isinstance(value, list) or not value or \
            not all(isinstance(x, str) and x for x in value):
        raise CampaignError(f"{key}: expected a non-empty list of names, got {value!r}",
                            field=key, value=value)
    return list(value)


def _path(folder: Path, value: str, key: str) -> str:
    path = Path(value) if os.path.isabs(value) else folder / value
    if not path.is_file():
        choices = {"trajectory": "'default', 'paper' or a CSV file",
                   "bank": "'design', 'paper' or a TOML file of partitions"}[key]
        raise CampaignError(f"{key}: {value!r} is not a file; expected {choices}", field=key,
                            value=value)
    return str(path.resolve())


def _robot_source(folder: Path, name: str) -> str:
    """A name that is a file (relative to the campaign file or absolute) becomes an
    absolute path; any other name is passed to the loader as it is."""
    path = Path(name) if os.path.isabs(name) else folder / name
    return str(path.resolve()) if path.is_file() else name


def _model(table: Mapping[str, Any], where: str, folder: Path) -> str | None:
    """The ``model`` key of ``table`` (``where`` names it): a robot name or a URDF path made
    absolute against the campaign file's folder; None when absent."""
    key = where.rsplit(".", 1)[-1]
    if key not in table:
        return None
    value = table[key]
    if not isinstance(value, str) or not value:
        raise CampaignError(f"{where}: expected a robot name or a URDF path, got {value!r}",
                            field=where, value=value)
    return _robot_source(folder, value)


def _robots(value: Any, folder: Path, model: str | None = None,
            conditions: Imperfections | None = None,
            dt: float = 1e-3) -> tuple[RobotEntry, ...]:
    """The robots; ``model`` and ``conditions`` (the top-level keys) are each one's unless
    its table gives its own (``dt`` [s]: the sample period a jitter must stay below)."""
    base = Imperfections() if conditions is None else conditions
    if isinstance(value, list):
        return tuple(RobotEntry(n, _robot_source(folder, n), model=model, conditions=base)
                     for n in _string_list(value, "robots"))
    if not isinstance(value, dict) or not value:
        raise CampaignError(f"robots: expected a list of names or a table [robots.NAME], got "
                            f"{value!r}", field="robots", value=value)
    entries = []
    for name, options in value.items():
        where = f"robots.{name}"
        if not isinstance(options, dict):
            raise CampaignError(f"{where}: expected a table ({', '.join(_ROBOT_KEYS)}), got "
                                f"{_kind(options)}", field=where, value=options)
        unknown = sorted(set(options) - set(_ROBOT_KEYS))
        if unknown:
            raise CampaignError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; "
                                f"keys are: {', '.join(_ROBOT_KEYS)}", field=where)
        lock = options.get("lock")
        if lock is not None and not (isinstance(lock, list) and
                                     all(isinstance(j, str) for j in lock)):
            raise CampaignError(f"{where}.lock: expected a list of joint names, got "
                                f"{lock!r}", field=f"{where}.lock", value=lock)
        fixed = options.get("fixed_base", False)
        if not isinstance(fixed, bool):
            raise CampaignError(f"{where}.fixed_base: expected true or false, got {fixed!r}",
                                field=f"{where}.fixed_base", value=fixed)
        own = _model(options, f"{where}.model", folder)
        entries.append(RobotEntry(name, _robot_source(folder, name),
                                  None if lock is None else tuple(lock), fixed,
                                  model if own is None else own,
                                  _conditions(options, f"{where}.", base, dt)))
    return tuple(entries)


def _factors(vary: Any) -> tuple[Factor, ...]:
    if not isinstance(vary, dict):
        raise CampaignError(f"vary: expected a table, got {_kind(vary)}", field="vary")
    unknown = sorted(set(vary) - set(FACTORS))
    if unknown:
        raise CampaignError(f"vary: unknown factor(s) {', '.join(map(repr, unknown))}; "
                            f"factors are: {', '.join(FACTORS)}", field=f"vary.{unknown[0]}")
    return tuple(_factor(name, vary[name]) for name in FACTORS if name in vary)


def _factor(name: str, value: Any) -> Factor:
    """``[low, high]`` a uniform range; a list of 3+ values, of strings, or
    ``{levels = [...]}`` levels; one value fixed; ``{low = , high = }`` a range."""
    where = f"vary.{name}"
    if isinstance(value, dict):
        if set(value) == {"levels"}:
            return _levels(name, value["levels"])
        if set(value) == {"low", "high"}:
            return _range(name, [value["low"], value["high"]])
        raise CampaignError(f"{where}: expected a table {{levels = [...]}} or "
                            f"{{low = ..., high = ...}}, got keys {sorted(value)}",
                            field=where, value=value)
    if isinstance(value, list):
        if not value:
            raise CampaignError(f"{where}: empty list; expected [low, high] or levels "
                                f"({FACTORS[name]})", field=where, value=value)
        if len(value) == 2 and not any(isinstance(x, str) for x in value) and \
                name not in _INTEGER_LEVELS + _TEXT_LEVELS:
            return _range(name, value)
        if len(value) < 3 and name not in _INTEGER_LEVELS + _TEXT_LEVELS and \
                not any(isinstance(x, str) for x in value):
            raise CampaignError(f"{where}: expected [low, high], 3+ levels or "
                                f"{{levels = [...]}}, got {value!r}", field=where,
                                value=value)
        return _levels(name, value)
    fixed = _levels(name, [value])
    return Factor(name, "fixed", levels=fixed.levels)


def _schedule_level(x: Any) -> str | None:
    """A level of ``payload_schedule``: a schedule ``T:KG[,T:KG...]`` in its canonical
    text, or None for ``none``."""
    from sfc_pin.simulation.imperfections import MAX_PAYLOAD
    from sfc_pin.simulation.payload_schedule import format_schedule, parse_schedule

    where = "vary.payload_schedule"
    if x == "none":
        return None
    if not isinstance(x, str):
        raise CampaignError(f"{where}: expected schedules 'T:KG[,T:KG...]' or 'none', got "
                            f"{x!r}", field=where, value=x)
    try:
        return format_schedule(parse_schedule(x, max_mass=MAX_PAYLOAD))
    except SettingsError as exc:
        raise CampaignError(f"{where}: {exc}", field=where, value=x) from None


def _model_level(x: Any) -> str | None:
    """A level of ``model``: a robot name or a URDF path (made absolute by
    :func:`parse_campaign`), or None for :data:`ROBOT_ITSELF`."""
    if not isinstance(x, str) or not x or "\0" in x:
        raise CampaignError(f"vary.model: expected robot names or URDF paths, or "
                            f"{ROBOT_ITSELF!r}, got {x!r}", field="vary.model", value=x)
    return None if x == ROBOT_ITSELF else x


def friction_text(friction: tuple[float, float]) -> str:
    """An extra friction (Coulomb [N m], viscous [N m s/rad]) as a level and a row hold it:
    ``C,V`` with each number's ``repr`` (``1.0,0.5``)."""
    return f"{float(friction[0])!r},{float(friction[1])!r}"


def friction_level(x: Any, where: str = "vary.extra_friction") -> tuple[float, float]:
    """An extra friction given as ``"C,V"`` (Coulomb [N m], viscous [N m s/rad]) or one
    Coulomb number [N m] (viscous 0), checked as the run checks it; ``where`` names the
    key in the error."""
    values: Any = x
    if isinstance(x, str):
        try:
            values = tuple(float(part) for part in x.split(","))
        except ValueError:
            raise CampaignError(f"{where}: expected 'C,V' (Coulomb [N m], viscous "
                                f"[N m s/rad]) or a Coulomb number, got {x!r}", field=where,
                                value=x) from None
    try:
        return Imperfections(extra_friction=values).extra_friction
    except SettingsError as exc:
        raise CampaignError(f"{where}: {exc}", field=where, value=x) from None


def _estimator_level(x: Any) -> str:
    """A level of ``velocity_estimator``: one of the sensing's estimators."""
    from sfc_pin.simulation.sensing import velocity_estimator_names

    names = velocity_estimator_names()
    if x not in names:
        raise CampaignError(f"vary.velocity_estimator: expected one of {', '.join(names)}, "
                            f"got {x!r}", field="vary.velocity_estimator", value=x)
    return str(x)


def _conditions(table: Mapping[str, Any], prefix: str, base: Imperfections,
                dt: float) -> Imperfections:
    """``base`` with the condition keys (:data:`CONDITION_KEYS`) ``table`` gives, each
    checked as the run checks it (the jitter below ``dt`` [s]); ``prefix`` names the table
    in the errors (``""`` or ``"robots.NAME."``)."""
    changes: dict[str, Any] = {}
    for key in CONDITION_KEYS:
        if key not in table:
            continue
        value = table[key]
        if key == "extra_friction":
            value = friction_level(value, prefix + key)
        elif key == "payload_frame" and (not isinstance(value, str) or not value):
            raise CampaignError(f"{prefix}{key}: expected a frame name, got {value!r}",
                                field=prefix + key, value=value)
        elif key == "payload_com" and isinstance(value, list):
            value = tuple(value)
        changes[key] = value
    try:
        conditions = replace(base, **changes)
        check_jitter(conditions.jitter, dt)
    except SettingsError as exc:
        where = prefix + (exc.field or "")
        raise CampaignError(f"{where}: {exc}", field=where, value=exc.value) from None
    return conditions


def _check_jitter_factor(factors: tuple[Factor, ...], dt: float) -> None:
    """Refuse a ``jitter`` factor that reaches the sample period ``dt`` [s]."""
    jitter = next((f for f in factors if f.name == "jitter"), None)
    if jitter is None:
        return
    largest = jitter.high if jitter.kind == "range" else max(
        float(x) for x in jitter.levels if x is not None)
    try:
        check_jitter(float(largest or 0.0), dt)
    except SettingsError as exc:
        raise CampaignError(f"vary.jitter: {exc}", field="vary.jitter",
                            value=largest) from None


def _check_value(name: str, x: Any) -> float | int | str | None:
    where = f"vary.{name}"
    if name == "model":
        return _model_level(x)
    if name == "extra_friction":
        return friction_text(friction_level(x))
    if name == "velocity_estimator":
        return _estimator_level(x)
    if name in _TEXT_LEVELS:
        return _schedule_level(x)
    if name == "encoder" and x in ("ideal", "none"):
        return None
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise CampaignError(f"{where}: expected numbers ({FACTORS[name]}), got {x!r}",
                            field=where, value=x)
    if name in _INTEGER_LEVELS and not (isinstance(x, int) or float(x).is_integer()):
        raise CampaignError(f"{where}: expected integers ({FACTORS[name]}), got {x!r}",
                            field=where, value=x)
    low, inclusive = _LOWER[name]
    if x < low or (x == low and not inclusive) or not x < _UPPER.get(name, math.inf):
        raise CampaignError(f"{where}: {x!r} out of range; expected {FACTORS[name]}",
                            field=where, value=x)
    return int(x) if name in _INTEGER_LEVELS else float(x)


def _levels(name: str, values: Any) -> Factor:
    where = f"vary.{name}"
    if not isinstance(values, list) or not values:
        raise CampaignError(f"{where}: expected a non-empty list of levels, got {values!r}",
                            field=where, value=values)
    levels = tuple(_check_value(name, x) for x in values)
    if len(set(levels)) != len(levels):
        raise CampaignError(f"{where}: levels repeat in {values!r}", field=where,
                            value=values)
    return Factor(name, "levels", levels=levels)


def _range(name: str, bounds: list[Any]) -> Factor:
    where = f"vary.{name}"
    if name in _INTEGER_LEVELS + _TEXT_LEVELS:
        raise CampaignError(f"{where}: expected levels, not a range ({FACTORS[name]})",
                            field=where, value=bounds)
    low, high = (_check_value(name, x) for x in bounds)
    assert isinstance(low, (int, float)) and isinstance(high, (int, float))
    if low > high:
        raise CampaignError(f"{where}: low > high in {bounds!r}", field=where, value=bounds)
    if low == high:
        raise CampaignError(f"{where}: empty range {bounds!r}; give one number for a fixed "
                            "value", field=where, value=bounds)
    return Factor(name, "range", low=float(low), high=float(high))
