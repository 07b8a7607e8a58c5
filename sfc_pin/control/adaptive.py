"""Adaptive tracking laws: an unknown payload at a frame (its mass, and its centre of mass if
asked) and each joint's friction, estimated online
(:mod:`sfc_pin.control.parameter_estimate` holds the parameters, their gains and bounds).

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
given to :meth:`reset`) and project it onto its bounded set (``mass_bounds``, the friction's
bounds, the centre of mass's radius). Neither knows the actuator
clip: by default the estimate is frozen at a sample whose commanded torque exceeds the
model's effort limit on some joint (the derivation assumes the torque is applied);
``freeze_when_saturated=False`` updates regardless.

Under measurement noise (the law told ``noise``, a
:class:`sfc_pin.control.noise.SensorNoise`: the sensor's quantisation step [rad], sample
period [s] and the steady-state errors they leave): ``dead_zone`` [rad/s] stops the update
while ``|s|`` is below it, by default :data:`DEAD_ZONE_SIGMAS` times the noise's share of
``|s|`` (:func:`noise_dead_zone`); ``leakage`` [1/s] adds ``-leakage (m_hat - initial_mass)``
to the update (sigma-modification), by default :data:`LEAKAGE_SHARE` of the adaptation rate;
and the default gains are divided by ``1 + sigma_s / NOISE_HALF_GAIN`` (``ctc-adaptive``) or
by ``1 + (sigma_s / SFC_NOISE_HALF_GAIN)^4`` (``sfc-adaptive``, whose estimates the coarser
noise otherwise ran from bound to bound) (:func:`noise_gain_factor`); ``ctc-adaptive``'s
default Lambda and kd are lowered by :func:`noise_rate_factor` (its feedback passes the
velocity noise to the torque). Without noise all are as before (0, 0, the noiseless gains
and rates).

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

from collections.abc import Sequence
from functools import partial

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.control.baselines import bank_gains
from sfc_pin.control.design import DEFAULT_OMEGA
from sfc_pin.control.laws import LawOptions, SFCTrackingController, TrackingController, _gains
from sfc_pin.control.noise import SensorNoise
from sfc_pin.control.parameter_estimate import (
    DEAD_ZONE_SIGMAS,
    DEFAULT_COM_RADIUS,
    FRICTION_SIGN_VELOCITY,
    LEAKAGE_SHARE,
    NOISE_HALF_GAIN,
    SFC_NOISE_GAIN_POWER,
    SFC_NOISE_HALF_GAIN,
    ParameterEstimator,
    adaptation_gain,
    column_inertia,
    column_parameters,
    noise_dead_zone,
    noise_gain_factor,
    sliding_noise,
)
from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.robot import Robot

__all__ = ["DEAD_ZONE_SIGMAS", "DEFAULT_ADAPTATION_RATE", "DEFAULT_KD", "DEFAULT_LAMBDA",
           "DEFAULT_SFC_ADAPTATION_RATE", "LEAKAGE_SHARE", "NOISE_HALF_GAIN", "NOISE_HALF_RATE",
           "AdaptiveComputedTorqueController", "AdaptiveSFCController", "adaptation_gain",
           "estimate_regressor", "noise_dead_zone", "noise_gain_factor", "noise_rate_factor",
           "payload_regressor", "sliding_noise"]

#: Default Lambda of ``ctc-adaptive`` [1/s]: with ``kd`` the law's outer loop is the PD
#: ``Kp = lam kd``, ``Kv = lam + kd`` (900 1/s^2 and 60 1/s, the ``ctc`` defaults).
DEFAULT_LAMBDA = DEFAULT_OMEGA
#: Default damping rate of ``ctc-adaptive`` [1/s]: ``K_D(q) = kd M(q)`` [N m s/rad].
DEFAULT_KD = DEFAULT_OMEGA
#: The sliding-variable noise [rad/s] (:func:`sliding_noise` at the default Lambda) at which
#: ``ctc-adaptive``'s default Lambda and kd are halved (:func:`noise_rate_factor`). Its
#: feedback passes the measured velocity's noise to the torque as ``M(q) (Lambda + kd)
#: sigma_v``: at 1024 counts with the payload known (no adaptation) the defaults saturated the
#: Panda's light wrist 12.9 % of the samples and the UR5 7.2 %; Lambda = kd = 15 1/s brought
#: both to 1.1 % within 0.8 deg.
NOISE_HALF_RATE = 0.32


def noise_rate_factor(noise: SensorNoise | None, nv: int) -> float:
    """What ``ctc-adaptive``'s default Lambda and kd [1/s] are multiplied by under
    measurement noise: ``1 / (1 + (sigma_s / NOISE_HALF_RATE)^4)``, ``sigma_s`` [rad/s] the
    :func:`sliding_noise` at the default Lambda over ``nv`` joints; 1 without noise (0.92 to
    0.94 at 4096 counts on the UR5 and the Panda, 0.40 to 0.48 at 1024)."""
    if noise is None:
        return 1.0
    sigma = sliding_noise(noise, np.full(nv, DEFAULT_LAMBDA))
    return 1.0 / (1.0 + (sigma / NOISE_HALF_RATE) ** 4)


#: Rate [1/s] at which ``ctc-adaptive``'s default gain makes the estimate error decay under
#: gravity alone (:func:`adaptation_gain`; measured 1.6 1/s on the Panda with 3 kg).
DEFAULT_ADAPTATION_RATE = 2.0
#: The same for ``sfc-adaptive`` [1/s]. Its payload error acts through the TRUE inverse
#: inertia (``e'' = -Phi - M_p^-1 Y m~``), which the payload itself lowers along ``J``, so its
#: actual rate is below this one (about a quarter with 3 kg on the Panda, measured 0.5 1/s
#: when asked for 2); 6 brings it near ``ctc-adaptive``'s.
DEFAULT_SFC_ADAPTATION_RATE = 6.0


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
    fid = robot.frame_id(frame, moving=True, what="payload frame")
    data = model.createData()
    qa = np.asarray(q, dtype=float)
    pin.computeJointJacobiansTimeVariation(model, data, qa, np.asarray(v, dtype=float))
    pin.updateFramePlacements(model, data)
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    djac = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    w = jac @ np.asarray(a_r, dtype=float) + djac @ np.asarray(v_r, dtype=float) \
        - model.gravity.linear
    return np.asarray(jac.T @ w)


def estimate_regressor(robot: Robot, frame: str, q: npt.ArrayLike, v: npt.ArrayLike,
                       v_r: npt.ArrayLike, a_r: npt.ArrayLike, com: npt.ArrayLike = (0, 0, 0),
                       estimate_com: bool = False, estimate_friction: bool = True,
                       width: float = FRICTION_SIGN_VELOCITY,
                       w: npt.ArrayLike | None = None) -> np.ndarray:
    """The regressor of the adaptive laws' parameters, shape (nv, P): the
    payload's columns ``M_k a_r + C_k(q, v) v_r + g_k`` (CRBA, Pinocchio's Coriolis matrix
    and gravity of a model holding only column k's parameters, linearised at ``com`` [m],
    :func:`sfc_pin.control.parameter_estimate.column_parameters`; mass [N m / kg], then the
    first moments [N m / (kg m)]), then per joint ``w_j e_j`` and ``tanh(w_j / width) e_j``
    (friction [N m per N m s/rad] and [1]) at the friction's velocity ``w`` (the laws give
    the desired velocity; default ``v_r``). The NumPy reference of the laws' fast path; new
    Pinocchio data each call.

    Args:
        robot: The nominal robot.
        frame: The payload's frame.
        q: Configuration (size nq).
        v: Measured velocity [rad/s] (C's argument and the friction's).
        v_r: Reference velocity [rad/s] (size nv).
        a_r: Reference acceleration [rad/s^2] (size nv).
        com: Centre of mass [m] the moments' columns are linearised at (frame axes).
        estimate_com: Four payload columns (mass and first moments) instead of one.
        estimate_friction: Append the 2 nv friction columns.
        width: Smooth sign's width [rad/s].
        w: Velocity [rad/s] of the friction columns; None for ``v_r``.
    """
    fid = robot.frame_id(frame, moving=True, what="payload frame")
    qa, va = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    vr, ar = np.asarray(v_r, dtype=float), np.asarray(a_r, dtype=float)
    raw = []
    for inertias, _ in _column_models(robot, fid, column_parameters(com, 4 if estimate_com
                                                                    else 1)):
        model = pin.Model(robot.model)
        for i, inertia in enumerate(inertias):
            model.inertias[i] = inertia
        model.armature = np.zeros(robot.nv)
        data = model.createData()
        mass = pin.crba(model, data, qa)
        mass = np.triu(mass) + np.triu(mass, 1).T
        coriolis = pin.computeCoriolisMatrix(model, data, qa, va)
        raw.append(mass @ ar + coriolis @ vr + pin.computeGeneralizedGravity(model, data, qa))
    cols = [raw[0]] + [col - raw[0] for col in raw[1:]]
    if estimate_friction:
        wa = vr if w is None else np.asarray(w, dtype=float)
        cols += list(np.diag(wa)) + list(np.diag(np.tanh(wa / width)))
    return np.array(cols).T


def _column_models(robot: Robot, fid: int, columns: np.ndarray,
                   scale: float = 1.0) -> list[tuple[list[pin.Inertia], np.ndarray]]:
    """Per payload column (dynamic parameters in the frame's axes, :func:`column_parameters`)
    the inertias and armature of a model whose only inertial parameters are ``scale`` times
    the column's, at the frame's parent joint."""
    model = robot.model
    parent = model.frames[fid].parentJoint
    out = []
    for params in columns:
        inertias = [pin.Inertia.Zero() for _ in range(model.njoints)]
        inertias[parent] = column_inertia(robot, fid, scale * params)
        out.append((inertias, np.zeros(robot.nv)))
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


class AdaptiveComputedTorqueController(ParameterEstimator, TrackingController):
    """Slotine and Li's adaptive law for a payload at a frame and the joints' friction
    (``ctc-adaptive``).

    With ``e = q_d - q`` (``pin.difference``), ``e' = v_d - v``, ``Lambda = lam``,

        s = e' + Lambda e,  v_r = v_d + Lambda e,  a_r = a_d + Lambda e',
        tau = M(q) a_r + C(q, v) v_r + g(q) + Y(q, v, v_r, a_r) theta_hat + K_D(q) s,
        theta_hat' = Gamma Y(q, v, v_r, a_r)' s   (projected onto the bounded set),

    ``M, C, g`` the nominal model's (``C`` Christoffel), ``Y`` the regressor of the estimated
    parameters (:mod:`sfc_pin.control.parameter_estimate`: the payload's mass, its first
    moments if asked, each joint's viscous and Coulomb friction at the desired velocity
    ``v_d``) and
    ``K_D(q) = kd M(q)``: the damping scales with the robot's inertia, so one default fits
    any robot, and in the error it is the PD outer loop ``a_d + kd Lambda e + (kd + Lambda)
    e'`` (:meth:`feedback`).

    Proof (the mismatch within the estimated parameters: a point payload, and a friction
    ``F(v) = fv v + fc tanh(v / width)``; the torque applied as computed, continuous time).
    The plant obeys ``M_p q'' + C_p v + g_p + F(v) = tau``; since ``v = v_r - s`` and
    ``q'' = a_r - s'``, ``M_p s' = -Y theta~ - C_p s - K_D s + d`` with ``theta~ = theta_hat
    - theta`` and ``d = F(v) - F(v_d)``, the friction's columns taken at the desired velocity
    (noise-free, and a stuck joint is still pushed the way it should go). For
    ``V = 1/2 s' M_p s + theta~' Gamma^-1 theta~ / 2``,
    ``V' = -s' K_D s + s'd + theta~' (Gamma^-1 theta_hat' - Y's) = -kd s' M s + s'd``.
    Without friction in the plant ``d = 0`` and ``V' = -kd s' M s <= 0``; with it ``d`` is
    bounded (``|d_j| <= fv_j |e'_j| + 2 fc_j``) and vanishes with ``e'`` away from velocity
    reversals, so ``s`` is ultimately bounded, not proven to vanish; columns at
    ``v_r = v_d + Lambda e`` would make ``s'd`` dissipative, but ``Lambda e`` carries the
    position noise into the columns, which then correlate with ``s`` and drive the estimates
    up
    (skew ``d/dt M_p - 2 C_p``; the update cancels the cross term: with s = e' + Lambda e
    defined from ``e = q_d - q`` the sign is ``+Gamma Y's``, the textbook ``-Gamma Y's``
    being for ``s`` built from ``q - q_d``). So ``s``, ``theta~`` stay bounded, ``s -> 0``
    (Barbalat, bounded desired motion) and then ``e -> 0``; the estimate converges where the
    motion excites ``Y`` (gravity alone excites the mass wherever ``J' g0 != 0``; the friction
    needs motion). The projection (a box for the mass and the friction, diagonal ``Gamma``)
    keeps ``V'`` <= 0 when the truth lies within the bounds; the moments' radial scaling is a
    map into the set, not an orthogonal projection. The first moments enter through columns
    linearised at the estimate's centre of mass (:data:`COM_RELINEARISE`), exact there and not
    covered by the proof elsewhere. The plant's dry friction is a sign with stick and slip,
    not ``tanh``: the difference is a bounded disturbance. Sampled at 1 ms, ``V`` still
    decreases up to a small discretisation error (``tests/test_adaptive.py``).

    Fast path: ``C(q, v) w`` with the Christoffel ``C`` is symmetric bilinear in ``(v, w)``,
    so ``M a_r + C(v) v_r + g = 2 RNEA(q, v + v_r/8, a_r/2) - RNEA(q, sqrt 2 (v - v_r/8), 0)``
    (exactly; ``K_D s`` is folded into the first acceleration), and the same two
    evaluations of a model whose only inertial parameters are a payload column's give that
    column. The RNEA run in ONE Pinocchio call on a model stacking copies of the robot
    (nominal, the p columns, nominal, -1/2 times the p columns, so that ``Y_k = 2 RNEA_B_k +
    2 RNEA_D_k``); one kernel call writes its inputs, one more gives ``tau`` and ``Y's`` from
    its result and a third updates the estimate (:mod:`sfc_pin.control.payload_terms`). The
    friction columns need no RNEA.

    Args:
        robot: The nominal robot model (no payload).
        frame: Frame whose origin carries the payload; default the robot's tip
            (:func:`sfc_pin.model.mismatch.tip_frame`).
        lam: Lambda [1/s], a scalar or one per joint, positive; None for 30 times
            :func:`noise_rate_factor` of ``noise`` (30 without noise).
        kd: Damping rate [1/s] of ``K_D(q) = kd M(q)`` [N m s/rad], one positive number
            (None: as ``lam``; an array of equal values is accepted, not different ones: ``K_D``
            must stay symmetric positive definite).
        gamma: Adaptation gain of the mass [kg s^2 / m^2], >= 0 (0: a fixed mass); None for
            :func:`adaptation_gain` with stiffness ``kd``. The moments' and the friction's
            gains are automatic (:attr:`gains`).
        mass_bounds: (low, high) [kg] the mass estimate is projected onto; default
            (0, the robot's total mass).
        initial_mass: Mass estimate at the start of a run [kg], within the bounds.
        freeze_when_saturated: Skip the update at samples whose commanded torque exceeds
            the robot's effort limit on some joint.
        dead_zone: Skip the update while ``|s| <`` this [rad/s] (0: never); None for
            :func:`noise_dead_zone` of ``noise`` (0 without).
        leakage: Sigma-modification rate [1/s], >= 0; None for :data:`LEAKAGE_SHARE` of the
            adaptation rate with ``noise``, 0 without.
        noise: The sensor's noise the defaults are sized for; None for exact measurements.
        estimate_friction: Estimate each joint's viscous and Coulomb friction (default).
        estimate_com: Estimate the payload's centre of mass too (its first moments; off by
            default: it stacks six more copies of the robot in the RNEA call).
        com_radius: Bound [m] of the centre of mass's distance from the frame's origin.

    Raises:
        SettingsError: a gain, bound or initial mass that is not valid (``field`` names it).
        UnknownNameError: a payload frame the robot does not have.
    """

    name = "ctc-adaptive"
    label = "computed torque, adaptive"
    gains_from = "its own defaults (Lambda = kd = 30 1/s)"

    def __init__(self, robot: Robot, *, frame: str | None = None,
                 lam: npt.ArrayLike | None = None, kd: npt.ArrayLike | None = None,
                 gamma: float | None = None, mass_bounds: tuple[float, float] | None = None,
                 initial_mass: float = 0.0, freeze_when_saturated: bool = True,
                 dead_zone: float | None = None, leakage: float | None = None,
                 noise: SensorNoise | None = None, estimate_friction: bool = True,
                 estimate_com: bool = False, com_radius: float = DEFAULT_COM_RADIUS) -> None:
        TrackingController.__init__(self, robot)
        rates = noise_rate_factor(noise, robot.nv)
        self.lam = _gains("lam", rates * DEFAULT_LAMBDA if lam is None else lam, robot)
        self.kd = _gains("kd", rates * DEFAULT_KD if kd is None else kd, robot)
        if np.ptp(self.kd) > 0:
            raise SettingsError("kd: one rate for every joint is supported (K_D = kd M(q) must "
                                f"stay symmetric), got {self.kd.tolist()}", field="kd",
                                value=self.kd.tolist())
        self._init_estimate(robot, frame, gamma, self.kd, DEFAULT_ADAPTATION_RATE, mass_bounds,
                            initial_mass, freeze_when_saturated, dead_zone, leakage, noise,
                            estimate_friction, estimate_com, com_radius)
        n, nq, p = robot.nv, robot.nq, self._p
        nominal = (list(self.model.inertias), np.asarray(self.model.armature))
        columns = self._columns()
        # copies A, C: the nominal robot; B_k: column k's parameters, D_k: -1/2 times them
        # (nothing else), so that Y_k = 2 B_k + 2 D_k
        self._stack = _stacked(self.model, [nominal, *_column_models(robot, self._fid, columns),
                                            nominal,
                                            *_column_models(robot, self._fid, columns, -0.5)])
        self._stack_data = self._stack.createData()
        #: Whether e = q_d - q (every joint's configuration is its coordinate: nq = nv).
        self._euclidean = nq == n
        copies = 2 * (p + 1)
        q4, v4, a4 = np.empty(copies * nq), np.empty(copies * n), np.empty(copies * n)
        self._s = np.empty(n)
        est = self._bind_estimator(self._s, np.full(n, np.inf), self.kd, int(self._euclidean),
                                   (q4, v4, a4))
        self._inputs, self._terms = est.ctc_inputs, est.ctc_torque
        self._rnea = partial(pin.rnea, self._stack, self._stack_data, q4, v4, a4)
        self._n = n

    @classmethod
    def from_options(cls, robot: Robot, bank: SectorialFuzzyBank,
                     options: LawOptions) -> TrackingController:
        """The law at the options' frame, sized for their noise, estimating what they ask
        (no gains: Lambda and kd are its own, 30 1/s without noise)."""
        options.check_gains(cls)
        return cls(robot, frame=options.frame, noise=options.noise,
                   estimate_friction=options.estimate_friction,
                   estimate_com=options.estimate_com)

    def _set_columns(self) -> None:
        """The copies B_k and D_k of the stacked model get the payload's columns at the
        current linearisation."""
        model, p = self.model, self._p
        parent = model.frames[self._fid].parentJoint
        for k, params in enumerate(self._columns()):
            for copy, scale in ((1 + k, 1.0), (p + 2 + k, -0.5)):
                jid = copy * (model.njoints - 1) + parent
                self._stack.inertias[jid] = column_inertia(self.robot, self._fid, scale * params)

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """``kd Lambda e + (kd + Lambda) e'`` [rad/s^2]: the outer loop of the law, exact
        with the payload known (``torque`` adds ``C(q, v) s`` and the estimated terms, which
        the error alone does not determine)."""
        return self.kd * self.lam * e + (self.kd + self.lam) * de

    def regressor(self, q: npt.ArrayLike, v: npt.ArrayLike, v_r: npt.ArrayLike,
                  a_r: npt.ArrayLike, v_d: npt.ArrayLike) -> np.ndarray:
        """The Slotine-Li regressor of the estimated parameters, shape (nv, P), the friction's
        columns at the desired velocity ``v_d`` [rad/s] (:func:`estimate_regressor` at this
        law's frame and linearisation)."""
        return estimate_regressor(self.robot, self.frame, q, v, v_r, a_r, self._com_lin,
                                  self.estimates_com, self.estimates_friction,
                                  self.friction_width, v_d)

    def torque(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
               a_d: np.ndarray) -> np.ndarray:
        """Joint torques [N m] of the adaptive law (a new array, size nv), then one update
        of the estimate (recorded in :attr:`history`). Same arguments and errors as
        :meth:`TrackingController.torque`."""
        try:
            if q.shape != self._q_shape or q_d.shape != self._q_shape:
                raise ValueError("q, q_d: wrong shape")
            if self._p == 4:
                self._relinearise()
            self._inputs(q, q_d if self._euclidean else pin.difference(self.model, q, q_d),
                         v, v_d, a_d)
            r = self._rnea()
            recorded = self._terms(r, v_d)
        except (AttributeError, TypeError, ValueError) as exc:
            return self._refused(exc, q, v, q_d, v_d, a_d)
        if not recorded:
            raise self._bad_input(q, v, q_d, v_d, a_d)
        return r[:self._n]


class AdaptiveSFCController(ParameterEstimator, SFCTrackingController):
    """The paper's law (2) on the model with an estimated payload and friction
    (``sfc-adaptive``).

        tau = M_hat(q) [a_d + Phi(e, e')] + C_hat(q, v) v + g_hat(q) + F_hat(v)
            = RNEA_nominal(q, v, a) + Y(q, v, v, a) theta_hat,   a = a_d + Phi(e, e'),
        theta_hat' = Gamma Y(q, v, v, a)' sat(s),   s = e' + Lambda e   (projected onto the
        bounded set),

    ``Y`` the regressor of the estimated parameters (:mod:`sfc_pin.control.parameter_estimate`),
    ``Lambda = Kv / 2`` per joint from the bank's near-origin gains
    (:func:`sfc_pin.control.baselines.bank_gains`) unless ``lam`` is given, and ``sat``
    clips each ``s_j`` to ``+/-(p1_rate + Lambda p1_error)``, its largest value inside the
    bank's innermost cell (where ``Phi`` is the PD below). With the payload known and fixed
    (``initial_mass = m``, ``gamma = 0``, no friction estimated) the torque IS the paper's law
    on the true robot.

    What is proven and what is not:

    - proven (the paper): with the model exact, ``V(e, e')`` of eq. (5)
      (:class:`sfc_pin.fuzzy.lyapunov.LyapunovFunction`) decreases along the closed loop and
      the errors converge to zero; that covers this law with ``theta_hat = theta``;
    - the adaptive part is a certainty-equivalence extension, not covered by a proof. The
      closed loop is ``e'' = -Phi(e, e') - M_p^-1 Y theta~``. Inside the innermost cell
      ``Phi`` is the PD ``Kp e + Kv e'``, and per joint
      ``s = H(p) [-(M_p^-1 Y theta~)_j]`` with ``H(p) = (p + Lambda) / (p^2 + Kv p + Kp)``,
      strictly positive real for ``0 < Lambda < Kv`` (hence ``Kv / 2``; for a critically
      damped joint it is the double root, ``s' + Lambda s = -(M_p^-1 Y theta~)_j``). When
      every joint has the same ``H`` and ``q`` varies slowly,
      ``theta~' ~ -Gamma H(p)[Y' M_p^-1 Y theta~]`` with ``Y' M_p^-1 Y >= 0``: a positive real
      loop, so the estimate converges where ``Y`` is excited (the sign ``+Gamma`` is the one
      that makes it so with ``e = q_d - q``). Outside the cell (``Phi`` saturates, the loop
      gain is no longer ``Kp``) the argument is void and ``sat`` bounds the update instead:
      without it a large start error on the UR5 drove the estimate from bound to bound.
      Joints with different ``H``, fast motion or clipped torques are not covered either;
      ``tests/test_adaptive.py`` measures ``V`` of eq. (5) along runs instead of claiming it.

    Args:
        robot: The nominal robot model (no payload).
        bank: One sectorial fuzzy controller per joint, in the robot's joint order.
        frame: Frame whose origin carries the payload; default the robot's tip.
        lam: Lambda [1/s] of the sliding variable, a scalar or one per joint, positive;
            None for half the bank's near-origin ``Kv``.
        gamma: Adaptation gain of the mass [kg s^2 / m^2], >= 0; None for
            :func:`adaptation_gain` with stiffness ``Kp / Lambda`` and
            :data:`DEFAULT_SFC_ADAPTATION_RATE`.
        mass_bounds, initial_mass, freeze_when_saturated, dead_zone, leakage, noise,
        estimate_friction, estimate_com, com_radius: as for
            :class:`AdaptiveComputedTorqueController` (the dead zone applies to ``sat(s)``;
            ``estimate_com`` runs the payload's four columns as four stacked copies).

    Raises:
        SettingsError: the bank's size differs from the robot's, or a gain, bound or initial
            mass that is not valid.
        UnknownNameError: a payload frame the robot does not have.
    """

    name = "sfc-adaptive"
    label = "sectorial fuzzy, adaptive"

    def __init__(self, robot: Robot, bank: SectorialFuzzyBank, *, frame: str | None = None,
                 lam: npt.ArrayLike | None = None, gamma: float | None = None,
                 mass_bounds: tuple[float, float] | None = None, initial_mass: float = 0.0,
                 freeze_when_saturated: bool = True, dead_zone: float | None = None,
                 leakage: float | None = None, noise: SensorNoise | None = None,
                 estimate_friction: bool = True, estimate_com: bool = False,
                 com_radius: float = DEFAULT_COM_RADIUS) -> None:
        SFCTrackingController.__init__(self, robot, bank)
        kp, kv, _ = bank_gains(bank)
        self.lam = _gains("lam", 0.5 * kv if lam is None else lam, robot)
        self._init_estimate(robot, frame, gamma, kp / self.lam, DEFAULT_SFC_ADAPTATION_RATE,
                            mass_bounds, initial_mass, freeze_when_saturated, dead_zone,
                            leakage, noise, estimate_friction, estimate_com, com_radius,
                            (SFC_NOISE_HALF_GAIN, SFC_NOISE_GAIN_POWER))
        n, nq, p = robot.nv, robot.nq, self._p
        # the payload's columns: one model per column, stacked when there are several
        self._unit_model = _stacked(self.model, _column_models(robot, self._fid,
                                                               self._columns()))
        self._unit_data = self._unit_model.createData()
        self._tiled = (np.empty((p, nq)), np.empty((p, n)), np.empty((p, n)))
        #: The bound of sat(s) per joint [rad/s]: s at the corner of the innermost cell.
        self.sliding_bound = np.array([pt.error_rate[0] for pt in bank.partitions]) \
            + self.lam * np.array([pt.error[0] for pt in bank.partitions])
        self.sliding_bound.flags.writeable = False
        #: ``payload_terms(tau, y, e, v, v_d) -> recorded``: sat(s) into ``self._s_sat``,
        #: ``tau += Y theta`` in place and the estimate's update (the law's estimator handle,
        #: :data:`sfc_pin.control.payload_terms.estimator_new`).
        self._s_sat = np.empty(n)
        self._payload_terms = self._bind_estimator(self._s_sat, self.sliding_bound,
                                                   np.zeros(n)).sfc_step

    @classmethod
    def from_options(cls, robot: Robot, bank: SectorialFuzzyBank,
                     options: LawOptions) -> TrackingController:
        """The law on ``bank`` at the options' frame, sized for their noise, estimating what
        they ask (no gains: they are the bank's)."""
        options.check_gains(cls)
        return cls(robot, bank, frame=options.frame, noise=options.noise,
                   estimate_friction=options.estimate_friction,
                   estimate_com=options.estimate_com)

    def _set_columns(self) -> None:
        """The stacked column models get the payload's columns at the current
        linearisation."""
        model = self.model
        parent = model.frames[self._fid].parentJoint
        for k, params in enumerate(self._columns()):
            jid = k * (model.njoints - 1) + parent
            self._unit_model.inertias[jid] = column_inertia(self.robot, self._fid, params)

    def _column_torques(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The payload's columns' RNEA at ``(q, v, a)``, stacked (size p nv)."""
        if self._p == 1:
            return pin.rnea(self._unit_model, self._unit_data, q, v, a)
        qs, vs, as_ = self._tiled
        qs[:], vs[:], as_[:] = q, v, a
        return pin.rnea(self._unit_model, self._unit_data, qs.reshape(-1), vs.reshape(-1),
                        as_.reshape(-1))

    def regressor(self, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike,
                  v_d: npt.ArrayLike) -> np.ndarray:
        """The regressor of the estimated parameters, shape (nv, P), as the law evaluates it:
        the payload's columns at ``(q, v, v, a)`` and the friction's at the desired velocity
        ``v_d`` [rad/s] (:func:`estimate_regressor`)."""
        return estimate_regressor(self.robot, self.frame, q, v, v, a, self._com_lin,
                                  self.estimates_com, self.estimates_friction,
                                  self.friction_width, v_d)

    def torque(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
               a_d: np.ndarray) -> np.ndarray:
        """Joint torques [N m] of the law on the estimated model (a new array, size nv), then
        one update of the estimate (recorded in :attr:`history`). Same arguments and errors
        as :meth:`TrackingController.torque`."""
        try:
            if q.shape != self._q_shape or q_d.shape != self._q_shape:
                raise ValueError("q, q_d: wrong shape")
            if self._p == 4:
                self._relinearise()
            e = pin.difference(self.model, q, q_d)
            a = self._outer(e, v, v_d, a_d)
            tau = pin.rnea(self.model, self.data, q, v, a)
            y = self._column_torques(q, v, a)
            recorded = self._payload_terms(tau, y, e, v, v_d)
        except (AttributeError, TypeError, ValueError) as exc:
            return self._refused(exc, q, v, q_d, v_d, a_d)
        if not recorded:
            raise self._bad_input(q, v, q_d, v_d, a_d)
        return tau
