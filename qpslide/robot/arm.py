"""The arm qpslide controls: a reduced Pinocchio model, its end-effector, capsules.

Its kinematics are the one forward pass of a tick (:meth:`Robot.kinematics`).

Conventions:
    * World frame = the model's root (base) frame, z up. SI units: m, s, rad.
    * Capsules are expressed in the frame of the joint that carries them.
    * Configurations, angles and limits: :mod:`qpslide.robot.joint_space`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from qpslide import checks
from qpslide.capsule import Capsule
from qpslide.errors import ConfigurationError, InvalidInputError, ModelError
from qpslide.frames import frame_id
from qpslide.kinematics import KinematicState, build_layout
from qpslide.robot.joint_space import JointSpace, frozen
from qpslide.self_collision import PairSelection

EE_FRAME = "qpslide_end_effector"
"""Name of the operational frame qpslide adds at the end-effector point."""


class Robot(JointSpace):
    r"""A serial arm with revolute, prismatic or continuous joints.

    Safe to share between controllers and threads: the kinematics of each thread
    run in that thread's own ``pin.Data`` (:class:`~qpslide.kinematics.ThreadData`)
    and every other attribute is only read.

    Attributes:
        name: Robot name.
        model: The Pinocchio model (reduced, plus the ``EE_FRAME`` frame).
        data: The calling thread's ``pin.Data``, which every kinematics call of
            that thread reuses (one per thread).
        nq: Configuration size.
        nv: Number of velocity dofs (actuated joints).
        joint_names: Name of the joint of each velocity dof, length nv.
        lower: Lower angle limits [rad or m]; ``-inf`` if continuous. Shape (nv,).
        upper: Upper angle limits [rad or m]; ``+inf`` if continuous. Shape (nv,).
        home: A valid configuration. Shape (nq,), read-only.
        velocity_limits: Largest speed of each velocity dof [rad/s or m/s],
            shape (nv,), read-only: the URDF's ``<limit velocity=...>`` unless
            given. The controller never commands more.
        reach_radii: For each velocity dof, :math:`R_k` [m] (1 for a
            prismatic dof): no point of any capsule moves faster than
            :math:`\sum_k |\dot q_k| R_k` [m/s]
            (:func:`qpslide.kinematics.reach_radii`). Shape (nv,), read-only.
        capsules: Link capsules, each in the frame of the joint carrying it.
        end_effector_frame: Frame the end-effector point is attached to.
        end_effector_offset: The point in that frame [m]. Shape (3,).
        urdf_path: The URDF the model came from, or None.
        package_dirs: Directories resolving its ``package://`` mesh URIs (a list,
            as ``pin.buildGeomFromUrdf(..., package_dirs=)`` wants), or None.
        self_collision_pairs: Capsule name pairs worth a self-collision
            limitation (:mod:`qpslide.self_collision`; pass them to the
            controller as ``self_pairs=``). ``()`` unless :func:`load_robot`
            chose them.
        pair_selection: How :func:`load_robot` chose them, with every pair it
            left out and why (a :class:`~qpslide.self_collision.PairSelection`),
            or None.
        self_pair_allowances: Pair → allowance [m] of the kept pairs whose
            capsules are too loose for the safety distance (the controller
            takes it off the second capsule's radius for that pair;
            :mod:`qpslide.self_collision`). Empty unless :func:`load_robot`
            found some.
        unprotected_links: Moving links :func:`load_robot` was told to leave
            without collision geometry.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        end_effector_frame: str,
        end_effector_offset: Sequence[float] = (0.0, 0.0, 0.0),
        capsules: Sequence[Capsule] = (),
        home_angles: Sequence[float] | None = None,
        name: str = "robot",
        urdf_path: Path | None = None,
        package_dirs: Sequence[str] | None = None,
        velocity_limits: Sequence[float] | None = None,
    ) -> None:
        """Wrap a (reduced) model. Prefer :func:`load_robot`.

        Raises:
            ModelError: Unsupported joint, unknown frame or capsule link, an
                invalid home posture, or a joint without a velocity limit
                (none in the URDF and none given).
        """
        self.model = pin.Model(model)
        self.name, self.urdf_path = name, urdf_path
        self.package_dirs = [str(p) for p in package_dirs] if package_dirs else None
        self.nq, self.nv = self.model.nq, self.model.nv
        self._index_joints()
        self.end_effector_frame = end_effector_frame
        self.end_effector_offset = frozen(end_effector_offset)
        ee_id = self._add_ee_frame(end_effector_frame, self.end_effector_offset)
        self.capsules = tuple(capsules)
        self._layout = build_layout(self.model, ee_id, self.capsules)
        self.home = self._make_home(home_angles)
        self.velocity_limits = self._velocity_limits(velocity_limits)
        self.reach_radii = frozen(self._layout.reach)
        # Filled by load_robot (qpslide.self_collision), not by the constructor.
        self.self_collision_pairs: tuple[tuple[str, str], ...] = ()
        self.pair_selection: PairSelection | None = None
        self.self_pair_allowances: Mapping[tuple[str, str], float] = {}
        self.unprotected_links: tuple[str, ...] = ()

    def _velocity_limits(self, given: Sequence[float] | None) -> np.ndarray:
        """The dofs' speed limits: ``given``, else the model's (URDF), checked > 0."""
        if given is None:
            limits = np.array(self.model.velocityLimit, dtype=float)
            source = "the URDF gives"
        else:
            limits = checks.real_array(given, "velocity_limits").reshape(-1)
            source = "velocity_limits gives"
        if limits.shape != (self.nv,) or not np.all(np.isfinite(limits) & (limits > 0)):
            raise ModelError(
                f"{source} {limits.tolist()} [rad/s or m/s] as the speed limits of "
                f"joints {list(self.joint_names)}: every joint needs a finite limit "
                "> 0; pass velocity_limits=[...] (one per joint)"
            )
        return frozen(limits)

    @property
    def data(self) -> pin.Data:
        """The calling thread's ``pin.Data`` (see :meth:`kinematics`)."""
        return self._layout.thread_data.data

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nv={self.nv}, nq={self.nq}, "
            f"joints={list(self.joint_names)!r}, "
            f"end_effector={self.end_effector_frame!r}, "
            f"capsules={len(self.capsules)})"
        )

    def _add_ee_frame(self, frame: str, offset: np.ndarray) -> int:
        m = self.model
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise InvalidInputError("end_effector_offset", "expected 3 finite numbers")
        parent = frame_id(m, frame)
        if parent is None:
            raise ModelError(
                f"end_effector_frame: {frame!r} is not a frame of the model; choose "
                "one of "
                f"{', '.join(f.name for f in m.frames)}"
            )
        f = m.frames[parent]
        place = f.placement * pin.SE3(np.eye(3), offset)
        op = pin.Frame(EE_FRAME, f.parentJoint, parent, place, pin.FrameType.OP_FRAME)
        return m.addFrame(op)

    def _make_home(self, home_angles: Sequence[float] | None) -> np.ndarray:
        if home_angles is None:
            a = self.angles(pin.neutral(self.model))
            lo, hi, i = self.lower, self.upper, self._plain_v
            out = i[(a[i] < lo[i]) | (a[i] > hi[i])]
            a[out] = 0.5 * (lo[out] + hi[out])
        else:
            a = checks.as_vector(home_angles, "home_angles")
        try:
            return frozen(self.check_configuration(self.configuration(a)))
        except (ConfigurationError, InvalidInputError) as e:
            raise ModelError(f"home_angles: invalid home posture: {e}") from e

    def kinematics(self, q: np.ndarray) -> KinematicState:
        """The kinematics of one control tick (one forward pass, all cached).

        Args:
            q: Configuration. Shape (nq,). Only its size and finiteness are
                checked here (hot path): call :meth:`check_configuration` for
                the limits and the (cos, sin) pairs.

        Returns:
            End-effector position (3,) and Jacobian (3, nv), link capsules in the
            world frame, cheap point Jacobians. Overwrites ``self.data`` (the
            calling thread's).
        """
        q = self._as_q(q)
        if not math.isfinite(sum(q.tolist())):  # ~0.2 us: else NaN placements
            raise ConfigurationError("q", f"non-finite entries in {q}")
        return KinematicState(self._layout, q)

    def end_effector_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector point in the world frame [m]. Shape (3,), a new array."""
        return self.kinematics(q).ee_position.copy()

    def end_effector_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Translational, world-aligned end-effector Jacobian. Shape (3, nv), new."""
        return self.kinematics(q).ee_jacobian.copy()

    def point_jacobian(
        self, q: np.ndarray, link: str, point_world: np.ndarray
    ) -> np.ndarray:
        """Jacobian of a world point rigidly attached to ``link``. Shape (3, nv).

        See :meth:`qpslide.kinematics.KinematicState.point_jacobian`.
        """
        return self.kinematics(q).point_jacobian(link, point_world)
