"""The paired design: the factor values of sample i from (seed, robot, i) only.

Each factor has its own random stream, seeded by the campaign seed, the robot's name, the
sample number and the factor's name; nothing else (not the controller, the engine, the
order in which runs complete, or which other factors vary) enters. So every controller of a
sample meets the same perturbed plant (common random numbers) and comparisons are paired.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from sfc_pin.campaign.spec import NOMINAL, CampaignSpec, Factor, friction_text
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.sensing import DEFAULT_VELOCITY_ESTIMATOR

__all__ = ["SampleFactors", "sample_factors"]


@dataclass(frozen=True)
class SampleFactors:
    """The perturbation of one sample.

    Attributes:
        payload: The payload's mass at the payload frame [kg] (the factor's, or the
            robot's ``payload`` key).
        mass_scale: Factor on every body's mass and rotational inertia.
        friction_scale: Factor on every friction coefficient.
        initial_error: Size of the starting error [rad] or [m], on every joint.
        signs: Sign of the starting error per joint (+1 or -1), shape (nv,).
        encoder: Encoder counts per revolution; None for ideal sensing.
        delay: Measurement delay [samples].
        payload_schedule: Payload events ``T:KG[,T:KG...]`` at the tip frame; None for none.
        model: The controllers' model (a robot name or an absolute URDF path) when the
            campaign varies it; None for the robot's own (its entry's ``model``, or itself).
        extra_friction: Friction the model does not know on every joint, ``C,V`` (Coulomb
            [N m], viscous [N m s/rad]; :func:`~sfc_pin.campaign.spec.friction_text`).
        jitter: Largest delay of a sample's torque [s].
        drop_rate: Probability that a sample's torque is missed.
        velocity_estimator: The encoder's velocity estimator; None for ideal sensing.
        actuator_seed: Seed of the jitter's and the drops' draws (an integer >= 0), from
            (seed, robot, sample) like the factors: every controller of a sample misses the
            same samples.
    """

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

    def values(self) -> dict[str, float | int | str | None]:
        """The factor values by name (the result columns), signs left out."""
        return {"payload": self.payload, "mass_scale": self.mass_scale,
                "friction_scale": self.friction_scale, "initial_error": self.initial_error,
                "encoder": self.encoder, "delay": self.delay,
                "payload_schedule": self.payload_schedule, "model": self.model,
                "extra_friction": self.extra_friction, "jitter": self.jitter,
                "drop_rate": self.drop_rate, "velocity_estimator": self.velocity_estimator}

    def start_offset(self) -> np.ndarray:
        """The starting error added to the trajectory's start [rad] or [m], shape (nv,)."""
        return self.initial_error * np.array(self.signs)


def _key(text: str) -> int:
    """A stable 32-bit key of a string (the same in every process and on every machine)."""
    return zlib.crc32(text.encode("utf-8"))


def _stream(seed: int, robot: str, sample: int, what: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(
        entropy=seed, spawn_key=(_key(robot), sample, _key(what))))


def _draw(factor: Factor | None, rng: np.random.Generator) -> float | int | str | None:
    if factor is None:
        return None
    if factor.kind == "range":
        assert factor.low is not None and factor.high is not None
        return float(rng.uniform(factor.low, factor.high))
    if factor.kind == "fixed":
        return factor.levels[0]
    return factor.levels[int(rng.integers(len(factor.levels)))]


def sample_factors(spec: CampaignSpec, robot: str, sample: int, nv: int) -> SampleFactors:
    """The factors of sample ``sample`` (0-based) of robot ``robot`` (its campaign name),
    for a robot of ``nv`` joints."""
    values: dict[str, float | int | str | None] = {}
    for name, nominal in NOMINAL.items():
        factor = spec.factor(name)
        values[name] = nominal if factor is None else _draw(
            factor, _stream(spec.seed, robot, sample, name))
    signs = _stream(spec.seed, robot, sample, "initial_error_sign").choice((-1.0, 1.0), nv)
    encoder = values["encoder"]
    schedule = values["payload_schedule"]
    entry = next((e for e in spec.robots if e.name == robot), None)
    keys = Imperfections() if entry is None else entry.conditions  # what is not varied
    friction = values["extra_friction"]
    jitter, drop_rate = values["jitter"], values["drop_rate"]
    estimator = values["velocity_estimator"]
    actuator_seed = int(_stream(spec.seed, robot, sample, "actuator_seed").integers(2**31))
    payload = values["payload"]
    return SampleFactors(payload=keys.payload if payload is None else float(payload),
                         mass_scale=float(values["mass_scale"] or 0.0),
                         friction_scale=float(values["friction_scale"] or 0.0),
                         initial_error=float(values["initial_error"] or 0.0),
                         signs=tuple(float(s) for s in signs),
                         encoder=None if encoder is None else int(encoder),
                         delay=int(values["delay"] or 0),
                         payload_schedule=None if schedule is None else str(schedule),
                         model=None if values["model"] is None else str(values["model"]),
                         extra_friction=friction_text(keys.extra_friction) if friction is None
                         else str(friction),
                         jitter=keys.jitter if jitter is None else float(jitter),
                         drop_rate=keys.drop_rate if drop_rate is None else float(drop_rate),
                         velocity_estimator=None if encoder is None else
                         str(estimator or DEFAULT_VELOCITY_ESTIMATOR),
                         actuator_seed=actuator_seed)
