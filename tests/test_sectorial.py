"""The exact sectorial check (paper Sec. 3 properties, Sec. 4 stability conditions)."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from sfc_pin.errors import UnknownNameError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition, SectorialFuzzyController
from sfc_pin.fuzzy.sectorial import (
    JointReport,
    Region,
    StabilityCondition,
    check_bank,
    check_partition,
)

INF = math.inf
# a partition with round numbers, so that regions can be written by hand
P1, P2, R1, R2, Y1, Y2 = 1.0, 4.0, 2.0, 8.0, 10.0, 30.0


def _table(changes: dict[tuple[int, int], int]) -> tuple[tuple[int, ...], ...]:
    """Table 1 with the levels at (l1, l2) replaced."""
    rows = [list(row) for row in TABLE_1]
    for (l1, l2), level in changes.items():
        rows[l1 + 2][l2 + 2] = level
    return tuple(tuple(row) for row in rows)


def _part(changes: dict[tuple[int, int], int] | None = None) -> JointPartition:
    return JointPartition((P1, P2), (R1, R2), (Y1, Y2), _table(changes or {}), name="j")


def _regions(report: JointReport, prop: str) -> set[tuple[tuple[float, float],
                                                          tuple[float, float], bool]]:
    return {(r.e, r.de, r.everywhere) for r in report.properties[prop].violations}


def _condition(report: JointReport, name: str) -> StabilityCondition:
    return next(c for c in report.conditions if c.name == name)


# --- the paper's bank --------------------------------------------------------------------


def test_paper_bank_verdicts_and_regions() -> None:
    """On the Sec. 6 bank P1, P2, P3b and P4 hold; P3a's strict inequality fails where Table 1
    is flat along e: in column l2 = -2 (de <= -p2_rate) rows Z and PS are both NS, so for
    0 < e <= p1 phi(e, de) = phi(0, de); symmetrically column PB, rows NS and Z (PS) for
    -p1 <= e < 0, de >= p2_rate. The Sec. 4 conditions hold."""
    report = check_bank(SectorialFuzzyBank.paper())
    assert [j.name for j in report.joints] == ["shoulder", "elbow"]
    for joint, (p1, r2) in zip(report.joints, [(7.0, 180.0), (0.5, 180.0)], strict=True):
        p1, r2 = math.radians(p1), math.radians(r2)
        for prop in ("P1", "P2", "P3b", "P4"):
            assert joint.properties[prop].holds, prop
            assert joint.properties[prop].violations == ()
        assert not joint.properties["P3a"].holds
        assert _regions(joint, "P3a") == {((0.0, p1), (-INF, -r2), True),
                                          ((-p1, 0.0), (r2, INF), True)}
        assert joint.stability_conditions_hold
        assert all(c.holds for c in joint.conditions)
        assert not joint.all_properties_hold
    assert report.stability_conditions_hold and not report.all_properties_hold


def test_paper_bank_lambda_gamma_by_hand() -> None:
    """lambda is the steepest e-slope, (y2 - y1) / p1 on the first cell (rows Z -> PS of column
    PS), and gamma the steepest de-slope (y2 - y1) / p1_rate; both are [1/s^2], [1/s] and the
    same in degrees or radians."""
    report = check_bank(SectorialFuzzyBank.paper())
    shoulder, elbow = report.joints
    assert shoulder.lam == pytest.approx((7000 - 2800) / 7)
    assert shoulder.gamma == pytest.approx((7000 - 2800) / 45)
    assert elbow.lam == pytest.approx((6000 - 3000) / 0.5)
    assert elbow.gamma == pytest.approx((6000 - 3000) / 90)
    # the smallest lambda: (phi(p1, de) - phi(0, de)) / p1 is largest in column PS
    assert shoulder.properties["P3a"].smallest_bound == pytest.approx((7000 - 2800) / 7)


def test_report_dict_is_strict_json() -> None:
    """to_dict has the documented layout and serialises as strict JSON (no NaN/Infinity),
    with unbounded sides as "-inf" / "inf"."""
    data = check_bank(SectorialFuzzyBank.paper()).to_dict()
    text = json.dumps(data, allow_nan=False)
    assert set(data) >= {"joints"}
    joint = data["joints"][0]
    assert joint["name"] == "shoulder"
    assert set(joint["properties"]) == {"P1", "P2", "P3a", "P3b", "P4"}
    assert joint["stability_conditions_hold"] is True
    p3a = joint["properties"]["P3a"]
    assert p3a["holds"] is False
    assert {"e": [0.0, math.radians(7)], "de": ["-inf", -math.pi], "everywhere": True,
            "kind": "area"} in p3a["violations"]
    assert joint["properties"]["P2"] == {"holds": True, "violations": [],
                                         "statement": "phi(e, de) = -phi(-e, -de)"}
    assert '"inf"' in text
    assert [c["name"] for c in joint["stability_conditions"]] == [
        "P1", "sector", "P3b-lower", "P4", "P3b-strict"]


def test_report_format() -> None:
    """The terminal report gives verdicts and regions, in degrees by default."""
    report = check_bank(SectorialFuzzyBank.paper())
    text = report.format()
    assert "joint 'shoulder' (e in deg, de in deg/s)" in text
    assert "fails everywhere on 0 < e <= 7, de <= -180" in text
    assert "fails everywhere on -0.5 <= e < 0, de >= 180" in text
    assert "FAILS" in text and "hold for every joint" in text
    si = report.format(degrees=False)
    assert "fails everywhere on 0 < e <= 0.122173, de <= -3.14159" in si
    assert "(e in m, de in m/s)" in report.format(prismatic=("elbow",))


def test_report_lookup_by_name() -> None:
    """A joint's report is found by name; an unknown name lists the joints."""
    report = check_bank(SectorialFuzzyBank.paper())
    assert report["elbow"].name == "elbow"
    with pytest.raises(UnknownNameError, match=r"joint 'wrist' not found.*shoulder, elbow"):
        report["wrist"]


