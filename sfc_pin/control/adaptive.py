"""Adaptive laws on the NOMINAL robot estimating an unknown payload at a frame (mass, centre
of mass or 10 inertial parameters) and each joint's friction online: ``ctc-adaptive`` (Slotine
and Li) and ``sfc-adaptive`` (law (2) on the estimated model). See docs/control.md#adaptive-laws."""

from __future__ import annotations

from collections.abc import Callable, Sequence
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
    SFC_MOMENT_NOISE_HALF,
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
from sfc_pin.control.payload_terms import INERTIA_COLUMNS, project_inertia_numpy
from sfc_pin.control.start_blend import StartBlend
from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.robot import Robot
from sfc_pin.values import flag

__all__ = ["DEAD_ZONE_SIGMAS", "DEFAULT_ADAPTATION_RATE", "DEFAULT_KD",
           "DEFAULT_LAMBDA", "DEFAULT_SFC_ADAPTATION_RATE", "LEAKAGE_SHARE", "NOISE_HALF_GAIN",
           "NOISE_HALF_RATE", "AdaptiveComputedTorqueController", "AdaptiveSFCController",
           "adaptation_gain", "estimate_regressor", "noise_dead_zone", "noise_gain_factor",
           "noise_rate_factor", "payload_regressor", "sliding_noise"]

#: Default Lambda of ``ctc-adaptive`` [1/s] (with ``kd``, the ``ctc`` defaults' PD).
DEFAULT_LAMBDA = DEFAULT_OMEGA
#: Default damping rate of ``ctc-adaptive`` [1/s]: ``K_D(q) = kd M(q)`` [N m s/rad].
DEFAULT_KD = DEFAULT_OMEGA
#: Noise [rad/s] of ``s`` halving ``ctc-adaptive``'s default Lambda and kd (noise rules).
NOISE_HALF_RATE = 0.32
#: Rate [1/s] of ``ctc-adaptive``'s default gain: the estimate error's under gravity alone.
DEFAULT_ADAPTATION_RATE = 12.0
#: The same for ``sfc-adaptive`` [1/s] (its actual rate is lower: docs/control.md).
DEFAULT_SFC_ADAPTATION_RATE = 6.0


def noise_rate_factor(noise: SensorNoise | None, nv: int) -> float:
    """The factor [1] on ``ctc-adaptive``'s default Lambda and kd under ``noise`` (noise rules)."""
    return noise_gain_factor(noise, np.full(nv, DEFAULT_LAMBDA), NOISE_HALF_RATE, 4)


def payload_regressor(robot: Robot, frame: str, q: npt.ArrayLike, v: npt.ArrayLike,
                      v_r: npt.ArrayLike, a_r: npt.ArrayLike) -> np.ndarray:
    """The payload's Slotine-Li regressor ``J' (J a_r + dJ(q, v) v_r - g0)`` [N m / kg], size
    nv, ``v``, ``v_r`` [rad/s], ``a_r`` [rad/s^2] (docs/control.md#payload-regressor)."""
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
                       width: float = FRICTION_SIGN_VELOCITY, w: npt.ArrayLike | None = None,
                       estimate_inertia: bool = False) -> np.ndarray:
    """The adaptive laws' regressor, shape (nv, P), NumPy reference of their fast path: the
    payload's columns (:func:`column_parameters` at ``com`` [m]; [N m / kg], [N m / (kg m)]),
    then with ``estimate_friction`` per joint ``w_j e_j`` and ``tanh(w_j / width) e_j``; ``v``,
    ``v_r``, ``w`` (None: ``v_r``), ``width`` [rad/s], ``a_r`` [rad/s^2]."""
    fid = robot.frame_id(frame, moving=True, what="payload frame")
    p = INERTIA_COLUMNS if estimate_inertia else 4 if estimate_com else 1
    qa, va = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    vr, ar = np.asarray(v_r, dtype=float), np.asarray(a_r, dtype=float)
    raw = []
    for inertias, _ in _column_models(robot, fid, column_parameters(com, p)):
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
    """Per payload column, a model's inertias holding ``scale`` times it, and zero armature."""
    parent = robot.model.frames[fid].parentJoint
    out = []
    for params in columns:
        inertias = [pin.Inertia.Zero() for _ in range(robot.model.njoints)]
        inertias[parent] = column_inertia(robot, fid, scale * params)
        out.append((inertias, np.zeros(robot.nv)))
    return out


