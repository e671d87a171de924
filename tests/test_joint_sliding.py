"""The joint-space sliding problem (issue 12): every route, one answer, certified.

Routes: the exact active-set method and the QP backends (daqp, proxqp, osqp,
quadprog; with and without fallback). References written here without
qpslide's joint code: a brute-force enumeration of faces for small m (every
independent set of rows, the lexicographic solution of its equalities, kept when
it meets both levels' KKT conditions, checked with scipy's NNLS), and, for a
square invertible J, the existing 3-D enumeration in task space.
"""

from __future__ import annotations

import json
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import nnls

import qpslide
from qpslide.joint_sliding import FEAS_RTOL
from qpslide.methods import joint_qp

SHAPES = [(3, 3), (3, 6), (3, 7), (6, 6), (6, 7)]
QP_SOLVERS = [s for s in ("daqp", "proxqp", "osqp") if s in qpslide.installed_solvers()]
ROUTES = [("active_set", None, True), ("face", None, True)] + [
    ("qp", s, f) for s in QP_SOLVERS for f in (True, False)
]
if "quadprog" in qpslide.installed_solvers():
    ROUTES.append(("qp", "quadprog", True))  # refuses a singular Hessian: fallback


# -- the problems --------------------------------------------------------------


def random_problem(rng: np.random.Generator, k: int, nv: int, m_max: int = 30):
    """(J, G, h, v_u, w, q_p): rows through a feasible point, some adversarial."""
    J = rng.standard_normal((k, nv))
    m = int(rng.integers(0, m_max + 1))
    G = rng.standard_normal((m, nv))
    v_scale = 10.0 ** rng.uniform(-2, 1)
    kind = rng.choice(["zero", "nonpositive", "positive"], p=[0.3, 0.4, 0.3])
    if kind == "zero":
        h = np.zeros(m)
    elif kind == "nonpositive":
        h = -rng.exponential(0.5 * v_scale, m)
    else:  # some rows ask for motion, all met by q0 (feasible by construction)
        q0 = rng.standard_normal(nv) * v_scale
        h = G @ q0 - rng.exponential(0.3 * v_scale, m) * (rng.random(m) < 0.7)
    extra_G, extra_h = [], []
    for _ in range(int(rng.integers(0, 4)) if m else 0):
        i = int(rng.integers(0, m))
        poison = rng.choice(["duplicate", "near-parallel", "tiny", "huge-offset"])
        if poison == "duplicate":
            f = float(rng.choice([1.0, 3.0, 1e-6, 1e6]))
            extra_G.append(G[i] * f)
            extra_h.append(h[i] * f)
        elif poison == "near-parallel":
            eps = 10.0 ** rng.uniform(-12, -6)
            extra_G.append(G[i] + eps * rng.standard_normal(nv))
            extra_h.append(h[i] + min(0.0, eps * rng.standard_normal()))
        elif poison == "tiny":
            f = 10.0 ** rng.uniform(-11, -7)
            extra_G.append(G[i] * f)
            extra_h.append(min(h[i], 0.0) * f)
        else:
            extra_G.append(rng.standard_normal(nv))
            extra_h.append(-(10.0 ** rng.uniform(3, 12)) * v_scale)
    if extra_G:
        G = np.vstack([G, extra_G])
        h = np.concatenate([h, extra_h])
        if kind == "positive":  # a near-parallel copy of a tight row: still q0
            h = np.minimum(h, G @ q0)
    order = rng.permutation(h.shape[0])
    v_u = rng.standard_normal(k) * v_scale * 3
    w = np.ones(k) if rng.random() < 0.5 else 10.0 ** rng.uniform(-1, 1, k)
    q_p = np.zeros(nv) if rng.random() < 0.5 else rng.standard_normal(nv) * v_scale
    return J, G[order].reshape(-1, nv), h[order], v_u, w, q_p


def velocity_scale(J, G, h, v_u, w, q_p) -> float:
    """The contract's s, from numpy's own pseudo-inverse."""
    root = np.sqrt(w)
    q_u = np.linalg.pinv(root[:, None] * J) @ (root * v_u)
    demand = h / np.linalg.norm(G, axis=1) if h.size else np.zeros(1)
    return max(np.linalg.norm(q_u), np.linalg.norm(q_p), float(demand.max()), 0.0)


