"""Load a robot from a URDF file or an example-robot-data name into a :class:`Robot`.

The file is parsed and its structure checked (links and joints that exist, one tree, known
joint types) before Pinocchio sees it, so that a bad file gets a clear error. Mesh files that
cannot be found are left out of the visual and collision models with a warning.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import os
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from sfc_pin.errors import (
    FloatingBaseError,
    RobotFileNotFoundError,
    UnknownJointError,
    UnknownRobotError,
    UnsupportedJointError,
    UrdfError,
)
from sfc_pin.model.friction_file import StaticFriction, read_static_friction, sidecar_path
from sfc_pin.model.robot import JointInfo, JointKind, Robot
from sfc_pin.model.urdf_checks import (
    INERTIA_TOLERANCE,
    MAX_URDF_DEPTH,
    URDF_JOINT_TYPES,
    NoEffortLimitWarning,
    NonPhysicalInertiaWarning,
    check_urdf,
)

__all__ = ["ARM_URDF", "BUILTIN_ROBOTS", "DEFAULT_LOCKS", "INERTIA_TOLERANCE",
           "MAX_URDF_BYTES", "MAX_URDF_DEPTH", "URDF_JOINT_TYPES", "MimicJointWarning",
           "MissingMeshWarning",
           "NoEffortLimitWarning", "NonPhysicalInertiaWarning", "default_locks",
           "example_robot_names", "load_robot", "robot_names"]

#: The paper's CICESE two-link arm, name "cicese_arm2": package data (``sfc_pin/data/urdf``
#: links to the repository's ``urdf/`` folder and is copied into wheels).
ARM_URDF = Path(__file__).resolve().parents[1] / "data" / "urdf" / "cicese_arm2.urdf"
BUILTIN_ROBOTS = {"cicese_arm2": ARM_URDF}


_KINDS: dict[str, JointKind] = {
    "RX": "revolute", "RY": "revolute", "RZ": "revolute", "RevoluteUnaligned": "revolute",
    "RUBX": "continuous", "RUBY": "continuous", "RUBZ": "continuous",
    "RevoluteUnboundedUnaligned": "continuous",
    "PX": "prismatic", "PY": "prismatic", "PZ": "prismatic", "PrismaticUnaligned": "prismatic",
}
_FLOATING = ("FreeFlyer", "Planar")


#: Largest URDF file read [bytes].
MAX_URDF_BYTES = 64 * 1024 * 1024


class MissingMeshWarning(UserWarning):
    """A mesh file named by a URDF was not found; that geometry is left out."""


class MimicJointWarning(UserWarning):
    """A URDF ``<mimic>`` joint, locked because mimic coupling is not modelled."""


def example_robot_names() -> list[str]:
    """Names of the robots that example-robot-data ships, sorted."""
    import example_robot_data

    return sorted(example_robot_data.ROBOTS)


def robot_names() -> list[str]:
    """Every name :func:`load_robot` accepts besides a path: built-in and example robots."""
    return sorted(BUILTIN_ROBOTS) + example_robot_names()


#: Joints locked by default, per robot name (grippers): what ``load_robot(name)`` and the
#: command line lock unless told otherwise.
DEFAULT_LOCKS: dict[str, tuple[str, ...]] = {
    "panda": ("panda_finger_joint1", "panda_finger_joint2"),
}


def default_locks(source: str | os.PathLike[str]) -> tuple[str, ...]:
    """The joints :func:`load_robot` locks for ``source`` when ``lock_joints`` is None."""
    return DEFAULT_LOCKS.get(os.fspath(source), ())


def load_robot(source: str | os.PathLike[str], *,
               lock_joints: Iterable[str] | Mapping[str, float] | None = None,
               fixed_base: bool = False) -> Robot:
    """Load a fixed-base robot.

    Args:
        source: A URDF path, ``"cicese_arm2"`` (the paper's arm), or an example-robot-data
            name such as ``"panda"`` or ``"ur5"``.
        lock_joints: Joints held fixed (removed from the model); a mapping gives the position
            [rad] or [m] at which each is held, otherwise at zero. None (the default) locks
            the robot's :data:`DEFAULT_LOCKS` (the Panda's fingers), ``()`` locks nothing.
        fixed_base: Weld a floating root (a free-flyer the loader adds, or a URDF floating
            joint) to the world instead of refusing the robot.

    Returns:
        The robot, with one degree of freedom per remaining joint.

    Raises:
        RobotFileNotFoundError, UrdfError, UnknownRobotError, FloatingBaseError,
        UnknownJointError, UnsupportedJointError.
    """
    text = os.fspath(source)
    if lock_joints is None:
        lock_joints = default_locks(text)
    floating_root = False
    srdf = None
    if text in BUILTIN_ROBOTS:
        text = str(BUILTIN_ROBOTS[text])
    if os.path.exists(text) or text.lower().endswith((".urdf", ".xml")) or os.sep in text:
        if not os.path.isfile(text):
            raise RobotFileNotFoundError(text, "URDF file")
        path = Path(text).resolve()
        package_dirs = [str(path.parent), str(path.parent.parent)]
        name = None
    else:
        path, package_dirs, floating_root, srdf = _example_robot(text)
        name = text
    xml, mimics = _prepared_urdf(path, package_dirs, warn_inertia=name is None)
    with _captured_stderr() as messages:
        try:
            model = pin.buildModelFromXML(xml)
            visual = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.VISUAL,
                                                 package_dirs=package_dirs)
            collision = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.COLLISION,
                                                    package_dirs=package_dirs)
        except (RuntimeError, ValueError) as exc:
            failure: Exception | None = exc
        else:
            failure = None
    if failure is not None:
        said = [line.strip().removeprefix("Error:").strip() for line in messages
                if line.strip().startswith("Error:")]
        detail = said[0] if said else str(failure).strip().splitlines()[0]
        raise UrdfError(f"{path}: Pinocchio cannot build the model: {detail}") from failure
    robot_name = name or ET.fromstring(xml).get("name") or path.stem
    if floating_root and not fixed_base:
        raise FloatingBaseError(
            f"robot {robot_name!r} has a floating base (example-robot-data loads it with a "
            "free-flyer root joint); the controller needs a fixed base: pass fixed_base=True "
            "(command line: --fixed-base) to weld its root to the world")
    reference = _reference_posture(model, srdf)
    lock_joints = _lock_mimics(robot_name, {j: f for j, f in mimics.items()
                                            if j in model.names}, lock_joints)
    robot = _reduced(robot_name, str(path), model, visual, collision, lock_joints, fixed_base,
                     reference)
    sidecar = sidecar_path(path)
    if sidecar.is_file():
        _apply_static_friction(robot, read_static_friction(sidecar, list(model.names)[1:]))
    return robot


def _lock_mimics(name: str, mimics: Mapping[str, str],
                 lock_joints: Iterable[str] | Mapping[str, float]
                 ) -> Iterable[str] | Mapping[str, float]:
    """``lock_joints`` with every mimic joint of the model left free added (held at zero),
    with a warning: mimic coupling is not modelled, and a free mimic joint would be actuated
    on its own."""
    locked = dict(lock_joints) if isinstance(lock_joints, Mapping) else dict.fromkeys(
        lock_joints, 0.0)
    free = [j for j in mimics if j not in locked]
    if not free:
        return lock_joints
    pairs = ", ".join(f"{j} (follows {mimics[j]})" for j in free)
    warnings.warn(f"robot {name!r}: mimic joint(s) {pairs} locked at 0: mimic coupling is not "
                  "modelled", MimicJointWarning, stacklevel=3)
    return {**locked, **dict.fromkeys(free, 0.0)}


def _apply_static_friction(robot: Robot, static: StaticFriction) -> None:
    """Put the sidecar's break-away friction into the robot's joint information."""
    joints = []
    for joint in robot.joints:
        values = static.of(joint.name)
        joints.append(joint if values is None else
                      dataclasses.replace(joint, static_pos=values[0], static_neg=values[1]))
    robot.joints = tuple(joints)
    robot.stribeck_velocity = static.stribeck_velocity


def _reference_posture(model: pin.Model, srdf: tuple[Path, str] | None) -> np.ndarray | None:
    """The SRDF's named reference configuration of the full model, if there is one."""
    if srdf is None:
        return None
    path, posture = srdf
    try:
        pin.loadReferenceConfigurations(model, str(path), False)
    except (RuntimeError, ValueError):
        return None
    configs = model.referenceConfigurations
    return np.array(configs[posture]) if posture in configs else None


