"""``sfc-pin track``: track a trajectory on any fixed-base robot, report it and show it."""

from __future__ import annotations

import argparse
import json
import math
import os
from typing import Any

from sfc_pin.app import arguments
from sfc_pin.app.arguments import warn
from sfc_pin.app.needs import RUNNING
from sfc_pin.control.registry import controller_names
from sfc_pin.errors import SettingsError
from sfc_pin.runs.spec import BANK_WORDS, DEFAULT_TOLERANCE, DEFAULT_TOLERANCE_M, RobotSpec, RunSpec
from sfc_pin.simulation.budget import MAX_SUBSTEPS
from sfc_pin.simulation.plants import plant_names

__all__ = ["MAX_RERUN_BYTES", "OUTPUT_OPTIONS", "RUN_OPTIONS", "add_parser",
           "meaningless_options", "run", "run_spec_from_args"]

EPILOG = """examples:
  sfc-pin track panda --html /tmp/panda.html         replay page of the Panda (fingers locked)
  sfc-pin track urdf/cicese_arm2.urdf --meshcat      watch it live in the browser
  sfc-pin track ur5 --controller ctc --duration 5 --json ur5.json
  sfc-pin track cicese_arm2 --trajectory paper --sfc paper --plot arm.png
  sfc-pin track go1 --fixed-base --no-friction
  sfc-pin track z1 --payload 1 --compensate-friction
  sfc-pin track my_robot.urdf --trajectory motion.csv --sfc my_bank.toml --npz run.npz
  sfc-pin track ur5 --payload 1.0 --mass-scale 1.1 --encoder 4096 --delay 1
  sfc-pin track ur5 --model my_ur5_estimate.urdf     the controller on another model

The Panda's finger joints are locked unless --lock is given. ROBOT is a URDF path,
cicese_arm2, or an example-robot-data name (sfc-pin robots lists them).
"""

#: The options that name output files, all written together at the end of a run.
OUTPUT_OPTIONS = ("json", "npz", "plot", "html")
#: The options that describe the run (``--rerun`` takes them from its file), None or False.
RUN_OPTIONS = ("lock", "fixed_base", "model", "trajectory", "waypoints", "cartesian", "frame",
               "controller", "sfc", "design_payload", "allow_unstable", "kp", "kv", "plant",
               "duration", "dt", "no_friction", "compensate_friction", "no_limits",
               "no_estimate_friction", "estimate_com", "estimate_inertia", "substeps",
               "initial_error", "tolerance",
               *(flag[2:].replace("-", "_") for flag, _, _ in arguments.IMPERFECTION_OPTIONS))
#: The largest ``--rerun`` file read [bytes] (a `track --json` record is a few tens of kB).
MAX_RERUN_BYTES = 16 * 1024 * 1024

NEEDS = ("sfc_pin.runs.execute", "sfc_pin.runs.prepare", "sfc_pin.app.report", *RUNNING)


