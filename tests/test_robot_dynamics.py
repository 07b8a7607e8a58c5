"""Pinocchio's dynamics of the paper's arm against the closed-form two-link model."""

from __future__ import annotations

import numpy as np
import pytest

import sfc_pin

from . import two_link_model as ref

RNG_SEED = 20021


def _samples(n: int = 50):
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(n):
        yield (rng.uniform(-np.pi, np.pi, 2), rng.uniform(-8, 8, 2), rng.uniform(-50, 50, 2))


def test_mass_matrix_matches_closed_form(arm):
    """CRBA's M(q) equals the closed-form inertia matrix to round-off."""
    worst = max(np.abs(arm.mass_matrix(q) - ref.mass_matrix(q)).max() for q, _, _ in _samples())
    assert worst < 1e-10


def test_coriolis_matrix_matches_christoffel_form(arm):
    """Pinocchio's C(q, v) is the Christoffel factorisation of the design card."""
    worst = max(np.abs(arm.coriolis_matrix(q, v) - ref.coriolis_matrix(q, v)).max()
                for q, v, _ in _samples())
    assert worst < 1e-10


def test_gravity_matches_closed_form(arm):
    """g(q) equals the closed form, and vanishes hanging down at q = 0."""
    worst = max(np.abs(arm.gravity(q) - ref.gravity(q)).max() for q, _, _ in _samples())
    assert worst < 1e-10
    assert np.allclose(arm.gravity(np.zeros(2)), 0.0, atol=1e-12)


def test_rnea_matches_closed_form_inverse_dynamics(arm):
    """RNEA's M a + C v + g equals the closed form over seeded random (q, v, a)."""
    worst = max(np.abs(arm.inverse_dynamics(q, v, a) - ref.inverse_dynamics(q, v, a)).max()
                for q, v, a in _samples())
    assert worst < 1e-10


def test_published_rounded_constants(arm):
    """M and g agree with the paper group's rounded constants (2.351, 0.168, 38.46, ...)."""
    q = np.array([0.4, -1.1])
    c2 = np.cos(q[1])
    m = np.array([[2.351 + 0.168 * c2, 0.102 + 0.084 * c2], [0.102 + 0.084 * c2, 0.102]])
    g = np.array([38.46 * np.sin(q[0]) + 1.82 * np.sin(q.sum()), 1.82 * np.sin(q.sum())])
    assert np.allclose(arm.mass_matrix(q), m, atol=2e-3)
    assert np.allclose(arm.gravity(q), g, atol=2e-2)


def test_mdot_minus_2c_is_skew_symmetric(arm):
    """M'(q, v) - 2 C(q, v) is skew-symmetric (M' from finite differences and closed form)."""
    h = 1e-6
    for q, v, _ in _samples(20):
        m_dot = (arm.mass_matrix(q + h * v) - arm.mass_matrix(q - h * v)) / (2 * h)
        assert np.allclose(m_dot, ref.mass_matrix_dot(q, v), atol=1e-7)
        n = ref.mass_matrix_dot(q, v) - 2 * arm.coriolis_matrix(q, v)
        assert np.abs(n + n.T).max() < 1e-10


def test_joint_information_from_urdf(arm):
    """Effort limits, damping and friction come from the URDF (reference setup values)."""
    assert arm.joint_names == ("shoulder", "elbow")
    assert np.array_equal(arm.effort_limit, ref.TAU_MAX)
    assert [j.damping for j in arm.joints] == [2.288, 0.175]
    assert [j.friction for j in arm.joints] == [7.17, 1.734]
    assert all(j.kind == "revolute" and j.unit == "rad" for j in arm.joints)


@pytest.mark.parametrize("name", ["panda", "ur5", "double_pendulum_continuous"])
def test_coriolis_skew_property_on_other_robots(name):
    """M' - 2C is skew-symmetric for example-robot-data robots too (finite-difference M')."""
    robot = sfc_pin.load_robot(name, geometry=False)
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(5):
        q = robot.configuration(rng.uniform(-1.5, 1.5, robot.nv))
        v = rng.uniform(-1, 1, robot.nv)
        import pinocchio as pin
        m_dot = (robot.mass_matrix(pin.integrate(robot.model, q, h * v))
                 - robot.mass_matrix(pin.integrate(robot.model, q, -h * v))) / (2 * h)
        n = m_dot - 2 * robot.coriolis_matrix(q, v)
        assert np.abs(n + n.T).max() < 1e-6 * max(1.0, np.abs(m_dot).max())


@pytest.mark.parametrize("name", ["panda", "cicese_arm2"])
def test_mass_matrix_and_inverse_are_full_symmetric(name):
    """CRBA's M and computeMinverse come back with both triangles filled (the code relies
    on it), and they are inverses of each other."""
    import pinocchio as pin
    robot = sfc_pin.load_robot(name, geometry=False)
    q = robot.configuration(np.random.default_rng(1).uniform(-1, 1, robot.nv))
    m = robot.mass_matrix(q)
    minv = pin.computeMinverse(robot.model, robot.model.createData(), q)
    assert np.array_equal(m, m.T) and np.array_equal(minv, minv.T)
    assert np.allclose(m @ minv, np.eye(robot.nv), atol=1e-9)
