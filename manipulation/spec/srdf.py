"""HPP's SRDF extensions: ``<gripper>``, ``<handle>`` and ``<contact>`` tags, plus the
standard ``<disable_collisions>`` and ``<group_state>``, so existing HPP models work
unchanged."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from manipulation.errors import ProblemError

Quat = tuple[float, float, float, float]  # x, y, z, w
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class SrdfPose:
    xyz: Vec3
    quat: Quat


@dataclass(frozen=True)
class SrdfGripper:
    name: str
    link: str
    pose: SrdfPose
    clearance: float


@dataclass(frozen=True)
class SrdfHandle:
    name: str
    link: str
    pose: SrdfPose
    clearance: float
    mask: tuple[bool, ...]


@dataclass(frozen=True)
class SrdfContact:
    name: str
    link: str
    polygons: tuple[tuple[Vec3, ...], ...]


@dataclass(frozen=True)
class Srdf:
    grippers: tuple[SrdfGripper, ...] = ()
    handles: tuple[SrdfHandle, ...] = ()
    contacts: tuple[SrdfContact, ...] = ()
    group_states: dict[str, dict[str, float]] = field(default_factory=dict)


def _floats(text: str | None, path: Path, what: str) -> list[float]:
    try:
        return [float(x) for x in (text or "").split()]
    except ValueError:
        raise ProblemError(f"{path}: {what}: expected numbers, found '{text}'.") from None


def _position(elem: ET.Element | None, path: Path, what: str) -> SrdfPose:
    if elem is None:
        return SrdfPose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    if "xyz" in elem.attrib or "rpy" in elem.attrib or "wxyz" in elem.attrib:
        from manipulation.spec.models import Pose

        xyz = _floats(elem.get("xyz", "0 0 0"), path, what)
        if "wxyz" in elem.attrib:
            w, x, y, z = _floats(elem.get("wxyz"), path, what)
            return SrdfPose(tuple(xyz), (x, y, z, w))  # type: ignore[arg-type]
        rpy = _floats(elem.get("rpy", "0 0 0"), path, what)
        return SrdfPose(tuple(xyz), Pose(xyz=tuple(xyz), rpy=tuple(rpy)).quaternion())  # type: ignore[arg-type]
    v = _floats(elem.text, path, what)
    if len(v) == 3:
        return SrdfPose(tuple(v), (0.0, 0.0, 0.0, 1.0))  # type: ignore[arg-type]
    if len(v) != 7:
        raise ProblemError(f"{path}: {what}: <position> needs 7 numbers (x y z qw qx qy qz), found {len(v)}.")
    # HPP writes the quaternion scalar first
    return SrdfPose((v[0], v[1], v[2]), (v[4], v[5], v[6], v[3]))


def _link(elem: ET.Element, path: Path, what: str) -> str:
    link = elem.find("link")
    if link is None or "name" not in link.attrib:
        raise ProblemError(f"{path}: {what} has no <link name=...>.")
    return link.attrib["name"]


def parse_srdf(path: Path) -> Srdf:
    """Read the HPP tags of an SRDF file."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ProblemError(f"{path}: not valid XML ({e}). Fix the SRDF file.") from None
    grippers, handles, contacts = [], [], []
    for g in root.iter("gripper"):
        what = f"gripper '{g.get('name')}'"
        grippers.append(SrdfGripper(g.get("name", "gripper"), _link(g, path, what),
                                    _position(g.find("position"), path, what), float(g.get("clearance", 0.0))))
    for h in root.iter("handle"):
        what = f"handle '{h.get('name')}'"
        mask_el = h.find("mask")
        mask = tuple(t.lower() == "true" for t in mask_el.text.split()) if mask_el is not None and mask_el.text else (True,) * 6
        if len(mask) != 6:
            raise ProblemError(f"{path}: {what}: <mask> needs 6 booleans, found {len(mask)}.")
        handles.append(SrdfHandle(h.get("name", "handle"), _link(h, path, what), _position(h.find("position"), path, what),
                                  float(h.get("clearance", 0.0)), mask))
    for c in root.iter("contact"):
        what = f"contact '{c.get('name')}'"
        pts = _floats(c.findtext("point"), path, what)
        if len(pts) % 3:
            raise ProblemError(f"{path}: {what}: <point> needs a multiple of 3 numbers, found {len(pts)}.")
        points = [tuple(pts[i:i + 3]) for i in range(0, len(pts), 3)]
        shape = [int(x) for x in _floats(c.findtext("shape"), path, what)]
        polygons, i = [], 0
        while i < len(shape):
            n = shape[i]
            polygons.append(tuple(points[k] for k in shape[i + 1:i + 1 + n]))
            i += n + 1
        contacts.append(SrdfContact(c.get("name", "contact"), _link(c, path, what), tuple(polygons)))
    group_states: dict[str, dict[str, float]] = {}
    for gs in root.iter("group_state"):
        group_states[gs.get("name", "")] = {
            j.get("name", ""): float(j.get("value", "0").split()[0]) for j in gs.iter("joint")
        }
    return Srdf(tuple(grippers), tuple(handles), tuple(contacts), group_states)
