"""What the adaptive laws estimate, ``theta = [payload (p), fv (n), fc (n)]``, and the rules
they estimate it by: docs/control.md#estimated-parameters and docs/control.md#noise-rules."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.control.noise import SensorNoise
from sfc_pin.control.payload_terms import INERTIA_COLUMNS, estimator_new
from sfc_pin.errors import SettingsError
from sfc_pin.model.mismatch import tip_frame
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import default_start
from sfc_pin.values import flag, number

__all__ = ["COM_RELINEARISE", "DEAD_ZONE_SIGMAS", "DEFAULT_COM_RADIUS", "FRICTION_BOUND_SHARE",
           "FRICTION_BOUND_UNLIMITED", "FRICTION_RATE_SHARE", "FRICTION_SIGN_SIGMAS",
           "FRICTION_SIGN_VELOCITY", "FRICTION_VELOCITY_SCALE", "FRICTION_ZONE_SIGMAS",
           "INERTIA_ACCELERATION_SCALE", "INERTIA_RATE_FACTOR", "LEAKAGE_SHARE",
           "MOMENT_NOISE_FLOOR", "MOMENT_NOISE_HALF", "MOMENT_RATE_FACTOR", "NOISE_HALF_GAIN",
           "SFC_MOMENT_NOISE_HALF", "SFC_NOISE_GAIN_POWER", "SFC_NOISE_HALF_GAIN",
           "START_GAIN_FACTOR", "START_GAIN_TIME", "ParameterEstimate",
           "adaptation_gain", "column_basis", "column_parameters", "friction_bounds",
           "friction_dead_zone", "friction_gains", "friction_sign_width", "inertia_gain",
           "moment_gain", "moment_noise_factor", "noise_dead_zone",
           "noise_gain_factor", "sliding_noise"]

#: Standard deviations of the sliding variable's noise the automatic dead zone spans.
DEAD_ZONE_SIGMAS = 0.5
#: Leakage rate [1/s] towards the initial estimate under noise, a share of the adaptation rate.
LEAKAGE_SHARE = 0.01
#: Sliding-variable noise [rad/s] that halves ctc-adaptive's automatic gains.
NOISE_HALF_GAIN = 0.5
#: The same for sfc-adaptive [rad/s], whose gains fall with the 4th power of the noise.
SFC_NOISE_HALF_GAIN = 0.18
#: That power for sfc-adaptive (ctc-adaptive's is 1).
SFC_NOISE_GAIN_POWER = 4.0
#: Standard deviations of a joint's sliding-variable noise its friction's dead zone spans.
FRICTION_ZONE_SIGMAS = 1.0
#: Width [rad/s] of the smooth sign ``tanh(v / width)`` of the Coulomb columns without noise.
FRICTION_SIGN_VELOCITY = 0.01
#: Under noise the width is at least this many standard deviations of the velocity estimate.
FRICTION_SIGN_SIGMAS = 1.0
#: The friction bounds as a share of each joint's effort limit: ``fc <= share * limit``
#: [N m] and ``fv <= share * limit / (1 rad/s)`` [N m s/rad].
FRICTION_BOUND_SHARE = 0.5
#: The bound [N m] (and [N m s/rad]) of a joint without a finite effort limit.
FRICTION_BOUND_UNLIMITED = 100.0
#: The friction's adaptation rate as a share of the law's rate.
FRICTION_RATE_SHARE = 1.0
#: The speed [rad/s] the viscous gains are sized for.
FRICTION_VELOCITY_SCALE = 1.0
#: The first moments' adaptation rate as a multiple of the law's.
MOMENT_RATE_FACTOR = 5.0
#: Sliding-variable noise [rad/s] halving the moments' and inertia's gains beyond the others'.
MOMENT_NOISE_HALF = 0.035
#: The same for sfc-adaptive [rad/s], whose moments' columns run along the desired motion.
SFC_MOMENT_NOISE_HALF = 0.1
#: That factor's floor: the moments then adapt at 1 / MOMENT_RATE_FACTOR of the law's rate.
MOMENT_NOISE_FLOOR = 1.0 / MOMENT_RATE_FACTOR**2
#: The frame's angular acceleration [rad/s^2] the rotational inertia's gains are sized for.
INERTIA_ACCELERATION_SCALE = 30.0
#: The rotational inertia's adaptation rate as a multiple of the law's.
INERTIA_RATE_FACTOR = 1.0
#: Default bound [m] of the estimated centre of mass's distance from the frame's origin.
DEFAULT_COM_RADIUS = 0.3
#: How far [m] the estimated centre of mass moves before the columns are linearised again.
COM_RELINEARISE = 1e-3
#: Under noise a law's automatic mass gain may start at START_GAIN_FACTOR times its
#: exact-sensing value and fall to the noise rules' with a time constant of START_GAIN_TIME
#: times 1 / rate [s] (the start's gain, docs/control.md#noise-rules).
START_GAIN_FACTOR, START_GAIN_TIME = 1.25, 3.0

#: Per kind of gain, the end of the message refusing a frame, its field and value.
_UNSIZED = {"mass": ("move with the joints of robot {} (or the model has no gravity), so the "
                     "automatic adaptation gain is undefined; give gamma", "gamma", None),
            "com": ("turn with the joints of robot {} (or the model has no gravity), so its "
                    "centre of mass cannot be estimated", "estimate_com", True),
            "inertia": ("turn with the joints of robot {}, so the payload's inertia cannot be "
                        "estimated", "estimate_inertia", True)}


def _stiffness(stiffness: npt.ArrayLike) -> np.ndarray:
    k = np.asarray(stiffness, dtype=float)
    if k.size == 0 or not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise SettingsError(f"stiffness: expected positive rates [1/s], got {k.tolist()}",
                            field="stiffness", value=k.tolist())
    return k


def _inverse_inertia(robot: Robot) -> np.ndarray:
    """The inverse inertia matrix [1/(kg m^2)] at the robot's default start."""
    model = robot.model
    q = robot.configuration(default_start(robot))
    return np.linalg.inv(np.reshape(pin.crba(model, model.createData(), q), (model.nv, model.nv)))


