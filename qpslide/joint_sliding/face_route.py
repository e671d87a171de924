r"""The ``"face"`` method: daqp's face, searched and solved exactly, certified.

The last certified face is tried first; then daqp's (warm, then cold) is made
the lexicographic one by :func:`qpslide.methods.joint_face.search`, and the
answer is certified from the face's own multipliers. Whatever fails returns why,
and the caller answers by the exact route (:mod:`qpslide.joint_sliding`).
"""

from __future__ import annotations

import numpy as np

from qpslide.joint_result import JointResult
from qpslide.joint_sliding.answer import _finish, _offsets
from qpslide.joint_sliding.coordinates import _length
from qpslide.joint_sliding.tolerances import FACE_STEPS_PER_JOINT, HAIR_RTOL, KKT_RTOL
from qpslide.methods import joint_certificate, joint_face
from qpslide.methods.daqp_joint import JointWorkspace
from qpslide.methods.joint_least_violation import independent_rows, least_violation
from qpslide.sliding import FEAS_RTOL, MAX_ANSWER


def _face_route(  # type: ignore[no-untyped-def]
    problem, data, b, unit, scale, workspace, on_infeasible, thicken=()
) -> tuple[JointResult | None, str]:
    """The face daqp proposes, searched and solved exactly, certified from multipliers.

    When daqp finds no answer and some offsets are positive, the rows may be
    inconsistent: with ``on_infeasible="least_violation"``, phase 1 by daqp's
    face too (:mod:`qpslide.methods.joint_least_violation`) relaxes them, and
    the search starts from its point; with ``"raise"`` the exact route
    decides (and names the conflicting rows). With ``thicken`` (the last
    resort, after the exact method too failed), a relaxed set too thin for
    the search is lowered by those multiples of the tolerance in turn and
    searched again.

    Returns:
        ``(result, "")``, or ``(None, why)`` when daqp failed, its face is
        degenerate or the certificate refused the answer (the caller's exact
        route answers then).
    """
    if workspace is None:
        workspace = JointWorkspace()
    if not thicken:
        # the last certified face first (the free tick's is none): when its
        # answer meets every row, the search starts there and daqp is not
        # asked (measured: ~15 us of a UR5 wall-push tick's ~110 us solve)
        kept = workspace.kept_face(problem.rows.labels)
        nothing = np.zeros(problem.m)
        result, _ = _face_answer(
            problem, data, b, unit, scale, (None, kept), nothing, workspace
        )
        if result is not None:
            workspace.warm, workspace.iterations = bool(kept.size), 0
            return result, ""
    start = _face_start(problem, data, b, unit, scale, workspace, on_infeasible)
    if isinstance(start, str):
        return None, start
    b, relaxation, proposal = start
    feas_tol = FEAS_RTOL * scale / unit
    relaxed_rows = relaxation > 0.0
    why = ""
    for thickness in (0.0, *thicken) if relaxed_rows.any() else (0.0,):
        if thickness:
            # a relaxed set so thin that a vertex of it misses another
            # relaxed row by rounding: those rows lowered a little more
            # (what they were lowered by is in result.relaxation)
            thin = relaxed_rows * (thickness * feas_tol)
            b = b - thin
            relaxation = relaxation + thin * unit * problem.rows.norms
            xi = proposal[0]
            proposal = xi, independent_rows(data.A, b, xi, feas_tol)
        result, why = _face_answer(
            problem, data, b, unit, scale, proposal, relaxation, workspace
        )
        if result is None and thickness:  # daqp on the thickened set, cold
            labels = problem.rows.labels
            args = (data.A, b, data.sigma, data.c, data.xi_p, labels)
            again = workspace.propose(*args, warm=False)
            if again is not None:
                result, why = _face_answer(
                    problem, data, b, unit, scale, again, relaxation, workspace
                )
        if result is not None:
            return result, ""
    workspace.forget()
    return None, why


