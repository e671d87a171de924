"""Ready-made robots: the paper's 3-dof JACO (:func:`jaco3`), and full arms.

The full arms, from example-robot-data (found like the JACO, see
:func:`example_robot_data`), keep their URDF's link and joint names and speed
limits; capsules are fitted to every link's collision geometry
(:mod:`qpslide.capsule_fit`, 1 mm margin) and self-collision pairs chosen by
:mod:`qpslide.self_collision` (``robot.self_collision_pairs``)::

    robot     joints  point              home [rad]                      pairs
    jaco6()   6       j2s6s200_end_eff.  (0, π, π/2, 0, 3π/4, 0)         sweep
    ur5()     6       tool0              (0, -π/2, π/2, -π/2, -π/2, 0)   sweep
    panda()   7       panda_hand_tcp     (0, -π/4, 0, -3π/4, 0, π/2, π/4) sweep

Each home is 0.5 rad or more inside every limit, the hand in front of the base
(jaco6 at (0.01, -0.50, 0.87) m, i.e. -y is the JACO's front; UR5 at (0.49,
0.11, 0.43), tool down; Panda at (0.31, 0, 0.49), hand down), the smallest
singular value of the position Jacobian 0.22-0.30 m and of the 6 x nv
Jacobian 0.14-0.23. The Panda's fingers are always locked (``PANDA_FINGERS``).
Each factory takes ``locked_joints`` to reduce the arm (the rest keep their
home angles): ``jaco6(JACO3_LOCKED_WRIST)``, ``ur5(UR5_WRIST_LOCK)`` and
``panda(PANDA_LOCK_TO_3)`` are 3-joint arms for the position controller.

``jaco3`` loads the Kinova JACO j2s6s200 of example-robot-data (``kinova.urdf``)
and locks the wrist joints 4-6 at ``JACO3_LOCKED_WRIST`` = (0, π, 0) rad: a
straight wrist, the hand continuing the forearm, fingers opening along the
joint-2/3 axes. What is left is a spatial RRR arm, ``q = (cos θ1, sin θ1, θ2, θ3)``
(joint 1 is continuous), θ2 ∈ [0.820, 5.463], θ3 ∈ [0.332, 5.952] rad.

* End-effector point: origin of ``j2s6s200_end_effector`` (Kinova's tool frame),
  between the fingertips, 0.5748 m from the joint-3 axis along the forearm.
* Home ``JACO3_HOME_ANGLES`` = (0, π, π/2): upper arm vertical, forearm
  horizontal, point at (0.0098, -0.5748, 0.6855) m; det J = 0.135 m³,
  cond(J) = 3.2, 1.24 rad or more from every joint limit.

The jaco3 capsules, fitted by :func:`qpslide.capsule_fit.fit_capsule` to the
URDF collision-mesh vertices of
the links in ``JACO3_CAPSULE_MESHES`` (``link_3`` also covers wrist links 4, 5;
each finger capsule its proximal and distal meshes), axis along the frame axis
given (PCA for the fingers), ends rounded to 0.5 mm, radius rounded up by
0.5-1 mm. Coordinates in the carrying joint's frame, in millimetres::

    capsule (j2s6s200_*)  joint  axis  p0                    p1                     r
    link_base             base   z     (-5, 0, 24.5)         (-5, 0, 150)           47.5
    link_1                1      z     (0, -6, -117.5)       (0, -6, -6.5)          48.5
    link_2                2      y     (0, -410, -14.5)      (0, 0, -14.5)          44.5
    link_3                3      y     (0, 5, -11.5)         (0, 379, -11.5)        48.5
    link_6                3      y     (-2.5, 458.5, -11.5)  (-2.5, 493, -11.5)     56.0
    link_finger_1         3      PCA   (-2.5, 524, 23)       (-2.5, 568.5, 81.5)    17.0
    link_finger_2         3      PCA   (-2.5, 524, -46)      (-2.5, 568.5, -104)    17.0

Every mesh vertex lies inside its capsule with 0.3-0.8 mm to spare (fingers
0.32, 0.42 mm; the others 0.55-0.78 mm); every radius
is below ``JACO3_CAPSULE_RADIUS_BOUND`` = 0.06 m. A capsule covering the
flat-bottomed base must reach below it: ``link_base`` goes down to z = -0.023 m,
so a floor limitation at z = 0 must not include it (its Jacobian is zero anyway).
Capsules of neighbouring links overlap by construction; the pairs that can
actually meet within the joint limits are ``JACO3_SELF_COLLISION_PAIRS``
(``link_2`` never comes closer than 5 cm to the hand or the fingers).

Singular set. Axes 2 and 3 are parallel and perpendicular to axis 1, so with
``a2 = JACO3_UPPER_ARM_LENGTH`` = 0.410 m and ``L3 = JACO3_FOREARM_REACH``
= 0.5748 m the 3×3 translational Jacobian of the point has (checked in tests)::

    det J = -a2 · L3 · sin θ3 · ρ,      ρ = a2 sin θ2 + L3 sin(θ3 - θ2)   [m³]

independent of θ1. ρ is the point's horizontal coordinate, measured from axis 1,
along z2 × z1 (z_i: unit axis of joint i); its coordinate along axis 2 is the
constant ``JACO3_LATERAL_OFFSET`` = 0.0098 m, so it is sqrt(ρ² + 0.0098²) from
axis 1.

* Elbow: sin θ3 = 0, i.e. ``JACO3_ELBOW_SINGULAR_ANGLES`` = (π,): upper arm and
  forearm aligned, arm stretched, the point on the line of the arm, for every
  θ1, θ2 (θ3 = 0, arm folded, is outside the limits).
* Shoulder: ρ = 0, the point in the vertical plane of axes 1 and 2 (above or
  below the shoulder, up to the lateral offset). Because of
  the lateral offsets it never reaches axis 1 (``JACO3_SHOULDER_AXIS_POINT``,
  ``JACO3_SHOULDER_AXIS_DIRECTION``): at the singularity its distance to the axis
  is its minimum, 0.0098 m.

Sign of det J: it is positive elbow-up (the joint-3 axis above the line from the
joint-2 axis to the point, in the arm's plane) and negative elbow-down. In the
branch θ3 ∈ (0.332, π), sin θ3 > 0 and sign det J = -sign ρ; in θ3 ∈ (π, 5.952),
sign det J = +sign ρ. So crossing θ3 = π, or crossing ρ = 0, flips the sign (and
the rows of J⁻¹ used to map a locked joint into a limitation).
"""

