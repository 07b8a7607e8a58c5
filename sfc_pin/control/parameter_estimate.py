"""What the adaptive laws estimate, and the rules they estimate it by.

``theta = [payload (p), fv (n), fc (n)]``: the payload's mass [kg] (p = 1), with its first
moments ``m c`` [kg m] in the frame's axes (p = 4, ``estimate_com``), or its 10 inertial
parameters (p = 10, ``estimate_inertia``: with the rotational inertia about the frame's
origin [kg m^2], Pinocchio's order), then each joint's viscous [N m s/rad] and Coulomb [N m]
friction (``estimate_friction``). Gains make each error decay at about the law's rate; under
measurement noise a dead zone, a leakage and lower gains; after each update a projection
onto a bounded, physical set. Derivations and the measured constants:
docs/control.md#estimated-parameters and docs/control.md#noise-rules.
"""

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
           "SFC_NOISE_GAIN_POWER", "SFC_NOISE_HALF_GAIN", "ParameterEstimate",
           "adaptation_gain", "column_parameters", "friction_bounds", "friction_dead_zone",
           "friction_gains", "friction_sign_width", "inertia_gain", "moment_gain",
           "moment_noise_factor", "noise_dead_zone", "noise_gain_factor", "sliding_noise"]

#: Standard deviations of the sliding variable's noise the automatic dead zone spans.
DEAD_ZONE_SIGMAS = 1.0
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

def _stiffness(stiffness: npt.ArrayLike) -> np.ndarray:
    k = np.asarray(stiffness, dtype=float)
    if k.size == 0 or not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise SettingsError(f"stiffness: expected positive rates [1/s], got {k.tolist()}",
                            field="stiffness", value=k.tolist())
    return k


def _at_start(robot: Robot, fid: int) -> tuple[np.ndarray, np.ndarray, float]:
    """The frame's 6 x nv Jacobian (LOCAL_WORLD_ALIGNED, linear rows first), the inverse
    inertia matrix [1/(kg m^2)] at the robot's default start, and ``|g0|^2`` [m^2/s^4]."""
    model = robot.model
    data = model.createData()
    q = robot.configuration(default_start(robot))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    # reshaped: Pinocchio gives a robot of one joint a flat Jacobian of 6
    jac = np.reshape(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED), (6, model.nv))
    minv = np.linalg.inv(np.reshape(pin.crba(model, data, q), (model.nv, model.nv)))
    return jac, minv, float(model.gravity.linear @ model.gravity.linear)


def adaptation_gain(robot: Robot, frame: str, stiffness: npt.ArrayLike,
                    rate: float = 2.0) -> float:
    """The adaptation gain gamma [kg s^2 / m^2] that makes the mass estimate's error decay at
    about ``rate`` [1/s] under gravity alone: ``gamma = rate k / (|g0|^2 tr(J M^-1 J') / 3)``
    at the robot's default start, ``J`` the frame's linear Jacobian, ``k`` [1/s] the mean of
    ``stiffness`` (``kd`` for ``ctc-adaptive``, ``Kp / Lambda`` for ``sfc-adaptive``); a
    SettingsError for a frame that does not move with the joints, or a rate or stiffness
    not positive. Derivation: docs/control.md#adaptation-gains."""
    return _gain(robot, frame, stiffness, rate, "mass")


def moment_gain(robot: Robot, frame: str, stiffness: npt.ArrayLike, rate: float) -> float:
    """The adaptation gain of each first moment ``h_i = m c_i`` [kg m] (``h_i'`` [kg m/s] per
    unit of ``Y_h' s`` [m/s^3]), as :func:`adaptation_gain` with
    ``(2/9) |g0|^2 tr(J_w M^-1 J_w')`` (``J_w`` the angular Jacobian; SettingsError for a
    frame that does not turn with the joints)."""
    return _gain(robot, frame, stiffness, rate, "com")


