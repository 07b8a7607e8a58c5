"""Every robot example-robot-data ships, tracked by the default design (issue: any robot).

Fixed-base robots are tracked as they are, floating-base ones welded with fixed_base=True.
A robot whose model the controller cannot drive is not skipped: the test asserts the
documented reason. A robot that loads as another (SAME_AS: the same model, only its meshes
differ) is tracked once, as that robot, and a test checks that it is that robot. Each run
prints (pytest -s) the robot's relative RMS error and peak torque over its limit.
"""

from __future__ import annotations

import numpy as np
import pytest

import sfc_pin
from sfc_pin import errors
from sfc_pin.control.design import default_motion
from sfc_pin.control.registry import make_controller
from sfc_pin.model.loading import default_locks
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, simulate

#: Processes, signals, sweeps: the slow tier.
pytestmark = pytest.mark.slow

DURATION = 2.0  # [s]
MAX_RELATIVE_RMS = 0.05

#: Robots that cannot be tracked as shipped, and why (a fragment of the error message).
UNTRACKABLE = {
    "cassie": (errors.RobotError, "has no URDF file"),
    "hector": (errors.RobotError, "no actuated joint"),
    "iris": (errors.RobotError, "no actuated joint"),
}
#: Robots whose URDF gives joints that move no mass: tracked once those are locked.
MASSLESS = {"bravo7_gripper", "bluevolta_bravo7_gripper", "falcon_bravo7_gripper", "icub",
            "romeo"}
#: Robots whose actuators cannot hold any default posture against gravity.
GRAVITY_BOUND = {"tiago_dual"}
#: Robots that load, as the sweep loads them, as another robot: the same Pinocchio model
#: (joints, placements, inertias, limits, friction, frames and their names), joints, posture
#: and Stribeck velocity; only their meshes or collision boxes differ, which tracking never
#: reads. The design and the run are functions of those alone, so each would repeat that
#: robot's run: it is not run again (test_robots_that_load_as_another_are_that_robot checks
#: each pair, in well under a second, where the run takes 4-6 s).
SAME_AS = {"talos_box": "talos", "talos_legs": "talos", "talos_full_box": "talos_full",
           "ur3": "ur5"}


def load_for_tracking(name: str, lock: tuple[str, ...] = ()) -> tuple[sfc_pin.Robot, bool]:
    """The robot as the sweep tracks it (its default locks plus ``lock``; a floating root
    welded) and whether it was welded; raises the loader's error for the others."""
    locks = (*default_locks(name), *lock)
    try:
        robot, welded = sfc_pin.load_robot(name, lock_joints=locks, geometry=False), False
    except errors.RobotError as exc:
        if exc.field != "fixed_base":
            raise
        robot = sfc_pin.load_robot(name, lock_joints=locks, fixed_base=True, geometry=False)
        welded = True
    robot.check_inertia()
    return robot, welded


def _tracked(name: str) -> tuple[sfc_pin.Robot, bool, tuple[str, ...]]:
    """The robot as the sweep tracks it, whether it was welded, and the joints locked
    because they move no mass (MASSLESS: the loader's error names them)."""
    lock: tuple[str, ...] = ()
    if name in MASSLESS:
        with pytest.raises(errors.RobotError) as info:
            load_for_tracking(name)
        lock = tuple(info.value.joints)
    robot, welded = load_for_tracking(name, lock)
    return robot, welded, lock


@pytest.mark.slow
@pytest.mark.parametrize("name", [name for name in sfc_pin.model.loading.example_robot_names()
                                  if name not in SAME_AS])
def test_default_design_tracks_every_robot(name):
    """Each robot tracks the default trajectory within 5 % relative RMS error and with no
    torque beyond its limits; the others fail with their documented reason."""
    if name in UNTRACKABLE:
        kind, reason = UNTRACKABLE[name]
        with pytest.raises(kind, match=reason):
            load_for_tracking(name)
        return
    robot, welded, lock = _tracked(name)
    motion = default_motion(robot, DURATION)
    if name in GRAVITY_BOUND:
        assert not motion.design.bound_met
        assert any("cannot be met" in n for n in motion.notes)
        return
    assert motion.design.bound_met, motion.notes
    controller = make_controller("sfc", robot, motion.design.bank)
    result = simulate(PinocchioPlant(robot), controller, motion.trajectory,
                      SimulationSettings(duration=DURATION), q0=motion.start)
    m = result.metrics()
    finite = np.isfinite(m.torque_limit)
    assert np.all(m.relative_rms_error < MAX_RELATIVE_RMS), dict(
        zip(result.joint_names, m.relative_rms_error, strict=True))
    assert np.all(m.saturated_fraction == 0.0)
    assert np.all(m.peak_torque[finite] <= m.torque_limit[finite])
    ratio = np.max(m.peak_torque[finite] / m.torque_limit[finite]) if finite.any() else np.nan
    print(f"{name:34s} nv={robot.nv:3d} rel. RMS {m.relative_rms_error.max():.2e} "
          f"peak/limit {ratio:.3f}" + (" (welded)" if welded else "")
          + (f" (locked {', '.join(lock)})" if lock else ""))


def test_the_lists_of_exceptions_name_real_robots():
    """Every robot the sweep expects to fail or to need locks is an example-robot-data
    robot, and no robot is in two of those lists (a stale list fails here)."""
    names = set(sfc_pin.model.loading.example_robot_names())
    lists = [set(UNTRACKABLE), MASSLESS, GRAVITY_BOUND, set(SAME_AS)]
    for listed in lists:
        assert listed <= names, listed - names
    assert sum(len(x) for x in lists) == len(set().union(*lists))
    tracked = names - set(UNTRACKABLE) - GRAVITY_BOUND - set(SAME_AS)
    assert set(SAME_AS.values()) <= tracked


@pytest.mark.parametrize(("name", "same"), sorted(SAME_AS.items()))
def test_robots_that_load_as_another_are_that_robot(name, same):
    """Each SAME_AS robot loads, as the sweep loads it, as the robot it is tracked as: equal
    Pinocchio models (every joint, placement, inertia, limit, friction term and frame), the
    same joints, posture, Stribeck velocity and welding (and a model with one mass changed
    is not equal: the comparison sees a difference)."""
    (robot, welded, lock), (other, other_welded, other_lock) = _tracked(name), _tracked(same)
    assert robot.model == other.model
    assert robot.joints == other.joints and (welded, lock) == (other_welded, other_lock)
    assert robot.stribeck_velocity == other.stribeck_velocity
    if robot.reference is None or other.reference is None:
        assert robot.reference is other.reference is None
    else:
        assert np.array_equal(robot.reference, other.reference)
    changed = other.model.copy()
    inertia = changed.inertias[changed.njoints - 1]
    inertia.mass *= 1.5
    changed.inertias[changed.njoints - 1] = inertia
    assert changed != robot.model
