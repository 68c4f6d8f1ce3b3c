r"""Whether a camera of the scene sees a marker of the scene: the test a planner runs on
the waypoints from which a transition is to be servoed.

Conventions: a camera frame is OpenCV's (z forward, x right, y down), a pinhole with
square pixels and a centred principal point,

.. math::

    f = \frac{H / 2}{\tan(\mathrm{fovy} / 2)}, \quad c_x = \frac{W}{2} - \frac{1}{2}, \quad
    c_y = \frac{H}{2} - \frac{1}{2}, \quad
    (u, v) = \left(f \frac{x}{z} + c_x,\; f \frac{y}{z} + c_y\right)

(pixel centres at integer coordinates, so the image spans [-1/2, W - 1/2] x
[-1/2, H - 1/2]); a marker frame has z out of the face, x right and y up, and its black
square of side ``size`` is centred on it, corners in OpenCV's ArUco order (top-left,
top-right, bottom-right, bottom-left).

A marker is visible when, in this order,

1. every corner lies at least :data:`NEAR` in front of the camera (else ``behind``);
2. every corner projects at least ``margin_px`` inside the image (else ``outside``);
3. the angle between the marker's normal and the direction from its centre to the
   camera is at most ``max_angle`` (else ``facing_away``);
4. the shortest side of its image is at least ``min_side_px`` pixels, what a detector
   needs to read the code (else ``too_far``);
5. no collision geometry except those of the marker's own body meets the frustum from
   the camera to the square (else ``occluded``): the convex hull of the square and of
   its central projection on a plane :data:`NEAR` in front of the camera, pulled back
   :data:`FACE_GAP` from the face. It holds every ray from the camera to a point of the
   square, so an occluder is found wherever it hides part of the square.

The marker's own body cannot hide its face once the face is turned towards the camera
(test 3; the bodies are convex or nearly so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import coal
import numpy as np
import pinocchio as pin

from manipulation.errors import ProblemError
from manipulation.scene.builder import Scene
from manipulation.scene.frames import CameraFrame

NEAR = 0.01  # m: closer to the camera plane than this, a point counts as behind the camera
FACE_GAP = 1e-3  # m: the frustum stops short of the face, so a body touching it there is no occluder
CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")
Reason = Literal["visible", "behind", "outside", "facing_away", "too_far", "occluded"]

# the frustum's faces: near quad 0-3, far quad 4-7, corner k of each in the same order
_FRUSTUM_TRIANGLES = (
    (0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7),
    *((k, (k + 1) % 4, 4 + (k + 1) % 4) for k in range(4)),
    *((k, 4 + (k + 1) % 4, 4 + k) for k in range(4)),
)


@dataclass(frozen=True)
class Visibility:
    """What camera ``camera`` sees of marker ``marker``. ``pixels`` are the corners'
    image coordinates (4, 2) in ArUco order (NaN for a corner behind the camera),
    ``angle`` the angle between the marker's normal and the direction to the camera
    (rad), ``distance`` from the camera centre to the marker centre (m), ``side_px`` the
    shortest side of the marker's image. ``corner`` and ``overshoot_px`` say which corner
    is behind or outside the image and how far outside (past the margin), ``occluder``
    which collision geometry hides the marker."""

    camera: str
    marker: str
    reason: Reason
    pixels: np.ndarray
    angle: float
    distance: float
    side_px: float
    corner: int | None = None
    overshoot_px: float = 0.0
    edge: str = ""
    occluder: str | None = None

    @property
    def visible(self) -> bool:
        return self.reason == "visible"

    @property
    def why(self) -> str:
        """The reason in a few words (e.g. ``occluded by 'table/shape'``)."""
        if self.reason == "occluded":
            return f"occluded by '{self.occluder}'"
        return {"behind": "behind the camera", "outside": "outside the image", "facing_away": "facing away",
                "too_far": "too far"}.get(self.reason, self.reason)

    def __str__(self) -> str:
        who = f"camera '{self.camera}' and marker '{self.marker}'"
        corner = CORNER_NAMES[self.corner] if self.corner is not None else ""
        if self.reason == "visible":
            return (f"{who}: visible, {self.distance:.3f} m away, {math.degrees(self.angle):.1f} deg off the "
                    f"normal, {self.side_px:.0f} px wide")
        if self.reason == "behind":
            return f"{who}: the {corner} corner is behind the camera (less than {NEAR} m in front of it)"
        if self.reason == "outside":
            return f"{who}: the {corner} corner lies {self.overshoot_px:.1f} px beyond the {self.edge} edge of the image (margin included)"
        if self.reason == "facing_away":
            return f"{who}: the marker faces away, {math.degrees(self.angle):.1f} deg between its normal and the direction to the camera"
        if self.reason == "too_far":
            return f"{who}: the marker is too far, its image only {self.side_px:.1f} px wide ({self.distance:.3f} m away)"
        return f"{who}: the marker is hidden by '{self.occluder}'"


def camera_matrix(camera: CameraFrame) -> np.ndarray:
    """The pinhole matrix K (3, 3) of ``camera`` (module docstring)."""
    return pinhole_matrix(camera.resolution, camera.fovy)


def pinhole_matrix(resolution: tuple[int, int], fovy: float) -> np.ndarray:
    """K (3, 3) of a camera with square pixels, ``fovy`` (radians) vertical and the principal
    point at the image centre, for ``resolution`` (width, height) (module docstring):
    MuJoCo's rendering model."""
    width, height = resolution
    f = 0.5 * height / math.tan(0.5 * fovy)
    return np.array([[f, 0.0, 0.5 * width - 0.5], [0.0, f, 0.5 * height - 0.5], [0.0, 0.0, 1.0]])