def _example_robot(name: str) -> tuple[Path, list[str], bool, tuple[Path, str] | None]:
    """URDF path, package folders, whether the loader adds a free-flyer root, and the SRDF
    with the name of its reference posture (or None)."""
    import example_robot_data
    from example_robot_data.utils import getModelPath

    robots = example_robot_data.ROBOTS
    if name not in robots:
        known = robot_names()
        close = difflib.get_close_matches(name, known, n=5, cutoff=0.5)
        raise UnknownRobotError(name, close, known)
    loader = robots[name]
    if not getattr(loader, "urdf_filename", ""):
        raise UrdfError(f"example-robot-data robot {name!r} has no URDF file")
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    try:
        root = loader.model_path or getModelPath(sub)
    except OSError as exc:
        raise RobotFileNotFoundError(sub, f"URDF of robot {name!r}") from exc
    path = Path(root, sub).resolve()
    if not path.is_file():
        raise RobotFileNotFoundError(str(path), f"URDF of robot {name!r}")
    share = str(Path(root, "..", "..").resolve())
    srdf = None
    if getattr(loader, "srdf_filename", ""):
        srdf_path = Path(root, loader.path, loader.srdf_subpath, loader.srdf_filename)
        if srdf_path.is_file():
            srdf = (srdf_path, str(loader.ref_posture))
    return path, [str(Path(root).resolve()), share], bool(loader.free_flyer), srdf


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Send file descriptor 2 to a temporary file while the block runs (urdfdom, inside
    Pinocchio, prints its parse errors there); yields the list its lines are put in."""
    lines: list[str] = []
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to capture
        yield lines
        return
    try:
        with tempfile.TemporaryFile(mode="w+b") as tmp:
            os.dup2(tmp.fileno(), 2)
            try:
                yield lines
            finally:
                os.dup2(saved, 2)
                tmp.seek(0)
                lines.extend(tmp.read(65536).decode("utf-8", "replace").splitlines())
    finally:
        os.close(saved)


def _prepared_urdf(path: Path, package_dirs: list[str], warn_inertia: bool = True
                   ) -> tuple[str, dict[str, str]]:
    """The URDF text, checked, with mesh paths made absolute and missing meshes removed;
    and its mimic joints, each with the joint it follows. ``warn_inertia``: warn about
    inertias that break the triangle inequality (not for example-robot-data robots, which
    ship some and which their user cannot edit)."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise UrdfError(f"{path}: cannot read the file: {exc.strerror or exc}") from exc
    if size > MAX_URDF_BYTES:
        raise UrdfError(f"{path}: the file has {size:,} bytes; at most {MAX_URDF_BYTES:,} "
                        "are read")
    try:
        tree = ET.parse(path)
    except ET.ParseError as exc:
        raise UrdfError(f"{path}: malformed XML: {exc}") from exc
    except (OSError, UnicodeError) as exc:
        raise UrdfError(f"{path}: cannot read the file: {exc}") from exc
    root = tree.getroot()
    if root.tag != "robot":
        raise UrdfError(f"{path}: the root element is <{root.tag}>, expected <robot>")
    mimics = check_urdf(path, root, warn_inertia)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in list(link.findall(tag)):
                mesh = element.find("geometry/mesh")
                if mesh is None:
                    continue
                filename = mesh.get("filename", "")
                found = _resolve_mesh(filename, path.parent, package_dirs)
                if found is None:
                    warnings.warn(f"{path.name}: mesh {filename!r} of link "
                                  f"{link.get('name')!r} not found; its {tag} is left out",
                                  MissingMeshWarning, stacklevel=4)
                    link.remove(element)
                else:
                    mesh.set("filename", found)
    return ET.tostring(root, encoding="unicode"), mimics


