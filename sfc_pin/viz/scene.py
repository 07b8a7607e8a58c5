"""A motion's meshcat scene, live or for the replay page, in [s], [m], [kg] (docs/viewer.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.model.robot import Robot
from sfc_pin.viz.framing import FLOOR_ROOT, aim_camera, bounds, draw_floor
from sfc_pin.viz.hud import HUD_ROOT, LiveHud, caption_text, legend_entries
from sfc_pin.viz.meshcat_kit import Recorder, kit, phong
from sfc_pin.viz.parts import (
    GHOST_OUTLINE,
    Part,
    ghost_meshes,
    placements,
    robot_meshes,
    scaled,
    visual_model,
    visual_parts,
)
from sfc_pin.viz.paths import PATHS_ROOT, draw_paths, tip_positions

__all__ = ["GHOST_ROOT", "PAYLOAD_RGB", "PAYLOAD_ROOT", "REPLAY_ROOT", "ROBOT_ROOT", "LiveScene",
           "PayloadBody", "caption_text", "draw_payload", "replay_commands"]

# scene nodes, under ``/meshcat``
ROBOT_ROOT = "robot"  #: the robot in the live view
GHOST_ROOT = "ghost"  #: the ghost showing the desired configuration (live)
REPLAY_ROOT = "robots"  #: the replay page's one object holding both robots
PAYLOAD_ROOT = "payload"  #: the replay's payload body
PAYLOAD_RGB = (0.96, 0.62, 0.04)  #: colour of the payload's body (amber), drawn while held
_BOX_SAMPLES = 60  # configurations sampled to bound the motion
_PAYLOAD_MARKER = 0.02  # radius of a point payload's marker [fraction of the motion's size]


@dataclass(frozen=True)
class PayloadBody:
    """A payload as a replay draws it: a sphere about ``com`` [m] (in ``frame``) of ``radius``
    [m] (0: a marker), shown at the samples where ``mass`` [kg, one per sample] is positive."""

    frame: str
    com: tuple[float, float, float]
    radius: float
    mass: np.ndarray


def _draw_statics(vis: Any, robot: Robot, t: np.ndarray, q: np.ndarray, q_ghost: np.ndarray | None,
                  frame: str | None) -> tuple[str, list[Part], list[Part], float]:
    """Draw a motion's camera, floor and paths in ``vis``; its frame, parts, ghosts, size [m]."""
    frame = robot.tip_frame if frame is None else frame
    parts = visual_parts(robot)
    picks = np.unique(np.linspace(0, t.size - 1, min(t.size, _BOX_SAMPLES)).astype(int))
    boxes = [q[i] for i in picks] + ([] if q_ghost is None else [q_ghost[i] for i in picks])
    lo, hi, front = bounds(robot, boxes)
    actual = tip_positions(robot, q, frame)
    desired = None if q_ghost is None else tip_positions(robot, q_ghost, frame)
    points = np.vstack([lo, hi, actual, *([] if desired is None else [desired])])
    lo, hi = points.min(axis=0), points.max(axis=0)
    size = float(np.linalg.norm(hi - lo))
    aim_camera(vis, lo, hi, front)
    draw_floor(vis, lo, hi)
    draw_paths(vis, actual, desired, size)
    ghosts = [p for p in parts if p.moving] if q_ghost is not None else []
    return frame, parts, ghosts, size


def replay_commands(robot: Robot, t: np.ndarray, q: np.ndarray, q_ghost: np.ndarray | None,
                    frames: np.ndarray, fps: float, frame: str | None = None,
                    payload: PayloadBody | None = None) -> list[dict[str, Any]]:
    """The replay page's meshcat commands (lowered), a keyframe per ``frames`` at ``fps`` [1/s]."""
    mc = kit()
    recorder = Recorder()
    vis = mc.Visualizer(window=recorder)
    _, parts, ghosts, size = _draw_statics(vis, robot, t, q, q_ghost, frame)
    margin = GHOST_OUTLINE * size
    times = np.arange(len(frames), dtype=float)
    if len(frames) > 1:
        times[-1] = max((t[int(frames[-1])] - t[int(frames[0])]) * fps, times[-2])
    data = (robot.model.createData(), visual_model(robot).createData())
    anim = mc.animation.Animation(default_framerate=fps)
    clip = anim.at_frame(vis[REPLAY_ROOT], 0).get_clip()
    groups = []
    for prefix, configurations, shown in (("r", q, parts), ("g", q_ghost, ghosts)):
        if configurations is None or not shown:
            continue
        poses = np.array([placements(robot, shown, configurations[int(i)], data) for i in frames])
        for k, part in enumerate(shown):
            name = f"{prefix}{part.index}"
            meshes = robot_meshes(part) if prefix == "r" else ghost_meshes(part, margin)
            groups.append(mc.Group(meshes, name=name, matrix=scaled(poses[0, k], part)))
            for prop, kind, js in (("position", "vector3", mc.animation.js_position),
                                   ("quaternion", "quaternion", mc.animation.js_quaternion)):
                clip.tracks[f"{name}.{prop}"] = mc.ChildTrack(
                    f"{name}.{prop}", kind, [float(x) for x in times],
                    [[float(x) for x in js(m)] for m in poses[:, k]])
    vis[REPLAY_ROOT].set_object(mc.Group(groups, name=REPLAY_ROOT))
    if payload is not None:
        draw_payload(vis, anim, robot, q, frames, times, payload, size)
    vis.set_animation(anim, play=True, repetitions=1)
    return recorder.commands


