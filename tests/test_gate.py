"""The tolerance contract, attacked: no row can loosen another.

Every answer of every route (the enumeration's float and array paths, every QP
backend with and without fallback, the batch) must violate no row by more than
``FEAS_RTOL * s`` in that row's own units, with ``s = max(|v_u|, max_i b_i^+ /
|a_i|)`` computed here independently of qpslide, or raise a qpslide error. The
problems mix ordinary rows with the rows that used to inflate the tolerance for
all the others: tiny normals, huge negative offsets, near-parallel and
duplicated rows.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reference import reference_projection

import qpslide
from qpslide.sliding import FEAS_RTOL

QP_SOLVERS = [
    s
    for s in ("daqp", "osqp", "proxqp", "quadprog")
    if s in qpslide.installed_solvers()
]


def velocity_scale(A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> float:
    """The contract's s, from the rows as given (no qpslide code)."""
    demand = b / np.linalg.norm(A, axis=1)
    return max(float(np.linalg.norm(v_u)), float(demand.max(initial=0.0)), 0.0)


def worst_violation(A: np.ndarray, b: np.ndarray, v: np.ndarray) -> float:
    """max_i (b_i - a_i^T v) / |a_i|: the worst violation in each row's units."""
    norms = np.linalg.norm(A, axis=1)
    return float(((b - A @ v) / norms).max(initial=-np.inf))


