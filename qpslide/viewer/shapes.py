"""Triangle meshes and placements of what the viewer draws (numpy only, no viser).

Every function returns plain arrays: vertices shape (V, 3) [m], faces shape (F, 3)
(vertex indices, counter-clockwise seen from outside), so they can be checked
without a browser. Frames: a placement is ``(wxyz, position)``, the unit
quaternion (scalar first, as viser takes it) and the translation [m] of the
shape's frame in the world (robot base frame, z up).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from qpslide.geometry import HalfSpaceZone, frame_from_z

#: Half side [m] of the square drawn for a half-space zone (it is infinite).
HALF_SPACE_HALF_SIDE = 0.8


def wxyz(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix, shape (3, 3) -> (4,)."""
    xyzw = pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs()
    return np.array([xyzw[3], xyzw[0], xyzw[1], xyzw[2]])


def capsule_mesh(
    p0: np.ndarray, p1: np.ndarray, radius: float, segments: int = 16
) -> tuple[np.ndarray, np.ndarray]:
    """Surface of the capsule ``{x : dist(x, [p0, p1]) <= radius}``.

    A UV sphere of ``radius`` cut at its equator, the two halves moved to ``p0``
    and ``p1``: every vertex lies exactly at ``radius`` from the segment.

    Args:
        p0: First end of the axis, shape (3,) [m], in any frame.
        p1: Second end, shape (3,) [m], same frame.
        radius: [m] > 0.
        segments: Vertices around the axis (>= 3); ``segments // 2`` rings per cap.

    Returns:
        ``(vertices, faces)`` in the frame of ``p0``, ``p1``.
    """
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    frame = frame_from_z(axis / length if length > 1e-12 else np.array([0, 0, 1.0]))
    rings = max(segments // 2, 2)
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    circle = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)
    points, ends = [], []
    # From the pole below p0 to the pole above p1; latitudes in (-pi/2, pi/2).
    south = np.linspace(-np.pi / 2, 0.0, rings + 1)[1:]
    north = np.linspace(0.0, np.pi / 2, rings + 1)[:-1]
    for end, lats in ((p0, south), (p1, north)):
        for lat in lats:
            ring = np.cos(lat) * circle + np.array([0.0, 0.0, np.sin(lat)])
            points.append(end + radius * ring @ frame.T)
            ends.append(end)
    vertices = np.concatenate(
        [[p0 - radius * frame[:, 2]], *points, [p1 + radius * frame[:, 2]]]
    )
    faces = []
    n, count = segments, len(points)
    for j in range(n):  # bottom cap fan
        faces.append((0, 1 + (j + 1) % n, 1 + j))
    for r in range(count - 1):
        a, b = 1 + r * n, 1 + (r + 1) * n
        for j in range(n):
            k = (j + 1) % n
            faces.append((a + j, a + k, b + k))
            faces.append((a + j, b + k, b + j))
    top, last = len(vertices) - 1, 1 + (count - 1) * n
    for j in range(n):
        faces.append((last + j, last + (j + 1) % n, top))
    return vertices, np.array(faces, dtype=np.int32)


def hull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of ``points`` (shape (N, 3) [m]), faces oriented outward.

    Returns:
        ``(vertices, faces)``: the hull's vertices and triangles.
    """
    points = np.asarray(points, dtype=float)
    hull = ConvexHull(points)
    faces = hull.simplices.copy()
    centre = points[hull.vertices].mean(axis=0)
    for i, (a, b, c) in enumerate(faces):
        normal = np.cross(points[b] - points[a], points[c] - points[a])
        if normal @ (points[a] - centre) < 0.0:
            faces[i] = (a, c, b)
    used = np.unique(faces)
    index = np.full(len(points), -1)
    index[used] = np.arange(len(used))
    return points[used], index[faces].astype(np.int32)


def half_space_square(zone: HalfSpaceZone) -> tuple[np.ndarray, np.ndarray]:
    """Placement of the square drawn for a half-space zone's boundary plane.

    The plane is infinite; the viewer draws a square of half side
    :data:`HALF_SPACE_HALF_SIDE` centred on the projection of the world origin
    (the robot's base) onto it, its z axis along the zone's normal.

    Returns:
        ``(wxyz, position)``, shapes (4,) and (3,).
    """
    normal = np.asarray(zone.normal, dtype=float)
    centre = normal * float(normal @ np.asarray(zone.point, dtype=float))
    return wxyz(frame_from_z(normal)), centre


def box_edges(
    center: np.ndarray, size: np.ndarray, rotation: np.ndarray | None
) -> np.ndarray:
    """The 12 edges of a box, shape (12, 2, 3) [m], world.

    Args:
        center: Box center, shape (3,) [m].
        size: Full side lengths, shape (3,) [m].
        rotation: World from box rotation, shape (3, 3) (``None``: identity).
    """
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    half = 0.5 * np.asarray(size, dtype=float)
    corners = np.array(
        [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float
    )
    world = np.asarray(center, dtype=float) + (corners * half) @ rotation.T
    edges = [
        (i, j)
        for i in range(8)
        for j in range(i + 1, 8)
        if np.count_nonzero(corners[i] != corners[j]) == 1
    ]
    return np.array([[world[i], world[j]] for i, j in edges])


def box_face(
    center: np.ndarray, size: np.ndarray, rotation: np.ndarray | None, face: int
) -> tuple[np.ndarray, np.ndarray]:
    """One face of a box as two triangles (box-zone face order ``+x, -x, +y ...``).

    Args:
        center: Box center, shape (3,) [m].
        size: Full side lengths, shape (3,) [m].
        rotation: World from box rotation, shape (3, 3) (``None``: identity).
        face: 0 ... 5 for ``+x, -x, +y, -y, +z, -z``.

    Returns:
        ``(vertices, faces)``, shapes (4, 3) and (2, 3), world.
    """
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    half = 0.5 * np.asarray(size, dtype=float)
    k, sign = divmod(face, 2)
    s = 1.0 if sign == 0 else -1.0
    u, w = (k + 1) % 3, (k + 2) % 3
    corners = []
    for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        local = np.zeros(3)
        local[k], local[u], local[w] = s * half[k], a * half[u], b * half[w]
        corners.append(np.asarray(center, dtype=float) + rotation @ local)
    return np.array(corners), np.array([(0, 1, 2), (0, 2, 3)], dtype=np.int32)
