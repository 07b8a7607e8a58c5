"""The adaptive payload laws (``ctc-adaptive``, ``sfc-adaptive``): the regressor against the
payload's dynamics, the fast path against the explicit terms, the Lyapunov functions along
runs, the estimate's convergence, the tracking gain over fixed laws, and bad arguments."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

from sfc_pin.control.adaptive import (
    DEFAULT_ADAPTATION_RATE,
    DEFAULT_SFC_ADAPTATION_RATE,
    AdaptiveComputedTorqueController,
    AdaptiveSFCController,
    adaptation_gain,
    payload_regressor,
)
from sfc_pin.control.baselines import bank_gains
from sfc_pin.control.design import design_bank
from sfc_pin.control.laws import ComputedTorqueController, SFCTrackingController
from sfc_pin.errors import SettingsError, UnknownNameError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.lyapunov import LyapunovFunction
from sfc_pin.model.loading import ARM_URDF, load_robot
from sfc_pin.model.mismatch import tip_frame, with_payload
from sfc_pin.model.trajectory import default_start, default_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, simulate

_ROBOTS: dict[str, object] = {}


def _robot(name: str):
    """The robot by name, loaded once per session ("arm": the package's URDF; the
    continuous pendulum's missing effort limits warn, which is not what is tested here)."""
    if name not in _ROBOTS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _ROBOTS[name] = load_robot(ARM_URDF if name == "arm" else name)
    return _ROBOTS[name]


def _states(robot, n=4, seed=0):
    """Random (q, v, q_d, v_d, a_d): configurations anywhere, rates of order 1."""
    rng = np.random.default_rng(seed)
    m = robot.model
    for _ in range(n):
        yield (pin.randomConfiguration(m), rng.standard_normal(robot.nv),
               pin.randomConfiguration(m), rng.standard_normal(robot.nv),
               rng.standard_normal(robot.nv))


def _slotine_li_terms(robot, q, v, v_r, a_r):
    """M a_r + C(q, v) v_r + g by CRBA, Pinocchio's Coriolis matrix and gravity."""
    d = robot.model.createData()
    m = pin.crba(robot.model, d, q).copy()
    c = pin.computeCoriolisMatrix(robot.model, d, q, v).copy()
    g = pin.computeGeneralizedGravity(robot.model, d, q).copy()
    return m @ a_r + c @ v_r + g, m


def _default_run(robot, mass, controller, duration=10.0, saturate=True, offset=0.0):
    """A default run (default start and trajectory) of ``controller`` on the robot with
    ``mass`` kg at its tip, no friction; returns (result, desired motion)."""
    plant = PinocchioPlant(with_payload(robot, mass, tip_frame(robot)))
    start = default_start(robot)
    traj = default_trajectory(robot, start)
    res = simulate(plant, controller, traj,
                   SimulationSettings(duration=duration, dt=1e-3, saturate=saturate),
                   q0=start + offset)
    return res, traj(res.t)


def _rms_second_half_deg(res) -> float:
    half = res.error[len(res.t) // 2:]
    return float(np.degrees(np.sqrt(np.mean(half**2))))


@pytest.mark.parametrize("name", ["ur5", "arm", "panda"])
def test_regressor_is_the_payload_dynamics(name):
    """Y(q, v, v_r, a_r) times m is the difference between the robot with m kg at its tip
    and the nominal one, in the Slotine-Li form M a_r + C v_r + g (v_r != v) and by RNEA
    (v_r = v), to 1e-6; a finite difference over a perturbation of the mass agrees too."""
    robot = _robot(name)
    frame = tip_frame(robot)
    mass = 2.5
    heavy = with_payload(robot, mass, frame)
    for q, v, _, v_r, a_r in _states(robot):
        y = payload_regressor(robot, frame, q, v, v_r, a_r)
        diff = _slotine_li_terms(heavy, q, v, v_r, a_r)[0] - _slotine_li_terms(
            robot, q, v, v_r, a_r)[0]
        assert np.abs(diff - mass * y).max() < 1e-6
        y_rnea = payload_regressor(robot, frame, q, v, v, a_r)
        d, dh = robot.model.createData(), heavy.model.createData()
        rnea_diff = pin.rnea(heavy.model, dh, q, v, a_r) - pin.rnea(robot.model, d, q, v, a_r)
        assert np.abs(rnea_diff - mass * y_rnea).max() < 1e-6
        dm = 1e-4  # finite difference in the payload mass
        up = with_payload(robot, mass + dm, frame).model
        fd = (pin.rnea(up, up.createData(), q, v, a_r) - pin.rnea(heavy.model, dh, q, v, a_r))
        assert np.abs(fd / dm - y_rnea).max() < 1e-6 * max(1.0, np.abs(y_rnea).max())


@pytest.mark.parametrize("com", [False, True])
@pytest.mark.parametrize("name", ["ur5", "arm", "double_pendulum_continuous"])
def test_fast_torque_is_the_slotine_li_law(name, com):
    """The one-call fast path equals M a_r + C v_r + g + Y theta_hat + kd M s (explicit CRBA,
    Coriolis matrix, the reference regressor of mass, moments when asked, and friction at
    v_d),
    continuous joints included, and one sample moves the estimate by Gamma dt Y's projected
    onto the bounds."""
    robot = _robot(name)
    ctrl = AdaptiveComputedTorqueController(robot, gamma=0.7, initial_mass=0.4,
                                            mass_bounds=(0.0, 50.0),
                                            freeze_when_saturated=False, estimate_com=com)
    dt = 1e-3
    rng = np.random.default_rng(1)
    for q, v, q_d, v_d, a_d in _states(robot, seed=3):
        ctrl.reset(dt)
        theta = ctrl._theta
        theta[len(theta) - 2 * robot.nv:] = rng.uniform(0.0, 2.0, 2 * robot.nv)
        if com:
            theta[1:4] = 0.4 * np.array([0.01, -0.02, 0.03])
            ctrl._relinearise()
        before = theta.copy()
        e = pin.difference(robot.model, q, q_d)
        de = v_d - v
        s, v_r, a_r = de + ctrl.lam * e, v_d + ctrl.lam * e, a_d + ctrl.lam * de
        nominal, m = _slotine_li_terms(robot, q, v, v_r, a_r)
        y = ctrl.regressor(q, v, v_r, a_r, v_d)
        assert y.shape == (robot.nv, (4 if com else 1) + 2 * robot.nv)
        expected = nominal + y @ before + ctrl.kd * (m @ s)
        tau = ctrl.torque(q, v, q_d, v_d, a_d)
        assert np.abs(tau - expected).max() < 1e-9 * max(1.0, np.abs(expected).max())
        step = np.clip(before + ctrl.gains * dt * (y.T @ s), ctrl._lo, ctrl._hi)
        if com:
            h, top = step[1:4], ctrl.com_radius * step[0]
            step[1:4] *= min(1.0, top / np.linalg.norm(h))
        np.testing.assert_allclose(ctrl._theta, step, rtol=1e-9, atol=1e-12)
        assert ctrl.history.tolist() == [0.4]


@pytest.mark.parametrize("name", ["ur5", "arm", "panda", "double_pendulum_continuous"])
def test_sfc_adaptive_with_the_payload_known_is_the_paper_law(name):
    """With initial_mass = the true payload, gamma = 0, no friction estimated and no start
    blend, sfc-adaptive's torque is
    SFCTrackingController's on the robot carrying it, to 1e-9, and the estimate stays."""
    robot = _robot(name)
    n = robot.nv
    bank = SectorialFuzzyBank.paper(robot.joint_names) if n == 2 else design_bank(
        robot, default_trajectory(robot), 10.0).bank
    mass = 1.7
    ctrl = AdaptiveSFCController(robot, bank, initial_mass=mass, gamma=0.0,
                                 mass_bounds=(0.0, 10.0), estimate_friction=False,
                                 blend_start=False)
    ctrl.reset(1e-3)
    oracle = SFCTrackingController(with_payload(robot, mass, tip_frame(robot)), bank)
    for q, v, q_d, v_d, a_d in _states(robot, seed=5):
        q_d = pin.integrate(robot.model, q, 0.05 * pin.difference(robot.model, q, q_d))
        tau, ref = ctrl.torque(q, v, q_d, v_d, a_d), oracle.torque(q, v, q_d, v_d, a_d)
        assert np.abs(tau - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
    assert ctrl.estimate == mass


@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("com", [False, True])
def test_sfc_adaptive_torque_is_its_reference_regressor_times_the_estimate(name, com):
    """sfc-adaptive's torque is the nominal RNEA at its fuzzy acceleration plus its NumPy
    reference ``regressor`` (CRBA and Coriolis matrix of models holding a column each) times
    the estimate, to 1e-9: random states, estimates with friction and, with the centre of mass,
    2-5 cm off the frame (relinearised); with the centre of mass ``regressor`` needs a_d."""
    robot = _robot(name)
    bank = design_bank(robot, default_trajectory(robot), 10.0).bank
    ctrl = AdaptiveSFCController(robot, bank, estimate_com=com, blend_start=False,
                                 freeze_when_saturated=False)
    rng = np.random.default_rng(4)
    for q, v, q_d, v_d, a_d in _states(robot, seed=7):
        ctrl.reset(1e-3)
        theta = ctrl._theta
        theta[:] = rng.uniform(0.0, 2.0, theta.size)
        if com:
            theta[1:4] = theta[0] * rng.uniform(0.02, 0.05, 3) * rng.choice([-1, 1], 3)
            ctrl._relinearise()
        before = theta.copy()
        a = ctrl._outer(pin.difference(robot.model, q, q_d), v, v_d, a_d)
        y = ctrl.regressor(q, v, a, v_d, a_d)
        ref = pin.rnea(robot.model, robot.model.createData(), q, v, a) + y @ before
        tau = ctrl.torque(q, v, q_d, v_d, a_d)
        assert np.abs(tau - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
    if com:
        with pytest.raises(SettingsError, match="a_d"):
            ctrl.regressor(q, v, a, v_d)


@pytest.mark.parametrize("law", ["ctc-adaptive", "sfc-adaptive"])
@pytest.mark.parametrize("name,mass", [("panda", 3.0), ("ur5", 5.0), ("arm", 1.0)])
def test_estimate_converges_to_the_payload(name, mass, law):
    """On the default step-plus-sine motion (gravity makes it persistently exciting), no
    friction in the plant and none estimated, the estimate from 0 reaches the true payload
    within 1 % by 5 s and stays there, and ends within 0.5 % (measured: within 0.16 % from
    5 s on, 0.14 % at the end, for every case)."""
    robot = _robot(name)
    if law == "ctc-adaptive":
        ctrl = AdaptiveComputedTorqueController(robot, estimate_friction=False)
    else:
        ctrl = AdaptiveSFCController(
            robot, design_bank(robot, default_trajectory(robot), 10.0).bank,
            estimate_friction=False)
    res, _ = _default_run(robot, mass, ctrl)
    assert res.completed
    history = ctrl.history
    assert history.shape == (len(res.t),) and history[0] == 0.0
    assert np.abs(history[5000:] - mass).max() < 0.01 * mass
    assert abs(ctrl.estimate - mass) < 0.005 * mass


def test_lyapunov_function_of_ctc_adaptive_decreases():
    """V = 1/2 s'M_p s + theta~' Gamma^-1 theta~ / 2 (mass and friction estimates) along a
    Panda run with 3 kg unknown (no friction in the plant, no clip): every sample's
    increase is below 1e-3 V(0) (the 1 ms sampling's error, O(dt^2)), V(t_k+1) - V(t_k)
    follows -dt kd s'M s within 5 % of its largest value, and V falls below 0.1 V(0) (the
    friction estimates, excited only by the motion, keep part of it)."""
    robot = _robot("panda")
    mass = 3.0
    ctrl = AdaptiveComputedTorqueController(robot, freeze_when_saturated=False)
    res, desired = _default_run(robot, mass, ctrl, duration=5.0, saturate=False)
    s = (desired.v - res.v) + ctrl.lam * res.error
    heavy = with_payload(robot, mass, tip_frame(robot)).model
    dh, dn = heavy.createData(), robot.model.createData()
    pairs = list(zip(res.q, s, strict=True))
    s_mp_s = np.array([si @ pin.crba(heavy, dh, q) @ si for q, si in pairs])
    s_m_s = np.array([si @ pin.crba(robot.model, dn, q) @ si for q, si in pairs])
    truth = np.zeros(ctrl.gains.size)
    truth[0] = mass
    assert ctrl.gains.size == 1 + 2 * robot.nv and np.all(ctrl.gains > 0)
    err = ctrl.parameter_history - truth
    v = 0.5 * s_mp_s + np.sum(err**2 / (2.0 * ctrl.gains), axis=1)
    dv = np.diff(v)
    assert v[0] > 0.5
    assert dv.max() < 1e-3 * v[0]
    predicted = -res.dt * ctrl.kd[0] * 0.5 * (s_m_s[1:] + s_m_s[:-1])
    assert np.abs(dv - predicted).max() < 0.05 * np.abs(predicted).max()
    assert v[-1] < 0.1 * v[0]


@pytest.mark.slow
def test_lyapunov_function_eq5_along_sfc_adaptive_runs():
    """V of eq. (5) along Panda runs from a 0.05 rad offset with 3 kg at the tip, no clip,
    the default design told no payload, as the adaptive law gets it (unstiffened):
    with the payload known and nothing estimated (the paper's theorem) V never rises by more
    than 2e-5 V(0) in a
    sample (measured 1.8e-7 V(0), the sampling's error); with it estimated from 0 (not
    proven) V never exceeds 1.003 V(0) (measured 1 + 3.1e-5; 1.7e-4 on the UR5) and ends
    below 1e-3 V(0) (measured 2.5e-5, as with the payload known), while the nominal SFC's
    V grows to several times V(0) (measured 6.8 V(0))."""
    robot = _robot("panda")
    mass = 3.0
    bank = design_bank(robot, default_trajectory(robot), 10.0, payload=0.0, stiffen=False).bank
    lyap = LyapunovFunction(bank)

    def v_along(ctrl):
        res, desired = _default_run(robot, mass, ctrl, saturate=False, offset=0.05)
        return lyap(res.error, desired.v - res.v)

    known = v_along(AdaptiveSFCController(robot, bank, initial_mass=mass, gamma=0.0,
                                          freeze_when_saturated=False,
                                          estimate_friction=False))
    assert np.diff(known).max() < 2e-5 * known[0]
    adaptive = v_along(AdaptiveSFCController(robot, bank, freeze_when_saturated=False))
    assert adaptive.max() <= adaptive[0] * 1.003
    assert adaptive[-1] < 1e-3 * adaptive[0]
    nominal = v_along(SFCTrackingController(robot, bank))
    assert nominal.max() > 3.0 * nominal[0]


def test_panda_with_unknown_payload_tracks_like_the_oracle():
    """Panda, 3 kg at panda_hand_tcp, 10 s default run (clip on), no friction estimated:
    ctc-adaptive's RMS error
    over the second half is below 1/100 of plain computed torque (900, 60)'s and within
    twice the oracle's (computed torque on the true robot). Measured: 0.0085 deg against
    2.43 deg, oracle 0.0073 deg."""
    robot = _robot("panda")
    mass = 3.0
    assert tip_frame(robot) == "panda_hand_tcp"
    adaptive = _rms_second_half_deg(_default_run(
        robot, mass, AdaptiveComputedTorqueController(robot, estimate_friction=False))[0])
    plain = _rms_second_half_deg(_default_run(robot, mass,
                                              ComputedTorqueController(robot, 900, 60))[0])
    heavy = with_payload(robot, mass, tip_frame(robot))
    oracle = _rms_second_half_deg(_default_run(robot, mass,
                                               ComputedTorqueController(heavy, 900, 60))[0])
    assert plain > 1.0
    assert adaptive < plain / 100.0
    assert adaptive < 2.0 * oracle


def test_reset_history_freeze_and_dead_zone():
    """reset(dt) restores initial_mass and clears the history; before any reset the
    estimate does not move; a sample whose torque exceeds the effort limit does not update
    it (freeze_when_saturated) but is counted; a dead zone larger than |s| stops updates;
    feedback is the PD kd Lambda e + (kd + Lambda) e'."""
    robot = _robot("arm")
    ctrl = AdaptiveComputedTorqueController(robot, initial_mass=0.5, gamma=2.0)
    q = robot.configuration(np.array([0.4, 0.3]))  # off the hanging posture: J'g != 0
    z = np.zeros(robot.nv)
    d = robot.model.createData()
    hold = pin.computeGeneralizedGravity(robot.model, d, q)
    assert np.all(np.abs(hold) < robot.effort_limit)
    q_d = q + 1e-4
    ctrl.torque(q, z, q_d, z, z)
    assert ctrl.estimate == 0.5  # no sample period yet
    assert ctrl.dt == 0.0
    ctrl.reset(1e-3)
    assert ctrl.history.size == 0 and ctrl.dt == 1e-3  # the law's sample period too
    ctrl.torque(q, z, q_d, z, z)
    assert ctrl.saturated_samples == 0
    assert ctrl.estimate != 0.5 and ctrl.history.tolist() == [0.5]
    ctrl.reset(1e-3)
    assert ctrl.estimate == 0.5 and ctrl.history.size == 0
    ctrl.torque(q, z, q + 1.0, z, z)  # a large error: the torque exceeds the limits
    assert ctrl.estimate == 0.5 and ctrl.saturated_samples == 1
    free = AdaptiveComputedTorqueController(robot, initial_mass=0.5, gamma=2.0,
                                            freeze_when_saturated=False)
    free.reset(1e-3)
    free.torque(q, z, q + 1.0, z, z)
    assert free.estimate != 0.5
    dead = AdaptiveComputedTorqueController(robot, initial_mass=0.5, gamma=2.0, dead_zone=10.0)
    dead.reset(1e-3)
    dead.torque(q, z, q_d, z, z)
    assert dead.estimate == 0.5
    e, de = np.array([0.1, -0.2]), np.array([0.3, 0.4])
    assert np.allclose(ctrl.feedback(e, de), 900.0 * e + 60.0 * de)
    sfc = AdaptiveSFCController(robot, SectorialFuzzyBank.paper(robot.joint_names))
    kp, kv, _ = bank_gains(sfc.bank)
    assert np.allclose(sfc.lam, kv / 2)
    assert sfc.gamma == pytest.approx(adaptation_gain(robot, sfc.frame, kp / sfc.lam,
                                                      DEFAULT_SFC_ADAPTATION_RATE))
    assert ctrl.gamma == 2.0
    assert AdaptiveComputedTorqueController(robot).gamma == pytest.approx(
        adaptation_gain(robot, "tool", 30.0, DEFAULT_ADAPTATION_RATE))


def test_bad_arguments_raise_package_errors():
    """Negative or non-finite gamma, non-positive gains, per-joint kd, bad mass bounds or
    initial mass, a bank of the wrong size raise SettingsError naming the field; an unknown
    frame UnknownNameError listing the frames; a bad sample period or torque input
    SettingsError."""
    robot = _robot("arm")
    cases = [({"gamma": -1.0}, "gamma"), ({"gamma": float("nan")}, "gamma"),
             ({"lam": 0.0}, "lam"), ({"kd": [10.0, 20.0]}, "kd"),
             ({"mass_bounds": (2.0, 1.0)}, "mass_bounds"),
             ({"mass_bounds": "x"}, "mass_bounds"), ({"initial_mass": 100.0}, "initial_mass"),
             ({"dead_zone": -1.0}, "dead_zone")]
    for kwargs, field in cases:
        with pytest.raises(SettingsError) as info:
            AdaptiveComputedTorqueController(robot, **kwargs)
        assert info.value.field == field
    with pytest.raises(UnknownNameError, match=r"payload frame 'no_such_frame' not found on "
                                               r"robot .*; frames are: .*tool") as info:
        AdaptiveComputedTorqueController(robot, frame="no_such_frame")
    assert info.value.field == "frame" and info.value.value == "no_such_frame"
    bank = SectorialFuzzyBank.paper(robot.joint_names)
    with pytest.raises(SettingsError, match="gamma"):
        AdaptiveSFCController(robot, bank, gamma=-0.1)
    with pytest.raises(SettingsError) as info:
        AdaptiveSFCController(_robot("ur5"), bank)
    assert info.value.field == "bank"
    ctrl = AdaptiveComputedTorqueController(robot)
    with pytest.raises(SettingsError, match="dt"):
        ctrl.reset(0.0)
    ctrl.reset(1e-3)
    q = np.zeros(robot.nv)
    with pytest.raises(SettingsError, match="v_d"):
        ctrl.torque(q, q, q, q.astype(np.float32), q)
    with pytest.raises(SettingsError, match="a_d"):
        ctrl.torque(q, q, q, q, np.zeros(3))
    with pytest.raises(SettingsError, match="q_d"):
        ctrl.torque(q, q, np.full(robot.nv, np.nan), q, q)
    assert ctrl.history.size == 0  # a refused sample is not recorded


@pytest.mark.parametrize("name", ["panda", "double_pendulum_continuous"])
def test_ctc_adaptive_takes_strided_inputs(name):
    """ctc-adaptive takes float64 views with strides (copied by NumPy, not by the fast copy)
    and gives the torques and estimates of contiguous inputs, bit for bit; q and q_d of
    sizes that add up to the right total are still refused."""
    robot = _robot(name)
    plain = AdaptiveComputedTorqueController(robot, freeze_when_saturated=False)
    strided = AdaptiveComputedTorqueController(robot, freeze_when_saturated=False)
    plain.reset(1e-3)
    strided.reset(1e-3)
    for args in _states(robot, seed=11):
        views = []
        for x in args:
            wide = np.zeros(2 * x.size)
            wide[::2] = x
            views.append(wide[::2])
        assert not views[0].flags.c_contiguous
        assert strided.torque(*views).tolist() == plain.torque(*args).tolist()
    assert strided.history.tolist() == plain.history.tolist()
    q, v, q_d, v_d, a_d = next(_states(robot))
    with pytest.raises(SettingsError, match="torque: q:"):
        plain.torque(q[:-1], v, np.append(q_d, 0.0), v_d, a_d)


def test_dead_zone_leakage_and_gain_are_sized_from_the_sensor_noise():
    """Told a 4096-count encoder's noise, ctc-adaptive's default Lambda and kd are 30 1/s
    times 1 / (1 + (sigma_30 / NOISE_HALF_RATE)^4) (sigma_30 the sliding noise at Lambda =
    30), its dead zone DEAD_ZONE_SIGMAS times sqrt(sum_j sigma_v^2 + Lambda_j^2 sigma_p^2),
    its leakage LEAKAGE_SHARE times its rate and its gain the noiseless one (proportional to
    kd) over 1 + sigma_s / NOISE_HALF_GAIN; without noise the dead zone and the leakage are 0
    and the gain and the rates the noiseless ones; rates given are kept under noise."""
    from sfc_pin.control.adaptive import (
        DEAD_ZONE_SIGMAS,
        LEAKAGE_SHARE,
        NOISE_HALF_GAIN,
        NOISE_HALF_RATE,
    )
    from sfc_pin.simulation.sensing import EncoderSensor

    robot = _robot("arm")
    noise = EncoderSensor(4096, 1e-3).noise
    told = AdaptiveComputedTorqueController(robot, noise=noise)
    plain = AdaptiveComputedTorqueController(robot)
    sigma30 = np.sqrt(2 * noise.velocity_std**2 + 2 * (30.0 * noise.position_std) ** 2)
    rates = 1.0 / (1.0 + (sigma30 / NOISE_HALF_RATE) ** 4)
    np.testing.assert_allclose(told.lam, 30.0 * rates, rtol=1e-12)
    np.testing.assert_allclose(told.kd, 30.0 * rates, rtol=1e-12)
    np.testing.assert_allclose(plain.lam, 30.0)
    sigma = np.sqrt(2 * noise.velocity_std**2 + 2 * (30.0 * rates * noise.position_std) ** 2)
    assert told.dead_zone == pytest.approx(DEAD_ZONE_SIGMAS * sigma, rel=1e-12)
    assert told.leakage == pytest.approx(LEAKAGE_SHARE * DEFAULT_ADAPTATION_RATE)
    assert told.gamma == pytest.approx(plain.gamma * rates / (1.0 + sigma / NOISE_HALF_GAIN))
    assert plain.dead_zone == 0.0 and plain.leakage == 0.0
    coarse = AdaptiveComputedTorqueController(robot, noise=EncoderSensor(1024, 1e-3).noise)
    assert coarse.dead_zone > told.dead_zone and coarse.gamma < told.gamma
    assert coarse.kd[0] < told.kd[0] < plain.kd[0]
    given = AdaptiveComputedTorqueController(robot, noise=noise, lam=30.0, kd=30.0)
    np.testing.assert_allclose(given.kd, 30.0)


def test_sfc_adaptive_gains_fall_with_the_fourth_power_of_the_noise():
    """Told an encoder's noise, sfc-adaptive's automatic gains (mass and friction alike) are
    the noiseless ones times 1 / (1 + (sigma_s / SFC_NOISE_HALF_GAIN)^SFC_NOISE_GAIN_POWER),
    sigma_s the sliding noise at its Lambda; from 4096 to 1024 counts they fall more than
    with the power 1 (ctc-adaptive's rule at the same half-gain noise)."""
    from sfc_pin.control.parameter_estimate import (
        SFC_NOISE_GAIN_POWER,
        SFC_NOISE_HALF_GAIN,
        sliding_noise,
    )
    from sfc_pin.simulation.sensing import EncoderSensor

    robot = _robot("arm")
    bank = SectorialFuzzyBank.paper(robot.joint_names)
    plain = AdaptiveSFCController(robot, bank)
    factors, linear = [], []
    for cpr in (4096, 1024):
        noise = EncoderSensor(cpr, 1e-3).noise
        told = AdaptiveSFCController(robot, bank, noise=noise)
        ratio = 1.0 / (1.0 + (sliding_noise(noise, told.lam) / SFC_NOISE_HALF_GAIN)
                       ** SFC_NOISE_GAIN_POWER)
        np.testing.assert_allclose(told.gains, plain.gains * ratio, rtol=1e-12)
        factors.append(ratio)
        linear.append(1.0 / (1.0 + sliding_noise(noise, told.lam) / SFC_NOISE_HALF_GAIN))
    assert factors[1] / factors[0] < linear[1] / linear[0] < 1.0


def test_leakage_pulls_the_estimate_towards_the_initial_mass():
    """With Y's = 0 (no error, no motion, the robot hanging) a leaky estimate decays
    towards initial_mass by leakage dt per sample."""
    robot = _robot("arm")
    ctrl = AdaptiveComputedTorqueController(robot, initial_mass=1.0, gamma=0.0, leakage=2.0)
    ctrl.reset(1e-3)
    ctrl._theta[0] = 3.0  # an estimate away from the initial mass
    z = np.zeros(robot.nv)
    q = robot.neutral()
    ctrl.torque(q, z, q, z, z)
    assert ctrl.estimate == pytest.approx(3.0 - 2.0 * 1e-3 * 2.0)


@pytest.mark.slow
def test_noise_no_longer_drives_the_estimate_to_its_bound():
    """UR5, 5 kg at tool0, 4096 counts with the 200 Hz filtered difference, 3 s, the default
    design told no payload: today's
    sfc-adaptive (told no noise) drives its estimate beyond three times the payload (on to
    its 21 kg projection bound later); told the sensor's noise (dead zone, leakage, gain) it
    goes less far, and with the Kalman estimator it stays below 1.5 times the payload and
    ends within 20 % of it; every friction estimate stays within its bounds, and with the
    Kalman estimator below a tenth of them (the plant has none)."""
    from sfc_pin.control.parameter_estimate import friction_bounds
    from sfc_pin.simulation.sensing import EncoderSensor

    robot = _robot("ur5")
    bank = design_bank(robot, default_trajectory(robot), 10.0, payload=0.0, stiffen=False).bank
    plant_robot = with_payload(robot, 5.0, "tool0")
    start = default_start(robot)
    traj = default_trajectory(robot, start)
    settings = SimulationSettings(duration=3.0, dt=1e-3)
    ends = {}
    for name, sensor, told in (("today", EncoderSensor(4096, 1e-3, estimator="difference"),
                                False),
                               ("told", EncoderSensor(4096, 1e-3, estimator="difference"),
                                True),
                               ("kalman", EncoderSensor(4096, 1e-3), True)):
        ctrl = AdaptiveSFCController(robot, bank, frame="tool0",
                                     noise=sensor.noise if told else None)
        simulate(PinocchioPlant(plant_robot), ctrl, traj, settings, q0=start, sensor=sensor)
        ends[name] = ctrl.history
        friction = ctrl.friction_history
        fv_max, fc_max = friction_bounds(robot)
        assert np.all(friction >= 0.0) and np.all(friction[:, 0] <= fv_max)
        assert np.all(friction[:, 1] <= fc_max)
        ends[name + " friction"] = friction
    # no friction in the plant: far below the bounds (14 N m on the wrists); measured 0.69 N m
    assert ends["kalman friction"].max() < 0.1 * friction_bounds(robot)[1].min()
    assert ends["today"].max() > 15.0
    assert ends["told"].max() < ends["today"].max()
    assert 0.0 <= ends["kalman"].min() and ends["kalman"].max() < 7.5
    # measured +16 % after 3 s with the 4th-power gain rule (slower: +13 % before it)
    assert abs(ends["kalman"][-1] - 5.0) < 1.0
