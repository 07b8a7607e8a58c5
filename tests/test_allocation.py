"""Output-bound allocation by linear programming and the payload torque bound."""

from __future__ import annotations

import numpy as np
import pytest

from sfc_pin.control.allocation import (
    Allocation,
    allocate_output_bounds,
    payload_torque_bound,
)
from sfc_pin.errors import SettingsError, UnknownNameError
from sfc_pin.model.loading import ARM_URDF, load_robot
from sfc_pin.model.mismatch import with_payload

MARGIN = 0.9


def _problem(n: int, samples: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random bound problem: |M| of random SPD matrices, positive base torques and limits
    that leave positive slack at y2 = 0."""
    rng = np.random.default_rng(seed)
    low = rng.normal(size=(samples, n, n)) * rng.uniform(0.2, 2.0, size=n)
    m = low @ np.swapaxes(low, 1, 2) + np.eye(n) * rng.uniform(0.05, 0.5, size=n)
    base = rng.uniform(0.0, 20.0, size=(samples, n))
    limit = (base.max(axis=0) + rng.uniform(5.0, 60.0, size=n)) / MARGIN
    return np.abs(m), base, limit


def _slack(base: np.ndarray, limit: np.ndarray) -> np.ndarray:
    return MARGIN * limit - base


def _excess(abs_m: np.ndarray, base: np.ndarray, limit: np.ndarray, y2: np.ndarray,
            ) -> np.ndarray:
    """(base + |M| y2 - margin limit) / (margin limit), per sample and joint; -inf for a
    joint without a limit."""
    cap = np.where(np.isfinite(limit), MARGIN * limit, 1.0)
    excess = (base + abs_m @ y2 - cap) / cap
    return np.where(np.isfinite(limit), excess, -np.inf)


def test_stage_one_is_the_grid_maximum_of_the_smallest_share():
    """On a random 2-joint problem no grid point meeting every row has a larger smallest
    y2_j / yhat_j than stage 1's value (to grid resolution), the LP's bounds meet every row
    to 1e-9 relative, and the headroom is min over rows of slack / |M_ij|."""
    abs_m, base, limit = _problem(2, 30, seed=3)
    alloc = allocate_output_bounds(abs_m, base, limit, margin=MARGIN)
    assert alloc.feasible and alloc.unmet_joints == ()
    slack = _slack(base, limit)
    yhat = np.min(slack[:, :, None] / abs_m, axis=(0, 1))
    assert np.allclose(alloc.headroom, yhat, rtol=1e-12)
    share = alloc.fair_share
    assert share == pytest.approx(np.min(alloc.output_bound / yhat), abs=1e-9)
    assert np.max(_excess(abs_m, base, limit, alloc.output_bound)) <= 1e-9
    steps = 800
    g1, g2 = np.meshgrid(np.linspace(0, yhat[0], steps + 1), np.linspace(0, yhat[1], steps + 1))
    grid = np.stack([g1.ravel(), g2.ravel()], axis=1)  # (P, 2)
    ok = np.ones(grid.shape[0], dtype=bool)
    for t in range(abs_m.shape[0]):
        for i in range(2):
            ok &= grid @ abs_m[t, i] <= slack[t, i] * (1 + 1e-12)
    best = np.max(np.min(grid[ok] / yhat, axis=1))
    assert best <= share + 1e-9
    assert best >= share - 2.0 / steps  # the grid gets close: the LP is not too small


def test_stage_two_is_pareto_maximal():
    """With T = 400 and 7 joints, every row holds to 1e-9 relative and raising any one
    joint's bound by 1e-6 relative breaks some row."""
    abs_m, base, limit = _problem(7, 400, seed=11)
    alloc = allocate_output_bounds(abs_m, base, limit, margin=MARGIN)
    y2 = np.array(alloc.output_bound)
    assert alloc.feasible and np.all(y2 > 0)
    assert np.max(_excess(abs_m, base, limit, y2)) <= 1e-9
    for j in range(7):
        raised = y2.copy()
        raised[j] *= 1 + 1e-6
        assert np.max(_excess(abs_m, base, limit, raised)) > 0, f"joint {j} could rise"
    assert np.all(y2 / alloc.headroom >= alloc.fair_share - 1e-8)
    peak = np.max(base + abs_m @ y2, axis=0)
    assert np.allclose(alloc.predicted_peak, peak, rtol=1e-12)


def test_unlimited_joint_gets_its_value_and_enters_as_a_constant():
    """A joint with an infinite limit keeps y2 = unlimited, its output counts in the other
    rows, and the limited joints still meet their rows."""
    abs_m, base, limit = _problem(3, 50, seed=5)
    limit[1] = np.inf
    rows = [0, 2]
    alloc = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, unlimited=0.5)
    assert alloc.feasible
    assert alloc.output_bound[1] == 0.5 and np.isinf(alloc.headroom[1])
    excess = _excess(abs_m, base, limit, alloc.output_bound)[:, rows]
    assert np.max(excess) <= 1e-9
    # the unlimited joint's output uses slack: the others get less than with it at 0
    alone = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, unlimited=1e-9)
    assert np.all(alloc.headroom[rows] < alone.headroom[rows])
    # a large unlimited value leaves no slack at all: infeasible, reported
    over = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, unlimited=1e4)
    assert not over.feasible and over.output_bound[1] == 1e4
    assert any("no effort limit" in note for note in alloc.notes)
    assert alloc.unmet_joints == ()


