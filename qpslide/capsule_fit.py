r"""Capsules fitted to a robot's URDF collision geometry.

Every link that has ``<collision>`` elements in its URDF gets one capsule that
*encloses* all of them: every point of the link's collision geometry lies at
least ``margin`` (default ``CAPSULE_MARGIN`` = 1 mm) inside the capsule's
surface, i.e. within ``radius - margin`` of its axis segment.

How a link's capsule is fitted (:func:`fit_link_capsule`):

1. The geometry becomes points :math:`P` whose convex hull contains it, and
   balls :math:`(c_i, r_i)`: a mesh gives its vertices (a capsule is convex,
   so it contains a mesh iff it contains its vertices), a box its 8 corners, a
   cylinder the vertices of two regular 32-gons *circumscribed* about its end
   discs (radius :math:`r / \cos(\pi/32)`), a sphere one ball, a capsule its
   two end balls (a capsule is the convex hull of its end balls).
2. For each candidate axis direction :math:`u` - the principal direction of
   :math:`P` (largest eigenvector of its covariance) and the x, y, z axes of the
   link frame - :func:`fit_capsule` finds the least-volume capsule of axis
   :math:`u` covering :math:`P` (axis line through the centre of the smallest
   circle enclosing :math:`P` projected on the plane normal to :math:`u`; the
   shortest covering segment for each radius of a scan). The least volume of
   the four, judged on at most 1000 of the points (every k-th), wins; its
   capsule is then fitted to all of them.
3. The radius is then recomputed exactly for that segment :math:`S`:
   :math:`R = \max(\max_{p \in P} d(p, S), \max_i d(c_i, S) + r_i) + \text{margin}`.
   Since :math:`d(\cdot, S)` is 1-Lipschitz, every point within ``margin`` of
   the geometry is then inside too.

Tightness: not a minimal enclosing capsule (the axis is one of four directions
and its line is fixed by the 2-D enclosing circle), but the radius is exact for
the segment chosen (the farthest point touches ``radius - margin``). On the
JACO, UR5 and Panda a capsule's volume is 0.85-2.2 times that of the geometry's
bounding box aligned with the capsule axis for most links, up to 3.8
for flat or tiny ones (the UR5's base disc, its 1 cm ``ee_link`` box, where a
capsule is nearly a sphere and the margin counts); tests hold each to 0.85-3.8.

Cost (measured on the 2-core test machine): fitting takes 0.08-0.25 s per
robot (UR5, Panda, JACO's 11 meshes of up to 22k vertices). Loading the meshes
(Pinocchio/coal through assimp) is the slow part for the JACO's Collada files,
~1 s; ~0.05 s for the UR5's and Panda's STL. :func:`link_capsules` keeps the
result per URDF file (and its modification time) for the process, so a second
robot built from the same URDF - another set of locked joints - reuses it.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from qpslide.capsule import Capsule
from qpslide.errors import ModelError
from qpslide.frames import frame_id

CAPSULE_MARGIN = 1e-3
"""Default margin [m]: every collision-geometry point is this far inside its capsule."""
_POLYGON = 32
"""Sides of the polygon circumscribed about a cylinder's end discs."""
_AXIS_SAMPLE = 1000
"""At most this many points (every k-th) choose among the candidate axes."""


@dataclass(frozen=True)
class LinkGeometry:
    """A link's collision geometry as points and balls, in one frame.

    Attributes:
        link: The URDF link name.
        points: Points whose convex hull contains the geometry [m]. Shape (N, 3).
        balls: Balls ``(cx, cy, cz, r)`` [m] the geometry is the union of
            (spheres, capsule ends), after the points. Shape (M, 4).
    """

    link: str
    points: np.ndarray
    balls: np.ndarray

    def moved(self, placement: pin.SE3) -> LinkGeometry:
        """The same geometry in another frame: ``x -> placement * x``."""
        rot, tr = placement.rotation, placement.translation
        balls = self.balls.copy()
        balls[:, :3] = balls[:, :3] @ rot.T + tr
        return LinkGeometry(self.link, self.points @ rot.T + tr, balls)


