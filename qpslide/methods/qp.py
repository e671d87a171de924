r"""QP backends for the sliding velocity: native fast paths and qpsolvers.

Every backend solves the same problem on unit rows,

.. math::  \min_v \tfrac12 v^T v - v_u^T v \quad \text{s.t.} \quad \hat A v \ge \hat b,

in any dimension ``n``. Native paths (``"daqp"``, ``"osqp"``, ``"proxqp"``,
``"quadprog"``) call the solver's own Python API with settings that make it
accurate: at their defaults OSQP and ProxQP report success with answers off by up
to 1.8 and 0.7 (random cones in R^3, osqp 1.1.3, proxsuite 0.8.0), and already at
1e-9 tolerances by at most ~7e-9; hence :data:`ITERATIVE_EPS`. Any other solver known
to qpsolvers is reached through ``qpsolvers.solve_problem``; ``"qpsolvers:NAME"``
forces that route for a solver that also has a native path (qpsolvers rebuilds
OSQP at every call, ~0.7 ms, hence the native paths).

**Certified exact** (every answer accepted by the certificate in the test suite's
random and adversarial problems, apart from the failures they report
themselves): ``daqp``, ``osqp``, ``proxqp``, ``quadprog`` (:data:`CERTIFIED`).
The interior-point solvers of the ``solvers`` extra, ``clarabel`` and ``piqp``,
are run with tight tolerances (:data:`QPSOLVERS_SETTINGS`) but cannot be exact
where a row is weakly active (zero slack and zero multiplier, e.g.
``A = [[1, 0]], b = [0], v_u = [0, 1]``): their iterate approaches it as the
square root of the duality gap. The certificate rejects such answers, and
:func:`qpslide.solve` answers by the exact fallback (``result.fallback``).

A backend returns the solver's primal answer or raises :class:`BackendError`.
It never decides whether the answer is good: :mod:`qpslide.methods.certificate`
does, for every backend alike.

Imports: a backend's package is imported when the backend is built
(:func:`get_backend`: by a controller's construction, or the first
:func:`qpslide.solve` naming it), never inside a later solve; daqp, the
default, with this module. :func:`native_module` hands the same packages to
:mod:`qpslide.methods.joint_qp`.

Threads: the OSQP and ProxQP paths keep one solver workspace per problem shape
and per thread (updated in place, warm-started from the thread's previous
solve), so threads never write into each other's workspace. On one thread, an
answer of these two iterative solvers depends on the problems solved before it
(their warm start), below the certificate's tolerance; the enumeration, DAQP and
quadprog answers depend on the problem only.
"""

from __future__ import annotations

import importlib
import importlib.util
import threading
import warnings
from collections.abc import Callable
from types import ModuleType

import daqp
import numpy as np

from qpslide.errors import SolverNotInstalledError, UnknownSolverError

Backend = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]

#: Accuracy asked of iterative solvers (absolute and relative).
ITERATIVE_EPS = 1e-10
#: Iteration caps of the iterative solvers. On an infeasible set ProxQP does not
#: stop by itself (1.7 million inner iterations, 30 s, measured), so both its
#: outer and inner loops are capped; feasible problems here take <= 60 iterations.
OSQP_MAX_ITER = 10_000
#: Iterations between two estimates of OSQP's step size rho (0, its default,
#: times them by the setup cost, which makes runs differ from machine to machine).
OSQP_RHO_INTERVAL = 25
PROXQP_MAX_ITER = 300
#: Accuracy asked of the interior-point solvers (Clarabel, PIQP), see
#: :data:`QPSOLVERS_SETTINGS`.
INTERIOR_POINT_EPS = 1e-13
#: DAQP's default primal tolerance (1e-6) lets answers violate rows by 1e-6.
DAQP_PRIMAL_TOL = 1e-10
_INF = 1e30


class BackendError(Exception):
    """A backend raised, reported a failure status, or returned no answer."""


def native_module(name: str) -> ModuleType:
    """The package ``name`` (``"osqp"``, ``"proxsuite"``, ...), imported once.

    Called when a backend is built, so that no solve imports a package.
    """
    module = _modules.get(name)
    if module is None:
        module = _modules[name] = importlib.import_module(name)
    return module


_modules: dict[str, ModuleType] = {"daqp": daqp}


