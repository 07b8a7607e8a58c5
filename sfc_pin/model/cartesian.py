"""Frame paths as joint trajectories by Pink's IK (extra ``motion``; docs/models.md)."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, Literal, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import MissingDependencyError, SettingsError
from sfc_pin.model.frames import with_unique_frame_names
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import (
    ArrayTrajectory,
    DesiredMotion,
    Trajectory,
    _as_float,
    _check_inside,
    _check_times,
    _finite,
    _read_columns,
    default_start,
)
from sfc_pin.values import number

__all__ = ["IK_STEP", "MAX_IK_STEPS", "ORIENTATION_TOLERANCE", "POSITION_TOLERANCE",
           "QUATERNION_SLACK", "CartesianTrajectory", "IkResidual", "frame_errors"]

#: Largest step of the differential IK [s].
IK_STEP = 1e-3
#: Most IK steps a path may take (1000 s at 1 ms; about 3 minutes of computation).
MAX_IK_STEPS = 1_000_000
#: Default bound on the IK position residual [m].
POSITION_TOLERANCE = 1e-3
#: Default bound on the IK orientation residual [rad].
ORIENTATION_TOLERANCE = 1e-3
#: How far from 1 the norm of a given quaternion may be (it is then normalised).
QUATERNION_SLACK = 1e-2
#: Convergence of the IK onto the first pose: [m] and [rad], the iterations, the step [s].
_START_TOLERANCE = 1e-10
_START_ITERATIONS = 2000
_START_STEP = 0.01
#: Share of the posture error the posture task corrects per IK step.
_POSTURE_GAIN = 0.01
#: Tikhonov damping of Pink's QP [cost^2 / (rad/s)^2]; why: docs/models.md#cartesian-paths.
_DAMPING = 1e-8
Interpolation = Literal["spline", "rest"]


class IkResidual(NamedTuple):
    """Largest IK frame error, ``position`` [m] and ``orientation`` [rad] (None without them)."""

    position: float
    orientation: float | None


def frame_errors(robot: Robot, frame: str, q_path: npt.ArrayLike, positions: npt.ArrayLike,
                 orientations: npt.ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Per-sample error of ``frame`` along a joint path ``q_path`` [rad] or [m] (T, nv) from
    world ``positions`` [m] (T, 3) and ``orientations`` ((T, 4) unit quaternions w, x, y, z,
    (T, 3, 3) matrices, or None): distance [m] (T,) and angle [rad] (T,) or None."""
    fid = robot.frame_id(frame)
    q = np.atleast_2d(np.asarray(q_path, dtype=float))
    n = q.shape[0]
    if q.shape != (n, robot.nv):
        raise SettingsError(f"q_path: expected shape (T, {robot.nv}), got {q.shape}")
    target = np.asarray(positions, dtype=float)
    if target.shape != (n, 3):
        raise SettingsError(f"positions: expected shape ({n}, 3), got {target.shape}")
    model, data = robot.model, robot.model.createData()
    p, r = np.empty((n, 3)), np.empty((n, 3, 3))
    for k, configuration in enumerate(robot.configuration(q)):
        pin.forwardKinematics(model, data, configuration)
        placement = pin.updateFramePlacement(model, data, fid)
        p[k], r[k] = placement.translation, placement.rotation
    position_error = np.linalg.norm(p - target, axis=1)
    if orientations is None:
        return position_error, None
    from scipy.spatial.transform import Rotation

    goal = np.asarray(orientations, dtype=float)
    if goal.shape == (n, 4):
        goal = Rotation.from_quat(goal[:, [1, 2, 3, 0]]).as_matrix()
    elif goal.shape != (n, 3, 3):
        raise SettingsError(f"orientations: expected shape ({n}, 4), quaternions (w, x, y, "
                            f"z), or ({n}, 3, 3), got {goal.shape}")
    # the angle of goal^T r, through a quaternion: accurate for small angles
    relative = Rotation.from_matrix(np.einsum("tji,tjk->tik", goal, r))
    return position_error, np.asarray(relative.magnitude())


def _import_pink() -> Any:
    try:
        import pink.tasks
    except ImportError as exc:
        raise MissingDependencyError("pin-pink", "motion") from exc
    try:
        import qpsolvers
    except ImportError as exc:
        raise MissingDependencyError("qpsolvers", "motion") from exc
    if "daqp" not in qpsolvers.available_solvers:
        raise MissingDependencyError("daqp", "motion")
    return pink