from __future__ import annotations

import functools
import importlib.metadata
import math
import site
import sys
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from qpslide import checks
from qpslide.capsule import Capsule
from qpslide.errors import ModelError
from qpslide.robot import Robot, load_robot

_KINOVA = "example-robot-data/robots/kinova_description/robots/kinova.urdf"


JACO3_LOCKED_WRIST: Mapping[str, float] = MappingProxyType(
    {"j2s6s200_joint_4": 0.0, "j2s6s200_joint_5": math.pi, "j2s6s200_joint_6": 0.0}
)
"""Locked wrist posture [rad]: straight wrist, hand along the forearm."""
JACO3_END_EFFECTOR_FRAME = "j2s6s200_end_effector"
"""The end-effector point: Kinova's tool frame, between the two fingertips."""
JACO3_HOME_ANGLES: tuple[float, float, float] = (0.0, math.pi, 0.5 * math.pi)
"""Home angles (θ1, θ2, θ3) [rad]: upper arm vertical, forearm horizontal."""

JACO3_UPPER_ARM_LENGTH = 0.410
"""a2 [m]: distance between the joint-2 and joint-3 axes."""
JACO3_FOREARM_REACH = 0.5748
"""L3 [m]: distance from the joint-3 axis to the end-effector point."""
JACO3_LATERAL_OFFSET = 0.0098
"""d [m]: constant offset of the end-effector point from axis 1, along axis 2."""
JACO3_ELBOW_SINGULAR_ANGLES: tuple[float, ...] = (math.pi,)
"""θ3 [rad] within the limits where det J = 0 for every (θ1, θ2): arm stretched."""
JACO3_SHOULDER_AXIS_POINT: tuple[float, float, float] = (0.0, 0.0, 0.15675)
"""A point of joint 1's axis, base frame [m]."""
JACO3_SHOULDER_AXIS_DIRECTION: tuple[float, float, float] = (0.0, 0.0, -1.0)
"""Unit direction of joint 1's axis, base frame: θ1 > 0 turns about -z."""