def _stacked(model: pin.Model, copies: Sequence[tuple[Sequence[pin.Inertia], np.ndarray]]
             ) -> pin.Model:
    """One model holding independent copies of ``model``'s tree, for one RNEA call."""
    out = pin.Model()
    out.gravity = model.gravity
    for k, (inertias, _) in enumerate(copies):
        ids = {0: 0}
        for i in range(1, model.njoints):
            jid = out.addJoint(ids[model.parents[i]], model.joints[i], model.jointPlacements[i],
                               f"copy{k}/{model.names[i]}")
            out.inertias[jid] = inertias[i]  # as is: appending would merge it with a zero
            ids[i] = jid
            if (out.joints[jid].idx_q - k * model.nq != model.joints[i].idx_q
                    or out.joints[jid].idx_v - k * model.nv != model.joints[i].idx_v):
                raise AssertionError("stacked model: joint order differs from the model's")
    out.armature = np.concatenate([np.asarray(arm, dtype=float) for _, arm in copies])
    return out


class _AdaptiveLaw(ParameterEstimator, TrackingController):
    """Both adaptive laws' :meth:`torque` around their ``_step`` (torque [N m], recorded)."""

    _step: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                    tuple[np.ndarray, bool]]

    @classmethod
    def from_options(cls, robot: Robot, bank: SectorialFuzzyBank,
                     options: LawOptions) -> TrackingController:
        """The law at the options' frame and noise, estimating what they ask; no gains."""
        options.check_gains(cls)
        positional = (robot, bank) if issubclass(cls, SFCTrackingController) else (robot,)
        names = ("frame", "noise", "estimate_friction", "estimate_com", "estimate_inertia",
                 "mass_bounds")
        return cls(*positional, **{name: getattr(options, name) for name in names})

    def _regressor(self, q: npt.ArrayLike, v: npt.ArrayLike, v_r: npt.ArrayLike,
                   a_r: npt.ArrayLike, v_d: npt.ArrayLike) -> np.ndarray:
        """:func:`estimate_regressor` of this law, the friction at ``v_d`` [rad/s]."""
        return estimate_regressor(self.robot, self.frame, q, v, v_r, a_r, self._com_lin,
                                  self.estimates_com, self.estimates_friction,
                                  self.friction_width, v_d, self.estimates_inertia)

    def torque(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
               a_d: np.ndarray) -> np.ndarray:
        """:meth:`TrackingController.torque`'s [N m], then one update of the estimate."""
        try:
            if q.shape != self._q_shape or q_d.shape != self._q_shape:
                raise ValueError("q, q_d: wrong shape")
            if self._p == 4:
                self._relinearise()
            tau, recorded = self._step(q, v, q_d, v_d, a_d)
            if self._p == INERTIA_COLUMNS:  # onto the physical bodies within com_radius
                theta = self._theta
                theta[:INERTIA_COLUMNS] = project_inertia_numpy(
                    theta[:INERTIA_COLUMNS], *self.mass_bounds, self.com_radius)
        except (AttributeError, TypeError, ValueError) as exc:
            return self._refused(exc, q, v, q_d, v_d, a_d)
        if not recorded:
            raise self._bad_input(q, v, q_d, v_d, a_d)
        return tau


