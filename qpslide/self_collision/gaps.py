r"""Capsule gaps of a robot at many configurations at once (numpy, batched).

The joint placements of a model of 1-dof joints over a batch of angle vectors
(Rodrigues, :func:`joint_placements`), the capsules' segments in the world, the
exact capsule gap of a pair (segment distance minus both radii,
:func:`capsule_gaps`) and a local search for a pair's smallest gap
(:func:`refined_closest`) [m].
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from qpslide.capsule import Capsule

MAX_ROUNDS = 60
"""Rounds of the local search of :func:`refined_closest` at most."""


def joint_angles(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """One angle per dof of a configuration (``atan2(s, c)`` if continuous)."""
    out = np.empty(model.nv)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        c = q[jm.idx_q]
        out[jm.idx_v] = np.arctan2(q[jm.idx_q + 1], c) if jm.nq == 2 else c
    return out


def _limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """Each dof's angle range, ``[-pi, pi]`` if continuous. Shapes (nv,)."""
    lo, hi = np.empty(model.nv), np.empty(model.nv)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nq == 2:  # continuous
            lo[jm.idx_v], hi[jm.idx_v] = -np.pi, np.pi
        else:
            lo[jm.idx_v] = model.lowerPositionLimit[jm.idx_q]
            hi[jm.idx_v] = model.upperPositionLimit[jm.idx_q]
    return lo, hi


