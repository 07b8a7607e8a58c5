"""Every robot example-robot-data ships, tracked by the default design (issue: any robot).

Fixed-base robots are tracked as they are, floating-base ones welded with fixed_base=True.
A robot whose model the controller cannot drive is not skipped: the test asserts the
documented reason. The table printed at the end (pytest -s) lists each robot's relative RMS
error and peak torque over its limit.
"""

from __future__ import annotations

import numpy as np
import pytest

import sfc_pin
from sfc_pin.app.track import prepare_run, run_tracking

DURATION = 2.0  # [s]
MAX_RELATIVE_RMS = 0.05

#: Robots that cannot be tracked as shipped, and why (a fragment of the error message).
UNTRACKABLE = {
    "cassie": (sfc_pin.UrdfError, "has no URDF file"),
    "hector": (sfc_pin.UnsupportedJointError, "no actuated joint"),
    "iris": (sfc_pin.UnsupportedJointError, "no actuated joint"),
}
#: Robots whose URDF gives joints that move no mass: tracked once those are locked.
MASSLESS = {"bravo7_gripper", "bluevolta_bravo7_gripper", "falcon_bravo7_gripper", "icub",
            "romeo"}
#: Robots whose actuators cannot hold any default posture against gravity.
GRAVITY_BOUND = {"tiago_dual"}

_TABLE: dict[str, str] = {}


def _setup(name: str, lock=()):
    try:
        return prepare_run(name, duration=DURATION, friction=False, lock=lock), False
    except sfc_pin.FloatingBaseError:
        return prepare_run(name, duration=DURATION, friction=False, lock=lock,
                           fixed_base=True), True


@pytest.mark.slow
@pytest.mark.parametrize("name", sfc_pin.example_robot_names())
def test_default_design_tracks_every_robot(name):
    """Each robot tracks the default trajectory within 5 % relative RMS error and with no
    torque beyond its limits; the others fail with their documented reason."""
    if name in UNTRACKABLE:
        kind, reason = UNTRACKABLE[name]
        with pytest.raises(kind, match=reason):
            _setup(name)
        _TABLE[name] = f"not tracked: {reason}"
        return
    lock: tuple[str, ...] = ()
    if name in MASSLESS:
        with pytest.raises(sfc_pin.SingularInertiaError) as info:
            _setup(name)
        lock = tuple(info.value.joints)
    setup, welded = _setup(name, lock)
    if name in GRAVITY_BOUND:
        assert setup.design is not None and not setup.design.bound_met
        assert any("cannot be met" in n for n in setup.notes)
        _TABLE[name] = f"not tracked: gravity exceeds the limits of {setup.design.unmet_joints}"
        return
    assert setup.design is not None and setup.design.bound_met, setup.notes
    result = run_tracking(setup)
    m = result.metrics()
    finite = np.isfinite(m.torque_limit)
    assert np.all(m.relative_rms_error < MAX_RELATIVE_RMS), dict(
        zip(result.joint_names, m.relative_rms_error, strict=True))
    assert np.all(m.saturated_fraction == 0.0)
    assert np.all(m.peak_torque[finite] <= m.torque_limit[finite])
    ratio = np.max(m.peak_torque[finite] / m.torque_limit[finite]) if finite.any() else np.nan
    _TABLE[name] = (f"nv={setup.robot.nv:3d} rel. RMS {m.relative_rms_error.max():.2e} "
                    f"peak/limit {ratio:.3f}" + (" (welded)" if welded else "")
                    + (f" (locked {', '.join(lock)})" if lock else ""))


@pytest.mark.slow
def test_every_robot_was_covered():
    """The parametrised sweep above left out no robot (runs last in this file)."""
    missing = [n for n in sfc_pin.example_robot_names() if n not in _TABLE]
    print("\n" + "\n".join(f"{n:34s} {_TABLE.get(n, 'not run')}"
                           for n in sfc_pin.example_robot_names()))
    assert not missing, missing