class AdaptiveComputedTorqueController(_AdaptiveLaw):
    """Slotine and Li's adaptive law for a payload at a frame and the joints' friction
    (``ctc-adaptive``; law, proof, fast path: docs/control.md#ctc-adaptive).

    ``frame`` carries the payload (None: the tip). ``lam`` [1/s] (one or per joint) and ``kd``
    [1/s] (one), None for 30 times :func:`noise_rate_factor`; ``gamma`` the mass's gain [kg s^2
    / m^2] (None: :func:`adaptation_gain`); ``mass_bounds`` (low, high) [kg] hold
    ``initial_mass`` [kg]; ``freeze_when_saturated`` skips the update at a clipped torque,
    ``dead_zone`` [rad/s] while ``|s|`` is below it, ``leakage`` [1/s] (None: automatic);
    ``estimate_*`` say what is estimated, ``com_radius`` [m] bounds the centre of mass.
    SettingsError for a value not valid, UnknownNameError for an unknown frame."""

    name = "ctc-adaptive"
    label = "computed torque, adaptive"
    gains_from = "its own defaults (Lambda = kd = 30 1/s)"

    def __init__(self, robot: Robot, *, frame: str | None = None, lam: npt.ArrayLike | None = None,
                 kd: npt.ArrayLike | None = None, gamma: float | None = None,
                 mass_bounds: tuple[float, float] | None = None, initial_mass: float = 0.0,
                 freeze_when_saturated: bool = True, dead_zone: float | None = None,
                 leakage: float | None = None, noise: SensorNoise | None = None,
                 estimate_friction: bool = True, estimate_com: bool = False,
                 com_radius: float = DEFAULT_COM_RADIUS, estimate_inertia: bool = False) -> None:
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
                            estimate_friction, estimate_com, com_radius,
                            estimate_inertia=estimate_inertia)
        n, nq, p = robot.nv, robot.nq, self._p
        nominal = (list(self.model.inertias), np.asarray(self.model.armature))
        columns = self._columns()
        # copies A, C nominal; B_k, D_k column k and -1/2 times it: Y_k = 2 B_k + 2 D_k
        self._stack = _stacked(self.model, [nominal, *_column_models(robot, self._fid, columns),
                                            nominal,
                                            *_column_models(robot, self._fid, columns, -0.5)])
        self._stack_data = self._stack.createData()
        self._column_slots = [(self._stack, 1, 1.0), (self._stack, p + 2, -0.5)]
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

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """``kd Lambda e + (kd + Lambda) e'`` [rad/s^2] (``torque`` adds the estimated terms)."""
        return self.kd * self.lam * e + (self.kd + self.lam) * de

    #: The regressor as the law evaluates it at ``(q, v, v_r, a_r, v_d)`` (:meth:`_regressor`).
    regressor = _AdaptiveLaw._regressor

    def _step(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
              a_d: np.ndarray) -> tuple[np.ndarray, bool]:
        self._inputs(q, q_d if self._euclidean else pin.difference(self.model, q, q_d),
                     v, v_d, a_d)
        r = self._rnea()
        return r[:self._n], self._terms(r, v_d)