def square_corners(size: float) -> np.ndarray:
    """The corners (4, 3) of a marker's square of side ``size`` in the marker frame, ArUco order."""
    h = 0.5 * size
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def _frustum() -> coal.Convex:
    """A convex of 8 points (moved in place at every query) with the frustum's faces."""
    points = coal.StdVec_Vec3s()
    points.extend([np.zeros(3)] * 8)
    triangles = coal.StdVec_Triangle()
    for t in _FRUSTUM_TRIANGLES:
        triangles.append(coal.Triangle(*t))
    return coal.Convex(points, triangles)


class VisibilityChecker:
    """Answers :class:`Visibility` for one camera and one marker, again and again: it
    owns its pinocchio data, a collision model of the scene's geometries but the
    marker's body, and the frustum, whose points it moves at each query."""

    def __init__(self, scene: Scene, camera: str, marker: str, max_angle: float = 1.0,
                 margin_px: float = 0.0, min_side_px: float = 0.0) -> None:
        self.scene = scene
        self.camera = _named(scene.cameras, camera, "camera")
        self.marker = _named(scene.markers, marker, "marker")
        self.max_angle = float(max_angle)
        self.margin_px = float(margin_px)
        self.min_side_px = float(min_side_px)
        K = camera_matrix(self.camera)
        self._pinhole = (K[0, 0], K[0, 2], K[1, 2])
        corners = np.vstack((square_corners(self.marker.size).T, np.ones(4)))
        centre, normal = np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0, 0.0])
        self._probe = np.column_stack((corners, corners, centre, normal))  # homogeneous, marker frame
        self.data = scene.model.createData()
        self.geom, self.names = _sight_model(scene, self.camera, self.marker.owner)
        self.frustum_points = self.geom.geometryObjects[0].geometry.points()
        self.gdata = pin.GeometryData(self.geom)
        for req in self.gdata.collisionRequests:
            # the frustum changes at every query: a guess from the last one would mislead GJK
            req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess

    def __call__(self, data_or_q: pin.Data | np.ndarray) -> Visibility:
        """Visibility at a configuration, or from a ``pin.Data`` whose joint and frame
        placements are current (``pin.framesForwardKinematics``)."""
        if isinstance(data_or_q, pin.Data):
            data = data_or_q
        else:
            data = self.data
            pin.framesForwardKinematics(self.scene.model, data, np.asarray(data_or_q, dtype=float))
        # one product gives the corners (twice: the frustum's two ends), the centre and
        # the normal in the camera frame; the rest is scalar work on 4 points, cheaper
        # in Python floats than in small numpy arrays
        seen = data.oMf[self.camera.frame_id].actInv(data.oMf[self.marker.frame_id]).homogeneous @ self._probe
        (x, y, z) = seen[:3].tolist()
        cx, cy, cz, nx, ny, nz = x[8], y[8], z[8], x[9], y[9], z[9]
        distance = math.sqrt(cx * cx + cy * cy + cz * cz)
        cos = -(nx * cx + ny * cy + nz * cz) / max(distance, 1e-12)
        angle = math.acos(max(-1.0, min(1.0, cos)))
        head = (self.camera.name, self.marker.name)
        for k in range(4):
            if z[k] < NEAR:
                return Visibility(*head, "behind", np.full((4, 2), np.nan), angle, distance, 0.0, corner=k)
        f, u0, v0 = self._pinhole
        u = [f * x[k] / z[k] + u0 for k in range(4)]
        v = [f * y[k] / z[k] + v0 for k in range(4)]
        side_px = min(math.hypot(u[k] - u[k - 1], v[k] - v[k - 1]) for k in range(4))
        pixels = np.array((u, v)).T
        outside = self._outside(u, v)
        if outside is not None:
            corner, overshoot, edge = outside
            return Visibility(*head, "outside", pixels, angle, distance, side_px, corner, overshoot, edge)
        if angle > self.max_angle:
            return Visibility(*head, "facing_away", pixels, angle, distance, side_px)
        if side_px < self.min_side_px:
            return Visibility(*head, "too_far", pixels, angle, distance, side_px)
        occluder = self._occluder(data, seen, x, y, z)
        if occluder is not None:
            return Visibility(*head, "occluded", pixels, angle, distance, side_px, occluder=occluder)
        return Visibility(*head, "visible", pixels, angle, distance, side_px)

    def _outside(self, u: list[float], v: list[float]) -> tuple[int, float, str] | None:
        """(corner, pixels past the margin, edge) of the corner farthest out of the image."""
        width, height = self.camera.resolution
        lo = self.margin_px - 0.5
        worst = (0.0, -1, "")
        for k in range(4):
            for past, edge in ((lo - u[k], "left"), (u[k] - (width - 1 - lo), "right"),
                               (lo - v[k], "top"), (v[k] - (height - 1 - lo), "bottom")):
                if past > worst[0]:
                    worst = (past, k, edge)
        return None if worst[1] < 0 else (worst[1], worst[0], worst[2])

    def _occluder(self, data: pin.Data, seen: np.ndarray, x: list[float], y: list[float], z: list[float]) -> str | None:
        """The name of a geometry meeting the frustum to the corners (camera frame)."""
        # the near quad: the corners' central projection on z = NEAR; the far one: the
        # corners pulled back FACE_GAP towards the camera
        near = [NEAR / z[k] for k in range(4)]
        far = [1.0 - FACE_GAP / math.sqrt(x[k] * x[k] + y[k] * y[k] + z[k] * z[k]) for k in range(4)]
        np.multiply(seen[:3, :8].T, np.array(near + far)[:, None], out=self.frustum_points)
        pin.updateGeometryPlacements(self.scene.model, data, self.geom, self.gdata)
        if not pin.computeCollisions(self.geom, self.gdata, True):
            return None
        # stopped at the first collision: the results before it are current, those after stale
        for k, res in enumerate(self.gdata.collisionResults):
            if res.isCollision():
                return self.names[k]
        return None  # unreachable: computeCollisions reported one


