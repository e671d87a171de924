"""The arms the tests drive, beyond ``qpslide.robots``: UR10 and xArm7 by load_robot.

Both are example-robot-data URDFs loaded the way a user loads an arm qpslide
does not ship (``qpslide.load_robot``), each built once per test session.

* UR10 (``ur_description/urdf/ur10_robot.urdf``, no SRDF shipped: self pairs
  from adjacency and a sweep): end-effector point ``tool0``, home the UR5's
  (upper arm vertical, forearm horizontal, tool down).
* xArm7 (``xarm_description/urdf/xarm7.urdf`` with ``srdf/xarm7.srdf``):
  end-effector point ``link_eef``, home with the elbow and wrist bent, the hand
  in front of the base at about 0.39 m height.

``ARMS`` maps a name to a builder for every 6- and 7-joint arm the tests share.
"""

from __future__ import annotations

import functools

import qpslide
from qpslide.robot import Robot
from qpslide.robots import UR5_HOME, example_robot_data, jaco6, panda, ur5

_ROBOTS = "example-robot-data/robots/"
#: xArm7 home [rad]: shoulder back 0.3, elbow 1.0, wrist 1.3 (tool about down).
XARM7_HOME = (0.0, -0.3, 0.0, 1.0, 0.0, 1.3, 0.0)


@functools.cache
def ur10() -> Robot:
    """The UR10 of example-robot-data, loaded by ``load_robot`` (module docstring)."""
    urdf, share = example_robot_data(_ROBOTS + "ur_description/urdf/ur10_robot.urdf")
    return qpslide.load_robot(
        urdf,
        end_effector_frame="tool0",
        package_dirs=[share],
        home_angles=list(UR5_HOME.values()),
        name="ur10",
    )


@functools.cache
def xarm7() -> Robot:
    """The xArm7 of example-robot-data, loaded by ``load_robot`` (module docstring)."""
    urdf, share = example_robot_data(_ROBOTS + "xarm_description/urdf/xarm7.urdf")
    return qpslide.load_robot(
        urdf,
        end_effector_frame="link_eef",
        package_dirs=[share],
        srdf=urdf.parent.parent / "srdf" / "xarm7.srdf",
        home_angles=list(XARM7_HOME),
        name="xarm7",
    )


ARMS = {
    "jaco6": functools.cache(jaco6),
    "ur5": functools.cache(ur5),
    "panda": functools.cache(panda),
    "ur10": ur10,
    "xarm7": xarm7,
}

__all__ = ["ARMS", "XARM7_HOME", "ur10", "xarm7"]
