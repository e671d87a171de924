r"""Planes of R^3 on Python floats: the points where two or three of them meet.

The enumeration's candidates (:mod:`qpslide.methods.enumeration`) and the
batch's shared plans (:mod:`qpslide.batch`) use these formulas; for unit rows
:math:`\hat a_i^T x = \hat b_i`:

* the point of the line of planes ``i, j`` closest to the origin, with
  :math:`d = \hat a_i \times \hat a_j`,
  :math:`p_0 = (\hat b_i\,(\hat a_j \times d) + \hat b_j\,(d \times \hat a_i))
  / \|d\|^2`;
* the vertex of planes ``i, j, k`` by Cramer's rule,
  :math:`x = (\hat b_i\,(a_j \times a_k) + \hat b_j\,(a_k \times a_i) +
  \hat b_k\,(a_i \times a_j)) / \det`, :math:`\det = a_i \cdot (a_j \times a_k)`.

Written on Python floats with the products spelled out: at the enumeration's
sizes numpy's per-call overhead dominates (``np.cross`` alone costs ~35 us).
"""

from __future__ import annotations

from collections.abc import Sequence

#: Cross-product norm below which two unit normals are treated as parallel.
PARALLEL = 1e-12
#: Triple product below which three unit normals are treated as dependent.
DEPENDENT = 1e-12

Vector = tuple[float, ...]


def dot(a: Sequence[float], b: Sequence[float]) -> float:
    """The dot product of two 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Sequence[float], b: Sequence[float]) -> Vector:
    """The cross product ``a x b`` of two 3-vectors."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def line_point(
    a: Sequence[float],
    b: Sequence[float],
    bi: float,
    bj: float,
    d: Sequence[float],
    dd: float,
) -> Vector:
    r"""The point of both planes closest to the origin, :math:`p_0` above.

    Args:
        a: The unit normal of plane ``i``, 3 floats.
        b: The unit normal of plane ``j``, 3 floats.
        bi: Its unit offset.
        bj: Its unit offset.
        d: :math:`a \times b`, 3 floats (not parallel: :math:`\|d\| \ge`
            :data:`PARALLEL`).
        dd: :math:`\|d\|^2`.

    Returns:
        :math:`p_0`, 3 floats; the origin when both offsets are 0.
    """
    if bi == 0.0 and bj == 0.0:
        return (0.0, 0.0, 0.0)
    dx, dy, dz = d
    ax, ay, az = a
    bx, by, bz = b
    return (
        (bi * (by * dz - bz * dy) + bj * (dy * az - dz * ay)) / dd,
        (bi * (bz * dx - bx * dz) + bj * (dz * ax - dx * az)) / dd,
        (bi * (bx * dy - by * dx) + bj * (dx * ay - dy * ax)) / dd,
    )


def vertex(
    a: Sequence[float],
    b: Sequence[float],
    c: Sequence[float],
    oa: float,
    ob: float,
    oc: float,
) -> Vector | None:
    r"""The point of three planes (Cramer's rule above).

    Args:
        a: Unit normal, 3 floats.
        b: Unit normal, 3 floats.
        c: Unit normal, 3 floats.
        oa: Offset of the plane of ``a``.
        ob: Offset of the plane of ``b``.
        oc: Offset of the plane of ``c``.

    Returns:
        The vertex, 3 floats, or ``None`` when the normals are dependent
        (:math:`|\det| <` :data:`DEPENDENT`).
    """
    bc = cross(b, c)
    det = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]
    if abs(det) < DEPENDENT:
        return None
    ca, ab = cross(c, a), cross(a, b)
    return (
        (oa * bc[0] + ob * ca[0] + oc * ab[0]) / det,
        (oa * bc[1] + ob * ca[1] + oc * ab[1]) / det,
        (oa * bc[2] + ob * ca[2] + oc * ab[2]) / det,
    )
