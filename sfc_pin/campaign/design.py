"""The paired design: sample i's factors from (seed, robot, i) only (docs/campaigns.md)."""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from sfc_pin.campaign.spec import FACTORS, CampaignSpec, Factor, friction_text
from sfc_pin.simulation.payload_schedule import format_schedule
from sfc_pin.simulation.sensing import DEFAULT_VELOCITY_ESTIMATOR

__all__ = ["SampleFactors", "sample_factors"]


@dataclass(frozen=True)
class SampleFactors:
    """One sample's factors in :class:`~sfc_pin.campaign.row.CampaignRow`'s units (None: ideal
    sensing, no events, the robot's model), start error ``signs`` (+1 or -1), seeds, ``varied``."""

    payload: float
    mass_scale: float
    friction_scale: float
    initial_error: float
    signs: tuple[float, ...]
    encoder: int | None
    delay: int
    payload_schedule: str | None = None
    model: str | None = None
    extra_friction: str = "0.0,0.0"
    jitter: float = 0.0
    drop_rate: float = 0.0
    velocity_estimator: str | None = None
    actuator_seed: int = 0
    varied: tuple[tuple[str, float | int | str | None], ...] = ()

    def values(self) -> dict[str, float | int | str | None]:
        """The factor values by name (the result columns), signs left out."""
        return {**{name: getattr(self, name) for name in FACTORS}, **dict(self.varied)}

    def start_offset(self) -> np.ndarray:
        """The starting error added to the trajectory's start [rad] or [m], shape (nv,)."""
        return self.initial_error * np.array(self.signs)


def _stream(seed: int, robot: str, sample: int, what: str) -> np.random.Generator:
    """The stream of ``what`` (strings keyed by CRC-32: the same in every process)."""
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(
        zlib.crc32(robot.encode("utf-8")), sample, zlib.crc32(what.encode("utf-8")))))


def _draw(factor: Factor, rng: np.random.Generator) -> float | int | str | None:
    if factor.kind == "range":
        assert factor.low is not None and factor.high is not None
        return float(rng.uniform(factor.low, factor.high))
    if factor.kind == "fixed":
        return factor.levels[0]
    return factor.levels[int(rng.integers(len(factor.levels)))]


def sample_factors(spec: CampaignSpec, robot: str, sample: int, nv: int) -> SampleFactors:
    """The factors of sample ``sample`` (0-based) of ``robot`` (campaign name), of ``nv`` joints."""
    entry = next(e for e in spec.robots if e.name == robot)
    imp = entry.imperfections  # a factor not varied holds the value of the robot's run
    own = ("payload", "mass_scale", "friction_scale", "encoder", "delay", "jitter",
           "drop_rate", "velocity_estimator")
    nominal = {**{name: getattr(imp, name) for name in own}, "payload_schedule":
               format_schedule(imp.payload_schedule) if imp.payload_schedule else None,
               "initial_error": max((abs(x) for x in entry.run["initial_error"]), default=0.0),
               "model": None, "extra_friction": friction_text(imp.extra_friction)}
    values: dict[str, Any] = {name: nominal.get(name) if (factor := spec.factor(name)) is None else
                              _draw(factor, _stream(spec.seed, robot, sample, name))
                              for name in (*FACTORS, *spec.varied_fields)}
    signs = _stream(spec.seed, robot, sample, "initial_error_sign").choice((-1.0, 1.0), nv)
    estimator = None if values["encoder"] is None else \
        values["velocity_estimator"] or DEFAULT_VELOCITY_ESTIMATOR
    seed = int(_stream(spec.seed, robot, sample, "actuator_seed").integers(2**31))
    return SampleFactors(**{**{n: values[n] for n in FACTORS}, "velocity_estimator": estimator},
                         signs=tuple(signs.tolist()), actuator_seed=seed,
                         varied=tuple((n, values[n]) for n in spec.varied_fields))
