r"""What one tick decided, on the page: velocities, active limitations, text.

After a :class:`~qpslide.controller.ControllerStep`: the user's velocity
:math:`v_u` (blue) and the sliding velocity :math:`v_m` (green) as arrows at the
end-effector point, drawn as the displacement in
:data:`~qpslide.viewer.palette.ARROW_SECONDS`; for every active limitation (a
row tight at :math:`v_m`) its normal :math:`n` (unit, from the obstacle toward
the link) in red at the witness point on the link, and the row's normal
:math:`a = (J_P J^{-1})^T n` in dark red at the end-effector (a 3-joint arm's
position task only: a tick solved in joint space has rows
:math:`g^T \dot q \ge h`, with no end-effector normal); the minimum clearance
and the active labels as text, next to the hand and in the page's panel. World
frame (the robot's base frame, z up), [m].
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from qpslide.controller import ControllerStep
from qpslide.limitations.contact import contact_label
from qpslide.viewer.palette import (
    ARROW_SECONDS,
    NORMAL,
    NORMAL_LENGTH,
    ROW,
    SLIDING,
    USER,
)

if TYPE_CHECKING:
    import viser


def active_witnesses(
    step: ControllerStep | None,
) -> tuple[list[tuple[np.ndarray, np.ndarray, str]], set[str]]:
    """The witness of every active limitation, and the scene items they name.

    Returns:
        ``(witnesses, items)``: ``(point, normal, label)`` of each active
        record (world, (3,) each [m]; a capsule end's row ``"... (end 0)"``
        belongs to its record's witness), and the names of the obstacles, zone
        faces and clouds among them (self pairs excluded).
    """
    witnesses, items = [], set()
    if step is None:
        return witnesses, items
    labels = {label.split(" (end ")[0] for label in step.active}
    for p in step.proximities:
        label = contact_label(p.kind, p.link, p.other)
        if label in labels:
            witnesses.append((p.point, p.normal, label))
            if p.kind != "self":
                items.add(p.other)
    return witnesses, items


class TickNodes:
    """The arrows, normals and text of the last tick shown.

    Args:
        server: The page's viser server (the panel's status text is added to
            its GUI here).

    Attributes:
        arrows: ``"v_user"`` and ``"v_sliding"`` -> their arrow node.
        normals: ``"normals"`` (at the witnesses) and ``"rows"`` (at the hand)
            -> ``(colour, arrows node or None until there is one to draw)``.
        status: The panel's markdown (min clearance, speeds, active labels).
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        scene = server.scene
        none = np.zeros((1, 2, 3))
        none[0, 1, 2] = 1e-3
        self.arrows = {
            name: scene.add_arrows(
                f"/tick/{name}",
                none,
                colors=colour,
                shaft_radius=0.009,
                head_radius=0.022,
                head_length=0.045,
                visible=False,
            )
            for name, colour in (("v_user", USER), ("v_sliding", SLIDING))
        }
        self.normals = {"normals": (NORMAL, None), "rows": (ROW, None)}
        self._label = scene.add_label(
            "/tick/text", "", position=(0.0, 0.0, 0.0), anchor="bottom-left"
        )
        self.status = server.gui.add_markdown("")

    def show(
        self,
        step: ControllerStep | None,
        hand: np.ndarray,
        witnesses: list[tuple[np.ndarray, np.ndarray, str]],
    ) -> None:
        """Draw ``step`` (``None``: hide it) with the hand at ``hand`` [m].

        ``witnesses`` are :func:`active_witnesses` ``(step)[0]``.
        """
        # the linear parts (a pose task's twists: their first 3 components)
        self._set_arrow("v_user", hand, None if step is None else step.v_user[:3])
        self._set_arrow("v_sliding", hand, None if step is None else step.velocity[:3])
        normals = [(w, w + NORMAL_LENGTH * n) for w, n, _ in witnesses]
        rows = []
        if step is not None and not step.joint_space:  # rows over v, not q̇
            problem = step.problem
            for label in step.active:
                a = problem.unit_normals[problem.labels.index(label)]
                rows.append((hand, hand + NORMAL_LENGTH * a))
        self._set_segments("normals", normals)
        self._set_segments("rows", rows)
        self._label.position = hand + np.array([0.0, 0.0, 0.12])
        self._label.text = _short_status(step)
        self.status.content = _status(step)

    def _set_arrow(self, name: str, hand: np.ndarray, v: np.ndarray | None) -> None:
        handle = self.arrows[name]
        if v is None or float(np.linalg.norm(v)) < 1e-6:
            handle.visible = False
            return
        handle.points = np.array([[hand, hand + ARROW_SECONDS * np.asarray(v)]])
        handle.visible = True

    def _set_segments(self, name: str, segments: list) -> None:
        colour, handle = self.normals[name]
        if not segments:
            if handle is not None:
                handle.visible = False
            return
        points = np.array(segments, dtype=float).reshape(-1, 2, 3)
        if handle is None or len(handle.points) != len(points):
            if handle is not None:
                handle.remove()
            handle = self.server.scene.add_arrows(
                f"/tick/{name}",
                points,
                colors=colour,
                shaft_radius=0.006,
                head_radius=0.015,
                head_length=0.03,
            )
            self.normals[name] = (colour, handle)
        else:
            handle.points = points
            handle.visible = True


def _short_status(step: ControllerStep | None) -> str:
    """The text next to the hand: min clearance and active labels, if any."""
    if step is None:
        return ""
    status = [] if step.status == "ok" else [step.status]
    if math.isinf(step.min_clearance):
        return "\n".join(status)
    return "\n".join([f"{1000.0 * step.min_clearance:.1f} mm", *status, *step.active])


def _status(step: ControllerStep | None) -> str:
    """The text shown: min clearance, speeds and active labels (markdown)."""
    if step is None:
        return ""
    clearance = (
        "none within detection distance"
        if math.isinf(step.min_clearance)
        else f"{1000.0 * step.min_clearance:.1f} mm"
    )
    lines = [
        f"**min clearance** {clearance}",
        f"**|v_u|** {np.linalg.norm(step.v_user):.3f} m/s, "
        f"**|v_m|** {np.linalg.norm(step.velocity):.3f} m/s",
        "**active** " + (", ".join(step.active) if step.active else "none"),
    ]
    if step.status != "ok":
        lines.append(f"**{step.status}** {step.reason}")
    return "  \n".join(lines)
