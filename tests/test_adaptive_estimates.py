"""What the adaptive laws estimate beyond the payload's mass: the regressor of the payload's
first moments and of each joint's friction against finite differences of RNEA on robots
with perturbed bodies, the projection's set, and the estimates' record."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

from sfc_pin.control.adaptive import (
    AdaptiveComputedTorqueController,
    AdaptiveSFCController,
    estimate_regressor,
)
from sfc_pin.control.laws import SFCTrackingController
from sfc_pin.control.parameter_estimate import (
    FRICTION_ZONE_SIGMAS,
    column_basis,
    column_inertia,
    column_parameters,
    friction_bounds,
    friction_dead_zone,
)
from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import JointPartition
from sfc_pin.model.loading import load_robot
from sfc_pin.model.mismatch import with_payload
from sfc_pin.simulation.sensing import EncoderSensor

_ROBOTS: dict[str, object] = {}


def _robot(name: str):
    """The robot by name, loaded once per session."""
    if name not in _ROBOTS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _ROBOTS[name] = load_robot(name, geometry=False)
    return _ROBOTS[name]


_RNEA: dict[tuple[float, ...], np.ndarray] = {}


def _plant_torque(robot, frame, q, v, a, mass, com, fv, fc, w, width):
    """RNEA of the robot carrying a point mass at ``com`` in the frame (one model per
    payload, kept), plus the friction ``fv w + fc tanh(w / width)`` written out: the torque
    the estimated parameters model."""
    key = (id(robot), frame, mass, *com)
    if key not in _RNEA:
        model = with_payload(robot, mass, frame, com=com).model
        _RNEA[key] = pin.rnea(model, model.createData(), q, v, a).copy()
    return _RNEA[key] + fv * w + fc * np.tanh(w / width)


@pytest.mark.parametrize("name,frame", [
    ("ur5", "tool0"),
    pytest.param("panda", "panda_hand_tcp", marks=pytest.mark.slow)])
def test_regressor_is_the_derivative_of_the_perturbed_plant(name, frame):
    """At a random state, each column of the regressor (mass, first moments linearised at the
    payload's centre of mass, viscous and Coulomb friction per joint) is the central finite
    difference of RNEA on the robot with that parameter perturbed (the point mass moved so
    that m c changes by the step), to 1e-6 relative; and Y theta is the plant's torque minus
    the nominal RNEA exactly (1e-9) when theta is the truth."""
    robot = _robot(name)
    rng = np.random.default_rng(7)
    n = robot.nv
    q = pin.randomConfiguration(robot.model)
    v, a, w = (rng.standard_normal(n) for _ in range(3))
    mass, com = 2.0, np.array([0.03, -0.05, 0.1])
    fv, fc, width = rng.uniform(0.1, 2, n), rng.uniform(0.1, 2, n), 0.05
    y = estimate_regressor(robot, frame, q, v, v, a, com, True, True, width, w)
    assert y.shape == (n, 4 + 2 * n)
    theta = np.concatenate([[mass], mass * com, fv, fc])

    def tau(x):
        return _plant_torque(robot, frame, q, v, a, x[0], x[1:4] / x[0], x[4:4 + n],
                             x[4 + n:], w, width)

    nominal = pin.rnea(robot.model, robot.model.createData(), q, v, a)
    exact = tau(theta) - nominal
    assert np.abs(y @ theta - exact).max() < 1e-9 * max(1.0, np.abs(exact).max())
    step = 1e-6
    for k in range(theta.size):
        up, down = theta.copy(), theta.copy()
        up[k] += step
        down[k] -= step
        fd = (tau(up) - tau(down)) / (2 * step)
        assert np.abs(fd - y[:, k]).max() < 1e-6 * max(1.0, np.abs(y[:, k]).max()), k


def _bank(robot):
    return SectorialFuzzyBank([JointPartition(error=(0.05, 1.0), error_rate=(0.5, 3.0),
                                              output=(20.0, 50.0), name=j)
                               for j in robot.joint_names])


def _symmetric_crba(model: pin.Model):
    """``q -> M(q)`` [kg m^2] of ``model`` (Pinocchio's CRBA, its upper triangle mirrored)."""
    def mass(q):
        m = pin.crba(model, model.createData(), q)
        return np.triu(m) + np.triu(m, 1).T
    return mass


@pytest.mark.parametrize("name, frame", [("ur5", "tool0"), ("panda", "panda_hand_tcp")])
@pytest.mark.parametrize("law", ["sfc-adaptive", "ctc-adaptive"])
def test_the_law_torque_follows_its_estimated_centre_of_mass(name, frame, law):
    """Either law estimating the centre of mass, with the estimate set to the truth (and
    relinearised), gives the torque built from the robot carrying that point mass (1e-9):
    for sfc-adaptive the nominal RNEA of the fuzzy acceleration plus the carrying robot's
    extra RNEA along the desired motion plus the mass times the unit mass's CRBA at the
    frame's origin applied to Phi; for ctc-adaptive Slotine and Li's terms of the carrying
    robot from CRBA and the Coriolis matrix. The linearised columns are exact at their
    linearisation point, through sfc-adaptive's body regressor and ctc-adaptive's model
    stack alike, on a frame rotated from its parent joint (the Panda's) too."""
    from tests.test_inertia_estimate import _slotine_li

    robot = _robot(name)
    nominal = robot.model
    mass, com = 3.0, np.array([0.02, 0.01, 0.08])
    carrying = with_payload(robot, mass, frame, com=com)
    if law == "sfc-adaptive":
        est = AdaptiveSFCController(robot, _bank(robot), frame=frame, estimate_com=True,
                                    estimate_friction=False, gamma=0.0)
        fuzzy = SFCTrackingController(robot, _bank(robot))  # the same bank's Phi
        unit = _symmetric_crba(with_payload(robot, 1.0, frame).model)
    else:
        est = AdaptiveComputedTorqueController(robot, frame=frame, estimate_com=True,
                                               estimate_friction=False, gamma=0.0)
    rng = np.random.default_rng(2)
    for _ in range(3):
        est.reset(1e-3)  # the moments' gains are not 0: one sample moves them
        est._theta[:4] = [mass, *(mass * com)]
        est._relinearise()
        assert np.allclose(est._com_lin, com, atol=1e-15)
        q = pin.randomConfiguration(robot.model)
        q_d = pin.integrate(robot.model, q, rng.uniform(-0.02, 0.02, robot.nv))
        v, v_d, a_d = (rng.standard_normal(robot.nv) for _ in range(3))
        e = pin.difference(robot.model, q, q_d)
        if law == "sfc-adaptive":
            a = fuzzy._outer(e, v, v_d, a_d)
            feed = pin.rnea(carrying.model, carrying.model.createData(), q, v_d, a_d) \
                - pin.rnea(nominal, nominal.createData(), q, v_d, a_d)
            m_o = unit(q) - _symmetric_crba(nominal)(q)
            ref = pin.rnea(nominal, nominal.createData(), q, v, a) + feed \
                + mass * (m_o @ (a - a_d))
        else:  # Slotine and Li's terms of the carrying robot, K_D s on the nominal inertia
            s = v_d - v + est.lam * e
            ref = _slotine_li(carrying.model, q, v, v_d + est.lam * e,
                              a_d + est.lam * (v_d - v)) \
                + est.kd * (_symmetric_crba(nominal)(q) @ s)
        tau = est.torque(q, v, q_d, v_d, a_d)
        assert np.abs(tau - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
        assert np.allclose(est.history, [mass])


@pytest.mark.parametrize("p", [1, 4, 10])
def test_column_basis_is_the_columns_in_the_parent_joint_frame(p):
    """column_basis's quadratic in c gives, at random centres of mass, the columns of
    column_parameters as column_inertia puts them in the parent joint's frame (1e-12), on the
    Panda's panda_hand_tcp (rotated and offset from its parent joint)."""
    robot = _robot("panda")
    fid = robot.frame_id("panda_hand_tcp", moving=True, what="payload frame")
    basis = column_basis(robot, fid, p)
    assert basis.shape == (13, p, 10)
    rng = np.random.default_rng(5)
    for c in rng.uniform(-0.3, 0.3, (4, 3)):
        ref = np.array([column_inertia(robot, fid, row).toDynamicParameters()
                        for row in column_parameters(c, p)])
        z = np.concatenate(([1.0], c, np.outer(c, c).ravel()))
        assert np.abs(np.tensordot(z, basis, 1) - ref).max() < 1e-12


def test_friction_bounds_dead_zone_and_record():
    """The friction estimates' bounds are half the effort limits (100 where none), the
    friction's dead zone is FRICTION_ZONE_SIGMAS sigma of each joint's sliding noise (0
    without noise), and the estimate's record names every joint; estimate_com and
    estimate_friction must be booleans."""
    robot = _robot("ur5")
    fv_max, fc_max = friction_bounds(robot)
    assert np.allclose(fc_max, 0.5 * robot.effort_limit) and np.allclose(fv_max, fc_max)
    noise = EncoderSensor(4096, 1e-3).noise
    law = AdaptiveComputedTorqueController(robot, noise=noise)
    sigma = np.sqrt(noise.velocity_std**2 + (law.lam * noise.position_std) ** 2)
    assert np.allclose(law.friction_zone, FRICTION_ZONE_SIGMAS * sigma)
    assert np.all(friction_dead_zone(None, law.lam) == 0.0)
    record = law.estimates.to_dict(robot.joint_names)
    assert record["final_kg"] == 0.0 and "final_com_m" not in record
    assert set(record["friction"]) == set(robot.joint_names)
    com = AdaptiveComputedTorqueController(robot, estimate_com=True).estimates
    assert com.com is not None and np.all(com.com == 0.0)
    for flag in ("estimate_com", "estimate_friction"):
        with pytest.raises(SettingsError, match=flag):
            AdaptiveComputedTorqueController(robot, **{flag: "yes"})
    with pytest.raises(SettingsError, match="com_radius"):
        AdaptiveComputedTorqueController(robot, estimate_com=True, com_radius=-1.0)
