"""Load a robot from a URDF file or an example-robot-data name (docs/models.md#loading)."""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from sfc_pin.errors import RobotError, RobotFileNotFoundError, UnknownNameError
from sfc_pin.files import read_input
from sfc_pin.model.friction_file import read_static_friction, sidecar_path
from sfc_pin.model.robot import JointInfo, JointKind, Robot
from sfc_pin.model.urdf_checks import (
    NoEffortLimitWarning,
    NonPhysicalInertiaWarning,
    check_model,
    check_urdf,
)

__all__ = ["ARM_URDF", "BUILTIN_ROBOTS", "DEFAULT_LOCKS", "MAX_URDF_BYTES", "MimicJointWarning",
           "MissingMeshWarning", "NoEffortLimitWarning", "NonPhysicalInertiaWarning",
           "default_locks", "example_robot_names", "load_robot", "robot_file", "robot_names"]

#: The paper's CICESE two-link arm, name "cicese_arm2" (package data, copied into wheels).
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
#: Joints locked by default (grippers), per robot name, by load_robot and the command line.
DEFAULT_LOCKS = {"panda": ("panda_finger_joint1", "panda_finger_joint2")}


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


def default_locks(source: str | os.PathLike[str]) -> tuple[str, ...]:
    """The joints :func:`load_robot` locks for ``source`` when ``lock_joints`` is None."""
    return DEFAULT_LOCKS.get(os.fspath(source), ())


def robot_file(source: str | os.PathLike[str]) -> Path | None:
    """The URDF file ``source`` names, as an absolute path (links kept); None for a name."""
    text = os.fspath(source)
    if text in BUILTIN_ROBOTS or not _names_a_file(text):
        return None
    return Path(os.path.abspath(text))


def _names_a_file(text: str) -> bool:
    """Whether :func:`load_robot` reads ``text`` as a file path rather than a name."""
    return os.path.exists(text) or text.lower().endswith((".urdf", ".xml")) or os.sep in text


