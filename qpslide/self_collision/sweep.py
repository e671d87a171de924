r"""The self-pair sweep: which capsule pairs are checked, decided on the joint space.

``samples`` configurations uniform within the joint limits, plus home; the
capsule gap of every pair at each; each pair kept or dropped with its reason
(:data:`REASONS`, the package's docstring).
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from qpslide.capsule import Capsule
from qpslide.errors import ModelError
from qpslide.frames import frame_id
from qpslide.self_collision.allowances import ALLOWED_GAPS, MeshDistance, _allowed_gap
from qpslide.self_collision.gaps import (
    _limits,
    capsule_gaps,
    joint_angles,
    refined_closest,
)

SWEEP_SAMPLES = 3000
"""Configurations of the joint-space sweep (plus home)."""
SWEEP_SEED = 0
"""Seed of the sweep's random generator (the pairs are reproducible)."""
SWEEP_CLEARANCE = 0.05
"""[m] A pair never closer than this in the sweep is dropped: the controller's
default detection distance (``qpslide.scene.DETECTION_DISTANCE``)."""
SWEEP_SAFETY = 0.01
"""[m] A pair closer than this at every sample could never satisfy a row: the
controller's default safety distance."""
INSEPARABLE_SHARE = 0.5
"""A pair of links that are not adjacent is "inseparable" when its capsules are
closer than the safety distance at this share of the samples or more."""
REFINE_STARTS = 3
"""Samples each smallest gap's local search starts from (the pair's nearest)."""
REASONS = (
    "same body",
    "never",
    "adjacent",
    "adjacent apart",
    "never binds",
    "inseparable",
)
"""Why a pair is left out (module docstring, in order)."""


@dataclass(frozen=True)
class PairSelection:
    """The self-collision pairs of a robot's capsules and those left out.

    Attributes:
        pairs: Capsule name pairs to check, in capsule order.
        dropped: Each pair left out → why, one of :data:`REASONS`.
        closest: Each pair of two bodies → its smallest capsule gap in the
            sweep [m] (negative: the capsules overlap).
        farthest: Each pair of two bodies → its largest gap in the sweep [m].
        srdf_kept: Pairs an SRDF disables that the sweep keeps (``()``
            without an SRDF).
        allowances: Kept inseparable pairs → their allowance [m] (module
            docstring): the row keeps their capsule gap at least the safety
            distance minus it (the second capsule thinner by it, for that pair
            only).
        source: ``"sweep"``.
    """

    pairs: tuple[tuple[str, str], ...]
    dropped: dict[tuple[str, str], str] = field(default_factory=dict)
    closest: dict[tuple[str, str], float] = field(default_factory=dict)
    farthest: dict[tuple[str, str], float] = field(default_factory=dict)
    srdf_kept: tuple[tuple[str, str], ...] = ()
    allowances: dict[tuple[str, str], float] = field(default_factory=dict)
    source: str = "sweep"

    @property
    def unprotected(self) -> tuple[tuple[str, str], ...]:
        """Pairs of links that are not adjacent and that no row protects.

        Those dropped as ``"inseparable"``: their capsules are always within
        the safety distance, so their meshes are kept apart (or not) by the
        arm's design alone.
        """
        return tuple(p for p, why in self.dropped.items() if why == "inseparable")


