"""HPP's SRDF extensions: ``<gripper>``, ``<handle>`` and ``<contact>`` tags, plus the
standard ``<disable_collisions>`` and ``<group_state>``, so existing HPP models work
unchanged."""

from __future__ import annotations

import math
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


def _floats(text: str | None, path: Path, what: str, count: int | None = None) -> list[float]:
    """The finite numbers of ``text`` (exactly ``count`` of them when given)."""
    try:
        values = [float(x) for x in (text or "").split()]
    except ValueError:
        values = None
    if values is None or not all(math.isfinite(v) for v in values):
        raise ProblemError(f"{path}: {what}: expected numbers, found '{text}' (each must be finite).")
    if count is not None and len(values) != count:
        raise ProblemError(f"{path}: {what}: expected {count} numbers, found {len(values)} in '{text}'.")
    return values


def _number(text: str | None, path: Path, what: str) -> float:
    return _floats(text, path, what, 1)[0]


def _polygons(shape: list[float], points: list[tuple], path: Path, what: str) -> list[tuple]:
    """HPP's ``<shape>``: for each polygon its vertex count, then that many indices into ``points``."""
    polygons, i = [], 0
    while i < len(shape):
        n = shape[i]
        indices = shape[i + 1:i + 1 + int(n)] if n == int(n) and n >= 0 else None
        if indices is None or len(indices) != n or not all(k == int(k) and 0 <= k < len(points) for k in indices):
            raise ProblemError(f"{path}: {what}: <shape> must list, for each polygon, its vertex count and that many "
                               f"indices of <point> (0 to {len(points) - 1}); found {[int(x) if x == int(x) else x for x in shape]}.")
        polygons.append(tuple(points[int(k)] for k in indices))
        i += int(n) + 1
    return polygons


def _position(elem: ET.Element | None, path: Path, what: str) -> SrdfPose:
    if elem is None:
        return SrdfPose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    if "xyz" in elem.attrib or "rpy" in elem.attrib or "wxyz" in elem.attrib:
        from manipulation.spec.models import Pose

        xyz = _floats(elem.get("xyz", "0 0 0"), path, f"{what}: xyz", 3)
        if "wxyz" in elem.attrib:
            w, x, y, z = _floats(elem.get("wxyz"), path, f"{what}: wxyz", 4)
            if math.hypot(w, x, y, z) < 1e-9:
                raise ProblemError(f"{path}: {what}: wxyz is a zero quaternion; write '1 0 0 0' for no rotation.")
            return SrdfPose(tuple(xyz), (x, y, z, w))  # type: ignore[arg-type]
        rpy = _floats(elem.get("rpy", "0 0 0"), path, f"{what}: rpy", 3)
        return SrdfPose(tuple(xyz), Pose(xyz=tuple(xyz), rpy=tuple(rpy)).quaternion())  # type: ignore[arg-type]
    v = _floats(elem.text, path, f"{what}: <position>")
    if len(v) == 7 and math.hypot(*v[3:]) < 1e-9:
        raise ProblemError(f"{path}: {what}: <position> has a zero quaternion; write 'x y z 1 0 0 0' for no rotation.")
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
                                    _position(g.find("position"), path, what),
                                    _number(g.get("clearance", "0"), path, f"{what}: clearance")))
    for h in root.iter("handle"):
        what = f"handle '{h.get('name')}'"
        mask_el = h.find("mask")
        mask = tuple(t.lower() == "true" for t in mask_el.text.split()) if mask_el is not None and mask_el.text else (True,) * 6
        if len(mask) != 6:
            raise ProblemError(f"{path}: {what}: <mask> needs 6 booleans, found {len(mask)}.")
        handles.append(SrdfHandle(h.get("name", "handle"), _link(h, path, what), _position(h.find("position"), path, what),
                                  _number(h.get("clearance", "0"), path, f"{what}: clearance"), mask))
    for c in root.iter("contact"):
        what = f"contact '{c.get('name')}'"
        pts = _floats(c.findtext("point"), path, what)
        if len(pts) % 3:
            raise ProblemError(f"{path}: {what}: <point> needs a multiple of 3 numbers, found {len(pts)}.")
        points = [tuple(pts[i:i + 3]) for i in range(0, len(pts), 3)]
        polygons = _polygons(_floats(c.findtext("shape"), path, f"{what}: <shape>"), points, path, what)
        contacts.append(SrdfContact(c.get("name", "contact"), _link(c, path, what), tuple(polygons)))
    group_states: dict[str, dict[str, float]] = {}
    for gs in root.iter("group_state"):
        values: dict[str, float] = {}
        for j in gs.iter("joint"):
            what = f"group_state '{gs.get('name', '')}', joint '{j.get('name', '')}'"
            numbers = _floats(j.get("value", "0"), path, what)
            if not numbers:
                raise ProblemError(f"{path}: {what}: the value is empty; give a number.")
            values[j.get("name", "")] = numbers[0]
        group_states[gs.get("name", "")] = values
    return Srdf(tuple(grippers), tuple(handles), tuple(contacts), group_states)
