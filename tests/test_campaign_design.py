"""The paired design: factors from (seed, robot, sample) only, inside their ranges."""

from __future__ import annotations

import numpy as np

from sfc_pin.campaign.design import sample_factors
from sfc_pin.campaign.spec import parse_campaign
from tests.test_campaign_support import TINY, tiny


def _spec(**changes):
    return parse_campaign(tiny(**changes))


def test_factors_depend_only_on_seed_robot_and_sample():
    """Other controllers, other robots, more runs or a longer run change nothing."""
    base = _spec()
    other = _spec(controllers=["ctc"], robots=["ur5", "panda", "cicese_arm2"], runs=50,
                  duration=2.0)
    for robot in ("cicese_arm2", "ur5"):
        for i in range(2):
            assert sample_factors(base, robot, i, 6) == sample_factors(other, robot, i, 6)


def test_each_factor_has_its_own_stream():
    """Varying one more factor leaves the others' values unchanged."""
    few = _spec(vary={"payload": [0.0, 1.0]})
    many = _spec()
    for i in range(5):
        assert sample_factors(few, "ur5", i, 6).payload == \
            sample_factors(many, "ur5", i, 6).payload


def test_samples_robots_and_seeds_differ():
    """Different samples, robots or seeds draw different plants."""
    spec = _spec()
    a = sample_factors(spec, "ur5", 0, 6)
    assert a != sample_factors(spec, "ur5", 1, 6)
    assert a != sample_factors(spec, "cicese_arm2", 0, 6)
    assert a != sample_factors(_spec(seed=4), "ur5", 0, 6)


def test_values_stay_in_their_ranges_and_levels():
    """Uniform factors inside [low, high], levels from the list, every level drawn, signs
    +/-1 per joint, unvaried factors nominal."""
    spec = _spec(vary={**TINY["vary"], "payload": {"levels": [0.0, 0.5, 1.0]}})
    draws = [sample_factors(spec, "ur5", i, 6) for i in range(300)]
    assert {d.payload for d in draws} == {0.0, 0.5, 1.0}
    assert {d.encoder for d in draws} == {4096, 16384, 65536}
    scales = np.array([d.mass_scale for d in draws])
    assert scales.min() >= 0.9 and scales.max() <= 1.1 and scales.std() > 0.04
    errors = np.array([d.initial_error for d in draws])
    assert errors.min() >= 0.0 and errors.max() <= 0.2
    signs = np.array([d.signs for d in draws])
    assert signs.shape == (300, 6) and set(np.unique(signs)) == {-1.0, 1.0}
    assert all(d.delay == 0 for d in draws)
    offset = draws[0].start_offset()
    np.testing.assert_array_equal(np.abs(offset), np.full(6, draws[0].initial_error))
    nominal = sample_factors(_spec(vary={}), "ur5", 0, 6)
    assert (nominal.payload, nominal.mass_scale, nominal.friction_scale,
            nominal.initial_error, nominal.encoder) == (0.0, 1.0, 1.0, 0.0, None)
