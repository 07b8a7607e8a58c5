"""Hostile arguments to every compiled entry point, one process per batch.

Each batch runs in a subprocess, so a crash (a read out of bounds, a SIGSEGV) shows as a dead
process instead of taking the test session with it. In a batch every argument of an entry
point is replaced in turn by hostile values (wrong types, shapes, lengths and dtypes,
non-contiguous and read-only arrays, NaN, inf, huge and negative numbers, non-increasing nodes,
the wrong handle); every call must raise SettingsError, and a valid call afterwards must still
give the right value.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

from .conftest import ROOT

# the batches import the compiled module directly, so they run under SFC_PIN_PURE=1 too;
# fuzzing every entry point is the slow tier's
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(importlib.util.find_spec("sfc_pin._kernels") is None,
                                 reason="sfc_pin._kernels is not built")]

N = 3


def _vectors_in(n: int) -> list[object]:
    """Values that are not a float64, C-contiguous array of shape (n,)."""
    huge = np.lib.stride_tricks.as_strided(np.zeros(1), shape=(2**40,), strides=(0,))
    big_endian = np.zeros(n, dtype=">f8") if sys.byteorder == "little" else np.zeros(n, "<f8")
    return [
        None, 1.0, 3, "abc", b"\x00" * 8 * n, bytearray(8 * n), [0.0] * n, (0.0,) * n,
        {"a": 1}, object(), np.zeros(n, dtype=np.float32), np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.complex128), np.zeros(n, dtype=bool), big_endian,
        np.zeros(n - 1), np.zeros(n + 1), np.zeros(0), np.zeros((n, 1)), np.zeros((1, n)),
        np.array(0.0), np.zeros(2 * n)[::2], memoryview(np.zeros(2 * n))[::2], huge,
        np.zeros(8 * n, dtype=np.uint8), np.zeros((2, n))[:, 0],
    ]


def _read_only(n: int) -> np.ndarray:
    a = np.zeros(n)
    a.setflags(write=False)
    return a


def _numbers(positive: bool) -> list[object]:
    """Values that are not a finite number (> 0 with ``positive``, else >= 0)."""
    bad: list[object] = [np.nan, np.inf, -np.inf, -1.0, -1e-300, None, "1", True, 1j, [1.0],
                         np.zeros(1), -(2**70)]
    if positive:
        bad.append(0.0)
    return bad


def _integers(lo: int, hi: int) -> list[object]:
    return [lo - 1, hi + 1, -(2**70), 2**70, 1.5, float(lo), "1", None, True, np.zeros(1)]


def _handles(kind: str, bank: object, plant: object) -> list[object]:
    crafted = np.array([1.0, 2.0, 2.0**61, -1.0, 5.0, -1.0] + [0.0] * 8)  # the old packed bank
    other = plant if kind == "bank" else bank
    return [None, 0, "bank", object(), crafted, np.zeros(8), other, [bank], (plant,), type(bank)]


def _nodes() -> list[object]:
    return [np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, -1.0]), np.array([0.0, np.nan, 1.0]),
            np.array([-np.inf, 0.0, 1.0]), np.array([0.0, 1.0, np.inf]), np.array([0.0]),
            np.zeros(0), np.zeros((3, 1)), np.linspace(-1, 1, 6)[::2], [-1.0, 0.0, 1.0],
            np.array([-1, 0, 1]), np.array([-1.0, 0.0, 1.0], dtype=np.float32),
            np.lib.stride_tricks.as_strided(np.zeros(1), shape=(2**40,), strides=(0,))]


def _case_builders():
    """Per entry point: (valid arguments, hostile substitutions {position: [values]}, extra
    hostile argument tuples, check of a valid call)."""
    from sfc_pin import _kernels as K

    nodes = np.array([-1.0, 0.0, 1.0])
    table = np.array([[-2.0, -1.0, 0.0], [-1.0, 0.0, 1.0], [0.0, 1.0, 2.0]])
    bank = K.bank_new([(nodes, nodes, table)] * N)
    calls: list = []

    def aba(model, data, q, v, tau):
        calls.append("aba")
        return tau - q  # a linear "dynamics": a = tau - q

    def minverse(model, data, q):
        return np.eye(N)

    ones = np.ones(N)
    plant_args = [aba, minverse, None, None, 0.1 * ones, ones, ones, ones, 0.05, 30, 1e-12]
    plant = K.plant_new(*plant_args)
    vin = _vectors_in(N)
    vout = [*vin, _read_only(N)]
    handles = {"bank": _handles("bank", bank, plant), "plant": _handles("plant", bank, plant)}

    def returning(value):
        return lambda *args: value

    def raising(*args):
        raise RuntimeError("from the callable")

    def reentrant(model, data, q, v, tau):
        return K.plant_step(hostile_plant[0], q, v, tau, 1e-3)

    hostile_plant: list = []
    bad_results = [None, [0.0] * N, np.zeros(N + 1), np.zeros(N, dtype=np.float32),
                   np.zeros((N, N)), np.zeros(2 * N)[::2], 1.0]
    plant_callbacks = []
    for r in bad_results:
        plant_callbacks.append(K.plant_new(returning(r), minverse, *plant_args[2:]))
        if np.shape(r) != (N, N):  # an (n, n) result is a valid M^-1
            plant_callbacks.append(K.plant_new(aba, returning(r), *plant_args[2:]))
    plant_callbacks.append(K.plant_new(aba, returning(np.zeros(N)), *plant_args[2:]))
    reenter = K.plant_new(reentrant, minverse, *plant_args[2:])
    hostile_plant.append(reenter)
    raises = K.plant_new(raising, minverse, *plant_args[2:])

    def check_bank_eval(out):
        return np.allclose(out, 1.0)  # phi(0.5, 0.5) on the table

    def rnea(model, data, q, v, a):
        return a + 100.0  # a torque beyond the limit of 10: clipped

    law = (functools.partial(K.sfc_accel, bank, np.empty(N)), rnea, None, None)
    desired = tuple(np.zeros((4, N)) for _ in range(3))
    record = tuple(np.empty((4, N)) for _ in range(4))
    rows_in = [np.zeros((4, N + 1)), np.zeros((5, N)), np.zeros((4, N), dtype=np.float32),
               np.zeros((4, 2 * N))[:, ::2], np.zeros(N), np.zeros((4, N, 1)), [[0.0] * N] * 4]

    cases = {
        "bank_new": (
            [[(nodes, nodes, table)]],
            {0: [None, 3, "x", [], (), np.zeros(3), {"a": 1}, iter([(nodes, nodes, table)]),
                 [None], [(nodes, nodes)], [(nodes, nodes, table, table)], [nodes],
                 [np.zeros((3, 3, 3))], [(nodes, nodes, np.zeros((3, 4)))],
                 [(nodes, nodes, np.zeros((4, 3)))], [(nodes, nodes, np.zeros(9))],
                 [(nodes, nodes, np.full((3, 3), np.nan))],
                 [(nodes, nodes, np.full((3, 3), np.inf))],
                 [(nodes, nodes, np.asfortranarray(np.arange(9.0).reshape(3, 3)))],
                 [(nodes, nodes, table.astype(np.float32))]]
             + [[(bad, nodes, table)] for bad in _nodes()]
             + [[(nodes, bad, table)] for bad in _nodes()]},
            [(), (1, 2)],
            lambda b: b.n == 1,
        ),
        "bank_eval": (
            [bank, 0.5 * ones, 0.5 * ones, np.empty(N)],
            {0: handles["bank"], 1: vin, 2: vin, 3: vout},
            [(), (bank,), (bank, ones, ones, ones, ones)],
            check_bank_eval,
        ),
        "phi": (
            [bank, 1, 0.5, 0.5],
            {0: handles["bank"], 1: _integers(0, N - 1), 2: [None, "x", [1.0], 1j, True],
             3: [None, "x", np.zeros(1), 1j]},
            [(), (bank, 0, 0.5)],
            lambda x: x == 1.0,
        ),
        "sfc_accel": (
            [bank, np.empty(N), 0.5 * ones, ones, 1.5 * ones, ones],
            {0: handles["bank"], 1: vout, 2: vin, 3: vin, 4: vin, 5: vin},
            [(), (bank,)],
            lambda out: np.allclose(out, 2.0),
        ),
        "pd_accel": (
            [ones, ones, np.empty(N), ones, ones, ones, ones],
            {0: [*vin, np.full(N, np.nan), np.full(N, np.inf)],
             1: [*vin, np.full(N, np.nan)], 2: vout, 3: vin, 4: vin, 5: vin, 6: vin},
            [(), (ones,)],
            lambda out: np.allclose(out, 2.0),
        ),
        "plant_new": (
            plant_args,
            {0: [None, 1, "aba"], 1: [None, np.zeros(3)],
             4: [*_vectors_in(N), np.zeros(K.MAX_JOINTS + 1), np.full(N, np.nan),
                 np.full(N, -1.0), np.full(N, np.inf)],
             5: [*vin, np.full(N, np.nan), np.full(N, -1.0)],
             6: [*vin, np.full(N, -1.0)], 7: [*vin, np.full(N, np.inf)],
             8: _numbers(True), 9: _integers(1, K.MAX_ITERATIONS), 10: _numbers(False)},
            [(), tuple(plant_args[:10]), (*plant_args, 1)],
            lambda p: p.n == N and p.steps == 0,
        ),
        "plant_step": (
            [plant, ones, ones, ones, 1e-3],
            {0: handles["plant"], 1: vin, 2: vin, 3: vin, 4: _numbers(True)},
            [(), (plant, ones, ones, ones), (reenter, ones, ones, ones, 1e-3)]
            + [(p, ones, 0 * ones, ones, 1e-3) for p in plant_callbacks],  # at rest: M^-1 used
            lambda speed: speed > 0 and np.all(np.isfinite(plant.q)),
        ),
        "plant_reset": ([plant], {0: handles["plant"]}, [(), (plant, 1)], lambda r: r is None),
        "plant_run": (
            [plant, ones, ones, law, desired, record, 10 * ones, None, 0, 4, 1, 1e-3, 1e4, None,
             None],
            {0: handles["plant"], 1: vin, 2: vin,
             3: [None, (), (law[0],), [*law], (1, *law[1:]), (law[0], 1, None, None),
                 (K.bank_new([(nodes, nodes, table)]), *law[1:])],  # a bank of 1 joint
             4: [None, (), desired[:2], (*desired, desired[0]), [*desired],
                 *[(bad, *desired[1:]) for bad in rows_in]],
             5: [None, record[:3], [*record], (_read_only(4 * N).reshape(4, N), *record[1:]),
                 *[(*record[:3], bad) for bad in rows_in]],
             6: [*vin, -ones, np.full(N, np.nan)],
             7: [np.zeros((3, N)), np.zeros((2, N + 1)), np.zeros(2 * N), "x",
                 np.full((2, N), np.nan)],  # bounds without on_stop
             8: _integers(0, 4), 9: _integers(0, 4),
             10: [0, -1, 1.5, "1", None, True, np.zeros(1)], 11: _numbers(True),
             12: _numbers(True), 13: [1, "x"], 14: [1, "x"]},
            [(), (plant,)],
            lambda r: r[:2] == (4, 0) and r[2] > 0 and np.allclose(record[3][-1], 10.0),
        ),
        "clip": (
            [np.empty(N), np.empty(N), ones, ones],
            {0: vout, 1: vout, 2: vin, 3: [*vin, -ones, np.full(N, np.nan),
                                           np.array([1.0, -0.0 - 1e-300, 1.0])]},
            [(), (ones, ones, ones)],
            lambda r: r == 0,
        ),
    }
    P = 1 + 2 * N  # a mass and each joint's friction
    est_args = [np.zeros(P), np.empty(N), ones, ones, ones, 10 * ones, np.zeros(N), np.ones(P),
                np.zeros(P), np.zeros(P), np.full(P, 10.0), 1, 1.0, np.inf, 0.0, 1, 1, None,
                None, None]
    stacks = (np.empty(4 * N), np.empty(4 * N), np.empty(4 * N))
    est_sfc = K.estimator_new(*est_args)
    est_ctc = K.estimator_new(*est_args[:17], *stacks)
    vp = _vectors_in(P)
    cases["estimator_new"] = (
        est_args,
        {0: [*vp, _read_only(P), np.zeros(P + 1)], 1: vout,
         2: [*vin, np.full(N, np.nan), np.full(N, np.inf)], 3: [*vin, -ones, np.full(N, np.nan)],
         4: [*vin, np.full(N, np.nan)], 5: [*vin, -ones], 6: [*vin, -ones],
         7: [*vp, -np.ones(P), np.full(P, np.nan), np.full(P, np.inf)], 8: vp,
         9: [*vp, np.full(P, 20.0), np.full(P, np.nan)], 10: vp, 11: _integers(1, 4),
         12: _numbers(True), 13: [np.nan, -1.0, None, "1", True, 1j, [1.0]],
         14: _numbers(False), 15: _integers(0, 1), 16: _integers(0, 1),
         # q4 alone an array (v4, a4 None), or not an array of 4 N values
         17: [stacks[0], *_vectors_in(4 * N)[1:]], 18: [stacks[1]], 19: [stacks[2]]},
        [(), (np.zeros(P),),
         (*est_args[:17], np.empty(4 * N), np.empty(4 * N), np.empty(3 * N)),
         (*est_args[:17], np.empty(4 * N + 1), np.empty(4 * N), np.empty(4 * N)),
         (*est_args[:17], _read_only(4 * N), np.empty(4 * N), np.empty(4 * N))],
        lambda e: e.n == N and e.size == P and e.samples == 0,
    )
    cases["Estimator.sfc_step"] = (
        [np.zeros(N), ones, ones, ones, 1.5 * ones],
        {0: vout, 1: vin, 2: vin, 3: vin, 4: vin},
        [(), (ones,), (ones, ones, ones, ones, ones, ones)],
        lambda r: r is True and est_sfc.samples >= 1,
    )
    cases["Estimator.sfc_step_split"] = (
        [np.zeros(N), ones, 2 * ones, ones, ones, 1.5 * ones],
        {0: vout, 1: vin, 2: vin, 3: vin, 4: vin, 5: vin},
        [(), (ones,), (ones, ones, ones, ones, ones, ones, ones)],
        lambda r: r is True and est_sfc.samples >= 1,
    )
    cases["Estimator.ctc_inputs"] = (
        [ones, 2 * ones, ones, 3 * ones, ones],
        {0: vin, 1: vin, 2: vin, 3: vin, 4: vin},
        [(), (ones,)],
        lambda r: r is None,
    )
    cases["Estimator.ctc_torque"] = (
        [np.ones(4 * N), ones],
        {0: [*_vectors_in(4 * N), _read_only(4 * N), np.ones(3 * N)], 1: vin},
        [(), (np.ones(4 * N),)],
        lambda r: r is True,
    )
    cases["Estimator.reset"] = (
        [1e-3, 0.0, 0.5, 0.9], {0: _numbers(True), 1: _numbers(False), 2: _numbers(False),
                                3: [*_numbers(False), 1.5]}, [(), (1e-3, 0.0)],
        lambda r: r is None and est_sfc.samples == 0,
    )
    methods = {"Estimator.sfc_step": est_sfc.sfc_step,
               "Estimator.sfc_step_split": est_sfc.sfc_step_split,
               "Estimator.reset": est_sfc.reset,
               "Estimator.ctc_inputs": est_ctc.ctc_inputs,
               "Estimator.ctc_torque": est_ctc.ctc_torque}
    return K, cases, raises, methods


def run_batch(name: str) -> None:
    """Run one entry point's hostile calls; print a JSON report on stdout."""
    from sfc_pin.errors import SettingsError

    K, cases, raises, methods = _case_builders()
    fn = methods[name] if name in methods else getattr(K, name)
    valid, substitutions, extra, check = cases[name]
    hostile = [(*valid[:k], value, *valid[k + 1:])
               for k, values in substitutions.items() for value in values]
    hostile += extra
    unexpected = []
    for args in hostile:
        try:
            result = fn(*args)
        except SettingsError as exc:
            if not str(exc).startswith(f"{name}: "):
                unexpected.append(f"{args!r:.200}: message {exc}")
        except BaseException as exc:
            unexpected.append(f"{args!r:.200}: {type(exc).__name__}: {exc}")
        else:
            unexpected.append(f"{args!r:.200}: no error, returned {result!r:.100}")
    if name == "plant_step":  # an exception of the callable itself goes through unchanged
        try:
            K.plant_step(raises, np.ones(N), np.ones(N), np.ones(N), 1e-3)
            unexpected.append("raising callable: no error")
        except RuntimeError as exc:
            if str(exc) != "from the callable":
                unexpected.append(f"raising callable: {exc}")
    ok = bool(check(fn(*valid)))
    print(json.dumps({"calls": len(hostile), "unexpected": unexpected, "valid": ok}))


