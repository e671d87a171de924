r"""The safe answer of a tick: what leaves the controller when no route certifies one.

A tick's rows over joint velocities are :math:`g_i^T \dot q \ge h_i` (shape
(m, nv) and (m,), ``ControllerStep.joint_rows``). A row with :math:`h_i \le 0`
is a limitation that may not be approached faster than it allows; a row with
:math:`h_i > 0` is a *violated* limitation (a capsule inside its safety
distance, a joint past its limit) asking to be left. The safe rule every
velocity leaving the controller obeys, whatever a solver reported, is

.. math::  g_i^T \dot q \;\ge\; \min(h_i, 0) \quad \text{for every row } i:

nothing that holds is broken, and nothing violated goes deeper. The zero joint
velocity always obeys it (:math:`g_i^T 0 = 0 \ge \min(h_i, 0)`), so it is the
answer of last resort (``step.status == "stopped"``). A least-violation answer
may not: relaxing two contradicting recoveries can push one of them the wrong
way (a joint at its limit pushed past it by a singular-value recovery), which
:func:`deeper` detects on the certified answer.

When a tick is inside a margin (some :math:`h_i > 0`), the safe answer tries a
bounded recovery before holding still. The controller first solves the user's
command on the rows with the violated offsets shrunk (``RECOVERY_SHARES`` of
:mod:`qpslide.controller`: slower recoveries that may agree where the full
ones contradict each other); then come the plain pushes of
:func:`recoveries`: for the violated
rows :math:`P` together, then for each alone (the most violated first), the
least-norm joint velocity meeting each row's own recovery,

.. math::  \dot q_r = \sum_{i \in P} \frac{h_i}{\|g_i\|^2}\, g_i ,

accepted only if it obeys the safe rule on every row and reduces at least one
violation (:math:`g_i^T \dot q_r > 0` for some :math:`i \in P`). The caller
scales it into the tick's post-solve bounds (:mod:`qpslide.tick_bounds`): a
factor :math:`\alpha \in (0, 1]` keeps the rule (:math:`\alpha\, g_i^T \dot q
\ge \alpha \min(h_i, 0) \ge \min(h_i, 0)`), and it is checked once more after.

Joint limits are held exactly, after everything else (:func:`limit_scale`): a
joint angle is linear in its rate over a tick, so one factor on the whole tick
keeps every joint within :data:`LIMIT_SLACK` of its limits, or no further out
than it started, whatever rounding the solver's tolerance allowed.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np

from qpslide.sliding import FEAS_RTOL

#: Rounding allowed on the safe rule of a constructed answer, relative to
#: :math:`\|g_i\| \|\dot q\|` (a joint limit's row moves the joint by less
#: than 1e-12 of its rate times the tick: 1e-14 rad at 1 rad/s and 100 Hz).
SAFE_RTOL = 1e-12
#: The controller's own gate (:func:`breach`): a backstop against a solver's
#: gross failure, not its precision contract (``FEAS_RTOL`` of the solver's
#: scale, checked by the solver). Relative to the joints' physical speed: on a
#: contact row (:math:`\|g\| \le` the reach, ~1 m) at 100 Hz it lets a point
#: move at most ~1e-7 m toward an obstacle in a tick, far inside the documented
#: gap (``max_tick_error``, 0.5 mm), while a rounding of a singular-value row
#: at an exact singularity (~1e-9 rad/s) does not stop the arm.
BREACH_RTOL = 1e-6
#: How far past a limit [rad or m] a joint inside its limits may go in a tick
#: (:func:`limit_scale`): rounding, far below ``JOINT_LIMIT_TOLERANCE`` (1e-6).
LIMIT_SLACK = 1e-9


def _tolerances(normals: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """``SAFE_RTOL * ||g_i|| * ||q̇||``, shape (m,)."""
    return SAFE_RTOL * np.linalg.norm(normals, axis=1) * float(np.linalg.norm(qdot))


def deeper(
    normals: np.ndarray, offsets: np.ndarray, qdot: np.ndarray, scale: float = 0.0
) -> int:
    r"""The first violated row (:math:`h_i > 0`) that ``qdot`` makes worse, or -1.

    "Worse" is :math:`g_i^T \dot q < 0` beyond the solver's own rounding
    (``FEAS_RTOL`` of :math:`\|g_i\| \max(\|\dot q\|, s)`): the limitation's
    clearance shrinks further. Rows with :math:`h_i \le 0` are the solver's
    gate's business (it certified them); this is the part of the safe rule a
    least-violation relaxation can break.

    Args:
        normals: :math:`g_i`, shape (m, nv).
        offsets: :math:`h_i`, shape (m,).
        qdot: :math:`\dot q`, shape (nv,) [rad/s].
        scale: :math:`s`, the solver's velocity scale [rad/s] (0 if unknown).
    """
    violated = np.flatnonzero(offsets > 0.0)
    if not violated.size:
        return -1
    rows = normals[violated]
    size = max(float(np.linalg.norm(qdot)), scale)
    tolerance = FEAS_RTOL * size * np.linalg.norm(rows, axis=1)
    worse = np.flatnonzero(~(rows @ qdot >= -tolerance))
    return int(violated[worse[0]]) if worse.size else -1


def breach(
    normals: np.ndarray,
    offsets: np.ndarray,
    qdot: np.ndarray,
    speed: float,
    norms: np.ndarray | None = None,
) -> int:
    r"""The first row ``qdot`` breaks the safe rule on, to a fixed tolerance, or -1.

    The controller's own gate, whatever the solver reported: every row,
    :math:`g_i^T \dot q \ge \min(h_i, 0) - \mathtt{BREACH\_RTOL}\, \|g_i\|
    \max(\|\dot q\|, w)`, with :math:`w` a physical joint speed (the norm of
    the joints' speed limits [rad/s]), not the solver's scale :math:`s`: at an
    exact singularity :math:`s` grows as :math:`1/\sigma_{min}` (the least-norm
    joint velocity of the command), and a tolerance relative to it would let
    a row be broken at any speed.

    Args:
        normals: :math:`g_i`, shape (m, nv).
        offsets: :math:`h_i`, shape (m,).
        qdot: :math:`\dot q`, shape (nv,) [rad/s].
        speed: :math:`w` [rad/s] > 0.
        norms: :math:`\|g_i\|`, shape (m,), when the caller has them (a
            :class:`~qpslide.halfspaces.HalfSpaces` keeps them); ``None``:
            computed here.
    """
    if not offsets.size:
        return -1
    rates, floor = normals @ qdot, np.minimum(offsets, 0.0)
    if (rates >= floor).all():  # (the common tick: no tolerance needed; NaN fails)
        return -1
    if norms is None:
        norms = np.linalg.norm(normals, axis=1)
    size = max(float(np.linalg.norm(qdot)), speed)
    bad = np.flatnonzero(~(rates >= floor - BREACH_RTOL * size * norms))  # (NaN too)
    return int(bad[0]) if bad.size else -1


def joint_bounds(
    lower: Sequence[float], upper: Sequence[float]
) -> tuple[tuple[int, float, float], ...]:
    """``(k, l_k - LIMIT_SLACK, u_k + LIMIT_SLACK)`` of each bounded joint.

    The ``limits`` of :func:`limit_scale`, built once per robot.
    """
    return tuple(
        (k, lo - LIMIT_SLACK, hi + LIMIT_SLACK)
        for k, (lo, hi) in enumerate(zip(lower, upper, strict=True))
        if math.isfinite(lo) or math.isfinite(hi)
    )


def beyond_held(
    angles: Sequence[float],
    rates: Sequence[float],
    dt: float,
    limits: Sequence[tuple[int, float, float]],
) -> list[int]:
    r"""The joints already beyond a limit whose rate moves them out by rounding.

    A joint ``check_configuration`` accepted past its limit (by up to
    ``JOINT_LIMIT_TOLERANCE``) is not pushed back (its row asks
    :math:`\dot q_k \ge 0` inward): a solver's rounding may still move it
    outward by a hair, :math:`|\dot q_k| \Delta t \le` ``LIMIT_SLACK``, and
    :func:`limit_scale` would then stop the whole arm (:math:`\alpha = 0`).
    Such a rate is set to 0 instead (the joint stays where it is).

    Returns:
        The indices of those joints (their rates are to be zeroed).
    """
    out = []
    for k, low, high in limits:
        theta, move = angles[k], rates[k] * dt
        if abs(move) <= LIMIT_SLACK and (
            (theta < low and move < 0.0) or (theta > high and move > 0.0)
        ):
            out.append(k)
    return out


def limit_scale(
    angles: Sequence[float],
    rates: Sequence[float],
    dt: float,
    limits: Sequence[tuple[int, float, float]],
) -> tuple[float, int]:
    r"""``(alpha, k)``: the largest :math:`\alpha \le 1` keeping the joints in.

    A joint angle is linear in its rate over a tick, :math:`\theta_k + \alpha
    \dot q_k \Delta t`, so this holds exactly (to the last bit of the sum): it
    stays at or above :math:`\min(\theta_k, l_k - \epsilon)` and at or below
    :math:`\max(\theta_k, u_k + \epsilon)`, :math:`\epsilon` =
    ``LIMIT_SLACK``. A joint inside its limits never leaves them by more than
    :math:`\epsilon`; one already beyond (``check_configuration`` accepts
    ``JOINT_LIMIT_TOLERANCE``) never goes further. The joint-limit rows
    already ask this; it is the gate that holds whatever the solver's
    tolerance at a large velocity scale let through.

    Args:
        angles: :math:`\theta`, nv floats [rad or m].
        rates: :math:`\dot q`, nv floats [rad/s or m/s].
        dt: The tick [s].
        limits: :func:`joint_bounds` of the robot's limits.

    Returns:
        :math:`\alpha \in [0, 1]` and the joint that bound it (-1 if none).
    """
    alpha, joint = 1.0, -1
    for k, low, high in limits:
        theta, move = angles[k], rates[k] * dt
        after = theta + alpha * move
        if after < low and after < theta:  # moving down, past the floor
            alpha, joint = max(0.0, theta - low) / -move, k
        elif after > high and after > theta:  # moving up, past the ceiling
            alpha, joint = max(0.0, high - theta) / move, k
    return alpha, joint


def broken(normals: np.ndarray, offsets: np.ndarray, qdot: np.ndarray) -> int:
    r"""The first row ``qdot`` breaks the safe rule on, or -1 (module docstring).

    Args:
        normals: :math:`g_i`, shape (m, nv).
        offsets: :math:`h_i`, shape (m,).
        qdot: :math:`\dot q`, shape (nv,) [rad/s].
    """
    if not offsets.size:
        return -1
    floor = np.minimum(offsets, 0.0) - _tolerances(normals, qdot)
    bad = np.flatnonzero(~(normals @ qdot >= floor))  # (NaN too)
    return int(bad[0]) if bad.size else -1


def recoveries(normals: np.ndarray, offsets: np.ndarray) -> Iterator[np.ndarray]:
    r"""Candidate recoveries :math:`\dot q_r`, shape (nv,), best first.

    The violated rows together, then each alone by decreasing
    :math:`h_i / \|g_i\|` (module docstring). Only candidates that obey the
    safe rule on every row and reduce a violation are yielded. Rows whose
    normal is zero cannot be reduced by any joint velocity and are skipped.
    """
    lengths = np.einsum("ij,ij->i", normals, normals)
    violated = np.flatnonzero((offsets > 0.0) & (lengths > 0.0))
    if not violated.size:
        return
    pushes = normals[violated] * (offsets[violated] / lengths[violated])[:, None]
    order = np.argsort(-offsets[violated] / np.sqrt(lengths[violated]), kind="stable")
    candidates = [pushes.sum(axis=0)] if violated.size > 1 else []
    candidates.extend(pushes[k] for k in order)
    for qdot in candidates:
        if not np.isfinite(qdot).all():
            continue
        reduces = normals[violated] @ qdot > _tolerances(normals[violated], qdot)
        if reduces.any() and broken(normals, offsets, qdot) < 0:
            yield qdot


__all__ = [
    "BREACH_RTOL",
    "LIMIT_SLACK",
    "SAFE_RTOL",
    "beyond_held",
    "breach",
    "broken",
    "deeper",
    "joint_bounds",
    "limit_scale",
    "recoveries",
]
