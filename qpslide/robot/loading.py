"""A URDF loaded as a :class:`~qpslide.robot.arm.Robot`: :func:`load_robot`.

Its joints locked as asked (the arm reduced), every link given a capsule (fitted
to its collision meshes, :mod:`qpslide.capsule_fit`), the links left without
geometry refused (:mod:`qpslide.robot.bare_links`), and the self-collision pairs
chosen by a sweep of the joint limits (:mod:`qpslide.self_collision`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from qpslide import checks
from qpslide.capsule import Capsule
from qpslide.capsule_fit import CAPSULE_MARGIN, link_capsules
from qpslide.errors import InvalidInputError, ModelError
from qpslide.robot.arm import Robot
from qpslide.robot.bare_links import _refuse_bare_links, _unprotected, _urdf_links
from qpslide.robot.joint_space import JOINT_LIMIT_TOLERANCE
from qpslide.self_collision import (
    LinkMeshes,
    self_collision_pairs,
    srdf_disabled_pairs,
)

MAX_CAPSULE_MARGIN = 1.0
"""Largest ``capsule_margin`` [m] :func:`load_robot` accepts (exclusive)."""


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
