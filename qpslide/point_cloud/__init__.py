r"""Point clouds as obstacles: the occupied voxels of a set of measured points.

A :class:`PointCloud` turns points (world frame, the robot base frame, z up, [m])
into an obstacle the proximity step treats like the solid shapes of
:mod:`qpslide.geometry`: its records are of kind ``"obstacle"``, named after the
cloud, and become rows like any obstacle's.

**The obstacle's surface is the voxels' boxes.** Space is cut into cubes of side
``h = resolution`` aligned with the world axes at multiples of ``h``: voxel
``k = (i, j, l)`` (integers) is the closed box ``[k h, (k + 1) h]``, and it holds
the points ``p`` with ``floor(p / h) = k``. A voxel is *occupied* when it holds at
least ``min_points`` points; the obstacle is the union of the occupied voxels'
boxes, and its distance to a link capsule is the exact distance to that union
(:mod:`qpslide.proximity.clouds`). The voxels are those of coal's
``coal.makeOctree(points, h)`` (:attr:`PointCloud.geometry`, an ``OcTree``):
the tests check both give the same distances.

**The gap between the true surface and the voxels.** A measured point lies in its
voxel's box, so what the camera saw is inside the obstacle: a distance to the
cloud is never more than the distance to its points. A box reaches beyond its
point by at most its diagonal ``h sqrt(3)`` (every box point is within
``h sqrt(3) / 2`` of the voxel's center, the point too), so a distance to the
cloud is at least the distance to the points minus ``h sqrt(3)`` (35 mm at
``h = 0.02``); for a flat surface parallel to two world axes, minus at most ``h``.
The error is on the safe side only: a coarse cloud stops the arm early, never
late. (Of what the camera saw: a surface it does not see is in no cloud.)

``min_points`` (default 1) is the number of points a voxel needs to count: 2 or
more makes single noisy pixels (a depth camera's flying pixels) no obstacle.

Clouds are immutable and safe to share between threads, like the other shapes.
A cloud is one measurement at one instant, a snapshot like the other shapes:
nothing moves its voxels. Like every obstacle it takes ``velocity`` [m/s] and
``angular_velocity`` [rad/s] (world frame, default zero), the rigid motion of
what it shows at that instant, about its :attr:`~PointCloud.motion_center` (the
center of its voxels' bounding box): its records then carry that motion, and
the rows anticipate it as a primitive's (:mod:`qpslide.geometry`'s module
docstring). A camera cannot measure it in one frame;
:class:`qpslide.sensing.MovingClouds` estimates it over successive frames.

The package, one module a concept:

* :mod:`~qpslide.point_cloud.voxels` - the voxel index (the occupied voxels by
  code) and :func:`voxel_gap`;
* :mod:`~qpslide.point_cloud.cloud` - :class:`PointCloud`, the immutable record;
* :mod:`~qpslide.point_cloud.depth_image` - the points a depth image shows, the
  robot cut out (:meth:`PointCloud.from_depth`).
"""

from qpslide.point_cloud.cloud import PointCloud, _rebuilt
from qpslide.point_cloud.depth_image import SELF_MARGIN
from qpslide.point_cloud.voxels import voxel_gap

__all__ = ["SELF_MARGIN", "PointCloud", "_rebuilt", "voxel_gap"]
