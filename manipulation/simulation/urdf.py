"""A URDF as a MuJoCo spec: mesh URIs resolved offline, visuals dropped, fixed links kept.

MuJoCo reads URDF natively but does not resolve ``package://`` URIs and, by default,
fuses links attached by fixed joints into their parents, which deletes the tool frames
(``tool0``, ``panda_hand``) that grippers and cameras are attached to. Here the URDF is
rewritten before MuJoCo parses it: every mesh filename becomes an absolute path, the
``<visual>`` elements go (collision meshes are what the simulation needs), a collision mesh
in a format MuJoCo cannot decode is replaced by its STL conversion (``meshes.py``), and a ``<mujoco><compiler fusestatic="false"/>`` element
keeps one MuJoCo body per link, so body frames equal pinocchio's link frames. Inertias that
break the triangle inequality are balanced and massless links get 0.1 g (Romeo, PR2): once a
floating root gives them a degree of freedom MuJoCo refuses them otherwise. An inertia
tensor whose products of inertia make it indefinite (TIAGo's antennas, rounded to a few
digits of 1e-8 kg m^2) keeps its diagonal only, which MuJoCo then balances.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from manipulation.errors import ProblemError
from manipulation.simulation.meshes import mujoco_mesh
from manipulation.spec.resources import resolve_uri

def _resolved_mesh(uri: str, urdf: Path, where: str, root: Path) -> str:
    path = resolve_uri(uri, urdf.parent, where, root, kind="mesh")
    return str(mujoco_mesh(path, f"{where}: the URDF '{urdf.name}'"))


def prepared_urdf(urdf: Path, where: str, within: Path | None = None) -> str:
    """The URDF text MuJoCo should parse: absolute mesh paths, no visuals, fixed links kept.
    Mesh paths must lie in ``within`` (default: the URDF's folder) or in their package."""
    try:
        root = ET.fromstring(urdf.read_text())
    except (ET.ParseError, UnicodeDecodeError) as e:
        raise ProblemError(f"{where}: cannot parse URDF '{urdf}' ({e}).") from None
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
    for mesh in root.iter("mesh"):
        if "filename" in mesh.attrib:
            mesh.set("filename", _resolved_mesh(mesh.get("filename", ""), urdf, where, within or urdf.parent))
    for inertia in root.iter("inertia"):
        _drop_indefinite_products(inertia)
    for old in root.findall("mujoco"):
        root.remove(old)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", fusestatic="false", discardvisual="true", strippath="false", angle="radian",
                  balanceinertia="true", boundmass="1e-4", boundinertia="1e-8")
    return ET.tostring(root, encoding="unicode")


PRODUCTS = ("ixy", "ixz", "iyz")


def _drop_indefinite_products(inertia: ET.Element) -> None:
    """Zero the products of inertia of a tensor that has a negative eigenvalue with them."""
    try:
        v = {k: float(inertia.get(k, "0")) for k in ("ixx", "iyy", "izz", *PRODUCTS)}
    except ValueError:
        return  # MuJoCo's parser names the bad number
    tensor = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    if np.linalg.eigvalsh(tensor)[0] < 0:
        for k in PRODUCTS:
            inertia.set(k, "0")


def urdf_spec(urdf: Path, where: str, within: Path | None = None) -> mujoco.MjSpec:
    """A MuJoCo spec of a URDF, one body per link (the root link is the first body)."""
    try:
        return mujoco.MjSpec.from_string(prepared_urdf(urdf, where, within))
    except ValueError as e:
        raise ProblemError(f"{where}: MuJoCo cannot read the URDF '{urdf}' ({str(e).splitlines()[0]}).") from None
