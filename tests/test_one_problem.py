"""One sliding problem and one result, in any dimension (issue 22).

``solve(rows, v_u)`` is ``min |v - v_u|^2 s.t. A v >= b``: the joint-space
problem with J = I and W = I (``JointProblem.of_rows``). Built either way it has
one answer, whichever entry and method computes it: the 3-D enumeration through
``solve`` or ``solve_joint(method="enumeration")``, the joint stack's exact
active set, or its default face route. Both results are a ``Result``.
"""

from __future__ import annotations

import typing

import numpy as np
import pytest

import qpslide
from qpslide import HalfSpaces, JointProblem, solve_joint
from qpslide.controller import ControllerStep
from qpslide.joint_result import JointResult
from qpslide.result import Result, SlidingResult

#: The contract every result holds (qpslide.result.Result).
CONTRACT = (
    "velocity",
    "v_user",
    "active",
    "active_labels",
    "method",
    "solver",
    "certificate",
    "fallback",
    "fallback_reason",
    "relaxation",
    "modified",
    "removed",
)


def feasible_problem(rng: np.random.Generator, n: int) -> tuple[HalfSpaces, np.ndarray]:
    """Rows over R^n met by a random point (b != 0 unless homogeneous), and v_u.

    Normals Gaussian, some rows repeated or scaled; offsets ``A x0 - slack``
    (a third of the rows tight at ``x0``), or zero in one problem of four.
    """
    m = int(rng.integers(1, 13))
    A = rng.standard_normal((m, n))
    for i in range(1, m):
        if rng.random() < 0.15:
            A[i] = A[int(rng.integers(0, i))] * rng.choice([1.0, 2.5, -0.1])
    if rng.random() < 0.25:
        b = np.zeros(m)
    else:
        x0 = rng.standard_normal(n)
        slack = rng.exponential(1.0, m) * (rng.random(m) > 1 / 3)
        b = A @ x0 - slack
    labels = [f"row {i}" for i in range(m)]
    return HalfSpaces(A, b, labels), rng.standard_normal(n) * 2.0


def _agree(first: Result, second: Result, scale: float) -> None:
    np.testing.assert_allclose(
        first.velocity, second.velocity, rtol=0, atol=1e-9 * scale
    )
    assert first.active_labels == second.active_labels
    assert first.active == second.active


@pytest.mark.parametrize("n", [2, 3])
def test_the_entries_and_methods_give_one_answer(n):
    rng = np.random.default_rng(2200 + n)
    moved = 0
    for _ in range(150):
        rows, v_u = feasible_problem(rng, n)
        by_rows = qpslide.solve(rows, v_u)
        problem = JointProblem.of_rows(rows, v_u)
        assert problem.task_space and problem.k == problem.nv == n
        enumerated = solve_joint(problem, method="enumeration")
        active_set = solve_joint(problem, method="active_set")
        default = solve_joint(problem)
        given_identity = solve_joint(JointProblem(np.eye(n), rows, v_u))
        scale = max(np.linalg.norm(v_u), rows.demand(), 1.0)
        for other in (enumerated, active_set, default, given_identity):
            _agree(by_rows, other, scale)
            assert isinstance(other, JointResult) and isinstance(other, Result)
            np.testing.assert_array_equal(other.qdot, other.velocity)  # J = I
        assert isinstance(by_rows, SlidingResult) and isinstance(by_rows, Result)
        assert enumerated.method == default.method == "enumeration"
        assert given_identity.method == "enumeration"
        assert active_set.method == "active_set"
        assert not enumerated.relaxation.any() and enumerated.certificate is None
        assert active_set.certificate is not None and active_set.certificate.accepted
        assert enumerated.modified == by_rows.modified
        np.testing.assert_allclose(enumerated.removed, by_rows.removed, atol=1e-12)
        moved += by_rows.modified
    assert moved > 100  # the rows shaped most answers: the agreement is not v_u's


def test_the_joint_qp_and_face_routes_agree_on_a_task_space_problem():
    rng = np.random.default_rng(2210)
    for _ in range(40):
        rows, v_u = feasible_problem(rng, 3)
        problem = JointProblem.of_rows(rows, v_u)
        base = solve_joint(problem)
        scale = max(np.linalg.norm(v_u), rows.demand(), 1.0)
        for method in ("face", "qp"):
            _agree(base, solve_joint(problem, method=method), scale)


def test_solve_on_a_joint_problem_is_solve_joint():
    rng = np.random.default_rng(2220)
    J = rng.standard_normal((3, 6))
    G = rng.standard_normal((5, 6))
    joint = JointProblem(J, HalfSpaces(G, -np.abs(rng.standard_normal(5))), [1, 0, 0])
    rows, v_u = feasible_problem(rng, 3)
    task = JointProblem.of_rows(rows, v_u)
    for problem, options in [
        (joint, {}),
        (joint, {"method": "active_set"}),
        (joint, {"method": "qp", "solver": "daqp"}),
        (task, {}),
        (task, {"method": "active_set"}),
    ]:
        via_solve = qpslide.solve(problem, **options)
        direct = solve_joint(problem, **options)
        assert type(via_solve) is JointResult
        np.testing.assert_array_equal(via_solve.qdot, direct.qdot)
        np.testing.assert_array_equal(via_solve.velocity, direct.velocity)
        assert via_solve.method == direct.method
        assert via_solve.active == direct.active
    assert qpslide.solve(joint).method == "face"  # solve_joint's default, not 3-D's
    assert qpslide.solve(task).method == "enumeration"
    # method=None is each problem's default: the enumeration for rows too
    assert qpslide.solve(rows, v_u, method=None).method == "enumeration"


