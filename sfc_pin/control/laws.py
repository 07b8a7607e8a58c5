"""Tracking laws ``tau = M(q) [a_d + u(e, e')] + C(q, v) v + g(q)``, one RNEA call: the SFC
(eq. (2)) and fixed-gain computed torque (docs/control.md#tracking-laws)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.control.design import DEFAULT_OMEGA
from sfc_pin.control.noise import SensorNoise
from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.kernels import native, vector
from sfc_pin.model.robot import Robot
from sfc_pin.values import numbers

__all__ = ["ComputedTorqueController", "LawOptions", "OuterLoop", "SFCTrackingController",
           "TrackingController"]

#: ``outer(e, v, v_d, a_d) -> a_d + u(e, v_d - v)`` [rad/s^2], all float64 arrays (nv,).
OuterLoop = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class LawOptions:
    """What a run gives a law besides the robot and the bank: ``kp`` [1/s^2] and ``kv`` [1/s]
    (None: the default); for the adaptive laws the payload's ``frame`` (None: the tip), the
    sensor ``noise``, what they estimate and the (low, high) ``mass_bounds`` [kg]."""

    kp: npt.ArrayLike | None = None
    kv: npt.ArrayLike | None = None
    frame: str | None = None
    noise: SensorNoise | None = None
    estimate_friction: bool = True
    estimate_com: bool = False
    estimate_inertia: bool = False
    mass_bounds: tuple[float, float] | None = None

    def check_gains(self, law: type[TrackingController]) -> None:
        """SettingsError (field ``kp``) for gains given to a ``law`` that takes none."""
        if law.gains_from is not None and (self.kp is not None or self.kv is not None):
            raise SettingsError(f"kp, kv: {law.name} takes its gains from {law.gains_from}; "
                                "give them only to the fixed-gain computed-torque controller "
                                "(ctc)", field="kp", value=(self.kp, self.kv))


class TrackingController(ABC):
    """Feedback linearising tracking law; subclasses give the outer loop ``u(e, e')``."""

    #: The law's name on the command line, in campaign files and results ("" for none).
    name: ClassVar[str] = ""
    #: How the law is shown in tables and figures.
    label: ClassVar[str] = ""
    #: Where the law's gains come from; None for a law that takes ``kp`` and ``kv``.
    gains_from: ClassVar[str | None] = "the fuzzy bank"

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        #: The outer loop of :meth:`torque`: the law's compiled kernel, else NumPy's.
        self._outer: OuterLoop = self._outer_numpy
        #: The compiled bank :meth:`euclidean_law` gives instead of :attr:`_outer` (or None).
        self._loop_outer: Any = None
        self._q_shape = (robot.nq,)
        #: The sample period of the current run [s] (set by :meth:`reset`).
        self.dt = 0.0

    @classmethod
    def from_bank(cls, robot: Robot, bank: SectorialFuzzyBank) -> TrackingController:
        """The law whose parameters all come from the fuzzy ``bank`` in use."""
        raise NotImplementedError(f"{cls.__name__} takes more than the bank")

    @classmethod
    def from_options(cls, robot: Robot, bank: SectorialFuzzyBank,
                     options: LawOptions) -> TrackingController:
        """The law with ``bank`` and the run's ``options``; by default :meth:`from_bank`."""
        options.check_gains(cls)
        return cls.from_bank(robot, bank)

    def reset(self, dt: float) -> None:
        """Start a run sampled every ``dt`` [s] (:attr:`dt`; laws with state reset it here)."""
        self.dt = float(dt)

    def _compiled_feedback(self, owner: type) -> bool:
        """Whether ``owner``'s compiled outer loop computes this law's :meth:`feedback`."""
        return type(self).feedback is owner.feedback  # type: ignore[attr-defined]

    @abstractmethod
    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """Outer-loop acceleration u(e, e') [rad/s^2] from errors [rad] and [rad/s]."""

    def acceleration(self, q: npt.ArrayLike, v: npt.ArrayLike, q_d: npt.ArrayLike,
                     v_d: npt.ArrayLike, a_d: npt.ArrayLike) -> np.ndarray:
        """Commanded acceleration ``a_d + u(e, e')`` [rad/s^2], the compiled loops' reference."""
        e = pin.difference(self.model, np.asarray(q, dtype=float), np.asarray(q_d, dtype=float))
        return np.asarray(a_d, dtype=float) + self.feedback(e, np.subtract(v_d, v))

    def _outer_numpy(self, e: np.ndarray, v: np.ndarray, v_d: np.ndarray,
                     a_d: np.ndarray) -> np.ndarray:
        n, name = self.robot.nv, type(self).__name__
        for arg, x in (("v", v), ("v_d", v_d), ("a_d", a_d)):
            vector(name, arg, x, n)
        rate = v_d - v
        out = a_d + self.feedback(e, rate)
        finite = np.isfinite(out) & np.isfinite(e) & np.isfinite(rate)
        if not np.all(finite):  # the contract of the compiled outer loops
            j = int(np.flatnonzero(~finite)[0])
            raise SettingsError(f"{name}: out: the acceleration of joint {j} is not finite: e, "
                             "v, v_d or a_d holds NaN or inf", field="out", value=j)
        return out

    def torque(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
               a_d: np.ndarray) -> np.ndarray:
        """Joint torques [N m] (or [N]), a new array, from the measured ``q``, ``v`` [rad/s] and
        the desired ``q_d``, ``v_d`` [rad/s], ``a_d`` [rad/s^2], float64 (else SettingsError)."""
        try:
            if q.shape != self._q_shape or q_d.shape != self._q_shape:
                raise ValueError("q, q_d: wrong shape")
            e = pin.difference(self.model, q, q_d)
            a = self._outer(e, v, v_d, a_d)
        except (AttributeError, TypeError, ValueError) as exc:
            return self._refused(exc, q, v, q_d, v_d, a_d)
        return pin.rnea(self.model, self.data, q, v, a)

    def euclidean_law(self) -> tuple[Any, Callable[..., np.ndarray], Any, Any] | None:
        """``(outer, rnea, model, data)`` with :meth:`torque` equal to ``rnea(model, data, q, v,
        outer(q_d - q, v, v_d, a_d))``, for a compiled closed loop; None when ``nq != nv`` or
        for a law whose :meth:`torque` is its own."""
        if self.model.nq != self.model.nv or type(self).torque is not TrackingController.torque:
            return None
        outer = self._outer if self._loop_outer is None else self._loop_outer
        return outer, pin.rnea, self.model, self.data

    def _refused(self, exc: Exception, *args: Any) -> np.ndarray:
        """The torque [N m] through contiguous copies of strided arrays, else SettingsError."""
        if all(isinstance(x, np.ndarray) and x.dtype == np.float64 for x in args) \
                and not all(x.flags.c_contiguous for x in args):
            return self.torque(*(np.ascontiguousarray(x) for x in args))
        raise self._bad_input(*args) from exc

    def _bad_input(self, *args: Any) -> SettingsError:
        """The error naming the first argument of :meth:`torque` not a finite float64 vector."""
        sizes = (self.model.nq, self.model.nv, self.model.nq, self.model.nv, self.model.nv)
        for name, x, n in zip(("q", "v", "q_d", "v_d", "a_d"), args, sizes, strict=True):
            if not isinstance(x, np.ndarray) or x.dtype != np.float64 or x.shape != (n,):
                kind = f"{x.dtype} array of shape {x.shape}" if isinstance(x, np.ndarray) \
                    else type(x).__name__
                return SettingsError(f"torque: {name}: expected a float64 array of shape ({n},), "
                                  f"received {kind}", field=name, value=x)
            if not np.all(np.isfinite(x)):
                return SettingsError(f"torque: {name}: expected finite values, received "
                                  f"{x.tolist()}", field=name, value=x.tolist())
        return SettingsError("torque: the inputs give no finite acceleration", field="q")


class SFCTrackingController(TrackingController):
    """The sectorial fuzzy tracking controller, eq. (2) of Santibanez, Kelly & Llama."""

    name = "sfc"
    label = "sectorial fuzzy"

    def __init__(self, robot: Robot, bank: SectorialFuzzyBank) -> None:
        _check_bank(robot, bank)
        super().__init__(robot)
        self.bank = bank
        if native is not None and self._compiled_feedback(SFCTrackingController):
            self._outer = partial(native.sfc_accel, bank.grid.compiled, np.empty(robot.nv))
            self._loop_outer = bank.grid.compiled

    @classmethod
    def from_bank(cls, robot: Robot, bank: SectorialFuzzyBank) -> TrackingController:
        """The law running ``bank``."""
        return cls(robot, bank)

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """Phi(e, e') of eq. (3) [rad/s^2]."""
        return self.bank(e, de)


class ComputedTorqueController(TrackingController):
    """Computed torque ``u = Kp e + Kv e'``, ``kp`` [1/s^2], ``kv`` [1/s] (scalar or per joint)."""

    name = "ctc"
    label = "computed torque"
    gains_from: ClassVar[str | None] = None

    def __init__(self, robot: Robot, kp: npt.ArrayLike, kv: npt.ArrayLike) -> None:
        super().__init__(robot)
        self.kp = _gains("kp", kp, robot)
        self.kv = _gains("kv", kv, robot)
        if native is not None and self._compiled_feedback(ComputedTorqueController):
            self._outer = partial(native.pd_accel, self.kp, self.kv, np.empty(robot.nv))

    @classmethod
    def from_options(cls, robot: Robot, bank: SectorialFuzzyBank,
                     options: LawOptions) -> TrackingController:
        """The law with the options' gains, by default 900 1/s^2 and 60 1/s."""
        return cls(robot, DEFAULT_OMEGA**2 if options.kp is None else options.kp,
                   2.0 * DEFAULT_OMEGA if options.kv is None else options.kv)

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """Kp e + Kv e' [rad/s^2]."""
        return self.kp * e + self.kv * de


def _check_bank(robot: Robot, bank: SectorialFuzzyBank) -> None:
    """SettingsError (field ``bank``) unless the bank has one partition per joint."""
    if bank.n != robot.nv:
        raise SettingsError(f"the fuzzy bank has {bank.n} joints, the robot {robot.name!r} "
                            f"has {robot.nv}: {', '.join(robot.joint_names)}",
                            field="bank", value=bank.n)


def _gains(name: str, value: npt.ArrayLike, robot: Robot) -> np.ndarray:
    """Read-only gains of size nv from one for every joint or one per joint, each > 0."""
    gains = numbers(name, value, low=0, above=True)
    if len(gains) not in (1, robot.nv) or np.ndim(value) > 1:
        raise SettingsError(f"{name}: expected a scalar or {robot.nv} values, got shape "
                            f"{np.shape(value)}", field=name, value=np.shape(value))
    g = np.full(robot.nv, gains[0]) if len(gains) == 1 else np.array(gains)
    g.flags.writeable = False
    return g
