"""``identify``: from a robot and its data to an identified, physically consistent model
(the steps: docs/identify.md#the-steps-sfc_pinidentify)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sfc_pin.blas_threads import one_blas_thread
from sfc_pin.errors import RobotError, SettingsError
from sfc_pin.identify.acquisition import Measurement, record_truth
from sfc_pin.identify.base import BaseParameters, base_parameters
from sfc_pin.identify.consistency import ConsistentFit, consistent_parameters
from sfc_pin.identify.excitation import Excitation, design_excitation
from sfc_pin.identify.fit import BaseFit, fit_base
from sfc_pin.identify.processing import ProcessingSettings, process
from sfc_pin.identify.recording import read_log
from sfc_pin.identify.regressor import ParameterLayout, layout_of, nominal_parameters, regressor
from sfc_pin.identify.validation import Validation, validate
from sfc_pin.model.robot import Robot
from sfc_pin.simulation.simulator import Progress

__all__ = ["HELD_OUT_SHARE", "Identification", "Step", "identify"]

#: Share of a single log held out for validation (its end) when no validation log is given.
HELD_OUT_SHARE = 0.25

#: Told each step's name as it starts (a progress display).
Step = Callable[[str], None]


@dataclass(frozen=True)
class Identification:
    """An identified robot.

    Attributes:
        robot: The nominal robot (whose URDF the identified one is written over).
        layout: Names and places of the full parameters.
        base: The base parameters and how they were found.
        fit: The weighted least-squares fit of the base parameters.
        consistent: The physically consistent full parameters.
        nominal: The URDF's full parameters (its friction, zero offsets).
        excitation, held_out: The excitations of the fitted and held-out data (None for a log).
        validation: Torque prediction on held-out data.
        duration: Length of the fitted data [s].
        samples: Fitting samples after decimation.
        truth: The truth's full parameters when the data came from one, else None.
        seconds: Wall time of each step [s].
    """

    robot: Robot
    layout: ParameterLayout
    base: BaseParameters
    fit: BaseFit
    consistent: ConsistentFit
    nominal: np.ndarray
    excitation: Excitation | None
    held_out: Excitation | None
    validation: Validation
    duration: float
    samples: int
    truth: np.ndarray | None = None
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def parameters(self) -> np.ndarray:
        """The identified full parameters (physically consistent)."""
        return self.consistent.parameters

    def base_error(self) -> np.ndarray | None:
        """Per base parameter ``|beta - beta_true| / max(|beta_true|, 1e-3 max |beta_true|)``;
        None without a truth."""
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
    """Identify ``robot``'s link inertias and joint friction.

    Args:
        robot: The nominal robot: a loaded :class:`Robot`, a URDF path or a robot name.
        truth: A URDF of the same joints to take data on; give it or ``log``.
        log: A recording (:func:`~sfc_pin.identify.recording.read_log`).
        validation_log: A held-out recording for ``log`` (default its last quarter).
        held_torques: The logs' torques are held over each sample period (commanded); False:
            measured at their sample times (a torque sensor's).
        measurement: How data are taken on ``truth`` (default :class:`Measurement`).
        duration: Length of the data on ``truth`` [s], and of the held-out run.
        period: Period of the excitation [s].
        harmonics: Harmonics of the excitation per joint.
        seed: Seed of the excitation (the held-out one has ``seed + 1``) and of the noise.
        restarts: Local optimisations of each excitation.
        evaluations: Objective evaluations per local optimisation.
        processing: Filtering and decimation (default :class:`ProcessingSettings`).
        lock: Joints locked when ``robot`` is loaded here (None: its default locks).
        fixed_base: Weld a floating root to the world when ``robot`` is loaded here.
        step: Called with each step's name as it starts.
        progress: Called as each closed-loop run on ``truth`` goes.

    Raises:
        SettingsError: neither or both of ``truth`` and ``log``, or a validation log without a log.
        RobotError: a truth whose joints are not the robot's.
    """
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
            lap("data")
        else:
            assert log is not None
            tell("data")
            fitted = read_log(log, nominal_robot, held=held_torques)
            if validation_log is not None:
                other = read_log(validation_log, nominal_robot, held=held_torques)
            else:
                fitted, other = fitted.split(1.0 - HELD_OUT_SHARE)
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
        duration=float(fitted.t[-1] - fitted.t[0]), samples=int(samples.t.size),
        truth=None if truth_robot is None else nominal_parameters(
            truth_robot, meas.imperfections.friction(truth_robot)),
        seconds=seconds)
