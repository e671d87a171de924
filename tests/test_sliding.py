"""The sliding call: the paper's figures, the counterexamples, properties, errors."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from instances import KNOWN_FAILURES
from reference import kkt_residual, reference_projection

import qpslide
from qpslide.methods import qp as qp_backends
from qpslide.methods.sequential import sequential_rule

BACKENDS = qpslide.installed_solvers()
SQ2 = np.sqrt(2.0)

# Fig. 3 / Fig. 4: two planes meeting along the z axis at 45 degrees, the user's
# velocity going toward both.
FIG_A = np.array([[1.0, 0.0, 0.0], [-1.0, 1.0, 0.0]])
FIG_V = np.array([-1.0, -2.0, 0.5])


def test_fig3_sequential_processing_trespasses_the_first_limitation():
    A, b = qpslide.HalfSpaces(FIG_A).unit_normals, np.zeros(2)
    after_first = FIG_V - (A[0] @ FIG_V) * A[0]
    assert A[1] @ after_first < 0  # still going toward the second limitation
    v = sequential_rule(A, b, FIG_V)
    assert A[0] @ v < -0.5  # the second projection goes back into the first


@pytest.mark.parametrize("method", ["enumeration", "qp", "paper"])
def test_fig4_simultaneous_processing_slides_along_the_intersection_line(method):
    v = qpslide.slide(FIG_V, FIG_A, method=method)
    np.testing.assert_allclose(v, [0.0, 0.0, 0.5], atol=1e-9)
    direction = np.cross(FIG_A[0], FIG_A[1])
    assert np.linalg.norm(np.cross(v, direction)) < 1e-9
    result = qpslide.solve(qpslide.HalfSpaces(FIG_A), FIG_V, method=method)
    assert result.active == (0, 1) and result.modified


def test_paper_rule_sums_to_more_than_the_user_asked():
    A, v_u = [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], [-1.0, 0.5, 1.0]
    np.testing.assert_allclose(qpslide.slide(v_u, A, method="paper"), [0, 0.5, 2.0])
    for backend in BACKENDS:
        np.testing.assert_allclose(
            qpslide.slide(v_u, A, method="qp", solver=backend), [0, 0.5, 1.0], atol=1e-7
        )
    np.testing.assert_allclose(qpslide.slide(v_u, A), [0, 0.5, 1.0], atol=1e-15)


def test_line_candidates_need_only_one_violated_row():
    A, v_u = [[0.0, 0.0, 1.0], [1.0, 0.0, -1.0]], [-0.5, 1.0, -1.0]
    np.testing.assert_allclose(qpslide.slide(v_u, A), [0.0, 1.0, 0.0], atol=1e-15)
    # the paper's rule (active rows only) stops the robot instead
    np.testing.assert_allclose(qpslide.slide(v_u, A, method="paper"), 0.0)


def test_a_cone_holding_only_the_origin_stops():
    A = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    for method in ("enumeration", "qp"):
        np.testing.assert_array_equal(
            np.abs(qpslide.slide([0.3, -0.2, 0.9], A, method=method)) < 1e-9, True
        )


def test_empty_set_of_rows_returns_the_user_velocity():
    r = qpslide.solve(qpslide.HalfSpaces.empty(3), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(r.velocity, [1.0, 2.0, 3.0])
    assert not r.modified and r.active == ()


def test_planar_case():
    np.testing.assert_allclose(qpslide.slide([-1.0, 1.0], [[1.0, 0.0]]), [0.0, 1.0])
    np.testing.assert_allclose(qpslide.slide([-1.0, -1.0], [[1, 0], [0, 1]]), [0, 0])
    v = qpslide.slide([-1.0, 0.0], [[1, 0], [0, 1]], [0.5, -1.0])
    np.testing.assert_allclose(v, [0.5, 0.0])


def test_qp_route_works_in_joint_space_dimensions():
    rng = np.random.default_rng(7)
    A, v_u = rng.standard_normal((8, 6)), rng.standard_normal(6)
    expected = reference_projection(A, np.zeros(8), v_u)
    for backend in BACKENDS:
        v = qpslide.slide(v_u, A, method="qp", solver=backend)
        np.testing.assert_allclose(v, expected, atol=1e-7)


# --- properties --------------------------------------------------------------

small_ints = st.integers(-3, 3)


@st.composite
def problems(draw, n=None, offsets="zero"):
    n = draw(st.sampled_from([2, 3])) if n is None else n
    m = draw(st.integers(1, 8))
    rows = []
    for _ in range(m):
        if rows and draw(st.booleans()):  # duplicate, parallel or opposite
            rows.append(
                rows[draw(st.integers(0, len(rows) - 1))]
                * draw(st.sampled_from([1.0, 2.0, -1.0, -0.5]))
            )
        else:
            row = np.array(draw(st.lists(small_ints, min_size=n, max_size=n)), float)
            if not row.any():
                row[0] = 1.0
            rows.append(row)
    scale = 10.0 ** draw(st.integers(-3, 3))
    A = np.array(rows) * scale
    v_u = np.array(draw(st.lists(st.integers(-5, 5), min_size=n, max_size=n)), float)
    v_u *= 10.0 ** draw(st.integers(-3, 3))
    if offsets == "any":
        offsets = draw(st.sampled_from(["zero", "nonpositive"]))
    if offsets == "zero":
        b = np.zeros(m)
    else:
        b = -np.array(draw(st.lists(st.integers(0, 4), min_size=m, max_size=m)), float)
        b *= np.linalg.norm(A, axis=1) * 10.0 ** draw(st.integers(-3, 3))
    return A, b, v_u


@settings(max_examples=300, deadline=None)
@given(problems(offsets="any"))
def test_enumeration_equals_the_independent_reference(p):
    A, b, v_u = p
    v = qpslide.slide(v_u, A, b)
    expected = reference_projection(A, b, v_u)
    s = max(
        np.linalg.norm(v_u), (b / np.linalg.norm(A, axis=1)).max(initial=0.0), 1e-300
    )
    assert np.linalg.norm(v - expected) <= 1e-9 * s
    assert kkt_residual(A, b, v_u, v) <= 1e-9


#: The backends certified exact (qpslide.methods.qp.CERTIFIED) among those
#: installed; the others (clarabel, piqp: interior-point) are checked answer by
#: answer, each rejected answer replaced by the exact fallback.
CERTIFIED = [b for b in BACKENDS if b in qp_backends.CERTIFIED]
UNCERTIFIED = [b for b in BACKENDS if b not in qp_backends.CERTIFIED]


def test_the_certified_backends_are_the_native_ones():
    assert set(qp_backends.CERTIFIED) == set(qp_backends.NATIVE)
    assert {"daqp", "osqp", "proxqp"} <= set(CERTIFIED)  # the required dependencies


@settings(max_examples=150, deadline=None)
@given(problems(), st.sampled_from(CERTIFIED))
def test_every_certified_backend_agrees_with_the_enumeration(p, backend):
    A, b, v_u = p
    exact = qpslide.slide(v_u, A, b)
    problem = qpslide.HalfSpaces(A, b)
    try:
        result = qpslide.solve(
            problem, v_u, method="qp", solver=backend, fallback=False
        )
    except qpslide.SolverFailedError as err:  # only a known failure, and then
        assert KNOWN_FAILURES.get(backend, "(none)") in str(err)
        result = qpslide.solve(problem, v_u, method="qp", solver=backend)
        assert result.fallback  # the fallback answers exactly
        np.testing.assert_array_equal(result.velocity, exact)
        return
    assert np.linalg.norm(result.velocity - exact) <= 1e-6 * max(
        np.linalg.norm(v_u), 1e-300
    )
    if result.certificate is not None:  # None: nothing to solve (m = 0 or v_u = 0)
        assert result.certificate.accepted


@pytest.mark.skipif(not UNCERTIFIED, reason="no uncertified backend installed")
@settings(max_examples=150, deadline=None)
@given(problems(), st.sampled_from(UNCERTIFIED or ["(none)"]))
def test_an_uncertified_backend_is_exact_or_replaced_by_the_fallback(p, backend):
    A, b, v_u = p
    exact = qpslide.slide(v_u, A, b)
    problem = qpslide.HalfSpaces(A, b)
    result = qpslide.solve(problem, v_u, method="qp", solver=backend)
    if result.fallback:  # rejected: the exact enumeration answered
        np.testing.assert_array_equal(result.velocity, exact)
        with pytest.raises(qpslide.SolverFailedError, match=backend):
            qpslide.solve(problem, v_u, method="qp", solver=backend, fallback=False)
        return
    assert np.linalg.norm(result.velocity - exact) <= 1e-6 * max(
        np.linalg.norm(v_u), 1e-300
    )
    if result.certificate is not None:
        assert result.certificate.accepted


@pytest.mark.skipif(not UNCERTIFIED, reason="no uncertified backend installed")
@pytest.mark.parametrize("backend", UNCERTIFIED or ["(none)"])
def test_a_weakly_active_row_is_answered_within_the_certificate(backend):
    # v_u lies on the row's plane with a zero multiplier: an interior-point
    # iterate only approaches it as the square root of the duality gap (clarabel
    # and piqp at their defaults: 5e-5 and 2e-6 away, rejected).
    problem = qpslide.HalfSpaces([[1.0, 0.0]], [0.0])
    result = qpslide.solve(problem, [0.0, 1.0], method="qp", solver=backend)
    if result.fallback:
        np.testing.assert_array_equal(result.velocity, [0.0, 1.0])
        assert result.fallback_reason  # why the answer was rejected
    else:
        assert result.certificate.accepted
        assert np.linalg.norm(result.velocity - [0.0, 1.0]) <= 1e-7


@settings(max_examples=200, deadline=None)
@given(problems())
def test_properties_of_the_answer(p):
    A, _b, v_u = p
    v = qpslide.slide(v_u, A)
    s = max(np.linalg.norm(v_u), 1e-300)
    unit = A / np.linalg.norm(A, axis=1)[:, None]
    assert (unit @ v).min() >= -1e-9 * s  # feasible
    assert np.linalg.norm(v) <= np.linalg.norm(v_u) * (1 + 1e-12)  # never faster
    np.testing.assert_allclose(qpslide.slide(v, A), v, atol=1e-12 * s)  # idempotent
    perm = np.random.default_rng(0).permutation(len(A))
    np.testing.assert_allclose(qpslide.slide(v_u, A[perm]), v, atol=1e-9 * s)
    weights = 10.0 ** np.random.default_rng(1).uniform(-3, 3, len(A))
    np.testing.assert_allclose(
        qpslide.slide(v_u, A * weights[:, None]), v, atol=1e-9 * s
    )


@settings(max_examples=100, deadline=None)
@given(problems())
def test_a_feasible_velocity_is_returned_unchanged(p):
    A, _, v_u = p
    v = qpslide.slide(v_u, A)  # feasible by construction (to rounding)
    r = qpslide.solve(qpslide.HalfSpaces(A), v)
    assert np.linalg.norm(r.velocity - v) <= 1e-12 * np.linalg.norm(v_u)
    inside = v_u if (A @ v_u).min() > 0 else v + 0.0 * v_u
    if (A @ inside).min() > 0:  # strictly inside: returned bit for bit
        r = qpslide.solve(qpslide.HalfSpaces(A), inside)
        assert not r.modified
        np.testing.assert_array_equal(r.velocity, inside)


# --- infeasible sets -------------------------------------------------------------


def test_infeasible_rows_are_named():
    problem = qpslide.HalfSpaces(
        [[1.0, 0, 0], [-1.0, 0, 0], [0, 0, 1.0]],
        [1.0, 1.0, 0.0],
        ["push+x", "push-x", "floor"],
    )
    for method in ("enumeration", "qp"):
        with pytest.raises(qpslide.InfeasibleLimitationsError) as info:
            qpslide.solve(problem, [0.0, 0.0, -1.0], method=method)
        assert set(info.value.labels) == {"push+x", "push-x"}
        np.testing.assert_allclose(sum(info.value.violation), 2.0, atol=1e-6)


def test_least_violation_relaxes_only_the_conflicting_rows():
    problem = qpslide.HalfSpaces(
        [[1.0, 0, 0], [-1.0, 0, 0], [0, 0, 1.0]], [1.0, 1.0, 0.0]
    )
    r = qpslide.solve(problem, [0.0, 0.5, -1.0], on_infeasible="least_violation")
    np.testing.assert_allclose(r.velocity, [0.0, 0.5, 0.0], atol=1e-6)
    np.testing.assert_allclose(r.relaxation, [1.0, 1.0, 0.0], atol=1e-6)


def test_qp_route_reports_infeasible_in_joint_space():
    A = np.zeros((2, 5))
    A[0, 0], A[1, 0] = 1.0, -1.0
    with pytest.raises(qpslide.InfeasibleLimitationsError):
        qpslide.solve(qpslide.HalfSpaces(A, [1.0, 1.0]), np.zeros(5), method="qp")


# --- a wrong backend answer never leaves ------------------------------------------


@pytest.fixture
def lying_backend(monkeypatch):
    """daqp replaced by a backend that says 'solved' with a wrong answer."""
    monkeypatch.setitem(
        qp_backends._backends, "daqp", lambda A, b, v_u: v_u * 0.5 + 1.0
    )


def test_rejected_answer_falls_back_to_the_exact_route(lying_backend):
    r = qpslide.solve(qpslide.HalfSpaces(FIG_A), FIG_V, method="qp", solver="daqp")
    assert r.fallback and "answer" in r.fallback_reason
    np.testing.assert_allclose(r.velocity, [0.0, 0.0, 0.5], atol=1e-12)


def test_solver_failure_advises_fallback_only_when_it_was_off(lying_backend):
    with pytest.raises(qpslide.SolverFailedError, match=r"or fallback=True") as off:
        qpslide.solve(
            qpslide.HalfSpaces(FIG_A), FIG_V, method="qp", solver="daqp", fallback=False
        )
    assert off.value.fallback is False and off.value.n == 3
    for fallback in (True, False):  # n = 4: the exact fallback cannot help
        with pytest.raises(qpslide.SolverFailedError) as on:
            qpslide.solve(
                qpslide.HalfSpaces(np.eye(4)),
                -np.ones(4),
                method="qp",
                solver="daqp",
                fallback=fallback,
            )
        message = str(on.value)
        assert "or fallback=True" not in message and "another solver" in message
        assert ("fallback=True was set" in message) == fallback
        assert on.value.fallback is fallback and on.value.n == 4
    # the constructor's old signature still works, without advising a fallback
    error = qpslide.SolverFailedError("daqp", "exit flag -1")
    assert "fallback" not in str(error) and error.fallback is None


def test_rejected_answer_raises_without_fallback(lying_backend):
    with pytest.raises(qpslide.SolverFailedError):
        qpslide.solve(
            qpslide.HalfSpaces(FIG_A), FIG_V, method="qp", solver="daqp", fallback=False
        )
    with pytest.raises(qpslide.SolverFailedError):  # n = 4: no exact route
        qpslide.solve(
            qpslide.HalfSpaces(np.eye(4)), -np.ones(4), method="qp", solver="daqp"
        )


def test_osqp_at_its_defaults_would_be_rejected():
    """OSQP at its defaults says solved with answers off by up to 1.8; caught."""
    import osqp
    from scipy import sparse

    from qpslide.methods.certificate import certify

    rng = np.random.default_rng(3)
    rejected = 0
    for _ in range(200):
        A = rng.standard_normal((6, 3))
        A /= np.linalg.norm(A, axis=1)[:, None]
        v_u = rng.standard_normal(3)
        solver = osqp.OSQP()
        solver.setup(
            sparse.csc_matrix(np.eye(3)),
            -v_u,
            sparse.csc_matrix(A),
            np.zeros(6),
            np.full(6, np.inf),
            verbose=False,
        )
        x = solver.solve(raise_error=False).x
        cert = certify(
            A, np.zeros(6), v_u, x, feas_tol=1e-9, active_tol=1e-7, accuracy=1e-7
        )
        exact = qpslide.slide(v_u, A)
        if np.linalg.norm(x - exact) > 1e-6:
            assert not cert.accepted
            rejected += 1
    assert rejected > 0


# --- errors ----------------------------------------------------------------------


@pytest.mark.filterwarnings("error")  # an error, not numpy's warning first
@pytest.mark.parametrize(
    ("v_user", "normals", "offsets", "argument"),
    [
        ([np.nan, 0, 0], [[1, 0, 0]], None, "v_user"),
        ([np.inf, 0, 0], [[1, 0, 0]], None, "v_user"),
        ([0, 0, 0], [[np.nan, 0, 0]], None, "normals"),
        ([0, 0, 0], [[1, 0, 0]], [np.inf], "offsets"),
        ([0, 0], [[1, 0, 0]], None, "v_user"),
        ([0, 0, 0], [1, 0, 0], None, "normals"),
        ([0, 0, 0], [[1, 0, 0]], [0, 0], "offsets"),
        ([0, 0, 0], [[0, 0, 0]], None, "normals"),
        ([0, 0, 0], [["a", 0, 0]], None, "normals"),
        ([[0, 0, 0]], [[1, 0, 0]], None, "v_user"),
        ([-1e155, 0, 0], [[1, 0, 0]], None, "v_user"),  # |v|^2 overflows
        ([-1e150, 0, 0], [[1, 0, 0]], None, "v_user"),  # the solvers' squares would
        ([-1.0, 0, 0], [[1, 0, 0]], [1e151], "offsets"),
        ([-1.0, 0, 0], [[1e-12, 0, 0]], [1e300], "offsets"),  # b / |a| overflows
    ],
)
def test_bad_input_is_a_clear_error(v_user, normals, offsets, argument):
    with pytest.raises(qpslide.InvalidInputError) as info:
        qpslide.slide(v_user, normals, offsets)
    assert info.value.argument == argument


@pytest.mark.parametrize("method", ["enumeration", "qp"])
def test_a_huge_normal_is_normalised_not_lost(method):
    # |a|^2 overflows for a = 1e200 e_x: the row must still bind (it used to
    # get a zero unit normal and let v_x < 0 through)
    problem = qpslide.HalfSpaces([[1e200, 0.0, 0.0], [0.0, 1e-3, 0.0]])
    np.testing.assert_allclose(problem.norms, [1e200, 1e-3], rtol=1e-15)
    np.testing.assert_allclose(problem.unit_normals[0], [1.0, 0.0, 0.0])
    r = qpslide.solve(problem, [-1.0, -1.0, 0.5], method=method)
    np.testing.assert_allclose(r.velocity, [0.0, 0.0, 0.5], atol=1e-9)
    assert r.active == (0, 1)


def test_a_norm_beyond_the_floats_is_refused():
    with pytest.raises(qpslide.InvalidInputError, match="overflows") as info:
        qpslide.HalfSpaces([[1.5e308, 1.5e308, 0.0]], labels=["wall"])
    assert info.value.argument == "normals" and "'wall'" in str(info.value)


@pytest.mark.parametrize("method", ["enumeration", "qp", "paper"])
@pytest.mark.parametrize("size", [1e-139, 1e-141, 1e-163, 1e-300, 5e-324])
def test_tiny_velocities_are_projected_too(method, size):
    # |v|^2 underflows below ~1e-154: the scale read 0 and v left unprojected
    v = np.array([-size, size, 0.0])
    r = qpslide.solve(qpslide.HalfSpaces([[1.0, 0.0, 0.0]]), v, method=method)
    np.testing.assert_array_equal(r.velocity, [0.0, size, 0.0])
    assert r.active == (0,) and r.modified
    np.testing.assert_array_equal(r.v_user, v)
    if method == "enumeration":  # offsets scaled the same way
        r = qpslide.solve(
            qpslide.HalfSpaces([[1.0, 0, 0], [0, -1.0, 0]], [1e-170, 0.0]), v
        )
        np.testing.assert_array_equal(r.velocity, [1e-170, 0.0, 0.0])


def test_tiny_problems_are_the_scaled_down_unit_ones():
    # below ~1e-154 the squared distances of the candidates underflow: unless
    # solved scaled up, their order is lost and the answer is not the projection
    rng = np.random.default_rng(31)
    tiny = 2.0**-560  # ~1e-169, a power of two: scaling is exact
    for _ in range(200):
        A = rng.normal(size=(4, 3))
        b = rng.normal(size=4) * (rng.uniform() < 0.5)
        v = rng.normal(size=3)
        try:
            unit = qpslide.solve(qpslide.HalfSpaces(A, b), v).velocity
        except qpslide.InfeasibleLimitationsError:
            continue
        small = qpslide.solve(qpslide.HalfSpaces(A, b * tiny), v * tiny).velocity
        np.testing.assert_array_equal(small, unit * tiny)


def test_the_largest_scale_with_the_most_parallel_rows_is_answered():
    # the crossing of nearly parallel lines lies ~scale / PARALLEL away and the
    # solvers square that distance (R^2 raised OverflowError on "**" at 1e145)
    from qpslide.methods.enumeration import PARALLEL
    from qpslide.sliding import MAX_SCALE

    s = 0.99 * MAX_SCALE
    A, b, v = [[1, 0], [1, 1.01 * PARALLEL]], [s, -s], [-s, 0.0]
    for method in ("enumeration", "qp"):
        np.testing.assert_allclose(
            qpslide.slide(v, A, b, method=method), [s, 0.0], rtol=1e-12
        )


@pytest.mark.parametrize("method", ["enumeration", "qp"])
def test_least_violation_answers_rows_that_conflict_by_a_hair(method):
    # relaxations below CONFLICT_RTOL used to raise InfeasibleLimitationsError
    # even with on_infeasible="least_violation"
    problem = qpslide.HalfSpaces([[1, 0], [-1, 0]], [5e-9, 5e-9])
    r = qpslide.solve(problem, [0, 1], method=method, on_infeasible="least_violation")
    np.testing.assert_allclose(r.velocity, [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(r.relaxation, [5e-9, 5e-9], rtol=1e-6)
    with pytest.raises(qpslide.InfeasibleLimitationsError):
        qpslide.solve(problem, [0, 1], method=method)


def test_the_gate_refuses_a_nan_answer(monkeypatch):
    # whatever a method answers, the last check before returning: NaN slacks
    # compare False to everything, so "slack < -tol" would have let it out
    from qpslide import sliding
    from qpslide.methods import enumeration

    def nan_answer(problem, b, v_u, *args):
        return np.full_like(v_u, np.nan), None, ""

    monkeypatch.setattr(sliding.answers, "answer", nan_answer)
    nan3 = (np.nan,) * 3
    monkeypatch.setattr(enumeration, "project3", lambda *args: nan3)
    for method, solver in (("qp", "daqp"), ("enumeration", None), ("paper", None)):
        with pytest.raises(qpslide.SolverFailedError):
            sliding.solve(
                qpslide.HalfSpaces(np.eye(3)), -np.ones(3), method=method, solver=solver
            )


def test_unknown_method_and_solver():
    with pytest.raises(qpslide.UnknownMethodError):
        qpslide.slide([1, 0, 0], [[1, 0, 0]], method="magic")
    with pytest.raises(qpslide.UnknownSolverError):
        qpslide.slide([1, 0, 0], [[1, 0, 0]], method="qp", solver="no-such-solver")
    with pytest.raises(qpslide.InvalidInputError):
        qpslide.slide([1, 0, 0], [[1, 0, 0]], solver="daqp")  # solver needs method="qp"
    with pytest.raises(qpslide.InvalidInputError):
        qpslide.slide(np.ones(4), np.eye(4))  # enumeration is for R^2 and R^3
    with pytest.raises(qpslide.InvalidInputError):
        qpslide.slide([1, 0, 0], [[1, 0, 0]], [-1.0], method="paper")


def test_missing_solver_names_its_install_command(monkeypatch):
    monkeypatch.setattr(qp_backends, "_backends", {})
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "quadprog" else real(name, *a),
    )
    with pytest.raises(qpslide.SolverNotInstalledError) as info:
        qpslide.slide([1, 0, 0], [[1, 0, 0]], method="qp", solver="quadprog")
    assert 'pip install "qpslide[quadprog]"' in str(info.value)


def test_the_float_fast_path_equals_the_general_path(monkeypatch):
    from instances import random_instance

    from qpslide import sliding

    rng = np.random.default_rng(11)
    cases = [random_instance(rng, m_max=16) for _ in range(400)]

    def run():
        out = []
        for A, b, v_u in cases:
            try:
                r = qpslide.solve(qpslide.HalfSpaces(A, b), v_u)
            except qpslide.InfeasibleLimitationsError:
                out.append(None)
                continue
            out.append((r.velocity, r.active, r.modified))
        return out

    fast = run()
    monkeypatch.setattr(sliding.floats, "FAST_MAX_ROWS", 0)
    # the patch bites:
    assert sliding.floats.slide_floats([1.0, 0.0], [[1.0, 0.0]], None) is None
    general = run()
    assert sum(f is None for f in fast) > 0
    for f, g in zip(fast, general, strict=True):
        assert (f is None) == (g is None)
        if f is not None:
            np.testing.assert_array_equal(f[0], g[0])
            assert f[1:] == g[1:]


# --- no rows -----------------------------------------------------------------


@pytest.mark.parametrize("rows", [[], (), np.zeros(0)])
def test_an_empty_list_of_rows_is_no_rows_of_the_given_dimension(rows):
    problem = qpslide.HalfSpaces(rows, [], n=3)
    assert (problem.m, problem.n) == (0, 3)
    assert problem.normals.shape == (0, 3) and problem.labels == ()
    r = qpslide.solve(problem, [1.0, -2.0, 0.5])
    np.testing.assert_array_equal(r.velocity, [1.0, -2.0, 0.5])
    assert not r.modified and r.active == ()


@pytest.mark.parametrize("n", [None, 0, -1, 2.0, True, "3"])
def test_an_empty_list_of_rows_needs_a_dimension(n):
    with pytest.raises(qpslide.InvalidInputError, match="no rows"):
        qpslide.HalfSpaces([], n=n)


def test_n_is_ignored_when_the_rows_say_the_dimension():
    assert qpslide.HalfSpaces(np.zeros((0, 2)), n=3).n == 2
    assert qpslide.HalfSpaces([[1.0, 0.0]], n=7).n == 2


@pytest.mark.parametrize("v_user", [[1.0, 2.0, 3.0], np.array([0.5, -1.0])])
def test_an_empty_list_of_rows_is_no_rows(v_user):
    np.testing.assert_array_equal(qpslide.slide(v_user, []), v_user)
    np.testing.assert_array_equal(qpslide.slide(v_user, [], []), v_user)
