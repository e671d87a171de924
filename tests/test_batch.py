"""slide_batch: the same answers as qpslide.solve, problem by problem, and its errors.

Every batch is checked against ``qpslide.solve(HalfSpaces(A_p, b_p), v_p)`` (the
one-problem enumeration) and against ``method="qp"``, to 1e-9 of the problem's
scale ``max(|v_p|, max |b_hat_p|)``; every answer is checked feasible with the
library's tolerance. Batches mix random and adversarial rows (duplicates,
multiples, opposite and parallel normals, small integers, scales 1e-3 .. 1e3)
and offsets (none, zero, non-positive, with positive entries but feasible).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import qpslide
import qpslide.batch as batch
from qpslide import HalfSpaces, InvalidInputError
from qpslide.batch import slide_batch
from qpslide.methods.enumeration import project2, project3
from qpslide.sliding import FEAS_RTOL

RTOL = 1e-9


# ----------------------------------------------------------------- generators
def random_rows(rng: np.random.Generator, m: int, n: int) -> np.ndarray:
    """Gaussian or small-integer rows, some duplicated, scaled, negated."""
    if rng.random() < 0.35:
        A = rng.integers(-2, 3, size=(m, n)).astype(float)
        A[~A.any(axis=1), 0] = 1.0
    else:
        A = rng.standard_normal((m, n))
    for i in range(1, m):
        if rng.random() < 0.2:
            A[i] = A[rng.integers(0, i)] * rng.choice([1.0, -1.0, 3.0, -0.5])
    return A * 10.0 ** rng.uniform(-3, 3, size=(m, 1))


def random_offsets(
    rng: np.random.Generator, A: np.ndarray, kind: str, scale: float
) -> np.ndarray | None:
    """``None``, zeros, non-positive, or with positive entries around a feasible x0."""
    norms = np.linalg.norm(A, axis=-1)
    if kind == "none":
        return None
    if kind == "zero":
        return np.zeros(norms.shape)
    if kind == "nonpositive":
        return -rng.exponential(scale, norms.shape) * norms
    x0 = rng.standard_normal((*A.shape[:-2], A.shape[-1])) * scale
    slack = rng.exponential(scale, norms.shape) * (rng.random(norms.shape) < 0.7)
    return np.einsum("...ij,...j->...i", A, x0) - slack * norms


def random_batch(rng, N: int, m: int, n: int, rows: str, kind: str):  # type: ignore[no-untyped-def]
    """(V, A, b): rows ``"shared"`` (A (m, n), b (m,)) or ``"each"`` (per problem)."""
    scale = 10.0 ** rng.uniform(-2, 2)
    V = rng.standard_normal((N, n)) * scale * 10.0 ** rng.uniform(-1, 1, (N, 1))
    V[rng.random(N) < 0.05] = 0.0
    if rows == "shared":
        A = random_rows(rng, m, n)
    else:
        A = np.stack([random_rows(rng, m, n) for _ in range(N)])
    return V, A, random_offsets(rng, A, kind, scale)


def problem(A, b, p: int) -> HalfSpaces:  # type: ignore[no-untyped-def]
    A_p = A if A.ndim == 2 else A[p]
    b_p = None if b is None else (b if b.ndim == 1 else b[p])
    return HalfSpaces(A_p, b_p)


def scale_of(rows: HalfSpaces, v: np.ndarray) -> float:
    return max(float(np.linalg.norm(v)), rows.demand())


def assert_matches_solve(V, A, b, out, methods=("enumeration", "qp")) -> None:  # type: ignore[no-untyped-def]
    assert out.shape == V.shape and out.dtype == np.float64
    for p in range(V.shape[0]):
        rows = problem(A, b, p)
        s = scale_of(rows, V[p])
        slack = rows.unit_normals @ out[p] - rows.unit_offsets
        assert slack.min() >= -FEAS_RTOL * s, (p, slack.min(), s)
        for method in methods:
            ref = qpslide.solve(rows, V[p], method=method).velocity
            err = float(np.linalg.norm(out[p] - ref))
            assert err <= RTOL * s, (p, method, err / max(s, 1e-300), out[p], ref)


# ------------------------------------------------------------------ agreement
@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("rows", ["shared", "each"])
@pytest.mark.parametrize("kind", ["none", "zero", "nonpositive", "positive"])
def test_agrees_with_solve_on_random_and_adversarial_batches(n, rows, kind):
    rng = np.random.default_rng([n, len(rows), len(kind)])
    for m in (1, 2, 3, 4, 6, 8):
        V, A, b = random_batch(rng, 40, m, n, rows, kind)
        assert_matches_solve(V, A, b, slide_batch(V, A, b))


@pytest.mark.parametrize("n", [2, 3])
def test_shared_normals_with_offsets_per_problem(n):
    rng = np.random.default_rng(7 + n)
    for kind in ("zero", "nonpositive", "positive"):
        V, A, _ = random_batch(rng, 60, 5, n, "shared", "none")
        b = random_offsets(rng, np.broadcast_to(A, (60, 5, n)), kind, 1.0)
        b[::4] = 0.0  # some problems with b = 0 among the others
        assert_matches_solve(V, A, b, slide_batch(V, A, b))


@pytest.mark.parametrize("n", [2, 3])
def test_shared_and_per_problem_rows_give_the_same_answers(n):
    rng = np.random.default_rng(11 + n)
    for kind in ("none", "nonpositive", "positive"):
        V, A, b = random_batch(rng, 200, 6, n, "shared", kind)
        each_A = np.broadcast_to(A, (200, *A.shape))
        each_b = None if b is None else np.broadcast_to(b, (200, b.size))
        np.testing.assert_allclose(
            slide_batch(V, each_A, each_b), slide_batch(V, A, b), rtol=0, atol=1e-12
        )


def chunk_sizes(monkeypatch):  # type: ignore[no-untyped-def]
    """The sizes of the chunks the vectorised pass solves, as they are solved."""
    sizes: list[int] = []
    real_shared, real_each = batch.shared._SharedPlan.solve, batch.call._solve_each

    def shared(self, Vt, rho):  # type: ignore[no-untyped-def]
        sizes.append(Vt.shape[1])
        return real_shared(self, Vt, rho)

    def each(Vt, *args):  # type: ignore[no-untyped-def]
        sizes.append(Vt.shape[1])
        return real_each(Vt, *args)

    monkeypatch.setattr(batch.shared._SharedPlan, "solve", shared)
    monkeypatch.setattr(batch.call, "_solve_each", each)
    return sizes


def test_many_chunks_and_a_partial_last_one(monkeypatch):
    monkeypatch.setattr(batch.call, "CHUNK", 7)
    sizes = chunk_sizes(monkeypatch)
    rng = np.random.default_rng(3)
    for rows, kind in (("shared", "positive"), ("each", "zero"), ("each", "positive")):
        V, A, b = random_batch(rng, 52, 4, 3, rows, kind)
        assert_matches_solve(V, A, b, slide_batch(V, A, b), methods=("enumeration",))
        assert sizes == [7] * 7 + [3]  # the patched CHUNK is the one read
        sizes.clear()


def test_the_one_problem_fallback_gives_the_same_answers(monkeypatch):
    """Force every problem through the gate-failure path."""
    rng = np.random.default_rng(5)
    real_shared, real_each = batch.shared._SharedPlan.solve, batch.call._solve_each

    failed: list[str] = []

    def fail_shared(self, Vt, rho):  # type: ignore[no-untyped-def]
        failed.append("shared")
        points, ok = real_shared(self, Vt, rho)
        return points * 0.0 + 123.0, ok & False

    def fail_each(*args):  # type: ignore[no-untyped-def]
        failed.append("each")
        points, ok = real_each(*args)
        return points * 0.0 + 123.0, ok & False

    monkeypatch.setattr(batch.shared._SharedPlan, "solve", fail_shared)
    monkeypatch.setattr(batch.call, "_solve_each", fail_each)
    for rows in ("shared", "each"):
        V, A, b = random_batch(rng, 30, 5, 3, rows, "positive")
        assert_matches_solve(V, A, b, slide_batch(V, A, b), methods=("enumeration",))
    assert failed == ["shared", "each"]  # the patches replaced what is called


@pytest.mark.parametrize("rows", ["shared", "each"])
@pytest.mark.parametrize("kind", ["none", "nonpositive", "positive"])
def test_the_vectorised_pass_answers_random_batches_itself(monkeypatch, rows, kind):
    """The one-problem fallback is for rounding at the boundary only: a search
    that picked infeasible or wrong candidates would be hidden by the gate."""
    redone: list[int] = []
    real = batch.call._redo_one_by_one

    def spy(V, A, b, rho, redo, out):  # type: ignore[no-untyped-def]
        redone.append(redo.size)
        return real(V, A, b, rho, redo, out)

    monkeypatch.setattr(batch.call, "_redo_one_by_one", spy)
    rng = np.random.default_rng(len(rows) + 10 * len(kind))
    for n in (2, 3):
        scale = 10.0 ** rng.uniform(-1, 1)
        A = (
            rng.standard_normal((6, n))
            if rows == "shared"
            else rng.standard_normal((3000, 6, n))
        )
        V = rng.standard_normal((3000, n)) * scale
        slide_batch(V, A, random_offsets(rng, A, kind, scale))
    assert redone == [0, 0]


def test_the_gate_catches_a_wrong_pick(monkeypatch):
    """If the search ignored feasibility, the gate must send every problem it got
    wrong to the one-problem code: the answers stay right."""
    real = batch.candidates._Best.offer

    def careless(self, d2, margin, excluded, cid):  # type: ignore[no-untyped-def]
        return real(self, d2, None, excluded, cid)

    monkeypatch.setattr(batch.candidates._Best, "offer", careless)
    rng = np.random.default_rng(8)
    for rows, kind in (
        ("shared", "zero"),
        ("shared", "positive"),
        ("each", "positive"),
    ):
        V, A, b = random_batch(rng, 40, 5, 3, rows, kind)
        assert_matches_solve(V, A, b, slide_batch(V, A, b), methods=("enumeration",))


# ------------------------------------------------------- special constructions
def test_paper_figures_and_counterexamples_in_one_batch():
    A = np.array([[1.0, 0.0, 0.0], [-1.0, 1.0, 0.0]])
    V = np.array([[-1.0, -2.0, 0.5], [1.0, 2.0, 3.0], [-1.0, 0.0, 0.0]])
    np.testing.assert_allclose(
        slide_batch(V, A), [[0, 0, 0.5], [1, 2, 3], [0, 0, 0]], atol=1e-15
    )
    # the two counterexamples of test_sliding: pairs need only one violated
    # row; the sum rule overshoots
    A2 = np.array([[[0.0, 0.0, 1.0], [1.0, 0.0, -1.0]], [[1, 0, 0], [1, 1, 0]]])
    V2 = np.array([[-0.5, 1.0, -1.0], [-1.0, 0.5, 1.0]])
    np.testing.assert_allclose(
        slide_batch(V2, A2), [[0.0, 1.0, 0.0], [0.0, 0.5, 1.0]], atol=1e-15
    )


def test_thin_wedge_keeps_the_violated_row_masks():
    """Candidates of non-violated rows would be tol-feasible, closer, and wrong.

    Rows y >= 0 and -s x - y >= 0, v_u = (0, -1): the projection is the origin.
    The projection onto the second row's line, which v_u satisfies, is about
    (s, -s^2), within the tolerance of y >= 0 and closer than the origin.
    """
    s = 0.9 * np.sqrt(FEAS_RTOL)
    for n in (2, 3):
        A = np.array([[0.0, 1.0, 0.0], [-s, -1.0, 0.0]])[:, :n]
        V = np.array([[0.0, -1.0, 0.0], [0.0, -1.0, 0.5]])[:, :n]
        out = slide_batch(V, A)
        np.testing.assert_allclose(out, np.where(V == 0.5, 0.5, 0.0), atol=1e-12)
        assert_matches_solve(V, A, None, out)


def test_thin_wedge_pairs_of_satisfied_rows_are_not_candidates():
    """R^3: add z >= 0 through v_u = (0, -1, 0). The line of the two satisfied
    rows (the wedge's second row and z >= 0) passes at about (s, -s^2, 0)."""
    s = 0.9 * np.sqrt(FEAS_RTOL)
    A = np.array([[0.0, 1.0, 0.0], [-s, -1.0, 0.0], [0.0, 0.0, 1.0]])
    V = np.array([[0.0, -1.0, 0.0], [0.0, -2.0, 0.0]])
    for normals in (A, np.broadcast_to(A, (2, 3, 3))):
        out = slide_batch(V, normals)
        np.testing.assert_allclose(out, 0.0, atol=1e-12)
        assert_matches_solve(V, normals, None, out)


def test_degenerate_vertices_four_planes_through_one_point():
    """The answer is a vertex where four planes meet; rounding puts the fourth
    plane's slack at +-1e-16 of every triple's vertex: within the tolerance."""
    rng = np.random.default_rng(17)
    for _ in range(40):
        p = rng.standard_normal(3)
        A = np.concatenate([rng.standard_normal((4, 3)), rng.standard_normal((2, 3))])
        b = A @ p - np.array([0, 0, 0, 0, 1.0, 2.0]) * np.linalg.norm(A, axis=1)
        mu = rng.exponential(1.0, (5, 4))
        V = p - mu @ A[:4]
        out = slide_batch(V, A, b)
        np.testing.assert_allclose(out, np.broadcast_to(p, V.shape), atol=1e-9)
        assert_matches_solve(V, A, b, out, methods=("enumeration",))


def test_vertices_feasible_only_within_the_tolerance_are_candidates():
    """A vertex violating a row by 0.3 tol is a candidate (shared rows: the chunk
    prune uses sigma + tol >= 0), and lines and vertices whose KKT multipliers
    are below -tol are not (enumeration.py's sign tests), as in project3."""
    rng = np.random.default_rng(19)
    rho, hits = 1e-3, 0
    for _ in range(40):
        p = rng.standard_normal(3)
        A = rng.standard_normal((6, 3))
        norms = np.linalg.norm(A, axis=1)
        V = p - rng.exponential(1.0, (4, 3)) @ A[:3]
        s_min = min(max(np.linalg.norm(v), 3 * np.abs(A @ p / norms).max()) for v in V)
        b = A @ p - np.array([0, 0, 0, -0.3 * rho * s_min, 1.0, 2.0]) * norms
        rows = HalfSpaces(A, b)
        off = rows.unit_offsets.tolist()
        each = (np.broadcast_to(A, (4, 6, 3)), np.broadcast_to(b, (4, 6)))
        for normals, offsets in ((A, b), each):
            out = slide_batch(V, normals, offsets, tol_rtol=rho)
            for k, v in enumerate(V):
                tol = rho * scale_of(rows, v)
                ref = project3(rows.unit_normals.tolist(), off, v.tolist(), tol, False)
                np.testing.assert_allclose(out[k], ref, rtol=0, atol=1e-12 * tol / rho)
                hits += bool(np.allclose(ref, p, rtol=0, atol=1e-12))
    assert hits > 20  # the vertex p (violating row 3 by 0.3 tol) was the answer


# Found by a random search: with tol_rtol = 1e-2, taking the lines of pairs of
# which no row is violated changes project3's answer on these three.
PAIRS_OF_SATISFIED_ROWS = [
    (
        [
            [0.0, 1.0, 3.0],
            [-1.0, -1.0, 3.0],
            [-1.0, -1.0, -2.0],
            [-0.012405638169548495, 0.9939358272276188, 3.021241687813184],
            [-3.0, 3.0, 3.0],
        ],
        [0.0, 0.0, 0.0, 0.0, -1.0],
        [1.0, 1.0, 0.0],
    ),
    (
        [
            [-0.830614958585911, 2.1549925253826387, -0.8784427286086096],
            [1.6795383755624953, -0.46912182619597353, -0.13389486078521484],
            [0.9260081788967769, -1.296540329990096, -0.3140461622995553],
            [-0.9347751041676797, -0.5582583085242045, 0.16808231862226133],
            [-0.8012915723009516, 2.159017814309531, -0.8784406707602125],
        ],
        [0.0, 0.0, -1.0, 0.0, 0.0],
        [2.0, -0.4809169545119442, -3.0],
    ),
    (
        [
            [1.0, 1.0, 0.0],
            [1.0, 2.0, 2.0],
            [-1.0046337848740423, -1.0154625663809307, 0.011155963904483413],
            [0.0, 3.0, 3.0],
            [-3.0, -3.0, 1.0],
        ],
        [0.0, -1.0, 0.0, -1.0, 0.0],
        [-3.0, 2.2939795263380547, 0.0],
    ),
]


# Found by a random search: with tol_rtol = 1e-2, the line of the nearly
# (anti)parallel rows 0 and 2 (or 0 and 1) is tol-feasible and closer, but
# project3 drops it for the wrong sign of a multiplier.
LINES_WITH_A_WRONG_SIGN = [
    (
        [
            [3.0, 1.0, -3.0],
            [-1.0, 1.0, -1.0],
            [-2.965696883498241, -1.2468534944937084, 2.9801321839232022],
            [-2.0, 2.0, 2.0],
        ],
        [0.0, 0.0, 0.0, 0.0],
        [1.0, -0.7680924172623066, -1.0],
    ),
    (
        [
            [2.0, -1.0, -2.0],
            [2.030512778659747, -1.0564265962544017, -2.061016095814047],
            [-2.0, 2.0, 3.0],
            [2.0, 2.0, 0.0],
        ],
        [0.0, 0.0, 0.0, 0.0],
        [-2.0, -2.0, 0.0],
    ),
]


@pytest.mark.parametrize(
    ("A", "b", "v"), PAIRS_OF_SATISFIED_ROWS + LINES_WITH_A_WRONG_SIGN
)
def test_pairs_need_a_violated_row_and_right_signs_as_in_project3(A, b, v):
    rows = HalfSpaces(A, b)
    off = rows.unit_offsets.tolist()
    tol = 1e-2 * scale_of(rows, np.array(v))
    ref = project3(rows.unit_normals.tolist(), off, v, tol, not any(off))
    A, b, V = np.array(A), np.array(b), np.array([v, v])
    b_each = np.stack([b, b - 1.0])  # shared rows, offsets per problem
    for normals, offsets in ((A, b), (np.stack([A, A]), np.stack([b, b])), (A, b_each)):
        out = slide_batch(V, normals, offsets, tol_rtol=1e-2)
        np.testing.assert_allclose(out[0], ref, rtol=0, atol=1e-12 * tol)


def nearly_parallel(rng, A: np.ndarray, angle: float) -> None:  # type: ignore[no-untyped-def]
    """Rows 1 and 2 of A (..., m, 3) become rows within ``angle`` of +-row 0."""
    for rows in A.reshape(-1, *A.shape[-2:]):
        a = rows[0] / np.linalg.norm(rows[0])
        u = np.cross(a, rng.standard_normal(3))
        u /= np.linalg.norm(u)
        rows[1] = (np.cos(angle) * a + np.sin(angle) * u) * 2.0
        rows[2] = -(np.cos(angle) * a - np.sin(angle) * u) * 0.5


def test_nearly_parallel_planes_near_tie_of_a_plane_and_their_line():
    """z >= 0 and a plane tilted by 1e-6 rad about the x axis; v_u = (1, y0, -1)
    projects onto z = 0 at p = (1, y0, 0), 5e-9 inside the tilted plane. The
    pair's line (the x axis) is farther by only y0^2 = 2.5e-5, 5e-3 away from p:
    it must lose (its multiplier for the tilted row has the wrong sign, and the
    residual form of its distance would be ~1e-4 off), on every code path."""
    rng = np.random.default_rng(23)
    theta, sigma = 1e-6, 5e-9
    y0 = sigma / np.sin(theta)
    base = np.array([[0.0, 0.0, 1.0], [0.0, np.sin(theta), np.cos(theta)], [1, 0, 0]])
    for _ in range(12):
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        A = base @ Q.T
        V = np.array([[1.0, y0, -1.0]]) @ Q.T
        expected = np.array([1.0, y0, 0.0]) @ Q.T
        b = np.array([0.0, 0.0, -1.0])  # |b| <= |v|: the tolerance stays 1.4e-9
        cases = [
            (A[:2], None),  # shared rows and offsets, b = 0
            (A, b),  # shared rows and offsets
            (A, b[None]),  # shared rows, offsets per problem
            (A[None], b[None]),  # rows per problem
        ]
        for normals, offsets in cases:
            out = slide_batch(V, normals, offsets)
            np.testing.assert_allclose(out[0], expected, rtol=0, atol=1e-8)
            assert_matches_solve(V, normals, offsets, out, methods=("enumeration",))


@pytest.mark.parametrize("angle", [1e-3, 1e-5, 1e-6])
def test_nearly_parallel_rows_shared_by_the_batch(angle):
    rng = np.random.default_rng(int(-np.log10(angle)) + 50)
    for kind in ("zero", "nonpositive", "positive"):
        for _ in range(4):
            V, A, b = random_batch(rng, 100, 6, 3, "shared", kind)
            nearly_parallel(rng, A, angle)
            if b is not None:  # keep the set non-empty: x0 = 0 feasible
                b = np.minimum(b, 0.0)
            out = slide_batch(V, A, b)
            assert_matches_solve(V, A, b, out, methods=("enumeration",))
            b_each = np.minimum(
                random_offsets(rng, np.broadcast_to(A, (100, 6, 3)), "positive", 1.0),
                0.0,
            )
            out = slide_batch(V, A, b_each)
            assert_matches_solve(V, A, b_each, out, methods=("enumeration",))


@pytest.mark.parametrize("angle", [1e-3, 1e-5, 1e-6])
def test_nearly_parallel_and_nearly_opposite_rows(angle):
    """1 - G^2 and the lambda form lose their accuracy there: the batch must use
    the one-problem formulas. (Against the QP the one-problem enumeration itself
    is off by up to ~1e-4 here: its tolerance lets nearly parallel planes'
    candidates through; so the reference is the enumeration only.)"""
    rng = np.random.default_rng(int(-np.log10(angle)))
    for kind in ("zero", "positive"):
        V, A, b = random_batch(rng, 150, 6, 3, "each", kind)
        nearly_parallel(rng, A, angle)
        if b is not None:  # keep the sets non-empty: x0 = 0 feasible
            b = np.minimum(b, 0.0)
        out = slide_batch(V, A, b)
        assert_matches_solve(V, A, b, out, methods=("enumeration",))


def test_near_parallel_violated_rows_agree_with_the_one_problem_code():
    """Two violated rows 2.8e-5 rad apart: the tolerance lets the projection onto
    one plane through (it violates the other by 0.8 tol) although it is 2.8e-5
    from the projection (the origin). The batch must give what solve gives; if
    enumeration.py changes its rule, this test says slide_batch must follow."""
    s = 0.9 * np.sqrt(FEAS_RTOL)
    A, V = np.array([[0.0, 1.0], [s, 1.0]]), np.array([[0.0, -1.0]])
    out = slide_batch(V, A)
    ref = qpslide.solve(HalfSpaces(A), V[0]).velocity
    np.testing.assert_allclose(out[0], ref, rtol=0, atol=1e-15)


@pytest.mark.parametrize("n", [2, 3])
def test_duplicate_parallel_and_opposite_rows(n):
    rng = np.random.default_rng(21 + n)
    a = rng.standard_normal(n)
    A = np.stack([a, 2.0 * a, -a, a, 0.5 * a])  # also a slab when offsets allow it
    V = rng.standard_normal((100, n)) * 3.0
    for b in (
        None,
        np.array([-1.0, -2.0, -1.0, -1.0, -0.5]),
        np.array([0.5, 1, -2, 0.5, 0.25]),
    ):
        assert_matches_solve(V, A, b, slide_batch(V, A, b))
    A3 = np.concatenate([A, rng.standard_normal((2, n))])
    assert_matches_solve(V, A3, None, slide_batch(V, A3))


def test_integer_rows_and_velocities_on_the_boundaries():
    """Exact zeros everywhere: slacks of exactly 0 must count as feasible."""
    grid = np.array(np.meshgrid(*[[-1, 0, 1]] * 3)).reshape(3, -1).T.astype(float)
    A = np.array([[1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, -1, 1], [-1, 0, 1]])
    assert_matches_solve(grid, A, None, slide_batch(grid, A))
    b = np.array([-1.0, 0.0, -1.0, 0.0, -2.0, -1.0])
    assert_matches_solve(grid, A, b, slide_batch(grid, A, b))


def test_feasible_velocities_come_back_unchanged_bit_for_bit():
    rng = np.random.default_rng(2)
    A = rng.standard_normal((6, 3))
    V = rng.standard_normal((500, 3))
    V = V[(V @ A.T >= 0).all(axis=1) | (np.arange(500) < 3)]
    V[:3] = 0.0
    out = slide_batch(V, A)
    np.testing.assert_array_equal(out, V)
    assert out is not V


def test_a_custom_tolerance_is_the_one_problem_tolerance():
    rng = np.random.default_rng(4)
    for n, project in ((3, project3), (2, project2)):
        V, A, b = random_batch(rng, 100, 5, n, "each", "positive")
        out = slide_batch(V, A, b, tol_rtol=1e-3)
        for p in range(V.shape[0]):
            rows = problem(A, b, p)
            off = rows.unit_offsets.tolist()
            tol = 1e-3 * scale_of(rows, V[p])
            ref = project(
                rows.unit_normals.tolist(), off, V[p].tolist(), tol, not any(off)
            )
            np.testing.assert_allclose(out[p], ref, rtol=0, atol=1e-9 * tol * 1e3)


def test_inputs_are_not_modified_and_any_layout_works():
    rng = np.random.default_rng(9)
    V, A, b = random_batch(rng, 30, 4, 3, "each", "positive")
    V_f, A_f, b_f = (np.asfortranarray(x) for x in (V, A, b))
    copies = [x.copy() for x in (V_f, A_f, b_f)]
    out = slide_batch(V_f, A_f, b_f)
    for x, c in zip((V_f, A_f, b_f), copies, strict=True):
        np.testing.assert_array_equal(x, c)
    np.testing.assert_allclose(out, slide_batch(V, A, b), rtol=0, atol=0)
    ints = slide_batch([[1, -2, 3]], [[0, 1, 0], [1, 1, 1]])  # lists of ints
    floats = slide_batch(np.array([[1.0, -2, 3]]), np.array([[0.0, 1, 0], [1, 1, 1]]))
    np.testing.assert_array_equal(ints, floats)


def test_empty_batches_and_no_rows():
    out = slide_batch(np.zeros((0, 3)), np.eye(3))
    assert out.shape == (0, 3)
    assert slide_batch(np.zeros((0, 2)), np.zeros((0, 4, 2))).shape == (0, 2)
    V = np.array([[1.0, -2.0], [3.0, 4.0]])
    for A in (np.zeros((0, 2)), np.zeros((2, 0, 2))):
        out = slide_batch(V, A)
        np.testing.assert_array_equal(out, V)
        assert out is not V


# ---------------------------------------------------------------- hypothesis
small_ints = hnp.arrays(
    np.float64,
    st.tuples(st.integers(1, 5), st.sampled_from([2, 3])),
    elements=st.integers(-3, 3).map(float),
)


@settings(max_examples=60, deadline=None)
@given(rows=small_ints, data=st.data())
def test_property_matches_solve_with_integer_rows(rows, data):
    m, n = rows.shape
    rows[~rows.any(axis=1), 0] = 1.0
    N = data.draw(st.integers(1, 6))
    V = data.draw(
        hnp.arrays(np.float64, (N, n), elements=st.integers(-8, 8).map(lambda x: x / 4))
    )
    b = data.draw(
        st.one_of(
            st.none(),
            hnp.arrays(np.float64, (m,), elements=st.integers(-4, 0).map(float)),
        )
    )
    for A in (rows, np.broadcast_to(rows, (N, m, n))):
        assert_matches_solve(V, A, b, slide_batch(V, A, b))


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.sampled_from([2, 3]),
    m=st.integers(1, 7),
    kind=st.sampled_from(["zero", "nonpositive", "positive"]),
)
def test_property_matches_solve_on_random_batches(seed, n, m, kind):
    rng = np.random.default_rng(seed)
    V, A, b = random_batch(rng, 8, m, n, "each", kind)
    assert_matches_solve(V, A, b, slide_batch(V, A, b))


