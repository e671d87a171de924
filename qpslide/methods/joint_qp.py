r"""QP backends for the joint-space sliding problem's level 1 (a PSD Hessian).

Level 1 of :mod:`qpslide.joint_sliding`, in the coordinates :math:`\xi = V^T
\dot q / s` of the weighted Jacobian's SVD, is

.. math::  \min_\xi \tfrac12 \xi^T H \xi + f^T \xi \quad \text{s.t.} \quad
           \hat A \xi \ge \hat b, \qquad H = D^T D = \mathrm{diag}(\sigma_1^2, ..,
           \sigma_r^2, 0, .., 0),

only positive *semi*-definite when ``nv > rank J``. Which backends take it
(daqp 0.11, proxsuite 0.8, osqp 1.1, quadprog 0.1.14):

* ``"daqp"``: its dual active-set method needs a definite Hessian, but its
  default ``eps_prox < 0`` switches to proximal-point iterations when the
  Hessian is singular; its primal tolerance is tightened to
  :data:`~qpslide.methods.qp.DAQP_PRIMAL_TOL` (the default 1e-6 lets answers
  violate rows by 1e-6).
* ``"proxqp"`` and ``"osqp"``: proximal / ADMM methods, semi-definite Hessians
  by design; run at :data:`~qpslide.methods.qp.ITERATIVE_EPS` (at their
  defaults they report success with wrong answers).
* ``"quadprog"`` (Goldfarb-Idnani) refuses a singular Hessian ("matrix G is not
  positive definite"): it answers only when ``J`` has full column rank; else a
  :class:`~qpslide.methods.qp.BackendError` (and the caller's fallback).
* Any other qpsolvers name goes through ``qpsolvers.solve_problem`` with the
  settings of :data:`~qpslide.methods.qp.QPSOLVERS_SETTINGS`.

The packages come from :func:`qpslide.methods.qp.native_module`, imported when
the backend was checked (:func:`qpslide.methods.qp.get_backend`, before any
solve), not during one.

As everywhere in qpslide a backend only proposes: the caller polishes its
answer on its active set and certifies it (:mod:`qpslide.joint_sliding`).
"""

from __future__ import annotations

import warnings

import daqp
import numpy as np

from qpslide.methods import qp

_INF = 1e30


def solve_level1(
    solver: str, H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray
) -> np.ndarray:
    r"""The backend's answer to :math:`\min \frac12 x^T H x + f^T x`, :math:`A x \ge b`.

    Args:
        solver: A name :func:`qpslide.methods.qp.get_backend` accepts (already
            checked by the caller).
        H: Shape (n, n), symmetric positive semi-definite.
        f: Shape (n,).
        A: Shape (m, n).
        b: Shape (m,).

    Returns:
        The primal answer, shape (n,).

    Raises:
        qpslide.methods.qp.BackendError: The backend failed or refused.
    """
    through = solver.startswith("qpsolvers:")
    name = solver.split(":", 1)[1] if through else solver
    A = np.ascontiguousarray(A)
    if through or name not in _NATIVE:
        return _qpsolvers(name, H, f, A, b)
    try:
        return _NATIVE[name](H, f, A, b)
    except qp.BackendError:
        raise
    except Exception as err:  # any backend error is a failure, never a crash
        raise qp.BackendError(f"{name} raised {err!r}") from err


def _daqp(H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    x, _, exitflag, _ = daqp.solve(
        np.array(H),
        np.array(f),
        A,
        np.full(b.shape[0], _INF),
        np.array(b),
        primal_tol=qp.DAQP_PRIMAL_TOL,
    )
    if exitflag < 1:
        raise qp.BackendError(f"daqp exit flag {exitflag}")
    return np.asarray(x, dtype=np.float64)


def _proxqp(H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    proxsuite = qp.native_module("proxsuite")
    n, m = f.shape[0], b.shape[0]
    solver = proxsuite.proxqp.dense.QP(n, 0, m)
    settings = solver.settings
    settings.eps_abs = qp.ITERATIVE_EPS
    settings.eps_rel = 0.0
    settings.check_duality_gap = True
    settings.eps_duality_gap_abs = qp.ITERATIVE_EPS
    settings.max_iter = qp.PROXQP_MAX_ITER
    settings.max_iter_in = qp.PROXQP_MAX_ITER
    settings.verbose = False
    if m:
        solver.init(H, f, None, None, A, b, np.full(m, _INF))
    else:
        solver.init(H, f, None, None, None, None, None)
    solver.solve()
    status = solver.results.info.status
    if status not in (
        proxsuite.proxqp.PROXQP_SOLVED,
        proxsuite.proxqp.PROXQP_MAX_ITER_REACHED,
    ):
        raise qp.BackendError(f"proxqp status {status}")
    return np.array(solver.results.x, dtype=np.float64)


def _osqp(H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    osqp, sparse = qp.native_module("osqp"), qp.native_module("scipy.sparse")
    solver = osqp.OSQP()
    solver.setup(
        sparse.csc_matrix(np.triu(H)),
        np.array(f),
        sparse.csc_matrix(A) if A.shape[0] else None,
        np.array(b) if A.shape[0] else None,
        np.full(b.shape[0], np.inf) if A.shape[0] else None,
        verbose=False,
        eps_abs=qp.ITERATIVE_EPS,
        eps_rel=qp.ITERATIVE_EPS,
        max_iter=qp.OSQP_MAX_ITER,
        polishing=False,
        adaptive_rho_interval=qp.OSQP_RHO_INTERVAL,
    )
    result = solver.solve(raise_error=False)
    status = result.info.status
    if status not in ("solved", "solved inaccurate", "maximum iterations reached"):
        raise qp.BackendError(f"osqp status {status!r}")
    return np.array(result.x, dtype=np.float64)


def _quadprog(H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    quadprog = qp.native_module("quadprog")
    try:
        if b.shape[0]:
            x = quadprog.solve_qp(
                np.array(H), -np.array(f), np.ascontiguousarray(A.T), b
            )[0]
        else:  # (quadprog indexes past an empty constraint matrix)
            x = quadprog.solve_qp(np.array(H), -np.array(f))[0]
    except ValueError as err:  # not positive definite, or inconsistent
        raise qp.BackendError(f"quadprog: {err}") from err
    return np.asarray(x, dtype=np.float64)


_NATIVE = {"daqp": _daqp, "proxqp": _proxqp, "osqp": _osqp, "quadprog": _quadprog}


def _qpsolvers(
    name: str, H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray
) -> np.ndarray:
    qpsolvers = qp.native_module("qpsolvers")
    P, G = H, -A
    if name in qpsolvers.sparse_solvers and name not in qpsolvers.dense_solvers:
        sparse = qp.native_module("scipy.sparse")
        P, G = sparse.csc_matrix(P), sparse.csc_matrix(G)
    problem = qpsolvers.Problem(
        P, f, G if A.shape[0] else None, -b if A.shape[0] else None
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solution = qpsolvers.solve_problem(
                problem, solver=name, **qp.QPSOLVERS_SETTINGS.get(name, {})
            )
    except Exception as err:  # any backend error is a failure, never a crash
        raise qp.BackendError(f"qpsolvers/{name} raised {err!r}") from err
    if not solution.found or solution.x is None:
        raise qp.BackendError(f"qpsolvers/{name} found no solution")
    return np.asarray(solution.x, dtype=np.float64)
