"""What a URDF must satisfy before Pinocchio reads it, checked element by element.

Nesting depth (walked without recursion), finite numbers in every origin, axis, limit,
dynamics, mass and inertia, physical inertias, ordered limits, and the structure (links and
joints that exist, one tree, known joint types); each failure is a :class:`UrdfError` naming
the link or joint, the element and the attribute. Joints without an effort limit and inertias
that break only the triangle inequality are loaded with a warning.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from sfc_pin.errors import UrdfError

__all__ = ["INERTIA_TOLERANCE", "MAX_URDF_DEPTH", "URDF_JOINT_TYPES", "NoEffortLimitWarning",
           "NonPhysicalInertiaWarning", "check_urdf"]

URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Deepest element nesting accepted in a URDF (real files nest about 5 deep).
MAX_URDF_DEPTH = 32
#: Most negative principal moment of inertia accepted, with a warning, as rounding in a
#: URDF [kg m^2] (and relative to the largest moment); beyond it the file is refused.
INERTIA_TOLERANCE = 1e-6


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
    mimics = _check_values(path, root, warn_inertia)
    _check_structure(path, root)
    return mimics


def _check_depth(path: Path, root: ET.Element) -> None:
    """Refuse elements nested deeper than MAX_URDF_DEPTH (walked without recursion)."""
    stack = [(root, 1)]
    while stack:
        element, depth = stack.pop()
        if depth > MAX_URDF_DEPTH:
            raise UrdfError(f"{path}: elements nested more than {MAX_URDF_DEPTH} deep (at "
                            f"<{element.tag}>); a URDF nests about 5 deep")
        stack.extend((child, depth + 1) for child in element)


def _numbers(path: Path, where: str, element: ET.Element, attribute: str, count: int,
             default: str | None = None) -> np.ndarray | None:
    """The ``count`` finite numbers of an attribute, or None when it is absent and has no
    ``default``; UrdfError naming the element and attribute otherwise."""
    text = element.get(attribute, default)
    if text is None:
        return None
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError:
        values = np.array([])
    if values.size != count or not np.all(np.isfinite(values)):
        raise UrdfError(f"{path}: {where} <{element.tag}> {attribute}={text!r}: expected "
                        f"{count} finite number{'s' if count > 1 else ''}")
    return values


def _check_values(path: Path, root: ET.Element, warn_inertia: bool = True
                  ) -> dict[str, str]:
    """Check the numbers of every link and joint: finite, physical inertias, ordered
    limits; warn about joints without an effort limit. Returns the mimic joints, each with
    the joint it follows."""
    mimics: dict[str, str] = {}
    odd: list[str] = []
    for link in root.iter("link"):
        where = f"link {link.get('name')!r}"
        for origin in link.iter("origin"):
            _numbers(path, where, origin, "xyz", 3, "0 0 0")
            _numbers(path, where, origin, "rpy", 3, "0 0 0")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        if mass is not None:
            m = _numbers(path, where, mass, "value", 1, "0")
            assert m is not None
            if m[0] < 0:
                raise UrdfError(f"{path}: {where} <mass> value={mass.get('value')!r}: "
                                "expected a mass >= 0 [kg]")
        inertia = inertial.find("inertia")
        if inertia is not None and not _check_inertia(path, where, inertia):
            odd.append(str(link.get("name")))
    unlimited = []
    for joint in root.iter("joint"):
        where = f"joint {joint.get('name')!r}"
        mimic = joint.find("mimic")
        if mimic is not None:
            mimics[str(joint.get("name"))] = str(mimic.get("joint"))
        for origin in joint.findall("origin"):
            _numbers(path, where, origin, "xyz", 3, "0 0 0")
            _numbers(path, where, origin, "rpy", 3, "0 0 0")
        axis = joint.find("axis")
        moving = joint.get("type") in ("revolute", "continuous", "prismatic")
        if axis is not None and moving:
            xyz = _numbers(path, where, axis, "xyz", 3, "1 0 0")
            if xyz is not None and not np.any(xyz):
                raise UrdfError(f"{path}: {where} <axis> xyz={axis.get('xyz')!r}: expected "
                                "a non-zero axis")
        dynamics = joint.find("dynamics")
        if dynamics is not None:
            for attribute in ("damping", "friction"):
                value = _numbers(path, where, dynamics, attribute, 1)
                if value is not None and value[0] < 0:
                    raise UrdfError(f"{path}: {where} <dynamics> {attribute}="
                                    f"{dynamics.get(attribute)!r}: expected a value >= 0")
        limit = joint.find("limit")
        if limit is None:
            if joint.get("type") in ("revolute", "prismatic"):
                raise UrdfError(f"{path}: {where} of type {joint.get('type')} has no <limit>; "
                                "URDF requires one (lower, upper, effort, velocity)")
            if moving:
                unlimited.append(str(joint.get("name")))
            continue
        values = {a: _numbers(path, where, limit, a, 1) for a in
                  ("lower", "upper", "effort", "velocity")}
        absent = [a for a in ("effort", "velocity") if values[a] is None]
        if moving and absent:
            raise UrdfError(f"{path}: {where} <limit> has no {' and no '.join(absent)} "
                            "attribute; URDF requires effort and velocity")
        for attribute in ("effort", "velocity"):
            value = values[attribute]
            if value is not None and value[0] < 0:
                raise UrdfError(f"{path}: {where} <limit> {attribute}="
                                f"{limit.get(attribute)!r}: expected a value >= 0")
        lower, upper = values["lower"], values["upper"]
        if (joint.get("type") != "continuous" and lower is not None and upper is not None
                and lower[0] > upper[0]):
            raise UrdfError(f"{path}: {where} <limit> lower={limit.get('lower')!r} is above "
                            f"upper={limit.get('upper')!r}")
        effort = values["effort"]
        if moving and (effort is None or effort[0] == 0):
            unlimited.append(str(joint.get("name")))
    if unlimited:
        warnings.warn(f"{path.name}: joint(s) {', '.join(unlimited)} have no effort limit "
                      "(effort=\"0\" or no <limit>): their torques are never clipped",
                      NoEffortLimitWarning, stacklevel=6)
    if odd and warn_inertia:
        warnings.warn(f"{path.name}: link(s) {', '.join(odd)} have an inertia no body can "
                      "have (a principal moment above the sum of the other two, or slightly "
                      "negative); loaded as given", NonPhysicalInertiaWarning, stacklevel=6)
    return mimics


def _check_inertia(path: Path, where: str, inertia: ET.Element) -> bool:
    """Refuse a rotational inertia with a clearly negative principal moment (below
    ``-INERTIA_TOLERANCE`` relative and absolute); returns False for one that is not physical
    only within that margin or that breaks the triangle inequality (one principal moment
    above the sum of the other two), which CAD exports often do and which keeps the mass
    matrix positive definite."""
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    v = [_numbers(path, where, inertia, n, 1, "0") for n in names]
    ixx, ixy, ixz, iyy, iyz, izz = (float(x[0]) for x in v if x is not None)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    principal = np.linalg.eigvalsh(tensor)
    tol = INERTIA_TOLERANCE * (1.0 + float(np.abs(principal).max()))
    if principal.min() < -tol:
        raise UrdfError(f"{path}: {where} <inertia> has a negative principal moment "
                        f"{principal.min():.6g} kg m^2: not a physical inertia")
    a, b, c = principal
    return bool(a >= -tol * 1e-6 and c <= a + b + tol * 1e-6)


def _check_structure(path: Path, root: ET.Element) -> None:
    """Check the URDF's structure with yourdfpy and the kinematic tree by hand."""
    import yourdfpy

    try:
        urdf = yourdfpy.URDF(robot=yourdfpy.URDF._parse_robot(root), build_scene_graph=False,
                             load_meshes=False, load_collision_meshes=False)
    except Exception as exc:  # yourdfpy raises bare KeyError/ValueError on bad fields
        detail = (f"a required attribute {exc.args[0]!r} is missing"
                  if isinstance(exc, KeyError) and exc.args else repr(exc))
        raise UrdfError(f"{path}: invalid URDF structure: {detail}") from exc
    except RecursionError as exc:  # pragma: no cover - depth is checked before
        raise UrdfError(f"{path}: elements nested too deep") from exc
    links = [link.name for link in urdf.robot.links]
    if not links:
        raise UrdfError(f"{path}: the robot has no <link>")
    if len(set(links)) != len(links):
        dup = sorted({n for n in links if links.count(n) > 1})
        raise UrdfError(f"{path}: duplicate link names: {', '.join(dup)}")
    children: dict[str, str] = {}
    for joint in urdf.robot.joints:
        if joint.type not in URDF_JOINT_TYPES:
            raise UrdfError(f"{path}: joint {joint.name!r} has unknown type {joint.type!r}; "
                            f"types are: {', '.join(URDF_JOINT_TYPES)}")
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in links:
                raise UrdfError(f"{path}: joint {joint.name!r} names {role} link {link!r}, "
                                "which does not exist")
        if joint.child in children:
            raise UrdfError(f"{path}: link {joint.child!r} is the child of two joints, "
                            f"{children[joint.child]!r} and {joint.name!r}")
        children[joint.child] = joint.name
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise UrdfError(f"{path}: expected one root link, found {len(roots)}"
                        + (f": {', '.join(roots)}" if roots else " (the joints form a cycle)"))
