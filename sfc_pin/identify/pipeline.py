"""``identify``: from a robot and its data to a physically consistent model and its torques on
held-out data (docs/identify.md#the-steps-sfc_pinidentify)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from sfc_pin.blas_threads import one_blas_thread
from sfc_pin.errors import RobotError, SettingsError
from sfc_pin.identify.acquisition import Measurement, record_truth
from sfc_pin.identify.base import BaseParameters, base_parameters
from sfc_pin.identify.consistency import ConsistentFit, consistent_parameters
from sfc_pin.identify.excitation import Excitation, design_excitation
from sfc_pin.identify.fit import BaseFit, fit_base
from sfc_pin.identify.processing import ProcessingSettings, Samples, process
from sfc_pin.identify.recording import read_log
from sfc_pin.identify.regressor import ParameterLayout, layout_of, nominal_parameters, regressor
from sfc_pin.model.robot import Robot
from sfc_pin.simulation.simulator import Progress

__all__ = ["HELD_OUT_SHARE", "Identification", "Step", "Validation", "identify", "validate"]

HELD_OUT_SHARE = 0.25  #: Share of a single log held out (its end) without a validation log.
Step = Callable[[str], None]  #: Told each step's name as it starts (a progress display).


@dataclass(frozen=True)
class Validation:
    """Torques [N m] or [N] on K held-out samples, and per joint RMS differences where it slides."""

    t: np.ndarray  # times [s], shape (K,)
    measured: np.ndarray  # measured torques, shape (K, nv)
    predicted: np.ndarray  # the identified model's torques, shape (K, nv)
    nominal: np.ndarray  # the URDF's own torques, shape (K, nv)
    rms_torque: np.ndarray  # of measured minus predicted
    nominal_rms_torque: np.ndarray  # of measured minus the URDF's
    relative_rms_torque: np.ndarray  # rms_torque over the RMS of the measured torque
    nominal_relative_rms_torque: np.ndarray  # nominal_rms_torque over the same
    unfiltered_rms_torque: np.ndarray  # of the torques as recorded (noise and all) minus predicted


def _rms(x: np.ndarray, sliding: np.ndarray) -> np.ndarray:
    """Per joint RMS of ``x`` over the sliding samples [N m]."""
    count = np.maximum(sliding.sum(axis=0), 1)
    return np.asarray(np.sqrt(np.sum(np.where(sliding, x, 0.0) ** 2, axis=0) / count))


def validate(robot: Robot, samples: Samples, identified: npt.ArrayLike,
             nominal: npt.ArrayLike) -> Validation:
    """The torques of full parameters ``identified`` and ``nominal`` at the held-out ``samples``
    against the measured ones where each joint slides (where it sticks, its friction is unknown)."""
    y = regressor(robot, samples.q, samples.v, samples.a, coulomb=samples.coulomb)
    predicted = (y @ np.asarray(identified, dtype=float)).reshape(-1, robot.nv)
    urdf = (y @ np.asarray(nominal, dtype=float)).reshape(-1, robot.nv)
    sliding = samples.sliding
    scale = np.maximum(_rms(samples.tau, sliding), 1e-300)
    rms = _rms(samples.tau - predicted, sliding)
    nominal_rms = _rms(samples.tau - urdf, sliding)
    return Validation(t=samples.t, measured=samples.tau, predicted=predicted, nominal=urdf,
                      rms_torque=rms, nominal_rms_torque=nominal_rms,
                      relative_rms_torque=rms / scale,
                      nominal_relative_rms_torque=nominal_rms / scale,
                      unfiltered_rms_torque=_rms(samples.tau_raw - predicted, sliding))


@dataclass(frozen=True)
class Identification:
    """An identified robot."""

    robot: Robot  # the nominal robot (whose URDF the identified one is written over)
    layout: ParameterLayout  # names and places of the full parameters
    base: BaseParameters  # the base parameters and how they were found
    fit: BaseFit  # the weighted least-squares fit of the base parameters
    consistent: ConsistentFit  # the physically consistent full parameters
    nominal: np.ndarray  # the URDF's full parameters (its friction, zero offsets)
    excitation: Excitation | None  # of the fitted data (None for a log)
    held_out: Excitation | None  # of the held-out data (None for a log)
    validation: Validation  # torque prediction on held-out data
    duration: float  # length of the fitted data [s]
    samples: int  # fitting samples after decimation
    truth: np.ndarray | None = None  # the truth's full parameters when data came from one
    seconds: dict[str, float] = field(default_factory=dict)  # wall time of each step [s]

    @property
    def parameters(self) -> np.ndarray:
        """The identified full parameters (physically consistent)."""
        return self.consistent.parameters

    def base_error(self) -> np.ndarray | None:
        """Per base parameter ``|beta - beta_true| / max(|beta_true|, 1e-3 max |beta_true|)``."""
        if self.truth is None:
            return None
        true = self.base.of(self.truth)
        scale = np.maximum(np.abs(true), 1e-3 * np.abs(true).max())
        return np.asarray(np.abs(self.fit.beta - true) / scale)


def identify(robot: str | os.PathLike[str] | Robot, *, truth: str | os.PathLike[str] | None = None,
             log: str | os.PathLike[str] | None = None,
             validation_log: str | os.PathLike[str] | None = None, held_torques: bool = True,
             measurement: Measurement | None = None, duration: float = 20.0,
             period: float = 10.0, harmonics: int = 5, seed: int = 0, restarts: int = 2,
             evaluations: int = 500, processing: ProcessingSettings | None = None,
             lock: tuple[str, ...] | None = None, fixed_base: bool = False,
             step: Step | None = None, progress: Progress | None = None) -> Identification:
    """Identify the link inertias and joint friction of the nominal ``robot`` (a loaded
    :class:`Robot`, a URDF path or a robot name; if loaded here, ``lock`` its locked joints, None:
    the default, and ``fixed_base`` its root welded) from data taken on ``truth``, a URDF of the
    same joints, as ``measurement`` says (default :class:`Measurement`), ``duration`` [s] of them
    and of the held-out run; or from a ``log`` (:func:`read_log`; ``held_torques``: held over each
    sample, commanded, else sampled) and a ``validation_log`` (default its last quarter). Each
    excitation has a ``period`` [s], ``harmonics`` per joint, ``restarts`` Powell searches of
    ``evaluations`` each; ``seed`` seeds it (the held-out one ``seed + 1``) and the noise;
    ``processing`` filters and decimates (default :class:`ProcessingSettings`); ``step`` is told
    each step's name as it starts, ``progress`` each run on ``truth`` as it goes. SettingsError
    for neither or both of ``truth`` and ``log``, or a validation log without a log; RobotError
    for a truth whose joints are not the robot's."""
    from sfc_pin.model.loading import load_robot
    if (truth is None) == (log is None):
        raise SettingsError("identify: give a truth (to take data on) or a log, not both",
                            field="truth")
    if validation_log is not None and log is None:
        raise SettingsError("identify: a validation log goes with a log", field="validation_log")
    tell = step or (lambda name: None)
    settings = processing or ProcessingSettings()
    meas = measurement or Measurement()
    seconds: dict[str, float] = {}
    clock = [time.perf_counter()]

    def lap(name: str) -> None:
        clock.append(time.perf_counter())
        seconds[name] = clock[-1] - clock[-2]

    with one_blas_thread():
        nominal_robot = robot if isinstance(robot, Robot) else load_robot(
            robot, lock_joints=lock, fixed_base=fixed_base, geometry=False)
        layout = layout_of(nominal_robot)
        nominal = nominal_parameters(nominal_robot)
        truth_robot = None
        if truth is not None:
            truth_robot = load_robot(truth, lock_joints=(), geometry=False)
            if truth_robot.joint_names != nominal_robot.joint_names:
                raise RobotError(f"truth {os.fspath(truth)}: joints "
                                 f"{', '.join(truth_robot.joint_names)}; the robot's are "
                                 f"{', '.join(nominal_robot.joint_names)}", field="truth",
                                 value=list(truth_robot.joint_names))
        tell("base parameters")
        base = base_parameters(nominal_robot)
        lap("base")
        excitation = held_out = None
        if truth_robot is not None:
            tell("excitation")
            excitation, held_out = (
                design_excitation(nominal_robot, base, period=period, harmonics=harmonics,
                                  seed=seed + k, restarts=runs, evaluations=budget)
                for k, runs, budget in ((0, restarts, evaluations),
                                        (1, 1, max(1, evaluations // 2))))
            lap("excitation")
            tell("data")
            fitted, other = (record_truth(truth_robot, nominal_robot, design.trajectory,
                                          duration, meas, seed=seed + k, progress=progress)
                             for k, design in enumerate((excitation, held_out)))
        else:
            assert log is not None
            tell("data")
            fitted = read_log(log, nominal_robot, held=held_torques)
            fitted, other = ((fitted, read_log(validation_log, nominal_robot, held=held_torques))
                             if validation_log is not None else fitted.split(1.0 - HELD_OUT_SHARE))
        lap("data")
        tell("fit")
        samples = process(fitted, settings)
        y = regressor(nominal_robot, samples.q, samples.v, samples.a,
                      coulomb=samples.coulomb)[:, base.columns]
        fit = fit_base(y, samples.tau, samples.sliding, nominal_robot.nv)
        lap("fit")
        tell("physical consistency")
        consistent = consistent_parameters(layout, base, fit.beta, fit.covariance, nominal)
        lap("consistency")
        tell("validation")
        validation = validate(nominal_robot, process(other, settings), consistent.parameters,
                              nominal)
        lap("validation")
    return Identification(
        robot=nominal_robot, layout=layout, base=base, fit=fit, consistent=consistent,
        nominal=nominal, excitation=excitation, held_out=held_out, validation=validation,
        duration=float(fitted.t[-1] - fitted.t[0]), samples=int(samples.t.size), seconds=seconds,
        truth=None if truth_robot is None else nominal_parameters(
            truth_robot, meas.imperfections.friction(truth_robot)))
