"""A robot arm for qpslide: reduced Pinocchio model, end-effector point, capsules.

Conventions:
    * World frame = the model's root (base) frame, z up. SI units: m, s, rad.
    * ``q`` is a Pinocchio configuration, shape (nq,). A continuous (unbounded)
      revolute joint takes two entries ``(cos θ, sin θ)`` and one velocity dof,
      so ``q = zeros(nq)`` is in general *not* a configuration.
    * "Angles" are one number per velocity dof, shape (nv,): the joint value for
      revolute/prismatic joints, ``atan2(sin θ, cos θ) ∈ (−π, π]`` for
      continuous ones (whose limits are ``±inf``).
    * Capsules are expressed in the frame of the joint that carries them.

``check_configuration`` accepts a joint ``JOINT_LIMIT_TOLERANCE`` beyond its limits
and ``|cos² + sin² − 1| <= NORM_TOLERANCE`` for continuous joints, so that a
configuration read back from a controller or clamped in floating point passes.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from qpslide import checks
from qpslide.capsule import Capsule
from qpslide.capsule_fit import CAPSULE_MARGIN, link_capsules
from qpslide.errors import ConfigurationError, InvalidInputError, ModelError
from qpslide.frames import frame_id
from qpslide.kinematics import KinematicState, build_layout
from qpslide.self_collision import (
    LinkMeshes,
    PairSelection,
    self_collision_pairs,
    srdf_disabled_pairs,
)

MAX_CAPSULE_MARGIN = 1.0
"""Largest ``capsule_margin`` [m] :func:`load_robot` accepts (exclusive)."""
JOINT_LIMIT_TOLERANCE = 1e-6
"""Slack [rad or m] beyond a joint limit still accepted by ``check_configuration``."""
NORM_TOLERANCE = 1e-6
"""Accepted ``|cos^2 + sin^2 - 1|`` of a continuous joint's pair."""
EE_FRAME = "qpslide_end_effector"
"""Name of the operational frame qpslide adds at the end-effector point."""


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


