"""The arms of qpslide.robots and load_robot's automatic geometry.

Fitted capsules enclose every vertex of the URDF collision geometry (loaded
here independently, by Pinocchio's default loader, on each robot's own reduced
model); homes; URDF velocity limits; self-collision pairs; refusals.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import qpslide
from qpslide import capsule_fit, robots
from qpslide.capsule import Capsule
from qpslide.capsule_fit import CAPSULE_MARGIN, segment_distances
from qpslide.errors import ModelError
from qpslide.robot import Robot, load_robot
from qpslide.robots import (
    JACO3_LOCKED_WRIST,
    JACO3_SELF_COLLISION_PAIRS,
    PANDA_LOCK_TO_3,
    UR5_HOME,
    UR5_WRIST_LOCK,
    example_robot_data,
)
from qpslide.self_collision import (
    SWEEP_SAFETY,
    capsule_gaps,
    joint_placements,
    segment_distance,
    self_collision_pairs,
    srdf_disabled_pairs,
)

UR5_URDF = "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
PANDA_SRDF = "example-robot-data/robots/panda_description/srdf/panda.srdf"
FACTORIES = {
    "jaco6": robots.jaco6,
    "ur5": robots.ur5,
    "panda": robots.panda,
    "jaco6-3": lambda: robots.jaco6(JACO3_LOCKED_WRIST),
    "ur5-3": lambda: robots.ur5(UR5_WRIST_LOCK),
    "panda-3": lambda: robots.panda(PANDA_LOCK_TO_3),
}
FULL = ("jaco6", "ur5", "panda")
SIGMA_POSITION = 0.15
"""[m] Smallest singular value of each home's position Jacobian is above this."""
SIGMA_TWIST = 0.1
"""Smallest singular value of the full arms' 6 x nv Jacobian (m and rad) at home."""
HOME_MARGIN = 0.5
"""[rad] Each home joint angle is this far inside its limits."""


@pytest.fixture(scope="module", params=list(FACTORIES))
def arm(request) -> Robot:
    return FACTORIES[request.param]()


@pytest.fixture(scope="module")
def full_arms() -> dict[str, Robot]:
    return {name: FACTORIES[name]() for name in FULL}


_LOADER = coal.CachedMeshLoader()  # Pinocchio's default BVH, each mesh read once


def urdf_shapes(robot: Robot) -> dict[str, list[tuple[int, np.ndarray]]]:
    """Per link: (carrying joint, vertices in that joint's frame) of each object.

    Meshes give their BVH vertices, boxes their corners: what a capsule must
    contain (it is convex).
    """
    geom = pin.buildGeomFromUrdf(
        robot.model,
        str(robot.urdf_path),
        pin.GeometryType.COLLISION,
        package_dirs=robot.package_dirs,
        mesh_loader=_LOADER,
    )
    out: dict[str, list[tuple[int, np.ndarray]]] = {}
    for obj in geom.geometryObjects:
        g = obj.geometry
        if isinstance(g, coal.Box):
            corners = itertools.product((-1.0, 1.0), repeat=3)
            v = np.array(list(corners)) * g.halfSide
        else:
            v = np.asarray(g.vertices())
        pts = v @ obj.placement.rotation.T + obj.placement.translation
        link = robot.model.frames[obj.parentFrame].name
        out.setdefault(link, []).append((obj.parentJoint, pts))
    return out


# --- capsules ---------------------------------------------------------------------


def test_every_collision_vertex_is_inside_its_capsule_with_the_margin(arm) -> None:
    shapes = urdf_shapes(arm)
    caps = {c.name: c for c in arm.capsules}
    assert sorted(caps) == sorted(shapes)  # one capsule per link with geometry
    for link, objects in shapes.items():
        c = caps[link]
        joint = arm.model.frames[arm.model.getFrameId(link)].parentJoint
        for carrier, pts in objects:
            assert carrier == joint
            d = segment_distances(pts, c.p0, c.p1)
            assert d.max() <= c.radius - CAPSULE_MARGIN + 1e-12, link
    # link_geometries: the same points, in the same (carrying joint) frames
    mine = capsule_fit.link_geometries(arm.model, arm.urdf_path, arm.package_dirs)
    assert sorted(mine) == sorted(shapes)
    for link, objects in shapes.items():
        theirs = np.vstack([p for _, p in objects])
        np.testing.assert_allclose(mine[link].points.min(0), theirs.min(0), atol=1e-9)
        np.testing.assert_allclose(mine[link].points.max(0), theirs.max(0), atol=1e-9)


