"""A real robot's imperfections: they perturb the plant and the measurement, never the model."""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError
from sfc_pin.model import mismatch
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot
from sfc_pin.simulation import payload_schedule as schedules
from sfc_pin.simulation import sensing
from sfc_pin.simulation.actuation import Actuator
from sfc_pin.simulation.budget import MAX_SAMPLES
from sfc_pin.simulation.extra_friction import (
    JointFriction,
    check_joint_friction,
    extra_friction_vectors,
)
from sfc_pin.simulation.plant import LinkInertiaChange
from sfc_pin.values import integer, is_number, number

__all__ = ["MAX_PAYLOAD", "MAX_SCALE", "FrictionScaleWarning", "Imperfections"]


#: Largest payload [kg]; the mass scale's range (beyond, the dynamics leave double precision).
MAX_PAYLOAD, MAX_SCALE = 1e5, 1e6


class FrictionScaleWarning(UserWarning):
    """A friction scale other than 1 on a robot whose model has no friction: a no-op."""


def _items(value: Any) -> tuple[Any, ...]:
    return tuple(value) if isinstance(value, (list, tuple, np.ndarray)) else (value,)


def _extra_friction(value: Any) -> tuple[float, float]:
    """``extra_friction`` as (Coulomb [N m], viscous [N m s/rad]), finite, >= 0."""
    items = _items(value)
    if not 1 <= len(items) <= 2:
        raise SettingsError(f"extra friction: expected COULOMB[,VISCOUS] (one or two numbers, N m "
                            f"and N m s/rad), got {value!r}", field="extra_friction", value=value)
    coulomb, viscous = (number(f"extra friction {name}", x, low=0, field="extra_friction")
                        for name, x in zip(("Coulomb [N m]", "viscous [N m s/rad]"),
                                           (*items, 0.0)[:2], strict=True))
    return coulomb, viscous


def _inertia_matrix(values: tuple[float, ...]) -> np.ndarray:
    """(Ixx, Iyy, Izz, Ixy, Ixz, Iyz) [kg m^2] as a symmetric 3 x 3 matrix."""
    ixx, iyy, izz, ixy, ixz, iyz = (float(x) for x in values)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _com(value: Any) -> tuple[float, float, float]:
    """``payload_com`` as three finite numbers [m]."""
    items = _items(value)
    if len(items) != 3 or not all(is_number(x) and np.isfinite(x) for x in items):
        raise SettingsError(f"payload centre of mass: expected X,Y,Z (three finite numbers, "
                            f"m), got {value!r}", field="payload_com", value=value)
    return float(items[0]), float(items[1]), float(items[2])


