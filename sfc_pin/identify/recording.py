"""Measured joint motion and torques: a recording, and reading one from a file."""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import RobotFileNotFoundError, SettingsError
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import _read_table

__all__ = ["SAMPLING_TOLERANCE", "Recording", "read_log"]

SAMPLING_TOLERANCE = 1e-6  #: Largest relative spread of a recording's sample period.


@dataclass(frozen=True)
class Recording:
    """Joint positions and torques at a constant sample period: ``t`` (T,), the others (T, nv)."""

    t: np.ndarray  # sample times [s], evenly spaced
    positions: np.ndarray  # joint positions [rad] or [m]
    torques: np.ndarray  # joint torques [N m] or [N]
    velocities: np.ndarray | None  # joint velocities [rad/s] or [m/s], or None
    joint_names: tuple[str, ...]  # the joints, in column order
    held: bool = True  # each torque held over its sample period (commanded), not sampled

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float).reshape(-1)
        names = tuple(str(n) for n in self.joint_names)
        shape = (t.size, len(names))
        arrays = {name: getattr(self, name) for name in ("positions", "torques", "velocities")
                  if getattr(self, name) is not None}
        for name, value in arrays.items():
            arr = np.array(value, dtype=float)
            if arr.shape != shape:
                raise SettingsError(f"recording {name}: expected shape {shape}, got "
                                    f"{arr.shape}", field=name, value=arr.shape)
            bad = np.argwhere(~np.isfinite(arr))
            if bad.size:
                k, i = (int(x) for x in bad[0])
                raise SettingsError(f"recording {name}: sample {k}, joint {names[i]!r}: "
                                    f"non-finite value {arr[k, i]}", field=name)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        if t.size < 3 or not np.all(np.isfinite(t)):
            raise SettingsError(f"recording t: expected at least 3 finite times, got {t.size}",
                                field="t")
        step = np.diff(t)
        if np.any(step <= 0) or np.ptp(step) > SAMPLING_TOLERANCE * np.mean(step) + 1e-12:
            raise SettingsError("recording t: expected evenly spaced, increasing times (periods "
                                f"from {step.min():.6g} to {step.max():.6g} s)", field="t")
        t.flags.writeable = False
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "joint_names", names)

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    def split(self, share: float) -> tuple[Recording, Recording]:
        """The first ``share`` of the samples and the rest."""
        k = round(share * self.t.size)
        head, tail = (Recording(self.t[sl], self.positions[sl], self.torques[sl],
                                None if self.velocities is None else self.velocities[sl],
                                self.joint_names, self.held)
                      for sl in (slice(0, k), slice(k, None)))
        return head, tail


def read_log(path: str | os.PathLike[str], robot: Robot, *, held: bool = True) -> Recording:
    """The recording in ``path``, ``robot``'s joint order: ``track --npz``'s NPZ or a CSV of ``t``,
    ``q_<joint>`` (or ``positions_<joint>``), ``tau_<joint>``, optional ``v_<joint>``; ``held``:
    torques held over each sample, else sampled. RobotFileNotFoundError, or SettingsError."""
    text = os.fspath(path)
    if not os.path.exists(text):
        raise RobotFileNotFoundError(text, "log file")
    if not os.path.isfile(text):
        raise SettingsError(f"log file {text}: not a regular file", field="log", value=text)
    if text.lower().endswith(".npz"):
        return _read_npz(text, robot, held)
    try:
        header, data = _read_table(text, "log file")
    except ValueError as exc:
        raise SettingsError(str(exc), field="log", value=text) from None
    if "t" not in header:
        raise SettingsError(f"{text}: no column t; a log's header names t, q_<joint>, "
                          "tau_<joint>", field="log", value=text)
    columns = {prefixes[0]: [next((header.index(p + j) for p in prefixes if p + j in header), -1)
                             for j in robot.joint_names]
               for prefixes in (("q_", "positions_"), ("tau_",), ("v_",))}
    for prefix in ("q_", "tau_"):
        if -1 in columns[prefix]:
            joint = robot.joint_names[columns[prefix].index(-1)]
            raise SettingsError(f"{text}: no column {prefix}{joint}; a log's header names "
                              "t, q_<joint>, tau_<joint> (v_<joint> optional) for the joints "
                              f"{', '.join(robot.joint_names)}", field="log", value=text)
    v = None if -1 in columns["v_"] else data[:, columns["v_"]]
    return Recording(data[:, header.index("t")], data[:, columns["q_"]],
                     data[:, columns["tau_"]], v, robot.joint_names, held)


def _read_npz(path: str, robot: Robot, held: bool) -> Recording:
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: np.asarray(npz[k]) for k in ("t", "positions", "v", "tau",
                                                      "joint_names") if k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise SettingsError(f"{path}: not a readable NPZ file: {exc}", field="log",
                          value=path) from None
    missing = [k for k in ("t", "positions", "tau", "joint_names") if k not in arrays]
    if missing:
        raise SettingsError(f"{path}: no {', '.join(missing)} in the NPZ; expected what "
                          "`track --npz` writes", field="log", value=path)
    names = [str(n) for n in np.atleast_1d(arrays["joint_names"])]
    unknown = [j for j in robot.joint_names if j not in names]
    if unknown:
        raise SettingsError(f"{path}: records joints {', '.join(names)}; the robot's "
                          f"{', '.join(unknown)} are not among them", field="log", value=path)
    order = [names.index(j) for j in robot.joint_names]

    def columns(key: str) -> npt.NDArray[np.float64]:
        arr = np.asarray(arrays[key], dtype=float)
        if arr.ndim != 2 or arr.shape[1] != len(names):
            raise SettingsError(f"{path}: {key} has shape {arr.shape}, expected (T, "
                              f"{len(names)})", field="log", value=path)
        return arr[:, order]

    return Recording(arrays["t"], columns("positions"), columns("tau"),
                     columns("v") if "v" in arrays else None, robot.joint_names, held)
