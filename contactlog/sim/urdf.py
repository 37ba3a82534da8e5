"""A simulation copy of a robot's URDF: feet as spheres, no meshes, optional added masses."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import ConfigDict

from contactlog.errors import UsageError

__all__ = ["AddedMass", "link_names", "parse_added_mass", "write_sim_urdf"]


@dataclass(frozen=True)
class AddedMass:
    """Mass in kg added at the centre of mass of one URDF link, in the simulation only."""

    __pydantic_config__: ClassVar[ConfigDict] = ConfigDict(extra="forbid")

    link: str
    mass: float


def parse_added_mass(spec: str) -> tuple[AddedMass, ...]:
    """Parse `base=3.0,LF_shank=0.2` into `AddedMass` entries (link names not yet checked)."""
    items: list[AddedMass] = []
    for raw in spec.split(","):
        part = raw.strip()
        if not part:
            continue
        name, sep, value = part.partition("=")
        try:
            mass = float(value)
        except ValueError:
            mass = float("nan")
        if not sep or not name.strip() or not np.isfinite(mass):
            msg = (
                f"--added-mass: cannot read {part!r}; write LINK=KG pairs separated by commas, "
                "e.g. base=3.0,LF_shank=0.2"
            )
            raise UsageError(msg)
        if mass < 0.0:
            msg = f"--added-mass: {part!r} is negative; only added (positive) masses are supported"
            raise UsageError(msg)
        items.append(AddedMass(name.strip(), mass))
    return tuple(items)


def link_names(urdf: Path) -> tuple[str, ...]:
    """All link names of a URDF, in file order."""
    root = ET.parse(urdf).getroot()
    return tuple(str(link.get("name")) for link in root.findall("link"))


def write_sim_urdf(
    urdf: Path,
    out: Path,
    foot_links: Mapping[str, float],
    added: tuple[AddedMass, ...] = (),
) -> dict[str, float]:
    """Write the simulation URDF of `urdf` to `out`; returns link name -> added kg.

    Visual elements are dropped (no meshes needed in DIRECT mode), collision geometry is
    kept only on the foot links and replaced there by one sphere (radius from
    `foot_links`) at the link origin, and each added mass is put at its link's centre of
    mass (a point mass: the link's inertia about its CoM does not change). Link names in
    `added` match case-insensitively; an unknown one is a `UsageError` listing the valid ones.
    """
    tree = ET.parse(urdf)
    root = tree.getroot()
    links = {str(link.get("name")): link for link in root.findall("link")}
    by_lower = {name.lower(): name for name in links}
    applied: dict[str, float] = {}
    for item in added:
        name = by_lower.get(item.link.lower())
        if name is None:
            valid = ", ".join(links)
            msg = f"--added-mass: no link {item.link!r} in {urdf.name}; valid links: {valid}"
            raise UsageError(msg)
        applied[name] = applied.get(name, 0.0) + item.mass
    for name, link in links.items():
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
        if name in foot_links:
            collision = ET.SubElement(link, "collision")
            ET.SubElement(collision, "origin", xyz="0 0 0", rpy="0 0 0")
            geometry = ET.SubElement(collision, "geometry")
            ET.SubElement(geometry, "sphere", radius=f"{foot_links[name]:.6g}")
        if link.find("inertial") is None:
            _add_inertial(link, 1e-6)
        if name in applied:
            _add_mass(link, applied[name])
    tree.write(out, encoding="utf-8", xml_declaration=True)
    return applied


def _add_inertial(link: ET.Element, mass: float) -> ET.Element:
    """Give a link without inertial a tiny one, so PyBullet does not assume 1 kg."""
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{mass:.9g}")
    ET.SubElement(
        inertial, "inertia", ixx="1e-9", ixy="0", ixz="0", iyy="1e-9", iyz="0", izz="1e-9"
    )
    return inertial


def _add_mass(link: ET.Element, mass: float) -> None:
    """Add `mass` kg at the link's centre of mass."""
    inertial = link.find("inertial")
    if inertial is None:
        inertial = _add_inertial(link, 0.0)
    mass_el = inertial.find("mass")
    if mass_el is None:
        mass_el = ET.SubElement(inertial, "mass", value="0")
    mass_el.set("value", f"{float(mass_el.get('value', '0')) + mass:.9g}")
