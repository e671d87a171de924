"""Zones in closed form: how near each capsule is to each face it must stay inside.

A zone face is the half-space ``{x : n . x >= o}`` (unit inward normal ``n``,
world frame, offset ``o`` [m]). A capsule (axis ``p0`` to ``p1``, radius ``r``)
is inside it while both ends are: its distance is ``min(n . p0, n . p1) - o - r``
[m], negative outside. With ``e`` the nearer end (``p0`` on ties): ``point = e -
r n``, ``other_point = e - (n . e - o) n`` (on the plane), ``normal = n``.
"""

from __future__ import annotations

from collections.abc import Sequence

from qpslide.capsule import Capsule
from qpslide.proximity.capsules import _Capsules
from qpslide.proximity.record import Proximity
from qpslide.proximity.scene_cache import _cache, _distance, _SceneCache
from qpslide.scene import Scene


def _zones(caps: _Capsules, scene: Scene, d: float) -> list[Proximity]:
    """Records of every (capsule, face) pair with ``min(d0, d1) < d``.

    ``d_e = n_f . p_e - o_f - r_m`` at both ends, in Python floats: a tick has
    few pairs (measured: the UR5's 8 capsules and a box zone's 6 faces, 7 us, as
    fast as one matrix product; 12 faces, 13 us against 9 us: under 1 % of the
    tick either way).
    """
    if not scene.zone_face_names or not caps.names:
        return []
    cache = _cache(scene)
    records = []
    for m, (x, y, z, ux, uy, uz, r) in enumerate(caps.data):
        for f, (nx, ny, nz, offset) in enumerate(cache.zone_planes):
            d0 = nx * x + ny * y + nz * z - offset - r
            d1 = d0 + nx * ux + ny * uy + nz * uz
            if d0 < d or d1 < d:
                records.append(_zone_record(caps, scene, cache, m, f, d0, d1))
    return records


def _zone_record(
    caps: _Capsules,
    scene: Scene,
    cache: _SceneCache,
    m: int,
    f: int,
    d0: float,
    d1: float,
) -> Proximity:
    """Witness at the nearer end e (p0 on ties): e - r n on the link, on the plane."""
    x, y, z, ux, uy, uz, r = caps.data[m]
    if d1 < d0:
        x, y, z, d0 = x + ux, y + uy, z + uz, d1
    nx, ny, nz, _ = cache.zone_planes[f]
    h = d0 + r  # height of the end above the plane
    point = (x - r * nx, y - r * ny, z - r * nz)
    coordinates = (*point, x - h * nx, y - h * ny, z - h * nz, nx, ny, nz)
    name = scene.zone_face_names[f]
    motion = cache.zone_motions[f]
    return Proximity._of(caps.names[m], name, "zone", d0, coordinates, motion)


def zone_proximities(
    capsules: Sequence[Capsule], scene: Scene, detection_distance: float | None = None
) -> tuple[Proximity, ...]:
    """Zone faces of ``scene`` nearer than ``d_i`` to each capsule.

    For face ``{x : n . x >= o}`` the distance is ``min(n . p0, n . p1) - o - r``;
    with ``e`` the nearer end (``p0`` on ties): ``point = e - r n``,
    ``other_point = e - (n . e - o) n`` (on the plane), ``normal = n``.

    Args:
        capsules: Link capsules in the world frame, unique names.
        scene: The scene.
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.

    Returns:
        Records of kind ``"zone"``, by capsule, then zone face (scene order; a box
        zone's faces as ``+x, -x, +y, -y, +z, -z``).

    Raises:
        InvalidInputError: Bad capsules, scene or detection distance.
    """
    d = _distance(scene, detection_distance)
    return tuple(_zones(_Capsules(capsules), scene, d))
