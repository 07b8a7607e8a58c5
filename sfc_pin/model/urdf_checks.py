"""What a URDF must satisfy before Pinocchio reads it, checked element by element.

Nesting depth (walked without recursion), the ``version``, finite numbers in every origin,
axis, limit, dynamics, mass, inertia, shape and color, physical inertias, ordered limits, the
elements and attributes URDF requires, and the structure (links and joints that exist, one
tree, known joint types); each failure is a :class:`RobotError` naming the link or joint, the
element and the attribute. Joints without an effort limit and inertias that break only the
triangle inequality are loaded with a warning.

The rules are those of urdfdom, the parser inside Pinocchio, which reports a bad file on the
process's standard error, not to its caller (and for some errors, e.g. a link's inertial
without a mass, drops the element and carries on). A file these checks accept is parsed by
urdfdom without a message, so nothing needs capturing when Pinocchio reads it. Numbers are
read as urdfdom reads them (C locale: no ``nan``, ``inf``, hexadecimal, ``_`` or trailing
spaces; vectors separated by spaces).
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from sfc_pin.errors import RobotError

__all__ = ["INERTIA_TOLERANCE", "MAX_URDF_DEPTH", "URDF_JOINT_TYPES", "URDF_VERSIONS",
           "NoEffortLimitWarning", "NonPhysicalInertiaWarning", "check_urdf"]

URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: URDF versions (``<robot version=...>``, default 1.0) that Pinocchio's urdfdom reads.
URDF_VERSIONS = ((1, 0), (1, 1), (1, 2))
#: Deepest element nesting accepted in a URDF (real files nest about 5 deep).
MAX_URDF_DEPTH = 32
#: Most negative principal moment of inertia accepted, with a warning, as rounding in a
#: URDF [kg m^2] (and relative to the largest moment); beyond it the file is refused.
INERTIA_TOLERANCE = 1e-6

#: A number as urdfdom reads one (``std::istream >> double`` in the C locale, to the end).
_NUMBER = re.compile(r"[ \t\n\v\f\r]*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_VERSION = re.compile(r"[ \t\n\v\f\r]*([0-9]+)\.([0-9]+)")
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_SHAPES = {"box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",),
           "mesh": (), "capsule": ("radius", "length")}
_MOVING = ("revolute", "continuous", "prismatic")


class NonPhysicalInertiaWarning(UserWarning):
    """A link inertia that no body can have (triangle inequality, a tiny negative moment),
    kept because the mass matrix stays positive definite."""


class NoEffortLimitWarning(UserWarning):
    """A URDF joint with ``effort="0"`` (or none): its torque is never clipped."""


def check_urdf(path: Path, root: ET.Element, warn_inertia: bool = True) -> dict[str, str]:
    """Check the parsed URDF ``root`` of file ``path``; returns its mimic joints, each with
    the joint it follows. ``warn_inertia``: warn about inertias that break the triangle
    inequality."""
    _check_depth(path, root)
    version = _check_robot(path, root)
    mimics = _check_values(path, root, version, warn_inertia)
    _check_elements(path, root, version)
    _check_structure(path, root)
    return mimics


def _check_depth(path: Path, root: ET.Element) -> None:
    """Refuse elements nested deeper than MAX_URDF_DEPTH (walked without recursion)."""
    stack = [(root, 1)]
    while stack:
        element, depth = stack.pop()
        if depth > MAX_URDF_DEPTH:
            raise RobotError(f"{path}: elements nested more than {MAX_URDF_DEPTH} deep (at "
                             f"<{element.tag}>); a URDF nests about 5 deep")
        stack.extend((child, depth + 1) for child in element)


def _check_robot(path: Path, root: ET.Element) -> tuple[int, int]:
    """The ``<robot>`` element's name and version; returns the version."""
    if root.get("name") is None:
        raise RobotError(f"{path}: invalid URDF structure: a required attribute 'name' is "
                         "missing from <robot>")
    text = root.get("version")
    if text is None:
        return (1, 0)
    match = _VERSION.fullmatch(text)
    version = (int(match[1]), int(match[2])) if match else (0, 0)
    if version not in URDF_VERSIONS:
        raise RobotError(f"{path}: <robot> version={text!r}: expected one of "
                         f"{', '.join(f'{a}.{b}' for a, b in URDF_VERSIONS)}")
    return version


