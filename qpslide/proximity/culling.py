"""Culling: which (capsule, obstacle) pairs cannot be nearer than ``d_i``.

Before coal, obstacles are culled: pair (capsule, obstacle) is dropped when its
:func:`lower_bounds` is ``>= d_i + 1e-6`` (the bounding sphere, center ``c`` and
radius ``rho``: ``dist(c, [p0, p1]) - rho - r``; for a box also its
separating-axis gap), which implies a true distance ``>= d_i``.

Temporal culling (the control tick's path,
:func:`~qpslide.proximity.tick.segment_proximities` with a
:class:`~qpslide.proximity.state.ProximityState`). Between two ticks a capsule
moves little, so the lower bounds are not recomputed every tick. For each
capsule the state's :class:`_Tracker` keeps a *reference* segment and, for every
obstacle whose bound at the reference is below ``d_i + 1e-6 +`` :data:`BAND`,
that bound. At a later call the capsule's displacement is bounded by ``delta =
max(|p0 - p0_ref|, |p1 - p1_ref|)``: every point ``p0 + s u`` of the axis moves
by ``(1 - s) dp0 + s dp1``, no longer than ``delta``, and the radius is the
same, so no point of the capsule moved farther than ``delta`` and its distance
to anything fixed fell by at most ``delta``. A pair is then sent to coal only if
``bound - delta < d_i + 1e-6``; a capsule whose ``delta`` exceeds ``BAND`` (or
whose radius or ``d_i`` changed) gets new bounds and a new reference. Self pairs
keep one bound each, ``dist - delta_i - delta_j`` at the time it was computed,
and are skipped while ``bound - delta_i - delta_j >= d_i + 1e-6`` (the triangle
inequality of the displacement ``delta``;
:mod:`~qpslide.proximity.self_pairs`). Both tests only drop pairs that cannot be
nearer than ``d_i``: the records are those of a fresh computation
(``tests/test_proximity.py`` checks it along moving capsules).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.proximity.capsules import _Capsules, _clamp
from qpslide.proximity.scene_cache import _SceneCache

_SLACK = 1e-6  # [m] added to the culling reach: covers rounding of the expansion
#: [m] How far a capsule may move before its obstacle bounds are recomputed.
BAND = 0.05
_BAND2 = BAND * BAND


def lower_bounds(
    caps: _Capsules, cache: _SceneCache, which: Sequence[int]
) -> np.ndarray:
    r"""Lower bounds of the distances of capsules ``which`` to every obstacle [m].

    ``bound[i, k] = max(|c_k - s_i| - rho_k, g_ik) - r_i``: the distance from the
    obstacle's bounding sphere (center ``c_k``, radius ``rho_k``) to the nearest
    axis point ``s_i``, and for a box the separating-axis gap ``g_ik``: with the
    ends' projections ``P0, P1`` on a box axis ``w`` relative to the center and
    the half size ``h``, the axis and the box are at least ``max(min(P0, P1) -
    h, -max(P0, P1) - h)`` apart; ``g`` is the largest over the three axes.

    Returns:
        Shape (len(which), K).
    """
    data = np.array([caps.data[m] for m in which], dtype=float).reshape(-1, 7)
    p0, u, r = data[:, :3], data[:, 3:6], data[:, 6]
    uu = np.einsum("ij,ij->i", u, u)
    w = cache.centers[None, :, :] - p0[:, None, :]  # (M, K, 3)
    inv = np.where(uu > 1e-24, 1.0 / np.maximum(uu, 1e-300), 0.0)
    t = np.clip(np.einsum("mkj,mj->mk", w, u) * inv[:, None], 0.0, 1.0)
    gap = w - t[:, :, None] * u[:, None, :]
    bound = np.sqrt(np.einsum("mkj,mkj->mk", gap, gap)) - cache.rho[None, :]
    if cache.box_index.size:
        ends = np.stack([p0, p0 + u])  # (2, M, 3)
        rel = ends[:, :, None, :] - cache.box_centers[None, None, :, :]
        proj = np.einsum("emkj,kaj->emka", rel, cache.box_axes)  # (2, M, B, 3)
        half = cache.box_half[None, :, :]
        slab = np.maximum(proj.min(axis=0) - half, -proj.max(axis=0) - half)
        bound[:, cache.box_index] = np.maximum(
            bound[:, cache.box_index], slab.max(axis=2)
        )
    return bound - r[:, None]


def cull(caps: _Capsules, cache: _SceneCache, d: float) -> list[tuple[int, int]]:
    """Capsule-obstacle pairs ``(m, k)`` whose :func:`lower_bounds` is below reach.

    A pair whose bound is ``>= d + 1e-6`` cannot give a record (distance < ``d``),
    so dropping it before coal changes no result.

    Returns:
        The kept pairs, sorted by capsule then obstacle.
    """
    if not caps.data or not cache.placements:
        return []
    bounds = lower_bounds(caps, cache, range(len(caps.data)))
    ms, ks = np.nonzero(bounds < d + _SLACK)
    return list(zip(ms.tolist(), ks.tolist(), strict=True))


class _Tracker:
    """Reference segments and bounds of the temporal culling (module docstring).

    Attributes:
        reach: ``d_i + 1e-6`` the bounds were kept for [m]; another one resets.
        refs: Capsule name -> ``((x0, y0, z0, x1, y1, z1), r, epoch, drift)``
            at its reference; ``epoch`` counts the references taken, ``drift``
            is :attr:`drift` then.
        drift: How far [m] the obstacles have moved, at most, summed over the
            scenes :meth:`~qpslide.proximity.state.ProximityState.follow` took
            (each adds its largest obstacle displacement): a capsule takes a
            new reference once its own ``delta`` plus the drift since its
            reference exceeds :data:`BAND`.
        near: Capsule name -> ``[[k, bound, anchor], ...]``: the obstacles
            whose lower bound at the reference is below ``reach + BAND`` [m]
            (``anchor = None``); a coal query replaces ``bound`` by its distance
            and ``anchor`` by the segment it was measured at.
        pairs: ``(name_i, name_j)`` -> ``(dist - delta_i - delta_j, epoch_i,
            epoch_j)`` when computed; valid while both epochs are current.
    """

    __slots__ = ("drift", "epoch", "near", "pairs", "reach", "refs")

    def __init__(self) -> None:
        self.reset(math.nan)

    def reset(self, reach: float) -> None:
        """Forget every reference and bound; keep bounds for ``reach`` from now on."""
        self.reach = reach
        self.epoch = 0
        self.refs: dict[str, tuple[tuple[float, ...], float, int, float]] = {}
        self.drift = 0.0
        self.near: dict[str, list[list]] = {}
        self.pairs: dict[tuple[str, str], tuple[float, float, float]] = {}

    def update(
        self, caps: _Capsules, cache: _SceneCache, reach: float
    ) -> tuple[list[float], list[float]]:
        """``delta`` and reference epoch of every capsule (new references taken).

        A new reference (``delta = 0``, new obstacle bounds) is taken for a
        capsule seen for the first time, with another radius, or that moved
        farther than :data:`BAND`.
        """
        if reach != self.reach:
            self.reset(reach)
        refs, deltas, epochs, stale = self.refs, [], [], []
        get, sqrt, names = refs.get, math.sqrt, caps.names
        for m, data in enumerate(caps.data):
            name = names[m]
            ref = get(name)
            if ref is not None and ref[1] == data[6]:
                e = _moved2(data, ref[0])
                if e <= _BAND2:
                    delta = sqrt(e)
                    if delta + self.drift - ref[3] <= BAND:
                        deltas.append(delta)
                        epochs.append(ref[2])
                        continue
            self.epoch += 1
            x, y, z, ux, uy, uz, r = data
            refs[name] = ((x, y, z, x + ux, y + uy, z + uz), r, self.epoch, self.drift)
            deltas.append(0.0)
            epochs.append(self.epoch)
            stale.append(m)
        if stale:
            keep = reach + BAND
            rows = lower_bounds(caps, cache, stale).tolist() if cache.placements else []
            for i, m in enumerate(stale):
                row = rows[i] if rows else ()
                self.near[caps.names[m]] = [
                    [k, b, None] for k, b in enumerate(row) if b < keep
                ]
        return deltas, epochs


def _near_obstacles(
    caps: _Capsules, tracker: _Tracker, deltas: Sequence[float], reach: float
) -> list[tuple[int, int, list]]:
    """Pairs ``(m, k, entry)`` the temporal culling sends to coal, by capsule.

    ``entry`` is the pair's ``[k, bound, anchor]`` in ``tracker.near``:
    ``anchor = None`` for a bound taken at the reference (the capsule has moved
    by at most ``delta`` since), else the segment at which coal measured
    ``bound`` (the displacement is then measured from it: tighter).
    :func:`~qpslide.proximity.obstacles._obstacles` updates the entries it
    queries.
    """
    near, pairs = tracker.near, []
    for m, (name, delta) in enumerate(zip(caps.names, deltas, strict=True)):
        entries = near[name]
        if not entries:
            continue
        seen, moved = None, 0.0
        for entry in entries:
            anchor = entry[2]
            if anchor is None:
                if entry[1] - delta < reach:
                    pairs.append((m, entry[0], entry))
                continue
            if anchor is not seen:
                seen, moved = anchor, math.sqrt(_moved2(caps.data[m], anchor))
            if entry[1] - moved < reach:
                pairs.append((m, entry[0], entry))
    return pairs


def _moved2(data: Sequence[float], anchor: Sequence[float]) -> float:
    """``max(|p0 - a0|, |p1 - a1|)^2`` of capsule ``data`` from segment ``anchor``."""
    x, y, z, ux, uy, uz, _ = data
    x0, y0, z0, x1, y1, z1 = anchor
    a, b, c = x - x0, y - y0, z - z0
    e0 = a * a + b * b + c * c
    a, b, c = x + ux - x1, y + uy - y1, z + uz - z1
    e1 = a * a + b * b + c * c
    return e0 if e0 > e1 else e1


def sphere_gap(
    segments: Sequence[Sequence[float]],
    radii: Sequence[float],
    center: Sequence[float],
    radius: float,
) -> float:
    """A lower bound [m] of the distance of capsules to a ball.

    The ball is an obstacle's bounding sphere (center ``c``, radius ``rho``):
    the smallest ``|c - s| - rho - r`` over the capsules, ``s`` the axis point
    nearest ``c``.

    Args:
        segments: Axis ends ``(x0, y0, z0, x1, y1, z1)`` [m], world.
        radii: Capsule radii [m], one a segment.
        center: The ball's center, 3 floats [m].
        radius: Its radius [m].
    """
    cx, cy, cz = center
    out = math.inf
    for (x0, y0, z0, x1, y1, z1), r in zip(segments, radii, strict=True):
        ux, uy, uz = x1 - x0, y1 - y0, z1 - z0
        uu = ux * ux + uy * uy + uz * uz
        t = ((cx - x0) * ux + (cy - y0) * uy + (cz - z0) * uz) / uu if uu else 0.0
        t = _clamp(t)
        gap = math.dist((x0 + t * ux, y0 + t * uy, z0 + t * uz), (cx, cy, cz))
        out = min(out, gap - radius - r)
    return out