def load_robot(source: str | os.PathLike[str], *,
               lock_joints: Iterable[str] | Mapping[str, float] | None = None,
               fixed_base: bool = False, geometry: bool = True) -> Robot:
    """Load a fixed-base robot from ``source``, a URDF path, ``"cicese_arm2"`` (the paper's arm)
    or an example-robot-data name such as ``"panda"``, with ``lock_joints`` held fixed
    (removed; a mapping gives the position [rad] or [m] of each, else zero; None:
    :data:`DEFAULT_LOCKS`; ``()`` locks nothing), a floating root welded to the world if
    ``fixed_base`` (else refused), the visual and collision geometry if ``geometry`` (most of
    the load time; else None). Raises RobotFileNotFoundError, UnknownNameError (a robot name,
    a joint to lock), or RobotError (a bad URDF, a floating base without ``fixed_base``, an
    unsupported joint)."""
    text = os.fspath(source)
    if lock_joints is None:
        lock_joints = default_locks(text)
    # read once: an iterator given as lock_joints is used up by its first reading
    locks: Mapping[str, float] = (dict(lock_joints) if isinstance(lock_joints, Mapping)
                                  else dict.fromkeys(lock_joints, 0.0))
    if text in BUILTIN_ROBOTS:
        text = str(BUILTIN_ROBOTS[text])
    if _names_a_file(text):
        if not os.path.exists(text):  # what exists but is no file: refused when read
            raise RobotFileNotFoundError(text, "URDF file")
        path = Path(text).resolve()
        package_dirs = [str(path.parent), str(path.parent.parent)]
        name, floating_root, srdf = None, False, None
    else:
        path, package_dirs, floating_root, srdf = _example_robot(text)
        name = text
    data = read_input(path, what="URDF file", limit=MAX_URDF_BYTES, error=RobotError)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise RobotError(f"{path}: malformed XML: {exc}") from exc
    except ValueError as exc:  # an encoding the XML parser cannot read
        raise RobotError(f"{path}: cannot read the file: {exc}") from exc
    if root.tag != "robot":
        raise RobotError(f"{path}: the root element is <{root.tag}>, expected <robot>")
    mimics = check_urdf(path, root)
    robot_name = name or root.get("name") or path.stem
    if floating_root and not fixed_base:
        raise RobotError(
            f"robot {robot_name!r} has a floating base (example-robot-data loads it with a "
            "free-flyer root joint); the controller needs a fixed base: pass fixed_base=True "
            "(command line: --fixed-base) to weld its root to the world", field="fixed_base",
            value=False)
    xml = _pinocchio_xml(path, root, package_dirs)
    with _pinocchio_errors(path):
        model = pin.buildModelFromXML(xml)
    check_model(path, model, warn_inertia=name is None)  # for files only (docs/models.md)
    visual, collision = pin.GeometryModel(), pin.GeometryModel()
    if geometry:
        meshes = _mesh_loader()
        with _pinocchio_errors(path):
            visual, collision = (pin.buildGeomFromUrdfString(
                model, xml, kind, package_dirs=package_dirs, mesh_loader=meshes)
                for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION))
    posture = None  # the SRDF's reference posture (buildReducedModel keeps its joints)
    if srdf is not None:
        with contextlib.suppress(RuntimeError, ValueError):
            pin.loadReferenceConfigurations(model, str(srdf[0]), False)
            posture = srdf[1] if srdf[1] in model.referenceConfigurations else None
    if free := [j for j in mimics if j in model.names and j not in locks]:
        pairs = ", ".join(f"{j} (follows {mimics[j]})" for j in free)
        warnings.warn(f"robot {robot_name!r}: mimic joint(s) {pairs} locked at 0: mimic "
                      "coupling is not modelled", MimicJointWarning, stacklevel=2)
        locks = {**locks, **dict.fromkeys(free, 0.0)}
    full_names = list(model.names)[1:]
    model, visual, collision = _reduced(robot_name, model, visual, collision, locks, fixed_base)
    joints = _joint_infos(model)
    stribeck = Robot.stribeck_velocity
    if (sidecar := sidecar_path(path)).is_file():
        static = read_static_friction(sidecar, full_names)
        joints = tuple(j if (f := static.of(j.name)) is None else
                       dataclasses.replace(j, static_pos=f[0], static_neg=f[1]) for j in joints)
        stribeck = static.stribeck_velocity
    robot = Robot(name=robot_name, model=model, visual_model=visual if geometry else None,
                  collision_model=collision if geometry else None,
                  joints=joints, source=str(path), stribeck_velocity=stribeck)
    return robot if posture is None else dataclasses.replace(
        robot, reference=robot.joint_positions(model.referenceConfigurations[posture]))


@contextlib.contextmanager
def _pinocchio_errors(path: Path) -> Iterator[None]:
    """What Pinocchio refuses raised as one RobotError line (its ``message:`` part if any)."""
    try:
        yield
    except (RuntimeError, ValueError) as exc:
        lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
        said = next(("; ".join([line.removeprefix("message:").strip(), *lines[i + 1:]])
                     for i, line in enumerate(lines) if line.startswith("message:")),
                    lines[0] if lines else type(exc).__name__)
        raise RobotError(f"{path}: Pinocchio cannot build the model: {said}") from exc


def _mesh_loader() -> object | None:
    """A new Coal ``CachedMeshLoader`` for one robot's geometry builds; None without Coal."""
    try:
        import coal
    except ImportError:
        try:
            import hppfcl as coal  # Pinocchio 3.0 and 3.1
        except ImportError:
            return None
    return coal.CachedMeshLoader()


def _example_robot(name: str) -> tuple[Path, list[str], bool, tuple[Path, str] | None]:
    """URDF path, package folders, whether a free-flyer root is added, (SRDF, posture) or None."""
    import example_robot_data
    from example_robot_data.utils import getModelPath

    robots = example_robot_data.ROBOTS
    if name not in robots:
        known = robot_names()
        close = difflib.get_close_matches(name, known, n=5, cutoff=0.5)
        hint = f"; did you mean: {', '.join(close)}?" if close else ""
        raise UnknownNameError(
            f"unknown robot {name!r}: not a file and not an example-robot-data name{hint} "
            f"({len(known)} names known; `sfc-pin robots` lists them)", field="robot",
            value=name, known=known)
    loader = robots[name]
    if not getattr(loader, "urdf_filename", ""):
        raise RobotError(f"example-robot-data robot {name!r} has no URDF file")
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