@pytest.mark.parametrize("name", ["bank_new", "bank_eval", "phi", "sfc_accel", "pd_accel",
                                  "plant_new", "plant_step", "plant_reset", "plant_run",
                                  "clip", "estimator_new", "Estimator.sfc_step",
                                  "Estimator.sfc_step_split", "Estimator.ctc_inputs",
                                  "Estimator.ctc_torque",
                                  "Estimator.reset"])
def test_hostile_arguments_raise_kernel_error(name):
    """The batch's process survives, every hostile call raises SettingsError naming the entry
    point, and a valid call afterwards gives the right value."""
    script = f"from tests.test_kernel_fuzz import run_batch; run_batch({name!r})"
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)
    assert proc.returncode == 0, f"the process died ({proc.returncode}): {proc.stderr[-2000:]}"
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["unexpected"] == []
    assert report["valid"]
    assert report["calls"] >= 10


def test_every_entry_point_is_fuzzed():
    """The batches cover every public function of the compiled module and every method of
    its estimator handle taking arguments (a new entry point needs its hostile cases)."""
    from sfc_pin import _kernels as K

    methods = {n for n in dir(K.Estimator) if not n.startswith("_")
               and callable(getattr(K.Estimator, n))}
    assert methods - {"history"} == {"sfc_step", "sfc_step_split", "ctc_inputs", "ctc_torque",
                                     "reset"}

    functions = {n for n in dir(K) if callable(getattr(K, n)) and not n[0].isupper()}
    assert functions - {"calls"} == {"bank_new", "bank_eval", "phi", "sfc_accel", "pd_accel",
                                     "plant_new", "plant_step", "plant_reset", "plant_run",
                                     "clip", "estimator_new"}
