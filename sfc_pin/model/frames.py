"""Frames by name where URDF parsers give one name to several frames (docs/models.md#frames)."""

from __future__ import annotations

import pinocchio as pin

__all__ = ["frame_id", "with_unique_frame_names"]


def frame_id(model: pin.Model, name: str) -> int:
    """The index of the frame named ``name`` in ``model``: the BODY frame among frames of
    that name, else the first of them; -1 when no frame has it (the caller names the error)."""
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or matches or [-1])[0]


def with_unique_frame_names(model: pin.Model) -> pin.Model:
    """A copy of ``model`` with unique frame names: a shared name stays with the frame
    :func:`frame_id` picks, the others become ``"NAME (TYPE)"``, all else kept."""
    out = pin.Model(model)
    for i, f in enumerate(model.frames):
        if frame_id(model, f.name) != i:
            frame = out.frames[i]
            frame.name = f"{f.name} ({f.type.name})"
            out.frames[i] = frame
    return out