@st.composite
def poisoned(draw, n: int = 3, near_parallel: bool = True):
    """Ordinary rows plus rows that are numerically extreme, and a v_u."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    v_scale = 10.0 ** rng.uniform(-4, 2)
    v_u = rng.standard_normal(n) * v_scale
    m = int(rng.integers(1, 5))
    A = rng.standard_normal((m, n)) * 10.0 ** rng.uniform(-2, 2, (m, 1))
    kind = draw(st.sampled_from(["zero", "nonpositive", "mixed"]))
    norms = np.linalg.norm(A, axis=1)
    if kind == "zero":
        b = np.zeros(m)
    elif kind == "nonpositive":
        b = -rng.exponential(0.3 * v_scale, m) * norms
    else:
        b = rng.normal(-0.2 * v_scale, 0.3 * v_scale, m) * norms
    extra_A, extra_b = [], []
    poisons = draw(
        st.lists(
            st.sampled_from(
                ["tiny-far", "tiny-zero", "huge-negative", "duplicate"]
                + (["near-parallel"] if near_parallel else [])
            ),
            min_size=1,
            max_size=4,
        )
    )
    for poison in poisons:
        a = rng.standard_normal(n)
        a /= np.linalg.norm(a)
        if poison == "tiny-far":  # |a| ~ 1e-9, b/|a| ~ -1e3..-1e12 |v_u|
            size = 10.0 ** rng.uniform(-11, -6)
            extra_A.append(a * size)
            extra_b.append(-(10.0 ** rng.uniform(3, 12)) * v_scale * size)
        elif poison == "tiny-zero":  # a tiny normal with b = 0 is a real row
            extra_A.append(a * 10.0 ** rng.uniform(-11, -6))
            extra_b.append(0.0)
        elif poison == "huge-negative":
            extra_A.append(a)
            extra_b.append(-(10.0 ** rng.uniform(2, 9)) * v_scale)
        elif poison == "duplicate":
            i = int(rng.integers(0, m))
            k = float(rng.choice([1.0, 3.0, 1e-6, 1e6]))
            extra_A.append(A[i] * k)
            extra_b.append(b[i] * k)
        else:  # near-parallel to an existing row, same or nearby offset
            i = int(rng.integers(0, m))
            eps = 10.0 ** rng.uniform(-12, -5)
            extra_A.append(A[i] + eps * norms[i] * rng.standard_normal(n))
            extra_b.append(b[i] + eps * v_scale * norms[i] * rng.standard_normal())
    A = np.vstack([A, np.array(extra_A)])
    b = np.concatenate([b, np.array(extra_b)])
    order = rng.permutation(len(b))
    return A[order], b[order], v_u


def answers(A, b, v_u):  # type: ignore[no-untyped-def]
    """(route, velocity or the qpslide error) for every route."""
    problem = qpslide.HalfSpaces(A, b)
    routes = {
        "slide (lists)": lambda: qpslide.slide(v_u.tolist(), A.tolist(), b.tolist()),
        "solve (array path)": lambda: (
            qpslide.solve(
                problem,
                tuple(np.float64(x) for x in v_u),  # not floats: numpy path
            ).velocity
        ),
        "batch": lambda: qpslide.slide_batch(v_u[None, :], A, b)[0],
    }
    for solver in QP_SOLVERS:
        for fallback in (True, False):
            routes[f"qp {solver} fallback={fallback}"] = lambda s=solver, f=fallback: (
                qpslide.solve(problem, v_u, method="qp", solver=s, fallback=f).velocity
            )
    out = []
    for name, route in routes.items():
        try:
            out.append((name, route()))
        except (qpslide.SolverFailedError, qpslide.InfeasibleLimitationsError) as e:
            out.append((name, e))
        except qpslide.InvalidInputError as e:  # batch: infeasible problems
            out.append((name, e))
    return out


GATE = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)


@GATE
@given(poisoned())
def test_no_route_violates_any_row_beyond_the_contract(p):
    A, b, v_u = p
    s = velocity_scale(A, b, v_u)
    for route, v in answers(A, b, v_u):
        if isinstance(v, Exception):
            continue  # a clear error is allowed; a violating velocity is not
        assert np.all(np.isfinite(v)), route
        assert worst_violation(A, b, v) <= FEAS_RTOL * s, route


@GATE
@given(poisoned(near_parallel=False))
def test_the_exact_routes_give_the_reference_projection(p):
    A, b, v_u = p
    s = velocity_scale(A, b, v_u)
    expected = reference_projection(A, b, v_u)
    for route, v in answers(A, b, v_u):
        if route.startswith("qp") and route.endswith("False"):
            continue  # a backend alone may fail (then it raises): see above
        if expected is None:
            assert isinstance(v, Exception), route
            continue
        assert not isinstance(v, Exception), (route, v)
        assert np.linalg.norm(v - expected) <= 1e-6 * s, route


# The reproducers of the review (each answered [0, 0, 0] or v_u with a row
# violated by 2-19 % of |v_u| before the gate measured each row on its own).
REPRODUCERS = [
    ([-0.05, 0, 0], [[1, 0, 0], [0, 0, 1e-8]], [0, -1], [0, 0, 0]),
    ([-0.004, 0, 0], [[1, 0, 0], [0, 0, 1]], [0, -5e6], [0, 0, 0]),
]


@pytest.mark.parametrize("v_u, A, b, expected", REPRODUCERS)
def test_a_far_row_does_not_loosen_a_near_one(v_u, A, b, expected):
    for route, v in answers(np.array(A, float), np.array(b, float), np.array(v_u)):
        if isinstance(v, Exception):
            assert route.startswith("qp") and route.endswith("False"), (route, v)
            continue
        atol = 1e-9 * np.linalg.norm(v_u)  # the iterative backends: ~1e-12 here
        np.testing.assert_allclose(v, expected, atol=atol, err_msg=route)


def test_three_rows_one_of_them_tiny_and_far():
    A = np.array([[1, 1, 1], [-1, 1, 0.5], [1e-8] * 3])
    b = np.array([0, 0, -1.0])
    v_u = np.array([0.1, 0.1, -0.1])
    expected = reference_projection(A, b, v_u)
    for route, v in answers(A, b, v_u):
        if isinstance(v, Exception):
            assert route.startswith("qp") and route.endswith("False"), (route, v)
            continue
        assert worst_violation(A, b, v) <= FEAS_RTOL * 0.1 * np.sqrt(3), route
        np.testing.assert_allclose(v, expected, atol=1e-9, err_msg=route)


def test_a_row_set_aside_that_binds_after_all_is_solved_with_the_rest():
    """Positive offsets: two nearly opposite rows push the answer far out (y ~
    10 for |v_u| = 0.01), where a row with a very negative offset (set aside at
    first) binds."""
    A = np.array([[1.0, 0, 0], [-1.0, 1e-3, 0], [0, -1.0, 1.0]])
    b = np.array([0.01, 0.0, -5.0])  # row 2: b / |a| = -3.5 < -2 s, s = 0.01
    v_u = np.array([0.0, 0.0, 0.01])
    expected = reference_projection(A, b, v_u)
    assert expected is not None and abs((A @ expected - b)[2]) < 1e-9  # it binds
    for v_user in (v_u, tuple(np.float64(x) for x in v_u)):  # both paths
        result = qpslide.solve(qpslide.HalfSpaces(A, b), v_user)
        np.testing.assert_allclose(result.velocity, expected, atol=1e-9)
        assert 2 in result.active


# row 0 is set aside (unit offset -100 < -2 s with s = 1); rows 1 and 2
# (x >= 1 and -x >= 1) contradict each other.
CONFLICT = qpslide.HalfSpaces(
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
    [-100.0, 1.0, 1.0],
    labels=["far floor", "a", "b"],
)


def test_infeasible_error_rows_index_the_problem_not_the_subset():
    """The set-aside path maps the subset's rows back to the caller's problem."""
    with pytest.raises(qpslide.InfeasibleLimitationsError) as err:
        qpslide.solve(CONFLICT, [0.0, 0.0, 0.1])
    e = err.value
    assert e.labels == ("a", "b")
    # the indices must name the same rows as the labels
    assert [CONFLICT.labels[i] for i in e.rows] == list(e.labels)


@pytest.mark.parametrize("solver", ["daqp", "osqp", "proxqp", "quadprog"])
def test_certificate_multipliers_have_one_entry_per_row(solver):
    problem = qpslide.HalfSpaces(
        [[0.0, 0.0, 1e-8], [1.0, 0.0, 0.0]], [-1.0, 0.0], labels=["far", "wall"]
    )
    result = qpslide.solve(problem, [-0.05, 0.0, 0.0], method="qp", solver=solver)
    np.testing.assert_allclose(result.velocity, [0.0, 0.0, 0.0], atol=1e-9)
    assert result.active_labels == ("wall",)
    multipliers = result.certificate.multipliers
    assert multipliers.shape == (problem.m,)
    assert multipliers[1] > 0 and multipliers[0] == 0  # the wall's, not the far row's
