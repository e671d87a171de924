r"""The problem in the coordinates :math:`\dot q = u\,V \xi` of the package.

:class:`_Scaled` holds the unit rows in :math:`\xi` (shape (m, nv)), the
singular values :math:`\Sigma_1` (r,), :math:`c = U_1^T W^{1/2} v_u / u` (r,) and
:math:`\xi_p = V^T \dot q_p / u` (nv,); the two norms every route reads are here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qpslide.methods.active_set import norm


@dataclass(frozen=True)
class _Scaled:
    """The problem in the coordinates of :mod:`qpslide.joint_sliding`."""

    A: np.ndarray  # unit rows in xi, (m, nv)
    sigma: np.ndarray  # (r,)
    c: np.ndarray  # (r,)
    xi_p: np.ndarray  # (nv,)

    @property
    def r(self) -> int:
        return int(self.sigma.shape[0])

    @property
    def D(self) -> np.ndarray:  # noqa: N802 (the name in qpslide.joint_sliding)
        r""":math:`D = [\Sigma\ 0]`, shape (r, nv) (built when read)."""
        r, nv = self.sigma.shape[0], self.A.shape[1]
        D = np.zeros((r, nv))
        D[:, :r] = np.diag(self.sigma)
        return D


def _gradient_size(D: np.ndarray, c: np.ndarray, x: np.ndarray, size_x: float) -> float:
    """Scale of :math:`D^T(Dx - c)`: at least ``|D|^2 size_x`` (``|x| <~ size_x``)."""
    size = norm(D.T @ c) + norm(D.T @ (D @ x))
    return max(size, norm(D) ** 2 * size_x, 1e-300)


def _length(v: np.ndarray) -> float:
    """Euclidean norm, cheaply (``np.linalg.norm`` costs ~2 us more a call)."""
    return math.sqrt(float(np.vdot(v, v)))
