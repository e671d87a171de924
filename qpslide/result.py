"""The result of one sliding computation: the velocity and what shaped it.

:class:`Result` is what every sliding answer says, in any dimension: the task
velocity sent on, the one asked for, the rows that shaped it and how it was
obtained. :class:`SlidingResult` is the 3-D call's (:func:`qpslide.solve` on
rows over the velocity itself), :class:`~qpslide.joint_result.JointResult` the
joint-space call's (:func:`qpslide.solve_joint`), which adds the joint velocity.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from qpslide.methods.certificate import Certificate

if TYPE_CHECKING:
    from qpslide.methods.joint_certificate import JointCertificate


class Result:
    r"""What every sliding answer says, whatever its dimension (immutable).

    The answer to :math:`\min \|J \dot q - v_u\|_W^2` s.t. :math:`G \dot q
    \ge h` (:mod:`qpslide.joint_problem`; the 3-D problem of
    :func:`qpslide.solve` is its case :math:`J = I`, :math:`W = I`). The two
    subclasses keep their own storage (``SlidingResult`` builds its
    diagnostics when read, ``JointResult`` is a frozen dataclass); this class
    names the attributes both have, and derives ``modified`` and ``removed``.

    Attributes:
        velocity: The task velocity sent on, :math:`v_m`, shape (k,), unit of
            ``v_user`` (for the end-effector: [m/s] in the base frame).
        v_user: The task velocity asked for, :math:`v_u`, shape (k,).
        active: Indices of the rows tight at the answer (slack within
            ``ACTIVE_RTOL * s``, :mod:`qpslide.sliding`), increasing.
        active_labels: Their labels.
        method: The method that was asked for (``"enumeration"``, ``"face"``,
            ``"active_set"``, ``"qp"``, ...).
        solver: The QP backend asked for (``None`` for the other methods).
        certificate: The check the answer passed, or ``None`` where the
            method is exact by construction (the enumeration): a
            :class:`~qpslide.methods.certificate.Certificate` in 3-D, a
            :class:`~qpslide.methods.joint_certificate.JointCertificate` in
            joint space.
        fallback: True when the route asked for did not produce a certified
            answer and an exact method answered instead.
        fallback_reason: Why, when ``fallback`` is True (else empty).
        relaxation: How much each row's offset was lowered, shape (m,), unit
            of the offsets, with ``on_infeasible="least_violation"`` on an
            infeasible set; when nothing was lowered ``SlidingResult`` gives
            ``None`` and ``JointResult`` zeros.
        modified: True when ``velocity`` differs from ``v_user``.
        removed: ``v_user - velocity``, shape (k,).
    """

    __slots__ = ()

    velocity: np.ndarray
    v_user: np.ndarray
    active: tuple[int, ...]
    active_labels: tuple[str, ...]
    method: str
    solver: str | None
    certificate: Certificate | JointCertificate | None
    fallback: bool
    fallback_reason: str
    relaxation: np.ndarray | None

    @property
    def modified(self) -> bool:
        """True when the task velocity differs from the user's."""
        return bool(np.any(self.velocity != self.v_user))

    @property
    def removed(self) -> np.ndarray:
        """The part of the user's velocity that was removed, ``v_user - velocity``."""
        return self.v_user - self.velocity


