"""Ready-made robots: the paper's 3-dof Kinova JACO (:func:`jaco3`).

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

Capsules, fitted by :func:`fit_capsule` to the URDF collision-mesh vertices of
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

Every mesh vertex lies inside its capsule with 0.5-1 mm to spare; every radius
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
import itertools
import math
import site
import sys
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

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
        home_angles=JACO3_HOME_ANGLES,
        name="jaco3",
    )


@functools.lru_cache(maxsize=1)
def kinova_urdf() -> tuple[Path, Path]:
    """Locate the JACO j2s6s200 URDF of the installed ``example-robot-data``.

    Looks in the files the ``example-robot-data`` distribution declares (the pip
    wheel installs them under ``<site-packages>/cmeel.prefix/share``), then in
    ``cmeel.prefix/share`` of every site directory, ``sys.prefix/share`` and
    ``/opt/openrobots/share`` (conda, robotpkg).

    Returns:
        ``(urdf_path, package_dir)``; ``package_dir`` resolves the URDF's
        ``package://example-robot-data/...`` mesh URIs.

    Raises:
        ModelError: Not found; the message says what to install.
    """
    for share in _candidate_shares():
        if (share / _KINOVA).is_file():
            return share / _KINOVA, share
    raise ModelError(
        "the Kinova JACO model (example-robot-data's kinova.urdf) was not found; "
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


def fit_capsule(
    name: str, points: np.ndarray, axis: np.ndarray | None = None
) -> Capsule:
    """A small capsule containing every point (how the JACO table was made).

    The axis direction ``u`` is ``axis``, or the points' principal direction
    refined by a pattern search on the volume. The axis line passes through the
    centre of the minimum enclosing circle (radius ``R0``) of the points
    projected on the plane normal to ``u``. For each radius ``R`` in
    ``[R0, 1.6 R0]`` the shortest segment covering the points is exact: a point
    at axial coordinate ``t`` and distance ``d <= R`` from the line is inside iff
    ``t0 - h <= t <= t1 + h`` with ``h = sqrt(R² - d²)``; the ``R`` of least
    volume is kept.

    Args:
        name: Capsule name (the link it covers).
        points: Points in one frame [m]. Shape (N, 3).
        axis: Wanted axis direction in that frame, or None. Shape (3,).

    Returns:
        The capsule, in the points' frame (radius 0 if the points are collinear
        along ``u``).
    """
    p = np.asarray(points, dtype=float)
    if axis is not None:
        return _fit_along(name, p, np.asarray(axis, dtype=float))[1]
    c = p.mean(axis=0)
    u = np.linalg.eigh(np.cov((p - c).T))[1][:, -1]
    best = _fit_along(name, p, u)
    step = 0.05
    while step > 1e-4:
        e1, e2 = _normal_basis(best[2])
        trials = [best[2] + step * s * e for e in (e1, e2) for s in (1.0, -1.0)]
        better = min((_fit_along(name, p, v) for v in trials), key=lambda b: b[0])
        if better[0] < best[0]:
            best = better
        else:
            step *= 0.5
    return best[1]


def _normal_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e1 = np.cross(u, np.eye(3)[np.argmin(np.abs(u))])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def _fit_along(
    name: str, p: np.ndarray, u: np.ndarray
) -> tuple[float, Capsule, np.ndarray]:
    """Least-volume capsule of axis direction ``u``: (volume, capsule, unit u)."""
    u = u / np.linalg.norm(u)
    e1, e2 = _normal_basis(u)
    c = p.mean(axis=0)
    plane = (p - c) @ np.column_stack((e1, e2))
    centre = _enclosing_circle(plane)
    d2 = np.einsum("ij,ij->i", plane - centre, plane - centre)
    origin = c + centre[0] * e1 + centre[1] * e2
    t = (p - origin) @ u
    best = (math.inf, 0.0, 0.0, 0.0)
    for r in math.sqrt(d2.max()) * np.linspace(1.0, 1.6, 61):
        h = np.sqrt(np.maximum(r * r - d2, 0.0))
        t0, t1 = (t + h).min(), (t - h).max()
        if t0 > t1:  # the points fit in a sphere: any centre in [t1, t0] works
            t0 = t1 = 0.5 * (t0 + t1)
        vol = math.pi * r * r * (t1 - t0 + 4.0 * r / 3.0)
        best = min(best, (vol, r, t0, t1))
    vol, r, t0, t1 = best
    return vol, Capsule(name, origin + t0 * u, origin + t1 * u, float(r)), u


def _enclosing_circle(xy: np.ndarray) -> np.ndarray:
    """Centre of the smallest circle containing the 2-D points. Shape (2,).

    Active set: solve exactly (every pair and triple) for a few support points,
    add the farthest point outside, repeat until none is.
    """
    far = np.argsort(np.einsum("ij,ij->i", xy - xy.mean(0), xy - xy.mean(0)))
    support = list(far[-4:])
    while True:
        centre, r2 = _circle_of_few(xy[support])
        d2 = np.einsum("ij,ij->i", xy - centre, xy - centre)
        worst = int(np.argmax(d2))
        if d2[worst] <= r2 * (1.0 + 1e-12) or worst in support:
            return centre
        support.append(worst)


def _circle_of_few(pts: np.ndarray) -> tuple[np.ndarray, float]:
    """Smallest circle through 2 or 3 of ``pts`` containing all (brute force)."""
    n = len(pts)
    i, j = np.triu_indices(n, 1)
    centres = [0.5 * (pts[i] + pts[j])]
    triples = np.array(list(itertools.combinations(range(n), 3)), int).reshape(-1, 3)
    a, b, c = pts[triples[:, 0]], pts[triples[:, 1]], pts[triples[:, 2]]
    ab, ac = b - a, c - a
    det = 2.0 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])
    ok = np.abs(det) > 1e-15
    n2b, n2c = np.einsum("ij,ij->i", ab, ab), np.einsum("ij,ij->i", ac, ac)
    off = np.column_stack(
        (ac[:, 1] * n2b - ab[:, 1] * n2c, ab[:, 0] * n2c - ac[:, 0] * n2b)
    )
    centres.append(a[ok] + off[ok] / det[ok, None])
    cand = np.vstack(centres)
    r2 = ((pts[None, :, :] - cand[:, None, :]) ** 2).sum(-1).max(axis=1)
    k = int(np.argmin(r2))
    return cand[k], float(r2[k])
