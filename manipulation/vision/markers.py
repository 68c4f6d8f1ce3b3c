"""Fiducial markers: the OpenCV dictionaries a problem may name, and the printed plate of
a marker (its black square plus a white quiet zone), as the simulation textures it.

A marker of side ``size`` is the black square of ``modules`` x ``modules`` cells (the
code and its one-cell black border). The plate adds a white quiet zone of about
``QUIET_ZONE * size`` on each side. Its image is ``TEXTURE_PIXELS`` wide, a power of
two: GL's mipmaps of other sizes round odd levels down, which shrinks the marker by up
to a pixel of the level and biases the estimated distance by a few millimetres.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

DICTIONARIES = {
    "DICT_4X4_50": cv2.aruco.DICT_4X4_50,
    "DICT_4X4_100": cv2.aruco.DICT_4X4_100,
    "DICT_5X5_50": cv2.aruco.DICT_5X5_50,
    "DICT_5X5_100": cv2.aruco.DICT_5X5_100,
    "DICT_6X6_50": cv2.aruco.DICT_6X6_50,
    "DICT_APRILTAG_16h5": cv2.aruco.DICT_APRILTAG_16h5,
    "DICT_APRILTAG_25h9": cv2.aruco.DICT_APRILTAG_25h9,
    "DICT_APRILTAG_36h11": cv2.aruco.DICT_APRILTAG_36h11,
}
QUIET_ZONE = 0.125  # white margin on each side, as a fraction of the marker side
BORDER_BITS = 1
TEXTURE_PIXELS = 512


@functools.cache
def dictionary(name: str) -> cv2.aruco.Dictionary:
    """The OpenCV dictionary called ``name`` (e.g. ``DICT_4X4_50``)."""
    return cv2.aruco.getPredefinedDictionary(DICTIONARIES[name])


def modules(name: str) -> int:
    """Cells across the black square: the code bits plus the black border on both sides."""
    return dictionary(name).markerSize + 2 * BORDER_BITS


@dataclass(frozen=True)
class MarkerPlate:
    """The printed plate of one marker: grayscale image (rows top to bottom) and the
    width in pixels of its black square."""

    image: np.ndarray
    square_pixels: int

    def side(self, size: float) -> float:
        """Side (m) of the plate when its black square is ``size`` wide."""
        return size * self.image.shape[1] / self.square_pixels


def marker_plate(name: str, marker_id: int) -> MarkerPlate:
    """The plate of marker ``marker_id`` of dictionary ``name``: whole cells, a quiet
    zone of about ``QUIET_ZONE``, ``TEXTURE_PIXELS`` square."""
    n = modules(name)
    cell = round(TEXTURE_PIXELS / ((1.0 + 2.0 * QUIET_ZONE) * n))
    if (n * cell) % 2:
        cell -= 1  # an even square leaves equal margins
    square = cv2.aruco.generateImageMarker(dictionary(name), int(marker_id), n * cell, borderBits=BORDER_BITS)
    margin = (TEXTURE_PIXELS - n * cell) // 2
    image = cv2.copyMakeBorder(square, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255)
    return MarkerPlate(image, n * cell)


def marker_corners(size: float) -> np.ndarray:
    """The black square's corners in the marker frame (z out of the face, x right, y up),
    in OpenCV's order (top-left, top-right, bottom-right, bottom-left), shape (4, 3)."""
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