class CartesianTrajectory(Trajectory):
    """A joint trajectory making the robot's ``frame`` (e.g. "panda_hand_tcp") follow poses at
    ``times`` [s] (N,), N >= 2, increasing: world ``positions`` [m] (N, 3), ``orientations``
    unit quaternions w, x, y, z (N, 4) or None, interpolated by ``"spline"`` (C2) or ``"rest"``
    (minimum-jerk, at rest at each pose); by Pink's differential IK from ``q0`` [rad] or [m]
    (within limits; default :func:`~sfc_pin.model.trajectory.default_start`) at steps of at most
    ``ik_step`` [s], within ``tolerance`` [m] and ``orientation_tolerance`` [rad], with a posture
    task of weight ``posture_cost`` relative to the frame task (0: none, the minimum-norm IK);
    an :class:`ArrayTrajectory` through the IK samples, held outside the poses' times
    (docs/models.md#cartesian-paths).

    Attributes: ``ik_residual`` (:class:`IkResidual`, the largest errors over the IK samples);
    ``t_ik``, ``q_ik``, the IK samples' times [s] (T,) and joint positions [rad] or [m] (T, nv);
    ``t_start``, ``t_end``, ``build_time``, the first and last pose times, the IK's wall time [s].
    Raises MissingDependencyError (extra ``motion``), FrameNotFound, or SettingsError: bad
    arrays, more than MAX_IK_STEPS IK steps, a pose out of reach (naming time, error, target).
    """

    def __init__(self, robot: Robot, frame: str, times: npt.ArrayLike,
                 positions: npt.ArrayLike, orientations: npt.ArrayLike | None = None, *,
                 q0: npt.ArrayLike | None = None, interpolation: Interpolation = "spline",
                 ik_step: float = IK_STEP, tolerance: float = POSITION_TOLERANCE,
                 orientation_tolerance: float = ORIENTATION_TOLERANCE,
                 posture_cost: float = 0.0) -> None:
        import time

        from scipy.interpolate import CubicSpline
        from scipy.spatial.transform import Rotation, RotationSpline

        pink = _import_pink()
        self.frame = frame  # the robot is not kept: a copy pickles small
        robot.frame_id(frame)  # FrameNotFound before any other work
        self.nv = robot.nv
        t = _as_float(times, "times")
        if t.ndim != 1 or t.size < 2:
            raise SettingsError(f"times: expected a 1-D array of at least 2 times, got "
                                f"shape {t.shape}")
        n = t.size
        _check_times(t, lambda k: f"times: pose {k}")
        p = _as_float(positions, "positions")
        if p.shape != (n, 3):
            raise SettingsError(f"positions: expected shape ({n}, 3) (x, y, z [m] per time), "
                                f"got {p.shape}")
        _finite(p, lambda k, c: f"positions: row {k}, {'xyz'[c]}")
        quats: np.ndarray | None = None
        if orientations is not None:
            given = _as_float(orientations, "orientations")
            if given.shape != (n, 4):
                raise SettingsError(f"orientations: expected shape ({n}, 4) (quaternions "
                                    f"w, x, y, z), got {given.shape}")
            _finite(given, lambda k, c: f"orientations: row {k}, q{'wxyz'[c]}")
            quats = given / _norms(given, lambda k: f"orientations: pose {k}: the quaternion "
                                   f"(w, x, y, z) = {given[k].tolist()}")[:, None]
        if interpolation not in ("spline", "rest"):
            raise SettingsError(f"interpolation: expected 'spline' or 'rest', got "
                                f"{interpolation!r}")
        for label, value in (("ik_step", ik_step), ("tolerance", tolerance),
                             ("orientation_tolerance", orientation_tolerance)):
            number(label, value, low=0, above=True)
        number("posture_cost", posture_cost, low=0)
        self.times, self.positions, self.orientations = t, p, quats
        self.interpolation = interpolation
        self.t_start, self.t_end = float(t[0]), float(t[-1])
        rotations = None if quats is None else Rotation.from_quat(quats[:, [1, 2, 3, 0]])
        if interpolation == "spline":
            self._pspline = CubicSpline(t, p, axis=0, bc_type="clamped")
            self._rspline = None if rotations is None else RotationSpline(t, rotations)
        else:
            self._rotations = rotations
            self._rotvecs = (None if rotations is None
                             else (rotations[:-1].inv() * rotations[1:]).as_rotvec())
        start = default_start(robot) if q0 is None else _as_float(q0, "q0")
        if start.shape != (robot.nv,):
            raise SettingsError(f"q0: expected {robot.nv} joint positions, got shape {start.shape}")
        _finite(start[None], lambda k, c: f"q0: row {k}, {robot.joint_names[c]}")
        _check_inside(robot, start[None], lambda k: "q0")
        # the IK grid: steps of at most ik_step falling on every given time
        steps = np.maximum(1, np.ceil(np.diff(t) / ik_step - 1e-9))
        if steps.sum() > MAX_IK_STEPS:
            raise SettingsError(f"the path from {t[0]:.6g} s to {t[-1]:.6g} s takes "
                                f"{steps.sum():.0f} IK steps of {ik_step:g} s; at most "
                                f"{MAX_IK_STEPS:,} are taken: raise ik_step or shorten the path",
                                field="ik_step", value=ik_step)
        grid = np.concatenate([np.linspace(t[k], t[k + 1], int(steps[k]) + 1)[:-1]
                               for k in range(n - 1)] + [t[-1:]])
        target_p, target_r = self._targets(grid)
        clock = time.perf_counter()
        model = with_unique_frame_names(robot.model)
        configuration = pink.Configuration(model, model.createData(), robot.configuration(start))
        turn = 1.0 if quats is not None else 0.0

        def target(k: int) -> pin.SE3:
            # without orientations the target turns with the frame (docs/models.md)
            rotation = (target_r[k] if target_r is not None
                        else configuration.get_transform_frame_to_world(frame).rotation)
            return pin.SE3(rotation, target_p[k])

        def step(tasks: list[Any], dt: float) -> None:
            try:
                velocity = pink.solve_ik(configuration, tasks, dt, solver="daqp", damping=_DAMPING)
            except pink.PinkError as exc:
                raise SettingsError(f"the differential IK failed: {exc}") from exc
            configuration.integrate_inplace(np.asarray(velocity), dt)

        reach = pink.tasks.FrameTask(frame, position_cost=1.0, orientation_cost=turn,
                                     lm_damping=1.0)
        for i in range(_START_ITERATIONS + 1):
            # the distance [m] and angle [rad] (0 without orientations) to the first pose
            reach.set_target(target(0))
            error = reach.compute_error(configuration)
            gap = float(np.linalg.norm(error[:3])), turn * float(np.linalg.norm(error[3:]))
            if max(gap) < _START_TOLERANCE or i == _START_ITERATIONS:
                break
            step([reach], _START_STEP)
        if gap[0] > tolerance or gap[1] > orientation_tolerance:
            raise SettingsError(
                f"the first pose (t = {t[0]:.6g} s, position {_xyz(p[0])} m) is out of reach "
                f"of frame {frame!r}: from q0 the IK gets within {gap[0]:.4g} m"
                + (f" and {gap[1]:.4g} rad" if turn else "") + " of it only")
        task = pink.tasks.FrameTask(frame, position_cost=1.0, orientation_cost=turn)
        tasks = [task]
        if posture_cost > 0:
            posture = pink.tasks.PostureTask(cost=posture_cost, gain=_POSTURE_GAIN)
            posture.set_target(configuration.q)
            tasks.append(posture)
        configs = np.empty((grid.size, robot.nq))
        configs[0] = configuration.q
        for k in range(1, grid.size):
            task.set_target(target(k))
            step(tasks, float(grid[k] - grid[k - 1]))
            configs[k] = configuration.q
        self.build_time = time.perf_counter() - clock
        q_path = robot.joint_positions(configs)
        continuous = np.array([j.kind == "continuous" for j in robot.joints])
        q_path[:, continuous] = np.unwrap(q_path[:, continuous], axis=0)
        self.t_ik, self.q_ik = grid, q_path
        position, angle = frame_errors(robot, frame, q_path, target_p, target_r)
        self.ik_residual = IkResidual(float(position.max()),
                                      None if angle is None else float(angle.max()))
        over, score = position > tolerance, position / tolerance
        if angle is not None:
            over |= angle > orientation_tolerance
            score = np.maximum(score, angle / orientation_tolerance)
        if over.any():
            raise SettingsError(_refusal(robot, frame, grid, q_path, target_p, position, angle,
                                         int(np.argmax(over)), int(np.argmax(score)),
                                         (tolerance, orientation_tolerance)))
        self._joint = ArrayTrajectory(grid, q_path, names=robot.joint_names)

    def _targets(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Target positions [m] (T, 3) and rotation matrices (T, 3, 3) or None, held outside."""
        from scipy.spatial.transform import Rotation

        tc = np.clip(t, self.t_start, self.t_end)
        if self.interpolation == "spline":
            return np.asarray(self._pspline(tc)), (
                None if self._rspline is None else np.asarray(self._rspline(tc).as_matrix()))
        k = np.clip(np.searchsorted(self.times, tc, side="right") - 1, 0, self.times.size - 2)
        tau = (tc - self.times[k]) / (self.times[k + 1] - self.times[k])
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        pos = self.positions[k] + s[:, None] * (self.positions[k + 1] - self.positions[k])
        if self._rotations is None or self._rotvecs is None:
            return pos, None
        rot = self._rotations[k] * Rotation.from_rotvec(s[:, None] * self._rotvecs[k])
        return pos, np.asarray(rot.as_matrix())

    def target(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray | None]:
        """The frame's target at times ``t`` [s]: positions [m] (T, 3) and unit quaternions
        (w, x, y, z) (T, 4), or None without orientations; held outside the poses' times."""
        from scipy.spatial.transform import Rotation

        pos, rot = self._targets(np.atleast_1d(np.asarray(t, dtype=float)))
        if rot is None:
            return pos, None
        return pos, np.asarray(Rotation.from_matrix(rot).as_quat()[:, [3, 0, 1, 2]])

    def __call__(self, t: npt.ArrayLike) -> DesiredMotion:
        return self._joint(t)

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], robot: Robot, frame: str,
                 **options: Any) -> CartesianTrajectory:
        """Poses from a CSV file of columns ``t,x,y,z`` ([s], [m]) and optionally ``qw,qx,qy,qz``
        in any order; ``options`` go to the constructor; SettingsError names the line."""
        where = os.fspath(path)
        quaternion = ("qw", "qx", "qy", "qz")
        columns = _read_columns(where, "Cartesian path file", ("t", "x", "y", "z"),
                                "expected the columns t,x,y,z and optionally qw,qx,qy,qz",
                                optional=quaternion, noun="columns")
        t, p = columns["t"], np.column_stack([columns[c] for c in "xyz"])
        quats = (np.column_stack([columns[c] for c in quaternion]) if "qw" in columns else None)
        if quats is not None:
            _norms(quats, lambda k: f"{where}: line {k + 2}: the quaternion (qw, qx, qy, qz)")
        trajectory = cls(robot, frame, t, p, quats, **options)
        trajectory.path = where
        return trajectory

    #: The CSV file the poses came from (:meth:`from_csv`), else None.
    path: str | None = None


