"""Triangular memberships over a symmetric partition (paper Sec. 5.1)."""

from __future__ import annotations

import numpy as np
import pytest

from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.membership import NodeStack, cell, memberships, symmetric_nodes

NODES = symmetric_nodes((0.5, 2.0))


def _wide_samples(rng: np.random.Generator, nodes: np.ndarray, size: int) -> np.ndarray:
    """Random points inside and far beyond the outer nodes, plus the nodes themselves."""
    span = nodes[-1]
    return np.concatenate(
        [rng.uniform(-3.0 * span, 3.0 * span, size), rng.uniform(-span, span, size), nodes,
         [-1e9, 1e9]]
    )


def test_symmetric_nodes_layout() -> None:
    """K breakpoints give 2K + 1 nodes [-pK .. -p1, 0, p1 .. pK]."""
    np.testing.assert_array_equal(symmetric_nodes((0.1, 0.5, 3.0)),
                                  [-3.0, -0.5, -0.1, 0.0, 0.1, 0.5, 3.0])
    np.testing.assert_array_equal(symmetric_nodes([2.0]), [-2.0, 0.0, 2.0])


@pytest.mark.parametrize(
    ("breakpoints", "match"),
    [
        ((2.0, 0.5), r"strictly increasing"),
        ((1.0, 1.0), r"strictly increasing"),
        ((0.0, 1.0), r"positive\), received \(0\.0, 1\.0\)"),
        ((-1.0, 1.0), r"positive"),
        ((1.0, float("inf")), r"finite"),
        ((1.0, float("nan")), r"finite"),
        ((), r"non-empty"),
        ("ab", r"sequence of numbers"),
    ],
)
def test_symmetric_nodes_rejects_bad_breakpoints(breakpoints: object, match: str) -> None:
    """Breakpoints must be finite, positive and strictly increasing."""
    with pytest.raises(SettingsError, match=match):
        symmetric_nodes(breakpoints)  # type: ignore[arg-type]


def test_partition_of_unity_everywhere() -> None:
    """Memberships sum to one at every input, inside and beyond the outer nodes."""
    rng = np.random.default_rng(1)
    x = _wide_samples(rng, NODES, 500)
    mu = memberships(x, NODES)
    assert mu.shape == (x.size, 5)
    np.testing.assert_allclose(mu.sum(axis=-1), 1.0, rtol=0, atol=1e-15)
    assert np.all((mu >= 0.0) & (mu <= 1.0))
    assert np.all(np.count_nonzero(mu, axis=-1) <= 2)


def test_triangles_match_independent_interpolation() -> None:
    """Each set is the hat function of its node: np.interp of a one-hot vector of node values
    (np.interp holds the end values beyond the nodes, which are the shoulders)."""
    rng = np.random.default_rng(2)
    x = _wide_samples(rng, NODES, 400)
    mu = memberships(x, NODES)
    for k in range(NODES.size):
        hat = np.interp(x, NODES, np.eye(NODES.size)[k])
        np.testing.assert_allclose(mu[:, k], hat, rtol=0, atol=1e-15)


def test_shoulders_and_nodes_by_hand() -> None:
    """Outer sets are one beyond +-p2; at a node only its own set is one; half-way between two
    nodes the two sets are one half each."""
    mu = memberships([-7.0, 9.0, -2.0, -0.5, 0.0, 0.5, 2.0, 0.25, 1.25, -1.25], NODES)
    np.testing.assert_array_equal(mu[0], [1, 0, 0, 0, 0])
    np.testing.assert_array_equal(mu[1], [0, 0, 0, 0, 1])
    np.testing.assert_array_equal(mu[2:7], np.eye(5))
    np.testing.assert_allclose(mu[7], [0, 0, 0.5, 0.5, 0])
    np.testing.assert_allclose(mu[8], [0, 0, 0, 0.5, 0.5])
    np.testing.assert_allclose(mu[9], [0.5, 0.5, 0, 0, 0])


def test_memberships_keep_input_shape() -> None:
    """An input of shape (2, 3) gives memberships of shape (2, 3, N)."""
    assert memberships(np.zeros((2, 3)), NODES).shape == (2, 3, 5)
    assert memberships(0.3, NODES).shape == (5,)


def test_cell_agrees_with_memberships() -> None:
    """The (index, weight) helper puts 1 - w and w on the two sets that the memberships fire."""
    rng = np.random.default_rng(3)
    x = _wide_samples(rng, NODES, 300)
    index, weight = cell(x, NODES)
    mu = memberships(x, NODES)
    assert np.all((index >= 0) & (index <= NODES.size - 2))
    rows = np.arange(x.size)
    np.testing.assert_allclose(mu[rows, index], 1.0 - weight, atol=1e-15)
    np.testing.assert_allclose(mu[rows, index + 1], weight, atol=1e-15)
    beyond = np.abs(x) >= NODES[-1]
    assert np.all(np.isin(weight[beyond], (0.0, 1.0)))


def test_node_stack_rows_of_different_sizes() -> None:
    """A stack of inputs with 3, 5 and 7 nodes locates each column on its own nodes: the
    interpolated node values equal np.interp on that row alone (the padding of the shorter
    rows is never selected), and a NaN stays in its own column."""
    rows = [symmetric_nodes((1.0,)), NODES, symmetric_nodes((0.1, 0.4, 3.0))]
    stack = NodeStack(rows)
    rng = np.random.default_rng(4)
    x = np.stack([_wide_samples(rng, r, 100)[:200] for r in rows], axis=-1)
    x[7] = [np.nan, 0.3, np.inf]
    index, weight = stack.cell(x)
    for k, r in enumerate(rows):
        assert np.all((index[:, k] >= 0) & (index[:, k] <= r.size - 2))
        values = np.arange(r.size) ** 2.0  # any node values
        interp = (1 - weight[:, k]) * values[index[:, k]] + weight[:, k] * values[index[:, k] + 1]
        ok = ~np.isnan(x[:, k])
        np.testing.assert_allclose(interp[ok], np.interp(x[ok, k], r, values), atol=1e-12)
    assert np.isnan(weight[7, 0]) and np.isfinite(weight[7, 1:]).all()


def test_node_stack_rejects_bad_rows() -> None:
    """Every row must hold finite, strictly increasing nodes."""
    with pytest.raises(SettingsError, match=r"finite, strictly increasing"):
        NodeStack([NODES, [0.0, np.inf]])
    with pytest.raises(SettingsError, match=r"at least one input"):
        NodeStack([])


def test_bad_nodes_rejected() -> None:
    """Nodes that are not strictly increasing are refused with the values received."""
    with pytest.raises(SettingsError, match=r"strictly increasing values, received \[0\.0, 0\.0"):
        memberships(0.0, [0.0, 0.0, 1.0])