def _is_number(text: str) -> bool:
    return _NUMBER.fullmatch(text) is not None


def _numbers(path: Path, where: str, element: ET.Element, attribute: str, count: int,
             default: str | None = None) -> np.ndarray | None:
    """The ``count`` finite numbers of an attribute, or None when it is absent and has no
    ``default``; RobotError naming the element and attribute otherwise. One number is the
    whole text; several are separated by spaces."""
    text = element.get(attribute, default)
    if text is None:
        return None
    pieces = [text] if count == 1 else [p for p in text.split(" ") if p]
    values = np.array([float(p) for p in pieces]) if all(map(_is_number, pieces)) \
        else np.array([])
    if values.size != count or not np.all(np.isfinite(values)):
        raise RobotError(f"{path}: {where} <{element.tag}> {attribute}={text!r}: expected "
                         f"{count} finite number{'s' if count > 1 else ''}")
    return values


def _required(path: Path, where: str, element: ET.Element, attribute: str, count: int,
              why: str = "URDF requires it") -> np.ndarray:
    """Like :func:`_numbers` for an attribute URDF requires."""
    values = _numbers(path, where, element, attribute, count)
    if values is None:
        raise RobotError(f"{path}: {where} <{element.tag}> has no {attribute} attribute; "
                         f"{why}")
    return values


def _check_origin(path: Path, where: str, origin: ET.Element, version: tuple[int, int]
                  ) -> None:
    """An ``<origin>``: xyz and rpy, or (URDF 1.1 on) a quaternion quat_xyzw instead."""
    _numbers(path, where, origin, "xyz", 3, "0 0 0")
    _numbers(path, where, origin, "rpy", 3, "0 0 0")
    if version < (1, 1):
        return  # urdfdom ignores quat_xyzw before URDF 1.1
    quat = _numbers(path, where, origin, "quat_xyzw", 4)
    if quat is None:
        return
    if origin.get("rpy") is not None:
        raise RobotError(f"{path}: {where} <origin> has both rpy and quat_xyzw; give one "
                         "orientation")
    if not np.any(quat):
        raise RobotError(f"{path}: {where} <origin> quat_xyzw={origin.get('quat_xyzw')!r}: "
                         "expected a non-zero quaternion")


def _check_values(path: Path, root: ET.Element, version: tuple[int, int],
                  warn_inertia: bool = True) -> dict[str, str]:
    """Check the numbers of every link and joint: finite, physical inertias, ordered
    limits; warn about joints without an effort limit. Returns the mimic joints, each with
    the joint it follows."""
    odd = [str(link.get("name")) for link in root.findall("link")
           if not _check_link(path, link, version)]
    mimics: dict[str, str] = {}
    unlimited = [str(joint.get("name")) for joint in root.findall("joint")
                 if not _check_joint(path, joint, version, mimics)]
    if unlimited:
        warnings.warn(f"{path.name}: joint(s) {', '.join(unlimited)} have no effort limit "
                      "(effort=\"0\" or no <limit>): their torques are never clipped",
                      NoEffortLimitWarning, stacklevel=6)
    if odd and warn_inertia:
        warnings.warn(f"{path.name}: link(s) {', '.join(odd)} have an inertia no body can "
                      "have (a principal moment above the sum of the other two, or slightly "
                      "negative); loaded as given", NonPhysicalInertiaWarning, stacklevel=6)
    return mimics


def _check_link(path: Path, link: ET.Element, version: tuple[int, int]) -> bool:
    """Check a link's origins and inertial; False when its inertia is not physical but
    accepted (see :func:`_check_inertia`)."""
    where = f"link {link.get('name')!r}"
    for origin in link.iter("origin"):
        _check_origin(path, where, origin, version)
    inertial = link.find("inertial")
    if inertial is None:
        return True
    mass = inertial.find("mass")
    if mass is None:
        raise RobotError(f"{path}: {where} <inertial> has no <mass>; URDF requires one")
    m = _required(path, where, mass, "value", 1)
    if m[0] < 0:
        raise RobotError(f"{path}: {where} <mass> value={mass.get('value')!r}: "
                         "expected a mass >= 0 [kg]")
    inertia = inertial.find("inertia")
    if inertia is None:
        raise RobotError(f"{path}: {where} <inertial> has no <inertia>; URDF requires one")
    return _check_inertia(path, where, inertia)


