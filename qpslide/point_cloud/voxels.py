r"""The voxel index of a point cloud: which cubes of side ``h`` hold enough points.

Space is cut into cubes of side ``h = resolution`` aligned with the world axes at
multiples of ``h``: voxel ``k = (i, j, l)`` (integers) is the closed box
``[k h, (k + 1) h]`` and holds the points ``p`` with ``floor(p / h) = k``; it is
occupied when it holds at least ``min_points`` points. :class:`_Voxels` keeps the
occupied voxels sorted by an integer code, so that a voxel's presence is one
binary search (:mod:`qpslide.proximity.clouds`'s lookups). :func:`voxel_gap` is
how far a voxel's box reaches beyond the points it holds.
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.checks import number, read_only
from qpslide.errors import InvalidInputError

#: Grids of up to this many cells per point count the points with
#: ``np.bincount`` (linear in the cells); others sort (``np.unique``). Measured,
#: median ms, bincount / unique: 300k points in 1e6 cells 0.9 / 2.3, in 4e6
#: 13 / 1.6; 120k in 1e6 0.65 / 0.61; 50k in 1e6 0.9 / 0.2.
_BINCOUNT_CELLS_PER_POINT = 8
#: At most this many voxels along one axis: the codes stay far below 2**63.
_MAX_AXIS = 1 << 20


class _Voxels:
    """The occupied voxels of some points, sorted by their code (see below).

    ``code = ((i - lo_i) D_j + (j - lo_j)) D_l + (l - lo_l)`` with ``lo`` the
    smallest key minus 1 and ``D`` the grid's size plus 2 along each axis: the
    face neighbours of every occupied voxel have codes too (for
    :mod:`qpslide.proximity.clouds`'s lookups).
    """

    __slots__ = ("centers", "codes", "counts", "dims", "keys", "low")

    def __init__(
        self,
        columns: tuple[np.ndarray, np.ndarray, np.ndarray],
        resolution: float,
        min_points: int,
    ) -> None:
        """Voxelise the points' coordinate columns ``(x, y, z)``, each (N,) [m].

        Columns, not an (N, 3) array: numpy's reductions and arithmetic on
        1-D arrays are several times faster (a 640 x 480 frame: ~10 ms less),
        strided views of an (N, 3) array's columns nearly as fast as contiguous
        ones (300k points: 14.6 against 13.8 ms, measured once).
        """
        if not len(columns[0]):
            self.keys = read_only(np.zeros((0, 3), dtype=np.int64))
            self.codes = self.counts = read_only(np.zeros(0, dtype=np.int64))
            self.low, self.dims = (
                read_only(np.zeros(3, np.int64)),
                read_only(np.ones(3, np.int64)),
            )
            self.centers = read_only(np.zeros((0, 3)))
            return
        keys = [np.floor(c / resolution).astype(np.int64) for c in columns]
        low = np.array([int(k.min()) - 1 for k in keys])
        dims = np.array([int(k.max()) for k in keys]) - low + 2
        if (dims > _MAX_AXIS).any():
            raise InvalidInputError(
                "points",
                f"the points span {dims.max() * resolution:.3g} m along an axis, "
                f"more than {_MAX_AXIS} voxels of {resolution} m: crop them to the "
                "workspace (from_depth's max_range) or use a coarser resolution",
            )
        codes = keys[0] - low[0]
        for k in (1, 2):
            codes *= dims[k]
            codes += keys[k] - low[k]
        total = int(dims[0] * dims[1] * dims[2])
        if total <= _BINCOUNT_CELLS_PER_POINT * len(codes):
            per_cell = np.bincount(codes, minlength=total)
            occupied = np.flatnonzero(per_cell >= min_points)
            counts = per_cell[occupied]
        else:
            occupied, counts = np.unique(codes, return_counts=True)
            keep = counts >= min_points
            occupied, counts = occupied[keep], counts[keep]
        plane = dims[1] * dims[2]
        self.keys = read_only(
            np.column_stack(
                (occupied // plane, (occupied // dims[2]) % dims[1], occupied % dims[2])
            )
            + low
        )
        self.centers = read_only((self.keys + 0.5) * resolution)
        self.codes = read_only(occupied)
        self.counts = read_only(counts)
        self.low, self.dims = read_only(low), read_only(dims)

    def code(self, keys: np.ndarray) -> np.ndarray:
        """Codes of integer keys, shape (..., 3) -> (...); keys inside the grid."""
        local = keys - self.low
        return (local[..., 0] * self.dims[1] + local[..., 1]) * self.dims[2] + local[
            ..., 2
        ]

    def occupied(self, keys: np.ndarray) -> np.ndarray:
        """True where a key is an occupied voxel, shape (..., 3) -> (...).

        The keys may lie one voxel outside the occupied extent (the grid's pad).
        """
        codes = self.code(keys)
        at = np.searchsorted(self.codes, codes)
        at = np.minimum(at, len(self.codes) - 1)
        return self.codes[at] == codes


def voxel_gap(resolution: float) -> float:
    """The largest distance [m] from a sensed point to its voxel's far corner.

    ``resolution * sqrt(3)``: how much nearer than the points the cloud's
    obstacle may be (module docstring).
    """
    return number("resolution", resolution, "m") * math.sqrt(3.0)
