"""The payload as a rigid body (model/mismatch.with_payload's com= and inertia=): what it
adds to the robot's mass matrix and gravity, against the body's own Jacobian."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin.errors import SettingsError
from sfc_pin.model.mismatch import payload_inertia, sphere_inertia, with_payload


@pytest.fixture(scope="module")
def ur5() -> sfc_pin.Robot:
    """The UR5, without meshes."""
    return sfc_pin.load_robot("ur5", geometry=False)


def _body_terms(robot: sfc_pin.Robot, q: np.ndarray, frame: str, mass: float,
                com: np.ndarray, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What a rigid body held at ``frame`` adds to M(q) [kg m^2] and g(q) [N m], from the
    frame's Jacobian: the velocity of its centre of mass is ``J_v - [R c]x J_w``, so
    ``dM = m Jc^T Jc + Jw^T (R I R^T) Jw`` and ``dg = -m Jc^T gravity``."""
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(frame)
    pin.framesForwardKinematics(model, data, q)
    rot = data.oMf[fid].rotation
    jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    jv, jw = jac[:3], jac[3:]
    jc = jv - pin.skew(rot @ com) @ jw
    dm = mass * jc.T @ jc + jw.T @ (rot @ inertia @ rot.T) @ jw
    dg = -mass * jc.T @ model.gravity.linear
    return dm, dg


def test_body_adds_its_jacobian_terms_to_m_and_g(ur5):
    """A 2 kg body 10 cm off tool0 with a full rotational inertia changes M(q) and g(q) by
    what its centre of mass's and its rotation's Jacobians give, at seeded random poses."""
    com = np.array([0.1, -0.02, 0.05])
    inertia = np.array([[0.02, 0.001, 0.0], [0.001, 0.015, -0.002], [0.0, -0.002, 0.01]])
    heavy = with_payload(ur5, 2.0, "tool0", com=com, inertia=inertia)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, ur5.nv)
        dm, dg = _body_terms(ur5, q, "tool0", 2.0, com, inertia)
        assert np.allclose(heavy.mass_matrix(q) - ur5.mass_matrix(q), dm, atol=1e-12)
        assert np.allclose(heavy.gravity(q) - ur5.gravity(q), dg, atol=1e-10)


def test_sphere_is_two_fifths_m_r_squared():
    """A solid sphere's moments are 2/5 m r^2 about each axis; radius 0 is a point mass."""
    assert np.allclose(sphere_inertia(5.0, 0.1), [0.02, 0.02, 0.02], rtol=1e-15)
    assert not np.any(sphere_inertia(5.0, 0.0))


def test_default_is_the_point_mass_bit_for_bit(ur5):
    """Without inertia= the payload is the point mass it was: com= and the older offset
    give the same model, bit for bit, and the body's inertia is zero about its centre."""
    old = with_payload(ur5, 3.0, "tool0", (0.0, 0.0, 0.1))
    new = with_payload(ur5, 3.0, "tool0", com=(0.0, 0.0, 0.1))
    for a, b in zip(old.model.inertias, new.model.inertias, strict=True):
        assert np.array_equal(a.toDynamicParameters(), b.toDynamicParameters())
    _, body = payload_inertia(ur5, 3.0, "tool0", com=(0.0, 0.0, 0.1))
    assert not np.any(body.inertia)


@pytest.mark.parametrize(("inertia", "why"), [
    ((1.0, 1.0, 3.0), "triangle"), ((-1.0, 1.0, 1.0), "negative"),
    ([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "asymmetric"),
    ((1.0, np.nan, 1.0), "nan"), ((1.0, 1.0), "size")])
def test_unphysical_inertia_is_refused(ur5, inertia, why):
    """Inertias no rigid body has (moments breaking the triangle inequality, negative,
    asymmetric, not finite, the wrong size) are refused naming the field."""
    with pytest.raises(SettingsError, match="payload inertia: expected") as info:
        with_payload(ur5, 1.0, "tool0", inertia=inertia)
    assert info.value.field == "payload_inertia"


def test_com_and_offset_together_are_refused(ur5):
    """The centre of mass is given once: com= and offset together are refused."""
    with pytest.raises(SettingsError, match="not both"):
        with_payload(ur5, 1.0, "tool0", (0.0, 0.0, 0.1), com=(0.0, 0.0, 0.1))