def _check_joint(path: Path, joint: ET.Element, version: tuple[int, int],
                 mimics: dict[str, str]) -> bool:
    """Check a joint's numbers and the elements URDF requires of it, adding it to
    ``mimics`` when it mimics another; False when it moves without an effort limit."""
    where = f"joint {joint.get('name')!r}"
    kind = joint.get("type")
    moving = kind in _MOVING
    mimic = joint.find("mimic")
    if mimic is not None:
        if mimic.get("joint") is None:
            raise RobotError(f"{path}: {where} <mimic> has no joint attribute; URDF requires "
                             "the joint it follows")
        mimics[str(joint.get("name"))] = str(mimic.get("joint"))
        for attribute in ("multiplier", "offset"):
            _numbers(path, where, mimic, attribute, 1)
    for origin in joint.findall("origin"):
        _check_origin(path, where, origin, version)
    axis = joint.find("axis")
    if axis is not None and kind in (*_MOVING, "planar"):
        xyz = _numbers(path, where, axis, "xyz", 3, "1 0 0")
        if xyz is not None and moving and not np.any(xyz):
            raise RobotError(f"{path}: {where} <axis> xyz={axis.get('xyz')!r}: expected "
                             "a non-zero axis")
    dynamics = joint.find("dynamics")
    if dynamics is not None:
        given = 0
        for attribute in ("damping", "friction"):
            value = _numbers(path, where, dynamics, attribute, 1)
            given += value is not None
            if value is not None and value[0] < 0:
                raise RobotError(f"{path}: {where} <dynamics> {attribute}="
                                 f"{dynamics.get(attribute)!r}: expected a value >= 0")
        if not given:
            raise RobotError(f"{path}: {where} <dynamics> has neither damping nor friction; "
                             "URDF requires one of them")
    _check_safety_and_calibration(path, where, joint)
    limit = joint.find("limit")
    if limit is None:
        if kind in ("revolute", "prismatic"):
            raise RobotError(f"{path}: {where} of type {kind} has no <limit>; "
                             "URDF requires one (lower, upper, effort, velocity)")
        return not moving
    values = {a: _numbers(path, where, limit, a, 1) for a in
              ("lower", "upper", "effort", "velocity")}
    absent = [a for a in ("effort", "velocity") if values[a] is None]
    if absent and kind in URDF_JOINT_TYPES:  # an unknown type is refused as such
        raise RobotError(f"{path}: {where} <limit> has no {' and no '.join(absent)} "
                         "attribute; URDF requires effort and velocity")
    if version >= (1, 2):
        _check_limit_v12(path, where, kind, limit, values)
    for attribute in ("effort", "velocity"):
        value = values[attribute]
        if value is not None and value[0] < 0:
            raise RobotError(f"{path}: {where} <limit> {attribute}="
                             f"{limit.get(attribute)!r}: expected a value >= 0")
    lower, upper = values["lower"], values["upper"]
    if ((kind != "continuous" or version >= (1, 2)) and lower is not None
            and upper is not None and lower[0] > upper[0]):
        raise RobotError(f"{path}: {where} <limit> lower={limit.get('lower')!r} is above "
                         f"upper={limit.get('upper')!r}")
    effort = values["effort"]
    return not (moving and (effort is None or effort[0] == 0))


def _check_limit_v12(path: Path, where: str, kind: str | None, limit: ET.Element,
                     values: dict[str, np.ndarray | None]) -> None:
    """What URDF 1.2 adds to ``<limit>``: both position limits on revolute and prismatic
    joints, and acceleration, deceleration and jerk limits >= 0."""
    if kind in ("revolute", "prismatic"):
        for attribute in ("lower", "upper"):
            if values[attribute] is None:
                raise RobotError(f"{path}: {where} <limit> has no {attribute} attribute; URDF "
                                 "1.2 requires lower and upper on revolute and prismatic "
                                 "joints")
    for attribute in ("acceleration", "deceleration", "jerk"):
        value = _numbers(path, where, limit, attribute, 1)
        if value is not None and value[0] < 0:
            raise RobotError(f"{path}: {where} <limit> {attribute}="
                             f"{limit.get(attribute)!r}: expected a value >= 0")


