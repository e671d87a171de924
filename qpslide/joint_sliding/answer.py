r"""A joint velocity certified, gated and made a result.

:func:`_certify` checks ``q`` against the rows (relaxed by the relaxation);
:func:`_finish` is the safety gate, every row met to ``FEAS_RTOL * s`` in its own
units [rad/s] (:mod:`qpslide.joint_sliding`), then the result.
"""

from __future__ import annotations

import numpy as np

from qpslide.errors import SolverFailedError
from qpslide.joint_problem import JointProblem
from qpslide.joint_result import JointResult
from qpslide.joint_sliding.tolerances import KKT_RTOL
from qpslide.methods import joint_certificate
from qpslide.sliding import ACTIVE_RTOL, FEAS_RTOL, MAX_ANSWER


def _offsets(problem: JointProblem, relaxation: np.ndarray) -> np.ndarray:
    """The unit offsets the answer must meet: the rows', lowered by ``relaxation``."""
    rows = problem.rows
    if not relaxation.any():
        return rows.unit_offsets
    return rows.unit_offsets - relaxation / rows.norms


def _certify(  # type: ignore[no-untyped-def]
    problem, q, relaxation, scale, error
) -> joint_certificate.JointCertificate:
    """The certificate of ``q`` against the rows (relaxed by ``relaxation``)."""
    rows = problem.rows
    V, r = problem.decomposition()[2], problem.rank
    if not np.linalg.norm(q) <= MAX_ANSWER * scale:
        m = rows.m
        return joint_certificate.JointCertificate(
            np.inf,
            np.inf,
            np.inf,
            np.zeros(m),
            np.zeros(m),
            error,
            False,
            f"is longer than {MAX_ANSWER:.0e} times the velocity scale: nearly "
            "opposite rows with positive offsets ask for it, and its rows cannot "
            "be checked to the tolerance contract; lower the positive offsets",
        )
    h = _offsets(problem, relaxation)
    return joint_certificate.certify(
        problem.jacobian,
        problem.weights,
        problem.v_user,
        problem.qdot_target,
        V[:, r:],
        rows.unit_normals,
        h,
        q,
        scale=scale,
        feas_tol=FEAS_RTOL * scale,
        active_tol=ACTIVE_RTOL * scale,
        kkt_rtol=KKT_RTOL,
        error=error,
    )


def _finish(  # type: ignore[no-untyped-def]
    problem, q, scale, relaxation, method, solver, why, cert=None, slack=None
) -> JointResult:
    """The gate on ``q`` (every row, own units), then the result.

    ``slack``: ``q``'s slacks on the unit rows (relaxed by ``relaxation``),
    when the caller has computed them (``None``: computed here).
    """
    rows = problem.rows
    if slack is None:
        slack = rows.unit_normals @ q - _offsets(problem, relaxation)
    if slack.size and not slack.min() >= -FEAS_RTOL * scale:  # (NaN too)
        route = solver if method == "qp" and not why else "active_set"
        raise SolverFailedError(
            str(route), f"answer violates a row by {-slack.min():.3g}"
        )
    active = tuple(np.flatnonzero(slack <= ACTIVE_RTOL * scale).tolist())
    return JointResult(
        qdot=q,
        velocity=problem.jacobian @ q,
        v_user=problem.v_user.copy(),
        active=active,
        active_labels=tuple(rows.labels[i] for i in active),
        method=method,
        solver=solver,
        certificate=cert,
        relaxation=relaxation,
        fallback=bool(why),
        fallback_reason=why,
        scale=scale,
    )