# --- deliberately broken tables ----------------------------------------------------------


def test_table_1_on_round_partition() -> None:
    """Table 1 on the round partition: P3a fails on (0, p1] x (-inf, -r2] and its mirror only."""
    report = check_partition(_part())
    assert _regions(report, "P3a") == {((0.0, P1), (-INF, -R2), True),
                                       ((-P1, 0.0), (R2, INF), True)}
    assert report.stability_conditions_hold


def test_non_monotone_row_breaks_P3b() -> None:
    """Row PS made [NS, Z, PS, Z, PB] (and row NS mirrored): along that row phi falls from
    PS = y1 at de = 0 to Z = 0 at de = r1, so de [phi(p1, de) - phi(p1, 0)] < 0 near
    (p1, r1): P3b fails in part of the four cells around that node, e in [0, p2],
    de in [0, r2], and in the mirror image; V' <= 0 is lost."""
    report = check_partition(_part({(1, 1): 0, (-1, -1): 0}))
    assert report.properties["P2"].holds
    assert _regions(report, "P3b") == {((0.0, P2), (0.0, R2), False),
                                       ((-P2, 0.0), (-R2, 0.0), False)}
    ctrl = SectorialFuzzyController(_part({(1, 1): 0, (-1, -1): 0}))
    assert R1 * (ctrl(P1, R1) - ctrl(P1, 0.0)) == -R1 * Y1
    assert not _condition(report, "P3b-lower").holds
    assert not report.stability_conditions_hold


def test_rows_decreasing_in_de_fail_P3b_everywhere() -> None:
    """Table 1 with its columns mirrored (phi'(e, de) = phi(e, -de)): Table 1 satisfies P3b
    strictly, so the mirror violates it at every point with de != 0 of the whole plane."""
    mirrored = tuple(tuple(row[::-1]) for row in TABLE_1)
    report = check_partition(JointPartition((P1, P2), (R1, R2), (Y1, Y2), mirrored, "m"))
    assert _regions(report, "P3b") == {((-INF, INF), (-INF, INF), True)}
    assert report.properties["P2"].holds and report.properties["P4"].holds
    assert not report.stability_conditions_hold


