r"""Obstacles, protection zones and self-collision as end-effector rows (eq. 8).

For a proximity record (see :mod:`qpslide.proximity`) between a link and another
object, with witness point :math:`P` on the link, unit normal :math:`n` (base
frame, from the other object toward the link) and signed distance :math:`d`
[m], the distance changes to first order as

.. math::  \dot d = n^T (v_P - v_{P'}),

:math:`P'` the witness point on the other object. Obstacles and zones are fixed
(:math:`v_{P'} = 0`); for self-collision :math:`P'` is on the second link. With
:math:`v_P = J_P \dot\theta` (:math:`J_P` the point Jacobian, shape (3, nv)) and
:math:`\dot\theta = J^{-1} v` (end-effector velocity :math:`v` [m/s]):

.. math::  \dot d = a^T v, \qquad a = (J_P J^{-1})^T n \quad \text{(eq. 8)},
           \qquad a = ((J_P - J_{P'}) J^{-1})^T n \quad \text{(self)}.

The row is :math:`a^T v \ge b(d)` with :math:`b` from the
:class:`~qpslide.limitations.activation.Activation` (``a`` dimensionless,
``b`` [m/s]).

Immobile points. A point of a link that no joint moves (the base capsule) has
:math:`J_P = 0`, so :math:`a = 0`: no end-effector velocity changes its
distance and the row is dropped (:class:`~qpslide.limitations.Rows`). If it was
violated (:math:`b > 0`, e.g. the base capsule, which reaches 2.3 cm below the
base plane on the JACO, against a floor zone at z = 0) the violation is
unavoidable and its label is reported in ``Rows.unavoidable``: exclude such pairs
with ``ignore`` (e.g. ``ignore=[("j2s6s200_link_base", "*")]``).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.kinematics import KinematicState
from qpslide.limitations import Rows, TickInput
from qpslide.limitations.activation import Activation
from qpslide.robot import Robot


def contact_label(kind: str, link: str, other: str) -> str:
    """Label of a contact row: ``"obstacle box0 @ link"``, ``"self a/b"`` ..."""
    if kind == "self":
        return f"self {link}/{other}"
    return f"{kind} {other} @ {link}"


class ContactLimitation:
    """Rows of every proximity record of the tick (obstacles, zones, self pairs).

    Args:
        robot: The robot whose capsules the records name.
        activation: The offset rule; its ``detection_distance`` should be the one
            the proximity step used (records farther away are ignored anyway).
        ignore: ``(link, other)`` pairs whose records are skipped; ``other`` may
            be ``"*"`` (every obstacle, zone and self partner of ``link``).

    Raises:
        InvalidInputError: ``ignore`` names a link that is not a capsule.
    """

    def __init__(
        self,
        robot: Robot,
        activation: Activation,
        ignore: Iterable[tuple[str, str]] = (),
    ) -> None:
        self.activation = activation
        names = [c.name for c in robot.capsules]
        self._index = {name: i for i, name in enumerate(names)}
        pairs = set()
        for pair in ignore:
            try:
                link, other = pair
            except (TypeError, ValueError):
                raise InvalidInputError(
                    "ignore", f"expected (link, other) pairs, got {pair!r}"
                ) from None
            if link not in self._index:
                raise InvalidInputError(
                    "ignore", f"{link!r} is not a capsule of {robot.name!r}: {names}"
                )
            pairs.add((str(link), str(other)))
        self.ignore = frozenset(pairs)
        self._ignored_links = frozenset(lk for lk, other in pairs if other == "*")
        # (kind, link, other) -> (capsule, other capsule or None, label)
        self._pairs: dict[tuple[str, str, str], tuple[int, int | None, str]] = {}

    def skips(self, link: str, other: str, kind: str = "") -> bool:
        """True when records of ``link`` against ``other`` are ignored.

        A self pair (``kind="self"``) is one pair whichever capsule a record
        names first: ``(a, "*")`` and ``(a, b)`` also skip the record of ``b``
        against ``a``.
        """
        ignored = self._ignored_links
        if link in ignored or (link, other) in self.ignore:
            return True
        return kind == "self" and (other in ignored or (other, link) in self.ignore)

    def _pair(self, kind: str, link: str, other: str) -> tuple[int, int | None, str]:
        """``(capsule, other capsule or None, label)`` of a record (kept).

        Raises:
            InvalidInputError: ``link`` (or a self pair's ``other``) is not a
                capsule of the robot.
        """
        key = (kind, link, other)
        pair = self._pairs.get(key)
        if pair is None:
            try:
                c = self._index[link]
                c_other = self._index[other] if kind == "self" else None
            except KeyError as err:
                raise InvalidInputError(
                    "proximities", f"record names {err} which is not a robot capsule"
                ) from None
            pair = self._pairs[key] = (c, c_other, contact_label(kind, link, other))
        return pair

    def rows(self, tick: TickInput) -> Rows:
        """One row per record with ``distance < detection_distance`` (eq. 8).

        Args:
            tick: The tick's kinematics, :math:`J^{-1}` and proximity records.

        Returns:
            The rows, in the order of the records.

        Raises:
            InvalidInputError: A record names a link that is not a capsule.
        """
        d_i = self.activation.detection_distance
        records = [p for p in tick.proximities if p.distance < d_i]
        if self.ignore:
            records = [p for p in records if not self.skips(p.link, p.other, p.kind)]
        if not records:
            return Rows.empty()
        pairs = [self._pair(p.kind, p.link, p.other) for p in records]
        labels = [label for _, _, label in pairs]
        state, offset, dt = tick.state, self.activation.offset, tick.dt
        if isinstance(state, KinematicState):
            # Python floats: a = (n^T J_P) J^{-1}, J_P from data.J (the numpy
            # calls would cost more than the arithmetic at these sizes).
            inverse = tick.jacobian_inverse_rows  # nv rows of 3
            jacobian = state.normal_jacobian
            normals, offsets = [], []
            for (c, c_other, _), p in zip(pairs, records, strict=True):
                coords = p.coordinates
                n = coords[6:]
                w = jacobian(c, coords[:3], n)
                if c_other is not None:  # minus the other capsule's point velocity
                    other = jacobian(c_other, coords[3:6], n)
                    w = [x - y for x, y in zip(w, other, strict=True)]
                ax = ay = az = 0.0
                for wk, (r0, r1, r2) in zip(w, inverse, strict=True):
                    ax += wk * r0
                    ay += wk * r1
                    az += wk * r2
                normals.append((ax, ay, az))
                offsets.append(offset(p.distance, dt))
            return Rows.of_floats(normals, offsets, labels)
        idx = [c for c, _, _ in pairs]
        selves = [k for k, (_, c_other, _) in enumerate(pairs) if c_other is not None]
        stack = np.array([(p.point, p.normal) for p in records])  # (m, 2, 3)
        jac = state.capsule_point_jacobians(idx, stack[:, 0])  # (m, 3, nv)
        if selves:
            others = np.array([records[k].other_point for k in selves])
            other_idx = [pairs[k][1] for k in selves]
            jac[selves] -= state.capsule_point_jacobians(other_idx, others)
        w = np.matmul(stack[:, 1:2], jac)[:, 0]  # n^T J_P, (m, nv)
        a = w @ tick.jacobian_inverse  # (m, 3)
        b = np.array([offset(p.distance, dt) for p in records])
        return Rows.build(a, b, labels)


__all__ = ["ContactLimitation", "contact_label"]