def inertia_gain(robot: Robot, frame: str, stiffness: npt.ArrayLike, rate: float) -> float:
    """The adaptation gain of each rotational inertia parameter [kg m^2] (``I'`` [kg m^2/s]
    per unit of ``Y_I' s`` [1/s^3]), as :func:`moment_gain` with ``A^2 tr(J_w M^-1 J_w') / 9``,
    ``A`` = :data:`INERTIA_ACCELERATION_SCALE` [rad/s^2]."""
    return _gain(robot, frame, stiffness, rate, "inertia")


def _gain(robot: Robot, frame: str, stiffness: npt.ArrayLike, rate: float, kind: str) -> float:
    """The gain of the payload's ``kind`` of parameters: "mass" (:func:`adaptation_gain`),
    "com" (:func:`moment_gain`) or "inertia" (:func:`inertia_gain`)."""
    rate = number("rate", rate, low=0, above=True, unit="[1/s]")
    k = _stiffness(stiffness)
    jac, minv, g2 = _at_start(robot, robot.frame_id(frame, moving=True, what="payload frame"))
    rows = jac[:3] if kind == "mass" else jac[3:]
    trace = float(np.trace(rows @ minv @ rows.T))
    if kind == "inertia":
        mobility = INERTIA_ACCELERATION_SCALE**2 * trace / 9
        if not mobility > 1e-12:
            raise SettingsError(f"frame {frame!r}: it does not turn with the joints of robot "
                                f"{robot.name!r}, so the payload's inertia cannot be estimated",
                                field="estimate_inertia", value=True)
        return float(rate * float(np.mean(k)) / mobility)
    mobility = 2.0 / 9.0 * trace if kind == "com" else trace / 3.0  # [1/kg] for the mass
    if (not mobility > 1e-12 or not g2 > 0) and kind == "com":
        raise SettingsError(f"frame {frame!r}: it does not turn with the joints of robot "
                            f"{robot.name!r} (or the model has no gravity), so its centre of "
                            "mass cannot be estimated", field="estimate_com", value=True)
    if not mobility > 1e-12 or not g2 > 0:
        raise SettingsError(f"frame {frame!r}: it does not move with the joints of robot "
                            f"{robot.name!r} (or the model has no gravity), so the automatic "
                            "adaptation gain is undefined; give gamma", field="gamma", value=None)
    return float(rate * float(np.mean(k)) / (g2 * mobility))


