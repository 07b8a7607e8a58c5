"""A campaign without ``design_payload`` means what ``track`` does without
``--design-payload``: the default design sized for the heaviest payload the motion can
carry, the adaptive laws keeping the unsized bank; a number means exactly that payload."""

from __future__ import annotations

import numpy as np
import pytest

from sfc_pin.campaign.run import RunKey, key_run, robot_context
from sfc_pin.campaign.spec import parse_campaign
from sfc_pin.control.design import design_bank
from sfc_pin.errors import SettingsError
from sfc_pin.runs.prepare import prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec

DOC = {"runs": 1, "robots": ["cicese_arm2"], "controllers": ["sfc", "sfc-adaptive"],
       "run": {"duration": 1.0}}


def _outputs(bank) -> np.ndarray:
    """Every joint's output singletons y1, y2 [N m] side by side."""
    return np.array([p.output for p in bank.partitions])


@pytest.mark.parametrize(("given", "expected"), [({}, None), ({"design_payload": 0}, 0.0),
                                                 ({"design_payload": 2.5}, 2.5)])
def test_the_key_reaches_every_run_as_given(given, expected):
    """Absent: RunSpec.design_payload None, as track without the option; a number: that
    payload [kg], for every law of the campaign."""
    spec = parse_campaign({**DOC, "run": {**DOC["run"], **given}})
    assert spec.robots[0].run["design_payload"] == expected
    for law in spec.controllers:
        assert key_run(spec, RunKey("cicese_arm2", law, 0)).design_payload == expected


def test_absent_key_gives_each_law_the_bank_track_gives_it():
    """Without the key, sfc's bank is the one ``track cicese_arm2`` prepares (sized for a
    payload, so larger than the unsized design's), sfc-adaptive's is the design sized for no
    payload and not stiffened (design_bank(..., payload=0, stiffen=False)), as track gives
    the adaptive laws."""
    spec = parse_campaign(DOC)
    entry = spec.robots[0]
    track = prepare(RunSpec(robot=RobotSpec("cicese_arm2"), duration=1.0))
    unsized = design_bank(track.robot, track.trajectory, 1.0, dt=1e-3, payload=0.0,
                          stiffen=False).bank
    sfc = _outputs(robot_context(spec, entry, controller="sfc").bank)
    adaptive = _outputs(robot_context(spec, entry, controller="sfc-adaptive").bank)
    np.testing.assert_array_equal(sfc, _outputs(track.bank))
    np.testing.assert_array_equal(adaptive, _outputs(unsized))
    assert np.all(sfc >= adaptive) and np.any(sfc > adaptive)


def test_a_negative_design_payload_is_refused():
    """A design payload below 0 kg is a SettingsError naming the key."""
    with pytest.raises(SettingsError,
                       match=r"^run.design_payload: expected a finite number >= 0 \[kg\]"):
        parse_campaign({**DOC, "run": {**DOC["run"], "design_payload": -1}})


@pytest.mark.slow
def test_each_sample_gets_the_design_track_gives_its_sensing():
    """With encoders varied, the context a row runs on is the one ``prepare`` makes of that
    row's own RunSpec (the default design told the encoder's noise, as track tells it), and
    it is among the contexts shipped to workers."""
    from sfc_pin.campaign.run import prepared_contexts, sensing_levels
    from sfc_pin.runs.prepare import context_key

    spec = parse_campaign({**DOC, "runs": 3, "vary": {"encoder": ["ideal", 1024]}})
    assert sensing_levels(spec, spec.robots[0]) == ((None, None), (1024, "observer"))
    shipped = prepared_contexts(spec)
    entry = spec.robots[0]
    seen = set()
    for sample in range(spec.runs):
        run = key_run(spec, RunKey("cicese_arm2", "sfc", sample))
        sensing = (run.imperfections.encoder, run.imperfections.velocity_estimator)
        seen.add(sensing)
        context = robot_context(spec, entry, controller="sfc", sensing=sensing)
        assert context_key(run) in shipped
        np.testing.assert_array_equal(_outputs(context.bank), _outputs(prepare(run).bank))
    assert seen == set(sensing_levels(spec, entry))  # both sensings met