def segment_distances(points: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Distance of each point to the segment ``[p0, p1]`` [m]. Shape (N,)."""
    axis = p1 - p0
    t = np.clip((points - p0) @ axis / max(float(axis @ axis), 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - p0 - t[:, None] * axis, axis=1)


def enclosing_radius(geometry: LinkGeometry, p0: np.ndarray, p1: np.ndarray) -> float:
    """Smallest radius of a capsule on ``[p0, p1]`` containing the geometry [m]."""
    r = 0.0
    if len(geometry.points):
        r = float(segment_distances(geometry.points, p0, p1).max())
    if len(geometry.balls):
        d = segment_distances(geometry.balls[:, :3], p0, p1) + geometry.balls[:, 3]
        r = max(r, float(d.max()))
    return r


def fit_link_capsule(geometry: LinkGeometry, margin: float = CAPSULE_MARGIN) -> Capsule:
    """The capsule enclosing a link's geometry with ``margin`` (module docstring).

    Args:
        geometry: The link's collision geometry, in the frame the capsule is
            wanted in.
        margin: [m] >= 0, how far inside the capsule every point must be.

    Returns:
        The capsule named after the link, in the geometry's frame.
    """
    b = geometry.balls
    offsets = np.vstack((np.eye(3), -np.eye(3)))
    shape = np.vstack(
        [geometry.points]
        + [c + r * offsets for c, r in zip(b[:, :3], b[:, 3], strict=True)]
    )
    c = shape.mean(axis=0)
    spread = (shape - c).T @ (shape - c)  # covariance up to a factor
    axes = [np.linalg.eigh(spread)[1][:, -1], *np.eye(3)]
    sample = shape[:: -(-len(shape) // _AXIS_SAMPLE)]  # every k-th point
    chosen = min(
        (_fit_along(geometry.link, sample, u) for u in axes), key=lambda f: f[0]
    )
    cap = _fit_along(geometry.link, shape, chosen[2])[1]
    radius = enclosing_radius(geometry, cap.p0, cap.p1) + float(margin)
    return Capsule(geometry.link, cap.p0, cap.p1, radius)


# --- reading the URDF's collision geometry ------------------------------------------


def collision_geometry(
    urdf_path: str | Path, package_dirs: Sequence[str | Path] | None
) -> tuple[pin.Model, dict[str, LinkGeometry]]:
    """The collision geometry of every URDF link that has some, in its link frame.

    Args:
        urdf_path: The URDF file.
        package_dirs: Directories resolving its ``package://`` mesh URIs.

    Returns:
        ``(model, geometries)``: the full (unreduced) Pinocchio model and, per
        link name, its geometry in that link's own frame.

    Raises:
        ModelError: A mesh cannot be loaded, or a geometry type is unsupported.
    """
    model = pin.buildModelFromUrdf(str(urdf_path))
    dirs = [str(p) for p in package_dirs] if package_dirs else []
    try:
        geom = pin.buildGeomFromUrdf(
            model,
            str(urdf_path),
            pin.GeometryType.COLLISION,
            package_dirs=dirs,
            mesh_loader=coal.MeshLoader(coal.BV_OBB),  # cheapest BVH bound in Python
        )
    except (ValueError, RuntimeError, OSError) as e:
        raise ModelError(
            f"could not load the collision geometry of {str(urdf_path)!r}: {e}; "
            "pass package_dirs=[...] resolving its package:// URIs, or capsules="
        ) from e
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for obj in geom.geometryObjects:
        frame = model.frames[obj.parentFrame]
        in_link = frame.placement.inverse() * obj.placement
        pts, balls = _shape(obj)
        part = LinkGeometry(frame.name, pts, balls).moved(in_link)
        parts.setdefault(frame.name, []).append((part.points, part.balls))
    return model, {
        link: LinkGeometry(
            link,
            np.unique(np.vstack([p for p, _ in items]), axis=0),
            np.vstack([b for _, b in items]),
        )
        for link, items in parts.items()
    }


def _shape(obj: pin.GeometryObject) -> tuple[np.ndarray, np.ndarray]:
    """(points, balls) of one geometry object, in its own frame."""
    g, none = obj.geometry, np.zeros((0, 4))
    if isinstance(g, coal.BVHModelBase):
        return np.asarray(g.vertices(), dtype=float).reshape(-1, 3), none
    if isinstance(g, coal.ConvexBase):
        return np.asarray(g.points(), dtype=float).reshape(-1, 3), none
    if isinstance(g, coal.Box):
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
        return signs * np.asarray(g.halfSide, dtype=float), none
    if isinstance(g, coal.Cylinder):
        a = 2.0 * math.pi * np.arange(_POLYGON) / _POLYGON
        ring = (
            g.radius
            / math.cos(math.pi / _POLYGON)
            * np.column_stack((np.cos(a), np.sin(a)))
        )
        ends = [np.column_stack((ring, np.full(_POLYGON, z))) for z in (-1, 1)]
        return np.vstack(ends) * [1.0, 1.0, g.halfLength], none
    if isinstance(g, coal.Sphere):
        return np.zeros((0, 3)), np.array([[0.0, 0.0, 0.0, g.radius]])
    if isinstance(g, coal.Capsule):
        h, r = g.halfLength, g.radius
        return np.zeros((0, 3)), np.array([[0, 0, -h, r], [0, 0, h, r]], float)
    raise ModelError(
        f"collision geometry {obj.name!r} is a {type(g).__name__}: qpslide fits "
        "capsules to meshes, boxes, cylinders, spheres and capsules; pass capsules="
    )


@functools.lru_cache(maxsize=16)
def _cached_link_capsules(
    path: str, mtime_ns: int, dirs: tuple[str, ...], margin: float
) -> tuple[dict[str, Capsule], dict[str, LinkGeometry]]:
    """Link-frame capsules and geometry of a URDF (``mtime_ns``: cache key only)."""
    del mtime_ns  # part of the key only: an edited URDF is read again
    _, geoms = collision_geometry(path, dirs)
    return {link: fit_link_capsule(g, margin) for link, g in geoms.items()}, geoms


def link_capsules(
    model: pin.Model,
    urdf_path: str | Path,
    package_dirs: Sequence[str | Path] | None,
    margin: float = CAPSULE_MARGIN,
) -> tuple[Capsule, ...]:
    """One fitted capsule per link of ``model`` that has URDF collision geometry.

    Args:
        model: A model of that URDF, possibly reduced (its link frames keep
            their names; a locked joint's links ride on the joint before it).
        urdf_path: The URDF file.
        package_dirs: Directories resolving its ``package://`` mesh URIs.
        margin: [m] >= 0, see :func:`fit_link_capsule`.

    Returns:
        The capsules, named after their links, each in the frame of the joint
        of ``model`` carrying its link, in URDF link order.

    Raises:
        ModelError: A mesh cannot be loaded or a link is not in ``model``.
    """
    path = Path(urdf_path).resolve()
    dirs = tuple(str(p) for p in package_dirs) if package_dirs else ()
    fitted, _ = _cached_link_capsules(
        str(path), path.stat().st_mtime_ns, dirs, float(margin)
    )
    out = []
    for link, cap in fitted.items():
        if frame_id(model, link) is None:
            raise ModelError(f"link {link!r} of {str(path)!r} is not in the model")
        place = model.frames[frame_id(model, link)].placement
        out.append(Capsule(link, place.act(cap.p0), place.act(cap.p1), cap.radius))
    return tuple(out)


def link_geometries(
    model: pin.Model,
    urdf_path: str | Path,
    package_dirs: Sequence[str | Path] | None,
) -> dict[str, LinkGeometry]:
    """Each link's collision geometry, in its carrying joint's frame of ``model``."""
    path = Path(urdf_path).resolve()
    dirs = tuple(str(p) for p in package_dirs) if package_dirs else ()
    _, geoms = _cached_link_capsules(
        str(path), path.stat().st_mtime_ns, dirs, CAPSULE_MARGIN
    )
    return {
        link: g.moved(model.frames[frame_id(model, link)].placement)
        for link, g in geoms.items()
    }


# --- the capsule of least volume along an axis (also how jaco3's table was made) ----


def fit_capsule(
    name: str, points: np.ndarray, axis: np.ndarray | None = None
) -> Capsule:
    """A small capsule containing every point (how the JACO table was made).

    The axis direction ``u`` is ``axis``, or the points' principal direction
    refined by a pattern search on the volume. The axis line passes through the
    centre of the minimum enclosing circle (radius ``R0``) of the points
    projected on the plane normal to ``u``. For each radius ``R`` in
    ``[R0, 1.6 R0]`` the shortest segment covering the points is exact: a point
    at axial coordinate ``t`` and distance ``d <= R`` from the line is inside iff
    ``t0 - h <= t <= t1 + h`` with ``h = sqrt(R² - d²)``; the ``R`` of least
    volume is kept.

    Args:
        name: Capsule name (the link it covers).
        points: Points in one frame [m]. Shape (N, 3).
        axis: Wanted axis direction in that frame, or None. Shape (3,).

    Returns:
        The capsule, in the points' frame (radius 0 if the points are collinear
        along ``u``).
    """
    p = np.asarray(points, dtype=float)
    if axis is not None:
        return _fit_along(name, p, np.asarray(axis, dtype=float))[1]
    c = p.mean(axis=0)
    u = np.linalg.eigh(np.cov((p - c).T))[1][:, -1]
    best = _fit_along(name, p, u)
    step = 0.05
    while step > 1e-4:
        e1, e2 = _normal_basis(best[2])
        trials = [best[2] + step * s * e for e in (e1, e2) for s in (1.0, -1.0)]
        better = min((_fit_along(name, p, v) for v in trials), key=lambda b: b[0])
        if better[0] < best[0]:
            best = better
        else:
            step *= 0.5
    return best[1]


def _normal_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e1 = np.cross(u, np.eye(3)[np.argmin(np.abs(u))])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def _fit_along(
    name: str, p: np.ndarray, u: np.ndarray
) -> tuple[float, Capsule, np.ndarray]:
    """Least-volume capsule of axis direction ``u``: (volume, capsule, unit u)."""
    u = u / np.linalg.norm(u)
    e1, e2 = _normal_basis(u)
    c = p.mean(axis=0)
    plane = (p - c) @ np.column_stack((e1, e2))
    centre = _enclosing_circle(plane)
    d2 = np.einsum("ij,ij->i", plane - centre, plane - centre)
    origin = c + centre[0] * e1 + centre[1] * e2
    t = (p - origin) @ u
    radii = math.sqrt(d2.max()) * np.linspace(1.0, 1.6, 61)
    h = np.sqrt(np.maximum(radii[:, None] ** 2 - d2[None, :], 0.0))  # (61, N)
    t0, t1 = (t + h).min(axis=1), (t - h).max(axis=1)
    # points that fit in a sphere: any centre in [t1, t0] works, take the middle
    mid = 0.5 * (t0 + t1)
    t0, t1 = np.where(t0 > t1, mid, t0), np.where(t0 > t1, mid, t1)
    volumes = math.pi * radii**2 * (t1 - t0 + 4.0 * radii / 3.0)
    k = int(np.argmin(volumes))
    vol, r = float(volumes[k]), float(radii[k])
    return vol, Capsule(name, origin + t0[k] * u, origin + t1[k] * u, r), u


def _enclosing_circle(xy: np.ndarray) -> np.ndarray:
    """Centre of the smallest circle containing the 2-D points. Shape (2,).

    Active set: solve exactly (every pair and triple) for a few support points,
    add the farthest point outside, repeat until none is.
    """
    far = np.argsort(np.einsum("ij,ij->i", xy - xy.mean(0), xy - xy.mean(0)))
    support = list(far[-4:])
    while True:
        centre, r2 = _circle_of_few(xy[support])
        d2 = np.einsum("ij,ij->i", xy - centre, xy - centre)
        worst = int(np.argmax(d2))
        if d2[worst] <= r2 * (1.0 + 1e-12) or worst in support:
            return centre
        support.append(worst)


def _circle_of_few(pts: np.ndarray) -> tuple[np.ndarray, float]:
    """Smallest circle through 2 or 3 of ``pts`` containing all (brute force)."""
    n = len(pts)
    if n == 1:
        return pts[0].copy(), 0.0
    i, j = np.triu_indices(n, 1)
    centres = [0.5 * (pts[i] + pts[j])]
    triples = np.array(list(itertools.combinations(range(n), 3)), int).reshape(-1, 3)
    a, b, c = pts[triples[:, 0]], pts[triples[:, 1]], pts[triples[:, 2]]
    ab, ac = b - a, c - a
    det = 2.0 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])
    ok = np.abs(det) > 1e-15
    n2b, n2c = np.einsum("ij,ij->i", ab, ab), np.einsum("ij,ij->i", ac, ac)
    off = np.column_stack(
        (ac[:, 1] * n2b - ab[:, 1] * n2c, ab[:, 0] * n2c - ac[:, 0] * n2b)
    )
    centres.append(a[ok] + off[ok] / det[ok, None])
    cand = np.vstack(centres)
    r2 = ((pts[None, :, :] - cand[:, None, :]) ** 2).sum(-1).max(axis=1)
    k = int(np.argmin(r2))
    return cand[k], float(r2[k])