def adaptation_gain(robot: Robot, frame: str, stiffness: npt.ArrayLike, rate: float = 2.0) -> float:
    """The gain gamma [kg s^2 / m^2] making the mass estimate's error decay at about ``rate``
    [1/s] under gravity, ``stiffness`` [1/s] (docs/control.md#adaptation-gains); SettingsError
    for a frame that does not move with the joints, a rate or stiffness not positive."""
    return _gain(robot, frame, stiffness, rate, "mass")


def moment_gain(robot: Robot, frame: str, stiffness: npt.ArrayLike, rate: float) -> float:
    """The gain of each first moment [kg m] ([kg s^2]), as :func:`adaptation_gain`."""
    return _gain(robot, frame, stiffness, rate, "com")


def inertia_gain(robot: Robot, frame: str, stiffness: npt.ArrayLike, rate: float) -> float:
    """The gain of each rotational inertia parameter [kg m^2 s^2], as :func:`moment_gain`."""
    return _gain(robot, frame, stiffness, rate, "inertia")


def _gain(robot: Robot, frame: str, stiffness: npt.ArrayLike, rate: float, kind: str) -> float:
    """The gain of the payload's ``kind`` of parameters: "mass", "com" or "inertia"."""
    rate = number("rate", rate, low=0, above=True, unit="[1/s]")
    k = _stiffness(stiffness)
    fid = robot.frame_id(frame, moving=True, what="payload frame")
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, robot.configuration(default_start(robot)))
    pin.updateFramePlacements(model, data)
    # reshaped: Pinocchio gives a robot of one joint a flat Jacobian of 6
    jac = np.reshape(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED), (6, model.nv))
    rows = jac[:3] if kind == "mass" else jac[3:]  # linear rows first
    trace = float(np.trace(rows @ _inverse_inertia(robot) @ rows.T))
    if kind == "inertia":  # no gravity in it: g2 = 1
        mobility, g2 = INERTIA_ACCELERATION_SCALE**2 * trace / 9, 1.0
    else:  # [1/kg] for the mass
        mobility = 2.0 / 9.0 * trace if kind == "com" else trace / 3.0
        g2 = float(model.gravity.linear @ model.gravity.linear)  # [m^2/s^4]
    if not mobility > 1e-12 or not g2 > 0:
        what, field, value = _UNSIZED[kind]
        raise SettingsError(f"frame {frame!r}: it does not {what.format(repr(robot.name))}",
                            field=field, value=value)
    return float(rate * float(np.mean(k)) / (g2 * mobility))