# --------------------------------------------------------------------- errors
def test_infeasible_problems_are_named_not_answered():
    A = np.array([[1.0, 0.0], [-1.0, 0.0]])
    b = np.zeros((10, 2))
    b[[3, 7]] = [1.0, 0.0]  # x >= 1 and x <= 0
    V = np.ones((10, 2))
    with pytest.raises(InvalidInputError) as info:
        slide_batch(V, A, b)
    assert info.value.argument == "offsets"
    assert "[3, 7]" in str(info.value) and "least_violation" in str(info.value)
    # the recourse the message gives works
    result = qpslide.solve(HalfSpaces(A, b[3]), V[3], on_infeasible="least_violation")
    assert result.relaxation is not None
    with pytest.raises(InvalidInputError, match=r"problems \[0, 1, 2"):
        slide_batch(np.ones((50, 3)), [[0, 0, 1.0], [0, 0, -1.0]], [1.0, 1.0])


@pytest.mark.parametrize(
    ("args", "argument", "words"),
    [
        (([1.0, 2.0, 3.0], np.eye(3)), "v_users", "shape (N, n)"),
        ((np.zeros((2, 4)), np.eye(4)), "v_users", "method='qp'"),
        ((np.zeros((2, 1)), np.eye(1)), "v_users", "method='qp'"),
        ((np.zeros((2, 3)), np.eye(2)), "normals", "expected shape"),
        ((np.zeros((2, 3)), np.zeros((3, 4, 3))), "normals", "expected shape"),
        ((np.zeros((2, 3)), np.zeros(3)), "normals", "expected shape"),
        ((np.zeros((2, 3)), np.eye(3), np.zeros(2)), "offsets", "expected shape"),
        ((np.zeros((2, 3)), np.eye(3), np.zeros((3, 3))), "offsets", "expected shape"),
        ((np.full((2, 3), np.nan), np.eye(3)), "v_users", "NaN"),
        ((np.zeros((2, 3)), np.full((3, 3), np.inf)), "normals", "NaN"),
        ((np.zeros((2, 3)), np.full((2, 3, 3), np.nan)), "normals", "NaN"),
        ((np.zeros((2, 3)), np.eye(3), [0.0, np.inf, 0.0]), "offsets", "NaN"),
        ((np.zeros((2, 3)), [[1, 0, 0], [0, 0, 0]]), "normals", "rows [1]"),
        ((np.zeros((2, 3)) + 1j, np.eye(3)), "v_users", "complex"),
        ((np.zeros((2, 3)), "abc"), "normals", "real numbers"),
        # magnitudes the solvers' squares overflow: a violating answer before
        ((np.array([[-1e155, 0, 0]]), np.eye(3)), "v_users", "overflow"),
        ((np.zeros((1, 3)), np.eye(3), [1e140, 0, 0]), "offsets", "overflow"),
        ((np.zeros((1, 3)), [[1e200, 0, 0]]), "normals", "overflows"),
        ((np.zeros((1, 3)), [[[1e200, 0, 0]]]), "normals", "overflows"),
    ],
)
def test_invalid_inputs_are_refused(args, argument, words):
    with pytest.raises(InvalidInputError) as info:
        slide_batch(*args)
    assert info.value.argument == argument
    assert words in str(info.value)


def test_zero_normal_in_a_later_chunk_names_the_problem(monkeypatch):
    monkeypatch.setattr(batch.call, "CHUNK", 4)
    sizes = chunk_sizes(monkeypatch)
    A = np.ones((10, 3, 3))
    A[9, 2] = 1e-13
    with pytest.raises(InvalidInputError, match=r"\[\(9, 2\)\]"):
        slide_batch(np.ones((10, 3)), A)
    assert sizes == [4, 4, 2]  # found in the third chunk


@pytest.mark.parametrize("tol", [-1e-9, float("nan"), float("inf"), "abc"])
def test_bad_tolerances_are_refused(tol):
    with pytest.raises(InvalidInputError) as info:
        slide_batch(np.zeros((1, 3)), np.eye(3), tol_rtol=tol)
    assert info.value.argument == "tol_rtol"