def test_negative_slack_is_infeasible_with_the_fallback():
    """When the feed-forward alone exceeds margin * limit at some sample, feasible is False,
    the limited joints get the fallback, the offending (sample, joint) rows are listed and
    the joint is unmet."""
    abs_m, base, limit = _problem(3, 40, seed=8)
    base[17, 2] = MARGIN * limit[2] + 1.0
    alloc = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, fallback=4.0)
    assert not alloc.feasible
    assert np.all(alloc.output_bound == 4.0)
    assert alloc.infeasible_rows == ((17, 2),)
    assert 2 in alloc.unmet_joints
    assert np.isnan(alloc.fair_share) and np.all(np.isnan(alloc.headroom))
    assert any("feed-forward alone exceeds" in note and "joint 2 " in note
               for note in alloc.notes), alloc.notes
    named = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, fallback=4.0,
                                   names=("hip", "knee", "ankle"))
    assert any("joint ankle " in note for note in named.notes), named.notes


def test_demand_beyond_headroom_is_reported_unmet():
    """A demand above a joint's headroom cannot be met: the allocation is made without it,
    that joint is listed unmet, demand_met is False and the bounds still meet every row."""
    abs_m, base, limit = _problem(3, 40, seed=2)
    free = allocate_output_bounds(abs_m, base, limit, margin=MARGIN)
    demand = np.array([0.0, 1.5 * free.headroom[1], 0.0])
    alloc = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, demand=demand)
    assert alloc.feasible and not alloc.demand_met
    assert alloc.unmet_joints == (1,)
    assert np.allclose(alloc.output_bound, free.output_bound, rtol=1e-9)
    assert np.max(_excess(abs_m, base, limit, alloc.output_bound)) <= 1e-9


def test_demands_that_cannot_hold_together_are_reported_unmet():
    """Demands each below its joint's headroom but too large together: the allocation is
    the one without demand and the joints that fall short are listed."""
    abs_m, base, limit = _problem(3, 40, seed=2)
    free = allocate_output_bounds(abs_m, base, limit, margin=MARGIN)
    demand = 0.9 * np.asarray(free.headroom)
    alloc = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, demand=demand)
    assert not alloc.demand_met and alloc.feasible
    assert np.allclose(alloc.output_bound, free.output_bound, rtol=1e-9)
    short = tuple(int(j) for j in np.flatnonzero(free.output_bound < demand))
    assert short and alloc.unmet_joints == short
    assert any("not met for" in note for note in alloc.notes)


def test_feasible_demand_is_met():
    """A demand above the free allocation but below the headroom is met exactly or more,
    within every row, and the joint is not unmet."""
    abs_m, base, limit = _problem(3, 40, seed=2)
    free = allocate_output_bounds(abs_m, base, limit, margin=MARGIN)
    j = int(np.argmin(free.output_bound / free.headroom))
    want = 0.5 * (free.output_bound[j] + free.headroom[j])
    demand = np.zeros(3)
    demand[j] = want
    alloc = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, demand=demand)
    assert alloc.demand_met and alloc.unmet_joints == ()
    assert alloc.output_bound[j] >= want * (1 - 1e-9)
    assert np.max(_excess(abs_m, base, limit, alloc.output_bound)) <= 1e-9
    # a scalar floor is the same lower bound on every joint as a uniform demand
    floored = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, floor=0.1)
    uniform = allocate_output_bounds(abs_m, base, limit, margin=MARGIN, demand=np.full(3, 0.1))
    assert np.array_equal(floored.output_bound, uniform.output_bound)
    assert floored.unmet_joints == uniform.unmet_joints


