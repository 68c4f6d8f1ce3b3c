"""Fiducial markers: the OpenCV dictionaries a problem may name, and the printed plate of
a marker (its black square plus a white quiet zone), as the simulation textures it.

A marker of side ``size`` is the black square of ``modules`` x ``modules`` cells (the
code and its one-cell black border). The plate adds a white quiet zone of at least
``QUIET_ZONE * size`` on each side. Its image is ``TEXTURE_PIXELS`` wide, a power of
two: GL's mipmaps of other sizes round odd levels down, which shrinks the marker by up
to a pixel of the level and biases the estimated distance by a few millimetres. Every
edge of the square and of its cells lies on a multiple of ``ALIGN`` texels, so on texel
boundaries of the mip levels up to log2(ALIGN): a mip level box-filters the texture, and
an edge inside one of its texels comes back from the bilinear lookup displaced towards
the white side by up to a tenth of that texel. With 68-texel cells (52-texel margins) the
black squares of tiago_panel's markers, seen at 2 m from 35-46 pixels, rendered 0.1-0.2
pixel too large, mostly at their top and bottom edges, which tilted the fitted panel by
2-3 mrad about its horizontal axis: 0.4 mm at holes 22 cm above the markers.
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
QUIET_ZONE = 0.125  # white margin on each side, at least, as a fraction of the marker side
ALIGN = 16  # texels: the cells' edges on the texel grid of the mip levels up to the 4th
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
    """The plate of marker ``marker_id`` of dictionary ``name``: cells and equal margins
    of whole multiples of ``ALIGN`` texels, the widest cells that leave a quiet zone of
    ``QUIET_ZONE`` at least, ``TEXTURE_PIXELS`` square."""
    n = modules(name)
    cell = next(c for c in range(TEXTURE_PIXELS // n // ALIGN * ALIGN, 0, -ALIGN)
                if (TEXTURE_PIXELS - n * c) % (2 * ALIGN) == 0 and TEXTURE_PIXELS - n * c >= 2 * QUIET_ZONE * n * c)
    square = cv2.aruco.generateImageMarker(dictionary(name), int(marker_id), n * cell, borderBits=BORDER_BITS)
    margin = (TEXTURE_PIXELS - n * cell) // 2
    image = cv2.copyMakeBorder(square, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255)
    return MarkerPlate(image, n * cell)


def marker_corners(size: float) -> np.ndarray:
    """The black square's corners in the marker frame (z out of the face, x right, y up),
    in OpenCV's order (top-left, top-right, bottom-right, bottom-left), shape (4, 3)."""
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
