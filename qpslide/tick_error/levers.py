r"""The second-order bound of a tick: each capsule's levers and its acceleration.

The rows of a tick are first-order: with constant joint rates :math:`\dot q`
they are exact along the tangent of each point's path. A point :math:`x` of a
capsule :math:`c` leaves that tangent, in a tick :math:`\Delta t`, by at most
:math:`e_c = \tfrac12 A_c \Delta t^2` with (serial chain, revolute joints:
:math:`\partial^2 x / \partial q_j \partial q_k = z_j \times (z_k \times
(x - o_k))` for :math:`j` before :math:`k`, of norm at most the lever of the
joint nearer the point)

.. math::  A_c = \sum_{j,k} |\dot q_j|\,|\dot q_k| \min(L_{j,c}, L_{k,c})
           \qquad [\mathrm{m/s^2}],

:math:`L_{k,c}` a bound on the distance of any point of :math:`c` from joint
:math:`k`'s origin in every configuration: the capsule's reach from its own
joint plus the lengths of the links between (:func:`chain_levers`), so the
wrist joints have short levers. :math:`A_c` also bounds how fast the speed of a
point of :math:`c` changes during the tick (:func:`acceleration`).

A self pair :math:`(a, b)`: its rows watch :math:`a`'s points in :math:`b`'s
frame, which only the joints on the path between the two links move (up
:math:`a`'s chain to their common parent, down :math:`b`'s side); the same sum
over those joints, with levers measured along the path (:func:`path_levers`),
bounds that error.

A robot with a prismatic joint has no levers here (:func:`chain_levers` returns
``None``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from qpslide.capsule import Capsule
from qpslide.robot import Robot

#: ((dof, lever) sorted by lever, largest first) of one capsule or pair.
Levers = tuple[tuple[int, float], ...]


def chain_levers(
    robot: Robot,
) -> tuple[list[dict[int, float]], list[float], list[int]] | None:
    r"""For each capsule, :math:`L_{k,c}` [m] of every joint that moves it.

    :math:`L_{k,c}` bounds :math:`\|x - o_k\|` for every point :math:`x` of the
    capsule in every configuration: its reach :math:`\max(\|p_0\|, \|p_1\|)
    + r` from its own joint's origin, plus :math:`\|o_i - o_{\mathrm{parent}
    (i)}\|` for each joint :math:`i` between (constant on a revolute chain).

    Returns:
        ``(levers, reaches, joints)``: per capsule (``robot.capsules``' order)
        a map dof → :math:`L_{k,c}`, its reach from its own joint [m] and the
        Pinocchio joint carrying it; ``None`` for a robot with a prismatic
        joint (module docstring).
    """
    model = robot.model
    if any(not jm.shortname().startswith("JointModelR") for jm in model.joints[1:]):
        return None
    joints = [robot._layout.link_joints[c.name] for c in robot.capsules]
    out, reaches = [], []
    for capsule, joint in zip(robot.capsules, joints, strict=True):
        reach = max(_length(capsule.p0), _length(capsule.p1)) + float(capsule.radius)
        levers, chain, length = {}, joint, reach
        while chain > 0:
            levers[model.joints[chain].idx_v] = length
            length += _link(robot, chain)
            chain = model.parents[chain]
        out.append(levers)
        reaches.append(reach)
    return out, reaches, joints


def path_levers(
    robot: Robot,
    capsule: Capsule,
    levers: dict[int, float],
    reach: float,
    a: int,
    b: int,
) -> Levers:
    r"""Levers of the points of a capsule on joint ``a`` seen from joint ``b``'s link.

    The joints on the path between the two links move one relative to the
    other: ``a``'s chain up to their common parent :math:`c` (``levers``),
    then ``b``'s side down from :math:`c`, each lever a bound on the distance
    from the point to that joint's origin along the path.
    """
    model = robot.model
    up_a = list(model.supports[a])[1:]  # the joints root .. a
    up_b = list(model.supports[b])[1:]
    common = 0
    for x, y in zip(up_a, up_b, strict=False):
        if x != y:
            break
        common = x
    shared = set(up_a) & set(up_b)
    out = {model.joints[j].idx_v: levers[model.joints[j].idx_v] for j in up_a}
    out = {k: v for k, v in out.items() if k not in _dofs(robot, shared)}
    if common == a or a == 0:
        length = reach  # |x - o_c| with c the capsule's own joint (or the base)
    elif common:
        length = levers[model.joints[common].idx_v]
    else:  # the root: through the first joint of a's chain
        length = levers[model.joints[up_a[0]].idx_v] + _link(robot, up_a[0])
    first = True
    for j in up_b:
        if j in shared:
            continue
        if first and (common == a or a == 0):
            # o_j is fixed in the capsule's own frame: its distance is exact
            t = model.jointPlacements[j].translation.tolist()
            length = max(
                _length([x - y for x, y in zip(e, t, strict=True)])
                for e in (capsule.p0.tolist(), capsule.p1.tolist())
            ) + float(capsule.radius)
        else:
            length += _link(robot, j)
        first = False
        out[model.joints[j].idx_v] = length
    return sorted_levers(out)


def _dofs(robot: Robot, joints: set[int]) -> set[int]:
    return {robot.model.joints[j].idx_v for j in joints}


def _length(point: Sequence[float]) -> float:
    return math.sqrt(sum(float(x) ** 2 for x in point))


def _link(robot: Robot, joint: int) -> float:
    """``|o_joint - o_parent|`` [m], constant on a revolute chain."""
    return _length(robot.model.jointPlacements[joint].translation.tolist())


def sorted_levers(levers: dict[int, float]) -> Levers:
    """``(dof, lever)`` pairs, largest lever first."""
    return tuple(sorted(levers.items(), key=lambda item: -item[1]))


def acceleration(qdot: Sequence[float], levers: Levers) -> float:
    r""":math:`A = \sum_{j,k} |\dot q_j| |\dot q_k| \min(L_j, L_k)` [m/s²].

    One pass over the joints sorted by lever, largest first: at joint
    :math:`k` every joint seen before has a lever at least :math:`L_k`.

    Args:
        qdot: nv joint rates [rad/s].
        levers: ``(dof, L)`` pairs, largest lever first.
    """
    total = before = 0.0
    for k, lever in levers:
        x = abs(qdot[k])
        total += x * lever * (x + 2.0 * before)
        before += x
    return total


__all__ = ["Levers", "acceleration", "chain_levers", "path_levers", "sorted_levers"]