def _named(records: dict, name: str, kind: str):
    if name not in records:
        known = ", ".join(records) or "none"
        raise ProblemError(f"the scene has no {kind} '{name}' (its {kind}s: {known}). Name one the problem file declares.")
    return records[name]


def _sight_model(scene: Scene, camera: CameraFrame, owner: str) -> tuple[pin.GeometryModel, list[str]]:
    """A collision model with the frustum first (on the camera frame, its points in camera
    coordinates), every scene geometry not of ``owner`` (sharing their shapes), and one
    pair (frustum, geometry) each; and the geometry name of each pair."""
    frame = scene.model.frames[camera.frame_id]
    geom = pin.GeometryModel()
    geom.addGeometryObject(pin.GeometryObject("sight", frame.parentJoint, camera.frame_id, frame.placement, _frustum()))
    names = []
    for go, go_owner in zip(scene.geom.geometryObjects, scene.geometry_owner):
        if go_owner == owner:
            continue
        i = geom.addGeometryObject(go)
        geom.addCollisionPair(pin.CollisionPair(0, i))
        names.append(go.name)
    return geom, names


def marker_visibility(scene: Scene, data_or_q: pin.Data | np.ndarray, camera: str, marker: str,
                      max_angle: float = 1.0, margin_px: float = 0.0, min_side_px: float = 0.0) -> Visibility:
    """Whether ``camera`` sees ``marker`` at a configuration (or from a ``pin.Data`` with
    current placements). A one-off query: to ask many times, keep a
    :class:`VisibilityChecker`, which does the set-up once."""
    return VisibilityChecker(scene, camera, marker, max_angle, margin_px, min_side_px)(data_or_q)