def worst_violation(G, h, q) -> float:
    if not h.size:
        return -np.inf
    return float(((h - G @ q) / np.linalg.norm(G, axis=1)).max())


def answers(problem, on_infeasible="raise"):
    out = []
    for method, solver, fallback in ROUTES:
        name = f"{method} {solver} fallback={fallback}"
        try:
            out.append(
                (
                    name,
                    qpslide.solve_joint(
                        problem,
                        method=method,
                        solver=solver,
                        fallback=fallback,
                        on_infeasible=on_infeasible,
                    ),
                )
            )
        except qpslide.SolverFailedError as err:
            out.append((name, err))
    return out


# -- the independent reference ---------------------------------------------------


def _null(M: np.ndarray, n: int) -> np.ndarray:
    if M.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(M)
    rank = int((s > 1e-10 * max(s[0], 1e-300)).sum())
    return Vt[rank:].T


def reference_answer(J, G, h, v_u, w, q_p):
    """The lexicographic answer by enumeration of faces (m <= ~8), or None."""
    root = np.sqrt(w)
    Jw, y = root[:, None] * J, root * v_u
    norms = np.linalg.norm(G, axis=1)
    Gh, hh = G / norms[:, None], h / norms
    m, nv = Gh.shape
    s = max(velocity_scale(J, G, h, v_u, w, q_p), 1e-300)
    N_J = _null(Jw, nv)
    for size in range(0, min(m, nv) + 1):
        for S in combinations(range(m), size):
            S = list(S)
            GS = Gh[S]
            if size and np.linalg.matrix_rank(GS, tol=1e-9) < size:
                continue
            q0 = np.linalg.pinv(GS) @ hh[S] if size else np.zeros(nv)
            N = _null(GS, nv)
            q1 = q0 + N @ (np.linalg.pinv(Jw @ N) @ (y - Jw @ q0))
            C = np.vstack([GS, Jw])
            d = np.concatenate([hh[S], Jw @ q1])
            q = q_p + np.linalg.pinv(C, rcond=1e-12) @ (d - C @ q_p)
            if m and (Gh @ q - hh).min() < -1e-9 * s:
                continue
            T = np.flatnonzero(Gh @ q - hh <= 1e-9 * s)
            g1 = Jw.T @ (Jw @ q - y)
            g1_scale = np.linalg.norm(Jw, 2) * (
                np.linalg.norm(Jw @ q) + np.linalg.norm(y)
            )
            if T.size:
                _, r1 = nnls(Gh[T].T, g1)
            else:
                r1 = np.linalg.norm(g1)
            if r1 > 1e-9 * max(g1_scale, 1e-300):
                continue
            g2 = N_J.T @ (q - q_p)
            if N_J.shape[1]:
                _, r2 = (
                    nnls((Gh[T] @ N_J).T, g2) if T.size else (None, np.linalg.norm(g2))
                )
                if r2 > 1e-9 * s:
                    continue
            return q
    return None


# -- the harness -----------------------------------------------------------------


@pytest.mark.parametrize("k, nv", SHAPES)
@pytest.mark.parametrize("seed", range(12))
def test_every_route_gives_the_same_certified_answer(k, nv, seed):
    rng = np.random.default_rng(1000 * seed + 10 * k + nv)
    for _ in range(4):
        J, G, h, v_u, w, q_p = random_problem(rng, k, nv)
        problem = qpslide.JointProblem(
            J, qpslide.HalfSpaces(G, h, n=nv), v_u, weights=w, qdot_target=q_p
        )
        s = velocity_scale(J, G, h, v_u, w, q_p)
        results = answers(problem)
        exact = results[0][1]
        assert isinstance(exact, qpslide.JointResult), exact
        root = np.sqrt(w)
        v_tol = 1e-9 * max(
            np.linalg.norm(root * v_u), np.linalg.norm(root[:, None] * J, 2) * s
        )
        for name, result in results:
            if isinstance(result, Exception):
                assert "fallback=False" in name, (name, result)
                continue
            assert result.certificate.accepted, name
            assert worst_violation(G, h, result.qdot) <= FEAS_RTOL * s, name
            np.testing.assert_allclose(result.velocity, J @ result.qdot)
            dv = np.linalg.norm(root * (result.velocity - exact.velocity))
            assert dv <= v_tol, (name, dv / v_tol)
            # level 2 on nearly parallel rows: the faces of two rows 1e-12 apart
            # give joint velocities up to ~1e-8 s apart (measured, osqp)
            dq = np.linalg.norm(result.qdot - exact.qdot)
            assert dq <= 1e-7 * s, (name, dq / s)


