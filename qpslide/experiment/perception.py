r"""What the person at the joystick perceives: visible surfaces, not the controller.

A person watching the arm sees the obstacles' surfaces and where the arm is
among them; it does not see the controller's detection band, the rows'
normals of eq. 8 (how a hand velocity moves a contact point at the elbow), the
joint-space rows, the joint limits, the singularities or the joint speed
limits. :func:`perceive` gives the escapes (:mod:`qpslide.experiment.operator`)
exactly the first, from the scene's geometry and the arm's pose, never from a
:class:`~qpslide.SlidingController`:

* for each visible obstacle or zone of the task's protected scene (the
  table, block, prism, wall, post) and each part of the arm (its link
  capsules: the *hand*, those within :data:`HAND_REACH` of the end-effector
  point, or the rest of the arm) nearer to it than :data:`PERCEPTION_RANGE`:
  the gap [m] and the surface's outward direction there, the unit vector from
  the surface's nearest point toward the arm part (base frame);
* only the nearest arm part of each kind (hand, arm) per obstacle: a person
  notices "the hand is at the block", "the forearm is on the post".

Each participant notices a surface only within its own ``notice`` distance
(:class:`~qpslide.experiment.operator.OperatorModel`), filtered by the
operator from the gaps. The pairs the task's ``ignore`` names (the fixed base
on the table) are not reported: a person knows the base stands there.

The person's view is taken as complete and exact: no occlusion from where it
stands and no misjudged depth along its line of sight. That is kinder than a
real view; what it knows is still only geometry anyone could see.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from typing import TYPE_CHECKING

import numpy as np

from qpslide.capsule import Capsule

if TYPE_CHECKING:  # at run time in perceive(): the command line's help stays light
    from qpslide.scene import Scene

#: Arm parts nearer than this to a surface are reported [m] (at least every
#: participant's ``notice``).
PERCEPTION_RANGE = 0.10
#: Link capsules whose axis passes within this of the end-effector point are
#: "the hand" [m].
HAND_REACH = 0.10


@dataclass(frozen=True)
class Percept:
    """What the operator sees of the visible protected surfaces near the arm.

    Attributes:
        normals: Unit directions away from each perceived surface, at the arm
            part nearest to it, shape (m, 3), base frame.
        at_hand: Shape (m,): True if that part is the hand.
        gaps: Shape (m,) [m]: the arm part's distance to the surface (negative
            inside it).
        names: The obstacles' names, m of them.
    """

    normals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    at_hand: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    gaps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    names: tuple[str, ...] = ()

    def within(self, notice: float) -> Percept:
        """The surfaces nearer than ``notice`` [m] (what this person notices)."""
        keep = self.gaps <= notice
        return Percept(
            self.normals[keep],
            self.at_hand[keep],
            self.gaps[keep],
            tuple(n for n, k in zip(self.names, keep, strict=True) if k),
        )


def perceive(
    capsules: Sequence[Capsule],
    ee_position: np.ndarray,
    scene: Scene,
    ignore: Sequence[tuple[str, str]] = (),
) -> Percept:
    """The visible surfaces near the arm (module docstring).

    Args:
        capsules: The arm's link capsules in the base frame (its pose).
        ee_position: The end-effector point, shape (3,) [m].
        scene: The task's protected scene: every obstacle and zone in it is
            visible.
        ignore: ``(link, other)`` name patterns not reported (``*`` matches any).
    """
    from qpslide.proximity import proximities  # coal: only once a trial runs

    ee = np.asarray(ee_position, dtype=float)
    hand = {c.name for c in capsules if _to_segment(ee, c) <= HAND_REACH}
    best: dict[tuple[str, bool], tuple[float, np.ndarray]] = {}
    for p in proximities(capsules, scene, PERCEPTION_RANGE):
        if any(fnmatchcase(p.link, a) and fnmatchcase(p.other, b) for a, b in ignore):
            continue
        key = (p.other, p.link in hand)
        if key not in best or p.distance < best[key][0]:
            best[key] = (p.distance, np.asarray(p.normal, dtype=float))
    if not best:
        return Percept()
    keys = list(best)
    return Percept(
        np.array([best[k][1] for k in keys]),
        np.array([k[1] for k in keys]),
        np.array([best[k][0] for k in keys]),
        tuple(k[0] for k in keys),
    )


def _to_segment(point: np.ndarray, capsule: Capsule) -> float:
    """Distance [m] from ``point`` to the capsule's axis segment."""
    a, b = np.asarray(capsule.p0), np.asarray(capsule.p1)
    ab = b - a
    t = float(np.clip((point - a) @ ab / max(ab @ ab, 1e-18), 0.0, 1.0))
    return float(np.linalg.norm(point - (a + t * ab)))