def test_bounds_by_hand_when_the_steepest_slope_is_outside() -> None:
    """A table that depends on e only, rows [NB, Z, Z, Z, PB]: phi(., de) is 0 on [-p1, p1]
    and rises to y2 at p2, so lambda (steepest slope) = y2 / (p2 - p1) = 10 while the smallest
    valid lambda is sup (phi(e) - phi(0)) / e = y2 / p2 = 7.5, reached at e = p2. P3a fails on
    all of [-p1, p1] x R off e = 0 (phi flat there); P3b holds with equality, so only the
    non-required strict form fails, everywhere."""
    rules = tuple((level,) * 5 for level in (-2, 0, 0, 0, 2))
    part = JointPartition((P1, P2), (R1, R2), (Y1, Y2), rules, "flat")
    report = check_partition(part)
    p3a = report.properties["P3a"]
    assert p3a.bound == Y2 / (P2 - P1) and p3a.smallest_bound == Y2 / P2
    assert report.lam == 10.0 and report.gamma == 0.0
    ctrl = SectorialFuzzyController(part)
    e = np.linspace(-3 * P2, 3 * P2, 2401)
    e = e[e != 0]
    ratio = (ctrl(e, 0.7) - ctrl(0.0, 0.7)) / e
    assert ratio.max() == pytest.approx(7.5) and ratio.max() <= 7.5
    assert _regions(report, "P3a") == {((-P1, P1), (-INF, INF), True)}  # e = 0 excluded
    assert "fails everywhere on -1 <= e <= 1, e != 0, any de" in check_bank(
        SectorialFuzzyBank([part])).format(degrees=False)
    assert report.properties["P3b"].holds
    assert _condition(report, "P3b-strict").violations == (
        Region((-INF, INF), (-INF, INF), True),)
    assert not _condition(report, "sector").holds


def test_asymmetric_table_breaks_P2() -> None:
    """PB, PB made PS: phi(e, de) + phi(-e, -de) = y1 - y2 != 0 at (p2, r2) and, phi being
    constant beyond, everywhere on [p2, inf) x [r2, inf) (and the mirror); in part of the
    other cells sharing that node. With PB, PB = PS = Z, PS, P3a's strict inequality also
    fails on all of [p2, inf) x [r2, inf)."""
    report = check_partition(_part({(2, 2): 1}))
    p2 = report.properties["P2"]
    assert not p2.holds
    everywhere = {(r.e, r.de) for r in p2.violations if r.everywhere}
    assert everywhere == {((P2, INF), (R2, INF)), ((-INF, -P2), (-INF, -R2))}
    partial_cells = {((P1, P2), (R1, R2)), ((P1, P2), (R2, INF)), ((P2, INF), (R1, R2)),
                     ((-P2, -P1), (-R2, -R1)), ((-P2, -P1), (-INF, -R2)),
                     ((-INF, -P2), (-R2, -R1))}
    e_edges, de_edges = (-INF, -P2, -P1, 0.0, P1, P2, INF), (-INF, -R2, -R1, 0.0, R1, R2, INF)
    for a, b in itertools.pairwise(e_edges):
        for c, d in itertools.pairwise(de_edges):
            mid = (_finite_mid(a, b), _finite_mid(c, d))
            covered = any(r.contains(*mid) and not r.everywhere for r in p2.violations)
            assert covered == (((a, b), (c, d)) in partial_cells), (a, b, c, d)
    assert ((P2, INF), (R2, INF), True) in _regions(report, "P3a")
    assert report.stability_conditions_hold  # P2 is not used by the proof
    assert not _condition(report, "P3b-strict").holds


def _finite_mid(lo: float, hi: float) -> float:
    if math.isinf(lo):
        return hi - 1.0
    if math.isinf(hi):
        return lo + 1.0
    return 0.5 * (lo + hi)


def test_zero_interval_on_de0_column_breaks_P4() -> None:
    """Rows NS and PS of column Z made Z: phi(e, 0) = 0 on [-p1, p1], so P4 and the sector
    condition fail there (e != 0)."""
    report = check_partition(_part({(1, 0): 0, (-1, 0): 0}))
    assert _regions(report, "P4") == {((-P1, P1), (0.0, 0.0), True)}
    sector = _condition(report, "sector")
    assert {(r.e, r.de, r.everywhere) for r in sector.violations} == {((-P1, P1), (0.0, 0.0),
                                                                       True)}
    assert not _condition(report, "P4").holds
    assert not report.stability_conditions_hold


