"""Rule base and inference of one joint, paper eq. (7)-(8) and Table 1."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition, SectorialFuzzyController
from sfc_pin.fuzzy.simpful_reference import simpful_phi, simpful_system

from .conftest import require

# Paper Table 1, transcribed as printed (rows: position error NB..PB, columns: rate NB..PB).
PRINTED_TABLE_1 = """
NB NB NS Z  Z
NB NB NS Z  PS
NS NS Z  PS PS
NS Z  PS PB PB
Z  Z  PS PB PB
"""
LEVEL = {"NB": -2, "NS": -1, "Z": 0, "PS": 1, "PB": 2}
SHOULDER_SI = JointPartition(
    error=tuple(np.deg2rad([7.0, 180.0])), error_rate=tuple(np.deg2rad([45.0, 180.0])),
    output=tuple(np.deg2rad([2800.0, 7000.0])), name="shoulder",
)
ELBOW_SI = JointPartition(
    error=tuple(np.deg2rad([0.5, 90.0])), error_rate=tuple(np.deg2rad([90.0, 180.0])),
    output=tuple(np.deg2rad([3000.0, 6000.0])), name="elbow",
)
SIMPLE = JointPartition(error=(1.0, 3.0), error_rate=(2.0, 5.0), output=(10.0, 40.0), name="j")


def _samples(part: JointPartition, rng: np.random.Generator, size: int) -> tuple[np.ndarray, ...]:
    """Seeded inputs: near the inner nodes, across the partition and up to 4x beyond it."""
    def axis(p: tuple[float, ...]) -> np.ndarray:
        return np.concatenate([
            rng.uniform(-2.0 * p[0], 2.0 * p[0], size),
            rng.uniform(-p[-1], p[-1], size),
            rng.uniform(-4.0 * p[-1], 4.0 * p[-1], size),
        ])
    e, de = axis(part.error), axis(part.error_rate)
    rng.shuffle(de)
    return e, de


def test_table_1_is_the_printed_table() -> None:
    """TABLE_1 holds the levels of the paper's Table 1, rows l1 = -2..2, columns l2 = -2..2."""
    printed = tuple(tuple(LEVEL[w] for w in line.split())
                    for line in PRINTED_TABLE_1.strip().splitlines())
    assert printed == TABLE_1


def test_partition_normalises_inputs_to_tuples() -> None:
    """Lists and arrays are copied into tuples of floats / ints (a frozen, hashable value)."""
    rules = [list(row) for row in TABLE_1]
    part = JointPartition(error=np.array([1, 2]), error_rate=[0.5, 1],  # type: ignore[arg-type]
                          output=[3, 4], rules=rules, name="a")  # type: ignore[arg-type]
    assert part.error == (1.0, 2.0) and all(type(v) is float for v in part.error)
    assert part.error_rate == (0.5, 1.0)
    assert part.rules == TABLE_1 and isinstance(part.rules, tuple)
    rules[0][0] = 2  # the partition holds its own copy
    assert part.rules[0][0] == -2
    assert hash(part) == hash(JointPartition((1.0, 2.0), (0.5, 1.0), (3.0, 4.0), TABLE_1, "a"))


