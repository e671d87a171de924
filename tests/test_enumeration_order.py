"""project3 (dual active-set order) gives project3_exhaustive's answer.

``project3`` picks the active set with Goldfarb-Idnani's dual method and returns
its candidate when that provably is the exhaustive search's answer; otherwise the
search answers. Both must agree on every instance (to 1e-9 of the scale
``s = max(|v_u|, max |b_hat|)``, and on emptiness), with the tolerance of
``qpslide.solve`` and with large tolerances where many candidates are feasible
only within the tolerance. The one documented exception (the origin accepted
without scanning the lines, the two answers then within ``SCAN_RTOL |v_u|``) has
its own test. Spies check that the dual path really answers ordinary problems,
so that the speed-up cannot silently disappear.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from instances import random_instance
from reference import reference_projection

from qpslide import HalfSpaces
from qpslide.methods import enumeration
from qpslide.methods.enumeration import SCAN_RTOL, project3, project3_exhaustive
from qpslide.sliding import FEAS_RTOL

RTOL = 1e-9


def python_problem(A, b, v, rtol=FEAS_RTOL):  # type: ignore[no-untyped-def]
    """The arguments of project3 as qpslide.solve builds them, and the scale."""
    rows, offsets, bmax, homogeneous = HalfSpaces(A, b).python_rows()
    vl = [float(x) for x in v]
    s = max(math.sqrt(sum(x * x for x in vl)), bmax)
    return (rows, offsets, vl, rtol * s, homogeneous), s


def assert_same(args, s) -> None:  # type: ignore[no-untyped-def]
    got, ref = project3(*args), project3_exhaustive(*args)
    if ref is None or got is None:
        assert got is None and ref is None, (got, ref)
        return
    assert math.dist(got, ref) <= RTOL * s, (got, ref, s)


@pytest.fixture
def spy(monkeypatch):  # type: ignore[no-untyped-def]
    """Count the calls of the exhaustive search made by project3."""
    calls = []
    real = enumeration.project3_exhaustive

    def counting(*args):  # type: ignore[no-untyped-def]
        calls.append(len(args[0]))
        return real(*args)

    monkeypatch.setattr(enumeration.dual, "project3_exhaustive", counting)
    return calls


# ------------------------------------------------------------- random instances
@pytest.mark.parametrize(  # the library's tolerance in every run, the rest: slow
    "rtol",
    [FEAS_RTOL, *(pytest.param(r, marks=pytest.mark.slow) for r in (1e-6, 1e-3, 1e-2))],
)
def test_equals_the_exhaustive_search_on_random_and_adversarial_instances(rtol):
    """tests/instances.py: m = 1..30, rows scaled 1e-3..1e3 with duplicates,
    multiples and negations, b = 0, b <= 0 or mixed (maybe empty)."""
    rng = np.random.default_rng(20261213)
    empty = 0
    for _ in range(3000):
        A, b, v = random_instance(rng, n=3)
        args, s = python_problem(A, b, v, rtol)
        if s == 0.0:
            continue
        assert_same(args, s)
        empty += project3_exhaustive(*args) is None
    assert empty > 20  # infeasible sets were met, and agreed on


@pytest.mark.parametrize("kind", ["zero", "nonpositive", "mixed"])
@pytest.mark.parametrize("m", [1, 2, 3, 4, 6, 12, 30])
def test_equals_the_exhaustive_search_for_each_m(m, kind):
    rng = np.random.default_rng([m, len(kind)])
    for _ in range(150):
        A = rng.standard_normal((m, 3)) * 10.0 ** rng.uniform(-3, 3, (m, 1))
        v = rng.standard_normal(3) * 10.0 ** rng.uniform(-3, 3)
        norms = np.linalg.norm(A, axis=1)
        if kind == "zero":
            b = np.zeros(m)
        elif kind == "nonpositive":
            b = -rng.exponential(1.0, m) * norms * np.linalg.norm(v)
        else:
            b = rng.normal(-0.5, 1.0, m) * norms * np.linalg.norm(v)
        args, s = python_problem(A, b, v)
        assert_same(args, s)


def test_agrees_with_the_independent_kkt_reference():
    rng = np.random.default_rng(3)
    for _ in range(300):
        m = int(rng.integers(1, 9))
        A, v = rng.standard_normal((m, 3)), rng.standard_normal(3)
        b = np.where(rng.random(m) < 0.5, 0.0, -rng.exponential(1.0, m))
        args, s = python_problem(A, b, v)
        expected = reference_projection(A, b, v)
        assert np.linalg.norm(np.array(project3(*args)) - expected) <= RTOL * s


# ----------------------------------------------------------------- adversarial
def nearly_parallel(rng, A: np.ndarray, angle: float) -> None:  # type: ignore[no-untyped-def]
    """Rows 1 and 2 of A within ``angle`` of row 0 and of its opposite."""
    a = A[0] / np.linalg.norm(A[0])
    u = np.cross(a, rng.standard_normal(3))
    u /= np.linalg.norm(u)
    A[1] = (np.cos(angle) * a + np.sin(angle) * u) * 2.0
    A[2] = -(np.cos(angle) * a - np.sin(angle) * u) * 0.5


@pytest.mark.parametrize("rtol", [FEAS_RTOL, 1e-3])
@pytest.mark.parametrize("angle", [1e-3, 1e-5, 1e-6, 1e-8])
def test_nearly_parallel_and_nearly_opposite_rows(angle, rtol):
    rng = np.random.default_rng(int(-np.log10(angle)))
    for _ in range(300):
        m = int(rng.integers(3, 10))
        A = rng.standard_normal((m, 3))
        nearly_parallel(rng, A, angle)
        b = np.zeros(m) if rng.random() < 0.5 else -rng.exponential(1.0, m)
        args, s = python_problem(
            A, b * np.linalg.norm(A, axis=1), rng.standard_normal(3)
        )
        assert_same(args, s)


def test_duplicated_multiplied_and_opposite_rows():
    rng = np.random.default_rng(11)
    for _ in range(300):
        a, c = rng.standard_normal(3), rng.standard_normal((2, 3))
        A = np.stack([a, a, 2.5 * a, -a, c[0], 3.0 * c[0], c[1]])
        for b in (
            np.zeros(7),
            -rng.exponential(1.0, 7) * np.linalg.norm(A, axis=1),
            np.array([0.5, 0.5, 1.25, -2.0, 0.0, 0.0, -1.0]),  # a slab [0.5, 2]
            np.array([0.5, 0.5, 1.25, 0.0, 0.0, 0.0, -1.0]),  # empty: a >= .5, <= 0
        ):
            args, s = python_problem(A, b, rng.standard_normal(3) * 3.0)
            assert_same(args, s)


def test_many_rows_through_one_line():
    """Every normal orthogonal to d: all planes contain the line R d (b = 0)."""
    rng = np.random.default_rng(12)
    for _ in range(200):
        d = rng.standard_normal(3)
        m = int(rng.integers(2, 12))
        A = np.cross(d, rng.standard_normal((m, 3)))
        v = rng.standard_normal(3)
        for b in (np.zeros(m), -rng.exponential(1.0, m)):
            args, s = python_problem(A, b * np.linalg.norm(A, axis=1), v)
            assert_same(args, s)
        args, s = python_problem(A, np.zeros(m), v)
        x, dn = np.array(project3(*args)), d / np.linalg.norm(d)
        assert abs((x - v) @ dn) <= RTOL * s  # nothing limits the motion along d


def test_a_cone_holding_only_the_origin():
    axes = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    rng = np.random.default_rng(13)
    for A in (np.array(axes, float), rng.standard_normal((40, 3))):
        for v in rng.standard_normal((50, 3)):
            args, s = python_problem(A, np.zeros(len(A)), v)
            assert project3(*args) == (0.0, 0.0, 0.0)
            assert_same(args, s)


def test_feasible_and_zero_velocities_come_back_unchanged():
    rng = np.random.default_rng(14)
    A = rng.standard_normal((8, 3))
    for v in rng.standard_normal((300, 3)):
        if (A @ v >= 0).all():
            args, _ = python_problem(A, np.zeros(8), v)
            assert project3(*args) == tuple(args[2])
    for b in (np.zeros(8), -np.ones(8)):
        args, _ = python_problem(A, b, [0.0, 0.0, 0.0])
        assert project3(*args) == (0.0, 0.0, 0.0)
    # v = 0 with positive offsets: a projection (or nothing) like the search's
    b = np.abs(rng.standard_normal(8)) * 0.1
    args, _ = python_problem(A, b, [0.0, 0.0, 0.0])
    got, ref = project3(*args), project3_exhaustive(*args)
    assert (got is None) == (ref is None)
    if ref is not None:
        assert math.dist(got, ref) <= 1e-12


def test_four_planes_through_one_vertex_and_integer_boundaries():
    rng = np.random.default_rng(15)
    for _ in range(100):
        p = rng.standard_normal(3)
        A = rng.standard_normal((6, 3))
        b = A @ p - np.array([0, 0, 0, 0, 1.0, 2.0]) * np.linalg.norm(A, axis=1)
        v = p - rng.exponential(1.0, 4) @ A[:4]
        args, s = python_problem(A, b, v)
        assert_same(args, s)
        np.testing.assert_allclose(project3(*args), p, atol=1e-9 * s)
    grid = np.array(np.meshgrid(*[[-1, 0, 1]] * 3)).reshape(3, -1).T.astype(float)
    A = np.array([[1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, -1, 1], [-1, 0, 1]])
    for b in (np.zeros(6), np.array([-1.0, 0.0, -1.0, 0.0, -2.0, -1.0])):
        for v in grid:
            args, s = python_problem(A, b, v)
            assert_same(args, s)


# ------------------------------------------------- the dual path is the one taken
@pytest.mark.parametrize("m", [3, 6, 12, 30])
def test_the_dual_path_answers_ordinary_problems(spy, m):
    rng = np.random.default_rng(100 + m)
    count = 300
    for kind in ("cone", "nonpositive"):
        spy.clear()
        for _ in range(count):
            A, v = rng.standard_normal((m, 3)), rng.standard_normal(3)
            b = np.zeros(m) if kind == "cone" else -rng.exponential(1.0, m)
            args, s = python_problem(A, b * np.linalg.norm(A, axis=1), v)
            x, ref = project3(*args), project3_exhaustive(*args)
            assert math.dist(x, ref) <= RTOL * s
        assert len(spy) <= count // 50, (kind, len(spy))  # fallbacks, rare
    if m == 12:  # the benchmark's size: not a single fallback on these
        spy.clear()
        for _ in range(count):
            args, _ = python_problem(
                rng.standard_normal((12, 3)), np.zeros(12), rng.standard_normal(3)
            )
            project3(*args)
        assert spy == []


def test_an_empty_set_is_decided_by_the_exhaustive_search(spy):
    A = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    args, _ = python_problem(A, [1.0, 1.0, 0.0], [0.3, -0.2, 0.5])  # z >= 1, z <= -1
    assert project3(*args) is None
    assert spy == [3]
    rng = np.random.default_rng(16)
    for _ in range(50):  # random empty sets: a slab of negative width among rows
        a = rng.standard_normal(3)
        A = np.concatenate([[a, -a], rng.standard_normal((4, 3))])
        b = np.concatenate([[1.0, 1.0], -np.ones(4)]) * np.linalg.norm(A, axis=1)
        spy.clear()
        args, _ = python_problem(A, b, rng.standard_normal(3))
        assert project3(*args) is None
        assert len(spy) == 1


# ------------------------------------------------------- the documented exception
def scan_case(t: float):  # type: ignore[no-untyped-def]
    """b = 0: the orthant and two rows whose line passes at t from the origin.

    -v is inside the cone of the three axes (well-conditioned multipliers) and
    on the plane of the rows p, q, up to t along their line: the projection of
    v onto that line is feasible within tol (it violates two axes by ~0.6 t).
    """
    n = np.array([1.0, 1.1, 1.2])
    n /= np.linalg.norm(n)
    w = np.cross(n, [0.0, 0.0, 1.0])
    w /= np.linalg.norm(w)
    ap, aq = n + 3.0 * w, n - 3.0 * w
    d = np.cross(ap, aq)
    A = np.concatenate([np.eye(3), [ap, aq]])
    return A, -n + t * d / np.linalg.norm(d)


def test_origin_accepted_without_the_line_scan_is_the_exact_projection(spy):
    """With R <= SCAN_RTOL |v| the lines are not scanned: the search returns the
    line's point 1.5 tol away (feasible within tol only), project3 the origin,
    which is the projection (KKT with positive multipliers); within SCAN_RTOL."""
    A, v = scan_case(1.5e-9)
    args, s = python_problem(A, np.zeros(5), v)
    got, ref = project3(*args), project3_exhaustive(*args)
    assert got == (0.0, 0.0, 0.0) and spy == []  # the dual path answered
    assert 1e-9 * s < math.dist(got, ref) <= SCAN_RTOL * s
    assert (A @ np.array(ref) / np.linalg.norm(A, axis=1)).min() < 0  # not exactly
    assert (np.linalg.solve(A[:3].T, -v) > 0.5).all()  # KKT at the origin, S = axes
    # with a tolerance making R larger than SCAN_RTOL |v| the lines are scanned,
    # this pair is found, and the search answers: the same point
    A, v = scan_case(1.5e-6)
    args, s = python_problem(A, np.zeros(5), v, rtol=1e-6)
    assert project3(*args) == project3_exhaustive(*args) != (0.0, 0.0, 0.0)
