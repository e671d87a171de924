r"""A face for the joint-space sliding problem, proposed by daqp from a kept workspace.

Both levels of :mod:`qpslide.joint_sliding` (coordinates :math:`\xi = (x, z)`,
:math:`D = [\Sigma\ 0]`) are put into one strictly convex QP,

.. math::  \min_\xi \|D\xi - c\|^2 + \varepsilon \|\xi - \xi_p\|^2
           \quad \text{s.t.} \quad \hat A \xi \ge \hat b,
           \qquad \varepsilon = \mathtt{REGULARISATION}\ \sigma_1^2,

whose Hessian :math:`2(\mathrm{diag}(\Sigma^2, 0) + \varepsilon I)` is diagonal
and definite, the case daqp's dual active-set method is exact for. As
:math:`\varepsilon \to 0` its answer tends to the lexicographic one (level 2
the least :math:`\|\xi - \xi_p\|` among level 1's minimisers), and for small
:math:`\varepsilon` its active set is that answer's face. Only the face is
kept: the answer is then solved on it exactly
(:mod:`qpslide.methods.joint_face`) and certified from its multipliers; a
wrong face fails the certificate, never reaches the robot.

**The workspace** (:class:`JointWorkspace`) keeps one ``daqp.Model`` (set up
again only when the number of rows changes) and the labels of the previous
answer's face: the rows carrying them are marked active (daqp's ``sense``)
before the next solve, so that a tick whose contacts persist starts on the
right face (typically 1-2 iterations instead of one per active row). The
labels, not the indices, carry over: rows come and go between ticks. (Our rows
are daqp's lower bounds, ``blower = b``: the flag is :data:`ACTIVE_AT_LOWER`.) It
also keeps the last *certified* answer's face (:meth:`JointWorkspace.keep`),
which :mod:`qpslide.joint_sliding` solves first, before daqp is asked. A
workspace serves one thread (the controller's ``step`` is exclusive).
"""

from __future__ import annotations

from collections.abc import Sequence

import daqp
import numpy as np

#: :math:`\varepsilon / \sigma_1^2` of the combined QP (module docstring).
REGULARISATION = 1e-9
#: daqp's primal tolerance: rows violated by less are taken as met. (The face
#: is solved again exactly; this only decides which rows daqp adds.)
PRIMAL_TOL = 1e-10
#: daqp's ``sense`` of a row active at its lower bound: DAQP_ACTIVE (1) |
#: DAQP_LOWER (2) of daqp's ``constants.h``. (1 alone marks it active at its
#: upper bound: daqp then takes the warm start apart first, measured: 9
#: iterations on a UR5 contact tick where the cold start takes 5 and this 1.)
ACTIVE_AT_LOWER = 3
#: A daqp bound this large is no bound.
_INF = 1e30


