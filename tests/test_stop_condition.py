"""A stop condition reads the plant's state at the sample it is asked about, on the compiled
closed loop as on the sample loop (the gain search's cut reads the plant's q)."""

from __future__ import annotations

import numpy as np
import pytest

from sfc_pin.control.laws import SFCTrackingController
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, simulate


@pytest.mark.parametrize("progress", [None, lambda done, total: None])
def test_a_stop_condition_sees_each_samples_state(arm, progress):
    """Every sample's ``plant.q``, ``plant.v`` and ``plant.speed`` seen by the stop condition
    are the recorded state of that sample (and its largest |v|), with and without progress
    calls (which split the compiled loop into stretches)."""
    plant = PinocchioPlant(arm, Friction.of(arm))
    law = SFCTrackingController(arm, SectorialFuzzyBank.paper(names=arm.joint_names))
    seen: dict[int, tuple[list[float], list[float], float]] = {}

    def stop(k: int, cmd: np.ndarray) -> bool:
        seen[k] = (plant.q.tolist(), plant.v.tolist(), plant.speed)
        return k == 700

    result = simulate(plant, law, paper_trajectory(), SimulationSettings(duration=1.0),
                      q0=np.zeros(2), stop=stop, progress=progress)
    assert not result.completed and sorted(seen) == list(range(701))
    np.testing.assert_array_equal(np.array([seen[k][0] for k in range(701)]), result.q)
    np.testing.assert_array_equal(np.array([seen[k][1] for k in range(701)]), result.v)
    np.testing.assert_array_equal([seen[k][2] for k in range(701)],
                                  np.abs(result.v).max(axis=1))
