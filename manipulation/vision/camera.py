"""Pinhole intrinsics in OpenCV's convention, derived from a camera's field of view or
from a MuJoCo camera.

OpenCV puts integer pixel coordinates at pixel centres, so the optical axis of a
W x H image with a centred principal point projects to ((W - 1)/2, (H - 1)/2):

    K = [[f, 0, W/2 - 1/2], [0, f, H/2 - 1/2], [0, 0, 1]],    f = (H/2) / tan(fovy/2).

MuJoCo renders with square pixels and fovy vertical. A camera with explicit intrinsics
(``sensorsize`` non-zero) has focal lengths and a principal-point offset in length units;
MuJoCo shifts the image the other way from OpenCV, hence the minus signs (checked against
depth images).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from manipulation.scene.visibility import pinhole_matrix


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera without distortion: image size and K's entries (pixels)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def fovy(self) -> float:
        return 2.0 * math.atan(0.5 * self.height / self.fy)

    @classmethod
    def from_fovy(cls, resolution: tuple[int, int], fovy: float) -> "Intrinsics":
        """Square pixels, centred principal point; ``resolution`` is (width, height), ``fovy`` radians."""
        K = pinhole_matrix(resolution, fovy)
        return cls(int(resolution[0]), int(resolution[1]), K[0, 0], K[1, 1], K[0, 2], K[1, 2])

    @classmethod
    def from_mujoco(cls, model, camera: int, resolution: tuple[int, int] | None = None) -> "Intrinsics":
        """The intrinsics of camera ``camera`` of a compiled ``mujoco.MjModel`` rendered at
        ``resolution`` (default: the camera's own)."""
        width, height = resolution or tuple(int(x) for x in model.cam_resolution[camera])
        sensor = np.asarray(model.cam_sensorsize[camera], dtype=float)
        if not np.any(sensor):
            return cls.from_fovy((width, height), math.radians(float(model.cam_fovy[camera])))
        fx_len, fy_len, px_len, py_len = (float(v) for v in model.cam_intrinsic[camera])
        fx, fy = fx_len / sensor[0] * width, fy_len / sensor[1] * height
        px, py = px_len / sensor[0] * width, py_len / sensor[1] * height
        return cls(width, height, fx, fy, 0.5 * width - 0.5 - px, 0.5 * height - 0.5 - py)

    def project(self, points_camera: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) of points (N, 3) given in the camera frame (z forward)."""
        p = np.asarray(points_camera, dtype=float)
        return np.column_stack((self.fx * p[:, 0] / p[:, 2] + self.cx, self.fy * p[:, 1] / p[:, 2] + self.cy))

    def sees(self, point_camera: np.ndarray, margin: float = 0.0) -> bool:
        """Whether a point (camera frame) projects inside the image, ``margin`` pixels in."""
        if point_camera[2] <= 0:
            return False
        u, v = self.project(np.asarray(point_camera, dtype=float)[None, :])[0]
        return bool(margin - 0.5 <= u <= self.width - 0.5 - margin and margin - 0.5 <= v <= self.height - 0.5 - margin)
