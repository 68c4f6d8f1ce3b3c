"""Triangle meshes of the scene's coal geometry, as a browser draws them.

Meshes (URDF collision meshes, problem-file meshes) keep their triangles; primitives are
tessellated: a box into 12 triangles, a cylinder (axis z, centred, as coal's) into
``SIDES`` quads and two fans, a sphere into an icosphere. Vertices are in the geometry
object's own frame; its placement comes from ``pinocchio.updateGeometryPlacements``."""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import trimesh

from manipulation.scene.builder import Scene

SIDES = 32
ICOSPHERE_SUBDIVISIONS = 2


@dataclass(frozen=True)
class Mesh:
    vertices: np.ndarray  # (n, 3) float32
    faces: np.ndarray  # (m, 3) uint32


@dataclass(frozen=True)
class BodyMesh:
    """One geometry object of the scene: its index in ``scene.geom``, its owner (robot,
    object or environment body) and that owner's kind."""

    index: int
    name: str
    owner: str
    kind: str  # 'robot' | 'object' | 'environment'
    mesh: Mesh


def _mesh(vertices: np.ndarray, faces: np.ndarray) -> Mesh:
    return Mesh(np.ascontiguousarray(vertices, dtype=np.float32), np.ascontiguousarray(faces, dtype=np.uint32))


def _bvh_mesh(geometry: coal.BVHModelBase) -> Mesh:
    vertices = np.asarray(geometry.vertices(), dtype=float)
    faces = np.empty((geometry.num_tris, 3), dtype=np.uint32)
    for k in range(geometry.num_tris):
        tri = geometry.tri_indices(k)
        faces[k] = (tri[0], tri[1], tri[2])
    return _mesh(vertices, faces)


def _convex_mesh(geometry: coal.ConvexBase) -> Mesh:
    points = np.asarray(geometry.points(), dtype=float)
    hull = trimesh.convex.convex_hull(points)
    return _mesh(hull.vertices, hull.faces)


def geometry_mesh(geometry: coal.CollisionGeometry) -> Mesh | None:
    """The triangles of one coal geometry, or None for a kind with no surface to draw
    (a half-space, a plane)."""
    if isinstance(geometry, coal.Box):
        m = trimesh.creation.box(extents=2.0 * np.asarray(geometry.halfSide))
    elif isinstance(geometry, coal.Cylinder):
        m = trimesh.creation.cylinder(radius=geometry.radius, height=2.0 * geometry.halfLength, sections=SIDES)
    elif isinstance(geometry, coal.Sphere):
        m = trimesh.creation.icosphere(subdivisions=ICOSPHERE_SUBDIVISIONS, radius=geometry.radius)
    elif isinstance(geometry, coal.Capsule):
        m = trimesh.creation.capsule(height=2.0 * geometry.halfLength, radius=geometry.radius, count=(SIDES, SIDES))
    elif isinstance(geometry, coal.BVHModelBase):
        return _bvh_mesh(geometry)
    elif isinstance(geometry, coal.ConvexBase):
        return _convex_mesh(geometry)
    else:
        return None
    return _mesh(m.vertices, m.faces)


def scene_meshes(scene: Scene) -> tuple[BodyMesh, ...]:
    """Every drawable geometry object of the scene, in ``scene.geom`` order."""
    out = []
    for i, go in enumerate(scene.geom.geometryObjects):
        mesh = geometry_mesh(go.geometry)
        if mesh is None:
            continue
        owner = scene.geometry_owner[i]
        out.append(BodyMesh(i, go.name, owner, scene.owner_kind.get(owner, "environment"), mesh))
    return tuple(out)
