"""The options of the 3-D call, checked.

The method, the QP backend, and what to do when the rows are infeasible.
"""

from __future__ import annotations

from qpslide.errors import InvalidInputError, UnknownMethodError
from qpslide.methods import qp

METHODS = ("enumeration", "qp", "paper")
ON_INFEASIBLE = ("raise", "least_violation")
#: Default backend of ``method="qp"``.
DEFAULT_SOLVER = "daqp"


def check_options(
    method: str,
    solver: str | None,
    on_infeasible: str = "raise",
    n: int = 3,
    homogeneous: bool = True,
) -> str | None:
    """The options of :func:`solve`, checked; the QP backend's name, if any.

    Args:
        method: As in :func:`solve`.
        solver: As in :func:`solve`.
        on_infeasible: As in :func:`solve`.
        n: Dimension of the velocity.
        homogeneous: Whether every offset is 0 (``method="paper"`` needs it).

    Returns:
        The solver name ``method="qp"`` will use (its default filled in), else
        ``None``.

    Raises:
        UnknownMethodError, UnknownSolverError, SolverNotInstalledError,
        InvalidInputError: As :func:`solve` does.
    """
    if method not in METHODS:
        raise UnknownMethodError(str(method), METHODS)
    if on_infeasible not in ON_INFEASIBLE:
        raise InvalidInputError("on_infeasible", f"expected one of {ON_INFEASIBLE}")
    if method != "qp":
        if solver is not None:
            raise InvalidInputError(
                "solver", f"only used with method='qp', not {method!r}"
            )
        if n not in (2, 3):
            raise InvalidInputError(
                "normals",
                f"method {method!r} works in R^2 and R^3, got n = {n}; use method='qp'",
            )
        if method == "paper" and not homogeneous:
            raise InvalidInputError(
                "offsets", "the paper's rule is defined for b = 0 only"
            )
        return None
    solver = DEFAULT_SOLVER if solver is None else solver
    if not isinstance(solver, str):
        raise InvalidInputError("solver", f"expected a solver name, got {solver!r}")
    qp.get_backend(solver)  # raises now for unknown or missing solvers
    return solver