def test_sign_change_on_de0_column_breaks_P4_at_a_point() -> None:
    """Column Z made [NB, PS, Z, NS, PB]: phi(e, 0) goes linearly from -y1 at p1 to +y2 at p2,
    a zero at e = p1 + (p2 - p1) y1 / (y1 + y2) (and its mirror); e phi(e, 0) <= 0 on all of
    (0, p1] and on part of [p1, p2]."""
    report = check_partition(_part({(-2, 0): -2, (-1, 0): 1, (1, 0): -1, (2, 0): 2}))
    root = P1 + (P2 - P1) * Y1 / (Y1 + Y2)
    assert root == 1.75
    assert _regions(report, "P4") == {((root, root), (0.0, 0.0), True),
                                      ((-root, -root), (0.0, 0.0), True)}
    sector = {(r.e, r.everywhere) for r in _condition(report, "sector").violations}
    assert sector == {((-P1, P1), True), ((P1, P2), False), ((-P2, -P1), False)}


def test_nonzero_centre_breaks_P1() -> None:
    """A non-zero centre rule makes phi(0, 0) = y1: P1 fails at the origin."""
    report = check_partition(_part({(0, 0): 1}))
    assert _regions(report, "P1") == {((0.0, 0.0), (0.0, 0.0), True)}
    assert not _condition(report, "P1").holds and not report.stability_conditions_hold


def test_region_helpers() -> None:
    """Regions know their kind and which points they contain (closed sets)."""
    area, seg, point = (Region((0.0, 1.0), (-INF, 2.0), True), Region((0.0, 1.0), (0.0, 0.0),
                        True), Region((1.0, 1.0), (2.0, 2.0), False))
    assert (area.kind, seg.kind, point.kind) == ("area", "segment", "point")
    np.testing.assert_array_equal(area.contains([0.0, 1.0, 1.5], [-1e9, 2.0, 0.0]),
                                  [True, True, False])
    assert point.to_dict() == {"e": [1.0, 1.0], "de": [2.0, 2.0], "everywhere": False,
                               "kind": "point"}


# --- independent cross-check by dense sampling -------------------------------------------


def _axis(rng: np.random.Generator, p: tuple[float, ...], size: int) -> np.ndarray:
    """Samples across the plane: near the inner nodes, across and far beyond the partition,
    log-spread magnitudes, and the nodes themselves."""
    nodes = np.concatenate((-np.asarray(p)[::-1], [0.0], p))
    sign = rng.choice([-1.0, 1.0], size)
    return np.concatenate([
        rng.uniform(-2.0 * p[0], 2.0 * p[0], size),
        rng.uniform(-3.0 * p[-1], 3.0 * p[-1], size),
        sign * np.exp(rng.uniform(np.log(p[0] / 50), np.log(20 * p[-1]), size)),
        rng.choice(nodes, size),
    ])


def _inside(regions: tuple[Region, ...], e: np.ndarray, de: np.ndarray,
            everywhere: bool | None = None) -> np.ndarray:
    out = np.zeros(e.shape, dtype=bool)
    for r in regions:
        if everywhere is None or r.everywhere == everywhere:
            out |= r.contains(e, de)
    return out