class AdaptiveSFCController(_AdaptiveLaw, SFCTrackingController):
    """The paper's law (2) on the model with an estimated payload and friction
    (``sfc-adaptive``; docs/control.md#sfc-adaptive). ``lam`` [1/s] None for half the bank's
    near-origin ``Kv``; the rest as :class:`AdaptiveComputedTorqueController`'s;
    ``blend_start`` fades a start error out of the reference (:class:`StartBlend`);
    ``start_gain`` starts the automatic mass gain under noise at its exact-sensing value
    (docs/control.md#noise-rules). With the centre of mass (or the 10 inertial parameters)
    estimated, the payload's terms run along the desired motion and the fuzzy feedback acts
    through the estimated mass at the frame's origin."""

    name = "sfc-adaptive"
    label = "sectorial fuzzy, adaptive"

    def __init__(self, robot: Robot, bank: SectorialFuzzyBank, *, frame: str | None = None,
                 lam: npt.ArrayLike | None = None, gamma: float | None = None,
                 mass_bounds: tuple[float, float] | None = None, initial_mass: float = 0.0,
                 freeze_when_saturated: bool = True, dead_zone: float | None = None,
                 leakage: float | None = None, noise: SensorNoise | None = None,
                 estimate_friction: bool = True, estimate_com: bool = False,
                 com_radius: float = DEFAULT_COM_RADIUS, estimate_inertia: bool = False,
                 blend_start: bool = True, start_gain: bool = True) -> None:
        SFCTrackingController.__init__(self, robot, bank)
        self.blend_start = flag("blend_start", blend_start, numpy=True)
        parts = bank.partitions
        self._cell = (np.array([pt.error[0] for pt in parts]),
                      np.array([pt.output[0] for pt in parts]))
        #: The start error's blend of the current run (None before its first sample).
        self.start_blend: StartBlend | None = None
        self._sample = 0
        kp, kv, _ = bank_gains(bank)
        self.lam = _gains("lam", 0.5 * kv if lam is None else lam, robot)
        self._init_estimate(robot, frame, gamma, kp / self.lam, DEFAULT_SFC_ADAPTATION_RATE,
                            mass_bounds, initial_mass, freeze_when_saturated, dead_zone,
                            leakage, noise, estimate_friction, estimate_com, com_radius,
                            (SFC_NOISE_HALF_GAIN, SFC_NOISE_GAIN_POWER), estimate_inertia,
                            start_gain, SFC_MOMENT_NOISE_HALF, factored_leakage=True)
        n, p = robot.nv, self._p
        origin = column_parameters((0, 0, 0), 1)  # the unit mass at the frame's origin
        #: A model holding only that unit mass: the mass's column (p = 1).
        self._unit_model = _stacked(self.model, _column_models(robot, self._fid, origin))
        self._unit_data = self._unit_model.createData()
        #: Whether the update learns from the feedback's share of the mass's column: without
        #: noise; under it the column's feedback share takes the estimates' noise, whose
        #: product with ``s``'s drove the mass up (docs/control.md#noise-rules).
        self.learns_feedback = noise is None
        self._update_data = self._unit_model.createData()  # the update's column, at a_d
        if p == 1:
            self._column_slots = [(self._unit_model, 0, 1.0)]
        else:  # the body regressor at the parent joint (docs/control.md#sfc-adaptive)
            self._parent = self.model.frames[self._fid].parentJoint
            self._jacobian_data, self._desired_data = (self.model.createData() for _ in range(2))
            self._column_rows = self._rows = np.empty((p, INERTIA_COLUMNS))
            #: The unit mass at the origin as a spatial inertia in the parent joint's frame
            #: [kg, kg m, kg m^2 per kg]: the feedback's inertia, M_o = J' I_o J.
            self._origin_inertia = column_inertia(robot, self._fid, origin[0]).matrix()
            self._rows_body, self._columns_y = np.empty((p, 6)), np.empty((p, n))
            self._set_columns()
        #: The bound of sat(s) per joint [rad/s]: s at the corner of the innermost cell.
        self.sliding_bound = np.array([pt.error_rate[0] for pt in parts]) + self.lam * self._cell[0]
        self.sliding_bound.flags.writeable = False
        #: ``(tau, y, e, v, v_d) -> recorded``: sat(s), ``tau += Y theta`` and the update.
        self._s_sat = np.empty(n)
        estimator = self._bind_estimator(self._s_sat, self.sliding_bound, np.zeros(n))
        self._payload_terms, self._split_terms = estimator.sfc_step, estimator.sfc_step_split

    def regressor(self, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike,
                  v_d: npt.ArrayLike, a_d: npt.ArrayLike | None = None) -> np.ndarray:
        """The regressor as the law evaluates it (NumPy reference, :meth:`_regressor`): at
        ``(q, v, v, a)`` for the mass alone; with more estimated, the payload's columns at
        ``(q, v_d, v_d, a_d)`` [rad/s, rad/s^2] and the mass's also ``M_o(q) (a - a_d)``,
        ``M_o`` the unit mass at the frame's origin (``a_d`` required)."""
        if self._p == 1:
            return self._regressor(q, v, v, a, v_d)
        if a_d is None:
            raise SettingsError("regressor: a_d: expected the desired acceleration [rad/s^2] "
                                "with the centre of mass estimated, received None",
                                field="a_d", value=None)
        y = self._regressor(q, v_d, v_d, a_d, v_d)
        rest, phi = np.zeros(self.robot.nv), np.asarray(a, dtype=float) - np.asarray(a_d)
        unit = [estimate_regressor(self.robot, self.frame, q, rest, rest, x,
                                   estimate_friction=False)[:, 0] for x in (phi, rest)]
        y[:, 0] += unit[0] - unit[1]  # M_o phi: the gravity drops out
        return y

    def reset(self, dt: float) -> None:
        """Start a run sampled every ``dt`` [s]: the estimate and the start's blend anew."""
        super().reset(dt)
        self.start_blend, self._sample = None, 0

    def _reference(self, q: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
                   a_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The desired motion less this sample's share of the start error's blend."""
        if self.start_blend is None:
            self.start_blend = StartBlend.sized(pin.difference(self.model, q, q_d), *self._cell)
        offsets = self.start_blend.offsets(self._sample * self.dt)
        self._sample += 1
        if offsets is None:
            return q_d, v_d, a_d
        de, dv, da = offsets
        return pin.integrate(self.model, q_d, -de), v_d - dv, a_d - da

    def _step(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
              a_d: np.ndarray) -> tuple[np.ndarray, bool]:
        if self.blend_start:
            q_d, v_d, a_d = self._reference(q, q_d, v_d, a_d)
        e = pin.difference(self.model, q, q_d)
        a = self._outer(e, v, v_d, a_d)
        tau = pin.rnea(self.model, self.data, q, v, a)
        if self._p == 1:  # the unit mass's RNEA (size nv)
            y = pin.rnea(self._unit_model, self._unit_data, q, v, a)
            if self.learns_feedback:
                return tau, self._payload_terms(tau, y, e, v, v_d)
            u = pin.rnea(self._unit_model, self._update_data, q, v, a_d)
            return tau, self._split_terms(tau, y, u, e, v, v_d)
        u, feedback = self._body_columns(q, a, v_d, a_d)
        y = u + feedback  # every row: Y_k = y_k - y_0, the feedback in the mass's alone
        if self.learns_feedback:
            return tau, self._payload_terms(tau, y.reshape(-1), e, v, v_d)
        return tau, self._split_terms(tau, y.reshape(-1), u.reshape(-1), e, v, v_d)

    def _body_columns(self, q: np.ndarray, a: np.ndarray, v_d: np.ndarray,
                      a_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The p payload columns' feed-forward of the desired motion, rows ``J' B(v_p, a_p - g)
        pi_k`` at ``(q, v_d, a_d)``, shape (p, nv) [N m per parameter], and the feedback ``Phi
        = a - a_d`` [rad/s^2] through the unit mass at the frame's origin, ``M_o Phi = J' I_o
        J Phi`` [N m per kg] (docs/control.md#sfc-adaptive)."""
        model, parent = self.model, self._parent
        pin.rnea(model, self._desired_data, q, v_d, a_d)
        body = pin.jointBodyRegressor(model, self._desired_data, parent)
        jac = pin.computeJointJacobian(model, self._jacobian_data, q, parent)
        rows = np.dot(np.dot(self._rows, body.T, out=self._rows_body), jac, out=self._columns_y)
        return rows, jac.T @ (self._origin_inertia @ (jac @ (a - a_d)))
