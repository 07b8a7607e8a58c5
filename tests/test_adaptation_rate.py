"""ctc-adaptive's default adaptation rate (12 1/s) against the real-conditions goals it was
raised for: the Panda picking up and putting down its payload, and the Panda delayed with
heavier links. Both fail at the former 6 1/s (back in 1.95 s with a 3.37 deg peak; 0.568 deg)."""

from __future__ import annotations

import math

from sfc_pin.control.adaptive import AdaptiveComputedTorqueController
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.payload_schedule import parse_schedule
from sfc_pin.simulation.recovery import event_recovery

#: Back on track after an event: every joint's error under this [rad] (0.5 deg).
BOUND = math.radians(0.5)


def test_the_panda_takes_up_a_payload_event_within_a_second():
    """3 kg picked up at 3 s and put down at 8 s at panda_hand_tcp, 12 s, not told: after
    each event every joint is back under 0.5 deg within 1 s, the largest error at most 3 deg,
    at most 1 % of samples saturated (measured 0.47 s and 2.79 deg)."""
    imp = Imperfections(payload=0.0, payload_frame="panda_hand_tcp",
                        payload_schedule=parse_schedule("0:0,3:3,8:0"))
    outcome = execute(RunSpec(robot=RobotSpec("panda"), controller="ctc-adaptive",
                              imperfections=imp, duration=12.0))
    assert isinstance(outcome.controller, AdaptiveComputedTorqueController)
    after = event_recovery(outcome.result.t, outcome.result.error, [3.0, 8.0], BOUND)
    assert len(after) == 2
    for event in after:
        assert event.recovery is not None and event.recovery <= 1.0
        assert event.peak_error <= math.radians(3.0)
    assert outcome.metrics.saturated_any <= 0.01


def test_the_panda_delayed_with_heavier_links_holds_within_half_a_degree():
    """3 kg at panda_hand_tcp, a 12-bit encoder, 2 samples of delay and links 20 % heavier,
    10 s: the worst joint's RMS error over the second half at most 0.5 deg with at most 1 %
    of samples saturated (measured 0.482 deg, 0.2 %)."""
    imp = Imperfections(payload=3.0, payload_frame="panda_hand_tcp", encoder=4096, delay=2,
                        mass_scale=1.2)
    outcome = execute(RunSpec(robot=RobotSpec("panda"), controller="ctc-adaptive",
                              imperfections=imp, duration=10.0))
    assert math.degrees(float(outcome.metrics.rms_error.max())) <= 0.5
    assert outcome.metrics.saturated_any <= 0.01