def friction_gains(robot: Robot, stiffness: npt.ArrayLike,
                   rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the gains of the viscous [N m s^2/rad^3] and Coulomb [N m/rad] estimates:
    ``gamma_c = rate k_j / (M^-1)_jj`` at the default start, ``gamma_v = gamma_c /
    FRICTION_VELOCITY_SCALE^2``; ``rate`` [1/s], ``k_j`` [1/s] the stiffness (one or per joint)."""
    rate = number("rate", rate, low=0, above=True, unit="[1/s]")
    k = np.broadcast_to(_stiffness(stiffness), (robot.nv,))
    model = robot.model
    q = robot.configuration(default_start(robot))
    minv = np.diag(np.linalg.inv(pin.crba(model, model.createData(), q)))
    coulomb = rate * k / minv
    return coulomb / FRICTION_VELOCITY_SCALE**2, coulomb


def friction_bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Per joint the largest viscous [N m s/rad] and Coulomb [N m] friction estimate:
    :data:`FRICTION_BOUND_SHARE` of the effort limit (per 1 rad/s for the viscous), else
    :data:`FRICTION_BOUND_UNLIMITED`."""
    limit = np.asarray(robot.effort_limit, dtype=float)
    top = np.where(np.isfinite(limit) & (limit > 0), FRICTION_BOUND_SHARE * limit,
                   FRICTION_BOUND_UNLIMITED)
    return top / 1.0, top


def sliding_noise(noise: SensorNoise, lam: npt.ArrayLike) -> float:
    """The standard deviation [rad/s] of the measurement noise in the sliding variable
    ``s = e' + Lambda e``, Euclidean norm over the joints of ``sigma_v^2 + Lambda_j^2
    sigma_p^2`` (position and velocity errors taken as independent); ``lam`` [1/s] per joint."""
    lam2 = np.asarray(lam, dtype=float) ** 2
    return float(np.sqrt(np.sum(noise.velocity_std**2 + lam2 * noise.position_std**2)))


def noise_dead_zone(noise: SensorNoise | None, lam: npt.ArrayLike) -> float:
    """The automatic dead zone [rad/s]: :data:`DEAD_ZONE_SIGMAS` times
    :func:`sliding_noise`, below which ``|s|`` is taken for noise; 0 without noise."""
    return 0.0 if noise is None else DEAD_ZONE_SIGMAS * sliding_noise(noise, lam)


def noise_gain_factor(noise: SensorNoise | None, lam: npt.ArrayLike,
                      half: float = NOISE_HALF_GAIN, power: float = 1.0) -> float:
    """The automatic adaptation gains' factor under measurement noise,
    ``1 / (1 + (sigma_s / half)^power)``, ``sigma_s`` [rad/s] the :func:`sliding_noise`,
    ``half`` [rad/s] the noise that halves them (1 without noise); sfc-adaptive's are
    :data:`SFC_NOISE_HALF_GAIN` and :data:`SFC_NOISE_GAIN_POWER`."""
    if noise is None:
        return 1.0
    return 1.0 / (1.0 + (sliding_noise(noise, lam) / half) ** power)


def moment_noise_factor(noise: SensorNoise | None, lam: npt.ArrayLike) -> float:
    """The first moments' and rotational inertia's factor on top of :func:`noise_gain_factor`:
    ``max(1 / (1 + (sigma_s / MOMENT_NOISE_HALF)^2), MOMENT_NOISE_FLOOR)``, ``sigma_s``
    [rad/s] the :func:`sliding_noise` (1 without noise). Why: docs/control.md#noise-rules."""
    return max(noise_gain_factor(noise, lam, MOMENT_NOISE_HALF, 2), MOMENT_NOISE_FLOOR)


def friction_dead_zone(noise: SensorNoise | None, lam: npt.ArrayLike) -> np.ndarray:
    """Per joint, the dead zone [rad/s] ``s_j`` is shrunk by in the friction's update:
    :data:`FRICTION_ZONE_SIGMAS` times ``sqrt(sigma_v^2 + Lambda_j^2 sigma_p^2)``; zeros
    without noise."""
    lam = np.asarray(lam, dtype=float)
    if noise is None:
        return np.zeros(lam.shape)
    return FRICTION_ZONE_SIGMAS * np.sqrt(noise.velocity_std**2 + lam**2 * noise.position_std**2)


def friction_sign_width(noise: SensorNoise | None) -> float:
    """Width [rad/s] of the Coulomb columns' smooth sign: :data:`FRICTION_SIGN_VELOCITY`, or
    :data:`FRICTION_SIGN_SIGMAS` standard deviations of the velocity estimate if wider."""
    if noise is None:
        return FRICTION_SIGN_VELOCITY
    return max(FRICTION_SIGN_VELOCITY, FRICTION_SIGN_SIGMAS * float(noise.velocity_std))


def _vech(s: np.ndarray) -> np.ndarray:
    """Pinocchio's order of a symmetric matrix's entries: xx, xy, yy, xz, yz, zz."""
    return np.array([s[0, 0], s[0, 1], s[1, 1], s[0, 2], s[1, 2], s[2, 2]])


def column_parameters(c: npt.ArrayLike, p: int) -> np.ndarray:
    """The payload's regressor columns as dynamic parameters (Pinocchio's order, frame axes:
    [kg], [kg m], inertia about the origin [kg m^2]), shape (p, 10), linearised at the
    centre of mass ``c`` [m]: column 0 the mass's, columns 1-3 (p = 4) each first moment's
    plus column 0's; for p = 10 exact, ``e_0`` and ``e_0 + e_k``
    (docs/control.md#estimated-parameters)."""
    if p == INERTIA_COLUMNS:
        return np.eye(10)[0] + np.vstack([np.zeros(10), np.eye(10)[1:]])
    cl = np.asarray(c, dtype=float)
    base = -((cl @ cl) * np.eye(3) - np.outer(cl, cl))
    rows = [np.concatenate([[1.0], np.zeros(3), _vech(base)])]
    if p == 4:
        for k in range(3):
            ek = np.eye(3)[k]
            d = 2.0 * cl[k] * np.eye(3) - (np.outer(ek, cl) + np.outer(cl, ek))
            rows.append(np.concatenate([[1.0], ek, _vech(base + d)]))
    return np.array(rows)


def _about_com(rows: np.ndarray) -> np.ndarray:
    """Per row of 10 dynamic parameters, the rotational inertia [kg m^2] about the centre of
    mass, (rows, 3, 3): ``I_o - m (|c|^2 1 - c c')``, ``c = h / m`` (``I_o`` where m is 0)."""
    m, i = rows[:, 0], rows[:, 4:10]
    out = np.stack([i[:, [0, 1, 3]], i[:, [1, 2, 4]], i[:, [3, 4, 5]]], axis=1)
    safe = np.where(m > 0, m, 1.0)
    c = np.where((m > 0)[:, None], rows[:, 1:4] / safe[:, None], 0.0)
    shift = np.einsum("k,kij->kij", np.where(m > 0, m, 0.0),
                      np.einsum("ki,ki->k", c, c)[:, None, None] * np.eye(3)
                      - np.einsum("ki,kj->kij", c, c))
    return out - shift


def column_inertia(robot: Robot, fid: int, parameters: np.ndarray) -> pin.Inertia:
    """Dynamic parameters in frame ``fid``'s axes as an inertia in its parent joint's frame
    (not necessarily a physical one)."""
    frame = robot.model.frames[fid]
    return frame.placement.act(pin.Inertia.FromDynamicParameters(np.asarray(parameters)))


@dataclass(frozen=True)
class ParameterEstimate:
    """An adaptive law's estimate at one instant: the payload's ``frame``, ``mass`` [kg],
    centre of mass ``com`` [m] and rotational ``inertia`` about it [kg m^2] (3 x 3), both in
    the frame's axes, and per joint ``viscous`` [N m s/rad] ([N s/m]) and ``coulomb`` [N m]
    ([N]) friction; None for what is not estimated."""

    frame: str
    mass: float
    com: np.ndarray | None
    viscous: np.ndarray | None
    coulomb: np.ndarray | None
    inertia: np.ndarray | None = None

    def to_dict(self, joint_names: tuple[str, ...] | list[str]) -> dict[str, Any]:
        """The JSON record: ``final_kg``, ``final_com_m`` (if estimated),
        ``final_inertia_kg_m2`` (3 x 3 rows or null), ``friction`` (if estimated) per joint
        ``{"viscous": [N m s/rad], "coulomb": [N m]}``."""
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
    """The adaptive laws' shared state (a mixin of a TrackingController): the frame, gains,
    bounds, the estimate ``theta`` and its history. Subclasses call :meth:`_init_estimate`
    and list in ``_column_slots`` the models holding the payload's columns."""

    robot: Robot
    model: pin.Model
    lam: np.ndarray

    def _init_estimate(self, robot: Robot, frame: str | None, gamma: float | None,
                       stiffness: np.ndarray, rate: float,
                       mass_bounds: tuple[float, float] | None,
                       initial_mass: float, freeze_when_saturated: bool,
                       dead_zone: float | None, leakage: float | None,
                       noise: SensorNoise | None, estimate_friction: bool,
                       estimate_com: bool, com_radius: float,
                       noise_gain: tuple[float, float] = (NOISE_HALF_GAIN, 1.0),
                       estimate_inertia: bool = False) -> None:
        self.frame = tip_frame(robot) if frame is None else frame
        self._fid = robot.frame_id(self.frame, moving=True, what="payload frame")
        if noise is not None and not isinstance(noise, SensorNoise):
            raise SettingsError(f"noise: expected a SensorNoise or None, got {noise!r}",
                                field="noise", value=noise)
        for name, value in (("estimate_friction", estimate_friction),
                            ("estimate_com", estimate_com), ("estimate_inertia", estimate_inertia)):
            flag(name, value, numpy=True)
        estimate_com = bool(estimate_com or estimate_inertia)
        #: The sensor noise the defaults were sized for (None: exact measurements).
        self.noise = noise
        factor = noise_gain_factor(noise, self.lam, *noise_gain)
        moments = factor * moment_noise_factor(noise, self.lam)
        if gamma is None:
            gamma = adaptation_gain(robot, self.frame, stiffness, rate) * factor
        self.gamma = number("gamma", gamma, low=0, unit="[kg s^2/m^2]")
        total = float(sum(inertia.mass for inertia in robot.model.inertias))
        bounds = (0.0, total) if mass_bounds is None else mass_bounds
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
        auto_leakage = 0.0 if noise is None else LEAKAGE_SHARE * rate
        self.leakage = number("leakage", auto_leakage if leakage is None else leakage, low=0,
                              unit="[1/s]")
        self.freeze_when_saturated = bool(freeze_when_saturated)
        self._limit = np.ascontiguousarray(robot.effort_limit, dtype=float)
        n = robot.nv
        self._p = INERTIA_COLUMNS if estimate_inertia else 4 if estimate_com else 1
        #: Whether each joint's friction, the payload's centre of mass and its rotational
        #: inertia (its 10 parameters) are estimated.
        self.estimates_friction = bool(estimate_friction)
        self.estimates_com = bool(estimate_com)
        self.estimates_inertia = bool(estimate_inertia)
        gains, lows, highs = [self.gamma], [lo], [hi]
        #: The bound [m] of the centre of mass's distance from the frame's origin.
        self.com_radius = math.inf
        if estimate_com:
            self.com_radius = number("com_radius", com_radius, low=0, above=True, unit="[m]")
        for estimated, gain, factor_, count in (
                (estimate_com, moment_gain, MOMENT_RATE_FACTOR, 3),
                (estimate_inertia, inertia_gain, INERTIA_RATE_FACTOR, 6)):
            if estimated:  # unbounded: the projection keeps them physical
                gains += [gain(robot, self.frame, stiffness, factor_ * rate) * moments] * count
                lows += [-math.inf] * count
                highs += [math.inf] * count
        #: Width [rad/s] of the Coulomb columns' smooth sign.
        self.friction_width = friction_sign_width(noise)
        #: Per joint dead zone [rad/s] of the friction's update (read-only).
        self.friction_zone = friction_dead_zone(noise, self.lam)
        self.friction_zone.flags.writeable = False
        if estimate_friction:
            fv_gain, fc_gain = friction_gains(robot, stiffness, FRICTION_RATE_SHARE * rate)
            fv_max, fc_max = friction_bounds(robot)
            gains += [*(fv_gain * factor), *(fc_gain * factor)]
            lows += [0.0] * (2 * n)
            highs += [*fv_max, *fc_max]
        #: The adaptation gain of each estimated parameter, read-only (mass [kg s^2/m^2], the
        #: moments', the inertia's, then each joint's viscous and Coulomb friction's).
        self.gains = np.array(gains, dtype=float)
        self.gains.flags.writeable = False
        self._lo, self._hi = np.array(lows), np.array(highs)
        self._theta0 = np.zeros(self.gains.size)
        self._theta0[0] = self.initial_mass
        #: The estimate the next sample uses (written in place by the estimator handle).
        self._theta = self._theta0.copy()
        self._com_lin = np.zeros(3)
        self._column_slots: list[tuple[pin.Model, int, float]] = []
        self._estimator: Any = None
        self._estimator_args: tuple[Any, ...] = ()

    def _bind_estimator(self, s: np.ndarray | None = None, bound: np.ndarray | None = None,
                        kd: np.ndarray | None = None, euclidean: int = 0,
                        stacks: tuple[np.ndarray | None, ...] = (None, None, None),
                        factory: Any = None) -> Any:
        """The law's estimator handle (:data:`~sfc_pin.control.payload_terms.estimator_new`,
        or ``factory``, such as its NumPy twin) over ``theta``, the sliding variable ``s``
        [rad/s], ``bound`` [rad/s] of sat(s) (inf for none), ``kd`` [1/s] and ctc-adaptive's
        stacked RNEA inputs. A later call (arguments omitted) builds another over the same
        arrays and values."""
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
        """The models of :attr:`_column_slots` (a model, the copy of column 0, the scale) get
        the payload's columns at the current linearisation."""
        parent = self.model.frames[self._fid].parentJoint
        for k, params in enumerate(self._columns()):
            for stack, first, scale in self._column_slots:
                jid = (first + k) * (self.model.njoints - 1) + parent
                stack.inertias[jid] = column_inertia(self.robot, self._fid, scale * params)

    def reset(self, dt: float) -> None:
        """Start a run sampled every ``dt`` [s] (> 0): the estimate back to its initial value
        (``initial_mass``, the frame's origin, no friction), the history cleared. Until the
        first reset the estimate is not updated (the law knows no sample period)."""
        dt = number("reset: dt", dt, low=0, above=True, unit="[s]", field="dt")
        self._estimator.reset(dt, self.leakage * dt)
        super().reset(dt)  # type: ignore[misc]  # the law's own (its dt)
        if self._p == 4 and np.any(self._com_lin):
            self._com_lin[:] = 0.0
            self._set_columns()

    def _relinearise(self) -> None:
        """Linearise the payload's columns again at the estimate's centre of mass once it has
        moved :data:`COM_RELINEARISE` from the last one."""
        m = self._theta[0]
        c = self._theta[1:4] / m if m > 0 else np.zeros(3)
        if float(np.sum((c - self._com_lin) ** 2)) > COM_RELINEARISE**2:
            self._com_lin[:] = c
            self._set_columns()

    @property
    def saturated_samples(self) -> int:
        """Samples since the last reset whose update was skipped for a commanded torque
        beyond the effort limit (freeze_when_saturated)."""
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
        """The parameters each sample's torque used since the last reset, shape (samples, P):
        ``[mass, (m c), (I about the origin), fv..., fc...]`` (a new array)."""
        rows = np.frombuffer(self._estimator.history(), dtype=float)
        return rows.reshape(-1, self.gains.size).copy()

    @property
    def history(self) -> np.ndarray:
        """The mass estimate [kg] each call of :meth:`torque` used since the last reset."""
        return self.parameter_history[:, 0]

    @property
    def com_history(self) -> np.ndarray | None:
        """The centre of mass estimate [m] (frame axes) per sample, shape (samples, 3), 0
        where the mass estimate is 0; None when not estimated."""
        if self._p < 4:
            return None
        rows = self.parameter_history
        m = rows[:, :1]
        return np.divide(rows[:, 1:4], m, out=np.zeros_like(rows[:, 1:4]), where=m > 0)

    @property
    def inertia_history(self) -> np.ndarray | None:
        """The rotational inertia estimate [kg m^2] per sample about the estimated centre of
        mass (the origin where the mass is 0), frame axes, shape (samples, 3, 3); None when
        not estimated."""
        if self._p != INERTIA_COLUMNS:
            return None
        return _about_com(self.parameter_history[:, :INERTIA_COLUMNS])

    @property
    def friction_history(self) -> np.ndarray | None:
        """The friction estimate per sample, shape (samples, 2, n): viscous [N m s/rad], then
        Coulomb [N m]; None when not estimated."""
        if not self.estimates_friction:
            return None
        n, p = self.robot.nv, self._p
        return self.parameter_history[:, p:].reshape(-1, 2, n)
