"""URDF checks of the XML tree and of Pinocchio's model (docs/models.md#urdf-checks)."""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pinocchio as pin

from sfc_pin.errors import RobotError

__all__ = ["INERTIA_TOLERANCE", "MAX_URDF_DEPTH", "URDF_JOINT_TYPES", "URDF_VERSIONS",
           "NoEffortLimitWarning", "NonPhysicalInertiaWarning", "check_model", "check_urdf"]

URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: URDF versions (``<robot version=...>``, default 1.0) that Pinocchio's urdfdom reads.
URDF_VERSIONS = ((1, 0), (1, 1), (1, 2))
#: Deepest element nesting accepted in a URDF (docs/models.md#urdf-checks).
MAX_URDF_DEPTH = 32
#: Most negative principal moment accepted (warned about) [kg m^2], also relative to the largest.
INERTIA_TOLERANCE = 1e-6
#: A number as urdfdom reads one (``std::istream >> double`` in the C locale, to the end).
_NUMBER = re.compile(r"[ \t\n\v\f\r]*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_VERSION = re.compile(r"[ \t\n\v\f\r]*([0-9]+)\.([0-9]+)")
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_SHAPES = ("box", "cylinder", "sphere", "mesh", "capsule")
#: The numbers urdfdom reads in each element (attribute: how many), in every version.
_NUMBERS: dict[str, dict[str, int]] = {
    "origin": {"xyz": 3, "rpy": 3}, "axis": {"xyz": 3},
    "limit": dict.fromkeys(("lower", "upper", "effort", "velocity"), 1),
    "dynamics": {"damping": 1, "friction": 1}, "mimic": {"multiplier": 1, "offset": 1},
    "safety_controller": dict.fromkeys(
        ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"), 1),
    "calibration": {"rising": 1, "falling": 1}, "mass": {"value": 1},
    "inertia": dict.fromkeys(_INERTIA, 1), "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1}, "sphere": {"radius": 1},
    "capsule": {"radius": 1, "length": 1}, "mesh": {"scale": 3},
}
#: What later versions add: URDF 1.1 quaternion origins, URDF 1.2 limits of the motion.
_NUMBERS_SINCE = {(1, 1): {"origin": {"quat_xyzw": 4}},
                  (1, 2): {"limit": dict.fromkeys(("acceleration", "deceleration", "jerk"), 1)}}
#: The attributes urdfdom requires of each element.
_REQUIRED = {"mass": ("value",), "inertia": _INERTIA, "box": ("size",),
             "cylinder": ("radius", "length"), "sphere": ("radius",),
             "capsule": ("radius", "length"), "safety_controller": ("k_velocity",),
             "mimic": ("joint",)}
#: Where urdfdom reads those elements in a joint, by joint type (None: every type).
_JOINT_ELEMENTS = {"origin": None, "axis": ("revolute", "continuous", "prismatic", "planar"),
                   **dict.fromkeys(("dynamics", "mimic", "safety_controller", "calibration"))}
Version = tuple[int, int]


class NonPhysicalInertiaWarning(UserWarning):
    """A link inertia no body can have (triangle inequality, tiny negative moment), kept."""


class NoEffortLimitWarning(UserWarning):
    """A URDF joint with ``effort="0"`` (or none): its torque is never clipped."""


def check_urdf(path: Path, root: ET.Element) -> dict[str, str]:
    """Refuse, in one RobotError, a parsed URDF ``root`` of ``path`` that urdfdom would report or
    load wrongly (docs/models.md#urdf-checks); returns its mimic joints, with those they follow."""
    try:
        level = [root]  # nesting deeper than MAX_URDF_DEPTH, walked level by level
        for _ in range(MAX_URDF_DEPTH):
            level = [child for element in level for child in element]
        if level:
            raise RobotError(f"elements nested more than {MAX_URDF_DEPTH} deep (at "
                             f"<{level[0].tag}>); a URDF nests about 5 deep")
        if root.get("name") is None:
            raise RobotError("invalid URDF structure: a required attribute 'name' is missing "
                             "from <robot>")
        text = root.get("version")
        match = _VERSION.fullmatch("1.0" if text is None else text)
        version = (int(match[1]), int(match[2])) if match else (0, 0)
        if version not in URDF_VERSIONS:
            raise RobotError(f"<robot> version={text!r}: expected one of "
                             f"{', '.join(f'{a}.{b}' for a, b in URDF_VERSIONS)}")
        materials = root.findall("material")
        for material in materials:
            _check_material(None, material)
        _names(materials, "material")
        for link in root.findall("link"):
            _check_link(link, version)
        mimics: dict[str, str] = {}
        for joint in root.findall("joint"):
            _check_joint(joint, version)
            if (mimic := joint.find("mimic")) is not None:
                mimics[str(joint.get("name"))] = str(mimic.get("joint"))
        _check_structure(root)
    except RobotError as exc:
        raise RobotError(f"{path}: {exc}") from None
    return mimics


def check_model(path: Path, model: pin.Model, warn_inertia: bool = True) -> None:
    """Refuse, in one RobotError, Pinocchio's ``model`` of URDF ``path`` holding what loads
    silently: a negative mass [kg], a clearly non-physical inertia [kg m^2], a zero axis,
    lower limit above upper [rad] or [m], negative damping [N m s/rad] or [N s/m]. Warn about
    joints without an effort limit and (``warn_inertia``) non-physical inertias."""
    try:
        odd = list(dict.fromkeys(name for name, inertia in _link_inertias(model)
                                 if not _physical(name, inertia)))
        unlimited = []
        for jid in range(1, model.njoints):
            joint, name = model.joints[jid], model.names[jid]
            if joint.nv != 1:  # planar and floating joints: refused or welded by the loader
                continue
            axis = getattr(joint.extract(), "axis", None)
            if axis is not None and not np.any(axis):
                raise RobotError(f"joint {name!r} has a zero <axis>: it moves nothing; "
                                 "expected a non-zero axis")
            iq, iv = joint.idx_q, joint.idx_v
            lower, upper = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            if joint.nq == 1 and lower > upper:
                raise RobotError(f"joint {name!r} has its lower limit {lower:g} above its "
                                 f"upper limit {upper:g} [rad or m]")
            if model.damping[iv] < 0:
                raise RobotError(f"joint {name!r} has damping {model.damping[iv]:g}: expected "
                                 "a value >= 0 [N m s/rad or N s/m]")
            if not 0 < model.effortLimit[iv] < np.inf:
                unlimited.append(name)
    except RobotError as exc:
        raise RobotError(f"{path}: {exc}") from None
    if unlimited:
        warnings.warn(f"{path.name}: joint(s) {', '.join(unlimited)} have no effort limit "
                      "(effort=\"0\" or no <limit>): their torques are never clipped",
                      NoEffortLimitWarning, stacklevel=3)
    if odd and warn_inertia:
        warnings.warn(f"{path.name}: link(s) {', '.join(odd)} have an inertia no body can "
                      "have (a principal moment above the sum of the other two, or slightly "
                      "negative); loaded as given", NonPhysicalInertiaWarning, stacklevel=3)


def _link_inertias(model: pin.Model) -> Iterator[tuple[str, pin.Inertia]]:
    """Each link's inertia, named: fixed links (as written), then moving joints' bodies."""
    moving = []
    for frame in model.frames:
        if frame.type != pin.FrameType.BODY:
            continue
        parent = model.frames[frame.parentFrame]
        if parent.type == pin.FrameType.JOINT:
            moving.append((frame.name, model.inertias[frame.parentJoint]))
        else:
            yield frame.name, parent.inertia
            yield frame.name, frame.inertia
    yield from moving


def _physical(name: str, inertia: pin.Inertia) -> bool:
    """Refuse a negative mass or a principal moment below ``-INERTIA_TOLERANCE``; False for an
    inertia non-physical within that margin or by the triangle inequality (CAD exports)."""
    if inertia.mass < 0:
        raise RobotError(f"link {name!r} has mass {inertia.mass:g} kg: expected a mass >= 0 [kg]")
    principal = np.linalg.eigvalsh(np.asarray(inertia.inertia))
    tol = INERTIA_TOLERANCE * (1.0 + float(np.abs(principal).max()))
    if principal.min() < -tol:
        raise RobotError(f"link {name!r} has a negative principal moment of inertia "
                         f"{principal.min():.6g} kg m^2: not a physical inertia")
    a, b, c = principal
    return bool(a >= -tol * 1e-6 and c <= a + b + tol * 1e-6)


def _numbers(where: str, element: ET.Element, attribute: str, count: int) -> np.ndarray | None:
    """The ``count`` finite numbers (separated by spaces) of an attribute, None if absent."""
    if (text := element.get(attribute)) is None:
        return None
    pieces = [text] if count == 1 else [p for p in text.split(" ") if p]
    values = np.array([float(p) for p in pieces]) \
        if all(_NUMBER.fullmatch(p) for p in pieces) else np.array([])
    if values.size != count or not np.all(np.isfinite(values)):
        raise RobotError(f"{where} <{element.tag}> {attribute}={text!r}: expected {count} "
                         f"finite number{'s' if count > 1 else ''}")
    return values


def _check_element(where: str, element: ET.Element, version: Version) -> dict[str, np.ndarray]:
    """The numbers ``element`` gives, checked with the attributes urdfdom requires (by version)."""
    tag = element.tag
    for attribute in _REQUIRED.get(tag, ()):
        if element.get(attribute) is None:
            raise RobotError(f"{where} <{tag}> has no {attribute} attribute; URDF requires it")
    counts = dict(_NUMBERS.get(tag, {}))
    for since, added in _NUMBERS_SINCE.items():
        if version >= since:
            counts.update(added.get(tag, {}))
    values = {a: v for a, n in counts.items() if (v := _numbers(where, element, a, n)) is not None}
    if "quat_xyzw" in values:
        if element.get("rpy") is not None:
            raise RobotError(f"{where} <origin> has both rpy and quat_xyzw; give one orientation")
        if not np.any(values["quat_xyzw"]):
            raise RobotError(f"{where} <origin> quat_xyzw={element.get('quat_xyzw')!r}: "
                             "expected a non-zero quaternion")
    return values


def _check_link(link: ET.Element, version: Version) -> None:
    """A link's origins, inertial (``<mass>``, ``<inertia>``), visuals and collisions."""
    where = f"link {link.get('name')!r}"
    for origin in link.iter("origin"):
        _check_element(where, origin, version)
    for inertial in link.findall("inertial")[:1]:
        for tag in ("mass", "inertia"):
            if (element := inertial.find(tag)) is None:
                raise RobotError(f"{where} <inertial> has no <{tag}>; URDF requires one")
            _check_element(where, element, version)
    for tag in ("visual", "collision"):
        for element in link.findall(tag):
            _check_geometry(where, element, version)
            if tag == "visual" and (material := element.find("material")) is not None:
                _check_material(where, material)


def _check_joint(joint: ET.Element, version: Version) -> None:
    """A joint's elements: the numbers urdfdom reads, the attributes and elements it requires."""
    where = f"joint {joint.get('name')!r}"
    kind = joint.get("type")
    for tag, kinds in _JOINT_ELEMENTS.items():
        if kinds is None or kind in kinds:
            for element in joint.findall(tag):
                _check_element(where, element, version)
    dynamics = joint.find("dynamics")
    if dynamics is not None and not {"damping", "friction"} & dynamics.attrib.keys():
        raise RobotError(f"{where} <dynamics> has neither damping nor friction; URDF requires "
                         "one of them")
    if (limit := joint.find("limit")) is None:
        if kind in ("revolute", "prismatic"):
            raise RobotError(f"{where} of type {kind} has no <limit>; URDF requires one "
                             "(lower, upper, effort, velocity)")
        return
    if kind not in URDF_JOINT_TYPES:  # refused as such
        return
    values = _check_element(where, limit, version)
    if absent := [a for a in ("effort", "velocity") if a not in values]:
        raise RobotError(f"{where} <limit> has no {' and no '.join(absent)} attribute; URDF "
                         "requires effort and velocity")
    if version < (1, 2):
        return
    for attribute in ("lower", "upper"):
        if kind in ("revolute", "prismatic") and attribute not in values:
            raise RobotError(f"{where} <limit> has no {attribute} attribute; URDF 1.2 requires "
                             "lower and upper on revolute and prismatic joints")
    for attribute in ("acceleration", "deceleration", "jerk"):
        if attribute in values and values[attribute][0] < 0:
            raise RobotError(f"{where} <limit> {attribute}={limit.get(attribute)!r}: expected "
                             "a value >= 0")
    if "lower" in values and "upper" in values and values["lower"][0] > values["upper"][0]:
        raise RobotError(f"{where} <limit> lower={limit.get('lower')!r} is above "
                         f"upper={limit.get('upper')!r}")


def _names(elements: list[ET.Element], tag: str) -> list[str]:
    """The names of the robot's ``<tag>`` elements (links, joints, materials), each once."""
    names = []
    for number, element in enumerate(elements, 1):
        if (name := element.get("name")) is None:
            raise RobotError(f"invalid URDF structure: a required attribute 'name' is missing "
                             f"from <{tag}> number {number}")
        names.append(name)
    if dup := sorted(n for n, count in Counter(names).items() if count > 1):
        raise RobotError(f"duplicate {tag} names: {', '.join(dup)}")
    return names


def _check_material(where: str | None, material: ET.Element) -> None:
    """A ``<material>`` of the robot (``where`` None) or in a visual of ``where``: a name,
    colour components in [0, 1]; the robot's need a colour or a texture file."""
    prefix = "" if where is None else f"{where} "
    if (name := material.get("name")) is None:
        raise RobotError(f"{prefix}<material> has no name attribute; URDF requires one")
    color = material.find("color")
    rgba = None if color is None else color.get("rgba")
    if rgba is not None and not all(_NUMBER.fullmatch(p) and 0.0 <= float(p) <= 1.0
                                    for p in rgba.split(" ") if p):
        raise RobotError(f"{prefix}material {name!r} <color> rgba={rgba!r}: expected 4 numbers "
                         "in [0, 1] (red, green, blue, alpha)")
    texture = material.find("texture")
    if where is None and rgba is None and (texture is None or texture.get("filename") is None):
        raise RobotError(f"material {name!r} has no <color rgba=...> and no <texture "
                         "filename=...>; URDF requires one")


def _check_geometry(where: str, element: ET.Element, version: Version) -> None:
    """A visual's or collision's ``<geometry>``: one known shape with its dimensions [m] (> 0
    from URDF 1.2 on); a ``<mesh>`` without a filename is left to the loader."""
    tag = element.tag
    if (geometry := element.find("geometry")) is None:
        raise RobotError(f"{where} <{tag}> has no <geometry>; URDF requires one")
    if len(geometry) == 0:
        raise RobotError(f"{where} <{tag}> <geometry> is empty; expected a box, cylinder, "
                         "sphere or mesh")
    shape = geometry[0]
    known = [s for s in _SHAPES if s != "capsule" or version >= (1, 1)]
    if shape.tag not in known:
        raise RobotError(f"{where} <{tag}> has an unknown shape <{shape.tag}>; URDF "
                         f"{version[0]}.{version[1]} shapes are: {', '.join(known)}")
    for attribute, value in _check_element(where, shape, version).items():
        if shape.tag != "mesh" and version >= (1, 2) and not np.all(value > 0):
            raise RobotError(f"{where} <{shape.tag}> {attribute}={shape.get(attribute)!r}: "
                             "expected dimensions > 0 [m]")


def _check_structure(root: ET.Element) -> None:
    """The kinematic tree: links, joints named once, known types, their links, one root."""
    links = _names(root.findall("link"), "link")
    if not links:
        raise RobotError("the robot has no <link>")
    known = set(links)
    parent_of: dict[str, str] = {}  # child link: its joint
    below: dict[str, list[str]] = {}
    joints = root.findall("joint")
    for name, joint in zip(_names(joints, "joint"), joints, strict=True):
        kind = joint.get("type")
        if kind not in URDF_JOINT_TYPES:
            raise RobotError(f"joint {name!r} has unknown type {kind!r}; types are: "
                             f"{', '.join(URDF_JOINT_TYPES)}")
        ends = [None if (end := joint.find(role)) is None else end.get("link")
                for role in ("parent", "child")]
        for role, link in zip(("parent", "child"), ends, strict=True):
            if link is None:
                raise RobotError(f"joint {name!r} has no <{role} link=...>; URDF requires a "
                                 "parent and a child link")
            if link not in known:
                raise RobotError(f"joint {name!r} names {role} link {link!r}, which does not exist")
        parent, child = str(ends[0]), str(ends[1])
        if child in parent_of:
            raise RobotError(f"link {child!r} is the child of two joints, "
                             f"{parent_of[child]!r} and {name!r}")
        parent_of[child] = name
        below.setdefault(parent, []).append(child)
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise RobotError(f"expected one root link, found {len(roots)}"
                         + (f": {', '.join(roots)}" if roots else " (the joints form a cycle)"))
    reached, stack = {roots[0]}, [roots[0]]
    while stack:
        fresh = [c for c in below.get(stack.pop(), []) if c not in reached]
        reached.update(fresh)
        stack += fresh
    if len(reached) != len(links):
        apart = [n for n in links if n not in reached]
        raise RobotError(f"link(s) {', '.join(apart)} are not below the root link "
                         f"{roots[0]!r} (the joints form a cycle)")
