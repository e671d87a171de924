"""Inconsistent rows whose relaxed set is thin: one answer, and no false certificate.

A row asking for motion and a nearly opposite one (a joint past its limit and a
singular-value row at a wrist singularity; random ones here) are relaxed by the
least violation into a slab of width 0, often held open only by velocity limits
far away. There the multipliers of nearly opposite rows are huge, and a check
that divides by them, or that ignores a multiplier on a row tight only to the
tolerance, certifies a point far from the optimum. Problems of that kind:
the UR5 at its wrist_2 limit, the recorded UR5 pose tick, random ones with a
rank-deficient or nearly singular Jacobian.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import qpslide
from qpslide.joint_sliding import ACTIVE_RTOL, FEAS_RTOL, KKT_RTOL
from qpslide.methods import joint_certificate
from qpslide.robots import ur5

DATA = Path(__file__).parent / "data"
#: 9e-7 rad past the wrist_2 lower limit, the wrist singular (sin q5 ~ 9e-7).
WRIST_2_AT_LIMIT = [0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -6.28318620718, 0.0]


def objective(problem: qpslide.JointProblem, qdot: np.ndarray) -> float:
    """Level 1's objective, the task-velocity error squared in the task metric."""
    error = problem.jacobian @ qdot - problem.v_user
    return float(np.sum(problem.weights * error * error))


def worst(problem: qpslide.JointProblem, qdot, relaxation) -> float:
    """The largest violation of the relaxed unit rows [rad/s] (0 if none)."""
    rows = problem.rows
    h = rows.unit_offsets - relaxation / rows.norms
    return float(max(0.0, (h - rows.unit_normals @ qdot).max()))


def recorded(name: str) -> qpslide.JointProblem:
    tick = json.loads((DATA / name).read_text())
    J, G, h = (np.array(tick[key]) for key in ("jacobian", "normals", "offsets"))
    v_u, w, q_p = (np.array(tick[k]) for k in ("v_user", "weights", "qdot_target"))
    return qpslide.JointProblem(
        J, qpslide.HalfSpaces(G, h), v_u, weights=w, qdot_target=q_p
    )


def test_the_certificate_refuses_a_fit_with_huge_multipliers():
    """On the recorded UR5 pose tick, joint 1 moved from the optimum to its
    velocity limit: still feasible, level 1 ~46 % worse. The rows tight there
    include nearly opposite ones, whose multipliers (4e7) fit the gradient to
    a backward error of 2e-9 when divided by their size; the absolute residual
    is 0.24 of a gradient of 0.58. The certificate must refuse it."""
    problem = recorded("ur5_pose_zero_command_tick.json")
    exact = qpslide.solve_joint(
        problem, method="active_set", on_infeasible="least_violation"
    )
    assert exact.certificate.accepted
    wrong = exact.qdot.copy()
    wrong[0] = 3.15  # joint 1's velocity limit [rad/s]
    s = exact.scale
    assert worst(problem, wrong, exact.relaxation) <= FEAS_RTOL * s
    assert objective(problem, wrong) >= 1.2 * objective(problem, exact.qdot)
    rows, r = problem.rows, problem.rank
    V = problem.decomposition()[2]
    cert = joint_certificate.certify(
        problem.jacobian,
        problem.weights,
        problem.v_user,
        problem.qdot_target,
        V[:, r:],
        rows.unit_normals,
        rows.unit_offsets - exact.relaxation / rows.norms,
        wrong,
        scale=s,
        feas_tol=FEAS_RTOL * s,
        active_tol=ACTIVE_RTOL * s,
        kkt_rtol=KKT_RTOL,
    )
    assert not cert.accepted and "level-1" in cert.reason


def test_a_multiplier_on_a_row_tight_only_to_the_tolerance_is_a_gap():
    """x >= 0 and -x + eps y >= 0 (a slab 1e-12 wide at y = 1), J = I, v_u =
    (0, -1): the optimum is 0. At (0, 1) the gradient (0, 2) is exactly
    (2/eps)(1, 0) + (2/eps)(-1, eps), on rows within the tolerance of tight,
    so the fit is exact; the complementarity gap (2/eps) eps = 2 is not."""
    eps = 1e-12
    G = np.array([[1.0, 0.0], [-1.0, eps]])
    G = G / np.linalg.norm(G, axis=1)[:, None]
    h = np.zeros(2)
    q = np.array([0.0, 1.0])
    args = (np.eye(2), np.ones(2), np.array([0.0, -1.0]), np.zeros(2))
    tol = dict(scale=1.0, feas_tol=FEAS_RTOL, active_tol=ACTIVE_RTOL)
    cert = joint_certificate.certify(
        *args, np.zeros((2, 0)), G, h, q, kkt_rtol=KKT_RTOL, **tol
    )
    assert not cert.accepted and "level-1" in cert.reason
    optimum = joint_certificate.certify(
        *args, np.zeros((2, 0)), G, h, np.zeros(2), kkt_rtol=KKT_RTOL, **tol
    )
    assert optimum.accepted  # (the check itself still certifies the optimum)
    top = 1.0
    given = joint_certificate.from_multipliers(
        np.eye(2),
        np.array([0.0, -1.0]),
        np.zeros(2),
        np.zeros((2, 0)),
        G,
        h,
        q,
        np.array([0, 1]),
        np.full(2, 2.0 / eps),
        None,
        top=top,
        scale=1.0,
        feas_tol=FEAS_RTOL,
        kkt_rtol=KKT_RTOL,
    )
    assert not given.accepted and "level-1" in given.reason


