"""The record of a closed-loop run, its tracking metrics and its export (NPZ, CSV, JSON)."""

from __future__ import annotations

import csv
import functools
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any

import numpy as np

from sfc_pin import outputs
from sfc_pin.errors import SettingsError

__all__ = ["SimulationResult", "TrackingMetrics"]


@dataclass(frozen=True)
class SimulationResult:
    """A closed-loop run: row k holds the state at ``t[k]`` and the torque held over
    ``[t[k], t[k] + dt)``; read-only arrays: ``t`` (T,), configurations (T, nq), others (T, nv)."""

    t: np.ndarray  # sample times [s]
    q: np.ndarray  # true configurations
    positions: np.ndarray  # true joint positions [rad] or [m]
    v: np.ndarray  # true joint velocities [rad/s] or [m/s]
    q_d: np.ndarray  # desired joint positions [rad] or [m]
    q_d_config: np.ndarray  # desired configurations
    v_d: np.ndarray  # desired joint velocities [rad/s] or [m/s]
    error: np.ndarray  # q_d - q (through ``pin.difference``) [rad] or [m]
    tau_cmd: np.ndarray  # torques asked for [N m] or [N]
    tau: np.ndarray  # torques applied, after saturation [N m] or [N]
    joint_names: tuple[str, ...]  # in column order
    units: tuple[str, ...]  # each joint's position unit, "rad" or "m"
    torque_limit: np.ndarray  # (nv,) effort limits (inf where none) [N m] or [N]
    dt: float  # control period [s]
    controller: str  # the law's name
    robot: str  # the robot's name
    plant: str = "native"  # the plant's name ("native", "mujoco")
    completed: bool = True  # False: the run stopped early (a stop condition or divergence)
    joint_range: np.ndarray | None = None  # (nv,) position ranges [rad] or [m] (NaN: unknown)
    plant_stats: Mapping[str, int] = field(default_factory=dict)  # the plant's counters, read-only

    _ARRAYS = ("t", "q", "positions", "v", "q_d", "q_d_config", "v_d", "error", "tau_cmd",
               "tau", "torque_limit", "joint_range")

    def __post_init__(self) -> None:
        if self.joint_range is None:
            object.__setattr__(self, "joint_range", np.full(len(self.joint_names), np.nan))
        for name in self._ARRAYS:
            arr = np.array(getattr(self, name), dtype=float)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        samples, nv = self.positions.shape if self.positions.ndim == 2 else (-1, -1)
        shapes = dict.fromkeys(("v", "q_d", "v_d", "error", "tau_cmd", "tau"), (samples, nv))
        for name, shape in (shapes | {"t": (samples,)}).items():
            if getattr(self, name).shape != shape:
                raise SettingsError(f"{name}: expected shape {shape}, got "
                                    f"{getattr(self, name).shape}", field=name)
        if self.q.shape[0] != samples or self.q_d_config.shape != self.q.shape:
            raise SettingsError(f"q, q_d_config: expected ({samples}, nq) each, got "
                                f"{self.q.shape} and {self.q_d_config.shape}", field="q")
        if len(self.joint_names) != nv or len(self.units) != nv or \
                self.torque_limit.shape != (nv,) or np.asarray(self.joint_range).shape != (nv,):
            raise SettingsError(f"joint_names, units, torque_limit, joint_range: expected {nv} "
                                "each", field="joint_names")
        for name in ("joint_names", "units"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "plant_stats", MappingProxyType(dict(self.plant_stats)))

    def __reduce__(self) -> tuple[Any, tuple[()]]:
        """Pickled as its fields (``plant_stats`` a dict), rebuilt by the constructor: for pools."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values["plant_stats"] = dict(self.plant_stats)
        return functools.partial(type(self), **values), ()

    @property
    def error_rate(self) -> np.ndarray:
        """Velocity error v_d - v [rad/s] or [m/s], shape (T, nv)."""
        return self.v_d - self.v

    def metrics(self, transient: float | None = None) -> TrackingMetrics:
        """Per-joint metrics over ``t >= transient`` [s] (default: the second half)."""
        t = self.t
        start = 0.5 * (t[0] + t[-1]) if transient is None else float(transient)
        window = t >= start if np.any(t >= start) else np.ones_like(t, dtype=bool)
        e = self.error[window]
        rms = np.sqrt(np.mean(e**2, axis=0))
        span = np.asarray(self.joint_range)
        with np.errstate(divide="ignore", invalid="ignore"):
            relative = np.where(span > 0, rms / span, np.nan)
        over = np.abs(self.tau_cmd) > self.torque_limit
        before = np.abs(self.error[~window])
        excess = np.maximum(before.max(axis=0) - before[0], 0.0) if before.size else \
            np.zeros(self.error.shape[1])
        return TrackingMetrics(
            transient=start, rms_error=rms, max_error=np.abs(e).max(axis=0),
            relative_rms_error=relative, peak_torque=np.abs(self.tau).max(axis=0),
            torque_limit=self.torque_limit, saturated_fraction=np.mean(over, axis=0),
            saturated_any=float(np.mean(np.any(over, axis=1))) if over.size else 0.0,
            transient_excess=excess)

    def save_npz(self, path: str | os.PathLike[str],
                 extra: Mapping[str, np.ndarray] | None = None) -> None:
        """All arrays and names, and the ``extra`` arrays, in a ``.npz`` file written atomically."""
        arrays: dict[str, Any] = {name: getattr(self, name) for name in self._ARRAYS}
        arrays |= dict(extra or {}) | dict(
            joint_names=np.array(self.joint_names), units=np.array(self.units), dt=self.dt,
            controller=self.controller, robot=self.robot, plant=self.plant,
            completed=self.completed)
        with outputs.atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, **arrays)

    def save_csv(self, path: str | os.PathLike[str]) -> None:
        """One row per sample: t, then per joint q, q_d, error, v, v_d, tau_cmd, tau."""
        cols = ("positions", "q_d", "error", "v", "v_d", "tau_cmd", "tau")
        header = ["t"] + [f"{c}_{j}" for j in self.joint_names for c in cols]
        stacked = np.column_stack([self.t] + [getattr(self, c)[:, i] for i in
                                              range(len(self.joint_names)) for c in cols])
        with outputs.atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
            csv.writer(f).writerows([header, *stacked.tolist()])


@dataclass(frozen=True)
class TrackingMetrics:
    """Tracking quality per joint from ``transient`` [s]."""

    transient: float
    rms_error: np.ndarray  # of the position error [rad] or [m]
    max_error: np.ndarray  # of |position error| [rad] or [m]
    relative_rms_error: np.ndarray  # over the joint's range [1] (NaN, never inf, where unknown)
    peak_torque: np.ndarray  # over the run [N m] or [N]
    torque_limit: np.ndarray  # inf where none [N m] or [N]
    saturated_fraction: np.ndarray  # share of the samples asking more than the limit
    saturated_any: float = 0.0  # share of the samples asking more on any joint
    #: The largest |error| before ``transient`` beyond the first sample's [rad] or [m] (None:
    #: not measured).
    transient_excess: np.ndarray | None = None

    def to_dict(self, degrees: np.ndarray | None = None) -> dict[str, Any]:
        """Plain lists (None where not finite); errors in degrees where ``degrees`` (``*_deg``)."""
        def listed(x: np.ndarray) -> list[float | None]:
            return [float(v) if np.isfinite(v) else None for v in x]

        scale = 1.0 if degrees is None else np.where(degrees, 180.0 / np.pi, 1.0)
        unit = "" if degrees is None else "_deg"
        arrays = {f"rms_error{unit}": self.rms_error * scale,
                  f"max_error{unit}": self.max_error * scale,
                  "relative_rms_error": self.relative_rms_error, "peak_torque": self.peak_torque,
                  "torque_limit": self.torque_limit, "saturated_fraction": self.saturated_fraction}
        if self.transient_excess is not None:
            arrays[f"transient_excess{unit}"] = self.transient_excess * scale
        return {**{key: listed(x) for key, x in arrays.items()},
                "saturated_any": float(self.saturated_any), "transient_s": self.transient}

