"""Adaptive tracking laws: the mass of an unknown payload at a frame, estimated online.

The laws are built on the NOMINAL robot; the plant may carry a point mass ``m`` [kg] at one
frame (:func:`sfc_pin.model.mismatch.with_payload`). Rigid-body dynamics are linear in that
mass: with ``J(q)`` the frame's linear Jacobian in LOCAL_WORLD_ALIGNED axes (3 x nv, [m/rad]
or dimensionless for a prismatic joint), ``dJ = dJ/dt`` evaluated at ``(q, v)`` and ``g0``
the gravity vector (``model.gravity.linear``, [m/s^2]),

    M_p = M + m J'J,   C_p(q, v) = C(q, v) + m J' dJ,   g_p = g - m J' g0,

and ``C`` here is the Christoffel matrix (Pinocchio's ``computeCoriolisMatrix`` is that one),
so ``d/dt M_p - 2 C_p`` is skew. The payload's Slotine-Li regressor is

    Y(q, v, v_r, a_r) = J' (J a_r + dJ v_r - g0)   [N m / kg] (or [N / kg]),

with ``M_p a_r + C_p v_r + g_p = M a_r + C v_r + g + m Y`` exactly; at ``v_r = v`` and
``a_r = a`` it is the torque a unit point mass adds to RNEA.

- :class:`AdaptiveComputedTorqueController` (``ctc-adaptive``): Slotine and Li's adaptive
  law for that one parameter; its Lyapunov function decreases along every solution
  (proof in the class docstring);
- :class:`AdaptiveSFCController` (``sfc-adaptive``): the paper's law (2) on the model with
  the estimated payload, and a certainty-equivalence update of the estimate; what is and is
  not proven is stated in the class docstring.

Both integrate the estimate once per control sample (explicit Euler over the sample period
given to :meth:`reset`) and project it onto ``mass_bounds``. Neither knows the actuator
clip: by default the estimate is frozen at a sample whose commanded torque exceeds the
model's effort limit on some joint (the derivation assumes the torque is applied);
``freeze_when_saturated=False`` updates regardless.

Under measurement noise (the law told ``noise``, a
:class:`sfc_pin.control.noise.SensorNoise`: the sensor's quantisation step [rad], sample
period [s] and the steady-state errors they leave): ``dead_zone`` [rad/s] stops the update
while ``|s|`` is below it, by default :data:`DEAD_ZONE_SIGMAS` times the noise's share of
``|s|`` (:func:`noise_dead_zone`); ``leakage`` [1/s] adds ``-leakage (m_hat - initial_mass)``
to the update (sigma-modification), by default :data:`LEAKAGE_SHARE` of the adaptation rate;
and the default gain is divided by ``1 + sigma_s / NOISE_HALF_GAIN``
(:func:`noise_gain_factor`). Without noise all three are as before (0, 0, the noiseless gain).

What is proven: the projection keeps ``m_hat`` within ``mass_bounds`` whatever the noise;
for ``ctc-adaptive`` with a bounded disturbance ``d`` in the torque (noise, friction) and the
dead zone or the leakage on, ``V`` of the class docstring satisfies ``V' <= -kd s'Ms + |s||d|
- leakage m~ (m_hat - m0) / gamma``, so ``s`` and ``m~`` are uniformly ultimately bounded
(Ioannou and Sun, Robust Adaptive Control, ch. 8), with a bound that grows with ``|d|``. Not
proven: that the estimate converges to the payload under noise (the regressor uses the
measured velocity, so noise correlated with ``s`` biases it: measured +4 to +9 % at 4096
counts), anything for ``sfc-adaptive`` beyond the projection's bound, the sampled and clipped
loop.

Default adaptation gain: ``gamma = None`` picks ``gamma`` [kg s^2 / m^2] so that the estimate
error decays at about :data:`DEFAULT_ADAPTATION_RATE` (``ctc-adaptive``) or
:data:`DEFAULT_SFC_ADAPTATION_RATE` (``sfc-adaptive``) [1/s] under gravity alone (see
:func:`adaptation_gain`), which makes the default independent of the robot's size: the same
defaults serve the UR5, the Panda and the package's arm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import partial

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.control.baselines import bank_gains
from sfc_pin.control.design import DEFAULT_OMEGA
from sfc_pin.control.laws import SFCTrackingController, TrackingController, _gains
from sfc_pin.control.noise import SensorNoise
from sfc_pin.control.payload_terms import payload_step, slotine_inputs, slotine_torque
from sfc_pin.errors import InputError, SettingsError, UnknownNameError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.frames import frame_id
from sfc_pin.model.mismatch import frame_names, tip_frame
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import default_start

__all__ = ["DEAD_ZONE_SIGMAS", "DEFAULT_ADAPTATION_RATE", "DEFAULT_KD", "DEFAULT_LAMBDA",
           "DEFAULT_SFC_ADAPTATION_RATE", "LEAKAGE_SHARE", "NOISE_HALF_GAIN",
           "AdaptiveComputedTorqueController", "AdaptiveSFCController", "adaptation_gain",
           "noise_dead_zone", "noise_gain_factor", "payload_regressor", "sliding_noise"]

#: Default Lambda of ``ctc-adaptive`` [1/s]: with ``kd`` the law's outer loop is the PD
#: ``Kp = lam kd``, ``Kv = lam + kd`` (900 1/s^2 and 60 1/s, the ``ctc`` defaults).
DEFAULT_LAMBDA = DEFAULT_OMEGA
#: Default damping rate of ``ctc-adaptive`` [1/s]: ``K_D(q) = kd M(q)`` [N m s/rad].
DEFAULT_KD = DEFAULT_OMEGA
#: Rate [1/s] at which ``ctc-adaptive``'s default gain makes the estimate error decay under
#: gravity alone (:func:`adaptation_gain`; measured 1.6 1/s on the Panda with 3 kg).
DEFAULT_ADAPTATION_RATE = 2.0
#: The same for ``sfc-adaptive`` [1/s]. Its payload error acts through the TRUE inverse
#: inertia (``e'' = -Phi - M_p^-1 Y m~``), which the payload itself lowers along ``J``, so its
#: actual rate is below this one (about a quarter with 3 kg on the Panda, measured 0.5 1/s
#: when asked for 2); 6 brings it near ``ctc-adaptive``'s.
DEFAULT_SFC_ADAPTATION_RATE = 6.0
#: How many standard deviations of the sliding variable's measurement noise the automatic
#: dead zone spans (:func:`noise_dead_zone`).
DEAD_ZONE_SIGMAS = 1.0
#: The leakage rate [1/s] of the estimate towards ``initial_mass`` as a share of the
#: adaptation rate, when the law is told a sensor noise: the leak alone biases the converged
#: estimate by about this share of the payload.
LEAKAGE_SHARE = 0.01
#: The sliding-variable noise [rad/s] at which the automatic gain is halved
#: (:func:`noise_gain_factor`): 4096 counts at 1 ms leave about 0.16 rad/s on the UR5.
NOISE_HALF_GAIN = 0.5


def payload_regressor(robot: Robot, frame: str, q: npt.ArrayLike, v: npt.ArrayLike,
                      v_r: npt.ArrayLike, a_r: npt.ArrayLike) -> np.ndarray:
    """The payload's Slotine-Li regressor ``J' (J a_r + dJ(q, v) v_r - g0)`` [N m / kg], size
    nv, from the frame's Jacobian and its time variation (NumPy reference of the laws' fast
    path; a new Pinocchio data each call).

    Args:
        robot: The nominal robot.
        frame: Name of the frame the point mass sits at (its origin).
        q: Configuration (size nq).
        v: Velocity [rad/s] at which dJ is evaluated (size nv).
        v_r: Reference velocity [rad/s] (size nv).
        a_r: Reference acceleration [rad/s^2] (size nv).
    """
    model = robot.model
    fid = _frame_id(robot, frame)
    data = model.createData()
    qa = np.asarray(q, dtype=float)
    pin.computeJointJacobiansTimeVariation(model, data, qa, np.asarray(v, dtype=float))
    pin.updateFramePlacements(model, data)
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    djac = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    w = jac @ np.asarray(a_r, dtype=float) + djac @ np.asarray(v_r, dtype=float) \
        - model.gravity.linear
    return np.asarray(jac.T @ w)


def adaptation_gain(robot: Robot, frame: str, stiffness: npt.ArrayLike,
                    rate: float = DEFAULT_ADAPTATION_RATE) -> float:
    """The adaptation gain gamma [kg s^2 / m^2] that makes the estimate error decay at about
    ``rate`` [1/s] under gravity alone.

    Near a slowly varying configuration the closed loops reduce to ``s ~ -M^-1 Y m~ / k``
    (``k`` [1/s] the loop's stiffness per unit of s: ``kd`` for ``ctc-adaptive``,
    ``Kp / Lambda`` for ``sfc-adaptive``), so ``m~' ~ -gamma (Y' M^-1 Y / k) m~``. With
    ``Y ~ -J' g0`` and the gravity direction averaged, ``Y' M^-1 Y ~ |g0|^2 tr(J M^-1 J')/3``,
    evaluated at the robot's default start (:func:`sfc_pin.model.trajectory.default_start`):
    ``gamma = rate k / (|g0|^2 tr(J M^-1 J') / 3)`` with ``k`` the mean of ``stiffness``.

    Raises:
        SettingsError: the frame does not move with the joints (its mass cannot be estimated),
            or a rate or stiffness that is not positive.
    """
    if not _is_number(rate) or not (np.isfinite(rate) and rate > 0):
        raise SettingsError(f"adaptation rate: expected a positive number [1/s], got {rate}",
                            field="rate", value=rate)
    k = np.asarray(stiffness, dtype=float)
    if k.size == 0 or not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise SettingsError(f"stiffness: expected positive rates [1/s], got {k.tolist()}",
                            field="stiffness", value=k.tolist())
    model = robot.model
    fid = _frame_id(robot, frame)
    data = model.createData()
    q = robot.configuration(default_start(robot))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    inertia = pin.crba(model, data, q)
    mobility = float(np.trace(jac @ np.linalg.solve(inertia, jac.T))) / 3.0  # [1/kg]
    g2 = float(model.gravity.linear @ model.gravity.linear)
    if not mobility > 1e-12 or not g2 > 0:
        raise SettingsError(f"frame {frame!r}: it does not move with the joints of robot "
                            f"{robot.name!r} (or the model has no gravity), so the automatic "
                            "adaptation gain is undefined; give gamma", field="gamma", value=None)
    return float(rate * float(np.mean(k)) / (g2 * mobility))


def sliding_noise(noise: SensorNoise, lam: npt.ArrayLike) -> float:
    """The standard deviation [rad/s] of the Euclidean norm's worth of measurement noise in
    the sliding variable ``s = e' + Lambda e``: per joint ``sigma_v^2 + Lambda_j^2 sigma_p^2``
    (position and velocity errors taken as independent), summed over the joints, square
    root. ``lam`` [1/s] one per joint."""
    lam2 = np.asarray(lam, dtype=float) ** 2
    return float(np.sqrt(np.sum(noise.velocity_std**2 + lam2 * noise.position_std**2)))


def noise_dead_zone(noise: SensorNoise | None, lam: npt.ArrayLike) -> float:
    """The automatic dead zone [rad/s]: :data:`DEAD_ZONE_SIGMAS` times
    :func:`sliding_noise`, below which ``|s|`` is taken for noise; 0 without noise."""
    return 0.0 if noise is None else DEAD_ZONE_SIGMAS * sliding_noise(noise, lam)


def noise_gain_factor(noise: SensorNoise | None, lam: npt.ArrayLike) -> float:
    """What the automatic adaptation gain is multiplied by under measurement noise,
    ``1 / (1 + sigma_s / NOISE_HALF_GAIN)`` with ``sigma_s`` [rad/s] the
    :func:`sliding_noise` (1 without noise): the noisier ``s``, the slower the estimate, so
    that the noise it integrates moves it less."""
    return 1.0 if noise is None else 1.0 / (1.0 + sliding_noise(noise, lam) / NOISE_HALF_GAIN)


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def _frame_id(robot: Robot, frame: str) -> int:
    known = frame_names(robot)
    if not isinstance(frame, str) or frame not in known or not robot.model.existFrame(frame):
        raise UnknownNameError(f"payload frame {frame!r} not found on robot {robot.name!r}; "
                               f"frames carried by a joint are: {', '.join(known)}",
                               field="frame", value=frame, known=known)
    return frame_id(robot.model, frame)


def _point_inertias(robot: Robot, fid: int, mass: float = 1.0) -> list[pin.Inertia]:
    """Inertias of a model whose only mass is ``mass`` [kg] at the origin of frame ``fid``."""
    model = robot.model
    f = model.frames[fid]
    out = [pin.Inertia.Zero() for _ in range(model.njoints)]
    out[f.parentJoint] = pin.Inertia(mass, np.array(f.placement.translation), np.zeros((3, 3)))
    return out


def _stacked(model: pin.Model, copies: Sequence[tuple[Sequence[pin.Inertia], np.ndarray]]
             ) -> pin.Model:
    """One model holding independent copies of ``model``'s kinematic tree, each with its own
    inertias and armature: one RNEA call on it evaluates every copy (copy k's configuration,
    velocity and torque are the k-th blocks of nq and nv entries)."""
    out = pin.Model()
    out.gravity = model.gravity
    armature = []
    for k, (inertias, arm) in enumerate(copies):
        ids = {0: 0}
        for i in range(1, model.njoints):
            jid = out.addJoint(ids[model.parents[i]], model.joints[i], model.jointPlacements[i],
                               f"copy{k}/{model.names[i]}")
            out.inertias[jid] = inertias[i]  # as is: appending would merge it with a zero
            ids[i] = jid
            if (out.joints[jid].idx_q - k * model.nq != model.joints[i].idx_q
                    or out.joints[jid].idx_v - k * model.nv != model.joints[i].idx_v):
                raise AssertionError("stacked model: joint order differs from the model's")
        armature.append(np.asarray(arm, dtype=float))
    out.armature = np.concatenate(armature)
    return out


class _PayloadEstimate:
    """State and rules shared by the adaptive laws: frame, gain, bounds, the estimate and its
    per-sample history (a mixin of a TrackingController)."""

    robot: Robot
    model: pin.Model
    frame: str
    gamma: float
    mass_bounds: tuple[float, float]
    initial_mass: float
    freeze_when_saturated: bool
    dead_zone: float
    leakage: float
    lam: np.ndarray

    def _init_estimate(self, robot: Robot, frame: str | None, gamma: float | None,
                       stiffness: np.ndarray, rate: float,
                       mass_bounds: tuple[float, float] | None,
                       initial_mass: float, freeze_when_saturated: bool,
                       dead_zone: float | None, leakage: float | None,
                       noise: SensorNoise | None) -> None:
        self.frame = tip_frame(robot) if frame is None else frame
        self._fid = _frame_id(robot, self.frame)
        if noise is not None and not isinstance(noise, SensorNoise):
            raise SettingsError(f"noise: expected a SensorNoise or None, got {noise!r}",
                                field="noise", value=noise)
        #: The sensor noise the defaults were sized for (None: exact measurements).
        self.noise = noise
        if gamma is None:
            gamma = adaptation_gain(robot, self.frame, stiffness, rate) \
                * noise_gain_factor(noise, self.lam)
        if not _is_number(gamma) or not (np.isfinite(gamma) and gamma >= 0):
            raise SettingsError(f"gamma: expected a finite adaptation gain >= 0 [kg s^2/m^2], got "
                                f"{gamma!r}", field="gamma", value=gamma)
        self.gamma = float(gamma)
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
        if not _is_number(initial_mass) or not (np.isfinite(initial_mass)
                                                 and lo <= initial_mass <= hi):
            raise SettingsError(f"initial_mass: expected a number within mass_bounds "
                                f"[{lo:g}, {hi:g}] kg, got {initial_mass!r}", field="initial_mass",
                                value=initial_mass)
        self.initial_mass = float(initial_mass)
        if dead_zone is None:
            dead_zone = noise_dead_zone(noise, self.lam)
        if not _is_number(dead_zone) or not (np.isfinite(dead_zone) and dead_zone >= 0):
            raise SettingsError(f"dead_zone: expected a finite number >= 0 [rad/s], got "
                                f"{dead_zone!r}", field="dead_zone", value=dead_zone)
        self.dead_zone = float(dead_zone)
        if leakage is None:
            leakage = 0.0 if noise is None else LEAKAGE_SHARE * rate
        if not _is_number(leakage) or not (np.isfinite(leakage) and leakage >= 0):
            raise SettingsError(f"leakage: expected a finite rate >= 0 [1/s], got {leakage!r}",
                                field="leakage", value=leakage)
        self.leakage = float(leakage)
        self.freeze_when_saturated = bool(freeze_when_saturated)
        self._limit = np.ascontiguousarray(robot.effort_limit, dtype=float)
        self._unit = _point_inertias(robot, self._fid)
        self._mass = self.initial_mass
        self._gain_dt = 0.0  # gamma * dt; 0 until reset() gives the sample period
        self._leak_dt = 0.0  # leakage * dt
        self._history: list[float] = []
        #: Samples since the last reset whose update was skipped because the commanded
        #: torque exceeded the effort limit (freeze_when_saturated).
        self.saturated_samples = 0

    def reset(self, dt: float) -> None:
        """Start a run sampled every ``dt`` [s] (> 0): the estimate returns to
        ``initial_mass`` and the history is cleared. Until the first reset the estimate is
        not updated (the law knows no sample period)."""
        if not _is_number(dt) or not (np.isfinite(dt) and dt > 0):
            raise InputError(f"reset: dt: expected a positive sample period [s], got {dt!r}",
                             field="dt", value=dt)
        self._gain_dt = self.gamma * float(dt)
        self._leak_dt = self.leakage * float(dt)
        self._history = []
        self.saturated_samples = 0
        self._mass = self.initial_mass

    def _update(self, m: float, ys: float, ss: float, clipped: int) -> None:
        """Record the estimate ``m`` [kg] a sample used, then the Euler step of
        ``m' = gamma Y's - leakage (m - initial_mass)`` projected onto the bounds, unless
        frozen: ``clipped > 0`` (the torque clip's verdict) with freeze_when_saturated, or
        ``ss = |s|^2`` below the dead zone's square."""
        self._history.append(m)
        if self.freeze_when_saturated and clipped > 0:
            self.saturated_samples += 1
        elif not self.dead_zone or ss >= self.dead_zone * self.dead_zone:
            lo, hi = self.mass_bounds
            step = self._gain_dt * ys - self._leak_dt * (m - self.initial_mass)
            self._mass = min(max(m + step, lo), hi)

    @property
    def estimate(self) -> float:
        """The current payload estimate [kg] (the one the next sample uses)."""
        return self._mass

    @property
    def history(self) -> np.ndarray:
        """The estimate [kg] each sample's torque used since the last reset, one per call of
        :meth:`torque` (a new array)."""
        return np.array(self._history, dtype=float)

    def regressor(self, q: npt.ArrayLike, v: npt.ArrayLike, v_r: npt.ArrayLike,
                  a_r: npt.ArrayLike) -> np.ndarray:
        """The payload's Slotine-Li regressor at this law's frame [N m / kg]
        (:func:`payload_regressor`)."""
        return payload_regressor(self.robot, self.frame, q, v, v_r, a_r)


class AdaptiveComputedTorqueController(_PayloadEstimate, TrackingController):
    """Slotine and Li's adaptive law for the mass of a payload at a frame (``ctc-adaptive``).

    With ``e = q_d - q`` (``pin.difference``), ``e' = v_d - v``, ``Lambda = lam``,

        s = e' + Lambda e,  v_r = v_d + Lambda e,  a_r = a_d + Lambda e',
        tau = M(q) a_r + C(q, v) v_r + g(q) + m_hat Y(q, v, v_r, a_r) + K_D(q) s,
        m_hat' = gamma Y(q, v, v_r, a_r)' s   (projected onto mass_bounds),

    ``M, C, g`` the nominal model's (``C`` Christoffel), ``Y`` the payload regressor (module
    docstring) and ``K_D(q) = kd M(q)``: the damping scales with the robot's inertia, so
    one default fits any robot, and in the error it is the PD outer loop
    ``a_d + kd Lambda e + (kd + Lambda) e'`` (:meth:`feedback`).

    Proof (payload-only mismatch, no friction, the torque applied as computed, continuous
    time). The plant obeys ``M_p q'' + C_p v + g_p = tau``; since ``v = v_r - s`` and
    ``q'' = a_r - s'``, ``M_p s' = M_p a_r + C_p v_r + g_p - C_p s - tau
    = -m~ Y - C_p s - K_D s`` with ``m~ = m_hat - m``. For
    ``V = 1/2 s' M_p s + m~^2 / (2 gamma)``,
    ``V' = s' M_p s' + 1/2 s' (d/dt M_p) s + m~ m_hat' / gamma
    = -s' K_D s + m~ (m_hat' / gamma - Y's) = -kd s' M s <= 0``
    (skew ``d/dt M_p - 2 C_p``; the update cancels the cross term: with s = e' + Lambda e
    defined from ``e = q_d - q`` the sign is ``+gamma Y's``, the textbook ``-Gamma Y's``
    being for ``s`` built from ``q - q_d``). So ``s``, ``m~`` stay bounded, ``s -> 0``
    (Barbalat, bounded desired motion) and then ``e -> 0``; the estimate converges to ``m``
    when the motion excites ``Y`` (gravity alone does, wherever ``J' g0 != 0``). The
    projection keeps ``V'`` <= 0 when ``m`` lies within the bounds. Sampled at 1 ms, ``V``
    still decreases up to a small discretisation error (``tests/test_adaptive.py``).

    Fast path: ``C(q, v) w`` with the Christoffel ``C`` is symmetric bilinear in ``(v, w)``,
    so ``M a_r + C(v) v_r + g = 2 RNEA(q, v + v_r/8, a_r/2) - RNEA(q, sqrt 2 (v - v_r/8), 0)``
    (exactly; ``K_D s`` is folded into the first acceleration), and the same two
    evaluations of a model whose only mass is 1 kg at the frame give ``Y``. The four RNEA
    run in ONE Pinocchio call on a model stacking four copies of the robot (nominal, 1 kg,
    nominal, -1/2 kg, so that ``Y = 2 RNEA_B + 2 RNEA_D``); one kernel call writes its inputs
    and one more gives ``tau`` and ``Y's`` from its result
    (:mod:`sfc_pin.control.payload_terms`).

    Args:
        robot: The nominal robot model (no payload).
        frame: Frame whose origin carries the payload; default the robot's tip
            (:func:`sfc_pin.model.mismatch.tip_frame`).
        lam: Lambda [1/s], a scalar or one per joint, positive (default 30).
        kd: Damping rate [1/s] of ``K_D(q) = kd M(q)`` [N m s/rad], one positive number
            (default 30; an array of equal values is accepted, not different ones: ``K_D``
            must stay symmetric positive definite).
        gamma: Adaptation gain [kg s^2 / m^2], >= 0 (0: a fixed estimate); None for
            :func:`adaptation_gain` with stiffness ``kd``.
        mass_bounds: (low, high) [kg] the estimate is projected onto; default
            (0, the robot's total mass).
        initial_mass: Estimate at the start of a run [kg], within the bounds.
        freeze_when_saturated: Skip the update at samples whose commanded torque exceeds
            the robot's effort limit on some joint.
        dead_zone: Skip the update while ``|s| <`` this [rad/s] (0: never); None for
            :func:`noise_dead_zone` of ``noise`` (0 without).
        leakage: Sigma-modification rate [1/s], >= 0; None for :data:`LEAKAGE_SHARE` of the
            adaptation rate with ``noise``, 0 without.
        noise: The sensor's noise the defaults are sized for; None for exact measurements.

    Raises:
        SettingsError: a gain, bound or initial mass that is not valid (``field`` names it).
        UnknownNameError: a payload frame the robot does not have.
    """

    def __init__(self, robot: Robot, *, frame: str | None = None,
                 lam: npt.ArrayLike = DEFAULT_LAMBDA, kd: npt.ArrayLike = DEFAULT_KD,
                 gamma: float | None = None, mass_bounds: tuple[float, float] | None = None,
                 initial_mass: float = 0.0, freeze_when_saturated: bool = True,
                 dead_zone: float | None = None, leakage: float | None = None,
                 noise: SensorNoise | None = None) -> None:
        TrackingController.__init__(self, robot)
        self.lam = _gains("lam", lam, robot)
        self.kd = _gains("kd", kd, robot)
        if np.ptp(self.kd) > 0:
            raise SettingsError("kd: one rate for every joint is supported (K_D = kd M(q) must "
                                f"stay symmetric), got {self.kd.tolist()}", field="kd",
                                value=self.kd.tolist())
        self._init_estimate(robot, frame, gamma, self.kd, DEFAULT_ADAPTATION_RATE, mass_bounds,
                            initial_mass, freeze_when_saturated, dead_zone, leakage, noise)
        n, nq = robot.nv, robot.nq
        nominal = (list(self.model.inertias), np.asarray(self.model.armature))
        unit = (self._unit, np.zeros(n))
        half = (_point_inertias(robot, self._fid, -0.5), np.zeros(n))
        # copies A, C: the nominal robot; B: 1 kg at the frame, D: -1/2 kg there (nothing
        # else), so that Y = 2 B + 2 D
        self._stack = _stacked(self.model, [nominal, unit, nominal, half])
        self._stack_data = self._stack.createData()
        #: Whether e = q_d - q (every joint's configuration is its coordinate: nq = nv).
        self._euclidean = nq == n
        q4, v4, a4, self._s = np.empty(4 * nq), np.empty(4 * n), np.empty(4 * n), np.empty(n)
        self._inputs = partial(slotine_inputs, q4, v4, a4, self._s, self.lam, self.kd,
                               int(self._euclidean))
        self._rnea = partial(pin.rnea, self._stack, self._stack_data, q4, v4, a4)
        self._terms = partial(slotine_torque, self._s, self._limit)
        self._n = n

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """``kd Lambda e + (kd + Lambda) e'`` [rad/s^2]: the outer loop of the law, exact
        with the payload known (``torque`` adds ``C(q, v) s`` and the payload terms, which
        the error alone does not determine)."""
        return self.kd * self.lam * e + (self.kd + self.lam) * de

    def torque(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
               a_d: np.ndarray) -> np.ndarray:
        """Joint torques [N m] of the adaptive law (a new array, size nv), then one update
        of the estimate (recorded in :attr:`history`). Same arguments and errors as
        :meth:`TrackingController.torque`."""
        m = self._mass
        try:
            if q.shape != self._q_shape or q_d.shape != self._q_shape:
                raise ValueError("q, q_d: wrong shape")
            self._inputs(q, q_d if self._euclidean else pin.difference(self.model, q, q_d),
                         v, v_d, a_d)
            r = self._rnea()
            ys, ss, clipped = self._terms(r, m)
        except (AttributeError, TypeError, ValueError) as exc:
            return self._refused(exc, q, v, q_d, v_d, a_d)
        if not math.isfinite(ys):
            raise self._bad_input(q, v, q_d, v_d, a_d)
        self._update(m, ys, ss, clipped)
        return r[:self._n]


class AdaptiveSFCController(_PayloadEstimate, SFCTrackingController):
    """The paper's law (2) on the model with an estimated payload (``sfc-adaptive``).

        tau = M_hat(q) [a_d + Phi(e, e')] + C_hat(q, v) v + g_hat(q)
            = RNEA_nominal(q, v, a) + m_hat Y(q, v, v, a),   a = a_d + Phi(e, e'),
        m_hat' = gamma Y(q, v, v, a)' sat(s),   s = e' + Lambda e   (projected onto
        mass_bounds),

    ``Lambda = Kv / 2`` per joint from the bank's near-origin gains
    (:func:`sfc_pin.control.baselines.bank_gains`) unless ``lam`` is given, and ``sat``
    clips each ``s_j`` to ``+/-(p1_rate + Lambda p1_error)``, its largest value inside the
    bank's innermost cell (where ``Phi`` is the PD below). With the payload known and fixed
    (``initial_mass = m``, ``gamma = 0``) the torque IS the paper's law on the true robot.

    What is proven and what is not:

    - proven (the paper): with the model exact, ``V(e, e')`` of eq. (5)
      (:class:`sfc_pin.fuzzy.lyapunov.LyapunovFunction`) decreases along the closed loop and
      the errors converge to zero; that covers this law with ``m_hat = m``;
    - the adaptive part is a certainty-equivalence extension, not covered by a proof. The
      closed loop is ``e'' = -Phi(e, e') - M_p^-1 Y m~`` (``m~ = m_hat - m``). Inside the
      innermost cell ``Phi`` is the PD ``Kp e + Kv e'``, and per joint
      ``s = H(p) [-(M_p^-1 Y m~)_j]`` with ``H(p) = (p + Lambda) / (p^2 + Kv p + Kp)``,
      strictly positive real for ``0 < Lambda < Kv`` (hence ``Kv / 2``; for a critically
      damped joint it is the double root, ``s' + Lambda s = -(M_p^-1 Y m~)_j``). When every
      joint has the same ``H`` and ``q`` varies slowly, ``m~' ~ -gamma H(p)[Y' M_p^-1 Y m~]``
      with ``Y' M_p^-1 Y > 0``: a positive real loop, so the estimate converges (the sign
      ``+gamma`` is the one that makes it so with ``e = q_d - q``). Outside the cell
      (``Phi`` saturates, the loop gain is no longer ``Kp``) the argument is void and ``sat``
      bounds the update instead: without it a large start error on the UR5 drove the
      estimate from bound to bound. Joints with different ``H``, fast motion or clipped
      torques are not covered either; ``tests/test_adaptive.py`` measures ``V`` of eq. (5)
      along runs instead of claiming it.

    Args:
        robot: The nominal robot model (no payload).
        bank: One sectorial fuzzy controller per joint, in the robot's joint order.
        frame: Frame whose origin carries the payload; default the robot's tip.
        lam: Lambda [1/s] of the sliding variable, a scalar or one per joint, positive;
            None for half the bank's near-origin ``Kv``.
        gamma: Adaptation gain [kg s^2 / m^2], >= 0; None for :func:`adaptation_gain` with
            stiffness ``Kp / Lambda`` and :data:`DEFAULT_SFC_ADAPTATION_RATE`.
        mass_bounds, initial_mass, freeze_when_saturated, dead_zone, leakage, noise: as for
            :class:`AdaptiveComputedTorqueController` (the dead zone applies to ``sat(s)``).

    Raises:
        SettingsError: the bank's size differs from the robot's, or a gain, bound or initial
            mass that is not valid.
        UnknownNameError: a payload frame the robot does not have.
    """

    def __init__(self, robot: Robot, bank: SectorialFuzzyBank, *, frame: str | None = None,
                 lam: npt.ArrayLike | None = None, gamma: float | None = None,
                 mass_bounds: tuple[float, float] | None = None, initial_mass: float = 0.0,
                 freeze_when_saturated: bool = True, dead_zone: float | None = None,
                 leakage: float | None = None, noise: SensorNoise | None = None) -> None:
        SFCTrackingController.__init__(self, robot, bank)
        kp, kv, _ = bank_gains(bank)
        self.lam = _gains("lam", 0.5 * kv if lam is None else lam, robot)
        self._init_estimate(robot, frame, gamma, kp / self.lam, DEFAULT_SFC_ADAPTATION_RATE,
                            mass_bounds, initial_mass, freeze_when_saturated, dead_zone,
                            leakage, noise)
        model, n = self.model, robot.nv
        self._unit_model = pin.Model(model)
        for i in range(model.njoints):
            self._unit_model.inertias[i] = self._unit[i]
        self._unit_model.armature = np.zeros(n)
        self._unit_data = self._unit_model.createData()
        #: The bound of sat(s) per joint [rad/s]: s at the corner of the innermost cell.
        self.sliding_bound = np.array([p.error_rate[0] for p in bank.partitions]) \
            + self.lam * np.array([p.error[0] for p in bank.partitions])
        self.sliding_bound.flags.writeable = False
        #: ``payload_terms(tau, y, e, v, v_d, m) -> (y's, s's, clipped)``: sat(s) into
        #: ``self._s_sat`` and ``tau += m y`` in place (:func:`payload_step_numpy`).
        self._s_sat = np.empty(n)
        self._payload_terms = partial(payload_step, self._s_sat, self.lam, self.sliding_bound,
                                      self._limit)

    def torque(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
               a_d: np.ndarray) -> np.ndarray:
        """Joint torques [N m] of the law on the estimated model (a new array, size nv), then
        one update of the estimate (recorded in :attr:`history`). Same arguments and errors
        as :meth:`TrackingController.torque`."""
        m = self._mass
        try:
            if q.shape != self._q_shape or q_d.shape != self._q_shape:
                raise ValueError("q, q_d: wrong shape")
            e = pin.difference(self.model, q, q_d)
            a = self._outer(e, v, v_d, a_d)
            tau = pin.rnea(self.model, self.data, q, v, a)
            y = pin.rnea(self._unit_model, self._unit_data, q, v, a)
            ys, ss, clipped = self._payload_terms(tau, y, e, v, v_d, m)
        except (AttributeError, TypeError, ValueError) as exc:
            return self._refused(exc, q, v, q_d, v_d, a_d)
        if not math.isfinite(ys):
            raise self._bad_input(q, v, q_d, v_d, a_d)
        self._update(m, ys, ss, clipped)
        return tau

