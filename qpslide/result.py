"""The result of one sliding computation: the velocity and what shaped it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from qpslide.methods.certificate import Certificate


@dataclass(frozen=True)
class SlidingResult:
    """The sliding velocity and how it was obtained.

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

    velocity: np.ndarray
    v_user: np.ndarray
    active: tuple[int, ...]
    active_labels: tuple[str, ...]
    method: str
    solver: str | None
    modified: bool
    certificate: Certificate | None = None
    fallback: bool = False
    fallback_reason: str = ""
    relaxation: np.ndarray | None = field(default=None)

    @property
    def removed(self) -> np.ndarray:
        """The part of the user's velocity that was removed, ``v_user - velocity``."""
        return self.v_user - self.velocity

    def __repr__(self) -> str:
        v = np.array2string(self.velocity, precision=6)
        return (
            f"SlidingResult(velocity={v}, active={list(self.active_labels)}, "
            f"method={self.method!r}, solver={self.solver!r}, modified={self.modified}"
            + (", fallback=True" if self.fallback else "")
            + ")"
        )
