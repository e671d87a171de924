"""Point clouds' proximity, now in :mod:`qpslide.proximity` (this name re-exports it).

The candidate voxels kept per capsule live in :mod:`qpslide.proximity.clouds`, the
exact capsule-voxel distances in :mod:`qpslide.proximity.voxel_distances`.
"""

from qpslide.proximity.clouds import BAND, CloudTracker, cloud_hits
from qpslide.proximity.voxel_distances import MAX_RECORDS, Hit, segment_box

__all__ = ["BAND", "MAX_RECORDS", "CloudTracker", "Hit", "cloud_hits", "segment_box"]
