"""One method's answer to a checked 3-D problem.

The paper's rule, the enumeration, or a QP backend whose answer is certified
(:mod:`qpslide.methods.certificate`), the enumeration when it fails.
"""

from __future__ import annotations

import numpy as np

from qpslide.errors import SolverFailedError
from qpslide.halfspaces import HalfSpaces
from qpslide.methods import certificate, enumeration, least_violation, paper, qp
from qpslide.sliding.contract import (
    ACCURACY_RTOL,
    ACTIVE_RTOL,
    CONFLICT_RTOL,
    FEAS_RTOL,
)


def answer(problem, b, v_u, method, solver, fallback, scale):  # type: ignore[no-untyped-def]
    """``(velocity, certificate, fallback_reason)``, or ``None`` when infeasible."""
    tol = FEAS_RTOL * scale
    if method == "paper":
        return paper.paper_rule(problem.unit_normals, v_u, tol), None, ""
    if method == "enumeration":
        v = _enumerate(problem, b, v_u, tol)
        return None if v is None else (v, None, "")
    return _qp_answer(problem, b, v_u, solver, fallback, scale)


def _enumerate(problem: HalfSpaces, b: np.ndarray, v_u: np.ndarray, tol: float):  # type: ignore[no-untyped-def]
    project = enumeration.project3 if problem.n == 3 else enumeration.project2
    offsets = b.tolist()
    v = project(
        problem.unit_normals.tolist(), offsets, v_u.tolist(), tol, not any(offsets)
    )
    return None if v is None else np.array(v)


def _qp_answer(problem, b, v_u, solver, fallback, scale):  # type: ignore[no-untyped-def]
    A = problem.unit_normals
    backend = qp.get_backend(solver)
    writable = np.array(A)  # some backends refuse read-only buffers
    try:
        raw = backend(writable, b / scale, v_u / scale) * scale
    except qp.BackendError as err:
        reason, cert = str(err), None
    else:
        cert = certificate.certify(
            A,
            b,
            v_u,
            raw,
            feas_tol=FEAS_RTOL * scale,
            active_tol=ACTIVE_RTOL * scale,
            accuracy=ACCURACY_RTOL * scale,
        )
        if cert.accepted:
            return raw, cert, ""
        reason = f"answer {cert.reason}"
    if fallback and problem.n in (2, 3):
        v = _enumerate(problem, b, v_u, FEAS_RTOL * scale)
        return None if v is None else (v, cert, reason)
    if (b > 0).any():  # only then can the rows be inconsistent
        relaxed = least_violation.relaxed_offsets(A, b / scale, v_u / scale) * scale
        if (b - relaxed > CONFLICT_RTOL * scale).any():
            return None
    raise SolverFailedError(solver, reason, fallback=fallback, n=problem.n)