def draw_payload(vis: Any, anim: Any, robot: Robot, q: np.ndarray, frames: np.ndarray,
                 times: np.ndarray, body: PayloadBody, size: float) -> None:
    """The payload's sphere, moved and shown while held by ``anim`` at ``times`` [frames]."""
    model, data = robot.model, robot.model.createData()
    fid = robot.frame_id(body.frame, moving=True, what="payload frame", field="payload_frame")
    held = np.asarray(body.mass, dtype=float)[np.asarray(frames, dtype=int)] > 0.0
    node = vis[PAYLOAD_ROOT]
    radius = body.radius if body.radius > 0.0 else _PAYLOAD_MARKER * size
    node.set_object(kit().mg.Sphere(float(radius)), phong(PAYLOAD_RGB, False))
    for k, (i, time) in enumerate(zip(frames, times, strict=True)):
        pin.framesForwardKinematics(model, data, q[int(i)])
        centre = data.oMf[fid].act(np.asarray(body.com, dtype=float))
        if k == 0:
            node["<object>"].set_property("position", [float(c) for c in centre])
            node["<object>"].set_property("visible", bool(held[0]))
        at = anim.at_frame(vis, float(time))[PAYLOAD_ROOT]
        at.set_transform(kit().tf.translation_matrix(centre))
        at.set_property("visible", "boolean", bool(held[k]))


class LiveScene:
    """A motion's scene in a live view, replacing the previous (docs/viewer.md#the-live-view)."""

    def __init__(self, vis: Any, robot: Robot, t: np.ndarray, q: np.ndarray,
                 q_ghost: np.ndarray | None, frame: str | None = None,
                 caption: str | None = None) -> None:
        self.vis, self.robot = vis, robot
        self.t, self.q, self.q_ghost = t, q, q_ghost
        for name in (ROBOT_ROOT, GHOST_ROOT, REPLAY_ROOT, PATHS_ROOT, FLOOR_ROOT, PAYLOAD_ROOT,
                     HUD_ROOT):
            vis[name].delete()
        frame, self.parts, self.ghosts, size = _draw_statics(vis, robot, t, q, q_ghost, frame)
        self._data = (robot.model.createData(), visual_model(robot).createData())
        self.robot_nodes = [vis[f"{ROBOT_ROOT}/visuals/{p.name}"] for p in self.parts]
        self.ghost_nodes = [vis[f"{GHOST_ROOT}/visuals/{p.name}"] for p in self.ghosts]
        for node, part in zip(self.robot_nodes, self.parts, strict=True):
            node.set_object(kit().Group(robot_meshes(part)))
        for node, part in zip(self.ghost_nodes, self.ghosts, strict=True):
            node.set_object(kit().Group(ghost_meshes(part, GHOST_OUTLINE * size)))
        title = caption if caption is not None else caption_text(robot.name)
        self.hud = LiveHud(vis, title, legend_entries(frame, q_ghost is not None))
        self.display(0)

    def display(self, i: int) -> None:
        """Place the robot (and the ghost) at sample ``i`` and show its time."""
        for nodes, parts, q in ((self.robot_nodes, self.parts, self.q),
                                (self.ghost_nodes, self.ghosts, self.q_ghost)):
            if q is not None and parts:
                for node, part, matrix in zip(nodes, parts,
                                              placements(self.robot, parts, q[i], self._data),
                                              strict=True):
                    node.set_transform(scaled(matrix, part))
        self.hud.show_time(float(self.t[i]))