@pytest.mark.parametrize("k, nv", SHAPES)
@pytest.mark.parametrize("seed", range(10))
def test_the_exact_method_agrees_with_the_enumeration_of_faces(k, nv, seed):
    rng = np.random.default_rng(7 + 100 * seed + k * nv)
    J, G, h, v_u, w, q_p = random_problem(rng, k, nv, m_max=7)
    expected = reference_answer(J, G, h, v_u, w, q_p)
    assert expected is not None  # feasible by construction
    problem = qpslide.JointProblem(
        J, qpslide.HalfSpaces(G, h, n=nv), v_u, weights=w, qdot_target=q_p
    )
    s = velocity_scale(J, G, h, v_u, w, q_p)
    result = qpslide.solve_joint(problem)
    assert np.linalg.norm(result.qdot - expected) <= 1e-7 * s


# -- the square case is the 3-D enumeration ----------------------------------------


@pytest.mark.parametrize("seed", range(40))
def test_square_jacobian_gives_the_task_space_enumeration(seed):
    rng = np.random.default_rng(seed)
    J, G, h, v_u, _, _ = random_problem(rng, 3, 3, m_max=12)
    if np.linalg.cond(J) > 1e6:
        J = J + np.eye(3)
    problem = qpslide.JointProblem(J, qpslide.HalfSpaces(G, h, n=3), v_u)
    expected = qpslide.slide(v_u, G @ np.linalg.inv(J), h)  # rows over v = J q
    for method in ("active_set", "qp"):
        v = qpslide.solve_joint(problem, method=method).velocity
        scale = max(np.linalg.norm(v_u), np.linalg.norm(expected))
        assert np.linalg.norm(v - expected) <= 1e-9 * scale, method


# -- level 2 is exact --------------------------------------------------------------


@pytest.mark.parametrize("k, nv", [(3, 6), (3, 7), (6, 7)])
@pytest.mark.parametrize("seed", range(6))
def test_the_posture_target_never_changes_the_task_velocity(k, nv, seed):
    rng = np.random.default_rng(seed)
    J, G, h, v_u, w, _ = random_problem(rng, k, nv, m_max=20)
    rows = qpslide.HalfSpaces(G, h, n=nv)
    for method in ("active_set", "qp"):
        base = qpslide.solve_joint(
            qpslide.JointProblem(J, rows, v_u, weights=w), method=method
        )
        for scale in (0.1, 1.0, 100.0):
            q_p = rng.standard_normal(nv) * scale
            problem = qpslide.JointProblem(J, rows, v_u, weights=w, qdot_target=q_p)
            result = qpslide.solve_joint(problem, method=method)
            if result.fallback != base.fallback:
                continue  # another route answered: the harness compares routes
            # level 1 never reads q_p: the same v_m but for J V2 z's rounding
            size = np.linalg.norm(base.velocity) + np.linalg.norm(v_u)
            dv = np.linalg.norm(result.velocity - base.velocity)
            assert dv <= 1e-12 * (size + np.linalg.norm(q_p)), (scale, method)