def _daqp(A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> np.ndarray:
    n, m = v_u.shape[0], b.shape[0]
    x, _, exitflag, _ = daqp.solve(
        np.eye(n), -v_u, A, np.full(m, _INF), b, primal_tol=DAQP_PRIMAL_TOL
    )
    if exitflag < 1:
        raise BackendError(f"daqp exit flag {exitflag}")
    return np.asarray(x, dtype=np.float64)


def _quadprog_backend() -> Backend:
    quadprog = native_module("quadprog")

    def backend(A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> np.ndarray:
        return _quadprog(quadprog, A, b, v_u)

    return backend


def _quadprog(
    quadprog: ModuleType, A: np.ndarray, b: np.ndarray, v_u: np.ndarray
) -> np.ndarray:
    try:
        x = quadprog.solve_qp(np.eye(v_u.shape[0]), v_u, np.ascontiguousarray(A.T), b)[
            0
        ]
    except ValueError as err:  # "constraints are inconsistent" on degenerate cones
        raise BackendError(f"quadprog: {err}") from err
    return np.asarray(x, dtype=np.float64)


#: OSQP statuses whose iterate is handed to the certificate, which decides: the
#: solver's word is trusted neither when it says "solved" nor when it doubts.
_OSQP_ANSWERS = ("solved", "solved inaccurate", "maximum iterations reached")


class _Workspaces(threading.local):
    """A solver's workspaces by problem shape ``(n, m)``, one dict per thread."""

    def __init__(self) -> None:
        self.by_shape: dict[tuple[int, int], object] = {}


class _OSQP:
    """OSQP with one workspace per problem shape and thread, updated in place."""

    def __init__(self) -> None:
        self._workspaces = _Workspaces()
        self._osqp = native_module("osqp")
        self._sparse = native_module("scipy.sparse")

    def __call__(self, A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> np.ndarray:
        n, m = v_u.shape[0], b.shape[0]
        cache = self._workspaces.by_shape
        solver = cache.get((n, m))
        u = np.full(m, np.inf)
        if solver is None:
            solver = self._osqp.OSQP()
            solver.setup(
                self._sparse.csc_matrix(np.eye(n)),
                -v_u,
                _dense_csc(self._sparse, A),
                b,
                u,
                verbose=False,
                eps_abs=ITERATIVE_EPS,
                eps_rel=ITERATIVE_EPS,
                max_iter=OSQP_MAX_ITER,
                polishing=False,  # OSQP prints "Polishing not needed" even if quiet
                # rho re-estimated every 25 iterations, not by its timing rule: on
                # the harness, one problem stalled at max_iter with the default
                # and is solved in 375 iterations with it
                adaptive_rho_interval=OSQP_RHO_INTERVAL,
            )
            cache[(n, m)] = solver
        else:
            solver.update(q=-v_u, l=b, u=u, Ax=np.ascontiguousarray(A.T).ravel())
        result = solver.solve(raise_error=False)  # the status is read below
        status = result.info.status
        if status not in _OSQP_ANSWERS:
            raise BackendError(f"osqp status {status!r}")
        return np.array(result.x, dtype=np.float64)


def _dense_csc(sparse: ModuleType, A: np.ndarray) -> object:
    """A CSC matrix storing every entry of ``A``, zeros included (fixed pattern)."""
    m, n = A.shape
    indptr = np.arange(0, m * n + 1, m)
    indices = np.tile(np.arange(m), n)
    return sparse.csc_matrix(
        (np.ascontiguousarray(A.T).ravel(), indices, indptr), (m, n)
    )


class _ProxQP:
    """ProxQP dense, one solver per problem shape and thread, accurate settings."""

    def __init__(self) -> None:
        self._workspaces = _Workspaces()
        self._proxsuite = native_module("proxsuite")

    def __call__(self, A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> np.ndarray:
        proxsuite = self._proxsuite
        n, m = v_u.shape[0], b.shape[0]
        cache = self._workspaces.by_shape
        qp = cache.get((n, m))
        u = np.full(m, _INF)
        if qp is None:
            qp = proxsuite.proxqp.dense.QP(n, 0, m)
            qp.settings.eps_abs = ITERATIVE_EPS
            qp.settings.eps_rel = 0.0
            qp.settings.check_duality_gap = True
            qp.settings.eps_duality_gap_abs = ITERATIVE_EPS
            qp.settings.max_iter = PROXQP_MAX_ITER
            qp.settings.max_iter_in = PROXQP_MAX_ITER
            qp.settings.verbose = False
            qp.init(np.eye(n), -v_u, None, None, A, b, u)
            cache[(n, m)] = qp
        else:
            qp.update(g=-v_u, C=A, l=b, u=u)
        qp.solve()
        status = qp.results.info.status
        if status not in (
            proxsuite.proxqp.PROXQP_SOLVED,
            proxsuite.proxqp.PROXQP_MAX_ITER_REACHED,
        ):
            raise BackendError(f"proxqp status {status}")
        return np.array(qp.results.x, dtype=np.float64)


#: Settings passed through qpsolvers to make its backends accurate.
QPSOLVERS_SETTINGS: dict[str, dict[str, object]] = {
    "osqp": {
        "eps_abs": ITERATIVE_EPS,
        "eps_rel": ITERATIVE_EPS,
        "max_iter": OSQP_MAX_ITER,
        "polishing": False,
        "verbose": False,
    },
    "proxqp": {
        "eps_abs": ITERATIVE_EPS,
        "eps_rel": 0.0,
        "check_duality_gap": True,
        "eps_duality_gap_abs": ITERATIVE_EPS,
        "max_iter": PROXQP_MAX_ITER,
    },
    # Interior-point solvers: their iterate nears a weakly active row (zero slack,
    # zero multiplier) only as the square root of the duality gap, so no setting
    # makes them exact everywhere. At their defaults the certificate rejected 82
    # (Clarabel) and 241 (PIQP) of ~1000 random feasible cones; with these, 15
    # and 0. Tighter Clarabel tolerances end in "insufficient progress".
    "clarabel": {
        "tol_gap_abs": INTERIOR_POINT_EPS,
        "tol_gap_rel": INTERIOR_POINT_EPS,
        "tol_feas": INTERIOR_POINT_EPS,
        "tol_ktratio": 1e-10,
        "verbose": False,
    },
    "piqp": {
        "eps_abs": INTERIOR_POINT_EPS / 10,
        "eps_rel": 0.0,
        "check_duality_gap": True,
        "eps_duality_gap_abs": INTERIOR_POINT_EPS / 10,
        "eps_duality_gap_rel": 0.0,
        "verbose": False,
    },
}


def _via_qpsolvers(name: str) -> Backend:
    qpsolvers = native_module("qpsolvers")
    dense = name not in qpsolvers.sparse_solvers or name in qpsolvers.dense_solvers
    sparse = None if dense else native_module("scipy.sparse")

    def backend(A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> np.ndarray:
        P, G = np.eye(v_u.shape[0]), -A
        if sparse is not None:
            P, G = sparse.csc_matrix(P), sparse.csc_matrix(G)
        problem = qpsolvers.Problem(P, -v_u, G, -b)
        try:
            with warnings.catch_warnings():  # a failure is reported as BackendError
                warnings.simplefilter("ignore")
                solution = qpsolvers.solve_problem(
                    problem, solver=name, **QPSOLVERS_SETTINGS.get(name, {})
                )
        except Exception as err:  # any backend error is a failure, never a crash
            raise BackendError(f"qpsolvers/{name} raised {err!r}") from err
        if not solution.found or solution.x is None:
            raise BackendError(f"qpsolvers/{name} found no solution")
        return np.asarray(solution.x, dtype=np.float64)

    return backend


#: The backends whose answers are exact wherever they report success (see the
#: module docstring); others are certified answer by answer, like these.
CERTIFIED = ("daqp", "osqp", "proxqp", "quadprog")

#: Backends with a native fast path, and the module each needs.
NATIVE: dict[str, tuple[str, Callable[[], Backend]]] = {
    "daqp": ("daqp", lambda: _daqp),
    "osqp": ("osqp", _OSQP),
    "proxqp": ("proxsuite", _ProxQP),
    "quadprog": ("quadprog", _quadprog_backend),
}
_INSTALL = {"quadprog": "quadprog", "clarabel": "clarabel", "piqp": "piqp"}
_backends: dict[str, Backend] = {}


def known_solvers() -> list[str]:
    """Every solver name qpslide accepts (installed or not)."""
    import qpsolvers.solvers as qs

    names = {
        k[: -len("_solve_problem")] for k in dir(qs) if k.endswith("_solve_problem")
    }
    return sorted(names | set(NATIVE))


def installed_solvers() -> list[str]:
    """Names of the solvers usable here: native paths first, then qpsolvers'."""
    import qpsolvers

    native = [k for k, (mod, _) in NATIVE.items() if importlib.util.find_spec(mod)]
    return native + sorted(set(qpsolvers.available_solvers) - set(native))


def get_backend(solver: str) -> Backend:
    """The backend callable for ``solver``, built once and cached.

    Args:
        solver: ``"daqp"``, ``"osqp"``, ``"proxqp"``, ``"quadprog"`` (native), any
            qpsolvers name, or ``"qpsolvers:NAME"``.

    Raises:
        UnknownSolverError: Neither qpslide nor qpsolvers knows the name.
        SolverNotInstalledError: The name is known but its package is missing.
    """
    backend = _backends.get(solver)
    if backend is not None:
        return backend
    through_qpsolvers = solver.startswith("qpsolvers:")
    name = solver.split(":", 1)[1] if through_qpsolvers else solver
    # (a native name needs no qpsolvers: its import costs ~0.25 s, measured)
    if (through_qpsolvers or name not in NATIVE) and name not in known_solvers():
        raise UnknownSolverError(solver, known_solvers())
    if name in NATIVE and not through_qpsolvers:
        module, factory = NATIVE[name]
        if importlib.util.find_spec(module) is None:
            _not_installed(name)
        backend = factory()
    else:
        if name not in native_module("qpsolvers").available_solvers:
            _not_installed(name)
        backend = _via_qpsolvers(name)
    _backends[solver] = backend
    return backend


def _not_installed(name: str) -> None:
    extra = _INSTALL.get(name)
    install = (
        f'pip install "qpslide[{extra}]"'
        if extra
        else f'pip install "qpsolvers[{name}]"'
    )
    raise SolverNotInstalledError(name, install, installed_solvers())
