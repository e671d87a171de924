"""Simulated sensors: what a camera beside the robot would measure.

:class:`DepthCamera` ray casts a :class:`~qpslide.scene.Scene` (and the robot's
capsules) into a depth image, which
:meth:`qpslide.PointCloud.from_depth <qpslide.point_cloud.PointCloud.from_depth>`
turns back into an obstacle. For tests, notebooks, the viewer and experiments:
the controller then knows the world only through what the camera saw.
:class:`MovingClouds` follows the objects moving in successive clouds and gives
each its estimated velocity, so that the tick anticipates them.
"""

from qpslide.sensing.cloud_motion import MovingClouds
from qpslide.sensing.depth_camera import DepthCamera

__all__ = ["DepthCamera", "MovingClouds"]
