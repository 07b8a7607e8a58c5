"""How much memory a run needs (it records every sample), checked before any allocation."""

from __future__ import annotations

import contextlib

from sfc_pin.errors import SettingsError

__all__ = ["BYTES_PER_VALUE", "MAX_SAMPLES", "MAX_STEPS", "MAX_SUBSTEPS", "available_memory",
           "check_run_size", "check_steps"]

MAX_SAMPLES = 20_000_000  #: Most control samples of a run (5.5 h at the default 1 ms period).
#: Most plant integration steps per control sample, and of one run (samples x substeps).
MAX_SUBSTEPS, MAX_STEPS = 10_000, 200_000_000
BYTES_PER_VALUE = 8  #: Size of one recorded value [bytes] (float64).
# Values held per sample: time, 3 nq configurations (recorded, desired, metrics' copy) and
# about 24 nv per joint (recorded, desired, torques, a step-sine trajectory's temporaries).
_PER_CONFIG, _PER_JOINT = 3, 24


def check_steps(samples: float, substeps: int) -> None:
    """SettingsError for ``substeps`` above MAX_SUBSTEPS, or ``samples`` x it above MAX_STEPS."""
    if substeps > MAX_SUBSTEPS:
        raise SettingsError(f"substeps: at most {MAX_SUBSTEPS:,}, got {substeps:,}",
                            field="substeps", value=substeps)
    steps = samples * substeps
    if samples <= MAX_SAMPLES and not steps <= MAX_STEPS:
        raise SettingsError(f"substeps: {samples:,.0f} samples x {substeps:,} substeps = "
                            f"{steps:,.0f} integration steps per run; at most "
                            f"{MAX_STEPS:,} are allowed", field="substeps", value=substeps)


def available_memory() -> int | None:
    """Memory available without swapping [bytes] (Linux ``MemAvailable``); None if unknown."""
    with contextlib.suppress(OSError, ValueError, IndexError), open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    return None


def _size(n: float) -> str:
    """``n`` bytes in binary units, e.g. '7.28 TiB'."""
    if n < 1024:
        return f"{int(n)} B"
    for unit in ("KiB", "MiB", "GiB", "TiB"):
        n /= 1024
        if n < 1024:
            return f"{n:.3g} {unit}"
    return f"{n / 1024:.3g} PiB"


def check_run_size(samples: int, nq: int, nv: int, *, available: int | None = None,
                   duration: float | None = None, dt: float | None = None) -> int:
    """Estimated peak memory [bytes] of ``samples`` samples ``nq``, ``nv`` wide; SettingsError above
    MAX_SAMPLES or ``available`` bytes (``available_memory()``), naming ``duration``, ``dt`` [s]."""
    need = BYTES_PER_VALUE * samples * (1 + _PER_CONFIG * nq + _PER_JOINT * nv)
    what = (f"a run of {duration:g} s at dt = {dt:g} s" if duration is not None and
            dt is not None else "a run")
    if samples > MAX_SAMPLES:
        raise SettingsError(f"{what} has {samples:.4g} samples and would need about "
                            f"{_size(need)}; at most {MAX_SAMPLES:,} samples are allowed "
                            "(shorten the run or raise dt)", field="samples", value=samples)
    free = available_memory() if available is None else available
    if free is not None and need > free:
        raise SettingsError(f"{what} ({samples:,} samples) would need about {_size(need)}, "
                            f"but only {_size(free)} of memory is available (shorten the run "
                            "or raise dt)", field="samples", value=samples)
    return need
