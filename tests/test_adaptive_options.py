"""What the adaptive laws estimate, chosen per run: ``RunSpec.estimate_friction`` and
``RunSpec.estimate_com``, checked once and forwarded by the law registry."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sfc_pin
from sfc_pin.control.registry import make_controller
from sfc_pin.errors import SettingsError
from sfc_pin.runs.spec import RobotSpec, RunSpec

ARM = RobotSpec("cicese_arm2")


@pytest.mark.parametrize("law", ["sfc-adaptive", "ctc-adaptive"])
@pytest.mark.parametrize(("friction", "com"), [(True, False), (False, False), (False, True),
                                               (True, True)])
def test_registry_forwards_what_is_estimated(arm, law, friction, com):
    """make_controller hands both flags to the adaptive laws: the estimate holds the mass,
    three first moments with estimate_com and 2 n friction values with estimate_friction,
    and the law's estimates say which."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    ctrl = make_controller(law, arm, bank, estimate_friction=friction, estimate_com=com)
    assert ctrl.gains.size == 1 + 3 * com + 2 * arm.nv * friction
    est = ctrl.estimates
    assert (est.viscous is not None) == friction and (est.com is not None) == com


@pytest.mark.parametrize("law", ["sfc", "ctc", "ctc-bounded", "ctc-matched"])
def test_laws_that_estimate_nothing_refuse_a_centre_of_mass(arm, law):
    """A law without an estimate refuses estimate_com=True (SettingsError naming the field),
    in the registry and in RunSpec, and ignores estimate_friction either way."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    with pytest.raises(SettingsError, match=f"^estimate_com: {law} estimates nothing") as info:
        make_controller(law, arm, bank, estimate_com=True)
    assert info.value.field == "estimate_com"
    with pytest.raises(SettingsError, match=r"^estimate_com: ") as info:
        RunSpec(robot=ARM, controller=law, estimate_com=True)
    assert info.value.field == "estimate_com"
    tau = [make_controller(law, arm, bank, estimate_friction=flag).torque(
        np.zeros(2), np.ones(2), np.full(2, 0.1), np.zeros(2), np.zeros(2)) for flag in (True,
                                                                                      False)]
    np.testing.assert_array_equal(tau[0], tau[1])


@pytest.mark.parametrize("name", ["estimate_friction", "estimate_com"])
@pytest.mark.parametrize("value", [1, "yes", None, np.bool_(True)])
def test_run_spec_flags_are_booleans(name, value):
    """Each flag is true or false; anything else is refused naming the field."""
    with pytest.raises(SettingsError, match=f"^{name}: expected true or false") as info:
        RunSpec(robot=ARM, controller="sfc-adaptive", **{name: value})
    assert info.value.field == name


def test_run_spec_keeps_the_flags_through_json():
    """to_dict writes both flags and from_dict reads them back, through JSON, so that a rerun
    estimates what the run estimated; a record written before the flags existed reads back
    with the defaults (friction estimated, no centre of mass)."""
    spec = RunSpec(robot=ARM, controller="ctc-adaptive", estimate_friction=False,
                   estimate_com=True)
    data = json.loads(json.dumps(spec.to_dict()))
    assert (data["estimate_friction"], data["estimate_com"]) == (False, True)
    back = RunSpec.from_dict(data)
    assert back == spec
    old = {k: v for k, v in data.items() if k not in ("estimate_friction", "estimate_com")}
    default = RunSpec.from_dict(old)
    assert (default.estimate_friction, default.estimate_com) == (True, False)