def _check_safety_and_calibration(path: Path, where: str, joint: ET.Element) -> None:
    """A joint's ``<safety_controller>`` (k_velocity required) and ``<calibration>``."""
    safety = joint.find("safety_controller")
    if safety is not None:
        _required(path, where, safety, "k_velocity", 1)
        for attribute in ("soft_lower_limit", "soft_upper_limit", "k_position"):
            _numbers(path, where, safety, attribute, 1)
    calibration = joint.find("calibration")
    if calibration is not None:
        for attribute in ("rising", "falling"):
            _numbers(path, where, calibration, attribute, 1)


def _check_inertia(path: Path, where: str, inertia: ET.Element) -> bool:
    """Refuse a rotational inertia with a clearly negative principal moment (below
    ``-INERTIA_TOLERANCE`` relative and absolute); returns False for one that is not physical
    only within that margin or that breaks the triangle inequality (one principal moment
    above the sum of the other two), which CAD exports often do and which keeps the mass
    matrix positive definite."""
    why = "URDF requires ixx, ixy, ixz, iyy, iyz and izz"
    ixx, ixy, ixz, iyy, iyz, izz = (float(_required(path, where, inertia, n, 1, why)[0])
                                    for n in _INERTIA)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    principal = np.linalg.eigvalsh(tensor)
    tol = INERTIA_TOLERANCE * (1.0 + float(np.abs(principal).max()))
    if principal.min() < -tol:
        raise RobotError(f"{path}: {where} <inertia> has a negative principal moment "
                         f"{principal.min():.6g} kg m^2: not a physical inertia")
    a, b, c = principal
    return bool(a >= -tol * 1e-6 and c <= a + b + tol * 1e-6)


def _check_elements(path: Path, root: ET.Element, version: tuple[int, int]) -> None:
    """The materials and every link's visual and collision elements: the elements and
    attributes URDF requires, numbers, colors in [0, 1]."""
    names = []
    for top in root.findall("material"):
        _check_material(path, None, top)
        names.append(top.get("name"))
    if len(set(names)) != len(names):
        dup = sorted({str(n) for n in names if names.count(n) > 1})
        raise RobotError(f"{path}: duplicate material names: {', '.join(dup)}")
    for link in root.findall("link"):
        where = f"link {link.get('name')!r}"
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                _check_geometry(path, where, element, version)
                material = element.find("material")
                if tag == "visual" and material is not None:
                    _check_material(path, where, material)


def _check_material(path: Path, where: str | None, material: ET.Element) -> None:
    """A ``<material>``, of the robot (``where`` None) or in a visual of ``where``: a name,
    color components in [0, 1]; one of the robot needs a color or a texture file (one in a
    visual may only name a material)."""
    prefix = "" if where is None else f"{where} "
    name = material.get("name")
    if name is None:
        raise RobotError(f"{path}: {prefix}<material> has no name attribute; URDF requires "
                         "one")
    color = material.find("color")
    rgba = None if color is None else color.get("rgba")
    if rgba is not None:
        pieces = [p for p in rgba.split(" ") if p]
        if not all(_is_number(p) and 0.0 <= float(p) <= 1.0 for p in pieces):
            raise RobotError(f"{path}: {prefix}material {name!r} <color> rgba={rgba!r}: "
                             "expected 4 numbers in [0, 1] (red, green, blue, alpha)")
    texture = material.find("texture")
    if where is None and rgba is None and (texture is None or texture.get("filename") is None):
        raise RobotError(f"{path}: material {name!r} has no <color rgba=...> and no <texture "
                         "filename=...>; URDF requires one")