def test_the_default_is_the_enumeration_only_where_it_is_exact():
    rows = HalfSpaces([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [0.1, 0.0])
    v_u = [-1.0, -1.0, 0.2]
    assert solve_joint(JointProblem.of_rows(rows, v_u)).method == "enumeration"
    for problem in (
        JointProblem(2.0 * np.eye(3), rows, v_u),
        JointProblem.of_rows(rows, v_u, weights=[1.0, 2.0, 1.0]),
        JointProblem.of_rows(rows, v_u, qdot_target=[0.0, 0.0, 0.1]),
        JointProblem.of_rows(HalfSpaces(np.eye(4)[:1]), [-1.0, 0.0, 0.0, 0.0]),
    ):
        assert solve_joint(problem).method == "face"
    # a tick's problem (checked) keeps the joint route, even with J = I
    checked = JointProblem.checked(np.eye(3), rows, np.array(v_u), (1.0, 1.0, 1.0))
    assert not checked.task_space
    assert solve_joint(checked).method == "face"


def test_a_task_tolerance_changes_nothing_with_j_the_identity():
    rows = HalfSpaces([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], [0.0, 0.05])
    v_u = [-1.0, 0.5, 1.0]
    exact = solve_joint(JointProblem.of_rows(rows, v_u), method="active_set")
    tolerant = JointProblem.of_rows(rows, v_u, task_tolerance=1e-3)
    for method in ("enumeration", "active_set"):
        result = solve_joint(tolerant, method=method)
        np.testing.assert_allclose(result.velocity, exact.velocity, atol=1e-12)
        assert not result.tolerant


def test_infeasible_rows_are_relaxed_alike():
    # x >= 1 and x <= -1: the least violation lowers each offset by 1
    rows = HalfSpaces([[1.0, 0.0], [-1.0, 0.0]], [1.0, 1.0], ["right", "left"])
    problem = JointProblem.of_rows(rows, [0.0, 0.7])
    by_rows = qpslide.solve(rows, [0.0, 0.7], on_infeasible="least_violation")
    for method in ("enumeration", "active_set"):
        result = solve_joint(problem, method=method, on_infeasible="least_violation")
        np.testing.assert_allclose(result.velocity, by_rows.velocity, atol=1e-9)
        np.testing.assert_allclose(result.relaxation, by_rows.relaxation, atol=1e-9)
        np.testing.assert_allclose(result.relaxation, [1.0, 1.0], atol=1e-9)
    for method in ("enumeration", "active_set"):
        with pytest.raises(qpslide.InfeasibleLimitationsError):
            solve_joint(problem, method=method)


@pytest.mark.parametrize("method", ["enumeration", "paper"])
@pytest.mark.parametrize(
    "problem",
    [
        JointProblem(2.0 * np.eye(3), HalfSpaces([[1.0, 0.0, 0.0]]), [-1.0, 0.0, 0.0]),
        JointProblem(np.eye(3, 4), HalfSpaces([[1.0, 0, 0, 0]]), [-1.0, 0.0, 0.0]),
        JointProblem.of_rows(HalfSpaces(np.eye(4)[:1]), [-1.0, 0.0, 0.0, 0.0]),
        JointProblem.of_rows(HalfSpaces([[1.0]]), [-1.0]),
        JointProblem.of_rows(HalfSpaces([[1.0, 0.0]]), [-1.0, 0.0], weights=[1, 4]),
        JointProblem.of_rows(HalfSpaces([[1.0, 0.0]]), [-1.0, 0.0], qdot_target=[0, 1]),
    ],
    ids=["2I", "3x4", "n=4", "n=1", "weights", "posture"],
)
def test_the_3d_methods_refuse_what_they_cannot_answer(problem, method):
    with pytest.raises(qpslide.InvalidInputError) as err:
        solve_joint(problem, method=method)
    assert err.value.argument == "method"
    with pytest.raises(qpslide.InvalidInputError) as err:
        qpslide.solve(problem, method=method)
    assert err.value.argument == "method"


def test_solve_says_which_velocity_is_missing_or_extra():
    rows = HalfSpaces([[1.0, 0.0, 0.0]])
    with pytest.raises(qpslide.InvalidInputError) as err:
        qpslide.solve(rows)
    assert err.value.argument == "v_user"
    with pytest.raises(qpslide.InvalidInputError) as err:
        qpslide.solve(JointProblem.of_rows(rows, [1.0, 0.0, 0.0]), [1.0, 0.0, 0.0])
    assert err.value.argument == "v_user"
    with pytest.raises(qpslide.InvalidInputError) as err:
        qpslide.solve(np.eye(3), [1.0, 0.0, 0.0])
    assert err.value.argument == "problem"


def test_both_results_hold_the_common_contract():
    rows = HalfSpaces([[1.0, 0.0, 0.0]], labels=["wall"])
    v_u = [-1.0, 0.5, 0.0]
    for result in (
        qpslide.solve(rows, v_u),
        qpslide.solve(rows, v_u, method="qp"),
        solve_joint(JointProblem.of_rows(rows, v_u)),
        solve_joint(JointProblem(np.eye(3, 5), HalfSpaces(np.eye(5)[:1]), v_u)),
    ):
        assert isinstance(result, Result)
        for name in CONTRACT:
            getattr(result, name)
        assert result.active_labels in (("wall",), ("row 0",))
        assert result.modified
        np.testing.assert_allclose(result.removed, [-1.0, 0.0, 0.0], atol=1e-12)
        with pytest.raises(AttributeError):
            result.anything = 1  # type: ignore[attr-defined]
    assert typing.get_type_hints(ControllerStep)["result"] is Result
