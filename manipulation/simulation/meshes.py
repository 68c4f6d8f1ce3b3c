r"""Meshes MuJoCo can read, from every mesh the planning scene reads.

MuJoCo decodes STL, OBJ and MSH only; robot descriptions often ship Collada (``.dae``:
Romeo, Baxter, Tiago) or other formats that pinocchio reads through coal's assimp loader.
Such a mesh is converted to a binary STL from the triangles coal loads, the very ones the
planning scene collides with (assimp applies the file's units and up axis), so the
simulated robot has the planned robot's shape. A conversion is made once and cached on
disk, named by the SHA-256 of the source file: an edited mesh gets a new entry, and two
processes converting the same file write the same bytes (each atomically).

The cache is ``$MANIP_CACHE_DIR/meshes`` if set, else ``$XDG_CACHE_HOME/manip/meshes``
(``~/.cache/manip/meshes``); where that cannot be written, a folder in the system's
temporary directory.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

from manipulation.errors import ProblemError
from manipulation.io import OutputError, write_atomic

MUJOCO_FORMATS = (".stl", ".obj", ".msh")
"""What MuJoCo decodes without plugins."""

_STL_FACET = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])


def cache_dir() -> Path:
    """Where converted meshes are kept (module docstring)."""
    if os.environ.get("MANIP_CACHE_DIR"):
        root = Path(os.environ["MANIP_CACHE_DIR"])
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "manip"
    return root / "meshes"


def mujoco_mesh(path: Path, where: str) -> Path:
    """``path`` if MuJoCo reads its format, else the cached STL conversion of it;
    :class:`ProblemError` naming ``where`` and the file when it cannot be read."""
    if path.suffix.lower() in MUJOCO_FORMATS:
        return path
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:32]
    except OSError as e:
        raise ProblemError(f"{where}: cannot read the mesh '{path}' ({e.strerror or e}).") from None
    name = f"{path.stem}-{digest}.stl"
    for folder in (cache_dir(), Path(tempfile.gettempdir()) / "manip-meshes"):
        out = folder / name
        if out.is_file():
            return out
        try:
            write_atomic(out, stl_bytes(*mesh_triangles(path, where)))
            return out
        except OutputError:
            continue
    raise ProblemError(f"{where}: cannot write the STL conversion of '{path}' to {cache_dir()} or the temporary "
                       "directory. Set MANIP_CACHE_DIR to a folder you can write to.")


def mesh_triangles(path: Path, where: str) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (n, 3), triangles (m, 3) of vertex indices)`` of a mesh file, as coal
    loads it for the planning scene (unit scale: the URDF's ``scale`` is MuJoCo's)."""
    import coal

    try:
        bvh = coal.MeshLoader().load(str(path), np.ones(3))
    except Exception as e:  # assimp's message: an unknown format, a broken file
        raise ProblemError(f"{where}: cannot load the mesh '{path}' ({e}). Convert it to STL or OBJ.") from None
    vertices = np.array(bvh.vertices(), dtype=float).reshape(-1, 3)
    triangles = np.array([[t[0], t[1], t[2]] for t in map(bvh.tri_indices, range(bvh.num_tris))], dtype=np.int64)
    if not len(triangles):
        raise ProblemError(f"{where}: the mesh '{path}' has no triangle. Point the URDF at a mesh with faces.")
    return vertices, triangles.reshape(-1, 3)


def stl_bytes(vertices: np.ndarray, triangles: np.ndarray) -> bytes:
    """A binary STL of the triangle mesh (facet normals by the right-hand rule; zero for
    a degenerate facet)."""
    corners = vertices[triangles]  # (m, 3, 3)
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    facets = np.zeros(len(triangles), dtype=_STL_FACET)
    facets["normal"], facets["vertices"] = normals, corners
    header = b"binary STL written by manip from a mesh MuJoCo cannot read".ljust(80, b" ")
    return header + np.uint32(len(facets)).tobytes() + facets.tobytes()
