"""Self pairs in closed form: how near two of the robot's own capsules are.

Capsules ``i`` and ``j`` (axes ``p0 + s u`` and ``q0 + t v``, ``s, t`` in
[0, 1], radii ``r_i``, ``r_j``, world frame [m]) are ``|a - b| - r_i - r_j``
apart, ``a`` and ``b`` the closest points of the two axes
(:func:`segment_parameters`); ``normal = (a - b) / |a - b|`` points toward
capsule ``i`` (the record's ``link``). On the control tick's path each pair
keeps a lower bound between calls (:func:`_self_tracked`, the temporal culling
of :mod:`~qpslide.proximity.culling`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from qpslide.capsule import Capsule
from qpslide.checks import positive
from qpslide.errors import InvalidInputError
from qpslide.geometry import frame_from_z
from qpslide.proximity.capsules import _Capsules, _clamp
from qpslide.proximity.culling import _SLACK, _Tracker
from qpslide.proximity.record import Proximity


def segment_parameters(
    p0: Sequence[float], u: Sequence[float], q0: Sequence[float], v: Sequence[float]
) -> tuple[float, float]:
    """Parameters ``(s, t)`` in [0, 1] of the closest points ``p0 + s u``, ``q0 + t v``.

    Ericson, Real-Time Collision Detection, 5.1.9. Parallel segments
    (``|u x v|^2 <= 1e-12 |u|^2 |v|^2``) and points (length < 1e-12 m) give one of
    the (then non-unique) closest pairs, so the distance is exact in every case.

    Args:
        p0: Start of the first segment, 3 floats [m].
        u: First segment's vector ``p1 - p0``, 3 floats [m].
        q0: Start of the second segment, 3 floats [m].
        v: Second segment's vector ``q1 - q0``, 3 floats [m].

    Returns:
        ``(s, t)``.
    """
    rx, ry, rz = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    e = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    f = v[0] * rx + v[1] * ry + v[2] * rz
    if a <= 1e-24:
        return 0.0, (_clamp(f / e) if e > 1e-24 else 0.0)
    c = u[0] * rx + u[1] * ry + u[2] * rz
    if e <= 1e-24:
        return _clamp(-c / a), 0.0
    b = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    denom = a * e - b * b
    s = _clamp((b * f - c * e) / denom) if denom > 1e-12 * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return _clamp(-c / a), 0.0
    if t > 1.0:
        return _clamp((b - c) / a), 1.0
    return s, t


def _perpendicular(u: Sequence[float], v: Sequence[float]) -> tuple[float, ...]:
    """Unit vector orthogonal to u and v (to u alone when parallel)."""
    w = (
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    )
    norm = math.hypot(*w)
    if norm > 1e-12 * max(math.hypot(*u) * math.hypot(*v), 1e-300):
        return tuple(c / norm for c in w)
    axis = u if math.hypot(*u) > 1e-12 else v if math.hypot(*v) > 1e-12 else (0, 0, 1)
    return tuple(frame_from_z(np.divide(axis, math.hypot(*axis)))[:, 0].tolist())


def _self_record(caps: _Capsules, i: int, j: int, d: float) -> Proximity | None:
    """Closed form: ``|a - b| - r_i - r_j``, a and b the closest axis points."""
    return _self_pair(caps, i, j, d)[1]


def _self_pair(
    caps: _Capsules, i: int, j: int, d: float, allowance: float = 0.0
) -> tuple[float, Proximity | None]:
    """``(lower bound of the distance, record or None)`` of capsules i and j [m].

    The bound is the distance itself when the closed form ran, else the cheap
    bound that skipped it (>= ``d``). A pair's ``allowance`` [m] (its
    :attr:`~qpslide.self_collision.PairSelection.allowances`) is taken off
    capsule j's radius: the record is that of the thinner capsule, its distance
    ``allowance`` more, its other point that far inside capsule j.
    """
    px, py, pz, ux, uy, uz, ri = caps.data[i]
    qx, qy, qz, vx, vy, vz, rj = caps.data[j]
    rj -= allowance
    # |a - b| >= |mid_i - mid_j| - L_i / 2 - L_j / 2: a pair that far apart
    # cannot be nearer than d (the slack covers rounding), skip the closed form.
    mx = px - qx + 0.5 * (ux - vx)
    my = py - qy + 0.5 * (uy - vy)
    mz = pz - qz + 0.5 * (uz - vz)
    half_i = 0.5 * math.sqrt(ux * ux + uy * uy + uz * uz)
    half_j = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    reach = half_i + half_j + ri + rj + d + _SLACK
    if reach > 0.0 and mx * mx + my * my + mz * mz >= reach * reach:
        return math.sqrt(mx * mx + my * my + mz * mz) - half_i - half_j - ri - rj, None
    # (scalars, not tuples and generators: the same operations, ~1 us less a
    # computed pair, of which the UR5 has ~6 a tick)
    s, t = segment_parameters((px, py, pz), (ux, uy, uz), (qx, qy, qz), (vx, vy, vz))
    ax, ay, az = px + s * ux, py + s * uy, pz + s * uz
    bx, by, bz = qx + t * vx, qy + t * vy, qz + t * vz
    gx, gy, gz = ax - bx, ay - by, az - bz
    axes_distance = math.hypot(gx, gy, gz)
    distance = axes_distance - ri - rj
    if not distance < d:
        return distance, None
    if axes_distance > 1e-12:
        nx, ny, nz = gx / axes_distance, gy / axes_distance, gz / axes_distance
    else:  # the axes meet: a unit normal of both axes, arbitrary sign
        nx, ny, nz = _perpendicular((ux, uy, uz), (vx, vy, vz))
    coordinates = (
        ax - ri * nx,
        ay - ri * ny,
        az - ri * nz,
        bx + rj * nx,
        by + rj * ny,
        bz + rj * nz,
        nx,
        ny,
        nz,
    )
    return distance, Proximity._of(
        caps.names[i], caps.names[j], "self", distance, coordinates
    )


def _self(
    caps: _Capsules, pairs: Iterable[tuple[str, str]], d: float
) -> list[Proximity]:
    return _self_indexed(caps, self_pair_indices(caps.names, pairs), d)


def _self_indexed(
    caps: _Capsules, pairs: Sequence[tuple[int, int]], d: float
) -> list[Proximity]:
    records = []
    for i, j in pairs:
        record = _self_record(caps, i, j, d)
        if record is not None:
            records.append(record)
    return records


def self_pair_indices(
    names: Sequence[str], pairs: Iterable[tuple[str, str]]
) -> tuple[tuple[int, int], ...]:
    """Capsule name pairs as index pairs into ``names`` (checked).

    Raises:
        InvalidInputError: A pair naming an unknown capsule or the same one twice.
    """
    index = {name: i for i, name in enumerate(names)}
    out = []
    for pair in pairs:
        try:
            first, second = pair
            i, j = index[first], index[second]
        except (KeyError, TypeError, ValueError):
            raise InvalidInputError(
                "pairs",
                f"{pair!r} is not a pair of names of the given capsules "
                f"({', '.join(names)})",
            ) from None
        if i == j:
            raise InvalidInputError("pairs", f"{pair!r} pairs a capsule with itself")
        out.append((i, j))
    return tuple(out)


def _self_tracked(
    caps: _Capsules,
    pairs: Sequence[tuple[int, int]],
    d: float,
    tracker: _Tracker,
    deltas: Sequence[float],
    epochs: Sequence[float],
    allowances: Sequence[float] = (),
) -> list[Proximity]:
    """:func:`_self_indexed` with the temporal culling of self pairs.

    ``allowances`` [m], one per pair (none: zeros), see :func:`_self_pair`.
    """
    reach, names, bounds, records = d + _SLACK, caps.names, tracker.pairs, []
    allow = allowances or (0.0,) * len(pairs)
    for (i, j), allowance in zip(pairs, allow, strict=True):
        key = (names[i], names[j])
        di, dj = deltas[i], deltas[j]
        kept = bounds.get(key)
        if (
            kept is not None
            and kept[1] == epochs[i]
            and kept[2] == epochs[j]
            and kept[0] - di - dj >= reach
        ):
            continue
        distance, record = _self_pair(caps, i, j, d, allowance)
        bounds[key] = (distance - di - dj, epochs[i], epochs[j])
        if record is not None:
            records.append(record)
    return records


def self_proximities(
    capsules: Sequence[Capsule],
    pairs: Iterable[tuple[str, str]],
    detection_distance: float,
) -> tuple[Proximity, ...]:
    """Capsule pairs nearer than ``d_i``; ``link`` is the pair's first name.

    When the two axes meet (closer than 1e-12 m) the normal is a unit vector
    orthogonal to both axes, of arbitrary sign.

    Args:
        capsules: Link capsules in the world frame, unique names.
        pairs: ``(name_a, name_b)`` pairs of capsule names to check.
        detection_distance: ``d_i`` [m], > 0.

    Returns:
        Records of kind ``"self"``, in the order of ``pairs``.

    Raises:
        InvalidInputError: Bad capsules, a pair naming an unknown capsule or the
            same capsule twice, or a bad detection distance.
    """
    d = positive("detection_distance", detection_distance, "m")
    return tuple(_self(_Capsules(capsules), pairs, d))