def joint_placements(
    model: pin.Model, angles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""World placement of every joint frame, batched over configurations.

    A 1-dof joint moves along its constant motion subspace
    :math:`S = (v, \omega)` (its own column of the local joint Jacobian):
    :math:`M_j(\theta) = (\exp([\omega]_\times \theta),\ v \theta)` (Rodrigues;
    a joint is revolute or prismatic, so one of :math:`v, \omega` is zero), and
    :math:`{}^oM_j = {}^oM_{\text{parent}}\, M_{\text{placement}}\, M_j(\theta)`.

    Args:
        model: A model of 1-dof joints.
        angles: Joint angles [rad or m], shape (n, nv).

    Returns:
        ``(R, t)``: rotations (n, njoints, 3, 3) and translations (n, njoints, 3),
        joint 0 (the base) the identity.
    """
    n = len(angles)
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    rot = np.zeros((n, model.njoints, 3, 3))
    tr = np.zeros((n, model.njoints, 3))
    rot[:, 0] = np.eye(3)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        J = pin.getJointJacobian(model, data, j, pin.LOCAL)
        S = J.reshape(6, model.nv)[:, jm.idx_v]  # (6,) when nv = 1 (eigenpy)
        v, w = S[:3], S[3:]
        th = angles[:, jm.idx_v]
        K = pin.skew(w)
        local_r = (
            np.eye(3)
            + np.sin(th)[:, None, None] * K
            + (1.0 - np.cos(th))[:, None, None] * (K @ K)
        )
        local_t = th[:, None] * v
        place = model.jointPlacements[j]
        parent = model.parents[j]
        r_fixed = rot[:, parent] @ place.rotation
        rot[:, j] = r_fixed @ local_r
        tr[:, j] = (
            tr[:, parent]
            + rot[:, parent] @ place.translation
            + np.einsum("nab,nb->na", r_fixed, local_t)
        )
    return rot, tr


def capsule_gaps(
    model: pin.Model,
    capsules: Sequence[Capsule],
    joints: Sequence[int],
    angles: np.ndarray,
    pairs: Sequence[tuple[int, int]],
) -> np.ndarray:
    """Signed gap of each capsule pair at each configuration [m].

    Args:
        model: The model.
        capsules: Capsules in their carrying joints' frames.
        joints: The carrying joint of each capsule.
        angles: Joint angles [rad or m], shape (n, nv).
        pairs: Index pairs into ``capsules``.

    Returns:
        Segment distance minus both radii, shape (n, len(pairs)).
    """
    if not pairs:
        return np.zeros((len(angles), 0))
    world = _world_segments(model, capsules, joints, angles)
    i, j = np.array(pairs).T
    radii = np.array([c.radius for c in capsules])
    d = segment_distance(world[:, i, 0], world[:, i, 1], world[:, j, 0], world[:, j, 1])
    return d - radii[i] - radii[j]


def _world_segments(
    model: pin.Model,
    capsules: Sequence[Capsule],
    joints: Sequence[int],
    angles: np.ndarray,
) -> np.ndarray:
    """Capsule axis ends in the world, shape (n, len(capsules), 2, 3) [m]."""
    rot, tr = joint_placements(model, angles)
    local = np.array([[c.p0, c.p1] for c in capsules])  # (k, 2, 3)
    slot = np.array(joints)
    return np.einsum("skab,kmb->skma", rot[:, slot], local) + tr[:, slot, None, :]


def refined_closest(
    model: pin.Model,
    capsules: Sequence[Capsule],
    joints: Sequence[int],
    starts: np.ndarray,
    pairs: Sequence[tuple[int, int]],
    *,
    step: float = 0.2,
    smallest: float = 5e-3,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Smallest gap of each pair by a local search from its own starts [m].

    A compass search, batched over every (pair, start): at each round each
    state tries :math:`\pm h` along every joint (clipped to the limits), moves
    to the best trial if it lowers its pair's gap, else halves :math:`h`, from
    ``step`` down to ``smallest`` [rad or m].

    Args:
        model: The model.
        capsules: Capsules in their carrying joints' frames.
        joints: The carrying joint of each capsule.
        starts: Start angles, shape (len(pairs), k, nv): k per pair.
        pairs: Index pairs into ``capsules``.
        step: First step [rad or m].
        smallest: Last step [rad or m].

    Returns:
        ``(gap, angles)``: each pair's smallest gap found, shape (len(pairs),),
        and where, shape (len(pairs), nv).
    """
    n_pairs, k, nv = starts.shape
    lo, hi = _limits(model)
    states = starts.reshape(-1, nv).copy()
    owner = np.repeat(np.arange(n_pairs), k)
    i, j = np.array(pairs)[owner].T
    radii = np.array([c.radius for c in capsules])

    local = np.array([[c.p0, c.p1] for c in capsules])  # (k, 2, 3)
    slot = np.array(joints)

    def gaps(angles: np.ndarray, rows: np.ndarray) -> np.ndarray:
        rot, tr = joint_placements(model, angles)
        n, a, b = np.arange(len(angles)), i[rows], j[rows]
        ends = []
        for c in (a, b):  # only the two capsules of each row's pair
            ja = slot[c]
            ends.append(
                np.einsum("nab,nmb->nma", rot[n, ja], local[c]) + tr[n, ja][:, None]
            )
        d = segment_distance(ends[0][:, 0], ends[0][:, 1], ends[1][:, 0], ends[1][:, 1])
        return d - radii[a] - radii[b]

    everyone = np.arange(len(states))
    value = gaps(states, everyone)
    h = np.full(len(states), step)
    moves = np.vstack((np.eye(nv), -np.eye(nv)))  # (2 nv, nv)
    for _ in range(MAX_ROUNDS):
        if not np.any(h >= smallest):
            break
        live = np.flatnonzero(h >= smallest)
        trials = states[live, None, :] + h[live, None, None] * moves[None]
        trials = np.clip(trials, lo, hi).reshape(-1, nv)
        tried = gaps(trials, np.repeat(live, len(moves))).reshape(len(live), -1)
        best = tried.argmin(axis=1)
        better = tried[np.arange(len(live)), best] < value[live]
        moved = live[better]
        states[moved] = trials.reshape(len(live), -1, nv)[better, best[better]]
        value[moved] = tried[better, best[better]]
        h[live[~better]] *= 0.5
    per_pair = value.reshape(n_pairs, k)
    pick = per_pair.argmin(axis=1)
    where = states.reshape(n_pairs, k, nv)[np.arange(n_pairs), pick]
    return per_pair[np.arange(n_pairs), pick], where


def segment_distance(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> np.ndarray:
    """Distance between segments ``[p0, p1]`` and ``[q0, q1]``, batched [m].

    The closest points ``p0 + s d1``, ``q0 + t d2`` minimise a convex quadratic
    over the unit square: ``s`` from the unclamped solution, clamped; then ``t``
    for that ``s``, clamped; then ``s`` again for that ``t`` (Ericson,
    *Real-Time Collision Detection*, 5.1.9), degenerate segments included.

    Args:
        p0: First segment's first end [m], shape (..., 3).
        p1: First segment's second end [m], shape (..., 3).
        q0: Second segment's first end [m], shape (..., 3).
        q1: Second segment's second end [m], shape (..., 3).

    Returns:
        Shape (...).
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    b = np.einsum("...i,...i", d1, d2)
    c = np.einsum("...i,...i", d1, r)
    f = np.einsum("...i,...i", d2, r)
    tiny = 1e-300
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(
            denom > 1e-12 * np.maximum(a * e, tiny), (b * f - c * e) / denom, 0.0
        )
        s = np.clip(s, 0.0, 1.0)
        t = np.where(e > tiny, (b * s + f) / np.maximum(e, tiny), 0.0)
        t_c = np.clip(t, 0.0, 1.0)
        s = np.where(
            t != t_c, np.clip((b * t_c - c) / np.maximum(a, tiny), 0.0, 1.0), s
        )
        s = np.where(e > tiny, s, np.clip(-c / np.maximum(a, tiny), 0.0, 1.0))
        s = np.where(a > tiny, s, 0.0)
    gap = p0 + s[..., None] * d1 - q0 - t_c[..., None] * d2
    return np.linalg.norm(gap, axis=-1)