def test_allocation_arrays_are_read_only():
    """The arrays of an Allocation cannot be written."""
    abs_m, base, limit = _problem(2, 10, seed=1)
    alloc = allocate_output_bounds(abs_m, base, limit)
    assert isinstance(alloc, Allocation)
    for value in (alloc.output_bound, alloc.predicted_peak, alloc.headroom):
        with pytest.raises(ValueError):
            value[0] = 1.0


@pytest.mark.parametrize("change,match", [
    (lambda m, b, lim: (m[:, :1], b, lim, {}), "abs_m: expected shape"),
    (lambda m, b, lim: (m, b[:, :1], lim, {}), "base: expected shape"),
    (lambda m, b, lim: (np.where(m > 0, np.nan, m), b, lim, {}), "abs_m: expected finite"),
    (lambda m, b, lim: (m, -b, lim, {}), "base: expected finite"),
    (lambda m, b, lim: (m, b, -lim, {}), "limit: expected effort limits > 0"),
    (lambda m, b, lim: (m, b, lim, {"margin": 1.5}), "margin: expected 0 < margin <= 1"),
    (lambda m, b, lim: (m, b, lim, {"margin": 0.0}), "margin: expected 0 < margin <= 1"),
    (lambda m, b, lim: (m, b, lim, {"demand": [1.0]}), "demand: expected 2 finite"),
    (lambda m, b, lim: (m, b, lim, {"floor": -1.0}), "floor: expected a finite number"),
    (lambda m, b, lim: (m, b, lim, {"fallback": 0.0}), "fallback: expected a finite"),
])
def test_bad_input_raises_design_error(change, match):
    """Wrong shapes, non-finite or negative arrays, a margin outside (0, 1] and bad demands
    raise SettingsError naming the argument."""
    abs_m, base, limit = _problem(2, 10, seed=1)
    m, b, lim, kwargs = change(abs_m, base, limit)
    with pytest.raises(SettingsError, match=match):
        allocate_output_bounds(m, b, lim, **kwargs)


@pytest.mark.parametrize("source,frame", [(ARM_URDF, "tool"), ("ur5", "tool0")])
def test_payload_torque_is_the_rnea_difference(source, frame):
    """|J^T m (a_p - g)| equals |RNEA(robot + point mass at frame) - RNEA(robot)| at the same
    (q, v, a) to 1e-9, and scales linearly with the mass."""
    robot = load_robot(source, geometry=False)
    rng = np.random.default_rng(4)
    samples = 12
    q = robot.configuration(rng.uniform(-2.0, 2.0, size=(samples, robot.nv)))
    v = rng.uniform(-2.0, 2.0, size=(samples, robot.nv))
    a = rng.uniform(-5.0, 5.0, size=(samples, robot.nv))
    mass = 3.0
    heavy = with_payload(robot, mass, frame)
    bound = payload_torque_bound(robot, q, v, a, frame, mass)
    assert bound.shape == (samples, robot.nv)
    diff = np.array([heavy.inverse_dynamics(q[k], v[k], a[k])
                     - robot.inverse_dynamics(q[k], v[k], a[k]) for k in range(samples)])
    assert np.max(np.abs(np.abs(diff) - bound)) < 1e-9
    assert np.max(bound) > 1.0  # a real load, not a vacuous comparison
    double = payload_torque_bound(robot, q, v, a, frame, 2 * mass)
    assert np.allclose(double, 2 * bound, rtol=1e-12, atol=1e-12)
    assert np.allclose(payload_torque_bound(robot, q[0], v[0], a[0], frame, mass), bound[0])
    assert np.all(payload_torque_bound(robot, q, v, a, frame, 0.0) == 0.0)


def test_payload_bad_frame_and_mass_raise():
    """An unknown frame raises UnknownNameError with field payload_frame and lists the
    frames; a negative mass or a wrong shape raises SettingsError."""
    robot = load_robot(ARM_URDF)
    q = np.zeros((3, robot.nq))
    v = np.zeros((3, robot.nv))
    with pytest.raises(UnknownNameError,
                       match=r"payload frame 'hand' not found on robot 'cicese_arm2'; frames "
                             r"are:.*tool") as info:
        payload_torque_bound(robot, q, v, v, "hand", 1.0)
    assert info.value.field == "payload_frame"
    with pytest.raises(SettingsError, match="payload mass"):
        payload_torque_bound(robot, q, v, v, "tool", -1.0)
    with pytest.raises(SettingsError, match="v: expected shape"):
        payload_torque_bound(robot, q, v[:2], v, "tool", 1.0)