def _refusal(robot: Robot, frame: str, grid: np.ndarray, q_path: np.ndarray,
             target_p: np.ndarray, position: np.ndarray, angle: np.ndarray | None, k: int,
             w: int, tolerances: tuple[float, float]) -> str:
    """The message of IK residuals (``position`` [m], ``angle`` [rad]) beyond ``tolerances``
    ([m], [rad]) at IK sample ``k`` (naming joints at a limit) and ``w``, the worst."""

    def error(n: int) -> str:
        turn = "" if angle is None else f" and {angle[n]:.4g} rad"
        return f"{position[n] * 1e3:.4g} mm{turn} from its target {_xyz(target_p[n])} m"

    velocity = np.gradient(q_path, grid, axis=0)[k]
    notes = []
    for i, j in enumerate(robot.joints):
        reached = {"lower": j.lower is not None and q_path[k, i] <= j.lower + 1e-3,
                   "upper": j.upper is not None and q_path[k, i] >= j.upper - 1e-3,
                   "velocity": j.velocity_limit is not None
                   and abs(velocity[i]) >= 0.99 * j.velocity_limit}
        notes += [f"joint {j.name!r} is at its {limit} limit" for limit, at in reached.items()
                  if at]
    there = f" (there {', '.join(notes)})" if notes else ""
    bound = f"{tolerances[0] * 1e3:g} mm" + ("" if angle is None else f" / {tolerances[1]:g} rad")
    worst = "" if w == k else f"; at worst, at t = {grid[w]:.6g} s, {error(w)}"
    return (f"frame {frame!r} cannot follow its path within the IK tolerance {bound}: at "
            f"t = {grid[k]:.6g} s it is {error(k)}{there}{worst}; the pose is out of reach, "
            "or the path too fast for the joint velocity limits")


def _norms(quats: np.ndarray, which: Callable[[int], str]) -> np.ndarray:
    """Norms of quaternions (N, 4); SettingsError (``which(k)``) past QUATERNION_SLACK from 1."""
    norms = np.linalg.norm(quats, axis=1)
    if (bad := np.flatnonzero(np.abs(norms - 1.0) > QUATERNION_SLACK)).size:
        k = int(bad[0])
        raise SettingsError(f"{which(k)} has norm {norms[k]:.6g}; expected a unit quaternion")
    return norms


def _xyz(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in p) + ")"
