"""The decoupled bank Phi of paper eq. (3)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import PAPER_PARTITIONS_DEG, SectorialFuzzyBank
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition, SectorialFuzzyController


def _random_partitions(rng: np.random.Generator, n: int, mixed: bool) -> list[JointPartition]:
    """n seeded random partitions; with ``mixed`` the table shapes differ between joints."""
    parts = []
    for k in range(n):
        k1, k2 = (int(rng.integers(1, 4)), int(rng.integers(1, 4))) if mixed else (2, 2)
        ky = max(k1, k2)
        rules = rng.integers(-ky, ky + 1, size=(2 * k1 + 1, 2 * k2 + 1))
        parts.append(JointPartition(
            error=tuple(np.cumsum(rng.uniform(0.01, 1.0, k1))),
            error_rate=tuple(np.cumsum(rng.uniform(0.1, 3.0, k2))),
            output=tuple(np.cumsum(rng.uniform(1.0, 50.0, ky))),
            rules=TABLE_1 if not mixed and k % 2 == 0 else tuple(map(tuple, rules.tolist())),
            name=f"joint{k}",
        ))
    return parts


def _inputs(bank: SectorialFuzzyBank, rng: np.random.Generator, rows: int) -> tuple[np.ndarray,
                                                                                      np.ndarray]:
    """Seeded (rows, n) errors and rates, reaching three times beyond the outer nodes."""
    pk = np.array([p.error[-1] for p in bank.partitions])
    rk = np.array([p.error_rate[-1] for p in bank.partitions])
    return rng.uniform(-3, 3, (rows, bank.n)) * pk, rng.uniform(-3, 3, (rows, bank.n)) * rk


def test_paper_bank_is_section_6_in_radians() -> None:
    """paper() holds the printed Sec. 6 partitions with deg2rad applied to every value."""
    assert PAPER_PARTITIONS_DEG[0].error == (7.0, 180.0)
    assert PAPER_PARTITIONS_DEG[0].error_rate == (45.0, 180.0)
    assert PAPER_PARTITIONS_DEG[0].output == (2800.0, 7000.0)
    assert PAPER_PARTITIONS_DEG[1].error == (0.5, 90.0)
    assert PAPER_PARTITIONS_DEG[1].error_rate == (90.0, 180.0)
    assert PAPER_PARTITIONS_DEG[1].output == (3000.0, 6000.0)
    bank = SectorialFuzzyBank.paper()
    assert bank.names == ("shoulder", "elbow") and bank.n == 2 and len(bank) == 2
    shoulder, elbow = bank.partitions
    assert shoulder.error == (7 * np.pi / 180, np.pi)
    assert shoulder.error_rate == (np.pi / 4, np.pi)
    assert shoulder.output == pytest.approx((2800 * np.pi / 180, 7000 * np.pi / 180), rel=1e-15)
    assert elbow.error == pytest.approx((0.5 * np.pi / 180, np.pi / 2), rel=1e-15)
    assert elbow.output == pytest.approx((3000 * np.pi / 180, 6000 * np.pi / 180), rel=1e-15)
    assert shoulder.rules == TABLE_1 and elbow.rules == TABLE_1
    assert SectorialFuzzyBank.paper(names=("q1", "q2")).names == ("q1", "q2")


def test_si_bank_is_the_degree_bank_converted() -> None:
    """Converting breakpoints and singletons to radians equals running the printed table on
    degrees and converting the output: Phi_SI(e, de) = rad(Phi_deg(deg(e), deg(de)))."""
    si = SectorialFuzzyBank.paper()
    deg = SectorialFuzzyBank(PAPER_PARTITIONS_DEG)
    e, de = _inputs(si, np.random.default_rng(5), 500)
    np.testing.assert_allclose(si(e, de), np.deg2rad(deg(np.rad2deg(e), np.rad2deg(de))),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("mixed", [False, True], ids=["same-shape", "mixed-shapes"])
def test_bank_equals_joint_controllers(mixed: bool) -> None:
    """Each output of bank(e, de) for (n,) inputs is that joint's own phi(e_i, de_i)."""
    rng = np.random.default_rng(21 + mixed)
    bank = SectorialFuzzyBank(_random_partitions(rng, 7, mixed))
    e_rows, de_rows = _inputs(bank, rng, 200)
    for e, de in zip(e_rows, de_rows, strict=True):
        out = bank(e, de)
        assert out.shape == (7,)
        expected = [c(float(x), float(y)) for c, x, y in zip(bank.controllers, e, de, strict=True)]
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("mixed", [False, True], ids=["same-shape", "mixed-shapes"])
def test_batched_inputs_equal_rows(mixed: bool) -> None:
    """A (T, n) input gives the (T, n) array of per-row results, and (T1, T2, n) works too."""
    rng = np.random.default_rng(31 + mixed)
    bank = SectorialFuzzyBank(_random_partitions(rng, 5, mixed))
    e, de = _inputs(bank, rng, 64)
    batched = bank(e, de)
    assert batched.shape == (64, 5)
    rows = np.array([bank(a, b) for a, b in zip(e, de, strict=True)])
    np.testing.assert_allclose(batched, rows, rtol=1e-12, atol=1e-12)
    cube = bank(e.reshape(8, 8, 5), de.reshape(8, 8, 5))
    np.testing.assert_allclose(cube.reshape(64, 5), rows, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("mixed", [False, True], ids=["same-shape", "mixed-shapes"])
def test_batched_bank_equals_literal_eq8(mixed: bool) -> None:
    """The one NumPy evaluation of a batch (every joint's table on one padded grid) equals
    eq. (8) evaluated literally, joint by joint, inside and beyond the partitions."""
    rng = np.random.default_rng(41 + mixed)
    bank = SectorialFuzzyBank(_random_partitions(rng, 6, mixed))
    e, de = _inputs(bank, rng, 300)
    out = bank(e, de)
    for k, ctrl in enumerate(bank.controllers):
        np.testing.assert_allclose(out[:, k], ctrl.evaluate_eq8(e[:, k], de[:, k]),
                                   rtol=1e-12, atol=1e-9)


def test_bank_at_nodes_and_lists() -> None:
    """At the nodes the bank returns the table singletons; plain lists are accepted."""
    bank = SectorialFuzzyBank.paper()
    s, el = bank.partitions
    out = bank([s.error[0], -el.error[1]], [-s.error_rate[1], 0.0])
    # shoulder: (PS, NB) = NS = -y1; elbow: (NB, Z) = NS = -y1
    np.testing.assert_allclose(out, [-s.output[0], -el.output[0]], rtol=1e-14)


def test_non_finite_inputs_stay_in_their_joint() -> None:
    """An infinite input is clamped like the joint's own controller; a NaN only makes its own
    joint's output NaN."""
    bank = SectorialFuzzyBank(_random_partitions(np.random.default_rng(3), 4, False))
    e = np.array([np.inf, 0.2, np.nan, -0.1])
    de = np.array([0.3, -np.inf, 0.1, 0.0])
    out = bank(e, de)
    expected = [c(float(x), float(y)) for c, x, y in zip(bank.controllers, e, de, strict=True)]
    np.testing.assert_array_equal(np.isnan(out), [False, False, True, False])
    np.testing.assert_allclose(out[[0, 1, 3]], np.array(expected)[[0, 1, 3]], rtol=1e-12)
    batched = bank(np.stack([e, np.zeros(4)]), np.stack([de, np.zeros(4)]))
    np.testing.assert_array_equal(np.isnan(batched[0]), [False, False, True, False])
    np.testing.assert_allclose(batched[1], bank(np.zeros(4), np.zeros(4)), atol=1e-12)


def test_accessors_and_with_names() -> None:
    """n, names, partitions and controllers follow the partitions; with_names renames only."""
    parts = _random_partitions(np.random.default_rng(4), 3, True)
    bank = SectorialFuzzyBank(parts)
    assert bank.n == 3 and bank.names == ("joint0", "joint1", "joint2")
    assert bank.partitions == tuple(parts)
    assert all(isinstance(c, SectorialFuzzyController) for c in bank.controllers)
    assert [c.partition for c in bank.controllers] == parts
    renamed = bank.with_names(["a", "b", "c"])
    assert renamed.names == ("a", "b", "c")
    for old, new in zip(bank.partitions, renamed.partitions, strict=True):
        assert (old.error, old.error_rate, old.output, old.rules) == (
            new.error, new.error_rate, new.output, new.rules)
    e, de = _inputs(bank, np.random.default_rng(0), 10)
    np.testing.assert_array_equal(bank(e, de), renamed(e, de))


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda p: SectorialFuzzyBank([p, p]),
         r"joint names must be unique, received \['j', 'j'\] \(repeated: j\)"),
        (lambda p: SectorialFuzzyBank([JointPartition(p.error, p.error_rate, p.output)]),
         r"every partition of a bank needs a name"),
        (lambda p: SectorialFuzzyBank([]), r"at least one joint partition"),
        (lambda p: SectorialFuzzyBank([p, "x"]),  # type: ignore[list-item]
         r"partition 1: expected a JointPartition, received str"),
        (lambda p: SectorialFuzzyBank([p]).with_names(["a", "b"]),
         r"expected 1 names \(one per joint\), received 2"),
        (lambda p: SectorialFuzzyBank.paper(names=("a",)),
         r"the paper's bank has 2 joints, received 1 names"),
    ],
)
def test_bank_construction_errors(
    build: Callable[[JointPartition], object], match: str
) -> None:
    """Bad banks are refused with messages that say what was expected and received."""
    part = JointPartition((1.0, 2.0), (1.0, 2.0), (1.0, 2.0), name="j")
    with pytest.raises(SettingsError, match=match):
        build(part)


