"""``sfc-pin bench``: repeated timings [us] or [s], as ratios to baselines (docs/performance.md)."""

from __future__ import annotations

import statistics
import tempfile
import time
import timeit
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.app.bench_mujoco import mujoco_simulation, reference_run
from sfc_pin.campaign.bench import BENCH_GOALS, QUICK_RUN_DURATION, campaign_benchmarks
from sfc_pin.control.design import default_motion
from sfc_pin.control.noise import SensorNoise
from sfc_pin.control.registry import make_controller
from sfc_pin.errors import MissingDependencyError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import JointPartition
from sfc_pin.kernels import COMPILED, describe
from sfc_pin.model.friction import Friction
from sfc_pin.model.loading import load_robot
from sfc_pin.model.robot import Robot
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.sensing import EncoderSensor
from sfc_pin.simulation.simulator import SimulationSettings

__all__ = ["CHAIN_SIZES", "GOALS", "PLANT_CALLS", "Timing", "chain_urdf", "controller_step",
           "format_table", "run_benchmarks", "scaling", "simpful_speedup", "simulation",
           "time_against", "time_call"]

#: The Pinocchio functions whose calls the native plant counts in its stats.
PLANT_CALLS = ("aba", "computeMinverse")
CHAIN_SIZES = (2, 4, 8, 16, 32, 64)
#: The encoder whose noise the adaptive laws' second step benchmark is told [counts per rev].
ENCODER_COUNTS = 4096
#: The performance goals, printed beside the measurements.
GOALS = {"speedup_vs_simpful": ">= 1000", "cicese_step_ratio_vs_rnea": "<= 3",
         "panda_step_ratio_vs_rnea": "<= 2.5", "sim_realtime_factor": ">= 50",
         "sim_floor_ratio": "<= 2", "mujoco_vs_native_wall_ratio": "<= 1",
         "panda_sfc_adaptive_step_ratio_vs_rnea": "<= 5",
         "panda_ctc_adaptive_step_ratio_vs_rnea": "<= 5",
         "panda_sfc_adaptive_encoder_step_ratio_vs_rnea": "<= 5",
         "panda_ctc_adaptive_encoder_step_ratio_vs_rnea": "<= 5", "panda_design_s": "<= 1",
         "identify_60s_s": "<= 10", **BENCH_GOALS}


@dataclass(frozen=True)
class Timing:
    """Repeated measurement of one call: median and minimum [s] per call."""

    median: float
    minimum: float


def _timing(samples: Sequence[float]) -> Timing:
    return Timing(statistics.median(samples), min(samples))


def time_call(fn: Callable[[], Any], number: int, repeat: int) -> Timing:
    """Per-call wall time of ``fn`` over ``repeat`` batches of ``number`` calls [s]."""
    return _timing([t / number for t in timeit.repeat(fn, number=number, repeat=repeat)])


def time_against(fn: Callable[[], Any], base: Callable[[], Any], number: int,
                 repeat: int) -> tuple[Timing, Timing]:
    """Per-call timings [s] of ``fn`` and ``base``, ``repeat`` alternating batches of ``number``."""
    pairs = [(timeit.timeit(fn, number=number) / number,
              timeit.timeit(base, number=number) / number) for _ in range(repeat)]
    fns, bases = zip(*pairs, strict=True)
    return _timing(fns), _timing(bases)


def _state(robot: Robot, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1, 1, (2, robot.nv))
    return (robot.configuration(pos[0]), rng.uniform(-1, 1, robot.nv),
            robot.configuration(pos[1]), rng.uniform(-1, 1, robot.nv),
            rng.uniform(-5, 5, robot.nv))


def _uniform_bank(robot: Robot) -> SectorialFuzzyBank:
    return SectorialFuzzyBank([JointPartition(error=(0.05, 1.0), error_rate=(0.5, 3.0),
                                              output=(20.0, 50.0), name=j)
                               for j in robot.joint_names])


def controller_step(robot: Robot, bank: SectorialFuzzyBank, number: int,
                    repeat: int, law: str = "sfc",
                    noise: SensorNoise | None = None) -> dict[str, float]:
    """The step of the law ``law`` (told a sensor's ``noise``, None: exact) and a bare RNEA on
    ``robot`` [us], and their ratio."""
    ctrl = make_controller(law, robot, bank, noise=noise)
    ctrl.reset(1e-3)
    q, v, q_d, v_d, a_d = _state(robot, 1)
    data = robot.model.createData()
    step, rnea = time_against(lambda: ctrl.torque(q, v, q_d, v_d, a_d),
                              lambda: pin.rnea(robot.model, data, q, v, a_d), number, repeat)
    return {"step_us": step.median * 1e6, "step_min_us": step.minimum * 1e6,
            "rnea_us": rnea.median * 1e6, "ratio": step.median / rnea.median}


