"""The harness: on 10,000 random and adversarial problems, every installed QP
backend gives the enumeration's sliding velocity, and both agree on infeasibility.

Backends run with ``fallback=False``: an answer the certificate rejects raises and
is counted as a failure here, so a backend cannot hide behind the exact route.
Agreement is measured relative to the problem's scale
``s = max(||v_u||, max |b_i| / ||a_i||)`` because the instances span six decades.
"""

from __future__ import annotations

import numpy as np
import pytest
from instances import KNOWN_FAILURES, random_instance
from reference import reference_projection

import qpslide

N_INSTANCES = 10_000
NATIVE = [
    s
    for s in ("daqp", "osqp", "proxqp", "quadprog")
    if s in qpslide.installed_solvers()
]
VIA_QPSOLVERS = [f"qpsolvers:{s}" for s in NATIVE]
# Documented failure modes (instances.KNOWN_FAILURES): quadprog refuses
# degenerate cones whose answer is the origin. Such failures are caught, never
# returned, and allowed up to 1 %; any other failure fails the harness.


def _exact(problem, v_u):
    try:
        return qpslide.solve(problem, v_u).velocity
    except qpslide.InfeasibleLimitationsError:
        return None


def _qp(problem, v_u, solver):
    try:
        return qpslide.solve(
            problem, v_u, method="qp", solver=solver, fallback=False
        ).velocity
    except qpslide.InfeasibleLimitationsError:
        return None


@pytest.fixture(scope="module")
def instances():
    rng = np.random.default_rng(20261213)
    return [random_instance(rng) for _ in range(N_INSTANCES)]


def test_the_instances_cover_what_they_claim(instances):
    assert len(instances) >= 10_000
    dims = {A.shape[1] for A, _, _ in instances}
    assert dims == {2, 3}
    assert max(A.shape[0] for A, _, _ in instances) == 30
    assert any((b > 0).any() for _, b, _ in instances)


#: daqp (the default backend) in every run; the other sweeps are the slow group
#: (``-m slow``, run by .ci/run after the default run).
SWEPT = [s if s == "daqp" else pytest.param(s, marks=pytest.mark.slow) for s in NATIVE]


@pytest.mark.parametrize("solver", SWEPT)
def test_native_backend_agrees_with_the_enumeration_everywhere(instances, solver):
    disagreements, failures, infeasible = [], [], 0
    for k, (A, b, v_u) in enumerate(instances):
        problem = qpslide.HalfSpaces(A, b)
        exact = _exact(problem, v_u)
        infeasible += exact is None
        try:
            answer = _qp(problem, v_u, solver)
        except qpslide.SolverFailedError as err:
            failures.append((k, err.reason))
            continue
        if (answer is None) != (exact is None):
            disagreements.append((k, "infeasibility"))
        elif answer is not None:
            scale = max(np.linalg.norm(v_u), problem.demand())
            if np.linalg.norm(answer - exact) > 1e-6 * scale:
                disagreements.append((k, np.linalg.norm(answer - exact) / scale))
    assert disagreements == []
    known = KNOWN_FAILURES.get(solver)
    unexpected = [f for f in failures if known is None or known not in f[1]]
    assert unexpected == []
    assert len(failures) <= N_INSTANCES // 100
    assert 0 < infeasible < N_INSTANCES // 4


@pytest.mark.parametrize("solver", VIA_QPSOLVERS)
def test_qpsolvers_route_agrees_on_a_subset(instances, solver):
    failures = []
    for k, (A, b, v_u) in enumerate(instances[:500]):
        problem = qpslide.HalfSpaces(A, b)
        exact = _exact(problem, v_u)
        try:
            answer = _qp(problem, v_u, solver)
        except qpslide.SolverFailedError as err:
            failures.append((k, err.reason))
            continue
        assert (exact is None) == (answer is None)
        if exact is not None:
            scale = max(np.linalg.norm(v_u), problem.demand())
            assert np.linalg.norm(answer - exact) <= 1e-6 * scale
    known = KNOWN_FAILURES.get(solver)
    assert [f for f in failures if known is None or known not in f[1]] == []
    assert len(failures) <= 5


def test_enumeration_equals_the_kkt_reference_on_small_instances(instances):
    small = [p for p in instances if p[0].shape[0] <= 8][:1500]
    assert len(small) >= 1000
    for A, b, v_u in small:
        exact = _exact(qpslide.HalfSpaces(A, b), v_u)
        expected = reference_projection(A, b, v_u)
        assert (exact is None) == (expected is None)
        if exact is not None:
            scale = max(
                np.linalg.norm(v_u), (b / np.linalg.norm(A, axis=1)).max(initial=0.0)
            )
            assert np.linalg.norm(exact - expected) <= 1e-9 * scale
