"""The value checks every boundary uses (sfc_pin.values)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sfc_pin.errors import SettingsError
from sfc_pin.values import describe, flag, integer, is_number, number, numbers


def test_numbers_are_real_and_not_booleans():
    assert all(is_number(x) for x in (1, 1.5, np.int32(2), np.float64(0.5), math.nan))
    assert not any(is_number(x) for x in (True, np.bool_(False), "1", None, [1.0], 1j))


@pytest.mark.parametrize(("kwargs", "good", "bad"), [
    ({}, [-1e9, 0.0, 3], [math.nan, math.inf, -math.inf, "3", True]),
    ({"low": 0}, [0, 0.0, 2.5], [-1e-12, math.nan]),
    ({"low": 0, "above": True}, [1e-300, 7], [0, 0.0, -1]),
    ({"low": 1e-6, "high": 1e6}, [1e-6, 1e6, 1], [9e-7, 1.0000001e6, 0]),
    ({"high": 2}, [-5, 2], [2.0000001]),
])
def test_number_keeps_its_bounds(kwargs, good, bad):
    for x in good:
        assert number("x", x, **kwargs) == float(x)
        assert type(number("x", x, **kwargs)) is float
    for x in bad:
        with pytest.raises(SettingsError) as info:
            number("x", x, **kwargs)
        assert str(info.value) == f"x: expected {describe(**kwargs)}, got {x!r}"
        assert info.value.field == "x" and info.value.value is x


def test_messages_name_the_bounds_and_unit():
    assert describe() == "a finite number"
    assert describe(low=0, above=True, unit="[s]") == "a finite number > 0 [s]"
    assert describe(low=0) == "a finite number >= 0"
    assert describe(low=1e-6, high=1e6) == "a finite number between 1e-06 and 1e+06"
    assert describe(high=3, many=True) == "finite numbers <= 3"
    with pytest.raises(SettingsError, match=r"^dt: expected a finite number > 0 \[s\], got 0$"):
        number("dt", 0, low=0, above=True, unit="[s]")


def test_the_field_is_the_callers():
    with pytest.raises(SettingsError) as info:
        number("duration", -1.0, low=0, above=True, field="run.duration")
    assert info.value.field == "run.duration" and info.value.value == -1.0


def test_numbers_take_one_or_many_and_refuse_any_bad_one():
    assert numbers("kp", 4) == (4.0,)
    assert numbers("kp", [1, 2.5], low=0, above=True) == (1.0, 2.5)
    assert numbers("kp", np.array([3.0, 4.0])) == (3.0, 4.0)
    assert numbers("kp", ()) == ()
    with pytest.raises(SettingsError, match=r"^kp: expected finite numbers > 0, got \[1, 0\]$"):
        numbers("kp", [1, 0], low=0, above=True)
    with pytest.raises(SettingsError, match="finite numbers"):
        numbers("e", [0.1, math.nan])


def test_integer_refuses_floats_and_booleans():
    assert integer("runs", 3, low=1) == 3 and type(integer("runs", np.int64(3))) is int
    for x in (0, 2.0, True, "3", None):
        with pytest.raises(SettingsError, match=r"^runs: expected an integer >= 1, got "):
            integer("runs", x, low=1)
    with pytest.raises(SettingsError, match=r"^n: expected an integer, got 1.5$"):
        integer("n", 1.5)


def test_flag_is_true_or_false_and_a_numpy_bool_only_where_asked():
    assert flag("saturate", True) is True and flag("saturate", False) is False
    assert flag("estimate_com", np.bool_(True), numpy=True) is True
    for x in (1, 0, "yes", None, np.bool_(False)):
        with pytest.raises(SettingsError, match=r"^saturate: expected true or false, got ") \
                as info:
            flag("saturate", x)
        assert info.value.field == "saturate" and info.value.value is x


def test_a_laws_flags_are_refused_as_a_runs(arm):
    """An adaptive law's estimate flags are refused with the words RunSpec uses for them."""
    from sfc_pin.control.adaptive import AdaptiveSFCController
    from sfc_pin.fuzzy.bank import SectorialFuzzyBank
    from sfc_pin.runs.spec import RobotSpec, RunSpec

    bank = SectorialFuzzyBank.paper(names=arm.joint_names)
    with pytest.raises(SettingsError) as from_law:
        AdaptiveSFCController(arm, bank, estimate_com="yes")
    with pytest.raises(SettingsError) as from_spec:
        RunSpec(robot=RobotSpec("cicese_arm2"), controller="sfc-adaptive", estimate_com="yes")
    assert str(from_law.value) == str(from_spec.value)
    assert str(from_law.value) == "estimate_com: expected true or false, got 'yes'"


def test_a_laws_gains_are_checked_as_a_runs(arm):
    """Computed torque's gains are refused with the words RunSpec uses for them; one gain is
    every joint's, and a wrong count names the robot's."""
    from sfc_pin.control.laws import ComputedTorqueController
    from sfc_pin.runs.spec import RobotSpec, RunSpec

    law = ComputedTorqueController(arm, 4.0, [1.0, 2.0])
    assert law.kp.tolist() == [4.0, 4.0] and law.kv.tolist() == [1.0, 2.0]
    assert not law.kp.flags.writeable
    for bad in (-1.0, 0.0, np.nan):
        with pytest.raises(SettingsError) as from_law:
            ComputedTorqueController(arm, bad, 1.0)
        with pytest.raises(SettingsError) as from_spec:
            RunSpec(robot=RobotSpec("cicese_arm2"), controller="ctc", kp=(bad,))
        assert str(from_law.value).split(", got")[0] == str(from_spec.value).split(", got")[0]
        assert str(from_law.value).startswith("kp: expected finite numbers > 0")
    with pytest.raises(SettingsError, match=r"^kv: expected a scalar or 2 values, got shape"):
        ComputedTorqueController(arm, 1.0, [1.0, 2.0, 3.0])
