"""Marker detection and pose: ArUco/AprilTag corners in an image, the marker's pose in
the camera frame by IPPE (square planar target), and in the world with the camera's pose.

The camera frame is OpenCV's (z forward, x right, y down); the marker frame has z out of
the face, x right, y up, with the black square's corners at (+-s/2, +-s/2, 0). With the
camera pose ``T_wc`` (the world pose of a fixed camera; forward kinematics of the
measured joints for a wrist camera) the marker is at ``T_wm = T_wc T_cm``, and the body
carrying it at ``T_wb = T_wm T_bm^-1`` where ``T_bm`` is the marker's pose on the body.

A marker a few pixels per cell wide (a 32 mm marker seen from 0.7 m, foreshortened at
40 deg: 2.5 pixels per cell) is often missed where it is in plain view; one expected in
a window of at most :data:`SMALL` pixels and not found there is searched again in that
window upsampled (bilinear) by each factor of :data:`UPSAMPLE` in turn, until found (the
whole image so, when asked to be thorough: the marker not where it was expected), its
corners mapped back, ``x = (x' + 1/2)/f - 1/2`` in the pixel-centre convention. Twice
finds most; a dropped box on the UR3's table, 2.3 pixels per cell, is found only at
three times (1.3 ms for a 120 x 90 pixel window on a loaded 2-core machine, against
0.7 ms at twice; spent only on a frame where an expected marker is missing).

AprilTag corner refinement reports corners in the pixel-corner convention (the centre
of the top-left pixel at (0.5, 0.5)), half a pixel off OpenCV's pixel-centre convention
of K; the corners are shifted back before PnP. The ``"edges"`` refinement then replaces
each corner by the intersection of the lines fitted to the two outer edges that meet
there (:func:`edge_corners`): slower than AprilTag's alone, for a one-time localization
(0.15 against 0.21 px RMS on tiago_panel's markers at 2 m, 0.011 against 0.10 px at
0.5 m).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import pinocchio as pin

from manipulation.scene.frames import MarkerFrame
from manipulation.vision.camera import Intrinsics
from manipulation.vision.markers import dictionary, marker_corners, modules

Refinement = Literal["apriltag", "subpix", "none", "edges"]
_REFINEMENT = {
    "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "none": cv2.aruco.CORNER_REFINE_NONE,
    "edges": cv2.aruco.CORNER_REFINE_APRILTAG,  # then the edges' lines (edge_corners)
}
_CORNER_OFFSET = {"apriltag": 0.5, "subpix": 0.0, "none": 0.0, "edges": 0.5}  # pixels to subtract
EDGE_SPAN = (0.15, 0.85)  # the part of a side whose edge points fit its line: clear of the corners
EDGE_WINDOW = 2.5  # pixels each side of a side's line searched for its edge, at most (less for small cells)
EDGE_PASSES = 2  # fits of the four lines, each around the corners of the previous one
SMALL = 160  # pixels: a window this size at most (the marker about a fifth of it) is searched again upsampled
UPSAMPLE = (2, 3)  # factors tried in turn on a small window where an expected marker was not found


@dataclass(frozen=True)
class MarkerObservation:
    """One marker seen in one image."""

    marker: str  # '<body>/<marker>'
    corners: np.ndarray  # (4, 2) pixels, OpenCV's pixel-centre convention, OpenCV's corner order
    camera_marker: pin.SE3  # marker in the camera frame
    world_marker: pin.SE3  # marker in the world
    reprojection_error: float  # RMS over the 4 corners (pixels)

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.camera_marker.translation))

    def body_pose(self, body_marker: pin.SE3) -> pin.SE3:
        """The world pose of the body carrying the marker, ``body_marker`` being the
        marker's pose on that body."""
        return self.world_marker * body_marker.inverse()


def edge_corners(gray: np.ndarray, corners: np.ndarray, cells: int) -> np.ndarray:
    """The corners (4, 2) of a marker's black square as the intersections of the lines
    fitted to its four outer edges, from ``corners`` (4, 2) found near them; ``cells``
    across the square.

    A corner refined on its own (AprilTag's quad fit, a saddle point) rests on the few
    pixels around it; a side's line fitted to an edge point on every pixel row along it
    averages the rendering's sub-pixel noise over the whole side. Each edge point is the
    centroid of the squared intensity gradient along the side's normal (bilinear samples
    a quarter pixel apart) within a window narrower than half a cell, so that the next
    edge, inside the code or at the plate's rim, stays out of it."""
    g = gray.astype(np.float32)
    c = np.asarray(corners, dtype=float)
    for _ in range(EDGE_PASSES):
        side = float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))
        half = min(EDGE_WINDOW, 0.45 * side / cells)
        lines = [_edge_line(g, c[i], c[(i + 1) % 4], half) for i in range(4)]
        c = np.array([_intersection(lines[i - 1], lines[i]) for i in range(4)])
    return c


