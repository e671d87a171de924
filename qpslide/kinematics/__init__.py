"""The kinematics step of a control tick: one forward pass, everything cached.

A :class:`KinematicState` is built once per tick from one configuration ``q``. It
runs ``pin.computeJointJacobians`` (which also does the forward kinematics) once
(no frame placement: ``data.oMf`` is not updated), copies what it needs out of
the calling thread's ``pin.Data`` as Python floats and is afterwards an immutable
snapshot: a later tick that reuses the same ``pin.Data`` does not change it.

Thread safety: a robot's layout keeps one ``pin.Data`` per thread (created on
the thread's first kinematics call), so threads sharing one robot never write
into each other's data between the pass and the copy; on one thread the pass
and the copy run back to back, so any number of controllers may share a robot. The
end-effector Jacobian is the point Jacobian below at the end-effector point.

Frames and units: the world frame is the robot's base (root) frame, z up; every
position is in metres, every Jacobian maps joint velocities [rad/s or m/s] to
linear velocities [m/s] expressed in the world frame.

Point Jacobians are formed from the cached world joint Jacobians. After
``computeJointJacobians``, column k of ``data.J`` is the spatial velocity
``(v_O, ω)`` of joint k's motion expressed in the world frame at the world origin
O. A point ``p`` (world coordinates) rigidly attached to joint j moves with::

    v_p = v_O + ω × p = (J_v − [p]× J_ω) q̇,

restricted to the columns of the joints that support joint j (a precomputed
0/1 support mask zeroes the others). Capsule ends and the end-effector point are
placed in the world in a single product of the stacked joint placements
``[H_j1 | ... | H_jG]`` (4 × 4G) with a block matrix of their homogeneous local
coordinates, built once by :func:`build_layout`.

The package, one module a concept:

* :mod:`~qpslide.kinematics.layout` - :class:`KinematicLayout` (built once per
  robot by :func:`build_layout`), the per-thread ``pin.Data`` and
  :func:`reach_radii`;
* :mod:`~qpslide.kinematics.state` - :class:`KinematicState`, one configuration's
  pass.
"""

from qpslide.kinematics.layout import (
    KinematicLayout,
    ThreadData,
    build_layout,
    reach_radii,
)
from qpslide.kinematics.state import KinematicState

__all__ = [
    "KinematicLayout",
    "KinematicState",
    "ThreadData",
    "build_layout",
    "reach_radii",
]