class JointWorkspace:
    """One daqp workspace and the last face's labels, kept from tick to tick.

    Attributes:
        warm: Whether the last proposal started from a previous face.
        iterations: daqp's iterations on the last proposal.
    """

    __slots__ = (
        "_H",
        "_face",
        "_kept",
        "_kept_labels",
        "_labels",
        "_m",
        "_model",
        "_nv",
        "_phase1",
        "_upper",
        "iterations",
        "warm",
    )

    def __init__(self) -> None:
        self._model = daqp.Model()
        self._m = self._nv = -1
        self._H, self._upper = np.zeros((0, 0)), np.zeros(0)
        self._phase1: JointWorkspace | None = None
        # the last face as indices into its rows' labels (reused as they are
        # when the next tick has the same rows, the common case)
        self._labels: Sequence[str] = ()
        self._face = np.zeros(0, dtype=np.intp)
        # the last certified answer's face, and the labels of its rows
        self._kept_labels: Sequence[str] = ()
        self._kept = self._face
        self.warm = False
        self.iterations = 0

    @property
    def phase1(self) -> JointWorkspace:
        """The workspace of the least-violation phase 1 (made when first read).

        (:mod:`qpslide.methods.joint_least_violation`: its problem has other
        dimensions, so it keeps its own model and face.)
        """
        if self._phase1 is None:
            self._phase1 = JointWorkspace()
        return self._phase1

    def forget(self) -> None:
        """Start the next proposal cold (no previous face), and keep no face."""
        self._labels, self._face = (), np.zeros(0, dtype=np.intp)
        self._kept_labels, self._kept = (), self._face

    def keep(self, labels: Sequence[str], face: np.ndarray) -> None:
        """Note the certified answer's face (indices into ``labels``)."""
        self._kept_labels, self._kept = labels, face

    def kept_face(self, labels: Sequence[str]) -> np.ndarray:
        """The rows of ``labels`` that carry the last certified face's labels.

        Returns:
            Indices into ``labels``, shape (w,) (none when no face is kept).
        """
        kept = self._kept
        if not kept.size or labels == self._kept_labels:
            return kept
        names = {self._kept_labels[i] for i in kept.tolist()}
        return np.array(
            [i for i, label in enumerate(labels) if label in names], dtype=np.intp
        )

    def propose(
        self,
        A: np.ndarray,
        b: np.ndarray,
        sigma: np.ndarray,
        c: np.ndarray,
        xi_p: np.ndarray,
        labels: Sequence[str],
        *,
        warm: bool = True,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        r"""The combined QP's answer and face by daqp (module docstring), or ``None``.

        Args:
            A: Unit rows :math:`\hat A`, shape (m, nv).
            b: Offsets :math:`\hat b`, shape (m,).
            sigma: :math:`\Sigma`'s diagonal, shape (r,).
            c: Level 1's target, shape (r,).
            xi_p: Level 2's target, shape (nv,).
            labels: The rows' labels, length m (the warm start's key).
            warm: Start from the previous face's labels.

        Returns:
            ``(xi, face)``: daqp's answer, shape (nv,), and the indices of the
            rows it ended with active, increasing; or ``None`` when daqp
            failed (infeasible rows, cycling, a limit).
        """
        m, nv = A.shape
        r = sigma.shape[0]
        if m == 0:
            self.warm, self.iterations = False, 0
            xi = np.array(xi_p, dtype=np.float64)
            xi[:r] = c / sigma
            return xi, np.zeros(0, dtype=np.intp)
        top = float(sigma[0]) if r else 1.0
        eps = REGULARISATION * top * top
        if (m, nv) != (self._m, self._nv):
            self._H, self._upper = np.zeros((nv, nv)), np.full(m, _INF)
        H = self._H
        H.flat[:: nv + 1] = eps
        H.flat[: r * (nv + 1) : nv + 1] += sigma * sigma
        f = -eps * xi_p
        f[:r] -= sigma * c
        sense = np.zeros(m, dtype=np.int32)
        self.warm = False
        if warm and self._face.size:
            if labels == self._labels:
                sense[self._face] = ACTIVE_AT_LOWER
                self.warm = True
            else:
                previous = {self._labels[i] for i in self._face.tolist()}
                for i, label in enumerate(labels):
                    if label in previous:
                        sense[i] = ACTIVE_AT_LOWER
                        self.warm = True
        A = np.ascontiguousarray(A)
        if (m, nv) != (self._m, self._nv):
            exitflag = self._model.setup(H, f, A, self._upper, b, sense)[0]
            self._model.settings = {"primal_tol": PRIMAL_TOL}
            self._m, self._nv = m, nv
        else:
            exitflag = self._model.update(H, f, A, self._upper, b, sense)
        if exitflag < 0:
            self._m = -1  # set up again next time
            return None
        xi, _, exitflag, info = self._model.solve()
        self.iterations = int(info["iterations"])
        if exitflag < 1:
            return None
        face = np.flatnonzero(info["lam"])
        # the next proposal starts from daqp's own face of this one (daqp's,
        # not the certified answer's: the merged QP's face can differ from the
        # lexicographic one, and a start on the certified face made daqp take
        # it apart, measured: 5 iterations instead of 1 on most UR5 contact
        # ticks); its labels are looked up only when the rows change
        self._labels, self._face = labels, face
        return xi, face