def friction_gains(robot: Robot, stiffness: npt.ArrayLike,
                   rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the viscous [N m s^2/rad^3] and Coulomb [N m/rad] gains (adaptation gains)."""
    rate = number("rate", rate, low=0, above=True, unit="[1/s]")
    k = np.broadcast_to(_stiffness(stiffness), (robot.nv,))
    coulomb = rate * k / np.diag(_inverse_inertia(robot))
    return coulomb / FRICTION_VELOCITY_SCALE**2, coulomb


def friction_bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Per joint the largest viscous [N m s/rad] and Coulomb [N m] friction estimate."""
    limit = np.asarray(robot.effort_limit, dtype=float)
    top = np.where(np.isfinite(limit) & (limit > 0), FRICTION_BOUND_SHARE * limit,
                   FRICTION_BOUND_UNLIMITED)
    return top / 1.0, top


def _joint_noise(noise: SensorNoise, lam: npt.ArrayLike) -> np.ndarray:
    """Per joint the variance [rad^2/s^2] ``sigma_v^2 + Lambda_j^2 sigma_p^2`` of ``s``'s noise."""
    return noise.velocity_std**2 + np.asarray(lam, dtype=float) ** 2 * noise.position_std**2


def sliding_noise(noise: SensorNoise, lam: npt.ArrayLike) -> float:
    """The noise's standard deviation [rad/s] in ``s = e' + Lambda e`` (``lam`` [1/s])."""
    return float(np.sqrt(np.sum(_joint_noise(noise, lam))))


def noise_dead_zone(noise: SensorNoise | None, lam: npt.ArrayLike) -> float:
    """The automatic dead zone [rad/s] of ``|s|``: DEAD_ZONE_SIGMAS :func:`sliding_noise`."""
    return 0.0 if noise is None else DEAD_ZONE_SIGMAS * sliding_noise(noise, lam)


def noise_gain_factor(noise: SensorNoise | None, lam: npt.ArrayLike,
                      half: float = NOISE_HALF_GAIN, power: float = 1.0) -> float:
    """The gains' factor ``1 / (1 + (sigma_s / half)^power)``, ``half`` [rad/s]; 1 if exact."""
    if noise is None:
        return 1.0
    return 1.0 / (1.0 + (sliding_noise(noise, lam) / half) ** power)


def moment_noise_factor(noise: SensorNoise | None, lam: npt.ArrayLike,
                        half: float = MOMENT_NOISE_HALF) -> float:
    """The moments' and inertia's factor on top of :func:`noise_gain_factor`, ``1 / (1 +
    (sigma_s / half)^2)`` but no less than :data:`MOMENT_NOISE_FLOOR`, ``half`` [rad/s]
    (noise rules)."""
    return max(noise_gain_factor(noise, lam, half, 2), MOMENT_NOISE_FLOOR)


def friction_dead_zone(noise: SensorNoise | None, lam: npt.ArrayLike) -> np.ndarray:
    """Per joint the dead zone [rad/s] of the friction's update; zeros without noise."""
    if noise is None:
        return np.zeros(np.shape(lam))
    return FRICTION_ZONE_SIGMAS * np.sqrt(_joint_noise(noise, lam))


def friction_sign_width(noise: SensorNoise | None) -> float:
    """Width [rad/s] of the Coulomb columns' smooth sign (docs/control.md#noise-rules)."""
    if noise is None:
        return FRICTION_SIGN_VELOCITY
    return max(FRICTION_SIGN_VELOCITY, FRICTION_SIGN_SIGMAS * float(noise.velocity_std))


#: Pinocchio's order of a symmetric matrix's entries: xx, xy, yy, xz, yz, zz.
_VECH = ([0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2])


def column_parameters(c: npt.ArrayLike, p: int) -> np.ndarray:
    """The payload's regressor columns as dynamic parameters ([kg], [kg m], [kg m^2], frame
    axes), shape (p, 10), linearised at the centre of mass ``c`` [m]
    (docs/control.md#estimated-parameters)."""
    if p == INERTIA_COLUMNS:
        return np.eye(10)[0] + np.vstack([np.zeros(10), np.eye(10)[1:]])
    cl = np.asarray(c, dtype=float)
    base = -((cl @ cl) * np.eye(3) - np.outer(cl, cl))
    rows = [np.concatenate([[1.0], np.zeros(3), base[_VECH]])]
    if p == 4:
        for k in range(3):
            ek = np.eye(3)[k]
            d = 2.0 * cl[k] * np.eye(3) - (np.outer(ek, cl) + np.outer(cl, ek))
            rows.append(np.concatenate([[1.0], ek, (base + d)[_VECH]]))
    return np.array(rows)


def _about_com(rows: np.ndarray) -> np.ndarray:
    """Per row of 10 dynamic parameters, the rotational inertia [kg m^2] about the centre of
    mass, (rows, 3, 3): ``I_o - m (|c|^2 1 - c c')``, ``c = h / m`` (``I_o`` where m is 0)."""
    m, heavy = rows[:, 0], rows[:, 0] > 0
    c = np.where(heavy[:, None], rows[:, 1:4] / np.where(heavy, m, 1.0)[:, None], 0.0)
    shift = np.einsum("k,kij->kij", np.where(heavy, m, 0.0),
                      np.einsum("ki,ki->k", c, c)[:, None, None] * np.eye(3)
                      - np.einsum("ki,kj->kij", c, c))
    return rows[:, 4:10][:, [[0, 1, 3], [1, 2, 4], [3, 4, 5]]] - shift


def column_inertia(robot: Robot, fid: int, parameters: np.ndarray) -> pin.Inertia:
    """Dynamic parameters in frame ``fid``'s axes as an inertia in its parent joint's frame."""
    frame = robot.model.frames[fid]
    return frame.placement.act(pin.Inertia.FromDynamicParameters(np.asarray(parameters)))


def column_basis(robot: Robot, fid: int, p: int) -> np.ndarray:
    """The p columns' dynamic parameters in the parent joint's frame as a quadratic in the
    linearisation ``c`` [m]: ``rows(c) = sum_k z_k basis[k]``, ``z = (1, c, vec(c c'))``,
    shape (13, p, 10). Exact: :func:`column_parameters` is quadratic in ``c`` and
    :func:`column_inertia` linear in the parameters, so the values at ``0``, ``±e_i`` and
    ``e_i + e_j`` [m] determine it."""
    def rows(c: np.ndarray) -> np.ndarray:
        return np.array([column_inertia(robot, fid, params).toDynamicParameters()
                         for params in column_parameters(c, p)])

    eye = np.eye(3)
    constant = rows(np.zeros(3))
    plus, minus = [rows(e) for e in eye], [rows(-e) for e in eye]
    linear = [(a - b) / 2 for a, b in zip(plus, minus, strict=True)]
    quadratic = np.zeros((3, 3, p, 10))
    for i in range(3):
        quadratic[i, i] = (plus[i] + minus[i]) / 2 - constant
    for i in range(3):
        for j in range(i + 1, 3):
            cross = rows(eye[i] + eye[j]) - constant - linear[i] - linear[j] \
                - quadratic[i, i] - quadratic[j, j]
            quadratic[i, j] = quadratic[j, i] = cross / 2
    return np.concatenate([constant[None], np.array(linear), quadratic.reshape(9, p, 10)])


@dataclass(frozen=True)
class ParameterEstimate:
    """An adaptive law's estimate: the payload's ``frame``, ``mass`` [kg], ``com`` [m], ``inertia``
    about it [kg m^2], per joint ``viscous`` [N m s/rad] and ``coulomb`` [N m]; None if not
    estimated."""

    frame: str
    mass: float
    com: np.ndarray | None
    viscous: np.ndarray | None
    coulomb: np.ndarray | None
    inertia: np.ndarray | None = None

    def to_dict(self, joint_names: tuple[str, ...] | list[str]) -> dict[str, Any]:
        """The JSON record: ``final_kg``, ``final_com_m``, ``final_inertia_kg_m2`` (3 x 3 or
        null), ``friction`` per joint ``{"viscous": [N m s/rad], "coulomb": [N m]}``."""
        out: dict[str, Any] = {"final_kg": self.mass}
        if self.com is not None:
            out["final_com_m"] = [float(x) for x in self.com]
        out["final_inertia_kg_m2"] = None if self.inertia is None else \
            [[float(x) for x in row] for row in self.inertia]
        if self.viscous is not None and self.coulomb is not None:
            out["friction"] = {name: {"viscous": float(fv), "coulomb": float(fc)}
                               for name, fv, fc in zip(joint_names, self.viscous,
                                                       self.coulomb, strict=True)}
        return out


class ParameterEstimator:
    """The adaptive laws' shared state (a TrackingController mixin): gains, bounds, estimate."""

    robot: Robot
    model: pin.Model
    lam: np.ndarray

    def _init_estimate(self, robot: Robot, frame: str | None, gamma: float | None,
                       stiffness: np.ndarray, rate: float, mass_bounds: tuple[float, float] | None,
                       initial_mass: float, freeze_when_saturated: bool, dead_zone: float | None,
                       leakage: float | None, noise: SensorNoise | None, estimate_friction: bool,
                       estimate_com: bool, com_radius: float,
                       noise_gain: tuple[float, float] = (NOISE_HALF_GAIN, 1.0),
                       estimate_inertia: bool = False, start_gain: bool = False,
                       moment_half: float = MOMENT_NOISE_HALF,
                       factored_leakage: bool = False) -> None:
        self.frame = tip_frame(robot) if frame is None else frame
        self._fid = robot.frame_id(self.frame, moving=True, what="payload frame")
        if noise is not None and not isinstance(noise, SensorNoise):
            raise SettingsError(f"noise: expected a SensorNoise or None, got {noise!r}",
                                field="noise", value=noise)
        #: Whether the friction, the centre of mass and the 10 inertial parameters are estimated.
        self.estimates_friction = flag("estimate_friction", estimate_friction, numpy=True)
        self.estimates_com = flag("estimate_com", estimate_com, numpy=True)
        self.estimates_inertia = flag("estimate_inertia", estimate_inertia, numpy=True)
        self.estimates_com |= self.estimates_inertia
        #: The sensor noise the defaults were sized for (None: exact measurements).
        self.noise = noise
        factor = noise_gain_factor(noise, self.lam, *noise_gain)
        moments = factor * moment_noise_factor(noise, self.lam, moment_half)
        #: The mass gain's extra share at the start [1] (0: none) and its time constant [s].
        self.start_boost, self.start_time = 0.0, START_GAIN_TIME / rate
        start_gain = flag("start_gain", start_gain, numpy=True)
        if gamma is None:
            gamma = adaptation_gain(robot, self.frame, stiffness, rate) * factor
            if start_gain and noise is not None:  # the mass's gain alone: noise rules
                self.start_boost = START_GAIN_FACTOR / factor - 1.0
        self.gamma = number("gamma", gamma, low=0, unit="[kg s^2/m^2]")
        bounds = (0.0, float(sum(inertia.mass for inertia in robot.model.inertias))) \
            if mass_bounds is None else mass_bounds
        try:
            lo, hi = (float(b) for b in bounds)
        except (TypeError, ValueError) as exc:
            raise SettingsError(f"mass_bounds: expected two numbers (low, high) [kg], got "
                                f"{mass_bounds!r}", field="mass_bounds", value=mass_bounds) from exc
        if not (np.isfinite(lo) and lo >= 0 and lo <= hi) or np.isnan(hi):
            raise SettingsError(f"mass_bounds: expected 0 <= low <= high [kg], got {bounds!r}",
                                field="mass_bounds", value=bounds)
        self.mass_bounds = (lo, hi)
        self.initial_mass = number("initial_mass", initial_mass, low=lo, high=hi, unit="[kg]")
        self.dead_zone = number("dead_zone", noise_dead_zone(noise, self.lam)
                                if dead_zone is None else dead_zone, low=0, unit="[rad/s]")
        share = LEAKAGE_SHARE * (factor if factored_leakage else 1.0)  # of the rate
        self.leakage = number("leakage", (0.0 if noise is None else share * rate)
                              if leakage is None else leakage, low=0, unit="[1/s]")
        self.freeze_when_saturated = bool(freeze_when_saturated)
        self._limit = np.ascontiguousarray(robot.effort_limit, dtype=float)
        self._p = INERTIA_COLUMNS if self.estimates_inertia else 4 if self.estimates_com else 1
        gains, lows, highs = [self.gamma], [lo], [hi]
        #: The bound [m] of the centre of mass's distance from the frame's origin.
        self.com_radius = number("com_radius", com_radius, low=0, above=True, unit="[m]") \
            if self.estimates_com else math.inf
        for estimated, gain, factor_, count in (
                (self.estimates_com, moment_gain, MOMENT_RATE_FACTOR, 3),
                (self.estimates_inertia, inertia_gain, INERTIA_RATE_FACTOR, 6)):
            if estimated:  # unbounded: the projection keeps them physical
                gains += [gain(robot, self.frame, stiffness, factor_ * rate) * moments] * count
                lows += [-math.inf] * count
                highs += [math.inf] * count
        #: Width [rad/s] of the Coulomb columns' smooth sign.
        self.friction_width = friction_sign_width(noise)
        #: Per joint dead zone [rad/s] of the friction's update (read-only).
        self.friction_zone = friction_dead_zone(noise, self.lam)
        self.friction_zone.flags.writeable = False
        if self.estimates_friction:
            fv_gain, fc_gain = friction_gains(robot, stiffness, FRICTION_RATE_SHARE * rate)
            fv_max, fc_max = friction_bounds(robot)
            gains += [*(fv_gain * factor), *(fc_gain * factor)]
            lows += [0.0] * (2 * robot.nv)
            highs += [*fv_max, *fc_max]
        #: The adaptation gain of each estimated parameter, read-only (units as the functions').
        self.gains = np.array(gains, dtype=float)
        self.gains.flags.writeable = False
        self._lo, self._hi = np.array(lows), np.array(highs)
        self._theta0 = np.zeros(self.gains.size)
        self._theta0[0] = self.initial_mass
        #: The estimate the next sample uses (written in place by the estimator handle).
        self._theta = self._theta0.copy()
        self._com_lin = np.zeros(3)
        #: :func:`column_basis` of the payload's columns.
        self._column_basis = column_basis(robot, self._fid, self._p)
        self._column_slots: list[tuple[pin.Model, int, float]] = []
        #: The columns' dynamic parameters in the parent joint's frame, (p, 10), for a law that
        #: takes them through the body regressor (None: the columns live in model stacks).
        self._column_rows: np.ndarray | None = None
        self._estimator: Any = None
        self._estimator_args: tuple[Any, ...] = ()

    def _bind_estimator(self, s: np.ndarray | None = None, bound: np.ndarray | None = None,
                        kd: np.ndarray | None = None, euclidean: int = 0,
                        stacks: tuple[np.ndarray | None, ...] = (None, None, None),
                        factory: Any = None) -> Any:
        """The law's estimator handle (:data:`~sfc_pin.control.payload_terms.estimator_new`, or
        ``factory``) over ``theta``, ``s`` [rad/s], ``bound`` [rad/s] of sat(s), ``kd`` [1/s]
        and the stacked RNEA inputs; a later call reuses the first call's arrays."""
        if not self._estimator_args:
            self._estimator_args = (
                self._theta, s, self.lam, np.ascontiguousarray(bound, dtype=float),
                np.ascontiguousarray(kd, dtype=float), self._limit,
                np.ascontiguousarray(self.friction_zone), self.gains, self._theta0,
                self._lo, self._hi, self._p, self.friction_width, self.com_radius,
                self.dead_zone, int(self.freeze_when_saturated), int(euclidean), *stacks)
        self._estimator = (estimator_new if factory is None else factory)(*self._estimator_args)
        return self._estimator

    def _columns(self) -> np.ndarray:
        """The payload's columns as dynamic parameters at the current linearisation."""
        return column_parameters(self._com_lin, self._p)

    def _set_columns(self) -> None:
        """The payload's columns at the current linearisation into :attr:`_column_slots` and
        :attr:`_column_rows`."""
        parent = self.model.frames[self._fid].parentJoint
        c = self._com_lin
        rows = np.tensordot(np.concatenate(([1.0], c, np.outer(c, c).ravel())),
                            self._column_basis, 1)
        if self._column_rows is not None:
            self._column_rows[:] = rows
        for k, row in enumerate(rows):
            for stack, first, scale in self._column_slots:
                jid = (first + k) * (self.model.njoints - 1) + parent
                stack.inertias[jid] = pin.Inertia.FromDynamicParameters(scale * row)

    def reset(self, dt: float) -> None:
        """Start a run sampled every ``dt`` [s] (> 0): the estimate and its history anew."""
        dt = number("reset: dt", dt, low=0, above=True, unit="[s]", field="dt")
        self._estimator.reset(dt, self.leakage * dt, self.start_boost,
                              math.exp(-dt / self.start_time))
        super().reset(dt)  # type: ignore[misc]  # the law's own (its dt)
        if self._p == 4 and np.any(self._com_lin):
            self._com_lin[:] = 0.0
            self._set_columns()

    def _relinearise(self) -> None:
        """Linearise the columns again once the centre of mass moved :data:`COM_RELINEARISE`."""
        m, hx, hy, hz = self._theta[:4].tolist()  # Python floats: four values, no temporaries
        if m > 0:  # |h - m c_l| against m times the distance: no division
            cx, cy, cz = self._com_lin.tolist()
            if (hx - m * cx) ** 2 + (hy - m * cy) ** 2 + (hz - m * cz) ** 2 \
                    > (m * COM_RELINEARISE) ** 2:
                self._com_lin[:] = self._theta[1:4] / m
                self._set_columns()
        elif float(self._com_lin @ self._com_lin) > COM_RELINEARISE**2:  # c taken as 0
            self._com_lin[:] = 0.0
            self._set_columns()

    @property
    def saturated_samples(self) -> int:
        """Samples since the last reset whose update was skipped for a clipped torque."""
        return int(self._estimator.saturated_samples)

    @property
    def estimate(self) -> float:
        """The current payload mass estimate [kg] (the one the next sample uses)."""
        return float(self._theta[0])

    @property
    def estimates(self) -> ParameterEstimate:
        """Everything the law estimates, as the next sample uses it."""
        theta, n, p = self._theta, self.robot.nv, self._p
        m = float(theta[0])
        fv = theta[p:p + n].copy() if self.estimates_friction else None
        fc = theta[p + n:p + 2 * n].copy() if self.estimates_friction else None
        com = (theta[1:4] / m if m > 0 else np.zeros(3)) if p >= 4 else None
        inertia = _about_com(theta[None, :10])[0] if p == INERTIA_COLUMNS else None
        return ParameterEstimate(self.frame, m, com, fv, fc, inertia)

    @property
    def parameter_history(self) -> np.ndarray:
        """The parameters each sample's torque used since the last reset, (samples, P), a copy."""
        rows = np.frombuffer(self._estimator.history(), dtype=float)
        return rows.reshape(-1, self.gains.size).copy()

    @property
    def history(self) -> np.ndarray:
        """The mass estimate [kg] each call of :meth:`torque` used since the last reset."""
        return self.parameter_history[:, 0]

    @property
    def com_history(self) -> np.ndarray | None:
        """The centre of mass estimate [m] per sample, (samples, 3); None if not estimated."""
        if self._p < 4:
            return None
        rows = self.parameter_history
        m = rows[:, :1]
        return np.divide(rows[:, 1:4], m, out=np.zeros_like(rows[:, 1:4]), where=m > 0)

    @property
    def inertia_history(self) -> np.ndarray | None:
        """The inertia [kg m^2] about the centre of mass per sample; None if not estimated."""
        if self._p != INERTIA_COLUMNS:
            return None
        return _about_com(self.parameter_history[:, :INERTIA_COLUMNS])

    @property
    def friction_history(self) -> np.ndarray | None:
        """Per sample viscous [N m s/rad], Coulomb [N m], (samples, 2, n); None if not estimated."""
        if not self.estimates_friction:
            return None
        return self.parameter_history[:, self._p:].reshape(-1, 2, self.robot.nv)