@pytest.fixture(scope="module")
def wrist_problem():
    robot = ur5()
    controller = qpslide.SlidingController(robot, qpslide.Scene(), task="pose")
    tick = controller.tick_input(robot.configuration(WRIST_2_AT_LIMIT), 0.01)
    rows = controller.build(tick)[1]
    # the joint, 9e-7 rad past its limit, is no longer pushed back by the
    # controller (within check_configuration's tolerance); its row as it was
    # when it was: the recovery q5_dot >= 9e-7 / dt
    k = rows.labels.index("joint 5 lower limit")
    offsets = rows.offsets.copy()
    assert offsets[k] == 0.0
    offsets[k] = 9e-5
    rows = qpslide.HalfSpaces(rows.normals, offsets, rows.labels, n=rows.n)
    return qpslide.JointProblem(
        tick.jacobian, rows, np.zeros(6), weights=controller.task.weights
    )


def test_the_exact_method_answers_the_ur5_at_its_wrist_limit(wrist_problem):
    """The joint 5 recovery (q5 >= 9e-5) against the singular-value row (b = 0,
    g5 = -0.06): the relaxed set is a slab of width 0 that only joints 2-4 at
    their limits hold open. The active set once cycled there (multipliers of
    +-4e3 on the slab's rows, rounding); now it answers, certified, and the
    face route's answer is the same."""
    exact = qpslide.solve_joint(
        wrist_problem, method="active_set", on_infeasible="least_violation"
    )
    assert exact.certificate.accepted
    s = exact.scale
    assert worst(wrist_problem, exact.qdot, exact.relaxation) <= FEAS_RTOL * s
    face = qpslide.solve_joint(wrist_problem, on_infeasible="least_violation")
    assert np.abs(face.relaxation - exact.relaxation).max() <= FEAS_RTOL * s
    assert np.linalg.norm(face.qdot - exact.qdot) <= 1e-7 * max(
        s, float(np.linalg.norm(exact.qdot))
    )


def nearly_contradictory(rng: np.random.Generator):
    """A demand row, its near-opposite, a row coupling them, velocity limits.

    The Jacobian is rank-deficient (rank 3-5 of 6) or has a singular value of
    1e-9..1e-6; the near-opposite row is off by 1e-9..1e-5 in one direction and
    1e-15..1e-12 in another (as a singular-value gradient's rounding).
    """
    nv, k = int(rng.choice([6, 7])), 6
    rank = int(rng.integers(3, 6))
    J = rng.standard_normal((k, rank)) @ rng.standard_normal((rank, nv))
    if rng.random() < 0.5:
        U, S, Vt = np.linalg.svd(J, full_matrices=False)
        S[-1] = 10.0 ** rng.uniform(-9, -6)
        J = U @ np.diag(S) @ Vt
    a, d, d2, e = np.linalg.qr(rng.standard_normal((nv, 4)))[0].T
    opposite = -a + 10.0 ** rng.uniform(-9, -5) * d
    opposite = opposite + 10.0 ** rng.uniform(-15, -12) * d2
    theta = rng.uniform(0.3, 1.2)
    coupling = math.cos(theta) * e + math.sin(theta) * a
    G = np.vstack([np.eye(nv), -np.eye(nv), a, opposite, coupling])
    demand = 10.0 ** rng.uniform(-5, -2)
    h = np.concatenate([np.full(2 * nv, -3.0), [demand, 0.0, 0.0]])
    extra = int(rng.integers(0, 6))
    G = np.vstack([G, rng.standard_normal((extra, nv))])
    h = np.concatenate([h, -rng.exponential(0.5, extra)])
    v_u = rng.standard_normal(k) * rng.choice([0.0, 1e-3, 0.1])
    return qpslide.JointProblem(J, qpslide.HalfSpaces(G, h, n=nv), v_u)


@pytest.mark.parametrize("seed", range(4))
def test_face_and_active_set_agree_on_nearly_contradictory_rows(seed):
    """Both routes relax the rows by the same least amounts (to the gate's
    tolerance), both certified; a problem whose answer is too long to check
    (MAX_ANSWER) is refused by both. Once daqp's phase-1
    face relaxed up to 600 x the tolerance more than the least, with a lower
    objective on its wider set (17 of 300 such problems)."""
    rng = np.random.default_rng(seed)
    for _ in range(25):
        problem = nearly_contradictory(rng)
        answers = []
        for method in ("face", "active_set"):
            try:
                answers.append(
                    qpslide.solve_joint(
                        problem, method=method, on_infeasible="least_violation"
                    )
                )
            except qpslide.SolverFailedError as err:
                assert "longer than" in str(err), (method, err)
                answers.append(None)
        face, exact = answers
        assert (face is None) == (exact is None)
        if exact is None:
            continue
        s = exact.scale
        assert face.certificate.accepted and exact.certificate.accepted
        assert np.abs(face.relaxation - exact.relaxation).max() <= 10 * FEAS_RTOL * s
        # (their level-1 objectives may differ: a slab of width 0 held to the
        # tolerance FEAS_RTOL s admits points the exact slab does not, and its
        # multipliers, 1e9 and more, make the objective that sensitive)