class Robot:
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
        self.end_effector_offset = _frozen(end_effector_offset)
        ee_id = self._add_ee_frame(end_effector_frame, self.end_effector_offset)
        self.capsules = tuple(capsules)
        self._layout = build_layout(self.model, ee_id, self.capsules)
        self.home = self._make_home(home_angles)
        self.velocity_limits = self._velocity_limits(velocity_limits)
        self.reach_radii = _frozen(self._layout.reach)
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
        return _frozen(limits)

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

    def _index_joints(self) -> None:
        m = self.model
        plain_v, plain_q, cont_v, cont_q = [], [], [], []
        names, lower, upper = [], [], []
        for j in range(1, m.njoints):
            jm = m.joints[j]
            if jm.nv != 1 or jm.nq not in (1, 2):
                raise ModelError(
                    f"joint {m.names[j]!r} ({jm.shortname()}) is not supported: "
                    "qpslide handles revolute, prismatic and continuous joints; "
                    "lock it with locked_joints"
                )
            names.append(m.names[j])
            if jm.nq == 1:
                plain_v.append(jm.idx_v)
                plain_q.append(jm.idx_q)
                lower.append(m.lowerPositionLimit[jm.idx_q])
                upper.append(m.upperPositionLimit[jm.idx_q])
            else:
                cont_v.append(jm.idx_v)
                cont_q.append(jm.idx_q)
                lower.append(-np.inf)
                upper.append(np.inf)
        self.joint_names = tuple(names)
        self.lower, self.upper = _frozen(lower), _frozen(upper)
        self._plain_v, self._plain_q = np.array(plain_v, int), np.array(plain_q, int)
        self._cont_v, self._cont_c = np.array(cont_v, int), np.array(cont_q, int)
        self._cont_s = self._cont_c + 1
        self._names_v = np.array(names)
        self._plain_lo = self.lower[self._plain_v]
        self._plain_hi = self.upper[self._plain_v]
        # Python-float copies for the hot path of check_configuration: the
        # bounds are the same float64 sums the numpy check compares against.
        self._fast_plain = [
            (i, lo - JOINT_LIMIT_TOLERANCE, hi + JOINT_LIMIT_TOLERANCE)
            for i, lo, hi in zip(
                self._plain_q.tolist(),
                self._plain_lo.tolist(),
                self._plain_hi.tolist(),
                strict=True,
            )
        ]
        self._fast_angles = (
            list(zip(plain_v, plain_q, strict=True)),
            list(zip(cont_v, cont_q, strict=True)),
        )
        self._fast_cont = list(
            zip(self._cont_c.tolist(), self._cont_s.tolist(), strict=True)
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
            return _frozen(self.check_configuration(self.configuration(a)))
        except (ConfigurationError, InvalidInputError) as e:
            raise ModelError(f"home_angles: invalid home posture: {e}") from e

    def angles(self, q: np.ndarray) -> np.ndarray:
        """Joint angles of a configuration: ``θ_k = q_k`` or ``atan2(s_k, c_k)``.

        Args:
            q: Configuration. Shape (nq,).

        Returns:
            Shape (nv,) [rad or m]; continuous joints in (−π, π].
        """
        return np.array(self.angle_values(q))

    def angle_values(self, q: np.ndarray) -> tuple[float, ...]:
        """:meth:`angles` as nv Python floats (the control tick's lane)."""
        values = self._as_q(q).tolist()
        out = [0.0] * self.nv
        plain, continuous = self._fast_angles
        for v, i in plain:
            out[v] = values[i]
        for v, c in continuous:
            out[v] = math.atan2(values[c + 1], values[c])
        return tuple(out)

    def configuration(self, angles: np.ndarray) -> np.ndarray:
        """Configuration from joint angles (inverse of :meth:`angles`).

        Args:
            angles: Shape (nv,) [rad or m].

        Returns:
            Shape (nq,): continuous joints as ``(cos θ, sin θ)``. Limits unchecked.

        Raises:
            InvalidInputError: Not numbers, wrong shape or non-finite entries.
        """
        a = checks.as_vector(angles, "angles", self.nv)
        q = np.empty(self.nq)
        q[self._plain_q] = a[self._plain_v]
        q[self._cont_c] = np.cos(a[self._cont_v])
        q[self._cont_s] = np.sin(a[self._cont_v])
        return q

    def check_configuration(self, q: np.ndarray) -> np.ndarray:
        """Check ``q`` (size, finiteness, cos/sin norm, limits) and return it.

        Args:
            q: Configuration. Shape (nq,).

        Returns:
            ``q`` as a float array. Shape (nq,).

        Raises:
            ConfigurationError: Wrong size, NaN/inf, a continuous joint's pair off
                the unit circle by more than ``NORM_TOLERANCE``, or a joint beyond
                its limits by more than ``JOINT_LIMIT_TOLERANCE``.
        """
        q = self._as_q(q)
        if self._valid_fast(q.tolist()):
            return q
        # Slow path (also the one that words the errors): numpy, every check.
        self._check_on_circle(q)
        a, lo, hi = q[self._plain_q], self._plain_lo, self._plain_hi
        out = np.flatnonzero(
            (a < lo - JOINT_LIMIT_TOLERANCE) | (a > hi + JOINT_LIMIT_TOLERANCE)
        )
        if out.size:
            i = out[0]
            raise ConfigurationError(
                "q",
                f"joint {self._names_v[self._plain_v[i]]} at {a[i]:.6g} is outside "
                f"its limits [{lo[i]:.6g}, {hi[i]:.6g}]",
            )
        return q

    def _check_on_circle(self, q: np.ndarray) -> None:
        """Raise unless ``q`` is finite with every (cos, sin) pair unit.

        "Unit" is ``|cos^2 + sin^2 - 1| <= NORM_TOLERANCE``.

        Raises:
            ConfigurationError: A NaN or infinite entry, or a pair off the circle.
        """
        if not np.all(np.isfinite(q)):
            raise ConfigurationError("q", f"non-finite entries in {q}")
        norm = np.hypot(q[self._cont_c], q[self._cont_s])
        bad = np.flatnonzero(np.abs(norm**2 - 1.0) > NORM_TOLERANCE)
        if bad.size:
            k = self._cont_v[bad[0]]
            raise ConfigurationError(
                "q",
                f"joint {self._names_v[k]}: (cos, sin) has norm {norm[bad[0]]:.9g}, "
                f"not 1 (within {NORM_TOLERANCE:g} on its square); build q with "
                "robot.configuration(angles)",
            )

    def _valid_fast(self, values: list[float]) -> bool:
        """True if ``values`` (q as floats) clearly passes every check.

        False means "not sure": the numpy checks then decide (and raise). The
        limit comparisons are the numpy ones on the same floats; the norm test
        only passes well inside its tolerance, so no rounding difference between
        this and the numpy test can change a verdict.
        """
        if not self._on_circle_fast(values):  # NaN, inf, off the circle
            return False
        for i, lo, hi in self._fast_plain:
            if not lo <= values[i] <= hi:
                return False
        return True

    def integrate(self, q: np.ndarray, qdot: np.ndarray, dt: float) -> np.ndarray:
        """Configuration after moving at ``qdot`` for ``dt``: ``q ⊕ (q̇ dt)``.

        Joint limits are not checked (the result may leave them: see
        :meth:`check_configuration`), but ``q`` must be a configuration: finite,
        each continuous joint's ``(cos, sin)`` unit within ``NORM_TOLERANCE`` on
        its square (Pinocchio's integration renormalises a pair to first order
        only: a pair of norm 2 would come back turned by π).

        Args:
            q: Configuration. Shape (nq,).
            qdot: Joint velocities [rad/s or m/s]. Shape (nv,).
            dt: Duration [s], a finite number (negative integrates backwards).

        Returns:
            ``pin.integrate(model, q, qdot * dt)``. Shape (nq,).

        Raises:
            ConfigurationError: ``q`` of the wrong size, not finite, or a
                (cos, sin) pair off the unit circle.
            InvalidInputError: ``qdot`` not nv finite numbers; ``dt`` not one
                finite number, or so long that ``qdot * dt`` overflows.
        """
        q = self._as_q(q)
        if not self._on_circle_fast(q.tolist()):
            self._check_on_circle(q)
        v = checks.as_vector(qdot, "qdot", self.nv)
        step = v * _duration(dt)
        if not math.isfinite(sum(step.tolist())):
            raise InvalidInputError(
                "dt", f"qdot * dt overflows (dt = {dt!r} s): give a tick of seconds"
            )
        return pin.integrate(self.model, q, step)

    def _on_circle_fast(self, values: list[float]) -> bool:
        """True if ``values`` is clearly finite and on the circle (as _valid_fast)."""
        if not math.isfinite(sum(values)):
            return False
        for c, s in self._fast_cont:
            x, y = values[c], values[s]
            if not abs(x * x + y * y - 1.0) <= 0.5 * NORM_TOLERANCE:
                return False
        return True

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

    def _as_q(self, q: np.ndarray) -> np.ndarray:
        if type(q) is not np.ndarray or q.dtype != np.float64:
            kind = np.asarray(q).dtype.kind  # "b" bools, "U" strings, "c" complex
            if kind not in "fiu":
                raise ConfigurationError(
                    "q", f"expected real numbers [rad or m], got {q!r}"
                )
        try:
            q = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError("q", f"not an array of numbers: {q!r}") from None
        if q.shape != (self.nq,):
            raise ConfigurationError(
                "q",
                f"expected shape ({self.nq},) for robot {self.name!r}, got {q.shape}; "
                "continuous joints take (cos, sin): use robot.configuration(angles)",
            )
        return q


# --- load_robot: a URDF, its locked joints, its automatic geometry -------------------


def load_robot(
    urdf_path: str | Path,
    *,
    end_effector_frame: str,
    locked_joints: Mapping[str, float] | None = None,
    end_effector_offset: Sequence[float] = (0.0, 0.0, 0.0),
    package_dirs: Sequence[str | Path] | None = None,
    capsules: Sequence[Capsule] | None = None,
    capsule_margin: float = CAPSULE_MARGIN,
    srdf: str | Path | None = None,
    self_pairs: Sequence[tuple[str, str]] | None = None,
    unprotected_links: Sequence[str] = (),
    home_angles: Sequence[float] | None = None,
    name: str | None = None,
    velocity_limits: Sequence[float] | None = None,
) -> Robot:
    """Load a URDF, lock some joints, and give every link a capsule.

    Geometry. With ``capsules=None`` every link that has URDF ``<collision>``
    geometry gets a capsule enclosing it with ``capsule_margin`` to spare
    (:mod:`qpslide.capsule_fit`), named after the link. A *moving* link (one a
    joint left unlocked moves) that has a body (a ``<visual>`` or a mass > 0)
    but no collision geometry is refused, unless named in ``unprotected_links``:
    nothing would keep it off obstacles. Massless, invisible frames (``tool0``,
    ``panda_hand_tcp``) need none. With ``capsules`` given by hand, the check
    is per body: every joint that moves a link with a body must carry at least
    one capsule.

    Self-collision pairs (``robot.self_collision_pairs``, see
    :mod:`qpslide.self_collision`): ``self_pairs`` if given; else a sweep of
    the joint space on the capsules (an ``srdf`` is only reported on).

    Args:
        urdf_path: The URDF file.
        end_effector_frame: Frame (link) carrying the end-effector point.
        locked_joints: Joint name → value [rad or m] it is locked at; None or
            ``{}``: every joint moves. Locking is how an arm is reduced, e.g. to
            the 3 joints the position-only controller needs.
        end_effector_offset: The point in that frame [m]. Shape (3,).
        package_dirs: Directories resolving ``package://`` mesh URIs; None:
            the URDF's parent directories (a URDF inside its package, such as
            example-robot-data's, then needs none).
        capsules: Link capsules by hand, each named after a link (or joint) and
            expressed in the frame of the joint carrying that link; None: fitted.
        capsule_margin: [m] >= 0, how far inside its capsule every point of a
            link's collision geometry is (fitted capsules only).
        srdf: An SRDF; its ``disable_collisions`` pairs decide nothing (they
            were judged on the meshes, not on the capsules): those the sweep
            keeps are listed in ``robot.pair_selection.srdf_kept``.
        self_pairs: The self-collision pairs by hand (capsule names).
        unprotected_links: Moving links knowingly left without geometry.
        home_angles: Home posture, shape (nv,). None: ``pin.neutral`` with every
            joint outside its limits moved to mid-range.
        name: Robot name; default: the URDF's.
        velocity_limits: Speed limit of each unlocked joint [rad/s or m/s],
            shape (nv,); None: the URDF's ``<limit velocity=...>``.

    Raises:
        ModelError: Missing/invalid file, unknown joint, link or frame, a lock
            value outside its joint's limits, an unsupported joint left
            unlocked, a joint with no velocity limit (in the URDF or given), a
            collision mesh that cannot be loaded, a moving link without
            geometry (the message names them), or ``self_pairs`` naming no
            capsule pair.
        InvalidInputError: ``capsule_margin`` negative or not finite.
    """
    path = checks.path("urdf_path", urdf_path)
    if not path.is_file():
        raise ModelError(
            f"urdf_path: URDF file {str(path)!r} does not exist (looked for "
            f"{str(path.absolute())!r}); check the path. For a robot of "
            "example-robot-data, pass the path that "
            "qpslide.robots.example_robot_data('example-robot-data/robots/...') "
            "returns"
        )
    end_effector_frame = checks.text("end_effector_frame", end_effector_frame)
    locks = checks.values_by_name("locked_joints", locked_joints, "rad or m")
    end_effector_offset = checks.as_array(
        end_effector_offset, "end_effector_offset", (3,)
    )
    margin = checks.positive("capsule_margin", capsule_margin, "m", zero_ok=True)
    if not margin < MAX_CAPSULE_MARGIN:
        raise InvalidInputError(
            "capsule_margin",
            f"expected a margin below {MAX_CAPSULE_MARGIN:g} m, got {margin:g}: "
            "every capsule would enclose far more than its link",
        )
    _check_loading_options(
        package_dirs, capsules, srdf, self_pairs, home_angles, name, velocity_limits
    )
    try:
        full = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as e:
        raise ModelError(f"urdf_path: could not parse URDF {str(path)!r}: {e}") from e
    q_ref = pin.neutral(full)
    ids = [_lock(full, q_ref, joint, value) for joint, value in locks.items()]
    try:
        reduced = pin.buildReducedModel(full, ids, q_ref) if ids else full
    except ValueError as e:  # e.g. a locked joint named like a link (so100)
        raise ModelError(
            f"Pinocchio could not lock {sorted(locks)} in {str(path)!r}: {e}; a "
            "joint that shares its name with a link cannot be locked by "
            "Pinocchio 4: rename one of them in the URDF"
        ) from e
    if reduced.nv == 0:
        raise InvalidInputError(
            "locked_joints",
            f"locks every joint of {str(path)!r} ({sorted(locks)}): nothing is "
            "left to move; leave at least one joint out of locked_joints",
        )
    links = _urdf_links(path)
    unprotected = _unprotected(links, unprotected_links)
    dirs = [str(p) for p in package_dirs] if package_dirs else _ancestors(path)
    if capsules is None:
        _refuse_bare_links(reduced, links, unprotected, None)
        capsules = link_capsules(reduced, path, dirs, margin)
    robot = Robot(
        reduced,
        end_effector_frame=end_effector_frame,
        end_effector_offset=end_effector_offset,
        capsules=capsules,
        home_angles=home_angles,
        name=name or full.name or path.stem,
        urdf_path=path,
        package_dirs=dirs,
        velocity_limits=velocity_limits,
    )
    _refuse_bare_links(robot.model, links, unprotected, robot.capsules)
    robot.unprotected_links = unprotected
    if self_pairs is not None:
        robot.self_collision_pairs = _pairs_of(robot.capsules, self_pairs)
    else:
        disabled = srdf_disabled_pairs(srdf) if srdf is not None else None
        meshes = LinkMeshes(robot.model, path, dirs)
        robot.pair_selection = self_collision_pairs(
            robot.model, robot.capsules, robot.home, disabled=disabled, meshes=meshes
        )
        robot.self_collision_pairs = robot.pair_selection.pairs
        robot.self_pair_allowances = robot.pair_selection.allowances
    return robot


def _check_loading_options(  # type: ignore[no-untyped-def]
    package_dirs, capsules, srdf, self_pairs, home_angles, name, velocity_limits
) -> None:
    """The types of :func:`load_robot`'s other arguments (their values: later)."""
    if package_dirs is not None:
        for directory in checks.listed("package_dirs", package_dirs, "directories"):
            checks.path("package_dirs", directory)
    if capsules is not None:
        for capsule in checks.listed("capsules", capsules, "qpslide Capsules"):
            if not isinstance(capsule, Capsule):
                raise InvalidInputError(
                    "capsules", f"{capsule!r:.80} is not a qpslide Capsule"
                )
    if srdf is not None and not checks.path("srdf", srdf).is_file():
        raise ModelError(f"srdf: SRDF file {str(srdf)!r} does not exist")
    if self_pairs is not None:
        checks.pairs("self_pairs", self_pairs)
    if home_angles is not None:
        checks.as_vector(home_angles, "home_angles")
    if name is not None:
        checks.text("name", name)
    if velocity_limits is not None:
        checks.as_vector(velocity_limits, "velocity_limits")


def _pairs_of(
    capsules: Sequence[Capsule], pairs: Sequence[tuple[str, str]]
) -> tuple[tuple[str, str], ...]:
    """``self_pairs`` checked: pairs of two different capsule names."""
    names = {c.name for c in capsules}
    out = []
    for pair in pairs:
        if isinstance(pair, str) or len(pair) != 2 or not set(pair) <= names:
            raise ModelError(
                f"self_pairs: {pair!r} is not a pair of capsule names; capsules: "
                f"{', '.join(sorted(names))}"
            )
        if pair[0] == pair[1]:
            raise ModelError(f"self_pairs: {pair!r} pairs a capsule with itself")
        out.append((str(pair[0]), str(pair[1])))
    return tuple(out)


def _ancestors(path: Path) -> list[str]:
    """The URDF's parent directories: ``package://<pkg>/...`` resolves inside one."""
    return [str(p) for p in path.resolve().parents]


def _urdf_links(path: Path) -> dict[str, tuple[bool, bool]]:
    """Each URDF link → (has collision geometry, has a body: visual or mass > 0)."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ModelError(f"could not parse URDF {str(path)!r}: {e}") from e
    out = {}
    for link in root.iter("link"):
        mass = link.find("inertial/mass")
        heavy = mass is not None and float(mass.get("value", "0")) > 0.0
        body = heavy or link.find("visual") is not None
        out[link.get("name", "")] = (link.find("collision") is not None, body)
    return out


def _unprotected(
    links: Mapping[str, tuple[bool, bool]], names: Sequence[str]
) -> tuple[str, ...]:
    """``unprotected_links`` checked against the URDF's links."""
    names = (
        (names,) if isinstance(names, str) else checks.names("unprotected_links", names)
    )
    unknown = [n for n in names if n not in links]
    if unknown:
        raise ModelError(
            f"unprotected_links names {unknown}, not links of the URDF; its links: "
            f"{', '.join(links)}"
        )
    return tuple(names)


def _refuse_bare_links(
    model: pin.Model,
    links: Mapping[str, tuple[bool, bool]],
    unprotected: Sequence[str],
    capsules: Sequence[Capsule] | None,
) -> None:
    """Raise if a moving link with a body has no geometry (see :func:`load_robot`).

    ``capsules=None``: the URDF's collision geometry is checked; else every
    moving joint carrying a link with a body must carry one of the capsules.
    """
    carriers = None
    if capsules is not None:
        carriers = {_carrier(model, c.name) for c in capsules}
    bare = []
    for link, (collision, body) in links.items():
        index = frame_id(model, link)
        if not body or link in unprotected or index is None:
            continue
        joint = model.frames[index].parentJoint
        if joint == 0:
            continue  # the base: no joint moves it
        covered = collision if carriers is None else joint in carriers
        if not covered:
            bare.append(link)
    if bare:
        what = "no <collision> geometry" if carriers is None else "no capsule"
        raise ModelError(
            f"moving links {bare} have {what}: nothing would keep them off "
            "obstacles; give them collision geometry (or capsules=), or pass "
            f"unprotected_links={bare} to accept that"
        )


def _carrier(model: pin.Model, name: str) -> int:
    """The joint carrying a capsule named after a frame or a joint."""
    index = frame_id(model, name)
    if index is not None:
        return int(model.frames[index].parentJoint)
    return int(model.getJointId(name))


def _lock(model: pin.Model, q_ref: np.ndarray, joint: str, value: float) -> int:
    """Write the locked value of ``joint`` into ``q_ref``; return the joint id."""
    if not model.existJointName(joint):
        raise ModelError(
            f"locked_joints: cannot lock unknown joint {joint!r}; joints: "
            f"{', '.join(model.names[1:])}"
        )
    j = model.getJointId(joint)
    jm, v = model.joints[j], float(value)
    if not np.isfinite(v):
        raise ModelError(f"lock value of {joint!r} must be finite, got {value!r}")
    if jm.nq == 2 and jm.nv == 1:
        q_ref[jm.idx_q : jm.idx_q + 2] = np.cos(v), np.sin(v)
    elif jm.nq == 1:
        lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        if not lo - JOINT_LIMIT_TOLERANCE <= v <= hi + JOINT_LIMIT_TOLERANCE:
            raise ModelError(
                f"locked_joints: lock value {v} of {joint!r} is outside its limits "
                f"[{lo}, {hi}]; "
                "lock it at a value inside them"
            )
        q_ref[jm.idx_q] = v
    else:
        raise ModelError(
            f"locked_joints: cannot lock joint {joint!r} of type {jm.shortname()}: "
            "only revolute, "
            "prismatic and continuous joints can be locked at a value"
        )
    return j


def _duration(dt: object) -> float:
    """``dt`` as a float, if it is one finite real number [s]."""
    if isinstance(dt, bool | str | bytes) or np.ndim(dt) != 0:  # type: ignore[arg-type]
        number = math.nan
    else:
        try:
            number = float(dt)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            number = math.nan
    if not math.isfinite(number):
        raise InvalidInputError("dt", f"expected one finite duration [s], got {dt!r}")
    return number