def test_table_values_follow_levels() -> None:
    """Level k maps to sign(k) * y_|k|, level 0 to 0."""
    table = SIMPLE.table
    expected = np.array([[{-2: -40.0, -1: -10.0, 0: 0.0, 1: 10.0, 2: 40.0}[k] for k in row]
                         for row in TABLE_1])
    np.testing.assert_array_equal(table, expected)
    np.testing.assert_array_equal(SIMPLE.error_nodes, [-3.0, -1.0, 0.0, 1.0, 3.0])
    np.testing.assert_array_equal(SIMPLE.error_rate_nodes, [-5.0, -2.0, 0.0, 2.0, 5.0])
    assert SIMPLE.shape == (5, 5)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"error": (3.0, 1.0)}, SettingsError,
         r"joint 'j': field 'error': expected 0 < p1 < p2 < .*received \(3\.0, 1\.0\)"),
        ({"error": (0.0, 1.0)}, SettingsError, r"joint 'j': field 'error': .*positive"),
        ({"error_rate": (1.0, 1.0)}, SettingsError, r"field 'error_rate': expected 0 < p1"),
        ({"error_rate": (1.0, float("nan"))}, SettingsError,
         r"field 'error_rate': expected finite values"),
        ({"output": (40.0, 10.0)}, SettingsError,
         r"joint 'j': field 'output': expected 0 < y1 < y2 < .*received \(40\.0, 10\.0\)"),
        ({"output": (-1.0, 10.0)}, SettingsError, r"field 'output'"),
        ({"rules": TABLE_1[:4]}, SettingsError,
         r"joint 'j': field 'rules': expected an odd number of rows, received 4"),
        ({"rules": tuple(row[:4] for row in TABLE_1)}, SettingsError,
         r"expected an odd number of columns, received 4"),
        ({"rules": (*TABLE_1[:4], (0, 0, 0))}, SettingsError,
         r"expected a rectangular table, received rows of lengths \[3, 5\]"),
        ({"rules": TABLE_1[:3]}, SettingsError,
         r"expected 5 rows \(2 \* len\(error\) \+ 1\), received 3"),
        ({"rules": tuple(row[1:4] for row in TABLE_1)}, SettingsError,
         r"expected 5 columns \(2 \* len\(error_rate\) \+ 1\), received 3"),
        ({"rules": ((0, 0, 0, 0, 3), *TABLE_1[1:])}, SettingsError,
         r"row 0, column 4: expected a level in \[-2, 2\] \(len\(output\) = 2\), received 3"),
        ({"rules": ((0, 0, 0.5, 0, 0), *TABLE_1[1:])}, SettingsError,
         r"row 0, column 2: expected an integer level, received 0\.5"),
        ({"rules": ((True, 0, 0, 0, 0), *TABLE_1[1:])}, SettingsError,
         r"expected an integer level, received True"),
        ({"rules": "table"}, SettingsError, r"expected a table"),
        ({"name": 3}, SettingsError, r"field 'name': expected a string, received 3"),
    ],
)
def test_partition_validation_messages(kwargs: dict[str, Any], error: type, match: str) -> None:
    """Invalid partitions and tables are refused, naming the joint, the field, what was
    expected and what was received."""
    base: dict[str, Any] = {
        "error": (1.0, 3.0), "error_rate": (2.0, 5.0), "output": (10.0, 40.0), "name": "j",
    }
    base.update(kwargs)
    with pytest.raises(error, match=match) as info:
        JointPartition(**base)
    assert isinstance(info.value, SettingsError)
    if "name" not in kwargs:
        assert info.value.joint == "j"
        assert info.value.field == next(iter(kwargs))


def test_any_odd_table_shape_is_accepted() -> None:
    """A 3 x 7 table (one error breakpoint, three rate breakpoints, three outputs) works and
    interpolates its own nodes."""
    rules = ((-3, -2, -1, -1, 0, 1, 1), (-2, -1, -1, 0, 1, 1, 2), (-1, -1, 0, 1, 1, 2, 3))
    part = JointPartition(error=(0.5,), error_rate=(1.0, 2.0, 4.0), output=(1.0, 2.0, 5.0),
                          rules=rules, name="odd")
    ctrl = SectorialFuzzyController(part)
    e, de = np.meshgrid(part.error_nodes, part.error_rate_nodes, indexing="ij")
    np.testing.assert_array_equal(ctrl(e, de), part.table)
    assert part.table[2, 6] == 5.0 and part.table[0, 0] == -5.0


def test_outputs_at_nodes_are_the_singletons() -> None:
    """At every node pair the output is exactly the rule's singleton (one rule fires fully)."""
    ctrl = SectorialFuzzyController(SHOULDER_SI)
    table = SHOULDER_SI.table
    for i, e in enumerate(SHOULDER_SI.error_nodes):
        for j, de in enumerate(SHOULDER_SI.error_rate_nodes):
            assert ctrl(float(e), float(de)) == table[i, j]
            assert ctrl(np.array([e]), np.array([de]))[0] == table[i, j]
            assert ctrl.evaluate_eq8(e, de) == pytest.approx(table[i, j], rel=1e-15)


