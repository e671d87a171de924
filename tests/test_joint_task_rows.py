"""Joint-space problems whose rows are all task-space rows, at a pointed cone's apex.

Rows :math:`g_i = J^T n_i` (no part in ker J) and none bounding ker J: the
task velocity is the 3-D projection onto :math:`N v \\ge b`, and with no posture
target ``qdot`` is its least-norm preimage (plus the posture target's part in
ker J with one). At the apex of a pointed cone (three or more rows tight,
spanning task space) every route raised "answer violates a row by 0.756 ...
this is a bug": the active set's least squares took :math:`D Z`, rounding as a
whole (Z in ker D but for 1e-17), for directions and stepped 1e15 along ker J;
the face method's level-2 multipliers on columns of 1e-17 were "undecided".
The reference here is :func:`qpslide.solve` on the task-space rows.
"""

from __future__ import annotations

import numpy as np
import pytest

import qpslide

METHODS = [("face", None), ("active_set", None)] + [
    ("qp", s) for s in ("daqp", "proxqp", "osqp") if s in qpslide.installed_solvers()
]


def _answers(problem: qpslide.JointProblem):
    for method, solver in METHODS:
        yield method, qpslide.solve_joint(problem, method=method, solver=solver)


def test_the_reviewers_apex_is_answered_by_every_method():
    J = np.array(
        [[3, -2, 0, -3, -1, 3], [1, -1, 3, 1, 3, -3], [0, 2, 2, -1, 0, -1]], float
    )
    N = np.array([[0, -1, 1], [-2, 0, -1], [1, 1, 1]], float)
    problem = qpslide.JointProblem(
        J, qpslide.HalfSpaces(N @ J, np.zeros(3)), [2.0, 2.0, -2.0]
    )
    assert np.array_equal(
        qpslide.solve(qpslide.HalfSpaces(N, np.zeros(3)), [2, 2, -2]).velocity,
        np.zeros(3),
    )
    for name, result in _answers(problem):
        assert np.abs(result.qdot).max() <= 1e-12, name
        assert np.abs(result.velocity).max() <= 1e-12, name
        assert result.certificate.accepted, name
        assert not result.fallback, (name, result.fallback_reason)
        assert result.active == (0, 1, 2), name


def _task_rows_problem(rng: np.random.Generator):
    """(J, N, b, v_u, q_p): k = 3, nv = 6 or 7, rows N J, a pointed cone N v >= b."""
    nv = int(rng.integers(6, 8))
    m = int(rng.integers(3, 7))
    if rng.random() < 0.5:  # small integers: exact apexes, many rows through them
        J = rng.integers(-3, 4, (3, nv)).astype(float)
        N = rng.integers(-2, 3, (m, 3)).astype(float)
        while np.linalg.matrix_rank(J) < 3:
            J = rng.integers(-3, 4, (3, nv)).astype(float)
        while np.linalg.matrix_rank(N) < 3 or not np.abs(N).sum(axis=1).all():
            N = rng.integers(-2, 3, (m, 3)).astype(float)
        v0 = np.zeros(3) if rng.random() < 0.5 else rng.integers(-2, 3, 3) * 1.0
        b = N @ v0 - rng.integers(0, 2, m) * rng.integers(1, 3, m)
        lam = rng.integers(0, 3, m)
    else:
        J, N = rng.standard_normal((3, nv)), rng.standard_normal((m, 3))
        v0 = np.zeros(3) if rng.random() < 0.5 else rng.standard_normal(3)
        b = N @ v0 - rng.exponential(1.0, m) * (rng.random(m) < 0.5)
        lam = rng.exponential(1.0, m)
    lam[rng.integers(m)] += 1  # (v_u = 0 with q_p = 0 is solve_joint's scale 0)
    # mostly in the polar cone at v0 (the apex answers), else anywhere
    v_u = v0 - N.T @ lam if rng.random() < 0.6 else rng.standard_normal(3) * 3.0
    q_p = rng.standard_normal(nv) * (rng.random() < 0.5)
    return J, N, b, v_u, q_p


def _check_sweep(seed: int, count: int) -> None:
    rng = np.random.default_rng(seed)
    apexes = 0
    for trial in range(count):
        J, N, b, v_u, q_p = _task_rows_problem(rng)
        rows = qpslide.HalfSpaces(N, b)
        v_m = qpslide.solve(rows, v_u).velocity  # (consistent: N v0 >= b)
        apexes += np.linalg.matrix_rank(N[np.abs(N @ v_m - b) <= 1e-9]) == 3
        J_plus = np.linalg.pinv(J)
        qdot = J_plus @ v_m + (q_p - J_plus @ (J @ q_p))
        problem = qpslide.JointProblem(
            J, qpslide.HalfSpaces(N @ J, b), v_u, qdot_target=q_p
        )
        size = max(1.0, np.abs(v_u).max(), np.abs(q_p).max())
        for name, result in _answers(problem):
            where = (seed, trial, name, result.fallback_reason)
            assert np.abs(result.velocity - v_m).max() <= 1e-9 * size, where
            assert np.abs(result.qdot - qdot).max() <= 1e-9 * size, where
            assert result.certificate.accepted, where
            assert not result.fallback, where
    assert apexes >= count // 3  # (the case under test is most of the sweep)


@pytest.mark.parametrize("seed", range(2))
def test_task_space_rows_give_the_3d_answer_on_every_route(seed):
    _check_sweep(seed, 60)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(100, 110))
def test_task_space_rows_give_the_3d_answer_on_every_route_long(seed):
    _check_sweep(seed, 500)


@pytest.mark.parametrize(
    ("normal", "v6", "expected"),
    [((1.0, 1, 0, 0, 0, 0), 1e-9, 1e-9 / 1.2e-12), ((1.0, 0, 0, 0, 0, 1), 0.0, 1e3)],
)
def test_every_route_keeps_the_directions_the_rank_keeps(normal, v6, expected):
    """J's smallest singular value 1.2e-12 of its largest, above the rank cut
    (RANK_RTOL = 1e-12): every route keeps that direction and gives the same
    certified answer (the least squares' cut at RCOND times the Frobenius norm
    of D, sqrt(5) sigma_1, dropped it: 0 where 833 is exact; found by review)."""
    J = np.hstack([np.diag([1, 1, 1, 1, 1, 1.2e-12]), np.zeros((6, 1))])
    limits = np.vstack([np.eye(7), -np.eye(7)])
    g = np.asarray(normal) @ J
    rows = qpslide.HalfSpaces(
        np.vstack([limits, g / np.linalg.norm(g)]), np.append(np.full(14, -1e3), 0.0)
    )
    problem = qpslide.JointProblem(J, rows, [-1, 0.5, 0, 0, 0, v6])
    for method in ("face", "active_set", "qp"):
        result = qpslide.solve_joint(problem, method=method)
        assert not result.fallback, method
        assert result.qdot[5] == pytest.approx(expected, rel=1e-6), method
