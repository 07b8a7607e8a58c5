"""Sec. 4's Lyapunov argument along simulated runs, from starts that exercise P3b.

V of eq. (5) decreases along the ideal closed loop (no friction, no saturation) only if
each phi_i(e, e') e' > phi_i(e, 0) e' for e' != 0 (P3b). Starts near e = 0 with |e'| beyond
the rate's outer breakpoint p2 put the state where a table that breaks P3b (row Z of
Table 1 replaced by (1, -1, 0, 1, -1): P1, P2 and P4 still hold) pushes V up; the paper's
table must not.
"""

from __future__ import annotations

import numpy as np
import pytest

import sfc_pin
import sfc_pin.fuzzy.lyapunov
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition

#: Table 1 with its row Z (zero position error) replaced: breaks P3b only.
BROKEN_P3B = (*TABLE_1[:2], (1, -1, 0, 1, -1), *TABLE_1[3:])


def _bank(rules) -> sfc_pin.SectorialFuzzyBank:
    paper = sfc_pin.SectorialFuzzyBank.paper()
    return sfc_pin.SectorialFuzzyBank([JointPartition(p.error, p.error_rate, p.output, rules,
                                                      p.name) for p in paper.partitions])


def _starts(bank: sfc_pin.SectorialFuzzyBank) -> list[tuple[np.ndarray, np.ndarray]]:
    """Errors (e, e') [rad], [rad/s]: e within p1 of zero, |e'| = 1.5 p2 of the rate, every
    sign combination."""
    p1 = np.array([p.error[0] for p in bank.partitions])
    p2_rate = np.array([p.error_rate[-1] for p in bank.partitions])
    return [(0.5 * p1 * s_e, 1.5 * p2_rate * s_r) for s_e in (1.0, -1.0)
            for s_r in (np.array([1.0, -1.0]), np.array([-1.0, 1.0]), np.ones(2), -np.ones(2))]


def _rises(arm: sfc_pin.Robot, bank: sfc_pin.SectorialFuzzyBank) -> tuple[float, float]:
    """Over every start, relative to V at t = 0: the largest increase of V between two
    samples, and the largest of V(t) - V(0)."""
    traj = sfc_pin.paper_trajectory()
    d0 = traj(0.0)
    v_of = sfc_pin.fuzzy.lyapunov.LyapunovFunction(bank)
    step = total = -np.inf
    for e0, de0 in _starts(bank):
        res = sfc_pin.simulate(sfc_pin.PinocchioPlant(arm), sfc_pin.SFCTrackingController(arm,
                               bank), traj, sfc_pin.SimulationSettings(duration=0.3, dt=1e-4,
                                                                       saturate=False),
                               q0=d0.q[0] - e0, v0=d0.v[0] - de0)
        v = v_of(res.error, res.error_rate)
        step = max(step, float(np.max(np.diff(v)) / v[0]))
        total = max(total, float((np.max(v) - v[0]) / v[0]))
    return step, total


def test_v_never_rises_from_fast_starts_near_zero_error(arm):
    """The paper's bank: V of eq. (5) does not increase (beyond the integrator's error)
    from any of the fast starts near e = 0."""
    step, total = _rises(arm, sfc_pin.SectorialFuzzyBank.paper())
    assert step <= 1e-6 and total <= 1e-6


def test_a_table_breaking_p3b_makes_v_rise_from_those_starts(arm):
    """The same check fails for a table that keeps P1, P2, P4 but breaks P3b: the starts
    are where a wrong rule base shows (the exact sectorial check agrees)."""
    bank = _bank(BROKEN_P3B)
    report = sfc_pin.check_bank(bank)
    for joint in report.joints:
        assert joint.properties["P1"].holds and joint.properties["P2"].holds
        assert joint.properties["P4"].holds and not joint.properties["P3b"].holds
    step, total = _rises(arm, bank)
    assert step > 1e-5 and total > 1e-3  # the paper's bank: step < 0, total = 0


@pytest.mark.parametrize("rules", [TABLE_1, BROKEN_P3B])
def test_the_starts_lie_where_p3b_is_decided(rules):
    """Each start has |e| < p1 and |e'| > p2 of the rate, on every joint."""
    bank = _bank(rules)
    for e0, de0 in _starts(bank):
        for k, part in enumerate(bank.partitions):
            assert abs(e0[k]) < part.error[0] and abs(de0[k]) > part.error_rate[-1]
