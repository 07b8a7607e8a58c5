"""One joint's controller in the independent library simpful (zero-order Sugeno, product AND:
eq. (8) by other code), for the tests and ``sfc-pin bench``; needs the ``test`` extra."""

from __future__ import annotations

import contextlib
import io
from typing import Any

from sfc_pin.errors import MissingDependencyError
from sfc_pin.fuzzy.rules import JointPartition

__all__ = ["simpful_phi", "simpful_system"]


def _terms(count: int) -> list[str]:
    """Set names: NB NS Z PS PB for five sets, N3..N1 Z P1..P3 for seven, and so on."""
    if count == 5:
        return ["NB", "NS", "Z", "PS", "PB"]
    k = count // 2
    return [f"N{i}" for i in range(k, 0, -1)] + ["Z"] + [f"P{i}" for i in range(1, k + 1)]


def simpful_system(part: JointPartition) -> Any:
    """A simpful FuzzySystem with inputs ``err``, ``rate`` and output ``phi`` for ``part``."""
    try:
        import simpful
    except ImportError as exc:
        raise MissingDependencyError("simpful", "test") from exc
    fs = simpful.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    names = {}
    for var, nodes in (("err", part.error_nodes), ("rate", part.error_rate_nodes)):
        n = nodes.tolist()
        names[var] = terms = _terms(len(n))
        sets = []
        for k, term in enumerate(terms):
            if k == 0:  # left shoulder: 1 up to -pK, then down to 0 at the next node
                points = [[n[0], 1.0], [n[1], 0.0]]
            elif k == len(n) - 1:  # right shoulder
                points = [[n[-2], 0.0], [n[-1], 1.0]]
            else:
                points = [[n[k - 1], 0.0], [n[k], 1.0], [n[k + 1], 0.0]]
            sets.append(simpful.FuzzySet(points=points, term=term))
        fs.add_linguistic_variable(
            var, simpful.LinguisticVariable(sets, universe_of_discourse=[n[0] * 5, n[-1] * 5]))
    rules = []
    quiet = contextlib.redirect_stdout(io.StringIO())  # simpful prints the model type
    for i, row in enumerate(part.rules):
        for j in range(len(row)):
            name = f"y{i}_{j}"
            with quiet:
                fs.set_crisp_output_value(name, float(part.table[i, j]))
            rules.append(f"IF (err IS {names['err'][i]}) AND (rate IS {names['rate'][j]}) "
                         f"THEN (phi IS {name})")
    fs.add_rules(rules)
    return fs


def simpful_phi(fs: Any, e: float, de: float) -> float:
    """phi(e, de) by simpful's Sugeno inference."""
    fs.set_variable("err", float(e))
    fs.set_variable("rate", float(de))
    return float(fs.Sugeno_inference(["phi"])["phi"])