def _edge_line(g: np.ndarray, a: np.ndarray, b: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """A point and the direction of the line fitted (total least squares) to the edge
    points between ``a`` and ``b``."""
    length = float(np.linalg.norm(b - a))
    d = (b - a) / length
    n = np.array([-d[1], d[0]])
    t = np.linspace(*EDGE_SPAN, max(int(length * (EDGE_SPAN[1] - EDGE_SPAN[0])), 4))
    s = np.arange(-half, half + 1e-9, 0.25)
    pts = (a + t[:, None, None] * (b - a) + s[None, :, None] * n).astype(np.float32)
    profile = cv2.remap(g, np.ascontiguousarray(pts[..., 0]), np.ascontiguousarray(pts[..., 1]), cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
    w = np.diff(profile, axis=1) ** 2
    offset = (w * (0.5 * (s[1:] + s[:-1]))).sum(axis=1) / np.maximum(w.sum(axis=1), 1e-9)
    edge = a + t[:, None] * (b - a) + offset[:, None] * n
    centre = edge.mean(axis=0)
    return centre, np.linalg.svd(edge - centre)[2][0]


def _intersection(l1: tuple[np.ndarray, np.ndarray], l2: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    (p1, d1), (p2, d2) = l1, l2
    u = np.linalg.solve(np.column_stack([d1, -d2]), p2 - p1)
    return p1 + u[0] * d1


def _pose_bytes(pose: pin.SE3 | None) -> bytes | None:
    return None if pose is None else pose.homogeneous.tobytes()


def _se3(rvec: np.ndarray, tvec: np.ndarray) -> pin.SE3:
    R, _ = cv2.Rodrigues(rvec)
    return pin.SE3(R, np.asarray(tvec, dtype=float).reshape(3))


class MarkerDetector:
    """Finds the scene's markers in images of one camera.

    ``markers`` are the scene's marker records (dictionary, id, size); markers whose id
    the scene does not declare are ignored."""

    def __init__(self, markers: Iterable[MarkerFrame], intrinsics: Intrinsics, refinement: Refinement = "apriltag") -> None:
        self.intrinsics = intrinsics
        self.refinement = refinement
        self._by_name = {mk.name: mk for mk in markers}
        self._by_code = {(mk.dictionary, mk.marker_id): mk for mk in self._by_name.values()}
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = _REFINEMENT[refinement]
        self._detectors = {name: cv2.aruco.ArucoDetector(dictionary(name), params) for name in {d for d, _ in self._by_code}}
        self._last: tuple[np.ndarray, tuple, dict[str, MarkerObservation]] | None = None  # image, poses, detections

    def detect(self, image: np.ndarray, camera_pose: pin.SE3 | None = None,
               expected: Mapping[str, pin.SE3] | None = None, thorough: bool = False) -> dict[str, MarkerObservation]:
        """The declared markers visible in ``image`` (RGB (H, W, 3) or gray (H, W), uint8),
        keyed by marker name; ``camera_pose`` is the camera's optical frame in the world
        (identity: poses stay in the camera frame).

        ``expected`` (marker name -> world pose, e.g. the filter's estimates) makes it
        faster: each such marker is searched first in a window around where it should
        appear, and the whole image only if a declared marker is still missing.
        ``thorough``: an expected marker still missing is searched in the whole image
        upsampled (each factor of :data:`UPSAMPLE` in turn), for a marker a few pixels
        per cell wide that is not where it was expected (15 to 75 ms a 640 x 480 image:
        for a robot standing still to look, not for every frame)."""
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        # a robot standing still renders the same image frame after frame: its detections
        # are the last ones (the thorough search of an image without the marker is the
        # cost of a look, frame after frame)
        key = (_pose_bytes(camera_pose), tuple((n, _pose_bytes(M)) for n, M in (expected or {}).items()), thorough)
        if self._last is not None and self._last[1] == key and np.array_equal(self._last[0], gray):
            return dict(self._last[2])
        out = self._detect(gray, camera_pose, expected, thorough)
        self._last = (gray.copy(), key, dict(out))
        return out

    def _detect(self, gray: np.ndarray, camera_pose: pin.SE3 | None, expected: Mapping[str, pin.SE3] | None,
                thorough: bool) -> dict[str, MarkerObservation]:
        found: dict[str, np.ndarray] = {}
        T_wc = camera_pose if camera_pose is not None else pin.SE3.Identity()
        for name, T_wm in (expected or {}).items():
            window = self._window(name, T_wc.actInv(T_wm), gray.shape)
            if window is not None:
                x0, y0, x1, y1 = window
                pixels = self.corners(gray[y0:y1, x0:x1]).get(name)
                for f in UPSAMPLE if pixels is None and max(x1 - x0, y1 - y0) <= SMALL else ():
                    pixels = self._upsampled(gray[y0:y1, x0:x1], f).get(name)
                    if pixels is not None:
                        break
                if pixels is not None:
                    found[name] = pixels + (x0, y0)
        if len(found) < len(self._by_name):
            found = {**self.corners(gray), **found}
        for f in UPSAMPLE if thorough else ():
            if all(name in found for name in expected or {}):
                break
            found = {**self._upsampled(gray, f), **found}
        out: dict[str, MarkerObservation] = {}
        for name, pixels in found.items():
            observation = self.pose(name, pixels, camera_pose)
            if observation is not None:
                out[name] = observation
        return out

    def _upsampled(self, gray: np.ndarray, f: int) -> dict[str, np.ndarray]:
        """:meth:`corners` of ``gray`` upsampled ``f`` times, in ``gray``'s pixels."""
        big = cv2.resize(gray, None, fx=f, fy=f, interpolation=cv2.INTER_LINEAR)
        return {name: (c + 0.5) / f - 0.5 for name, c in self.corners(big).items()}

    def _window(self, marker: str, T_cm: pin.SE3, shape: tuple[int, ...]) -> tuple[int, int, int, int] | None:
        """Pixel bounds (x0, y0, x1, y1) around the marker at ``T_cm``, with a margin of
        half its size and 16 pixels; None when it is behind the camera or not in the image."""
        mk = self._by_name.get(marker)
        if mk is None:
            return None
        points = (T_cm.rotation @ (2.0 * marker_corners(mk.size)).T).T + T_cm.translation
        if np.any(points[:, 2] <= 1e-3):
            return None
        uv = self.intrinsics.project(points)
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        margin = 0.5 * (hi - lo).max() + 16.0
        height, width = shape[:2]
        x0, y0 = int(max(lo[0] - margin, 0)), int(max(lo[1] - margin, 0))
        x1, y1 = int(min(hi[0] + margin, width)), int(min(hi[1] + margin, height))
        return (x0, y0, x1, y1) if x1 - x0 > 8 and y1 - y0 > 8 else None

    def corners(self, image: np.ndarray) -> dict[str, np.ndarray]:
        """The corners (4, 2) of each declared marker found in ``image`` (RGB or gray),
        in OpenCV's pixel-centre convention."""
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        out: dict[str, np.ndarray] = {}
        for name, detector in self._detectors.items():
            corners, ids, _ = detector.detectMarkers(gray)
            if ids is None:
                continue
            for c, marker_id in zip(corners, ids.reshape(-1)):
                mk = self._by_code.get((name, int(marker_id)))
                if mk is not None:
                    out[mk.name] = c.reshape(4, 2).astype(float) - _CORNER_OFFSET[self.refinement]
        if self.refinement == "edges":
            out = {name: edge_corners(gray, c, modules(self._by_name[name].dictionary)) for name, c in out.items()}
        return out

    def pose(self, marker: str, pixels: np.ndarray, camera_pose: pin.SE3 | None = None) -> MarkerObservation | None:
        """The pose of ``marker`` whose corners are ``pixels`` (None if PnP fails)."""
        mk = self._by_name[marker]
        obj = marker_corners(mk.size)
        ok, rvec, tvec = cv2.solvePnP(obj, pixels, self.intrinsics.K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            return None
        T_cm = _se3(rvec, tvec)
        projected = self.intrinsics.project((T_cm.rotation @ obj.T).T + T_cm.translation)
        rms = float(np.sqrt(np.mean(np.sum((projected - pixels) ** 2, axis=1))))
        T_wc = camera_pose if camera_pose is not None else pin.SE3.Identity()
        return MarkerObservation(mk.name, pixels, T_cm, T_wc * T_cm, rms)