def test_midpoints_by_hand() -> None:
    """Half-way between two nodes the output is their average; at a cell centre, the average
    of the four corner singletons; beyond the outer nodes it stays at the boundary value."""
    ctrl = SectorialFuzzyController(SIMPLE)
    # e = 0.5 (between Z and PS), de = 0: rules (Z, Z) = 0 and (PS, Z) = PS = 10
    assert ctrl(0.5, 0.0) == pytest.approx(5.0)
    # e = 2 (between PS and PB), de = 3.5 (between PS and PB): PB, PB, PB, PB = 40
    assert ctrl(2.0, 3.5) == pytest.approx(40.0)
    # e = -0.5, de = 1: cell (NS..Z) x (Z..PS): NS, Z, Z, PS = -10, 0, 0, 10 -> 0
    assert ctrl(-0.5, 1.0) == pytest.approx(0.0, abs=1e-12)
    # e = 0.5, de = -1: (Z, NS) = -10, (Z, Z) = 0, (PS, NS) = 0, (PS, Z) = 10 -> 0
    assert ctrl(0.5, -1.0) == pytest.approx(0.0, abs=1e-12)
    # e = 2, de = -3.5: (PS, NB) = -10, (PS, NS) = 0, (PB, NB) = 0, (PB, NS) = 0 -> -2.5
    assert ctrl(2.0, -3.5) == pytest.approx(-2.5)
    # beyond: e = 100, de = -100 is the corner (PB, NB) = 0; e = 100, de = 3.5 is 40
    assert ctrl(100.0, -100.0) == 0.0
    assert ctrl(100.0, 3.5) == pytest.approx(40.0)
    assert ctrl(-1e6, 0.0) == -10.0


def test_fast_path_equals_literal_eq8() -> None:
    """The bilinear fast path equals eq. (8) evaluated literally (sums of products of
    memberships over their sum), inside and beyond the outer breakpoints."""
    rng = np.random.default_rng(11)
    for part in (SHOULDER_SI, ELBOW_SI, SIMPLE):
        ctrl = SectorialFuzzyController(part)
        e, de = _samples(part, rng, 2000)
        fast = ctrl(e, de)
        literal = ctrl.evaluate_eq8(e, de)
        scale = max(part.output)
        np.testing.assert_allclose(fast, literal, rtol=0, atol=1e-13 * scale)


def test_scalar_path_equals_array_path() -> None:
    """Two floats give a float equal to the array evaluation of the same point."""
    rng = np.random.default_rng(12)
    ctrl = SectorialFuzzyController(ELBOW_SI)
    e, de = _samples(ELBOW_SI, rng, 200)
    array = ctrl(e, de)
    for k in range(e.size):
        value = ctrl(float(e[k]), float(de[k]))
        assert isinstance(value, float)
        assert value == array[k]


def test_broadcasting_and_non_finite_inputs() -> None:
    """Inputs broadcast like NumPy arrays; infinite inputs are clamped; NaN gives NaN."""
    ctrl = SectorialFuzzyController(SIMPLE)
    e = np.linspace(-4, 4, 7)[:, None]
    de = np.linspace(-6, 6, 5)[None, :]
    out = ctrl(e, de)
    assert out.shape == (7, 5)
    np.testing.assert_array_equal(out[3], ctrl(np.zeros(5), de[0]))
    assert ctrl(np.inf, -np.inf) == ctrl(3.0, -5.0)
    assert ctrl(np.array(np.inf), np.array(2.0)) == ctrl(3.0, 2.0)
    assert np.isnan(ctrl(np.nan, 0.0))
    assert np.isnan(ctrl(np.array([np.nan]), np.array([0.0]))[0])


@pytest.mark.parametrize("part", [SHOULDER_SI, ELBOW_SI, SIMPLE], ids=lambda p: p.name)
def test_agrees_with_simpful(part: JointPartition) -> None:
    """phi agrees with the independent library simpful (Sugeno inference, product AND, the 25
    rules of Table 1) on seeded random inputs, including beyond the outer breakpoints."""
    require("simpful")
    fs = simpful_system(part)
    ctrl = SectorialFuzzyController(part)
    rng = np.random.default_rng(7)
    e, de = _samples(part, rng, 70)
    ours = ctrl(e, de)
    theirs = np.empty_like(ours)
    for k in range(e.size):
        theirs[k] = simpful_phi(fs, e[k], de[k])
    assert np.any(np.abs(e) > part.error[-1]) and np.any(np.abs(de) > part.error_rate[-1])
    np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9)
