"""Whether the robot itself hides a marker from a camera: a lost marker the robot's own
body explains is no sign that the world changed.

A robot knows its geometry and its joints. The line of sight from a camera centre
:math:`c` to a point :math:`p` of a marker (its centre and its four corners) is a thin
capsule from :math:`c` to :math:`p - \\epsilon\\,(p - c)/\\|p - c\\|`, stopped
:data:`SHORT_OF` before the marker (a gripper closing beside the marker does not hide
it); the marker is hidden when some line of sight meets a robot geometry placed at the
measured joints. The world's other bodies are not consulted (where they are is what
the cameras measure)."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

SIGHT_RADIUS = 0.002  # m, the thickness of a line of sight: a ray, made a solid
SHORT_OF = 0.01  # m before the marker where a line of sight stops


def _segment_capsule(a: np.ndarray, b: np.ndarray) -> tuple[coal.Capsule, coal.Transform3s]:
    """A capsule of radius :data:`SIGHT_RADIUS` whose axis runs from ``a`` to ``b``."""
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return coal.Capsule(SIGHT_RADIUS, length), coal.Transform3s(R, 0.5 * (a + b))


class RobotOcclusion:
    """The robot geometries of a scene, to test lines of sight against."""

    def __init__(self, scene) -> None:
        self.scene = scene
        self.gdata = pin.GeometryData(scene.geom)
        self.robot_geometries = [k for k, owner in enumerate(scene.geometry_owner)
                                 if scene.owner_kind.get(owner) == "robot"]

    def hides(self, data: pin.Data, camera: pin.SE3, marker: pin.SE3, size: float) -> bool:
        """Whether the robot, with the kinematics in ``data`` (forward kinematics done),
        is on a line of sight from ``camera`` to the marker at ``marker`` of side ``size``."""
        if not self.robot_geometries:
            return False
        pin.updateGeometryPlacements(self.scene.model, data, self.scene.geom, self.gdata)
        c = camera.translation
        h = 0.5 * size
        points = [marker.act(np.array([x, y, 0.0])) for x, y in ((0, 0), (h, h), (h, -h), (-h, h), (-h, -h))]
        request, result = coal.CollisionRequest(), coal.CollisionResult()
        for p in points:
            d = p - c
            n = float(np.linalg.norm(d))
            if n <= SHORT_OF:
                continue
            capsule, tf = _segment_capsule(c, p - SHORT_OF * d / n)
            for k in self.robot_geometries:
                g = self.scene.geom.geometryObjects[k]
                result.clear()
                M = self.gdata.oMg[k]
                if coal.collide(capsule, tf, g.geometry, coal.Transform3s(M.rotation, M.translation), request, result):
                    return True
        return False