@pytest.mark.parametrize("k, nv", SHAPES)
def test_without_rows_the_answer_is_the_pseudo_inverse_plus_the_null_projection(k, nv):
    rng = np.random.default_rng(k * nv)
    J = rng.standard_normal((k, nv))
    v_u, q_p = rng.standard_normal(k), rng.standard_normal(nv)
    w = 10.0 ** rng.uniform(-1, 1, k)
    Jp = np.linalg.pinv(J)
    expected = Jp @ v_u + (np.eye(nv) - Jp @ J) @ q_p  # J full row rank: W-free
    problem = qpslide.JointProblem(
        J, qpslide.HalfSpaces.empty(nv), v_u, weights=w, qdot_target=q_p
    )
    for method in ("active_set", "qp"):
        result = qpslide.solve_joint(problem, method=method)
        np.testing.assert_allclose(result.qdot, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(result.velocity, v_u, rtol=0, atol=1e-12)
        assert result.active == ()


def test_level_two_picks_the_least_joint_speed_among_equal_task_velocities():
    # 1 task dim, 2 joints: v = q1 + q2; a row q1 >= 1 forces q1 up; least speed
    # among q1 + q2 = 1 with q1 >= 1 is (1, 0) -- not a weighted compromise.
    J = np.array([[1.0, 1.0]])
    rows = qpslide.HalfSpaces([[1.0, 0.0]], [1.0], ["push"])
    for method in ("active_set", "qp"):
        r = qpslide.solve_joint(qpslide.JointProblem(J, rows, [1.0]), method=method)
        np.testing.assert_allclose(r.qdot, [1.0, 0.0], atol=1e-12)
        assert r.active_labels == ("push",)


# -- degenerate working sets from a real controller tick ----------------------------

TICKS = [
    "jaco6_degenerate_tick.json",
    "panda_pose_tick.json",
    "ur5_zero_command_tick.json",
    "ur5_pose_zero_command_tick.json",
]


@pytest.mark.parametrize("name", TICKS)
def test_a_controller_tick_is_answered_and_certified_by_every_route(name):
    # jaco6: wall rows and their nearly parallel capsule-end twins; panda pose:
    # rows in the range of J^T (null-space parts of rounding size); ur5 zero
    # commands: level-2 multipliers of 1e11, a polish onto a row's wrong side
    tick = json.loads((Path(__file__).parent / "data" / name).read_text())
    J, G, h = (np.array(tick[key]) for key in ("jacobian", "normals", "offsets"))
    v_u, w, q_p = (np.array(tick[key]) for key in ("v_user", "weights", "qdot_target"))
    problem = qpslide.JointProblem(
        J, qpslide.HalfSpaces(G, h), v_u, weights=w, qdot_target=q_p
    )
    s = velocity_scale(J, G, h, v_u, w, q_p)
    on_infeasible = tick.get("on_infeasible", "raise")  # the controller's
    exact = qpslide.solve_joint(problem, on_infeasible=on_infeasible)
    assert exact.certificate.accepted
    h = h - exact.relaxation  # (zeros unless the rows conflicted)
    assert worst_violation(G, h, exact.qdot) <= FEAS_RTOL * s
    # the answer meets both levels' KKT conditions (scipy's NNLS, tight rows)
    Gh = G / np.linalg.norm(G, axis=1)[:, None]
    T = list(exact.active)
    g1 = J.T @ (w * (J @ exact.qdot - v_u))
    g1_size = np.linalg.norm(J, 2) * (np.linalg.norm(v_u) + np.linalg.norm(J, 2) * s)
    lam, residual = nnls(Gh[T].T, g1)
    assert residual <= 1e-10 * (g1_size + np.linalg.norm(lam))  # backward error
    N = np.linalg.svd(np.sqrt(w)[:, None] * J)[2][J.shape[0] :].T
    if N.shape[1]:  # (scipy's NNLS is exact here; the multipliers may be 1e11)
        assert nnls((Gh[T] @ N).T, N.T @ (exact.qdot - q_p))[1] <= 1e-9 * s
    for name, result in answers(problem, on_infeasible)[1:]:
        if isinstance(result, Exception):
            assert "fallback=False" in name, (name, result)
            continue
        assert np.linalg.norm(result.qdot - exact.qdot) <= 1e-7 * s, name


# -- rank-deficient Jacobians ------------------------------------------------------


@pytest.mark.parametrize("seed", range(8))
def test_a_rank_deficient_jacobian_still_gets_one_certified_answer(seed):
    rng = np.random.default_rng(seed)
    J, G, h, v_u, w, q_p = random_problem(rng, 6, 7, m_max=15)
    J[5] = J[4] * 2.0  # rank 5: a singularity of the pose task
    J[:, 6] = 0.0
    problem = qpslide.JointProblem(
        J, qpslide.HalfSpaces(G, h, n=7), v_u, weights=w, qdot_target=q_p
    )
    assert problem.rank == 5
    s = velocity_scale(J, G, h, v_u, w, q_p)
    results = answers(problem)
    exact = results[0][1]
    for name, result in results:
        if isinstance(result, Exception):
            assert "fallback=False" in name
            continue
        assert worst_violation(G, h, result.qdot) <= FEAS_RTOL * s
        assert np.linalg.norm(result.qdot - exact.qdot) <= 1e-7 * s, name


def test_a_zero_jacobian_projects_the_posture_target_onto_the_rows():
    rows = qpslide.HalfSpaces([[1.0, 0.0, 0.0]], [0.5])
    problem = qpslide.JointProblem(np.zeros((3, 3)), rows, [1.0, 2.0, 3.0])
    result = qpslide.solve_joint(problem)
    np.testing.assert_allclose(result.qdot, [0.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(result.velocity, 0.0)


@pytest.mark.parametrize("seed", range(6))
def test_more_task_rows_than_joints(seed):
    # a pose task (k = 6) on a 3-joint arm: J has rank 3, level 1 is a
    # W-projection inside its range; the enumeration of faces agrees
    rng = np.random.default_rng(seed)
    J, G, h, v_u, w, q_p = random_problem(rng, 6, 3, m_max=6)
    problem = qpslide.JointProblem(
        J, qpslide.HalfSpaces(G, h, n=3), v_u, weights=w, qdot_target=q_p
    )
    assert problem.rank == 3
    expected = reference_answer(J, G, h, v_u, w, q_p)
    s = velocity_scale(J, G, h, v_u, w, q_p)
    for method in ("active_set", "qp"):
        result = qpslide.solve_joint(problem, method=method)
        assert np.linalg.norm(result.qdot - expected) <= 1e-7 * s, method


# -- scale -------------------------------------------------------------------------


@pytest.mark.parametrize("factor", [1e-120, 1e-30, 1e30, 1e120])
def test_the_answer_scales_with_the_problem(factor):
    rng = np.random.default_rng(11)
    J, G, h, v_u, w, q_p = random_problem(rng, 3, 7, m_max=15)
    base = qpslide.solve_joint(
        qpslide.JointProblem(
            J, qpslide.HalfSpaces(G, h, n=7), v_u, weights=w, qdot_target=q_p
        )
    )
    scaled = qpslide.JointProblem(
        J,
        qpslide.HalfSpaces(G, h * factor, n=7),
        v_u * factor,
        weights=w,
        qdot_target=q_p * factor,
    )
    for method in ("active_set", "qp"):
        result = qpslide.solve_joint(scaled, method=method)
        np.testing.assert_allclose(
            result.qdot / factor, base.qdot, rtol=0, atol=1e-9 * base.scale
        )
        assert result.scale == pytest.approx(base.scale * factor, rel=1e-12)


def test_a_scale_the_solvers_cannot_square_is_refused():
    problem = qpslide.JointProblem(
        np.eye(3), qpslide.HalfSpaces.empty(3), [1e150, 0, 0]
    )
    with pytest.raises(qpslide.InvalidInputError) as err:
        # (the joint routes' check; J = I's default, the enumeration, answers
        # v_u itself when there is no row to square it against)
        qpslide.solve_joint(problem, method="face")
    assert err.value.argument == "v_user"


def test_no_motion_asked_gives_zero():
    rows = qpslide.HalfSpaces([[1.0, 0.0, 0.0, 0.0]], [-1.0])
    J = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    problem = qpslide.JointProblem(J, rows, [0.0, 0.0, 5.0])  # out of J's range
    result = qpslide.solve_joint(problem)
    assert result.scale == 0.0
    np.testing.assert_array_equal(result.qdot, np.zeros(4))


# -- infeasible rows ---------------------------------------------------------------


def _conflict(nv: int = 7):
    G = np.zeros((3, nv))
    G[0, 0], G[1, 0], G[2, 1] = 1.0, -1.0, 1.0
    h = np.array([1.0, 1.0, -5.0])  # q1 >= 1 and q1 <= -1: no velocity
    return G, h


@pytest.mark.parametrize("method", ["active_set", "qp"])
def test_infeasible_rows_are_named(method):
    G, h = _conflict()
    J = np.random.default_rng(0).standard_normal((3, 7))
    problem = qpslide.JointProblem(
        J, qpslide.HalfSpaces(G, h, ["a", "b", "c"]), [1, 0, 0]
    )
    with pytest.raises(qpslide.InfeasibleLimitationsError) as err:
        qpslide.solve_joint(problem, method=method)
    assert set(err.value.labels) == {"a", "b"}


@pytest.mark.parametrize("method", ["active_set", "qp"])
def test_least_violation_lowers_only_positive_offsets(method):
    G, h = _conflict()
    J = np.random.default_rng(0).standard_normal((3, 7))
    problem = qpslide.JointProblem(J, qpslide.HalfSpaces(G, h), [1.0, 0.0, 0.0])
    r = qpslide.solve_joint(problem, method=method, on_infeasible="least_violation")
    np.testing.assert_allclose(r.relaxation, [1.0, 1.0, 0.0], atol=1e-6)
    assert r.relaxation[2] == 0.0
    assert worst_violation(G, h - r.relaxation, r.qdot) <= FEAS_RTOL * r.scale


# -- the gate ----------------------------------------------------------------------


def test_a_wrong_backend_answer_is_refused_and_replaced(monkeypatch):
    rng = np.random.default_rng(3)
    J, G, h, v_u, _, _ = random_problem(rng, 3, 7, m_max=10)
    G, h = np.vstack([G, np.eye(7)[:1]]), np.concatenate([h, [0.0]])
    v_u = -np.abs(v_u)
    problem = qpslide.JointProblem(J, qpslide.HalfSpaces(G, h), v_u)
    exact = qpslide.solve_joint(problem)
    bad = {"daqp": lambda H, f, A, b: -10.0 * np.ones(A.shape[1])}  # violates row -1
    monkeypatch.setattr(joint_qp, "_NATIVE", {**joint_qp._NATIVE, **bad})
    r = qpslide.solve_joint(problem, method="qp", solver="daqp")
    assert r.fallback and r.fallback_reason
    np.testing.assert_allclose(r.qdot, exact.qdot, atol=1e-12)
    with pytest.raises(qpslide.SolverFailedError, match="active_set"):
        qpslide.solve_joint(problem, method="qp", solver="daqp", fallback=False)


# -- bad input -----------------------------------------------------------------------

GOOD = dict(jacobian=np.eye(3, 6), rows=qpslide.HalfSpaces.empty(6), v_user=[1, 0, 0])


@pytest.mark.parametrize(
    "change, argument",
    [
        ({"jacobian": np.full((3, 6), np.nan)}, "jacobian"),
        ({"jacobian": np.ones(6)}, "jacobian"),
        ({"jacobian": "J"}, "jacobian"),
        ({"rows": np.eye(6)}, "rows"),
        ({"rows": qpslide.HalfSpaces.empty(3)}, "rows"),
        ({"v_user": [1.0, 0.0]}, "v_user"),
        ({"v_user": [np.inf, 0.0, 0.0]}, "v_user"),
        ({"weights": [1.0, 0.0, 1.0]}, "weights"),
        ({"weights": [1.0, 1.0]}, "weights"),
        ({"qdot_target": np.zeros(5)}, "qdot_target"),
    ],
)
def test_bad_problems_name_the_argument(change, argument):
    kwargs = {**GOOD, **change}
    with pytest.raises(qpslide.InvalidInputError) as err:
        qpslide.JointProblem(
            kwargs["jacobian"],
            kwargs["rows"],
            kwargs["v_user"],
            weights=kwargs.get("weights"),
            qdot_target=kwargs.get("qdot_target"),
        )
    assert err.value.argument == argument


@pytest.mark.parametrize(
    "options, error",
    [
        ({"method": "simplex"}, qpslide.UnknownMethodError),
        ({"method": "enumeration"}, qpslide.InvalidInputError),  # J is 3 x 6
        ({"solver": "daqp"}, qpslide.InvalidInputError),
        ({"method": "qp", "solver": "nope"}, qpslide.UnknownSolverError),
        ({"on_infeasible": "ignore"}, qpslide.InvalidInputError),
    ],
)
def test_bad_options_are_refused(options, error):
    problem = qpslide.JointProblem(**GOOD)
    with pytest.raises(error):
        qpslide.solve_joint(problem, **options)


def test_not_a_problem_is_refused():
    with pytest.raises(qpslide.InvalidInputError) as err:
        qpslide.solve_joint(np.eye(3))
    assert err.value.argument == "problem"


def test_the_problem_is_immutable():
    problem = qpslide.JointProblem(**GOOD)
    with pytest.raises(ValueError):
        problem.jacobian[0, 0] = 2.0
    with pytest.raises(AttributeError):
        problem.extra = 1