_P = "j2s6s200_"
_JACO3_CAPSULES = (  # (link, p0, p1, radius), p0/p1 in the carrying joint's frame
    ("link_base", (-0.005, 0.0, 0.0245), (-0.005, 0.0, 0.15), 0.0475),
    ("link_1", (0.0, -0.006, -0.1175), (0.0, -0.006, -0.0065), 0.0485),
    ("link_2", (0.0, -0.41, -0.0145), (0.0, 0.0, -0.0145), 0.0445),
    ("link_3", (0.0, 0.005, -0.0115), (0.0, 0.379, -0.0115), 0.0485),
    ("link_6", (-0.0025, 0.4585, -0.0115), (-0.0025, 0.493, -0.0115), 0.056),
    ("link_finger_1", (-0.0025, 0.524, 0.023), (-0.0025, 0.5685, 0.0815), 0.017),
    ("link_finger_2", (-0.0025, 0.524, -0.046), (-0.0025, 0.5685, -0.104), 0.017),
)
JACO3_CAPSULE_MESHES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        _P + "link_base": (_P + "link_base",),
        _P + "link_1": (_P + "link_1",),
        _P + "link_2": (_P + "link_2",),
        _P + "link_3": (_P + "link_3", _P + "link_4", _P + "link_5"),
        _P + "link_6": (_P + "link_6",),
        _P + "link_finger_1": (_P + "link_finger_1", _P + "link_finger_tip_1"),
        _P + "link_finger_2": (_P + "link_finger_2", _P + "link_finger_tip_2"),
    }
)
"""The links whose collision meshes each capsule covers."""
JACO3_SELF_COLLISION_PAIRS: tuple[tuple[str, str], ...] = tuple(
    (_P + a, _P + b)
    for a, b in (
        ("link_base", "link_3"),
        ("link_base", "link_6"),
        ("link_base", "link_finger_1"),
        ("link_base", "link_finger_2"),
        ("link_1", "link_3"),
        ("link_1", "link_6"),
    )
)
"""Capsule pairs apart at home that can collide within the joint limits."""
JACO3_CAPSULE_RADIUS_BOUND = 0.06
"""Every JACO capsule radius is below this [m] (largest: the hand, 0.056)."""


def jaco3() -> Robot:
    """The 3-dof Kinova JACO j2s6s200 of the paper: joints 1-3, wrist locked.

    Returns:
        The robot (nq = 4: joint 1 is continuous, (cos θ1, sin θ1); nv = 3), with
        home ``JACO3_HOME_ANGLES`` and the seven capsules of the module table.

    Raises:
        ModelError: example-robot-data is not installed.
    """
    urdf, share = kinova_urdf()
    capsules = [
        Capsule(_P + n, np.array(p0), np.array(p1), r)
        for n, p0, p1, r in _JACO3_CAPSULES
    ]
    return load_robot(
        urdf,
        locked_joints=JACO3_LOCKED_WRIST,
        end_effector_frame=JACO3_END_EFFECTOR_FRAME,
        package_dirs=[share],
        capsules=capsules,
        self_pairs=JACO3_SELF_COLLISION_PAIRS,
        home_angles=JACO3_HOME_ANGLES,
        name="jaco3",
    )


# --- the full arms ---------------------------------------------------------------