def srdf_disabled_pairs(srdf_path: str | Path) -> frozenset[frozenset[str]]:
    """The ``<disable_collisions link1=... link2=...>`` pairs of an SRDF.

    Raises:
        ModelError: The file is missing or not XML.
    """
    path = Path(srdf_path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise ModelError(f"could not read SRDF {str(path)!r}: {e}") from e
    return frozenset(
        frozenset((d.get("link1", ""), d.get("link2", "")))
        for d in root.iter("disable_collisions")
    )


def self_collision_pairs(
    model: pin.Model,
    capsules: Sequence[Capsule],
    home: np.ndarray,
    *,
    disabled: frozenset[frozenset[str]] | None = None,
    samples: int = SWEEP_SAMPLES,
    seed: int = SWEEP_SEED,
    clearance: float = SWEEP_CLEARANCE,
    safety: float = SWEEP_SAFETY,
    meshes: MeshDistance | None = None,
) -> PairSelection:
    """The capsule pairs to check for self-collision (module docstring).

    Args:
        model: The robot's model; each capsule is named after one of its frames
            and expressed in that frame's parent joint frame.
        capsules: The link capsules.
        home: The home configuration, swept with the samples. Shape (nq,).
        disabled: An SRDF's disabled pairs (:func:`srdf_disabled_pairs`), read
            for :attr:`PairSelection.srdf_kept` only; None: no SRDF.
        samples: Sweep size.
        seed: Sweep seed.
        clearance: [m] A pair never closer than this is dropped (``"never"``).
        safety: [m] The safety distance the rows would keep (``"adjacent"``,
            ``"adjacent apart"``, ``"inseparable"``).
        meshes: The links' mesh distance (:class:`LinkMeshes`), which judges
            an inseparable pair's allowance; None: no allowance, every
            inseparable pair is left out.

    Returns:
        The selection.
    """
    joints = [model.frames[frame_id(model, c.name)].parentJoint for c in capsules]
    dropped: dict[tuple[str, str], str] = {}
    candidates = []
    for (i, ja), (j, jb) in itertools.combinations(enumerate(joints), 2):
        if ja == jb:
            dropped[(capsules[i].name, capsules[j].name)] = "same body"
        else:
            candidates.append((i, j))
    angles = np.vstack(
        (
            joint_angles(model, home)[None, :],
            _samples(model, np.random.default_rng(seed), samples),
        )
    )
    gaps = capsule_gaps(model, capsules, joints, angles, candidates)
    within = (gaps < safety).mean(axis=0)
    closest, farthest = gaps.min(axis=0), gaps.max(axis=0)
    # the decisions resting on a smallest gap: refine it by a local search
    # from each pair's nearest samples (the Panda's link0 / link4: 57.8 mm in
    # the samples, in contact in a sliver of joints 2 and 4)
    adjacent = np.array(
        [
            model.parents[joints[i]] == joints[j]
            or model.parents[joints[j]] == joints[i]
            for i, j in candidates
        ],
        bool,
    ).reshape(-1)
    check = np.flatnonzero(
        (closest >= clearance)
        | (adjacent & (closest >= safety))
        | (~adjacent & (within >= INSEPARABLE_SHARE) & (closest >= ALLOWED_GAPS[-1]))
    )
    if check.size:
        nearest = np.argsort(gaps[:, check], axis=0)[:REFINE_STARTS].T
        refined, _ = refined_closest(
            model, capsules, joints, angles[nearest], [candidates[k] for k in check]
        )
        closest[check] = np.minimum(closest[check], refined)
    pairs, near, far, allowances = [], {}, {}, {}
    for column, ((i, j), low, high, share) in enumerate(
        zip(candidates, closest, farthest, within, strict=True)
    ):
        key = (capsules[i].name, capsules[j].name)
        near[key], far[key] = float(low), float(high)
        if low >= clearance:
            dropped[key] = "never"
        elif adjacent[column] and high < safety:
            dropped[key] = "adjacent"
        elif adjacent[column] and low >= safety:
            dropped[key] = "adjacent apart"
        elif not adjacent[column] and share >= INSEPARABLE_SHARE:
            allowed = None
            if meshes is not None:
                allowed = _allowed_gap(
                    gaps[:, column],
                    angles,
                    key,
                    capsules[j],
                    meshes,
                    safety,
                    INSEPARABLE_SHARE,
                )
            if allowed is None:
                dropped[key] = "inseparable"
            elif low >= allowed:
                dropped[key] = "never binds"
            else:
                pairs.append(key)
                allowances[key] = safety - allowed
        else:
            pairs.append(key)
    srdf_kept = tuple(p for p in pairs if disabled and frozenset(p) in disabled)
    return PairSelection(tuple(pairs), dropped, near, far, srdf_kept, allowances)


def _samples(model: pin.Model, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` joint-angle vectors uniform within the limits. Shape (n, nv)."""
    lo, hi = _limits(model)
    return rng.uniform(lo, hi, (n, model.nv))
