"""A robot's URDF with other link inertias and joint friction: what identification writes."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import RobotError, SettingsError
from sfc_pin.identify.regressor import layout_of
from sfc_pin.model.robot import Robot

__all__ = ["urdf_with_parameters", "write_urdf"]

MOVING = ("revolute", "continuous", "prismatic")  #: Joint types that move.


def _number(x: float) -> str:
    return repr(float(x))


def _set_inertial(link: ET.Element, dynamic: np.ndarray) -> None:
    inertia = pin.Inertia.FromDynamicParameters(dynamic)
    for old in link.findall("inertial"):
        link.remove(old)
    inertial = ET.Element("inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(map(_number, inertia.lever)), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_number(inertia.mass))
    i = np.asarray(inertia.inertia)
    ET.SubElement(inertial, "inertia", {f"i{'xyz'[m]}{'xyz'[n]}": _number(i[m, n])
                                        for m in range(3) for n in range(m, 3)})
    inertial.tail = link.text
    link.insert(0, inertial)


def _fixed_descendants(link: str, children: dict[str, list[tuple[ET.Element, str]]],
                       moving: set[str]) -> list[str]:
    """Links attached to ``link`` through joints that do not move (recursively)."""
    out = []
    for joint, child in children.get(link, []):
        if joint.get("name") not in moving:
            out += [child, *_fixed_descendants(child, children, moving)]
    return out


def _absolute_mesh(filename: str, folder: Path) -> str:
    """``filename`` (relative, ``package://``, ``file://``) absolute if found from ``folder`` up."""
    if filename.startswith("file://"):
        return filename
    rest = filename.removeprefix("package://")
    tail = rest.split("/", 1)[-1]
    candidates = ([folder / filename] if rest == filename else
                  [path for up in (folder, *folder.parents) for path in (up / rest, up / tail)])
    return next((str(path.resolve()) for path in candidates if path.is_file()), filename)


def urdf_with_parameters(robot: Robot, parameters: npt.ArrayLike) -> str:
    """``robot.source``'s text with the full ``parameters`` as inertias and ``<dynamics damping=
    friction=>`` [N m s/rad], [N m] (docs/identify.md#the-steps-sfc_pinidentify); RobotError for
    an unreadable URDF or a missing joint, SettingsError for bad ``parameters``."""
    layout = layout_of(robot)
    p = np.asarray(parameters, dtype=float)
    if p.shape != (layout.size,) or not np.all(np.isfinite(p)):
        raise SettingsError(f"parameters: expected {layout.size} finite values, got shape "
                            f"{p.shape}", field="parameters")
    viscous, coulomb = p[layout.viscous], p[layout.coulomb]
    if np.any(viscous < 0) or np.any(coulomb < 0):
        raise SettingsError("parameters: friction must be >= 0", field="parameters")
    source = Path(robot.source)
    try:
        tree = ET.parse(source)
    except (OSError, ET.ParseError) as exc:
        raise RobotError(f"{source}: cannot read the robot's URDF: {exc}") from exc
    root = tree.getroot()
    links = {link.get("name"): link for link in root.findall("link")}
    joints = {joint.get("name"): joint for joint in root.findall("joint")}
    children: dict[str, list[tuple[ET.Element, str]]] = {}
    for joint in joints.values():
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            children.setdefault(str(parent.get("link")), []).append((joint, str(child.get("link"))))
    moving = set(robot.joint_names)
    for name, joint in joints.items():
        if joint.get("type") in MOVING and name not in moving:
            joint.set("type", "fixed")  # a locked joint, at zero
            for element in joint.findall("mimic"):
                joint.remove(element)
    for i, name in enumerate(robot.joint_names):
        found = joints.get(name)
        child = None if found is None else found.find("child")
        if found is None or child is None or child.get("link") not in links:
            raise RobotError(f"{source}: no joint {name!r} with a child link",
                             field="robot", value=name)
        joint, link = found, str(child.get("link"))
        _set_inertial(links[link], p[10 * i:10 * i + 10])
        for fixed in _fixed_descendants(link, children, moving):
            for old in links[fixed].findall("inertial"):
                links[fixed].remove(old)
        for old in joint.findall("dynamics"):
            joint.remove(old)
        ET.SubElement(joint, "dynamics", damping=_number(viscous[i]), friction=_number(coulomb[i]))
    for mesh in root.iter("mesh"):
        if mesh.get("filename"):
            mesh.set("filename", _absolute_mesh(str(mesh.get("filename")), source.parent))
    return ET.tostring(root, encoding="unicode") + "\n"


def write_urdf(robot: Robot, parameters: npt.ArrayLike, path: str | os.PathLike[str]) -> None:
    """Write :func:`urdf_with_parameters` to ``path`` (not atomic: an OutputSet's staged path)."""
    Path(path).write_text(urdf_with_parameters(robot, parameters), encoding="utf-8")
