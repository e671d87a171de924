r"""``--task moving``: a box moved into the path, known to the controller by a camera.

All in ``jaco3``'s base frame (z up), metres, seconds.

**The object.** A :class:`MovingBox`: a 10 cm cube, as carried by a person's
hand. It waits out of the way, beside the straight path from W3 to W4 (its
nearest point 0.13 m from that line, a still box nothing reaches straight), and
starts to move when the hand crosses W3 (:attr:`MovingBox.trigger`). It then
moves at :data:`BOX_SPEED` = 0.1 m/s, horizontally and square to that path,
for :data:`BOX_TRAVEL` = 0.2 m (2 s), and stays there: its center on the
straight path, 45 % of the way from W3 to W4. Once it has moved in, a hand going
straight from where it is to W4 would run into it; each trial measures whether
that happened (``box_in_path``, :class:`~qpslide.experiment.trial.TrialResult`).

**What the controller knows of it: only a depth camera's cloud.** The
controller's scene is the task's static obstacles and zones (primitives, as in
``--task paper``) plus one :class:`~qpslide.point_cloud.PointCloud`, named
:data:`CLOUD_NAME`, replaced at every camera frame (``scene=`` of
:meth:`~qpslide.controller.SlidingController.tick_input`). The box itself is
never in the controller's scene. The camera (:data:`CAMERA`) is a
:class:`~qpslide.sensing.DepthCamera`, noiseless, :data:`CAMERA_RATE` = 30 Hz,
frames delivered without latency; it stands beside the base on the +x side,
0.8 m above the table, looking at where the box comes to rest, so that it sees
the box's faces toward the arm (the arm can hide them). Each frame:

1. the camera's depth image of the world (the static obstacles, the box, the
   arm's capsules at the frame's ``q``);
2. the static scene subtracted as a known background: the pixels at the depth
   of the static obstacles alone (a frame taken once, without the box and the
   arm) are dropped, as a real system subtracts what it already models;
3. :meth:`~qpslide.point_cloud.PointCloud.from_depth` with the robot at ``q``
   (its own links cut out), 2 cm voxels, at least 2 points a voxel.

The cloud has what the camera sees: the box's faces toward the camera, not
those behind it, nor what the arm hides. It does not know the box's velocity (a
frame is a snapshot: ``velocity`` 0), so the rows do not anticipate the motion;
between two frames (33 ms) the box moves 3.3 mm.

How a frame is computed (the same cloud, fewer rays): the depth of a union of
shapes is the pixel-wise minimum of their depths, so step 1 is the minimum of
the background and the depth of the box and the arm; the background's pixels are
those where the latter is not nearer; and only the arm's capsules that may
stand in front of the box are drawn (:func:`occluders`): any other capsule's
pixels are the robot's, which step 3 cuts out anyway. A test checks the cloud
equals the one of the whole frame.

**What the simulated person knows of it**: what it sees, as of every obstacle
(:func:`~qpslide.experiment.perception.perceive` on the static scene with the
box where it is now); nothing the camera or the controller computes.

**What is measured of it**: its true geometry, never the cloud: the clearance
of the arm's capsules to the box counts as a protected limitation's (a
violation is a penetration of the box deeper than 1 mm), ``box_min_clearance_m``
on its own; the cloud's own distances are the controller's business and are not
metrics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from qpslide.capsule import Capsule
from qpslide.geometry import Box
from qpslide.point_cloud import SELF_MARGIN, PointCloud, voxel_gap
from qpslide.proximity import proximities
from qpslide.robot import Robot
from qpslide.scene import Scene
from qpslide.sensing import DepthCamera

#: Speed of the box while it moves in [m/s].
BOX_SPEED = 0.1
#: How far it moves [m] (in BOX_TRAVEL / BOX_SPEED = 2 s).
BOX_TRAVEL = 0.2
#: Side of the cube [m].
BOX_SIZE = 0.10
#: The camera's frame rate [Hz].
CAMERA_RATE = 30.0
#: The name of the camera's cloud in the controller's scene.
CLOUD_NAME = "camera"
#: The cloud's voxel side [m] and the points a voxel needs.
CLOUD_RESOLUTION, CLOUD_MIN_POINTS = 0.02, 2


@dataclass(frozen=True)
class CameraSetup:
    """Where the depth camera stands and what it is (a DepthCamera's arguments).

    Attributes:
        position: Optical center, shape (3,) [m].
        look_at: A point on its optical axis, shape (3,) [m].
        width, height: Image size [pixels].
        fov: Vertical field of view [deg].
        rate: Frames per second [Hz].
    """

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    width: int = 160
    height: int = 120
    fov: float = 60.0
    rate: float = CAMERA_RATE

    def camera(self) -> DepthCamera:
        """The noiseless :class:`~qpslide.sensing.DepthCamera`."""
        return DepthCamera(
            self.position,
            self.look_at,
            width=self.width,
            height=self.height,
            fov=self.fov,
        )


#: The camera of ``--task moving``: 160 x 120 pixels, 60 deg vertical (at the
#: box, 0.9 m away, pixels 8.7 mm apart: about 5 pixels a voxel face).
CAMERA = CameraSetup(position=(0.55, -0.05, 0.85), look_at=(-0.13, -0.45, 0.42))


@dataclass(frozen=True)
class MovingBox:
    """A box that moves in once the hand crosses a way point, then stays.

    Attributes:
        start: Its center while it waits, shape (3,) [m].
        direction: Unit direction it moves in, shape (3,).
        speed: [m/s], > 0.
        travel: How far it moves [m].
        size: Full side lengths, shape (3,) [m].
        trigger: It starts when the hand crosses way point ``trigger`` (from 0).
        name: Its name (for the person's view and the metrics; the controller
            never sees it).
        camera: The camera that shows it to the controller.
    """

    start: tuple[float, float, float]
    direction: tuple[float, float, float]
    speed: float = BOX_SPEED
    travel: float = BOX_TRAVEL
    size: tuple[float, float, float] = (BOX_SIZE, BOX_SIZE, BOX_SIZE)
    trigger: int = 2
    name: str = "moving box"
    camera: CameraSetup = field(default=CAMERA)

    @property
    def duration(self) -> float:
        """How long it moves [s]."""
        return self.travel / self.speed

    @property
    def rest(self) -> np.ndarray:
        """Its center once it has moved in, shape (3,) [m]."""
        return np.asarray(self.start) + self.travel * np.asarray(self.direction)

    def at(self, elapsed: float | None) -> Box:
        """The box ``elapsed`` seconds after it started (``None``: not started).

        While it moves its ``velocity`` is set (the true object's, for the
        person's view and the metrics).
        """
        if elapsed is None or elapsed <= 0.0:
            return Box(center=self.start, size=self.size, name=self.name)
        if elapsed >= self.duration:
            return Box(center=self.rest, size=self.size, name=self.name)
        u = np.asarray(self.direction)
        return Box(
            center=np.asarray(self.start) + self.speed * elapsed * u,
            size=self.size,
            name=self.name,
            velocity=self.speed * u,
        )


class Arm:
    """The arm's capsules at one configuration, for the sphere tests below.

    Args:
        state: Its kinematic state (``capsule_segments_world``,
            ``capsule_radii``, ``capsules_world``).

    Attributes:
        ends: Axis ends, shape (K, 2, 3) [m].
        radii: Radii, shape (K,) [m].
        centers: Bounding-sphere centers, shape (K, 3) [m].
        reach: Bounding-sphere radii, shape (K,) [m].
    """

    def __init__(self, state: object) -> None:
        self.ends = np.asarray(state.capsule_segments_world, dtype=float)  # type: ignore[attr-defined]
        self.radii = np.asarray(state.capsule_radii, dtype=float)  # type: ignore[attr-defined]
        self._p0 = self.ends[:, 0]
        self._u = self.ends[:, 1] - self._p0
        self._uu = np.maximum((self._u * self._u).sum(axis=1), 1e-24)
        self.centers = self._p0 + 0.5 * self._u
        self.reach = 0.5 * np.sqrt(self._uu) + self.radii

    def near(self, center: np.ndarray, radius: float, margin: float) -> np.ndarray:
        """Capsules whose surface may be within ``margin`` [m] of a sphere.

        Those whose axis passes within ``capsule radius + radius + margin`` of
        the sphere's ``center``; shape (K,).
        """
        w = center - self._p0
        t = np.clip((w * self._u).sum(axis=1) / self._uu, 0.0, 1.0)
        gap = np.sqrt(((w - t[:, None] * self._u) ** 2).sum(axis=1))
        return gap - self.radii - radius <= margin

    def some(self, keep: np.ndarray) -> _Some:
        """A robot stand-in with only the capsules ``keep`` selects."""
        return _Some(_Capsules(self.ends[keep], self.radii[keep]))


def occluders(camera: DepthCamera, box: Box, arm: Arm) -> np.ndarray:
    """Which of the arm's capsules may hide a point of ``box`` from ``camera``.

    A capsule is kept when its bounding sphere's cone from the camera meets the
    box's bounding sphere's cone and its sphere's near side is nearer than the
    box's far side: any other capsule cannot hide a point of the box. A
    conservative test: it keeps some that do not.

    Returns:
        Shape (K,), True for the capsules kept.
    """
    to_box = np.asarray(box.bounding_center) - camera.position
    far = float(np.linalg.norm(to_box))
    box_angle = math.asin(min(1.0, box.bounding_radius / far))
    to_caps = arm.centers - camera.position
    near = np.sqrt((to_caps * to_caps).sum(axis=1))
    inside = near <= arm.reach  # the camera within a capsule's sphere: keep it
    cos = (to_caps @ to_box) / np.maximum(near * far, 1e-12)
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    cap_angle = np.arcsin(np.clip(arm.reach / np.maximum(near, 1e-12), 0.0, 1.0))
    return inside | (
        (angle <= box_angle + cap_angle)
        & (near - arm.reach < far + box.bounding_radius)
    )


def touching(box: Box, arm: Arm, margin: float) -> np.ndarray:
    """Which capsules may come within ``margin`` [m] of the box, shape (K,).

    Only those can have a point of the box within ``radius + margin`` of their
    axis (what :meth:`~qpslide.point_cloud.PointCloud.from_depth` cuts out).
    """
    return arm.near(np.asarray(box.bounding_center), box.bounding_radius, margin)


@dataclass(frozen=True)
class _Capsules:
    """The part of a kinematic state a DepthCamera draws (some capsules)."""

    capsule_segments_world: np.ndarray
    capsule_radii: np.ndarray


@dataclass(frozen=True)
class _Some:
    """A robot stand-in for the camera and ``from_depth``: only some capsules."""

    capsules: _Capsules

    def kinematics(self, q: object) -> _Capsules:
        return self.capsules


class LiveScenes:
    """One trial's moving box, its camera frames and the scenes built from them.

    Args:
        protected: The task's static scene (what the controller knows besides
            the camera's cloud).
        moving: The box.
        robot: The arm (its capsules are drawn and cut out of each frame).
    """

    def __init__(self, protected: Scene, moving: MovingBox, robot: Robot) -> None:
        self.protected, self.moving, self.robot = protected, moving, robot
        self.camera = moving.camera.camera()
        background = self.camera.capture(protected)
        self._background = np.where(np.isnan(background), np.inf, background)
        self.started: float | None = None
        #: Frames taken, and those whose cloud was computed (:meth:`cloud`).
        self.frames = self.computed = 0
        self._next_frame = 0.0
        self._box = moving.at(None)
        self._truth = Scene(
            [self._box], detection_distance=protected.detection_distance
        )
        self._visible: Scene | None = None
        self._still: tuple[float, ...] | None = None  # the last frame's box
        self._shown: PointCloud | None = None  # the last cloud computed
        #: Leave out the frames whose cloud cannot reach a row (:meth:`cloud`).
        self.skip_far = True

    @property
    def box(self) -> Box:
        """The true box now."""
        return self._box

    def advance(self, t: float, crossed: int, q: np.ndarray) -> Scene | None:
        """The box at time ``t`` [s], and the controller's new scene if a frame is due.

        Args:
            t: Trial time [s].
            crossed: Way points the hand has crossed so far.
            q: The arm's configuration now (the frame's).

        Returns:
            The scene of a new frame (static items and the cloud), or ``None``
            between frames (the last one stays).
        """
        if self.started is None and crossed > self.moving.trigger:
            self.started = t
        elapsed = None if self.started is None else t - self.started
        if elapsed is not None and elapsed <= self.moving.duration + 1e-9:
            self._box = self.moving.at(elapsed)
            self._truth = Scene(
                [self._box], detection_distance=self.protected.detection_distance
            )
            self._visible = None
        if t + 1e-9 < self._next_frame:
            return None
        while self._next_frame <= t + 1e-9:
            self._next_frame += 1.0 / self.moving.camera.rate
        self.frames += 1
        cloud = self.cloud(q)
        if cloud is None:
            return None  # the same cloud as the last frame's (see cloud)
        return Scene(
            [*self.protected.items, cloud],
            detection_distance=self.protected.detection_distance,
        )

    def cloud(self, q: np.ndarray) -> PointCloud | None:
        """The camera's cloud at ``q`` (the module docstring's three steps).

        Only the capsules that may hide the box (:func:`occluders`) are drawn
        and only those and the ones that may touch it (:func:`touching`) are
        cut out: the others' pixels are the robot's only, which the cut
        removes whole. When no capsule is either and the box has not moved
        since the last frame, the frame's cloud is the last one: ``None``.

        A frame is not computed either (``None``, the last cloud stays) when
        :attr:`skip_far` and no capsule comes within the detection distance
        plus the voxel gap of the box or of the last cloud (:meth:`_reaches`):
        neither cloud then has a record, so the tick is the same with either
        (a test runs a trial both ways).
        """
        arm = Arm(self.robot.kinematics(q))
        if self.skip_far and self._shown is not None and not self._reaches(arm):
            return None  # no voxel of this frame or the last can reach a row
        drawn = occluders(self.camera, self._box, arm)
        cut = drawn | touching(self._box, arm, SELF_MARGIN)
        key = None if cut.any() else tuple(np.asarray(self._box.center).tolist())
        if key is not None and key == self._still:
            return None
        self._still = key
        shown = (arm.some(drawn), q) if drawn.any() else (None, None)
        self.computed += 1
        near = self.camera.capture(Scene([self._box]), *shown)
        depth = np.where(near < self._background, near, np.nan)
        self._shown = PointCloud.from_depth(
            depth,
            self.camera,
            *((arm.some(cut), q) if cut.any() else (None, None)),
            name=CLOUD_NAME,
            resolution=CLOUD_RESOLUTION,
            min_points=CLOUD_MIN_POINTS,
        )
        return self._shown

    def _reaches(self, arm: Arm) -> bool:
        """Whether a voxel of this frame's cloud or of the last one may reach a row.

        That is, come within the detection distance of a capsule.
        Every voxel lies within :func:`~qpslide.point_cloud.voxel_gap` of the
        box it shows (noiseless frames), so beyond ``d_i`` plus that gap of both
        the box now and the last cloud's bounding box no capsule has a cloud
        record, whichever of the two clouds the controller holds.
        """
        reach = self.protected.detection_distance + voxel_gap(CLOUD_RESOLUTION)
        if touching(self._box, arm, reach).any():
            return True
        shown = self._shown
        if shown is None or not len(shown):
            return False
        return bool(arm.near(shown.bounding_center, shown.bounding_radius, reach).any())

    def full_cloud(self, q: np.ndarray) -> PointCloud:
        """The cloud of the whole frame, every shape and capsule drawn and cut.

        What :meth:`cloud` computes with fewer rays (a test checks they agree).
        """
        world = Scene([*self.protected.obstacles, self._box])
        depth = self.camera.capture(world, self.robot, q)
        background = np.where(np.isinf(self._background), np.nan, self._background)
        depth = np.where(depth == background, np.nan, depth)
        return PointCloud.from_depth(
            depth,
            self.camera,
            self.robot,
            q,
            name=CLOUD_NAME,
            resolution=CLOUD_RESOLUTION,
            min_points=CLOUD_MIN_POINTS,
        )

    def visible(self) -> Scene:
        """What the person sees: the static scene and the box where it is now."""
        if self._visible is None:
            self._visible = Scene(
                [*self.protected.items, self._box],
                detection_distance=self.protected.detection_distance,
            )
        return self._visible

    def clearances(self, state: object) -> list[float]:
        """The true distances [m] of the arm's capsules near the box (within d_i).

        Args:
            state: The arm's kinematic state (``capsules_world``).
        """
        d = self.protected.detection_distance
        if not touching(self._box, Arm(state), d).any():
            return []  # no capsule's bounding sphere within d_i of the box's
        return [p.distance for p in proximities(state.capsules_world, self._truth)]  # type: ignore[attr-defined]

    def in_path(self, hand: np.ndarray, target: np.ndarray, radius: float) -> bool:
        """Whether the hand going straight to ``target`` would run into the box.

        The straight segment from ``hand`` swept by a sphere of ``radius`` [m]
        meets the box (the trial passes the arm's last capsule's radius:
        jaco3's finger, 17 mm).
        """
        if self.started is None:
            return False
        sweep = Capsule("straight", np.asarray(hand), np.asarray(target), radius)
        return any(p.distance <= 0.0 for p in proximities([sweep], self._truth))
