r"""The points a depth image shows: back-projected, cropped, the robot cut out.

What :meth:`PointCloud.from_depth <qpslide.point_cloud.PointCloud.from_depth>`
voxelises: :func:`depth_points` checks the image against its camera, keeps the
pixels with a return within ``max_range``, back-projects them through the
camera, and removes the points within ``radius + margin`` of one of the robot's
capsules (:func:`_without_robot`). World frame (the robot's base frame, z up),
[m].
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import positive, robot_like
from qpslide.errors import InvalidInputError

#: Default margin [m] of :meth:`PointCloud.from_depth`'s removal of the robot.
SELF_MARGIN = 0.005


class _Camera(Protocol):
    """What :meth:`PointCloud.from_depth` reads of a camera (a DepthCamera)."""

    width: int
    height: int

    def points(
        self, rows: np.ndarray, cols: np.ndarray, depth: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class _Robot(Protocol):
    def kinematics(self, q: np.ndarray) -> object: ...


def depth_points(
    depth: ArrayLike,
    camera: _Camera,
    robot: _Robot | None,
    q: ArrayLike | None,
    max_range: float,
    self_margin: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The points ``(x, y, z)`` of ``depth`` in range, without the robot's.

    The rules (no return, range, the robot's margin) are those of
    :meth:`PointCloud.from_depth <qpslide.point_cloud.PointCloud.from_depth>`.

    Args:
        depth: Depth image, shape (camera.height, camera.width) [m].
        camera: The camera that took it.
        robot: The robot to cut out, or ``None``.
        q: Its configuration at the frame (needed with ``robot``).
        max_range: Largest depth kept [m], > 0.
        self_margin: Added to the capsules' radii [m], >= 0; ``None``:
            :data:`SELF_MARGIN` plus 3 sigma of the camera's noise per point.

    Returns:
        The points' coordinate columns, world, shape (N,) each [m].

    Raises:
        InvalidInputError: ``depth`` not of the camera's shape, negative or
            infinite; ``robot`` without ``q`` (or the reverse); a bad number.
    """
    image = _depth(depth, camera)
    far = positive("max_range", max_range, "m")
    if self_margin is not None:
        margin = positive("self_margin", self_margin, "m", zero_ok=True)
    if (robot is None) != (q is None):
        raise InvalidInputError(
            "q" if q is None else "robot",
            "give both robot and q (the configuration at the frame) to cut the "
            "robot out of the cloud, or neither",
        )
    with np.errstate(invalid="ignore"):  # nan compares False: no return
        flat = np.flatnonzero((image > 0.0) & (image <= far))
    z = image.ravel()[flat]
    rows, cols = np.divmod(flat, image.shape[1])
    xyz = camera.points(rows, cols, z)
    if robot is not None:
        robot_like("robot", robot)
        if self_margin is None:  # 3 sigma of the camera's own noise, per point
            sigma = getattr(camera, "depth_sigma", None)
            margin = SELF_MARGIN + (3.0 * sigma(z) if sigma else 0.0)
        xyz = _without_robot(xyz, robot, q, margin)
    return xyz


def _depth(depth: ArrayLike, camera: _Camera) -> np.ndarray:
    """``depth`` checked: shape (H, W) of the camera, each >= 0, finite or nan."""
    if not all(hasattr(camera, a) for a in ("width", "height", "points")):
        raise InvalidInputError(
            "camera",
            f"expected the qpslide.sensing.DepthCamera that took the image, got "
            f"{type(camera).__name__}",
        )
    if np.iscomplexobj(depth):
        raise InvalidInputError("depth", "expected real depths [m], got complex")
    try:
        image = np.asarray(depth, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InvalidInputError(
            "depth", f"expected an (H, W) array of depths [m] ({error})"
        ) from None
    shape = (int(camera.height), int(camera.width))
    if image.shape != shape:
        raise InvalidInputError(
            "depth",
            f"expected the camera's shape (height, width) = {shape}, got {image.shape}",
        )
    with np.errstate(invalid="ignore"):
        bad = np.isinf(image) | (image < 0.0)
    if bad.any():
        v, u = np.argwhere(bad)[0]
        raise InvalidInputError(
            "depth",
            f"depths must be >= 0 [m], nan or 0 for no return; pixel (row {v}, "
            f"column {u}) holds {image[v, u]}",
        )
    return image


def _without_robot(
    xyz: tuple[np.ndarray, ...],
    robot: _Robot,
    q: ArrayLike,
    margin: float | np.ndarray,
) -> tuple[np.ndarray, ...]:
    """Points ``(x, y, z)`` without those within ``r + margin`` of a capsule.

    ``margin`` [m]: one number, or one per point (shape (N,)).

    Only the points inside the capsules' common bounding box are tested
    against each capsule (one pass over all points, then few), coordinate
    arrays throughout (numpy's reductions over a short last axis are slow).
    """
    state = robot.kinematics(q)  # type: ignore[arg-type]
    ends = np.asarray(state.capsule_segments_world, dtype=float)  # (K, 2, 3)
    margins = np.broadcast_to(np.asarray(margin, dtype=float), xyz[0].shape)
    radii = np.asarray(state.capsule_radii, dtype=float)
    reach = radii + float(np.max(margins, initial=0.0))
    lower = (ends.min(axis=1) - reach[:, None]).min(axis=0).tolist()
    upper = (ends.max(axis=1) + reach[:, None]).max(axis=0).tolist()
    inside_box = (xyz[0] >= lower[0]) & (xyz[0] <= upper[0])
    for k in (1, 2):
        inside_box &= (xyz[k] >= lower[k]) & (xyz[k] <= upper[k])
    near = np.flatnonzero(inside_box)
    if not len(near):
        return xyz
    x, y, z = (c[near] for c in xyz)
    extra = margins[near]
    robot_point = np.zeros(len(near), dtype=bool)
    for (p0, p1), radius in zip(ends.tolist(), radii.tolist(), strict=True):
        rho = radius + extra
        ux, uy, uz = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
        wx, wy, wz = x - p0[0], y - p0[1], z - p0[2]
        uu = ux * ux + uy * uy + uz * uz
        if uu > 1e-24:
            t = np.clip((wx * ux + wy * uy + wz * uz) * (1.0 / uu), 0.0, 1.0)
            wx, wy, wz = wx - t * ux, wy - t * uy, wz - t * uz
        robot_point |= wx * wx + wy * wy + wz * wz < rho * rho
    keep = np.ones(len(xyz[0]), dtype=bool)
    keep[near[robot_point]] = False
    return tuple(c[keep] for c in xyz)
