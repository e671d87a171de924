"""The result of one joint-space sliding computation: the joint velocity and why."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qpslide.methods.joint_certificate import JointCertificate
from qpslide.result import Result


@dataclass(frozen=True)
class JointResult(Result):
    r"""The joint-space call's :class:`~qpslide.result.Result`: the joint velocity too.

    What it adds to the common contract: ``qdot``, the certificate's type
    (:class:`~qpslide.methods.joint_certificate.JointCertificate`), the scale
    and the task tolerance's fields. ``modified`` and ``removed`` are the
    base's.

    Attributes:
        qdot: :math:`\dot q^*` [rad/s], shape (nv,): level 2's answer (see
            :mod:`qpslide.joint_problem`).
        velocity: The task velocity it produces, :math:`v_m = J \dot q^*`,
            shape (k,), unit of ``v_user``.
        v_user: The task velocity asked for, shape (k,).
        active: Indices of the rows tight at ``qdot`` (slack within
            ``ACTIVE_RTOL * s``), increasing.
        active_labels: Their labels.
        method: ``"face"``, ``"active_set"`` or ``"qp"`` (the method asked
            for); ``"enumeration"`` or ``"paper"`` when the 3-D stack answered
            a task-space problem (:attr:`JointProblem.task_space
            <qpslide.joint_problem.JointProblem.task_space>`).
        solver: The QP backend asked for (``None`` with ``"active_set"``).
        certificate: The check the answer passed
            (:class:`~qpslide.methods.joint_certificate.JointCertificate`);
            when the task tolerance acted, the exact answer's (``exact_qdot``:
            its level 1 certifies ``exact_velocity``; its level 2 may have
            been too thin to certify, ``accepted`` False), the tolerant answer
            having passed its own check
            (:mod:`qpslide.joint_sliding.task_tolerance`); ``None`` when the
            3-D enumeration or the paper's rule answered (exact by
            construction, gated by :func:`qpslide.solve`).
        relaxation: How much each row's offset was lowered, shape (m,), unit of
            the offsets: zeros unless the rows were infeasible and
            ``on_infeasible="least_violation"`` (only positive offsets are ever
            lowered).
        fallback: True when the route asked for (``"face"``, ``"qp"``) did not
            produce a certified answer (its solver failed, or its answer was
            rejected) and the exact active-set method answered instead.
        fallback_reason: Why, when ``fallback`` is True.
        scale: The problem's velocity scale ``s`` [rad/s] of the tolerance
            contract (:mod:`qpslide.joint_sliding`).
        exact_velocity: The exact sliding velocity :math:`v_m`, shape (k,),
            when the task tolerance acted (``velocity`` is then within
            :math:`\delta` of it in every W-weighted component,
            :mod:`qpslide.joint_sliding.task_tolerance`); ``None`` when
            ``velocity`` is :math:`v_m` itself.
        exact_qdot: The exact answer's joint velocity [rad/s], shape (nv,),
            when the task tolerance acted (``None`` otherwise): the one
            ``certificate`` certified.
        task_deviation: :math:`\max_j |w_j^{1/2} (v - v_m)_j|` [m/s] of the
            executed ``velocity`` (0 when the tolerance did not act).
        tolerance_note: Why the tolerance did not act on a sliver (the
            tolerant answer failed its check, so the exact one was kept);
            empty otherwise.
    """

    qdot: np.ndarray
    velocity: np.ndarray
    v_user: np.ndarray
    active: tuple[int, ...]
    active_labels: tuple[str, ...]
    method: str
    solver: str | None
    certificate: JointCertificate | None
    relaxation: np.ndarray
    fallback: bool = False
    fallback_reason: str = ""
    scale: float = 0.0
    exact_velocity: np.ndarray | None = None
    exact_qdot: np.ndarray | None = None
    task_deviation: float = 0.0
    tolerance_note: str = ""

    @property
    def tolerant(self) -> bool:
        """True when the task tolerance acted (``exact_velocity`` is set)."""
        return self.exact_velocity is not None

    def __repr__(self) -> str:
        q = np.array2string(self.qdot, precision=6)
        v = np.array2string(self.velocity, precision=6)
        return (
            f"JointResult(qdot={q}, velocity={v}, active={list(self.active_labels)}, "
            f"method={self.method!r}, solver={self.solver!r}"
            + (", fallback=True" if self.fallback else "")
            + (f", task_deviation={self.task_deviation:.3g}" if self.tolerant else "")
            + ")"
        )
