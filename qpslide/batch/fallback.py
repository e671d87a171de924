"""The problems the vectorised pass could not certify, solved one by one.

A problem whose answer failed the gate, or for which no candidate passed
(rounding at the boundary, or an empty set), is solved by the one-problem
enumeration (:mod:`qpslide.methods.enumeration`), so a returned velocity is never
looser than :func:`qpslide.solve`'s; an empty set is an error.
"""

from __future__ import annotations

import numpy as np

from qpslide.batch.inputs import MAX_LISTED
from qpslide.errors import InvalidInputError
from qpslide.halfspaces import HalfSpaces
from qpslide.methods.enumeration import project2, project3


def _redo_one_by_one(
    V: np.ndarray,
    A: np.ndarray,
    b: np.ndarray | None,
    rho: float,
    redo: np.ndarray,
    out: np.ndarray,
) -> None:
    """Solve problems ``redo`` as :func:`qpslide.solve` does; raise if empty."""
    project = project3 if V.shape[1] == 3 else project2
    infeasible: list[int] = []
    for p in redo.tolist():
        rows = HalfSpaces(
            A if A.ndim == 2 else A[p],
            None if b is None else (b if b.ndim == 1 else b[p]),
        )
        v, offsets = V[p], rows.unit_offsets.tolist()
        scale = max(float(np.sqrt(v @ v)), max(offsets), 0.0)
        x = project(
            rows.unit_normals.tolist(),
            offsets,
            v.tolist(),
            rho * scale,
            not any(offsets),
        )
        if x is None:
            infeasible.append(p)
            if len(infeasible) == MAX_LISTED:
                break
        else:
            out[p] = x
    if infeasible:
        raise InvalidInputError(
            "offsets",
            f"problems {infeasible} are infeasible: no velocity satisfies all their "
            f"rows (at most the first {MAX_LISTED} are listed). Solve each with "
            "qpslide.solve(qpslide.HalfSpaces(normals[p], offsets[p]), v_users[p], "
            "on_infeasible='least_violation'), or lower their positive offsets",
        )
