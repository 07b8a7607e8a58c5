"""From a recording to fitting samples: filtering, differentiation, decimation."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.ndimage
import scipy.signal

from sfc_pin.errors import SettingsError
from sfc_pin.identify.fit import STICTION_SPEED
from sfc_pin.identify.recording import Recording
from sfc_pin.values import number

__all__ = ["STICK_REACH", "ProcessingSettings", "Samples", "process"]

STICK_REACH = 2.0  #: Time around a slow sample its joint's rows are left out [cut-off periods].


@dataclass(frozen=True)
class ProcessingSettings:
    """How a recording becomes fitting samples."""

    cutoff_hz: float = 10.0  # cut-off of the positions' low-pass [Hz] (none at or above Nyquist)
    order: int = 4  # of the Butterworth filter (run twice: twice the roll-off)
    rate_hz: float = 200.0  # sample rate after decimation [Hz]
    edge_s: float | None = None  # time dropped at each end [s]; None: 5 periods of the cut-off
    filter_torques: bool | None = None  # low-pass torques, Coulomb column too; None: when held

    def __post_init__(self) -> None:
        for name in ("cutoff_hz", "rate_hz"):
            number(name, getattr(self, name), low=0, above=True, unit="[Hz]")
        if isinstance(self.order, bool) or not isinstance(self.order, int) or \
                not 1 <= self.order <= 8:
            raise SettingsError(f"order: expected an integer from 1 to 8, got {self.order!r}",
                                field="order", value=self.order)
        if self.edge_s is not None:
            number("edge_s", self.edge_s, low=0, unit="[s]")

    @property
    def edge(self) -> float:
        """Time dropped at each end [s]."""
        return 5.0 / self.cutoff_hz if self.edge_s is None else self.edge_s


@dataclass(frozen=True)
class Samples:
    """States and torques at the fitting instants: ``t`` of shape (K,), the others (K, nv)."""

    t: np.ndarray  # times [s]
    q: np.ndarray  # joint positions [rad] or [m]
    v: np.ndarray  # joint velocities [rad/s] or [m/s]
    a: np.ndarray  # joint accelerations [rad/s^2] or [m/s^2]
    tau: np.ndarray  # measured torques [N m] or [N] (filtered when the settings say)
    tau_raw: np.ndarray  # the measured torques as recorded [N m] or [N]
    coulomb: np.ndarray  # the Coulomb column sign(v), filtered as the torques are
    sliding: np.ndarray  # speed >= STICTION_SPEED within STICK_REACH cut-off periods each side


def _midpoints(x: np.ndarray) -> np.ndarray:
    """Values half a sample after each sample, by the centred cubic through four samples
    (the last two samples repeat their neighbours' slope; they fall in the dropped end)."""
    padded = np.concatenate([x[:1], x, x[-1:], x[-1:]], axis=0)
    return (-padded[:-3] + 9.0 * padded[1:-2] + 9.0 * padded[2:-1] - padded[3:]) / 16.0


def process(recording: Recording, settings: ProcessingSettings | None = None) -> Samples:
    """``recording``'s fitting samples (docs/identify.md#processing); SettingsError if too short."""
    s = settings or ProcessingSettings()
    dt = recording.dt
    fs = 1.0 / dt
    window = 2 * max(3, round(0.005 * fs)) + 1  # about 10 ms, at least 7 samples
    edge = max(math.ceil(s.edge / dt), window)
    if recording.t.size <= 2 * edge + window:
        raise SettingsError(f"recording: {recording.t.size} samples over "
                         f"{recording.t[-1] - recording.t[0]:.3g} s; at least "
                         f"{2 * s.edge:.3g} s more than the filter's ends are needed",
                         field="t", value=recording.t.size)

    def low_pass(x: np.ndarray) -> np.ndarray:
        if s.cutoff_hz >= 0.5 * fs:
            return x.copy()
        sos = scipy.signal.butter(s.order, s.cutoff_hz, fs=fs, output="sos")
        return np.asarray(scipy.signal.sosfiltfilt(sos, x, axis=0))

    def derivative(x: np.ndarray) -> np.ndarray:
        return np.asarray(scipy.signal.savgol_filter(x, window, 4, deriv=1, delta=dt, axis=0))

    q = low_pass(recording.positions)
    v = derivative(q) if recording.velocities is None else low_pass(recording.velocities)
    a = derivative(v)
    t = recording.t
    if recording.held:
        q, v, a = _midpoints(q), _midpoints(v), _midpoints(a)
        t = t + 0.5 * dt
    step = max(1, round(fs / s.rate_hz))
    keep = slice(edge, recording.t.size - edge, step)
    filtered = recording.held if s.filter_torques is None else s.filter_torques
    smooth = low_pass if filtered else np.array
    tau, coulomb = smooth(recording.torques), smooth(np.sign(v))
    reach = math.ceil(STICK_REACH / (s.cutoff_hz * dt))
    slow = (np.abs(v) < STICTION_SPEED).astype(float)
    spread = scipy.ndimage.maximum_filter1d(slow, 2 * reach + 1, axis=0) > 0
    return Samples(t=t[keep].copy(), q=q[keep].copy(), v=v[keep].copy(), a=a[keep].copy(),
                   tau=tau[keep].copy(), tau_raw=np.array(recording.torques[keep]),
                   coulomb=coulomb[keep].copy(), sliding=~spread[keep])