_J = "j2s6s200_joint_"
JACO6_HOME: Mapping[str, float] = MappingProxyType(
    dict(
        zip(
            (f"{_J}{k}" for k in range(1, 7)),
            (0.0, math.pi, 0.5 * math.pi, 0.0, 0.75 * math.pi, 0.0),
            strict=True,
        )
    )
)
"""JACO6 home [rad]: jaco3's home with the wrist bent 45° at joint 5."""
UR5_HOME: Mapping[str, float] = MappingProxyType(
    {
        "shoulder_pan_joint": 0.0,
        "shoulder_lift_joint": -0.5 * math.pi,
        "elbow_joint": 0.5 * math.pi,
        "wrist_1_joint": -0.5 * math.pi,
        "wrist_2_joint": -0.5 * math.pi,
        "wrist_3_joint": 0.0,
    }
)
"""UR5 home [rad]: upper arm vertical, forearm horizontal, tool pointing down."""
UR5_WRIST_LOCK: Mapping[str, float] = MappingProxyType(
    {j: UR5_HOME[j] for j in ("wrist_1_joint", "wrist_2_joint", "wrist_3_joint")}
)
"""``ur5(locked_joints=UR5_WRIST_LOCK)``: the 3-joint UR5, wrist at home."""
PANDA_HOME: Mapping[str, float] = MappingProxyType(
    dict(
        zip(
            (f"panda_joint{k}" for k in range(1, 8)),
            (
                0.0,
                -0.25 * math.pi,
                0.0,
                -0.75 * math.pi,
                0.0,
                0.5 * math.pi,
                0.25 * math.pi,
            ),
            strict=True,
        )
    )
)
"""Panda home [rad]: the SRDF's ``default`` ("ready") posture."""
PANDA_FINGERS: Mapping[str, float] = MappingProxyType(
    {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
)
"""The Panda's fingers, always locked [m]: 4 cm apart."""
PANDA_LOCK_TO_3: Mapping[str, float] = MappingProxyType(
    {f"panda_joint{k}": PANDA_HOME[f"panda_joint{k}"] for k in (3, 5, 6, 7)}
)
"""``panda(locked_joints=PANDA_LOCK_TO_3)``: joints 1, 2, 4 move, the rest at home."""
_KINOVA_SRDF = "example-robot-data/robots/kinova_description/srdf/kinova.srdf"
_UR5 = "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
_UR5_SRDF = "example-robot-data/robots/ur_description/srdf/ur5.srdf"
_PANDA = "example-robot-data/robots/panda_description/urdf/panda.urdf"
_PANDA_SRDF = "example-robot-data/robots/panda_description/srdf/panda.srdf"


def jaco6(locked_joints: Mapping[str, float] | None = None) -> Robot:
    """The full 6-joint Kinova JACO j2s6s200 (``kinova.urdf``).

    End-effector point: ``j2s6s200_end_effector``, as for :func:`jaco3`.
    Capsules fitted to each link's collision mesh (:mod:`qpslide.capsule_fit`);
    self-collision pairs from the sweep (:mod:`qpslide.self_collision`).

    Args:
        locked_joints: Joints to lock [rad]; e.g. ``JACO3_LOCKED_WRIST`` gives
            jaco3's 3 joints (with fitted capsules, one per link, where
            :func:`jaco3` has its hand-made table).

    Returns:
        The robot; home: ``JACO6_HOME`` of the joints left unlocked.
    """
    urdf, share = kinova_urdf()
    return _arm(
        urdf,
        share,
        "jaco6",
        JACO3_END_EFFECTOR_FRAME,
        JACO6_HOME,
        checks.values_by_name("locked_joints", locked_joints, "rad"),
        None,
    )


def ur5(locked_joints: Mapping[str, float] | None = None) -> Robot:
    """The Universal Robots UR5 of example-robot-data (``ur5_robot.urdf``).

    End-effector point: ``tool0`` (the flange). Joints ±2π (elbow ±π), speed
    limits 3.15 rad/s (joints 1-3) and 3.2 rad/s (wrist). Self-collision pairs:
    from the sweep (:mod:`qpslide.self_collision`); ``srdf/ur5.srdf`` is read
    for reporting only (``robot.pair_selection.srdf_kept``).

    Args:
        locked_joints: Joints to lock [rad]; ``UR5_WRIST_LOCK`` leaves the 3
            joints the position-only controller needs.

    Returns:
        The robot; home: ``UR5_HOME`` of the joints left unlocked.
    """
    urdf, share = example_robot_data(_UR5)
    return _arm(
        urdf,
        share,
        "ur5",
        "tool0",
        UR5_HOME,
        checks.values_by_name("locked_joints", locked_joints, "rad"),
        share / _UR5_SRDF,
    )


def panda(locked_joints: Mapping[str, float] | None = None) -> Robot:
    """The Franka Emika Panda of example-robot-data (``panda.urdf``), fingers locked.

    End-effector point: ``panda_hand_tcp``, between the fingertips. Speed
    limits 2.175 rad/s (joints 1-4) and 2.61 rad/s (5-7). The fingers are
    locked at ``PANDA_FINGERS``. Self-collision pairs: from the sweep
    (:mod:`qpslide.self_collision`); ``srdf/panda.srdf`` is read for reporting
    only (``robot.pair_selection.srdf_kept``).

    Args:
        locked_joints: More joints to lock [rad]; ``PANDA_LOCK_TO_3`` leaves
            joints 1, 2, 4.

    Returns:
        The robot; home: ``PANDA_HOME`` of the joints left unlocked.
    """
    urdf, share = example_robot_data(_PANDA)
    locks = {
        **PANDA_FINGERS,
        **checks.values_by_name("locked_joints", locked_joints, "rad"),
    }
    return _arm(
        urdf, share, "panda", "panda_hand_tcp", PANDA_HOME, locks, share / _PANDA_SRDF
    )


def _arm(
    urdf: Path,
    share: Path,
    name: str,
    frame: str,
    home: Mapping[str, float],
    locks: dict[str, float],
    srdf: Path | None,
) -> Robot:
    return load_robot(
        urdf,
        end_effector_frame=frame,
        locked_joints=locks,
        package_dirs=[share],
        srdf=srdf,
        home_angles=[a for j, a in home.items() if j not in locks],
        name=name,
    )


# --- finding example-robot-data ----------------------------------------------------


@functools.lru_cache(maxsize=1)
def kinova_urdf() -> tuple[Path, Path]:
    """Locate the JACO j2s6s200 URDF of the installed ``example-robot-data``.

    Returns:
        ``(urdf_path, package_dir)``, see :func:`example_robot_data`.

    Raises:
        ModelError: Not found; the message says what to install.
    """
    return example_robot_data(_KINOVA)


def example_robot_data(relative: str) -> tuple[Path, Path]:
    """Locate a file of the installed ``example-robot-data``.

    Looks in the files the ``example-robot-data`` distribution declares (the pip
    wheel installs them under ``<site-packages>/cmeel.prefix/share``), then in
    ``cmeel.prefix/share`` of every site directory, ``sys.prefix/share`` and
    ``/opt/openrobots/share`` (conda, robotpkg).

    Args:
        relative: Path below the share directory, e.g.
            ``"example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"``.

    Returns:
        ``(path, package_dir)``; ``package_dir`` (the share directory) resolves
        the URDFs' ``package://example-robot-data/...`` mesh URIs.

    Raises:
        ModelError: Not found; the message says what to install.
    """
    shares = _candidate_shares()
    for share in shares:
        if (share / relative).is_file():
            return share / relative, share
    prefix = "example-robot-data/robots/"
    installed = [s for s in shares if (s / prefix).is_dir()]
    if installed:
        where = installed[0]
        if (where / prefix / relative).is_file():
            hint = f"Did you mean {prefix + relative!r}? "
        else:
            hint = ""
        raise ModelError(
            f"{relative!r} is not a file of the installed example-robot-data "
            f"(looked below {where}). {hint}Paths are relative to that share "
            f"directory and start with {prefix!r}; its robots are in "
            f"{where / prefix}"
        )
    raise ModelError(
        f"{Path(relative).name} of example-robot-data was not found; "
        "install it with `pip install example-robot-data` (or "
        "`conda install -c conda-forge example-robot-data`)"
    )


def _candidate_shares() -> list[Path]:
    shares = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        dist = None
    for f in (dist.files or ()) if dist else ():
        if f.as_posix().endswith(_KINOVA):
            shares.append(Path(str(dist.locate_file(f))).parents[4])
            break
    dirs = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    shares += [Path(d) / "cmeel.prefix" / "share" for d in dirs if d]
    shares += [Path(sys.prefix) / "share", Path("/opt/openrobots/share")]
    return shares
