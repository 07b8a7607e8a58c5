"""Recordings of a truth robot: in closed loop or by inverse dynamics (docs/identify.md#data)."""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sfc_pin.identify.excitation import FourierExcitation, write_excitation_csv
from sfc_pin.identify.recording import Recording
from sfc_pin.identify.regressor import nominal_parameters
from sfc_pin.identify.urdf import write_urdf
from sfc_pin.model.robot import Robot
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.sensing import EncoderSensor
from sfc_pin.simulation.simulator import Progress
from sfc_pin.values import number

__all__ = ["Measurement", "record_truth"]


@dataclass(frozen=True)
class Measurement:
    """How data are taken on a truth."""

    imperfections: Imperfections = field(default_factory=Imperfections)  # encoder, friction...
    torque_noise: float = 0.0  # std of the measured torques' white noise [N m], >= 0
    controller: str = "ctc"  # the law tracking the excitation (a ``track --controller`` name)
    dt: float = 1e-3  # sample period [s]
    exact: bool = False  # record the truth's inverse dynamics along it, not a closed loop

    def __post_init__(self) -> None:
        number("torque_noise", self.torque_noise, low=0, unit="[N m]")
        number("dt", self.dt, low=0, above=True, unit="[s]")


def record_truth(truth: Robot, nominal: Robot, excitation: FourierExcitation,
                 duration: float, measurement: Measurement, *, seed: int = 0,
                 progress: Progress | None = None) -> Recording:
    """A recording of ``truth`` following ``excitation`` for ``duration`` [s], in closed loop on the
    ``nominal`` model or exact; encoder positions (no velocities) if one; ``seed``: noise [N m]."""
    imp = measurement.imperfections
    if measurement.exact:
        t = np.arange(0.0, duration + measurement.dt / 2, measurement.dt)
        motion = excitation(t)
        data = truth.model.createData()
        config = truth.configuration(motion.q)
        tau = np.array([pin.rnea(truth.model, data, config[k], motion.v[k], motion.a[k])
                        for k in range(t.size)]) + imp.friction(truth).torque(motion.v)
        positions = motion.q
        velocities: np.ndarray | None = np.array(motion.v)
    else:
        from sfc_pin.runs.execute import execute
        from sfc_pin.runs.spec import RobotSpec, RunSpec
        with tempfile.TemporaryDirectory(prefix="sfc-pin-identify.") as folder:
            path = os.path.join(folder, "excitation.csv")
            write_excitation_csv(excitation, nominal, duration, path)
            model = os.path.join(folder, "nominal.urdf")  # its locked joints fixed
            write_urdf(nominal, nominal_parameters(nominal), model)
            spec = RunSpec(robot=RobotSpec(truth.source, ()), model=model,
                           controller=measurement.controller,  # type: ignore[arg-type]
                           trajectory=path, imperfections=imp, duration=duration,
                           dt=measurement.dt, tolerance=math.pi)
            result = execute(spec, progress=progress).result
        t, positions, tau = result.t, np.array(result.positions), np.array(result.tau)
        velocities = np.array(result.v)
    if imp.encoder is not None:
        positions = EncoderSensor(imp.encoder, measurement.dt).quantise(positions)
        velocities = None
    tau = tau + measurement.torque_noise * np.random.default_rng(seed).standard_normal(tau.shape)
    return Recording(t, positions, tau, velocities, truth.joint_names, held=not measurement.exact)
