"""Frames of a Pinocchio model looked up by name, a link's frame first.

A URDF may give a link and a joint the same name (Unitree's z1:
``gripperStator``); Pinocchio then holds a ``BODY`` frame and a ``JOINT`` frame
of that name, and ``model.getFrameId(name)`` refuses to choose. qpslide's names
are link names (capsules, end-effector frames), so the ``BODY`` frame is the one
meant, then any other frame of that name.
"""

from __future__ import annotations

import pinocchio as pin


def frame_id(model: pin.Model, name: str) -> int | None:
    """The index of the frame called ``name``, its body frame first.

    Args:
        model: The Pinocchio model.
        name: A frame (link, joint or operational frame) name.

    Returns:
        The index in ``model.frames``, or ``None`` when no frame has that name.
    """
    matches = [i for i, frame in enumerate(model.frames) if frame.name == name]
    if not matches:
        return None
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or matches)[0]


__all__ = ["frame_id"]
