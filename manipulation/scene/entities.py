"""The scene as Foxglove sees it: the world pose of every body frame (robot links,
objects, environment bodies) and camera, and the collision geometry as scene entities
attached to those frames, so that a 3D panel draws the robots and objects moving with
the transforms alone.

A geometry is drawn in the frame of the body it belongs to, at its constant placement
there, :math:`{}^{b}M_g = {}^oM_b(q)^{-1}\\,{}^oM_g(q)` (any :math:`q`: both move with the
same joint). Meshes are the collision meshes the planner checks, as triangle lists."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

COLORS = {"robot": (0.75, 0.75, 0.78, 1.0), "object": (0.95, 0.55, 0.15, 1.0), "environment": (0.6, 0.5, 0.4, 0.6)}


def body_frames(scene) -> dict[str, int]:
    """Frame name -> id of every body (link, object, environment body) and camera."""
    model = scene.model
    frames = {f.name: i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}
    frames.update({model.frames[c.frame_id].name: c.frame_id for c in scene.cameras.values()})
    return frames


def frame_poses(scene, data: pin.Data, q: np.ndarray, frames: dict[str, int]) -> dict[str, pin.SE3]:
    """World poses of ``frames`` at the composite configuration ``q``."""
    pin.framesForwardKinematics(scene.model, data, q)
    return {name: data.oMf[i].copy() for name, i in frames.items()}


def _body_of_geometry(model: pin.Model, geometry) -> int | None:
    """The body frame a geometry hangs on: its parent frame if that is a body, else the
    body frame of its joint (``None``: none, the geometry is drawn in the world)."""
    parent = geometry.parentFrame
    if parent < len(model.frames) and model.frames[parent].type == pin.FrameType.BODY:
        return parent
    return next((i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY and f.parentJoint == geometry.parentJoint),
                None)


def _primitive(shape, pose, color):
    """The Foxglove primitive of a coal shape: ``(kind, primitive)`` or ``None`` for a shape
    with no drawing here."""
    from foxglove.messages import CubePrimitive, CylinderPrimitive, Point3, SpherePrimitive, TriangleListPrimitive, Vector3

    kind = type(shape).__name__
    if kind == "Box":
        x, y, z = (2 * np.asarray(shape.halfSide, dtype=float)).tolist()
        return "cubes", CubePrimitive(pose=pose, size=Vector3(x=x, y=y, z=z), color=color)
    if kind == "Sphere":
        d = 2 * float(shape.radius)
        return "spheres", SpherePrimitive(pose=pose, size=Vector3(x=d, y=d, z=d), color=color)
    if kind in ("Cylinder", "Capsule"):
        d, h = 2 * float(shape.radius), 2 * float(shape.halfLength)
        return "cylinders", CylinderPrimitive(pose=pose, size=Vector3(x=d, y=d, z=h + (d if kind == "Capsule" else 0.0)),
                                              bottom_scale=1.0, top_scale=1.0, color=color)
    if hasattr(shape, "num_tris") and shape.num_tris > 0:
        vertices = np.asarray(shape.vertices(), dtype=float)
        points = [Point3(x=float(a), y=float(b), z=float(c)) for a, b, c in vertices]
        indices = [int(shape.tri_indices(i)[k]) for i in range(shape.num_tris) for k in range(3)]
        return "triangles", TriangleListPrimitive(pose=pose, points=points, color=color, indices=indices)
    return None


def scene_update(scene):
    """``foxglove.SceneUpdate``: one entity per body with geometry, its shapes in the
    body's frame (``frame_locked``: they follow the frame's transforms), kept forever."""
    from foxglove.messages import Color, SceneEntity, SceneUpdate

    from manipulation.foxglove_log import WORLD, pose_message, timestamp

    model, geom = scene.model, scene.geom
    data, gdata = model.createData(), geom.createData()
    pin.framesForwardKinematics(model, data, scene.q_init)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    shapes: dict[str, dict[str, list]] = {}  # frame -> primitive kind -> primitives
    for k, g in enumerate(geom.geometryObjects):
        body = _body_of_geometry(model, g)
        color = Color(**dict(zip("rgba", COLORS.get(scene.owner_kind.get(scene.geometry_owner[k]), COLORS["robot"]))))
        placement = gdata.oMg[k] if body is None else data.oMf[body].actInv(gdata.oMg[k])
        drawn = _primitive(g.geometry, pose_message(placement), color)
        if drawn is not None:
            frame = WORLD if body is None else model.frames[body].name
            shapes.setdefault(frame, {}).setdefault(drawn[0], []).append(drawn[1])
    stamp = timestamp(0.0)
    return SceneUpdate(entities=[SceneEntity(timestamp=stamp, frame_id=frame, id=frame, frame_locked=True, **prims)
                                 for frame, prims in shapes.items()])