def _pinocchio_xml(path: Path, root: ET.Element, package_dirs: list[str]) -> str:
    """The checked tree as Pinocchio reads it: mesh paths absolute, missing meshes left out."""
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in list(link.findall(tag)):
                if (mesh := element.find("geometry/mesh")) is None:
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
    return ET.tostring(root, encoding="unicode")


def _resolve_mesh(filename: str, base: Path, package_dirs: list[str]) -> str | None:
    """Absolute path of a mesh file (links resolved) or None; ``os.path``, fast on thousands."""
    if filename.startswith("package://"):
        rest = filename.removeprefix("package://")
        candidates = [os.path.join(d, rest) for d in package_dirs]
        # package://NAME/... where NAME is the folder holding the URDF's package
        parts = rest.split("/", 1)
        if len(parts) == 2:
            candidates += [os.path.join(d, parts[1]) for d in package_dirs]
    elif filename.startswith("file://"):
        candidates = [filename.removeprefix("file://")]
    else:
        candidates = [os.path.join(base, filename)]
    return next((os.path.realpath(c) for c in candidates if os.path.isfile(c)), None)


def _reduced(name: str, model: pin.Model, visual: pin.GeometryModel,
             collision: pin.GeometryModel, locked: Mapping[str, float], fixed_base: bool
             ) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """The model and geometry less ``locked`` joints (at [rad] or [m]) and a floating root."""
    names = list(model.names)[1:]
    for joint in locked:
        if joint not in names:
            raise UnknownNameError(f"joint {joint!r} not found (lock_joints); joints are: "
                                   f"{', '.join(names)}", field="lock_joints", value=joint,
                                   known=names)
    ids: list[int] = []
    q_ref = pin.neutral(model)
    for jid in range(1, model.njoints):
        jmodel = model.joints[jid]
        short = jmodel.shortname().removeprefix("JointModel")
        jname = model.names[jid]
        if short in _FLOATING:
            kind = "floating" if short == "FreeFlyer" else "planar"
            if model.parents[jid] != 0:
                raise RobotError(
                    f"joint {jname!r} of robot {name!r} is a {kind} joint inside the chain "
                    f"(its parent is joint {model.names[model.parents[jid]]!r}); only the "
                    "root joint may be welded to the world (fixed_base / --fixed-base)")
            if not fixed_base:
                raise RobotError(
                    f"joint {jname!r} of robot {name!r} is a {kind} root joint; the "
                    "controller needs a fixed base: pass fixed_base=True (command line: "
                    "--fixed-base)", field="fixed_base", value=False)
            ids.append(jid)
        elif jname in locked:
            if jmodel.nq != 1:
                raise RobotError(f"joint {jname!r} ({short}) cannot be locked at a scalar position")
            q_ref[jmodel.idx_q] = locked[jname]
            ids.append(jid)
        elif short not in _KINDS:
            raise RobotError(
                f"joint {jname!r} of robot {name!r} has type {short}; supported: revolute, "
                "continuous, prismatic (lock it with lock_joints / --lock)")
    if ids:
        model, (visual, collision) = pin.buildReducedModel(model, [visual, collision], ids, q_ref)
    if model.nv == 0:
        raise RobotError(f"robot {name!r} has no actuated joint left")
    return model, visual, collision


def _joint_infos(model: pin.Model) -> tuple[JointInfo, ...]:
    """Joint information; limits not finite and positive (ranges not finite, non-empty) are None."""
    def given(value: float) -> float | None:
        return float(value) if np.isfinite(value) and value > 0 else None

    infos = []
    for jid in range(1, model.njoints):
        jmodel = model.joints[jid]
        kind = _KINDS[jmodel.shortname().removeprefix("JointModel")]
        iq, iv = jmodel.idx_q, jmodel.idx_v
        lower, upper = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        limited = kind != "continuous" and np.isfinite(lower) and np.isfinite(upper) \
            and upper > lower
        infos.append(JointInfo(
            name=model.names[jid], kind=kind, idx_q=iq, idx_v=iv,
            effort_limit=given(model.effortLimit[iv]), lower=lower if limited else None,
            upper=upper if limited else None, velocity_limit=given(model.velocityLimit[iv]),
            damping=float(model.damping[iv]), friction=float(model.friction[iv])))
    return tuple(infos)