def add_parser(sub: Any) -> None:
    """Declare ``track`` on the subparsers ``sub``."""
    tr = sub.add_parser(
        "track", help="track a trajectory on any fixed-base robot and show it",
        description="Load a robot, track a desired trajectory with the sectorial fuzzy "
                    "controller (or a baseline) in a simulation with friction, saturation "
                    "and sampled control, print per-joint metrics, and show the motion in "
                    "meshcat or write a replay page, a plot, JSON or NPZ.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    arguments.add_robot(tr, optional=True)
    tr.add_argument("--rerun", metavar="RUN.json",
                    help="rerun the run a `track --json` file records (no ROBOT and no run "
                         "option; the output options apply); an input file missing or "
                         "changed since is refused")
    tr.add_argument("--rerun-changed", action="store_true",
                    help="with --rerun, run an input file (motion, bank, URDF) changed since "
                         "as it is now, with a warning")
    tr.add_argument("--model", metavar="MODEL",
                    help="the controller's model of ROBOT (URDF path or robot name, ROBOT's "
                         "locks and joints): the laws' M, C, g, friction, design and nominal "
                         "model are MODEL's, the plant simulates ROBOT (default: ROBOT)")
    tr.add_argument("--trajectory", metavar="default|paper|FILE.csv",
                    help="desired motion: the default step plus sinusoid inside the joint limits, "
                         "the paper's eq. (9), or a CSV t,<joint>,... (default: default)")
    tr.add_argument("--waypoints", metavar="FILE.csv",
                    help="the motion through joint waypoints (a header of joint names, an "
                         "optional t column [s], one row each [rad] or [m]): jerk-limited, "
                         "time-optimal segments at rest between them (ruckig; motion extra)")
    tr.add_argument("--cartesian", metavar="FILE.csv",
                    help="the motion of --frame through poses t,x,y,z[,qw,qx,qy,qz] [s], [m], "
                         "turned into joint motion by differential IK with the URDF's limits "
                         "(pink; the motion extra); the frame's errors are reported")
    tr.add_argument("--frame", metavar="NAME", help="the frame --cartesian moves")
    tr.add_argument("--controller", choices=controller_names(),
                    help="sectorial fuzzy (default), fixed-gain computed torque (ctc), at the "
                         "bank's near-origin gains, its outer loop clipped to the bank's bound "
                         "(ctc-bounded) or not (ctc-matched), or either law estimating an unknown "
                         "payload's mass at the payload frame online (sfc-adaptive, ctc-adaptive)")
    tr.add_argument("--sfc", metavar="CONFIG.toml|paper",
                    help="fuzzy partitions from a TOML file (joints left out take the default "
                         "design), or 'paper' for the paper's bank")
    tr.add_argument("--design-payload", type=float, metavar="KG",
                    help="size the default design's bounds to reject a payload of up to KG "
                         "at the payload frame (default: the heaviest the motion carries "
                         "within the torque limits; 0 for the adaptive laws)")
    tr.add_argument("--allow-unstable", action="store_true",
                    help="run a --sfc bank failing the stability proof's conditions (sfc-pin "
                         "check shows where), refused otherwise")
    tr.add_argument("--kp", type=arguments.positive, help="computed-torque kp [1/s^2]")
    tr.add_argument("--kv", type=arguments.positive, help="computed-torque kv [1/s]")
    tr.add_argument("--plant", choices=plant_names(),
                    help="the simulated physics (default: native, Pinocchio)")
    arguments.add_timing(tr, defaults=False)
    tr.add_argument("--no-friction", action="store_true", help="a friction-free plant")
    tr.add_argument("--compensate-friction", action="store_true",
                    help="add the URDF's damping and friction at the desired velocity to the "
                         "law's torque")
    tr.add_argument("--no-limits", action="store_true",
                    help="no hard stops at the URDF's joint position limits")
    tr.add_argument("--no-estimate-friction", action="store_true",
                    help="the adaptive laws estimate no joint's viscous and Coulomb friction")
    tr.add_argument("--estimate-com", action="store_true",
                    help="the adaptive laws also estimate the payload's centre of mass")
    tr.add_argument("--estimate-inertia", action="store_true",
                    help="the adaptive laws estimate the payload's 10 inertial parameters "
                         "(mass, centre of mass, rotational inertia)")
    tr.add_argument("--substeps", type=int, metavar="N",
                    help="plant integration steps per control sample, at least (default 1, "
                         f"at most {MAX_SUBSTEPS:,}; the native plant takes more of its own "
                         "where a light link's damping needs them, up to 64)")
    tr.add_argument("--meshcat", action="store_true",
                    help="play the motion in meshcat (prints the URL; the desired one a ghost)")
    tr.add_argument("--speed", type=arguments.positive, default=1.0,
                    help="playback speed for --meshcat (default 1 = real time)")
    tr.add_argument("--no-wait", action="store_true",
                    help="with --meshcat, stop the viewer right after playing")
    tr.add_argument("--html", metavar="FILE", help="write a self-contained replay page")
    tr.add_argument("--plot", metavar="FILE.png",
                    help="plot desired and actual positions, errors and torques")
    tr.add_argument("--json", metavar="PATH", help="write the summary JSON")
    tr.add_argument("--npz", metavar="PATH", help="write the whole run as NPZ")
    tr.add_argument("--initial-error", type=_angles, metavar="RAD[,RAD...]",
                    help="start this far from the motion [rad] or [m]: one value for every "
                         "joint with alternating sign, or one per joint")
    tr.add_argument("--tolerance", type=arguments.positive, metavar="DEG",
                    help="RMS error over the metrics' window of an 'ok' rotational joint "
                         "(beyond: 'degraded', beyond 4 times: 'lost'; prismatic joints: "
                         f"{DEFAULT_TOLERANCE_M:g} m) (default "
                         f"{math.degrees(DEFAULT_TOLERANCE):g})")
    arguments.add_quiet(tr)
    arguments.add_imperfections(tr)
    tr.set_defaults(func=run, needs=NEEDS)


def _angles(text: str) -> tuple[float, ...]:
    """argparse type: comma-separated finite numbers."""
    values = arguments.converted(text, arguments.numbers, "numbers separated by commas")
    if not all(math.isfinite(x) for x in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


def _rerun_spec(path: str, accept_changed: bool) -> RunSpec:
    """The run the JSON file ``path`` records, a changed input file refused (or warned of)."""
    from sfc_pin.files import read_input
    from sfc_pin.runs.inputs import changed_inputs

    data = read_input(path, what="--rerun file", limit=MAX_RERUN_BYTES, error=SettingsError)
    try:
        record = json.loads(data.decode("utf-8"))
    except RecursionError:
        raise SettingsError(f"--rerun: {path} is nested too deeply to be a `track --json` "
                          "file") from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise SettingsError(f"--rerun: {path} is not a readable JSON file: {exc}") from None
    if not isinstance(record, dict) or not isinstance(record.get("run"), dict):
        raise SettingsError(f"--rerun: {path} holds no run (a `track --json` file has one "
                          "under \"run\")")
    try:
        spec = RunSpec.from_dict(record["run"])
    except TypeError as exc:
        raise SettingsError(f"--rerun: {path}: {exc}", field="run") from None
    changed = changed_inputs(spec, record.get("inputs"), record=path)
    if changed and not accept_changed:
        raise SettingsError(f"--rerun: {changed[0]} is not the one {path} records (its "
                          "SHA-256 differs); --rerun-changed runs it as it is now",
                          field="inputs", value=changed)
    for what in changed:
        warn(f"--rerun-changed: {what} is not the one {path} records; running it as it is now")
    return spec


def _motion(args: argparse.Namespace) -> dict[str, Any]:
    """The RunSpec fields of the motion option given (a file as an absolute path)."""
    from sfc_pin.runs.spec import TRAJECTORY_WORDS

    given = [name for name in ("trajectory", "waypoints", "cartesian")
             if getattr(args, name) is not None]
    if len(given) > 1:
        raise SettingsError("--trajectory, --waypoints, --cartesian: give one motion",
                            field="trajectory")
    if (args.frame is not None) != (given == ["cartesian"]):
        raise SettingsError("--frame: give it with --cartesian (the frame the poses move)",
                            field="frame", value=args.frame)
    if not given:
        return {}
    path = getattr(args, given[0])
    if path not in TRAJECTORY_WORDS:
        path = os.path.abspath(path)
    if given == ["trajectory"]:
        return {"trajectory": path}
    return {"trajectory": path, "trajectory_kind": given[0], "frame": args.frame}


def run_spec_from_args(args: argparse.Namespace) -> RunSpec:
    """The run ``track``'s options describe (or ``--rerun`` names), paths absolute."""
    from sfc_pin.model.loading import robot_file

    if args.rerun is not None:
        if args.robot is not None:
            raise SettingsError("--rerun: the file names the robot; give no ROBOT with it",
                                field="robot", value=args.robot)
        given = [f"--{name.replace('_', '-')}" for name in RUN_OPTIONS
                 if getattr(args, name) not in (None, False)]
        if given:
            raise SettingsError(f"--rerun: the run is the one {args.rerun} records; give no "
                                f"run option with it (given: {', '.join(given)}); output "
                                "options (--json, --npz, --plot, --html, --meshcat, --quiet) "
                                "still apply", field="rerun", value=given)
        return _rerun_spec(args.rerun, args.rerun_changed)
    if args.rerun_changed:
        raise SettingsError("--rerun-changed: give it with --rerun", field="rerun_changed")
    if args.robot is None:
        raise SettingsError("ROBOT: expected a URDF path or a robot name (or --rerun "
                            "RUN.json)", field="robot")
    urdf = robot_file(args.robot)
    model = None if args.model is None else robot_file(args.model)
    bank = args.sfc
    if bank is not None and bank not in BANK_WORDS:
        bank = os.path.abspath(bank)
    fields = {"controller": args.controller, "bank": bank, "design_payload": args.design_payload,
              "plant": args.plant, "substeps": args.substeps, "duration": args.duration,
              "dt": args.dt, "initial_error": args.initial_error,
              "kp": None if args.kp is None else (args.kp,),
              "kv": None if args.kv is None else (args.kv,),
              "tolerance": None if args.tolerance is None else math.radians(args.tolerance)}
    return RunSpec(
        robot=RobotSpec(args.robot if urdf is None else str(urdf),
                        None if args.lock is None else tuple(args.lock), args.fixed_base),
        model=args.model if model is None else str(model),
        **_motion(args), **{name: value for name, value in fields.items() if value is not None},
        allow_unstable=args.allow_unstable, friction=not args.no_friction,
        compensate_friction=args.compensate_friction, limits=not args.no_limits,
        estimate_friction=not args.no_estimate_friction, estimate_com=args.estimate_com,
        estimate_inertia=args.estimate_inertia,
        imperfections=arguments.imperfections_from_args(args))


def meaningless_options(spec: RunSpec, context: Any) -> list[str]:
    """A sentence per option of ``spec`` that does nothing or contradicts another on ``context``."""
    from sfc_pin.control.registry import ESTIMATING_LAWS
    from sfc_pin.runs.execute import BANKLESS_LAWS

    out = []
    law = spec.controller
    if law in BANKLESS_LAWS:
        why = f"{law} uses no fuzzy bank (sfc, sfc-adaptive, ctc-bounded and ctc-matched do)"
        if spec.design_payload is not None:
            out.append(f"--design-payload {spec.design_payload:g} is a no-op: {why}")
        if spec.bank != "design":
            out.append(f"--sfc {spec.bank} is a no-op: {why}")
    if not spec.estimate_friction and law not in ESTIMATING_LAWS:
        out.append(f"--no-estimate-friction is a no-op: {law} estimates nothing "
                   f"({', '.join(sorted(ESTIMATING_LAWS))} do)")
    if spec.compensate_friction:
        model = context.robot.name
        if context.friction.is_zero:
            out.append(f"--compensate-friction is a no-op: {model}'s URDF has no friction "
                       "(it adds the model's friction at the desired velocity)")
        elif not spec.friction:
            out.append(f"--compensate-friction with --no-friction: the law adds {model}'s "
                       "friction to a plant that has none (over-compensation)")
    return out


def _payload_body(imp: Any, robot: Any, t: Any) -> Any:
    """The payload the replay draws (or None): its sphere [m], its mass [kg] at each ``t`` [s]."""
    if imp.payload <= 0.0 and not any(m > 0.0 for _, m in imp.payload_schedule):
        return None
    import numpy as np

    from sfc_pin.model.mismatch import tip_frame
    from sfc_pin.simulation.payload_schedule import mass_at
    from sfc_pin.viz.scene import PayloadBody

    frame = tip_frame(robot) if imp.payload_frame is None else imp.payload_frame
    mass = np.array([mass_at(imp.payload_schedule, float(x), imp.payload) for x in t])
    return PayloadBody(frame, tuple(imp.payload_com), imp.payload_size, mass)


def run(args: argparse.Namespace) -> int:
    """Build the run from the arguments, simulate it, report it, show it."""
    from sfc_pin.app.report import StderrProgress, metrics_table
    from sfc_pin.model.loading import load_robot
    from sfc_pin.runs.execute import execute
    from sfc_pin.runs.inputs import record_inputs
    from sfc_pin.runs.prepare import prepare
    from sfc_pin.simulation.payload_schedule import format_schedule

    out = arguments.output_set(args, OUTPUT_OPTIONS)
    viewer: Any = None
    plots: Any = None
    if args.meshcat or args.html:
        from sfc_pin.viz import viewer  # fail early when meshcat is missing
    if args.plot:
        from sfc_pin.viz import plots

        plots.pyplot()  # fail early when matplotlib is missing
    spec = run_spec_from_args(args)
    robot = load_robot(spec.robot.source, lock_joints=spec.robot.lock,
                       fixed_base=spec.robot.fixed_base,
                       geometry=bool(args.meshcat or args.html))  # meshes only to draw
    context = prepare(spec, robot)
    inputs = record_inputs(spec)  # the files as this run read them
    for message in meaningless_options(spec, context):
        warn(message)
    if not args.quiet:
        for note in context.notes:
            print(f"note: {note}")
    outcome = execute(spec, context=context, progress=None if args.quiet else StderrProgress())
    result = outcome.result
    if not args.quiet:
        print(metrics_table([result], spec.window_start))
        print(outcome.judgement.summary())
        frame = outcome.frame_record()
        if frame:
            orientation = frame["frame_orientation_rms_deg"]
            print(f"frame {frame['frame']}: position error RMS "
                  f"{frame['frame_position_rms_mm']:.4g} mm, largest "
                  f"{frame['frame_position_max_mm']:.4g} mm"
                  + ("" if orientation is None else
                     f", orientation error RMS {orientation:.4g} deg")
                  + f" (IK residual {frame['ik_residual_mm']:.2g} mm)")
    if outcome.warning is not None:
        warn(outcome.warning)
    imp = spec.imperfections
    payload: float | str = format_schedule(imp.payload_schedule) if imp.payload_schedule \
        else imp.payload  # the replay's caption
    with out:
        if args.json is not None:
            out.write_json(args.json, {**outcome.to_dict(), "inputs": inputs})
        if args.npz is not None:
            result.save_npz(out.path(args.npz), outcome.estimate_histories())
        if args.plot is not None:
            plots.plot_tracking(result, out.path(args.plot),
                                imperfections=spec.imperfections.to_dict(robot),
                                window_start=spec.window_start)
        if args.html is not None:
            viewer.write_replay_html(out.path(args.html), robot, result.t, result.q,
                                     result.q_d_config, controller=result.controller,
                                     payload=payload, frame=spec.frame,
                                     payload_body=_payload_body(imp, robot, result.t))
    if args.html is not None and not args.quiet:
        print(f"wrote {args.html}")
    if args.meshcat:
        with viewer.start_meshcat() as server:
            print(f"meshcat: {server.url}", flush=True)
            viewer.show_motion(server, robot, result.t, result.q, result.q_d_config,
                               speed=args.speed, controller=result.controller,
                               payload=payload, frame=spec.frame)
            if not args.no_wait:
                arguments.wait_for_enter("press Enter to stop the viewer ")
    return 0