def simpful_speedup(number: int, repeat: int) -> dict[str, float]:
    """One joint's phi (the paper's shoulder) against simpful on the same 64 inputs."""
    from sfc_pin.fuzzy.simpful_reference import simpful_phi, simpful_system

    part = SectorialFuzzyBank.paper().partitions[0]
    ctrl = SectorialFuzzyBank([part]).controllers[0]
    fs = simpful_system(part)
    rng = np.random.default_rng(3)
    inputs = [(float(a), float(b)) for a, b in zip(rng.uniform(-4, 4, 64),
                                                   rng.uniform(-4, 4, 64), strict=True)]

    def ours() -> None:
        for e, de in inputs:
            ctrl(e, de)

    def theirs() -> None:
        for e, de in inputs:
            simpful_phi(fs, e, de)

    mine = time_call(ours, number, repeat)
    ref = time_call(theirs, max(1, number // 100), repeat)
    return {"ours_us": mine.median / 64 * 1e6, "simpful_us": ref.median / 64 * 1e6,
            "speedup": ref.median / mine.median}


def simulation(duration: float, repeat: int) -> dict[str, float]:
    """The reference run's realtime factor and its ratio to the bare Pinocchio loop."""
    robot = load_robot("cicese_arm2")
    settings = SimulationSettings(duration=duration)
    walls, floors = [], []
    for _ in range(repeat):
        wall, result = reference_run(PinocchioPlant(robot, Friction.of(robot)), settings)
        walls.append(wall)
        floors.append(_floor_loop(robot, settings.samples, result.plant_stats,
                                  difference=not COMPILED))
    wall, floor = statistics.median(walls), statistics.median(floors)
    return {"wall_s": wall, "wall_min_s": min(walls), "floor_s": floor,
            "realtime_factor": duration / wall, "floor_ratio": wall / floor,
            "impulse_steps": float(result.plant_stats["impulse_steps"]),
            "redone_steps": float(result.plant_stats["redone_steps"])}


def _floor_loop(robot: Robot, samples: int, calls: Mapping[str, int], *, difference: bool) -> float:
    """Wall time [s] of a bare loop of the run's Pinocchio calls (``rnea``, :data:`PLANT_CALLS`)."""
    m, d = robot.model, robot.model.createData()
    q, v, q_d, _, a = _state(robot, 2)
    plant_calls = [(getattr(pin, name), count) for name, count in calls.items()
                   if name in PLANT_CALLS]
    start = time.perf_counter()
    for _ in range(samples):
        if difference:
            pin.difference(m, q, q_d)
        pin.rnea(m, d, q, v, a)
    for fn, count in plant_calls:
        args = (m, d, q, v, a) if fn is pin.aba else (m, d, q)
        for _ in range(count):
            fn(*args)
    return time.perf_counter() - start


def chain_urdf(n: int) -> str:
    """A serial chain of ``n`` revolute joints alternating y and z axes, 0.1 m links."""
    links = "".join(
        f'<link name="l{i}"><inertial><origin xyz="0 0 0.05"/><mass value="1"/>'
        f'<inertia ixx="0.01" iyy="0.01" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>'
        f"</link>" for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 {0.1 if i else 0}"/><axis xyz="0 {1 - i % 2} {i % 2}"/>'
        f'<limit lower="-3" upper="3" effort="100" velocity="5"/></joint>' for i in range(n))
    return f'<robot name="chain{n}">{links}{joints}</robot>'


def scaling(number: int, repeat: int) -> list[dict[str, float]]:
    """Controller step [us] on chains of CHAIN_SIZES joints, with RNEA for reference."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in CHAIN_SIZES:
            path = Path(tmp, f"chain{n}.urdf")
            path.write_text(chain_urdf(n))
            robot = load_robot(path)
            r = controller_step(robot, _uniform_bank(robot), number, repeat)
            rows.append({"dof": n, "step_us": r["step_us"], "rnea_us": r["rnea_us"]})
    return rows


def identify_seconds(duration: float = 60.0) -> float:
    """Wall time [s] of ``sfc_pin.identify`` on a 1 kHz log of the paper's arm, ``duration`` [s]."""
    from sfc_pin.identify.acquisition import Measurement, record_truth
    from sfc_pin.identify.excitation import FourierExcitation
    from sfc_pin.identify.pipeline import identify
    from sfc_pin.identify.truth import truth_urdf

    arm = load_robot("cicese_arm2", geometry=False)
    series = FourierExcitation(10.0, [0.3, 0.5], [[0.0, 0.4, -0.4], [0.5, -0.3, -0.2]],
                               [[0.6, -0.1, -0.1333], [0.2, 0.2, -0.2]])
    with tempfile.TemporaryDirectory(prefix="sfc-pin-bench.") as folder:
        truth = Path(folder, "truth.urdf")
        truth.write_text(truth_urdf(arm, 1)[0], encoding="utf-8")
        rec = record_truth(load_robot(truth, lock_joints=(), geometry=False), arm, series,
                           duration, Measurement(exact=True))
        log = Path(folder, "log.npz")
        assert rec.velocities is not None  # exact data, no encoder
        np.savez(log, t=rec.t, positions=rec.positions, v=rec.velocities, tau=rec.torques,
                 joint_names=np.array(rec.joint_names))
        start = time.perf_counter()
        identify(arm, log=log)
        return time.perf_counter() - start


def run_benchmarks(quick: bool = False) -> dict[str, Any]:
    """All benchmarks; ``quick`` uses fewer repeats and a 2 s simulation."""
    number, repeat = (2000, 3) if quick else (20000, 7)
    cicese = load_robot("cicese_arm2")
    panda = load_robot("panda", lock_joints=["panda_finger_joint1", "panda_finger_joint2"])
    out: dict[str, Any] = {"compiled_kernels": COMPILED, "kernels": describe()}
    for name, robot, bank in (
            ("cicese", cicese, SectorialFuzzyBank.paper(names=cicese.joint_names)),
            ("panda", panda, _uniform_bank(panda))):
        r = controller_step(robot, bank, number, repeat)
        out.update({f"{name}_step_us": r["step_us"], f"{name}_rnea_us": r["rnea_us"],
                    f"{name}_step_ratio_vs_rnea": r["ratio"]})
    encoder = EncoderSensor(ENCODER_COUNTS, 1e-3).noise
    for law in ("sfc-adaptive", "ctc-adaptive"):
        for key, noise in (("", None), ("_encoder", encoder)):
            r = controller_step(panda, _uniform_bank(panda), number, repeat, law, noise)
            out[f"panda_{law.replace('-', '_')}{key}_step_ratio_vs_rnea"] = r["ratio"]
    design = time_call(lambda: default_motion(panda, 10.0), 1, 1 if quick else 3)
    out["panda_design_s"] = design.median
    sim = simulation(2.0 if quick else 10.0, 1 if quick else 3)
    out.update({f"sim_{key}": sim[key] for key in ("realtime_factor", "floor_ratio", "wall_s",
                                                     "floor_s", "impulse_steps", "redone_steps")})
    try:
        s = simpful_speedup(max(20, number // 100), repeat)
        out.update(speedup_vs_simpful=s["speedup"], phi_us=s["ours_us"], simpful_us=s["simpful_us"])
    except ImportError:
        out["speedup_vs_simpful"] = None
    out["scaling"] = rows = scaling(number // 4, repeat)
    step = np.log([r["step_us"] for r in rows])
    out["scaling_exponent"] = float(np.polyfit(np.log(CHAIN_SIZES), step, 1)[0])
    try:
        out.update(mujoco_simulation(2.0 if quick else 10.0, 1 if quick else 3))
    except MissingDependencyError:
        out.update(mujoco_sim_realtime_factor=None, mujoco_vs_native_wall_ratio=None)
    out.update(campaign_benchmarks(quick=quick))
    out["identify_60s_s"] = identify_seconds(10.0 if quick else 60.0)
    out["quick"] = quick
    return out


def format_table(results: dict[str, Any]) -> str:
    """The benchmark results as a terminal table with the goals."""
    keys = ["speedup_vs_simpful", "cicese_step_us", "cicese_step_ratio_vs_rnea", "panda_step_us",
            "panda_step_ratio_vs_rnea", "panda_sfc_adaptive_step_ratio_vs_rnea",
            "panda_ctc_adaptive_step_ratio_vs_rnea",
            "panda_sfc_adaptive_encoder_step_ratio_vs_rnea",
            "panda_ctc_adaptive_encoder_step_ratio_vs_rnea", "panda_design_s",
            "sim_realtime_factor",
            "sim_floor_ratio", "mujoco_sim_realtime_factor", "mujoco_vs_native_wall_ratio",
            "mujoco_implicitfast_vs_native_wall_ratio", "campaign_parallel_efficiency",
            "machine_parallel_efficiency", "dask_vs_process_wall_ratio", "identify_60s_s"]
    width = max(map(len, keys)) + 2
    lines = [f"{'measure':{width}s}{'value':>10s}   goal"]
    for k in keys:
        value = results.get(k)
        shown = "n/a" if value is None else f"{value:10.2f}"
        lines.append(f"{k:{width}s}{shown:>10s}   {GOALS.get(k, '-')}")
    lines.append("scaling (dof: step us / rnea us): " + ", ".join(
        f"{r['dof']}: {r['step_us']:.1f}/{r['rnea_us']:.1f}" for r in results["scaling"]))
    lines.append(f"scaling exponent (log step / log dof): {results['scaling_exponent']:.2f}")
    lines.append(f"hot path: {results['kernels']}")
    if results.get("quick"):
        lines.append("quick: fewer repeats, shorter runs and a campaign of 40 runs of "
                     f"{QUICK_RUN_DURATION:g} s; the goals are for the full benchmark (a Dask "
                     "cluster's start, about 1 s, is not amortised over 40 short runs)")
    return "\n".join(lines)
