"""The moving links of a URDF with a body but no geometry: refused, unless named.

A link a joint moves that has a ``<visual>`` or a mass > 0 but nothing that
keeps it off obstacles is refused by :func:`~qpslide.robot.loading.load_robot`
unless it is listed in ``unprotected_links``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import pinocchio as pin

from qpslide import checks
from qpslide.capsule import Capsule
from qpslide.errors import ModelError
from qpslide.frames import frame_id


def _urdf_links(path: Path) -> dict[str, tuple[bool, bool]]:
    """Each URDF link → (has collision geometry, has a body: visual or mass > 0)."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ModelError(f"could not parse URDF {str(path)!r}: {e}") from e
    out = {}
    for link in root.iter("link"):
        mass = link.find("inertial/mass")
        heavy = mass is not None and float(mass.get("value", "0")) > 0.0
        body = heavy or link.find("visual") is not None
        out[link.get("name", "")] = (link.find("collision") is not None, body)
    return out


def _unprotected(
    links: Mapping[str, tuple[bool, bool]], names: Sequence[str]
) -> tuple[str, ...]:
    """``unprotected_links`` checked against the URDF's links."""
    names = (
        (names,) if isinstance(names, str) else checks.names("unprotected_links", names)
    )
    unknown = [n for n in names if n not in links]
    if unknown:
        raise ModelError(
            f"unprotected_links names {unknown}, not links of the URDF; its links: "
            f"{', '.join(links)}"
        )
    return tuple(names)


def _refuse_bare_links(
    model: pin.Model,
    links: Mapping[str, tuple[bool, bool]],
    unprotected: Sequence[str],
    capsules: Sequence[Capsule] | None,
) -> None:
    """Raise if a moving link with a body has no geometry (see :func:`load_robot`).

    ``capsules=None``: the URDF's collision geometry is checked; else every
    moving joint carrying a link with a body must carry one of the capsules.
    """
    carriers = None
    if capsules is not None:
        carriers = {_carrier(model, c.name) for c in capsules}
    bare = []
    for link, (collision, body) in links.items():
        index = frame_id(model, link)
        if not body or link in unprotected or index is None:
            continue
        joint = model.frames[index].parentJoint
        if joint == 0:
            continue  # the base: no joint moves it
        covered = collision if carriers is None else joint in carriers
        if not covered:
            bare.append(link)
    if bare:
        what = "no <collision> geometry" if carriers is None else "no capsule"
        raise ModelError(
            f"moving links {bare} have {what}: nothing would keep them off "
            "obstacles; give them collision geometry (or capsules=), or pass "
            f"unprotected_links={bare} to accept that"
        )


def _carrier(model: pin.Model, name: str) -> int:
    """The joint carrying a capsule named after a frame or a joint."""
    index = frame_id(model, name)
    if index is not None:
        return int(model.frames[index].parentJoint)
    return int(model.getJointId(name))