def test_jaco3_table_encloses_its_meshes_with_the_documented_spare() -> None:
    """jaco3 keeps its hand-made table: 0.3-0.8 mm between mesh and surface."""
    robot = robots.jaco3()
    shapes = urdf_shapes(robot)
    for c in robot.capsules:
        links = robots.JACO3_CAPSULE_MESHES[c.name]
        pts = np.vstack([p for link in links for _, p in shapes[link]])
        spare = c.radius - segment_distances(pts, c.p0, c.p1).max()
        assert 0.3e-3 < spare < 0.8e-3, (c.name, spare)


def test_fitted_capsules_are_tight(arm) -> None:
    shapes = urdf_shapes(arm)
    for c in arm.capsules:
        pts = np.vstack([p for _, p in shapes[c.name]])
        # the radius is the farthest vertex plus the margin, no more
        d = segment_distances(pts, c.p0, c.p1).max()
        assert d == pytest.approx(c.radius - CAPSULE_MARGIN, abs=1e-9)
        # volume within a factor of the bounding box aligned with the axis
        u = c.p1 - c.p0
        u = u / np.linalg.norm(u) if c.length > 1e-9 else np.array([0.0, 0, 1])
        e1 = np.cross(u, np.eye(3)[np.argmin(np.abs(u))])
        e1 /= np.linalg.norm(e1)
        local = pts @ np.column_stack((u, e1, np.cross(u, e1)))
        plane = local[:, 1:] - local[:, 1:].mean(axis=0)
        plane = plane @ np.linalg.eigh(np.cov(plane.T))[1]
        box = np.ptp(local[:, 0]) * np.prod(np.ptp(plane, axis=0))
        volume = math.pi * c.radius**2 * (c.length + 4.0 * c.radius / 3.0)
        assert 0.85 < volume / box < 3.8, (c.name, volume / box)  # as documented


def test_capsules_of_primitives_enclose_them(tmp_path: Path) -> None:
    """Cylinder, sphere and box geometry: points sampled on their surfaces."""
    urdf = _write_urdf(
        tmp_path,
        link1="<cylinder radius='0.04' length='0.3'/>",
        link2="<sphere radius='0.05'/>",
        link2_origin="0.1 0.02 0.2",
    )
    robot = load_robot(urdf, end_effector_frame="tool")
    caps = {c.name: c for c in robot.capsules}
    a = np.linspace(0.0, 2.0 * np.pi, 721)
    z = np.linspace(-0.15, 0.15, 31)
    rim = np.array([[0.04 * math.cos(t), 0.04 * math.sin(t), h] for t in a for h in z])
    rng = np.random.default_rng(0)
    ball = rng.normal(size=(5000, 3))
    ball = 0.05 * ball / np.linalg.norm(ball, axis=1, keepdims=True)
    ball += [0.1, 0.02, 0.2]
    for link, pts in (("link1", rim), ("link2", ball)):
        c = caps[link]
        frame = robot.model.frames[robot.model.getFrameId(link)].placement
        local = pts @ frame.rotation.T + frame.translation
        d = segment_distances(local, c.p0, c.p1)
        assert d.max() <= c.radius - CAPSULE_MARGIN + 1e-12
    # a cylinder's capsule: a little wider than the cylinder, as long
    assert caps["link1"].radius < 0.045 + CAPSULE_MARGIN
    assert caps["link1"].length + 2 * caps["link1"].radius < 0.3 + 0.1
    # a sphere's capsule is the sphere plus the margin
    assert caps["link2"].radius == pytest.approx(0.05 + CAPSULE_MARGIN, abs=1e-6)