class SlidingResult(Result):
    """The 3-D call's :class:`Result`: the sliding velocity and how it was obtained.

    Immutable. The answer (``velocity``) is built with the result; what describes it
    (``v_user`` as an array, ``active_labels``, ``modified``) is derived from
    what the solve already had, when it is first read: most callers of the
    one-shot calls read the velocity only, and at the paper's sizes building
    those diagnostics cost as much as the projection itself.

    Args:
        velocity: The velocity sent on, shape (n,).
        v_user: The velocity asked for, shape (n,) (an array, or a sequence of
            floats that is copied into one when first read; it is not kept
            by reference when it is a list).
        active: Indices of the rows tight at ``velocity``, in increasing order.
        active_labels: Their labels; ``None`` to name them from ``labels``
            when read.
        method: ``"enumeration"``, ``"qp"``, ``"paper"`` or ``"sequential"``.
        solver: The QP backend asked for (``None`` for other methods).
        modified: Whether ``velocity`` differs from ``v_user``; ``None`` to
            compare them when read.
        certificate: For ``method="qp"``, the check of the backend's answer.
        fallback: Whether the enumeration answered instead of the backend;
            ``None`` for "when ``fallback_reason`` is not empty".
        fallback_reason: Why, when it did.
        relaxation: See the attribute.
        labels: The labels of every row of the problem, indexed by
            ``active`` (with ``active_labels=None``).

    Attributes:
        velocity: The velocity sent on, shape (n,), unit of ``v_user``.
        v_user: The velocity asked for, shape (n,).
        active: Indices of the rows tight at ``velocity`` (slack within the
            active tolerance), in increasing order.
        active_labels: Their labels.
        method: ``"enumeration"``, ``"qp"``, ``"paper"`` or ``"sequential"``.
        solver: The QP backend asked for (``None`` for other methods).
        modified: True when ``velocity`` differs from ``v_user``.
        certificate: For ``method="qp"``: the check the backend's answer went
            through (residuals, distance to the certified optimum); else ``None``.
        fallback: True when the backend's answer was rejected (or the backend
            failed) and the exact enumeration answered instead.
        fallback_reason: Why, when ``fallback`` is True.
        relaxation: With ``on_infeasible="least_violation"`` on an infeasible set:
            how much each row's offset was lowered, shape (m,), unit of the
            offsets (the rows' own scale); ``None`` when no relaxation was needed.
    """

    __slots__ = (
        "_active",
        "_active_labels",
        "_certificate",
        "_fallback",
        "_fallback_reason",
        "_labels",
        "_method",
        "_modified",
        "_relaxation",
        "_solver",
        "_v_user",
        "_velocity",
    )

    def __init__(
        self,
        velocity: np.ndarray,
        v_user: np.ndarray | Sequence[float],
        active: Sequence[int],
        active_labels: Sequence[str] | None,
        method: str,
        solver: str | None = None,
        modified: bool | None = None,
        certificate: Certificate | None = None,
        fallback: bool | None = None,
        fallback_reason: str = "",
        relaxation: np.ndarray | None = None,
        *,
        labels: Sequence[str] = (),
    ) -> None:
        self._velocity = velocity
        self._v_user = v_user if type(v_user) is not list else tuple(v_user)
        self._active = active
        self._active_labels = None if active_labels is None else tuple(active_labels)
        self._labels = labels
        self._method = method
        self._solver = solver
        self._modified = modified
        self._certificate = certificate
        self._fallback = fallback
        self._fallback_reason = fallback_reason
        self._relaxation = relaxation

    @property
    def velocity(self) -> np.ndarray:
        """The velocity sent on, shape (n,)."""
        return self._velocity

    @property
    def v_user(self) -> np.ndarray:
        """The velocity asked for, shape (n,)."""
        v = self._v_user
        if type(v) is not np.ndarray:
            v = self._v_user = np.array(v, dtype=np.float64)
        return v

    @property
    def active(self) -> tuple[int, ...]:
        """Indices of the rows tight at ``velocity``, in increasing order."""
        active = self._active
        if type(active) is not tuple:
            active = self._active = tuple(active)
        return active

    @property
    def active_labels(self) -> tuple[str, ...]:
        """The labels of the active rows."""
        names = self._active_labels
        if names is None:
            labels = self._labels
            names = self._active_labels = tuple([labels[i] for i in self.active])
        return names

    @property
    def method(self) -> str:
        """``"enumeration"``, ``"qp"``, ``"paper"`` or ``"sequential"``."""
        return self._method

    @property
    def solver(self) -> str | None:
        """The QP backend asked for (``None`` for other methods)."""
        return self._solver

    @property
    def modified(self) -> bool:
        """True when ``velocity`` differs from ``v_user``."""
        modified = self._modified
        if modified is None:
            # on Python floats: np.any(velocity != v_user) cost ~4 us more
            v = self._v_user
            user = v.tolist() if type(v) is np.ndarray else list(v)
            modified = self._modified = self._velocity.tolist() != user
        return modified

    @property
    def certificate(self) -> Certificate | None:
        """The certificate of a QP backend's answer (``method="qp"``), or None."""
        return self._certificate

    @property
    def fallback(self) -> bool:
        """True when the exact enumeration answered instead of the backend."""
        fallback = self._fallback
        return bool(self._fallback_reason) if fallback is None else fallback

    @property
    def fallback_reason(self) -> str:
        """Why the backend's answer was replaced (empty when it was not)."""
        return self._fallback_reason

    @property
    def relaxation(self) -> np.ndarray | None:
        """How much each row's offset was lowered (least violation), or None."""
        return self._relaxation

    def __repr__(self) -> str:
        v = np.array2string(self.velocity, precision=6)
        return (
            f"SlidingResult(velocity={v}, active={list(self.active_labels)}, "
            f"method={self.method!r}, solver={self.solver!r}, modified={self.modified}"
            + (", fallback=True" if self.fallback else "")
            + ")"
        )
