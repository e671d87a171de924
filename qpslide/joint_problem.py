r"""The sliding problem in joint space, for arms of any number of joints.

A controller of an arm with ``nv`` joints writes every limitation as a row over
the joint velocity :math:`\dot q \in \mathbb{R}^{n_v}`, :math:`G \dot q \ge h`
(a :class:`~qpslide.halfspaces.HalfSpaces` with ``n = nv``), and the user's
command as a task velocity :math:`v_u \in \mathbb{R}^k` (``k = 3``: the linear
velocity of a point [m/s]; ``k = 6``: a twist, linear [m/s] then angular
[rad/s]) reached through the task Jacobian :math:`J \in \mathbb{R}^{k \times
n_v}`, :math:`v = J \dot q`. The sliding answer is lexicographic:

.. math::

    \text{level 1:}\quad v_m = J \dot q^*, \quad
        \dot q^* \in \arg\min_{\dot q} \|J \dot q - v_u\|_W^2
        \quad \text{s.t.} \quad G \dot q \ge h,

    \text{level 2:}\quad \dot q^* = \arg\min_{\dot q} \|\dot q - \dot q_p\|^2
        \quad \text{s.t.} \quad J \dot q = v_m,\ G \dot q \ge h,

with :math:`\|e\|_W^2 = e^T W e`, :math:`W = \mathrm{diag}(w)`, :math:`w > 0`
(for a twist, e.g. :math:`w = (1, 1, 1, L^2, L^2, L^2)` with a characteristic
length :math:`L` [m], so that an angular speed counts as the linear speed of a
point at distance :math:`L`). The task velocity :math:`v_m` is unique (the
W-projection of :math:`v_u` onto the convex set of reachable task velocities
:math:`\{J \dot q : G \dot q \ge h\}`); the joint velocity is not when
:math:`n_v > \mathrm{rank}\, J`, and level 2 picks the one nearest the posture
target :math:`\dot q_p` (default 0: the least joint speed) among those giving
exactly :math:`v_m` -- a strictly lower priority, never traded against
:math:`v_m`. Level 2 always has a unique answer (a projection onto a non-empty
polyhedron).

**Rank-deficient J** (at a singularity, or ``k > nv``) is allowed: level 1 is
then the W-projection onto the reachable set inside the range of ``J``, the
directions ``J`` cannot produce are left out, as a pseudo-inverse does.
Singular values below :data:`RANK_RTOL` times the largest are treated as zero
(see :meth:`JointProblem.decomposition`).

**A task tolerance** :math:`\delta` [m/s] (``task_tolerance``, default 0: the
exact answer above, always) lets the executed task velocity differ from
:math:`v_m` by at most :math:`\delta` in every W-weighted component,
:math:`|w_j^{1/2} (J \dot q - v_m)_j| \le \delta`, where the exact level 2 is
a *sliver*: a thin set whose last :math:`\delta` of task velocity costs joint
speed out of all proportion. There, and only there, the answer is the least
:math:`\|\dot q - \dot q_p\|` among the joint velocities that meet every row
and lie within that box (:mod:`qpslide.joint_sliding.task_tolerance` says when
and how); everywhere else it is the exact answer, bit for bit.

**One problem, any dimension.** With :math:`J = I` (``k = n_v = n``) and
:math:`W = I` the problem is the projection :func:`qpslide.solve` computes,
:math:`\min \|v - v_u\|^2` s.t. :math:`A v \ge b` (level 2 is then the
single point :math:`v_m`): :meth:`JointProblem.of_rows` builds it from the rows
over the task velocity (``jacobian=None``, or an identity given, does the
same; :attr:`JointProblem.task_space` says so), and
:func:`~qpslide.joint_sliding.solve_joint` answers it in R^2 and R^3 by the
3-D stack's exact closed form (``method="enumeration"``, its default there).

Example::

    problem = JointProblem(J, HalfSpaces(G, h, labels), v_u)
    result = qpslide.solve_joint(problem)        # result.qdot, result.velocity
    same = qpslide.solve_joint(JointProblem.of_rows(rows, v_u))  # = solve(rows, v_u)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import positive, read_only
from qpslide.errors import InvalidInputError
from qpslide.halfspaces import HalfSpaces, as_vector

#: Singular values of :math:`W^{1/2} J` below this times the largest count as 0.
RANK_RTOL = 1e-12


def _jacobian(value: ArrayLike) -> np.ndarray:
    try:
        J = np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as err:
        raise InvalidInputError(
            "jacobian", f"not an array of real numbers ({err})"
        ) from err
    if J.ndim != 2 or 0 in J.shape:
        raise InvalidInputError(
            "jacobian", f"expected a 2-D array of shape (k, nv), got shape {J.shape}"
        )
    if not np.isfinite(J).all():
        raise InvalidInputError("jacobian", "contains NaN or inf")
    return J


class JointProblem:
    r"""One joint-space sliding problem, validated once and immutable.

    Args:
        jacobian: The task Jacobian :math:`J`, shape (k, nv): [m/rad] rows for a
            linear velocity, [1] rows for an angular one. Any rank (see the
            module docstring). ``None``: the identity of ``rows.n``, the task
            space itself (:meth:`of_rows`).
        rows: The limitations :math:`G \dot q \ge h` over the joint velocity, a
            :class:`~qpslide.halfspaces.HalfSpaces` with ``n = nv`` (offsets in
            the unit of :math:`g_i^T \dot q`).
        v_user: The user's task velocity :math:`v_u`, shape (k,).
        weights: :math:`w`, shape (k,), every entry finite and > 0; ``None`` for
            ones (the Euclidean metric).
        qdot_target: The posture target :math:`\dot q_p` [rad/s], shape (nv,);
            ``None`` for zeros (the least joint speed).
        task_tolerance: :math:`\delta` [m/s] >= 0, the task tolerance of the
            module docstring (for a twist its angular part is :math:`\delta /
            L` [rad/s] with the weights :math:`(1, 1, 1, L^2, L^2, L^2)`); 0:
            the exact answer always.

    Raises:
        InvalidInputError: Naming the argument: a Jacobian that is not a finite
            2-D array, rows that are not a ``HalfSpaces`` of dimension ``nv``,
            vectors of the wrong length or not finite, weights that are not > 0,
            a task tolerance that is not a finite number >= 0.
    """

    __slots__ = (
        "_J",
        "_decomposition",
        "_qp",
        "_rows",
        "_task_space",
        "_tolerance",
        "_v_u",
        "_w",
        "_weighted",
    )

    def __init__(
        self,
        jacobian: ArrayLike | None,
        rows: HalfSpaces,
        v_user: ArrayLike,
        *,
        weights: ArrayLike | None = None,
        qdot_target: ArrayLike | None = None,
        task_tolerance: float = 0.0,
    ) -> None:
        J = None if jacobian is None else _jacobian(jacobian)
        if not isinstance(rows, HalfSpaces):
            raise InvalidInputError(
                "rows", "expected a qpslide.HalfSpaces over the joint velocity"
            )
        if J is None:  # the task space itself (of_rows)
            J = np.eye(rows.n)
        k, nv = J.shape
        if rows.n != nv:
            raise InvalidInputError(
                "rows",
                f"rows over {rows.n} joint velocities, but the Jacobian has nv = {nv} "
                "columns",
            )
        v_u = as_vector(v_user, "v_user", k)
        if weights is None:
            w = np.ones(k)
        else:
            w = as_vector(weights, "weights", k)
            if not (w > 0.0).all():
                raise InvalidInputError(
                    "weights", "every weight must be > 0 (W = diag(w) is a metric)"
                )
        q_p = (
            np.zeros(nv)
            if qdot_target is None
            else as_vector(qdot_target, "qdot_target", nv)
        )
        self._tolerance = positive("task_tolerance", task_tolerance, "m/s", True)
        self._J, self._rows, self._v_u = read_only(J), rows, read_only(v_u)
        self._w, self._qp = read_only(w), read_only(q_p)
        self._task_space = k == nv and bool(np.array_equal(J, np.eye(k)))
        self._decomposition: tuple[np.ndarray, ...] | None = None
        self._weighted: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def of_rows(
        cls,
        rows: HalfSpaces,
        v_user: ArrayLike,
        *,
        weights: ArrayLike | None = None,
        qdot_target: ArrayLike | None = None,
        task_tolerance: float = 0.0,
    ) -> JointProblem:
        r"""The problem over the task velocity itself: :math:`J = I`, ``k = nv = n``.

        ``JointProblem.of_rows(rows, v_user)`` is the problem of
        ``qpslide.solve(rows, v_user)``, :math:`\min \|v - v_u\|^2` s.t.
        :math:`A v \ge b` (the module docstring's "one problem"), which
        :func:`~qpslide.joint_sliding.solve_joint` answers by the enumeration
        in R^2 and R^3 and by any of its own methods in any dimension.

        Args:
            rows: The limitations :math:`A v \ge b`, a
                :class:`~qpslide.halfspaces.HalfSpaces` of dimension ``n``.
            v_user: :math:`v_u`, shape (n,).
            weights: As the constructor's (ones: the 3-D problem).
            qdot_target: As the constructor's (with :math:`J = I` it cannot
                change the answer: level 2 is a single point).
            task_tolerance: As the constructor's (with :math:`J = I` it never
                acts: there is no null space).

        Raises:
            InvalidInputError: As the constructor.
        """
        return cls(
            None,
            rows,
            v_user,
            weights=weights,
            qdot_target=qdot_target,
            task_tolerance=task_tolerance,
        )

    @classmethod
    def checked(
        cls,
        jacobian: np.ndarray,
        rows: HalfSpaces,
        v_user: np.ndarray,
        weights: tuple[float, ...],
        qdot_target: np.ndarray | None = None,
        task_tolerance: float = 0.0,
    ) -> JointProblem:
        r"""A problem from values its caller has already checked, not copied.

        For a controller's tick: :math:`J` from Pinocchio at a checked
        configuration, ``v_user`` checked by ``step``, the task's weights
        (checked when the task was made), rows over ``nv`` joint velocities.
        The problem keeps read-only views of the arrays, not copies: the
        caller must not change them afterwards. Nothing else differs from the
        constructor (which checks and copies them: ~7 us of a UR5 tick,
        measured), except that the Jacobian is not compared with the identity:
        such a problem is never :attr:`task_space` (a tick's :math:`J` is
        Pinocchio's, and its route stays the joint-space one).

        Args:
            jacobian: :math:`J`, float64, shape (k, nv), finite.
            rows: Over the joint velocity, ``n = nv``.
            v_user: :math:`v_u`, float64, shape (k,), finite.
            weights: :math:`w`, k floats > 0.
            qdot_target: :math:`\dot q_p`, float64, shape (nv,), finite, or
                ``None`` for zeros.
            task_tolerance: :math:`\delta` [m/s], a float >= 0 (checked by the
                caller, e.g. when the controller was made).
        """
        problem = cls.__new__(cls)
        q_p = np.zeros(jacobian.shape[1]) if qdot_target is None else qdot_target
        problem._J, problem._rows = read_only(jacobian.view()), rows
        problem._v_u, problem._qp = read_only(v_user.view()), read_only(q_p.view())
        problem._w = read_only(np.array(weights, dtype=np.float64))
        problem._decomposition = problem._weighted = None
        problem._tolerance = task_tolerance
        problem._task_space = False
        return problem

    @property
    def jacobian(self) -> np.ndarray:
        """:math:`J`, read-only, shape (k, nv)."""
        return self._J

    @property
    def rows(self) -> HalfSpaces:
        r"""The limitations :math:`G \dot q \ge h` (``n = nv``)."""
        return self._rows

    @property
    def v_user(self) -> np.ndarray:
        """:math:`v_u`, read-only, shape (k,)."""
        return self._v_u

    @property
    def weights(self) -> np.ndarray:
        """:math:`w`, read-only, shape (k,)."""
        return self._w

    @property
    def qdot_target(self) -> np.ndarray:
        r""":math:`\dot q_p`, read-only, shape (nv,)."""
        return self._qp

    @property
    def task_tolerance(self) -> float:
        r""":math:`\delta` [m/s] (0: the exact answer always; module docstring)."""
        return self._tolerance

    @property
    def task_space(self) -> bool:
        r"""Whether :math:`J` is the identity: the rows are over the task velocity.

        True for :meth:`of_rows`, ``jacobian=None`` and a given identity
        (``k = nv``); never for :meth:`checked`. The 3-D stack's methods
        (``"enumeration"``, ``"paper"``) answer only such problems.
        """
        return self._task_space

    @property
    def k(self) -> int:
        """Dimension of the task velocity."""
        return int(self._J.shape[0])

    @property
    def nv(self) -> int:
        """Number of joint velocities."""
        return int(self._J.shape[1])

    @property
    def m(self) -> int:
        """Number of rows."""
        return self._rows.m

    def decomposition(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""The weighted Jacobian's SVD, :math:`W^{1/2} J = U_1 \Sigma_1 V_1^T`.

        Computed once and kept. With ``r`` the numerical rank (singular values
        above :data:`RANK_RTOL` times the largest), :math:`V = [V_1\ V_2]` is an
        orthonormal basis of joint-velocity space whose last ``nv - r`` columns
        span the null space of :math:`J` (the motions that leave the task
        velocity unchanged).

        Returns:
            ``(U1, sigma, V)``: shapes (k, r), (r,) and (nv, nv), read-only.
        """
        if self._decomposition is None:
            Jw = self.weighted()[0]
            U, sigma, Vt = np.linalg.svd(Jw, full_matrices=True)
            top = float(sigma[0]) if sigma.size else 0.0
            r = int(np.count_nonzero(sigma > RANK_RTOL * top)) if top > 0 else 0
            self._decomposition = (
                read_only(np.ascontiguousarray(U[:, :r])),
                read_only(sigma[:r].copy()),
                read_only(np.ascontiguousarray(Vt.T)),
            )
        return self._decomposition  # type: ignore[return-value]

    def weighted(self) -> tuple[np.ndarray, np.ndarray]:
        r"""The weighted task, :math:`(W^{1/2} J,\ W^{1/2} v_u)`, built once.

        Returns:
            Shapes (k, nv) and (k,), read-only.
        """
        if self._weighted is None:
            root = np.sqrt(self._w)
            self._weighted = (
                read_only(root[:, None] * self._J),
                read_only(root * self._v_u),
            )
        return self._weighted

    @property
    def rank(self) -> int:
        """Numerical rank of :math:`J` (see :meth:`decomposition`)."""
        return int(self.decomposition()[1].shape[0])

    def __repr__(self) -> str:
        return (
            f"JointProblem(k={self.k}, nv={self.nv}, m={self.m}, rank={self.rank}, "
            f"labels={list(self._rows.labels)!r})"
        )