@pytest.mark.parametrize(
    ("e", "de"),
    [(np.zeros(3), np.zeros(3)), (np.zeros(2), np.zeros((1, 2))), (np.zeros(1), np.zeros(1)),
     (0.0, 0.0), (np.zeros((4, 3)), np.zeros((4, 3)))],
)
def test_bank_rejects_wrong_shapes(e: np.ndarray, de: np.ndarray) -> None:
    """Inputs must both have shape (n,) or (..., n); a (1,) input is not broadcast."""
    bank = SectorialFuzzyBank.paper()
    with pytest.raises(SettingsError, match=r"expected e and de of the same shape .* n = 2"):
        bank(e, de)


def test_a_bank_pickles_and_evaluates_the_same():
    """A bank crosses process boundaries (process pools, Dask workers): unpickled, it
    evaluates exactly as the original, on the compiled path too."""
    import pickle

    bank = SectorialFuzzyBank.paper()
    copy = pickle.loads(pickle.dumps(bank))
    rng = np.random.default_rng(5)
    e, de = rng.uniform(-4, 4, (50, 2)), rng.uniform(-6, 6, (50, 2))
    assert np.array_equal(copy(e, de), bank(e, de))
    assert np.array_equal(copy(e[0], de[0]), bank(e[0], de[0]))
    assert copy.names == bank.names