def _resolve_mesh(filename: str, base: Path, package_dirs: list[str]) -> str | None:
    """Absolute path of a mesh file, or None when it cannot be found."""
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        candidates = [Path(d, rest) for d in package_dirs]
        # package://NAME/... where NAME is the folder holding the URDF's package
        parts = rest.split("/", 1)
        if len(parts) == 2:
            candidates += [Path(d, parts[1]) for d in package_dirs]
    elif filename.startswith("file://"):
        candidates = [Path(filename[len("file://"):])]
    else:
        candidates = [base / filename]
    for c in candidates:
        if c.is_file():
            return str(c.resolve())
    return None


def _reduced(name: str, source: str, model: pin.Model, visual: pin.GeometryModel,
             collision: pin.GeometryModel, lock_joints: Iterable[str] | Mapping[str, float],
             fixed_base: bool, reference: np.ndarray | None = None) -> Robot:
    """Lock the requested joints (and a floating root when ``fixed_base``); build the Robot."""
    names = list(model.names)[1:]
    locked = dict(lock_joints) if isinstance(lock_joints, Mapping) else dict.fromkeys(
        lock_joints, 0.0)
    for joint in locked:
        if joint not in names:
            raise UnknownJointError(joint, names, "lock_joints")
    ids: list[int] = []
    q_ref = pin.neutral(model)
    for jid in range(1, model.njoints):
        jmodel = model.joints[jid]
        short = jmodel.shortname().removeprefix("JointModel")
        jname = model.names[jid]
        if short in _FLOATING:
            kind = "floating" if short == "FreeFlyer" else "planar"
            if model.parents[jid] != 0:
                raise UnsupportedJointError(
                    f"joint {jname!r} of robot {name!r} is a {kind} joint inside the chain "
                    f"(its parent is joint {model.names[model.parents[jid]]!r}); only the "
                    "root joint may be welded to the world (fixed_base / --fixed-base)")
            if not fixed_base:
                raise FloatingBaseError(
                    f"joint {jname!r} of robot {name!r} is a {kind} root joint; the "
                    "controller needs a fixed base: pass fixed_base=True (command line: "
                    "--fixed-base)")
            ids.append(jid)
        elif jname in locked:
            if jmodel.nq != 1:
                raise UnsupportedJointError(f"joint {jname!r} ({short}) cannot be locked at a "
                                            "scalar position")
            q_ref[jmodel.idx_q] = locked[jname]
            ids.append(jid)
        elif short not in _KINDS:
            raise UnsupportedJointError(
                f"joint {jname!r} of robot {name!r} has type {short}; supported: revolute, "
                "continuous, prismatic (lock it with lock_joints / --lock)")
    full = model
    if ids:
        model, (visual, collision) = pin.buildReducedModel(model, [visual, collision], ids,
                                                           q_ref)
    if model.nv == 0:
        raise UnsupportedJointError(f"robot {name!r} has no actuated joint left")
    robot = Robot(name=name, model=model, visual_model=visual, collision_model=collision,
                  joints=_joint_infos(model), source=source)
    if reference is not None:
        q = np.empty(model.nq)
        for jid in range(1, model.njoints):
            src = full.joints[full.getJointId(model.names[jid])]
            dst = model.joints[jid]
            q[dst.idx_q:dst.idx_q + dst.nq] = reference[src.idx_q:src.idx_q + src.nq]
        robot.reference = robot.joint_positions(q)
    return robot


def _joint_infos(model: pin.Model) -> tuple[JointInfo, ...]:
    """Joint information read from the model's limits, damping and friction."""
    infos = []
    for jid in range(1, model.njoints):
        jmodel = model.joints[jid]
        kind = _KINDS[jmodel.shortname().removeprefix("JointModel")]
        iq, iv = jmodel.idx_q, jmodel.idx_v
        effort = float(model.effortLimit[iv])
        vel = float(model.velocityLimit[iv])
        lower, upper = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        limited = kind != "continuous" and np.isfinite(lower) and np.isfinite(upper) \
            and upper > lower
        infos.append(JointInfo(
            name=model.names[jid], kind=kind, idx_q=iq, idx_v=iv,
            effort_limit=effort if np.isfinite(effort) and effort > 0 else None,
            lower=lower if limited else None, upper=upper if limited else None,
            velocity_limit=vel if np.isfinite(vel) and vel > 0 else None,
            damping=float(model.damping[iv]), friction=float(model.friction[iv])))
    return tuple(infos)