@dataclass(frozen=True)
class Imperfections:
    """What differs between the real robot and the controller's model."""

    payload: float = 0.0  # mass [kg] >= 0 before any event
    payload_frame: str | None = None  # the frame holding it (None: the tip)
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)  # its centre of mass there [m]
    payload_radius: float = 0.0  # its radius as a solid sphere [m], >= 0 (0: a point mass)
    #: Or its rotational inertia about its centre of mass, payload frame axes [kg m^2]: (Ixx,
    #: Iyy, Izz[, Ixy, Ixz, Iyz]) at its largest mass, scaled with the mass held (None: none).
    payload_inertia: tuple[float, ...] | None = None
    payload_schedule: schedules.PayloadSchedule = ()  # events ((t [s], mass [kg]), ...)
    mass_scale: float = 1.0  # every link's mass and rotational inertia times it, > 0
    friction_scale: float = 1.0  # every friction coefficient times it, >= 0
    #: The plant's own friction, every joint, after the scale: (Coulomb [N m], viscous [N m s/rad]).
    extra_friction: tuple[float, float] = (0.0, 0.0)
    #: Per named joint, its own extra friction in place of ``extra_friction``'s: rows (joint,
    #: Coulomb [N m], viscous [N m s/rad]), or a mapping joint -> [C, V] (read as the rows).
    extra_friction_joints: JointFriction = ()
    encoder: int | None = None  # counts per revolution, an integer >= 2 (None: exact state)
    velocity_cutoff: float | None = None  # the difference estimator's [Hz] > 0 (None: default)
    #: kalman or difference (None: difference given a ``velocity_cutoff``, else kalman).
    velocity_estimator: str | None = None
    delay: int = 0  # measurement delay in samples, from 0 to ``budget.MAX_SAMPLES``
    jitter: float = 0.0  # each sample's torque up to this late [s] (>= 0, below dt)
    drop_rate: float = 0.0  # or, with this probability in [0, 1), missed
    seed: int = 0  # the draws' seed (an integer >= 0)

    def __post_init__(self) -> None:
        put = functools.partial(object.__setattr__, self)
        for name, label, low, high in (("payload", "payload mass [kg]", 0, MAX_PAYLOAD),
                                       ("mass_scale", "mass scale", 1.0 / MAX_SCALE, MAX_SCALE),
                                       ("friction_scale", "friction scale", 0, None)):
            put(name, number(label, getattr(self, name), low=low, high=high, field=name))
        put("extra_friction", _extra_friction(self.extra_friction))
        put("extra_friction_joints", check_joint_friction(self.extra_friction_joints))
        put("payload_com", _com(self.payload_com))
        put("payload_radius", number("payload radius [m]", self.payload_radius, low=0,
                                     high=MAX_PAYLOAD, field="payload_radius"))
        put("payload_schedule", schedules.check_schedule(self.payload_schedule,
                                                         max_mass=MAX_PAYLOAD))
        if self.payload_inertia is not None:
            put("payload_inertia", self._checked_inertia(self.payload_inertia))
        if self.payload_frame is not None and not isinstance(self.payload_frame, str):
            raise SettingsError(f"payload frame: expected a frame name, got {self.payload_frame!r}",
                                field="payload_frame", value=self.payload_frame)
        if self.encoder is not None:
            put("encoder", integer("encoder counts per revolution", self.encoder, low=2,
                                   field="encoder"))
        for name, label in (("velocity_cutoff", "velocity cut-off"),
                            ("velocity_estimator", "velocity estimator")):
            if self.encoder is None and getattr(self, name) is not None:
                raise SettingsError(f"{label}: only with an encoder (the ideal sensor measures "
                                    "the true velocity)", field=name, value=getattr(self, name))
        if self.velocity_cutoff is not None:
            put("velocity_cutoff", number("velocity cut-off [Hz]", self.velocity_cutoff, low=0,
                                          above=True, field="velocity_cutoff"))
        estimator = self.velocity_estimator
        if self.encoder is not None:  # the estimator checked, None resolved to its default
            if estimator is None:
                estimator = "difference" if self.velocity_cutoff is not None else \
                    sensing.DEFAULT_VELOCITY_ESTIMATOR
            sensing.check_velocity_estimator(estimator)
            if self.velocity_cutoff is not None and estimator != "difference":
                raise SettingsError(f"velocity cut-off: only with the difference estimator "
                                    f"(the {estimator} estimator has no cut-off)",
                                    field="velocity_cutoff", value=self.velocity_cutoff)
            put("velocity_estimator", estimator)
        d = sensing.check_delay(self.delay)
        if d > MAX_SAMPLES:
            raise SettingsError(f"delay: at most {MAX_SAMPLES:,} samples (the most a run has), "
                                f"got {d:,}", field="delay", value=d)
        put("delay", d)
        checked = Actuator(self.jitter, self.drop_rate, self.seed)  # its checks, its values
        for name in ("jitter", "drop_rate", "seed"):
            put(name, getattr(checked, name))

    @property
    def heaviest_payload(self) -> float:
        """The largest payload mass [kg] of the run: ``payload`` or a scheduled mass."""
        return max([self.payload, *(m for _, m in self.payload_schedule)])

    def _checked_inertia(self, value: Any) -> tuple[float, ...]:
        """``payload_inertia`` as 6 values (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) [kg m^2], a rigid
        body's, given without ``payload_radius`` and with a payload to hold."""
        items = _items(value)
        if len(items) not in (3, 6) or not all(is_number(x) for x in items):
            raise SettingsError(f"payload inertia: expected IXX,IYY,IZZ[,IXY,IXZ,IYZ] (3 or 6 "
                                f"numbers, kg m^2), got {value!r}", field="payload_inertia",
                                value=value)
        full = (*items, 0.0, 0.0, 0.0)[:6]
        try:
            matrix = mismatch.rotational_matrix(_inertia_matrix(full))
        except SettingsError:
            raise SettingsError(f"payload inertia: expected a rigid body's (finite, positive "
                                f"semi-definite, each principal moment at most the sum of the "
                                f"other two) [kg m^2], got {', '.join(f'{x:g}' for x in full)}",
                                field="payload_inertia", value=value) from None
        if self.payload_radius > 0:
            raise SettingsError("payload inertia: give it or a payload radius (a solid sphere), "
                                "not both", field="payload_inertia", value=value)
        if not self.heaviest_payload > 0:
            raise SettingsError("payload inertia: no payload is held (give a payload mass or a "
                                "payload schedule)", field="payload_inertia", value=value)
        return tuple(float(x) for x in (*np.diag(matrix), matrix[0, 1], matrix[0, 2],
                                         matrix[1, 2]))

    def payload_rotational(self, mass: float) -> np.ndarray | None:
        """The payload's rotational inertia [kg m^2] (3 x 3, about its centre of mass, frame
        axes) at ``mass`` [kg]: the given one times ``mass`` over the heaviest payload, the
        solid sphere's, or None for a point mass."""
        if self.payload_inertia is not None:
            return _inertia_matrix(self.payload_inertia) * (mass / self.heaviest_payload)
        return None if self.payload_radius == 0.0 else \
            np.diag(mismatch.sphere_inertia(mass, self.payload_radius))

    @property
    def payload_size(self) -> float:
        """The radius [m] a drawing gives the payload: ``payload_radius``, or for a given
        inertia the solid sphere's of the same trace, ``sqrt(tr I / (1.2 m))``; 0: a point."""
        if self.payload_inertia is None:
            return self.payload_radius
        return float(np.sqrt(sum(self.payload_inertia[:3]) / (1.2 * self.heaviest_payload)))

    def _payload_keywords(self, mass: float) -> dict[str, Any]:
        """The body of a payload of ``mass`` [kg], as :func:`with_payload` keywords."""
        return {"com": self.payload_com, "inertia": self.payload_rotational(mass)}

    def payload_changes(self, robot: Robot) -> tuple[LinkInertiaChange, ...]:
        """The schedule's events after 0 s as changes of the plant of :meth:`apply_to_robot`."""
        later = [(t, m) for t, m in self.payload_schedule if t > 0]
        if not later:
            return ()
        base = mismatch.with_scaled_masses(robot, self.mass_scale) if self.mass_scale != 1.0 \
            else robot
        changes = []
        for t, mass in later:
            joint, body = mismatch.payload_inertia(base, mass, self.payload_frame,
                                                   **self._payload_keywords(mass))
            changes.append(LinkInertiaChange(t, joint, base.model.inertias[joint] + body))
        return tuple(changes)

    @property
    def adds_friction(self) -> bool:
        """Whether the plant has friction the model does not know (``extra_friction``, or a
        joint's own in ``extra_friction_joints``)."""
        return any(self.extra_friction) or any(c or v for _, c, v in self.extra_friction_joints)

    def extra_friction_of(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        """Per joint of ``robot``, the (Coulomb [N m], viscous [N m s/rad]) the plant adds to
        its model's friction; UnknownNameError for a joint of ``extra_friction_joints`` that
        ``robot`` does not have."""
        return extra_friction_vectors(self.extra_friction, self.extra_friction_joints,
                                      robot.joint_names)

    def actuator(self) -> Actuator | None:
        """How each sample's torque reaches the plant (late or missed); None: at once."""
        active = self.jitter or self.drop_rate
        return Actuator(self.jitter, self.drop_rate, self.seed) if active else None

    def apply_to_robot(self, robot: Robot) -> Robot:
        """The plant's robot at the start: ``robot`` with the masses scaled and the payload added
        (itself when neither does, nor a schedule); an unknown payload frame is always refused."""
        out = robot
        if self.mass_scale != 1.0:
            out = mismatch.with_scaled_masses(out, self.mass_scale)
        mass = schedules.mass_at(self.payload_schedule, 0.0, self.payload)  # at the start [kg]
        if mass > 0 or self.payload_frame is not None or self.payload_schedule:
            out = mismatch.with_payload(out, mass, self.payload_frame,
                                        **self._payload_keywords(mass))
        return out

    def friction(self, robot: Robot, base: Friction | None = None) -> Friction:
        """The plant's friction: ``base`` (default the robot's) scaled, plus the extra friction
        (:meth:`extra_friction_of`)."""
        nominal = Friction.of(robot) if base is None else base
        if self.friction_scale != 1.0:
            nominal = nominal.scaled(self.friction_scale)
        return nominal.plus(*self.extra_friction_of(robot)) if self.adds_friction else nominal

    def check_friction_scale(self, robot: Robot, friction: Friction) -> None:
        """Warn (:class:`FrictionScaleWarning`) of a ``friction_scale`` not 1 on zero friction."""
        if self.friction_scale != 1.0 and friction.is_zero:
            warnings.warn(f"--friction-scale {self.friction_scale:g} is a no-op: "
                          f"{robot.name}'s URDF has no friction; --extra-friction adds "
                          "friction the model does not know (Imperfections.friction_scale, "
                          "extra_friction)", FrictionScaleWarning, stacklevel=3)

    def sensor(self, dt: float, robot: Robot | None = None) -> sensing.Sensor:
        """What the controller measures at period ``dt`` [s], ``delay`` samples late; the
        Kalman estimator is told the commanded torque through ``robot``'s model when given."""
        inner: sensing.Sensor = sensing.IdealSensor()
        if self.encoder is not None:
            cutoff = self.velocity_cutoff
            inner = sensing.EncoderSensor(
                counts_per_rev=self.encoder, dt=dt, estimator=str(self.velocity_estimator),
                cutoff_hz=sensing.DEFAULT_VELOCITY_CUTOFF if cutoff is None else cutoff,
                robot=robot)
        return inner if self.delay == 0 else sensing.DelayedSensor(inner, self.delay)

    def to_dict(self, robot: Robot | None = None) -> dict[str, Any]:
        """JSON form, keys with units; the payload frame resolved given the ``robot``."""
        frame = self.payload_frame
        if frame is None and robot is not None and (self.payload > 0 or self.payload_schedule):
            frame = mismatch.tip_frame(robot)
        cutoff = self.velocity_cutoff
        if cutoff is None and self.velocity_estimator == "difference":
            cutoff = sensing.DEFAULT_VELOCITY_CUTOFF
        return {"payload_kg": self.payload, "payload_frame": frame,
                "payload_com_m": list(self.payload_com), "payload_radius_m": self.payload_radius,
                "payload_inertia_kg_m2": None if self.payload_inertia is None
                else list(self.payload_inertia),
                "payload_schedule": schedules.format_schedule(self.payload_schedule) or None,
                "mass_scale": self.mass_scale, "friction_scale": self.friction_scale,
                "extra_coulomb_nm": self.extra_friction[0],
                "extra_viscous_nms": self.extra_friction[1],
                "extra_friction_joints": {name: {"coulomb_nm": c, "viscous_nms": v}
                                          for name, c, v in self.extra_friction_joints} or None,
                "encoder_cpr": self.encoder,
                "velocity_estimator": self.velocity_estimator,
                "velocity_cutoff_hz": cutoff, "delay_samples": self.delay,
                "jitter_s": self.jitter, "drop_rate": self.drop_rate, "seed": self.seed}