def _cross_check(part: JointPartition, rng: np.random.Generator, size: int = 800) -> None:
    """Sampled truth of each property (literal eq. (8)) against the exact verdicts: outside
    the reported regions the property holds, inside a region reported as failing everywhere it
    fails, and a property reported to hold is never violated."""
    report = check_partition(part)
    phi = SectorialFuzzyController(part).evaluate_eq8
    e = _axis(rng, part.error, size)
    de = _axis(rng, part.error_rate, size)
    rng.shuffle(de)
    y = max(part.output)
    zero = np.zeros_like(e)

    def verify(name: str, regions: tuple[Region, ...], margin: np.ndarray, ok: np.ndarray,
               bad: np.ndarray, where: np.ndarray, x: np.ndarray, v: np.ndarray) -> None:
        out = ~_inside(regions, x, v) & where
        assert np.all(ok[out]), (name, x[out][~ok[out]][:5], v[out][~ok[out]][:5])
        inner = _inside(regions, x, v, everywhere=True) & where
        assert np.all(bad[inner]), (name, x[inner][~bad[inner]][:5])
        if not regions:
            assert np.all(ok[where]), name

    # P3a: sign(e) [phi(e, de) - phi(0, de)] / min(|e|, p1) > 0 for e != 0
    m = np.sign(e) * (phi(e, de) - phi(zero, de)) / np.clip(np.abs(e), 1e-300, part.error[0])
    tol = 1e-9 * y / part.error[0]
    verify("P3a", report.properties["P3a"].violations, m, m > tol, m <= tol, e != 0, e, de)
    lam = report.properties["P3a"]
    ratio = (phi(e, de) - phi(zero, de))[e != 0] / e[e != 0]
    assert ratio.max() <= lam.smallest_bound + tol  # type: ignore[operator]
    assert lam.smallest_bound <= lam.bound + tol  # type: ignore[operator]
    # P3b: sign(de) [phi(e, de) - phi(e, 0)] / min(|de|, r1) >= 0
    m = (np.sign(de) * (phi(e, de) - phi(e, zero))
         / np.clip(np.abs(de), 1e-300, part.error_rate[0]))
    tol = 1e-9 * y / part.error_rate[0]
    verify("P3b", report.properties["P3b"].violations, m, m >= -tol, m < -tol, de != 0, e, de)
    strict = _condition(report, "P3b-strict").violations
    verify("P3b-strict", strict, m, m > tol, m <= tol, de != 0, e, de)
    gam = report.properties["P3b"]
    ratio = (phi(e, de) - phi(e, zero))[de != 0] / de[de != 0]
    assert ratio.max() <= gam.smallest_bound + tol  # type: ignore[operator]
    # P2: phi(e, de) + phi(-e, -de) = 0
    m = np.abs(phi(e, de) + phi(-e, -de))
    tol = 1e-9 * y
    everywhere = np.ones_like(e, dtype=bool)
    verify("P2", report.properties["P2"].violations, m, m <= tol, m > tol, everywhere, e, de)
    # P4 and the sector condition, on the axis de = 0
    z = phi(e, zero)
    verify("P4", report.properties["P4"].violations, z, np.abs(z) > tol, np.abs(z) <= tol,
           e != 0, e, zero)
    s = np.sign(e) * z
    verify("sector", _condition(report, "sector").violations, s, s > tol, s <= tol, e != 0,
           e, zero)
    # P1
    assert report.properties["P1"].holds == (abs(float(phi(0.0, 0.0))) <= tol)


def test_dense_sampling_agrees_on_paper_and_broken_tables() -> None:
    """Seeded dense sampling confirms the exact verdicts on the paper's joints and on the
    broken tables above (and hits the paper's P3a regions)."""
    rng = np.random.default_rng(2024)
    parts = [*SectorialFuzzyBank.paper().partitions, _part(), _part({(1, 1): 0, (-1, -1): 0}),
             _part({(2, 2): 1}), _part({(1, 0): 0, (-1, 0): 0}),
             _part({(-2, 0): -2, (-1, 0): 1, (1, 0): -1, (2, 0): 2}), _part({(0, 0): 1})]
    for part in parts:
        _cross_check(part, rng, 1500)
    shoulder = SectorialFuzzyBank.paper().partitions[0]
    e = _axis(rng, shoulder.error, 1500)
    de = _axis(rng, shoulder.error_rate, 1500)
    region = check_partition(shoulder).properties["P3a"].violations
    assert _inside(region, e, rng.permutation(de), everywhere=True).sum() > 10


def test_dense_sampling_agrees_on_random_tables() -> None:
    """Seeded random partitions and tables (any odd shape, symmetric or not): the exact
    verdicts agree with dense sampling."""
    rng = np.random.default_rng(77)
    for trial in range(40):
        k1, k2 = int(rng.integers(1, 4)), int(rng.integers(1, 4))
        ky = int(rng.integers(1, 4))
        levels = rng.integers(-ky, ky + 1, size=(2 * k1 + 1, 2 * k2 + 1))
        if trial % 2:  # odd-symmetric tables with a zero centre, to exercise the holds branch
            levels = np.sign(levels - levels[::-1, ::-1]) * np.minimum(
                np.abs(levels - levels[::-1, ::-1]), ky)
        part = JointPartition(
            error=tuple(np.cumsum(rng.uniform(0.05, 1.0, k1))),
            error_rate=tuple(np.cumsum(rng.uniform(0.1, 2.0, k2))),
            output=tuple(np.cumsum(rng.uniform(0.5, 20.0, ky))),
            rules=tuple(map(tuple, levels.tolist())), name=f"r{trial}",
        )
        _cross_check(part, rng, 400)
