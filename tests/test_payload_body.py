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


@pytest.mark.parametrize(("options", "message"), [
    (("--payload-com", "0.1,0.2"), r"payload centre of mass: expected X,Y,Z"),
    (("--payload-com", "a,b,c"), r"--payload-com: expected X,Y,Z in m"),
    (("--payload-radius", "-0.1"), r"payload radius \[m\]: expected a finite number between 0 and"),
    (("--payload-radius", "nan"), r"payload radius \[m\]: expected a finite number between 0 and")])
def test_bad_payload_body_is_one_error_line(options, message):
    """A centre of mass that is not three numbers, a radius that is negative or not a
    number: one ``error:`` line and exit status 2."""
    from .conftest import sfc_pin_cli
    from .test_cli import assert_bad_input

    assert_bad_input(sfc_pin_cli("track", "ur5", *options, "--duration", "0.1"), message)


def test_payload_body_is_recorded_and_simulated(tmp_path, arm):
    """track --payload-com and --payload-radius are recorded in the JSON, and the
    imperfections they make give the plant's robot that sphere (its gravity torque is the
    robot's plus the body's Jacobian term)."""
    import json

    from sfc_pin.simulation.imperfections import Imperfections

    from .conftest import sfc_pin_cli

    record = tmp_path / "run.json"
    proc = sfc_pin_cli("track", "cicese_arm2", "--payload", "2", "--payload-frame", "tool",
                       "--payload-com", "0,0,0.1", "--payload-radius", "0.05",
                       "--duration", "0.05", "--quiet", "--json", str(record))
    assert proc.returncode == 0, proc.stderr
    imp = json.loads(record.read_text())["imperfections"]
    assert imp["payload_com_m"] == [0.0, 0.0, 0.1] and imp["payload_radius_m"] == 0.05
    plant = Imperfections(payload=2.0, payload_frame="tool", payload_com=(0, 0, 0.1),
                          payload_radius=0.05).apply_to_robot(arm)
    q = np.array([0.7, -0.4])
    _, dg = _body_terms(arm, q, "tool", 2.0, np.array([0.0, 0.0, 0.1]),
                        np.diag(sphere_inertia(2.0, 0.05)))
    assert np.allclose(plant.gravity(q) - arm.gravity(q), dg, atol=1e-10)


#: A full rotational inertia about the centre of mass [kg m^2] (a rigid body's).
GIVEN = (0.02, 0.015, 0.01, 0.001, 0.0, -0.002)


def _matrix(values) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def test_a_given_inertia_reaches_the_plant_and_scales_with_the_mass_held(ur5):
    """``payload_inertia`` given at the heaviest mass (5 kg, from 3 s on): the plant's M(q)
    at the start (2 kg) gains what the body's Jacobians give with 2/5 of the inertia, and
    the event at 3 s puts in the body of 5 kg with the whole of it; 3 moments are the
    diagonal's."""
    from sfc_pin.simulation.imperfections import Imperfections

    com = np.array([0.1, -0.02, 0.05])
    imp = Imperfections(payload=2.0, payload_frame="tool0", payload_com=tuple(com),
                        payload_inertia=GIVEN, payload_schedule=((3.0, 5.0),))
    assert imp.payload_inertia == GIVEN and imp.heaviest_payload == 5.0
    q = np.random.default_rng(5).uniform(-np.pi, np.pi, ur5.nv)
    dm, _ = _body_terms(ur5, q, "tool0", 2.0, com, 0.4 * _matrix(GIVEN))
    assert np.allclose(imp.apply_to_robot(ur5).mass_matrix(q) - ur5.mass_matrix(q), dm,
                       atol=1e-12)
    (change,) = imp.payload_changes(ur5)
    _, body = payload_inertia(ur5, 5.0, "tool0", com=com, inertia=_matrix(GIVEN))
    joint = ur5.model.frames[ur5.model.getFrameId("tool0")].parentJoint
    assert np.allclose(change.inertia.toDynamicParameters(),
                       (ur5.model.inertias[joint] + body).toDynamicParameters(), atol=1e-15)
    three = Imperfections(payload=1.0, payload_inertia=GIVEN[:3])
    assert three.payload_inertia == (*GIVEN[:3], 0.0, 0.0, 0.0)


@pytest.mark.parametrize(("options", "message"), [
    ({"payload_inertia": (1.0, 1.0, 3.0)}, r"expected a rigid body's .* got 1, 1, 3, 0, 0, 0"),
    ({"payload_inertia": (0.1, 0.1, 0.1, 0.2, 0.0, 0.0)}, r"expected a rigid body's"),
    ({"payload_inertia": (0.1, np.nan, 0.1)}, r"expected a rigid body's"),
    ({"payload_inertia": (0.1, 0.1)}, r"expected IXX,IYY,IZZ\[,IXY,IXZ,IYZ\]"),
    ({"payload_inertia": (0.1, 0.1, 0.1), "payload_radius": 0.1}, r"not both"),
    ({"payload_inertia": (0.1, 0.1, 0.1), "payload": 0.0}, r"no payload is held")])
def test_a_given_inertia_no_body_has_is_refused(options, message):
    """Moments breaking the triangle inequality, a matrix not positive semi-definite, NaN,
    two values, a radius as well, no payload to hold: SettingsError naming the field."""
    from sfc_pin.simulation.imperfections import Imperfections

    with pytest.raises(SettingsError, match=message) as info:
        Imperfections(**{"payload": 1.0, **options})
    assert info.value.field == "payload_inertia"


def test_track_records_a_given_inertia_and_refuses_a_bad_one(tmp_path):
    """``--payload-inertia`` is in the JSON (the spec's and the record's, 6 values) and the
    replay draws the sphere of the same trace; a bad one is one ``error:`` line, status 2."""
    import json

    from sfc_pin.simulation.imperfections import Imperfections

    from .conftest import sfc_pin_cli
    from .test_cli import assert_bad_input

    record = tmp_path / "run.json"
    proc = sfc_pin_cli("track", "cicese_arm2", "--payload", "2", "--payload-frame", "tool",
                       "--payload-inertia", "0.02,0.015,0.01", "--duration", "0.05",
                       "--quiet", "--json", str(record))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(record.read_text())
    assert data["imperfections"]["payload_inertia_kg_m2"] == [0.02, 0.015, 0.01, 0.0, 0.0, 0.0]
    assert data["run"]["imperfections"]["payload_inertia"] == [0.02, 0.015, 0.01, 0.0, 0.0, 0.0]
    size = Imperfections(payload=2.0, payload_inertia=(0.02, 0.015, 0.01)).payload_size
    assert size == pytest.approx(np.sqrt(0.045 / 2.4), rel=1e-15)  # 2/5 m r^2 each: 1.2 m r^2
    assert_bad_input(sfc_pin_cli("track", "ur5", "--payload", "1", "--payload-inertia", "1,1",
                                 "--duration", "0.1"), r"payload inertia: expected IXX,IYY,IZZ")