def test_fit_link_capsule_handles_balls_exactly() -> None:
    geom = capsule_fit.LinkGeometry(
        "l", np.zeros((0, 3)), np.array([[0, 0, 0, 0.02], [0.2, 0, 0, 0.03]])
    )
    c = capsule_fit.fit_link_capsule(geom, margin=0.0)
    assert capsule_fit.enclosing_radius(geom, c.p0, c.p1) <= c.radius + 1e-12
    assert c.radius == pytest.approx(0.03, abs=2e-3)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 60),
    st.integers(0, 3),
    st.floats(0.0, 0.01),
    st.integers(0, 2**32 - 1),
)
def test_fit_link_capsule_always_encloses(
    n_points: int, n_balls: int, margin: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    stretch = rng.uniform(0.01, 0.5, 3)
    points = rng.normal(size=(n_points, 3)) * stretch + rng.normal(size=3)
    balls = np.column_stack(
        (rng.normal(size=(n_balls, 3)) * stretch, rng.uniform(0, 0.05, n_balls))
    )
    geom = capsule_fit.LinkGeometry("l", points, balls)
    c = capsule_fit.fit_link_capsule(geom, margin)
    need = capsule_fit.enclosing_radius(geom, c.p0, c.p1)
    assert need == pytest.approx(c.radius - margin, abs=1e-12)
    d = segment_distances(points, c.p0, c.p1)
    assert d.max() <= c.radius - margin + 1e-12
    if n_balls:
        far = segment_distances(balls[:, :3], c.p0, c.p1) + balls[:, 3]
        assert far.max() <= c.radius - margin + 1e-12


def test_load_robot_checks_margin_and_pairs(tmp_path: Path) -> None:
    urdf = _write_urdf(tmp_path, link2="<box size='0.05 0.05 0.2'/>")
    for bad in (-1e-3, math.nan):
        with pytest.raises(qpslide.InvalidInputError, match="capsule_margin"):
            load_robot(urdf, end_effector_frame="tool", capsule_margin=bad)
    for pairs in ([("base", "nope")], [("link1", "link1")]):
        with pytest.raises(ModelError, match="self_pairs"):
            load_robot(urdf, end_effector_frame="tool", self_pairs=pairs)
    with pytest.raises(qpslide.InvalidInputError, match="self_pairs"):  # not a pair
        load_robot(urdf, end_effector_frame="tool", self_pairs=["base"])
    wide = load_robot(urdf, end_effector_frame="tool", capsule_margin=0.01)
    thin = load_robot(urdf, end_effector_frame="tool", capsule_margin=0.0)
    for a, b in zip(wide.capsules, thin.capsules, strict=True):
        assert a.radius == pytest.approx(b.radius + 0.01, abs=1e-12)
    given = load_robot(urdf, end_effector_frame="tool", self_pairs=[("base", "link2")])
    assert given.self_collision_pairs == (("base", "link2"),)
    assert given.pair_selection is None


def test_a_missing_mesh_says_to_pass_package_dirs(tmp_path: Path) -> None:
    urdf = _write_urdf(tmp_path, link2="<mesh filename='package://nowhere/link2.stl'/>")
    with pytest.raises(ModelError, match="package_dirs"):
        load_robot(urdf, end_effector_frame="tool")


def test_fitted_capsules_are_cached_per_urdf() -> None:
    a, b = robots.ur5(), robots.ur5(UR5_WRIST_LOCK)
    info = capsule_fit._cached_link_capsules.cache_info()
    assert info.hits >= 1
    # same capsule seen from the two models: the wrist links ride on another
    # joint in the reduced model, so compare in the world at home
    world_a = {c.name: c for c in a.kinematics(a.home).capsules_world}
    world_b = {c.name: c for c in b.kinematics(b.home).capsules_world}
    for name, c in world_a.items():
        np.testing.assert_allclose(world_b[name].p0, c.p0, atol=1e-12)
        np.testing.assert_allclose(world_b[name].p1, c.p1, atol=1e-12)


# --- homes, names, limits ----------------------------------------------------------


def test_home_is_inside_the_limits_and_not_singular(arm) -> None:
    arm.check_configuration(arm.home)
    a = arm.angles(arm.home)
    finite = np.isfinite(arm.lower)
    assert np.all(a[finite] - arm.lower[finite] > HOME_MARGIN)
    assert np.all(arm.upper[finite] - a[finite] > HOME_MARGIN)
    jac = arm.end_effector_jacobian(arm.home)
    assert np.linalg.svd(jac, compute_uv=False)[-1] > SIGMA_POSITION
    # the hand in front of the base, above it
    p = arm.end_effector_position(arm.home)
    assert np.hypot(p[0], p[1]) > 0.3 and p[2] > 0.2
    # every kept self-collision pair starts outside the safety distance, with
    # its allowance (none violated at home): the UR5's wrist_2/ee_link
    # capsules, 0.3 mm apart in every configuration, are adjacent by design
    # and left out
    sel = arm.pair_selection
    assert sel is not None
    caps = {c.name: c for c in arm.kinematics(arm.home).capsules_world}
    for a, b in sel.pairs:
        ca, cb = caps[a], caps[b]
        gap = segment_distance(ca.p0, ca.p1, cb.p0, cb.p1) - ca.radius - cb.radius
        assert gap + sel.allowances.get((a, b), 0.0) >= SWEEP_SAFETY, (a, b, gap)
    if (arm.name, arm.nv) == ("ur5", 6):
        assert sel.dropped[("wrist_2_link", "ee_link")] == "adjacent"


def test_full_arms_home_twist_jacobian_is_not_singular(full_arms) -> None:
    for robot in full_arms.values():
        data = robot.model.createData()
        fid = robot.model.getFrameId(robot.end_effector_frame)
        pin.computeJointJacobians(robot.model, data, robot.home)
        jac = pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        assert jac.shape == (6, robot.nv)
        assert np.linalg.svd(jac, compute_uv=False)[-1] > SIGMA_TWIST, robot.name


def test_models_keep_the_urdf_names_and_velocity_limits(full_arms) -> None:
    expected = {
        "jaco6": [0.628318530718] * 3 + [0.837758040957] * 3,
        "ur5": [3.15] * 3 + [3.2] * 3,
        "panda": [2.175] * 4 + [2.61] * 3,
    }
    joints = {
        "jaco6": [f"j2s6s200_joint_{k}" for k in range(1, 7)],
        "ur5": list(UR5_HOME),
        "panda": [f"panda_joint{k}" for k in range(1, 8)],
    }
    for name, robot in full_arms.items():
        np.testing.assert_allclose(robot.velocity_limits, expected[name])
        assert list(robot.joint_names) == joints[name]
        frames = {f.name for f in robot.model.frames}
        assert {c.name for c in robot.capsules} <= frames
    reduced = robots.panda(PANDA_LOCK_TO_3)
    assert reduced.joint_names == ("panda_joint1", "panda_joint2", "panda_joint4")
    np.testing.assert_allclose(reduced.velocity_limits, [2.175] * 3)
    assert robots.ur5(UR5_WRIST_LOCK).nv == 3


# --- self-collision pairs ------------------------------------------------------------


def test_panda_pairs_come_from_the_sweep_not_its_srdf(full_arms) -> None:
    robot = full_arms["panda"]
    disabled = srdf_disabled_pairs(example_robot_data(PANDA_SRDF)[0])
    assert len(disabled) == 35
    assert frozenset(("panda_link0", "panda_link1")) in disabled
    sel = robot.pair_selection
    assert sel is not None and sel.source == "sweep"
    # the SRDF is only reported: pairs it disables that the sweep keeps
    assert set(sel.srdf_kept) == {
        p for p in robot.self_collision_pairs if frozenset(p) in disabled
    }
    assert ("panda_link5", "panda_hand") in sel.srdf_kept
    names = [c.name for c in robot.capsules]
    for key in itertools.combinations(names, 2):
        assert (key in sel.dropped) != (key in robot.self_collision_pairs)
    assert ("panda_link0", "panda_hand") in robot.self_collision_pairs


def test_the_sweep_finds_jaco3_pairs_and_one_it_missed() -> None:
    """On jaco3's own capsules the sweep gives its table, plus (base, link_2).

    The table was made by a scan at θ1 = 0, where the two stay 0.45 mm apart;
    the base capsule's axis is 5 mm off joint 1's axis, so at θ1 = -76° with θ2
    at a limit link_2's capsule overlaps the base's by up to 2.3 mm.
    """
    robot = robots.jaco3()
    sel = self_collision_pairs(robot.model, robot.capsules, robot.home, clearance=0.0)
    base_2 = ("j2s6s200_link_base", "j2s6s200_link_2")
    assert set(sel.pairs) == {*JACO3_SELF_COLLISION_PAIRS, base_2}
    caps = {
        c.name: c
        for c in robot.kinematics(
            robot.configuration([-1.3265, robot.lower[1], 2.0])
        ).capsules_world
    }
    a, b = caps[base_2[0]], caps[base_2[1]]
    gap = segment_distance(a.p0, a.p1, b.p0, b.p1) - a.radius - b.radius
    assert -3e-3 < gap < -1.5e-3


def test_jaco6_pairs_come_from_adjacency_and_the_sweep(full_arms) -> None:
    robot = full_arms["jaco6"]
    sel = robot.pair_selection
    assert sel is not None and sel.source == "sweep"
    joint = {
        c.name: robot.model.frames[robot.model.getFrameId(c.name)].parentJoint
        for c in robot.capsules
    }
    for a, b in sel.pairs:
        ja, jb = joint[a], joint[b]
        assert ja != jb
        assert robot.model.parents[ja] != jb and robot.model.parents[jb] != ja
    for (a, b), why in sel.dropped.items():
        if robot.model.parents[joint[b]] == joint[a]:
            assert why in ("adjacent", "never")  # never: 5 cm apart anywhere
    assert ("j2s6s200_link_1", "j2s6s200_link_6") in sel.pairs
    assert ("j2s6s200_link_2", "j2s6s200_link_3") in sel.dropped


def test_batched_placements_and_gaps_match_pinocchio(full_arms) -> None:
    robot = full_arms["panda"]
    rng = np.random.default_rng(3)
    angles = rng.uniform(robot.lower, robot.upper, (4, robot.nv))
    rot, tr = joint_placements(robot.model, angles)
    data = robot.model.createData()
    names = [c.name for c in robot.capsules]
    joints = [robot.model.frames[robot.model.getFrameId(n)].parentJoint for n in names]
    pairs = list(itertools.combinations(range(len(names)), 2))
    gaps = capsule_gaps(robot.model, robot.capsules, joints, angles, pairs)
    for k, a in enumerate(angles):
        q = robot.configuration(a)
        pin.forwardKinematics(robot.model, data, q)
        for j in range(robot.model.njoints):
            np.testing.assert_allclose(rot[k, j], data.oMi[j].rotation, atol=1e-12)
            np.testing.assert_allclose(tr[k, j], data.oMi[j].translation, atol=1e-12)
        world = robot.kinematics(q).capsules_world
        for m, (i, j) in enumerate(pairs):
            s = np.linspace(0.0, 1.0, 401)[:, None]
            pts = world[j].p0 + s * (world[j].p1 - world[j].p0)
            brute = segment_distances(pts, world[i].p0, world[i].p1).min()
            brute -= world[i].radius + world[j].radius
            assert gaps[k, m] == pytest.approx(brute, abs=2e-3)
            assert gaps[k, m] <= brute + 1e-12


def test_segment_distance_against_dense_sampling() -> None:
    rng = np.random.default_rng(5)
    ends = rng.normal(size=(200, 4, 3))
    ends[:20, 1] = ends[:20, 0]  # degenerate first segment
    ends[20:40, 3] = ends[20:40, 2]  # degenerate second
    ends[40:60, 3] = ends[40:60, 2] + (ends[40:60, 1] - ends[40:60, 0])  # parallel
    d = segment_distance(ends[:, 0], ends[:, 1], ends[:, 2], ends[:, 3])
    s = np.linspace(0.0, 1.0, 2001)[:, None]
    for k, (p0, p1, q0, q1) in enumerate(ends):
        # exact point-segment distances along a fine sampling of one segment
        brute = segment_distances(p0 + s * (p1 - p0), q0, q1).min()
        assert d[k] <= brute + 1e-12
        assert d[k] == pytest.approx(brute, abs=2e-3)


# --- load_robot: refusals, hand-made capsules ----------------------------------------


def _write_urdf(
    tmp: Path,
    link1: str = "<box size='0.05 0.05 0.3'/>",
    link2: str | None = None,
    link2_origin: str = "0 0 0.1",
    base: str = "<box size='0.2 0.2 0.1'/>",
) -> Path:
    """base (box) -j1-> link1 -j2-> link2 (visual; collision if given) -> tool."""

    def collision(g: str | None, xyz: str = "0 0 0") -> str:
        if g is None:
            return ""
        return f"<collision><origin xyz='{xyz}'/><geometry>{g}</geometry></collision>"

    inertial = (
        "<inertial><mass value='1'/>"
        "<inertia ixx='1' iyy='1' izz='1' ixy='0' ixz='0' iyz='0'/></inertial>"
    )
    visual = "<visual><geometry><box size='0.05 0.05 0.2'/></geometry></visual>"
    joint = (
        "<joint name='{n}' type='revolute'><parent link='{p}'/><child link='{c}'/>"
        "<origin xyz='{o}'/><axis xyz='0 1 0'/>"
        "<limit lower='-2' upper='2' velocity='1' effort='1'/></joint>"
    )
    text = (
        "<robot name='toy'>"
        f"<link name='base'>{collision(base or None)}{visual}</link>"
        f"<link name='link1'>{inertial}{visual}{collision(link1)}</link>"
        f"<link name='link2'>{inertial}{visual}"
        f"{collision(link2, link2_origin)}</link>"
        "<link name='tool'/>"
        + joint.format(n="j1", p="base", c="link1", o="0 0 0.1")
        + joint.format(n="j2", p="link1", c="link2", o="0 0 0.3")
        + "<joint name='jt' type='fixed'><parent link='link2'/><child link='tool'/>"
        "<origin xyz='0 0 0.2'/></joint></robot>"
    )
    path = tmp / "toy.urdf"
    path.write_text(text)
    return path


def test_a_moving_link_without_geometry_is_refused(tmp_path: Path) -> None:
    urdf = _write_urdf(tmp_path)  # link2: visual and mass, no collision
    with pytest.raises(ModelError, match=r"moving links \['link2'\].*unprotected"):
        load_robot(urdf, end_effector_frame="tool")
    with pytest.raises(ModelError, match="link2"):
        load_robot(urdf, end_effector_frame="tool", locked_joints={"j2": 0.5})
    robot = load_robot(urdf, end_effector_frame="tool", unprotected_links=["link2"])
    assert [c.name for c in robot.capsules] == ["base", "link1"]
    assert robot.unprotected_links == ("link2",)
    # the base moves with no joint: it needs no geometry
    bare_base = _write_urdf(tmp_path, base="", link2="<box size='0.05 0.05 0.2'/>")
    robot = load_robot(bare_base, end_effector_frame="tool")
    assert [c.name for c in robot.capsules] == ["link1", "link2"]
    with pytest.raises(ModelError, match="not links of the URDF"):
        load_robot(urdf, end_effector_frame="tool", unprotected_links=["nope"])


def test_hand_made_capsules_must_cover_every_moving_body(tmp_path: Path) -> None:
    urdf = _write_urdf(tmp_path, link2="<box size='0.05 0.05 0.2'/>")
    one = [Capsule("link1", np.zeros(3), np.array([0, 0, 0.3]), 0.04)]
    with pytest.raises(ModelError, match=r"\['link2'\] have no capsule"):
        load_robot(urdf, end_effector_frame="tool", capsules=one)
    with pytest.raises(ModelError, match="link1"):
        load_robot(urdf, end_effector_frame="tool", capsules=[])
    robot = load_robot(
        urdf, end_effector_frame="tool", capsules=one, unprotected_links=["link2"]
    )
    assert [c.name for c in robot.capsules] == ["link1"]
    auto = load_robot(urdf, end_effector_frame="tool")
    assert [c.name for c in auto.capsules] == ["base", "link1", "link2"]


# --- the case: a reduced UR5 now sees the sphere in front of its hand -------


def test_reduced_ur5_gets_capsules_and_stops_at_a_sphere_before_the_hand() -> None:
    urdf, _ = example_robot_data(UR5_URDF)
    robot = load_robot(urdf, locked_joints=UR5_WRIST_LOCK, end_effector_frame="tool0")
    assert robot.nv == 3 and len(robot.capsules) == 8
    q = robot.configuration([UR5_HOME[j] for j in robot.joint_names])
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    tool = data.oMf[robot.model.getFrameId("tool0")]
    ahead = tool.rotation[:, 2]  # the tool's approach axis
    centre, radius = tool.translation + 0.1 * ahead, 0.05
    scene = qpslide.Scene([qpslide.Sphere(center=tuple(centre), radius=radius)])
    controller = qpslide.SlidingController(
        robot, scene, self_pairs=robot.self_collision_pairs
    )
    shapes = urdf_shapes(robot)
    seen, closest = set(), np.inf
    for _ in range(200):
        step = controller.step(q, 0.2 * ahead, 0.01)
        q = robot.integrate(q, step.qdot, 0.01)
        seen |= {label for label in step.active if "sphere" in label}
        pin.forwardKinematics(robot.model, data, q)
        for objects in shapes.values():
            for joint, pts in objects:
                world = pts @ data.oMi[joint].rotation.T + data.oMi[joint].translation
                gap = np.linalg.norm(world - centre, axis=1).min() - radius
                closest = min(closest, gap)
    assert any("wrist_3_link" in s or "ee_link" in s for s in seen)
    assert closest > controller.activation.safety_distance - 1e-3


def test_a_link_and_a_joint_sharing_a_name_load_or_say_why() -> None:
    """z1's ``gripperStator`` is a link and a joint: the link's frame is meant."""
    z1, _ = example_robot_data("example-robot-data/robots/z1_description/urdf/z1.urdf")
    arm = load_robot(
        z1,
        end_effector_frame="gripperStator",
        locked_joints={"jointGripper": 0.0},
        unprotected_links=["link01", "link05"],
        # its neutral posture is folded flat, link02's capsule inside link03's
        # (a self pair violated there): start unfolded
        home_angles=[0.0, 1.2, -1.5, 0.0, 0.0, 0.0],
    )
    step = qpslide.SlidingController(arm, qpslide.Scene()).step(
        arm.home, [0.02, 0.0, 0.01], 0.01
    )
    np.testing.assert_allclose(step.velocity, [0.02, 0.0, 0.01], atol=1e-10)
    so100, _ = example_robot_data(
        "example-robot-data/robots/so_arm_description/urdf/so100.urdf"
    )
    with pytest.raises(ModelError, match="shares its name"):
        load_robot(so100, end_effector_frame="gripper", locked_joints={"gripper": 0.0})


def test_example_robot_data_names_the_prefix_it_expects() -> None:
    """A path without the ``example-robot-data/robots/`` prefix is not called
    "not installed": the message names the path, the prefix and the fix."""
    with pytest.raises(ModelError) as error:
        example_robot_data("xarm_description/urdf/xarm7.urdf")
    message = str(error.value)
    assert "'xarm_description/urdf/xarm7.urdf'" in message
    assert "Did you mean 'example-robot-data/robots/xarm_description" in message
    assert "pip install" not in message
    with pytest.raises(ModelError, match="start with 'example-robot-data/robots/'"):
        example_robot_data("example-robot-data/robots/no_such/robot.urdf")


def test_a_missing_urdf_names_the_path_it_looked_for(tmp_path: Path) -> None:
    missing = tmp_path / "arm.urdf"
    with pytest.raises(ModelError, match=f"looked for '{missing}'"):
        qpslide.load_robot(missing, end_effector_frame="tool0")
