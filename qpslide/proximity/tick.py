"""The proximity step's entries: every limitation near the links, at once.

:func:`proximities` takes ``Capsule`` objects and starts afresh at every call;
:func:`segment_proximities`, the control tick's path, takes a kinematic state's
arrays and the caller's :class:`~qpslide.proximity.state.ProximityState`, whose
temporal culling (:mod:`~qpslide.proximity.culling`) skips the pairs that cannot
have come near since the last call. Both give the same records in the same
order: obstacles (:mod:`~qpslide.proximity.obstacles`), point clouds
(:mod:`~qpslide.proximity.clouds`), zone faces (:mod:`~qpslide.proximity.zones`),
self pairs (:mod:`~qpslide.proximity.self_pairs`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from qpslide.capsule import Capsule
from qpslide.errors import ConcurrentUseError, InvalidInputError
from qpslide.proximity.capsules import _Capsules
from qpslide.proximity.clouds import _clouds
from qpslide.proximity.culling import _SLACK, _near_obstacles
from qpslide.proximity.obstacles import _obstacles
from qpslide.proximity.record import Proximity
from qpslide.proximity.scene_cache import _distance
from qpslide.proximity.self_pairs import _self, _self_tracked
from qpslide.proximity.state import ProximityState
from qpslide.proximity.zones import _zones
from qpslide.scene import Scene


def proximities(
    capsules: Sequence[Capsule],
    scene: Scene,
    detection_distance: float | None = None,
    self_pairs: Iterable[tuple[str, str]] = (),
) -> tuple[Proximity, ...]:
    """Every limitation nearer than ``d_i``: obstacles, then zones, then self pairs.

    Each group is ordered as in
    :func:`~qpslide.proximity.obstacles.obstacle_proximities`,
    :func:`~qpslide.proximity.zones.zone_proximities` and
    :func:`~qpslide.proximity.self_pairs.self_proximities`.

    Args:
        capsules: Link capsules in the world frame, unique names.
        scene: The scene.
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.
        self_pairs: Capsule name pairs to check for self-collision.

    Returns:
        The records.

    Raises:
        InvalidInputError: Bad capsules, scene, pairs or detection distance.
    """
    d = _distance(scene, detection_distance)
    caps = _Capsules(capsules)
    return (
        *_obstacles(caps, ProximityState(scene), d),
        *_clouds(caps, scene, d),
        *_zones(caps, scene, d),
        *_self(caps, self_pairs, d),
    )


def segment_proximities(
    names: tuple[str, ...],
    segments: np.ndarray | Sequence[Sequence[float]],
    radii: np.ndarray | Sequence[float],
    scene: Scene,
    detection_distance: float | None = None,
    self_pairs: Sequence[tuple[int, int]] = (),
    state: ProximityState | None = None,
    self_allowances: Sequence[float] = (),
) -> tuple[Proximity, ...]:
    """:func:`proximities` of capsules given as arrays (the control tick's path).

    The same records, in the same order, as :func:`proximities` on the
    ``Capsule`` objects of these arrays, without building them. With a
    ``state``, the temporal culling (:mod:`~qpslide.proximity.culling`) skips
    the pairs that cannot have come within ``d_i`` since the state's previous
    call, and the coal objects are reused; without one, every call starts
    afresh (the same records, more work).

    Args:
        names: Unique capsule names, length K.
        segments: Axis ends in the world frame, ``[k, 0] = p0``, ``[k, 1] = p1``,
            shape (K, 2, 3) [m] (``KinematicState.capsule_segments_world``), or
            K tuples ``(x0, y0, z0, x1, y1, z1)`` (``KinematicState.segments``).
        radii: Radii, shape (K,) [m] (array or floats).
        scene: The scene (only read: safe to share between callers and threads).
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.
        self_pairs: Index pairs into ``names``
            (:func:`~qpslide.proximity.self_pairs.self_pair_indices`).
        state: The caller's :class:`ProximityState` (one per controller, used
            by one thread at a time), or ``None``. A state of another scene
            first follows this one (:meth:`ProximityState.follow`: bounds and
            coal objects kept by obstacle name where they still hold).
        self_allowances: [m] One per self pair, taken off the second capsule's
            radius for that pair only (``robot.pair_selection.allowances``);
            empty: none.

    Returns:
        The records.

    Raises:
        InvalidInputError: Bad capsule arrays, scene, detection distance, or a
            ``state`` that is not a :class:`ProximityState`.
        ConcurrentUseError: ``state`` is in use by another call (another
            thread) right now.
    """
    d = _distance(scene, detection_distance)
    if state is None:
        state = ProximityState(scene)
    elif not isinstance(state, ProximityState):
        raise InvalidInputError(
            "state", f"expected a ProximityState (or None), got {state!r:.80}"
        )
    lock = state._lock
    if not lock.acquire(False):
        raise ConcurrentUseError(
            "ProximityState",
            "this proximity state (and its controller) is in use by another "
            "thread: give every thread its own controller (or ProximityState); "
            "they may share the Scene and the Robot",
        )
    try:
        if state.scene is not scene:
            state.follow(scene)  # (under the lock: no other call sees it half done)
        caps = _Capsules.from_arrays(names, segments, radii)
        tracker, reach = state.tracker, d + _SLACK
        deltas, epochs = tracker.update(caps, state._cache, reach)
        pairs = _near_obstacles(caps, tracker, deltas, reach)
        return (
            *_obstacles(caps, state, d, pairs),
            *_clouds(caps, scene, d, state.clouds),
            *_zones(caps, scene, d),
            *_self_tracked(
                caps, self_pairs, d, tracker, deltas, epochs, self_allowances
            ),
        )
    finally:
        lock.release()