def _face_start(  # type: ignore[no-untyped-def]
    problem, data, b, unit, scale, workspace, on_infeasible
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]] | str:
    """``(offsets, relaxation, (xi, face))`` the search starts from, or why none.

    daqp's answer and face (warm, then cold); where daqp fails, on a cone
    ``xi = 0`` and no face, else phase 1's point and relaxed offsets.
    """
    labels = problem.rows.labels
    args = (data.A, b, data.sigma, data.c, data.xi_p, labels)
    proposal = workspace.propose(*args)
    if proposal is None and workspace.warm:
        proposal = workspace.propose(*args, warm=False)
    relaxation = np.zeros(problem.m)
    if proposal is not None:
        return b, relaxation, proposal
    if not (b > 0.0).any():
        # (daqp can fail on a degenerate cone, many rows tight at 0; xi = 0
        # meets every row: the search starts there, from no face)
        return b, relaxation, (np.zeros(problem.nv), np.zeros(0, dtype=np.intp))
    if on_infeasible != "least_violation":
        return "daqp found no answer (inconsistent rows?)"
    feas_tol = FEAS_RTOL * scale / unit
    steps = FACE_STEPS_PER_JOINT * (problem.nv + int((b > 0).sum())) + problem.m + 4
    phase1 = least_violation(
        data.A, b, labels, workspace.phase1, feas_tol=feas_tol, max_steps=steps
    )
    if phase1 is None:
        return "daqp found no answer, nor the least violation"
    relaxed, xi = phase1
    lowered = b - relaxed
    if (lowered > HAIR_RTOL).any():
        relaxation, b = lowered * unit * problem.rows.norms, relaxed
    else:  # consistent to rounding (as _feasibility)
        b = np.minimum(b, data.A @ xi)
    return b, relaxation, (xi, independent_rows(data.A, b, xi, feas_tol))


def _face_answer(  # type: ignore[no-untyped-def]
    problem, data, b, unit, scale, proposal, relaxation, workspace
) -> tuple[JointResult | None, str]:
    """The search from ``proposal``, its answer certified and gated (or why not).

    ``proposal = (xi, face)``, ``xi`` ``None`` for the face's own answer
    (:func:`qpslide.methods.joint_face.search`). A certified answer's face is
    kept in ``workspace`` for the next tick.
    """
    feas_tol = FEAS_RTOL * scale / unit
    # the kept face is taken only when it is right at once (else daqp's is
    # tried: where the face changes, daqp finds it in fewer steps, measured)
    steps = 1 if proposal[0] is None else FACE_STEPS_PER_JOINT * problem.nv + 4
    searched = _search(data, b, proposal, feas_tol, steps)
    if searched is None:
        return None, "no face found from daqp's (degenerate rows)"
    face, found = searched
    V, r = problem.decomposition()[2], data.r
    q = V @ found.xi * unit
    if not _length(q) <= MAX_ANSWER * scale:
        return None, "daqp's face gives a velocity beyond MAX_ANSWER"
    G, h = problem.rows.unit_normals, _offsets(problem, relaxation)
    slack = G @ q - h  # read by the certificate and by the gate (_finish)
    cert = joint_certificate.from_multipliers(
        *problem.weighted(),
        problem.qdot_target,
        V[:, r:],
        G,
        h,
        q,
        face,
        found.lam * unit,
        None if found.beta is None else found.beta * unit,
        top=float(data.sigma[0]) if r else 0.0,
        scale=scale,
        feas_tol=FEAS_RTOL * scale,
        kkt_rtol=KKT_RTOL,
        slack=slack,
    )
    if not cert.accepted:
        return None, f"daqp's face: answer {cert.reason}"
    result = _finish(problem, q, scale, relaxation, "face", None, "", cert, slack)
    workspace.keep(problem.rows.labels, face)
    return result, ""


def _search(  # type: ignore[no-untyped-def]
    data, b, proposal, feas_tol, max_steps
) -> tuple[np.ndarray, joint_face.FaceAnswer] | None:
    """:func:`qpslide.methods.joint_face.search` from ``proposal = (xi, face)``."""
    return joint_face.search(
        data.A,
        b,
        data.sigma,
        data.c,
        data.xi_p,
        proposal[1],
        proposal[0],
        feas_tol=feas_tol,
        max_steps=max_steps,
    )