def _check_geometry(path: Path, where: str, element: ET.Element, version: tuple[int, int]
                    ) -> None:
    """A visual's or collision's ``<geometry>``: one known shape with its dimensions (> 0
    from URDF 1.2 on). A ``<mesh>`` without a filename is left to the loader, which leaves
    out meshes it cannot find."""
    tag = element.tag
    geometry = element.find("geometry")
    if geometry is None:
        raise RobotError(f"{path}: {where} <{tag}> has no <geometry>; URDF requires one")
    if len(geometry) == 0:
        raise RobotError(f"{path}: {where} <{tag}> <geometry> is empty; expected a box, "
                         "cylinder, sphere or mesh")
    shape = geometry[0]
    known = [s for s in _SHAPES if s != "capsule" or version >= (1, 1)]
    if shape.tag not in known:
        raise RobotError(f"{path}: {where} <{tag}> has an unknown shape <{shape.tag}>; "
                         f"URDF {version[0]}.{version[1]} shapes are: {', '.join(known)}")
    if shape.tag == "mesh":
        _numbers(path, where, shape, "scale", 3)
        return
    for attribute in _SHAPES[shape.tag]:
        values = _required(path, where, shape, attribute, 3 if attribute == "size" else 1)
        if version >= (1, 2) and not np.all(values > 0):
            raise RobotError(f"{path}: {where} <{shape.tag}> {attribute}="
                             f"{shape.get(attribute)!r}: expected dimensions > 0 [m]")


def _check_structure(path: Path, root: ET.Element) -> None:
    """Check the kinematic tree: named links and joints, each name once, known joint
    types, parent and child links that exist, one root."""
    links = []
    for number, element in enumerate(root.findall("link"), 1):
        name = element.get("name")
        if name is None:
            raise RobotError(f"{path}: invalid URDF structure: a required attribute 'name' is "
                             f"missing from <link> number {number}")
        links.append(name)
    if not links:
        raise RobotError(f"{path}: the robot has no <link>")
    if len(set(links)) != len(links):
        dup = sorted({n for n in links if links.count(n) > 1})
        raise RobotError(f"{path}: duplicate link names: {', '.join(dup)}")
    known = set(links)
    joints: list[str] = []
    children: dict[str, str] = {}
    below: dict[str, list[str]] = {}
    for number, joint in enumerate(root.findall("joint"), 1):
        name = joint.get("name")
        if name is None:
            raise RobotError(f"{path}: invalid URDF structure: a required attribute 'name' is "
                             f"missing from <joint> number {number}")
        joints.append(name)
        kind = joint.get("type")
        if kind not in URDF_JOINT_TYPES:
            raise RobotError(f"{path}: joint {name!r} has unknown type {kind!r}; "
                             f"types are: {', '.join(URDF_JOINT_TYPES)}")
        ends: dict[str, str] = {}
        for role in ("parent", "child"):
            end = joint.find(role)
            link = None if end is None else end.get("link")
            if link is None:
                raise RobotError(f"{path}: joint {name!r} has no <{role} link=...>; URDF "
                                 "requires a parent and a child link")
            if link not in known:
                raise RobotError(f"{path}: joint {name!r} names {role} link {link!r}, "
                                 "which does not exist")
            ends[role] = link
        child = ends["child"]
        if child in children:
            raise RobotError(f"{path}: link {child!r} is the child of two joints, "
                             f"{children[child]!r} and {name!r}")
        children[child] = name
        below.setdefault(ends["parent"], []).append(child)
    if len(set(joints)) != len(joints):
        dup = sorted({n for n in joints if joints.count(n) > 1})
        raise RobotError(f"{path}: duplicate joint names: {', '.join(dup)}")
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise RobotError(f"{path}: expected one root link, found {len(roots)}"
                         + (f": {', '.join(roots)}" if roots else " (the joints form a cycle)"))
    reached, stack = {roots[0]}, [roots[0]]
    while stack:
        for child in below.get(stack.pop(), []):
            if child not in reached:
                reached.add(child)
                stack.append(child)
    if len(reached) != len(links):
        apart = [n for n in links if n not in reached]
        raise RobotError(f"{path}: link(s) {', '.join(apart)} are not below the root link "
                         f"{roots[0]!r} (the joints form a cycle)")
