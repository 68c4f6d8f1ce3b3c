"""Fiducial markers: the OpenCV dictionaries a problem may name, and the printed image of
a marker (its black square plus a white quiet zone), as the simulation textures it.

A marker of side ``size`` is the black square of ``modules`` x ``modules`` cells (the
code and its one-cell black border). The printed plate adds a white quiet zone of
``QUIET_ZONE * size`` on each side, so its side is ``(1 + 2 QUIET_ZONE) size``.
"""

from __future__ import annotations

import functools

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


@functools.cache
def dictionary(name: str) -> cv2.aruco.Dictionary:
    """The OpenCV dictionary called ``name`` (e.g. ``DICT_4X4_50``)."""
    return cv2.aruco.getPredefinedDictionary(DICTIONARIES[name])


def modules(name: str) -> int:
    """Cells across the black square: the code bits plus the black border on both sides."""
    return dictionary(name).markerSize + 2 * BORDER_BITS


def plate_side(size: float) -> float:
    """Side (m) of the printed plate of a marker whose black square is ``size``."""
    return size * (1.0 + 2.0 * QUIET_ZONE)


def marker_image(name: str, marker_id: int, pixels: int = 240) -> np.ndarray:
    """The printed plate, grayscale uint8 with rows from top to bottom: the black square
    of about ``pixels`` pixels and the white quiet zone around it. Cells are a whole
    multiple of 8 pixels so that cells stay sharp and the margin is exactly
    ``QUIET_ZONE`` of the square."""
    n = modules(name)
    side = n * 8 * max(1, round(pixels / n / 8))
    square = cv2.aruco.generateImageMarker(dictionary(name), int(marker_id), side, borderBits=BORDER_BITS)
    margin = round(side * QUIET_ZONE)
    return cv2.copyMakeBorder(square, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255)


def marker_corners(size: float) -> np.ndarray:
    """The black square's corners in the marker frame (z out of the face, x right, y up),
    in OpenCV's order (top-left, top-right, bottom-right, bottom-left), shape (4, 3)."""
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
