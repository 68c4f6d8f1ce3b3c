"""Marker plates: they decode to their id, with the declared quiet zone."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from manipulation.vision.markers import ALIGN, DICTIONARIES, QUIET_ZONE, TEXTURE_PIXELS, dictionary, marker_corners, marker_plate


@pytest.mark.parametrize("name", sorted(DICTIONARIES))
def test_plate_decodes_to_its_id(name):
    plate = marker_plate(name, 3)
    assert plate.image.shape == (TEXTURE_PIXELS, TEXTURE_PIXELS)
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary(name)).detectMarkers(plate.image)
    assert ids is not None and ids.reshape(-1).tolist() == [3]
    side = np.linalg.norm(corners[0][0][1] - corners[0][0][0])
    assert side == pytest.approx(plate.square_pixels, abs=2)


def test_quiet_zone_and_plate_side():
    plate = marker_plate("DICT_4X4_50", 7)
    margin = (plate.image.shape[1] - plate.square_pixels) / 2
    assert margin / plate.square_pixels == pytest.approx(1 / 6)  # one cell of the 6
    assert np.all(plate.image[: int(margin)] == 255)  # white all round
    assert plate.side(0.04) == pytest.approx(0.04 * TEXTURE_PIXELS / plate.square_pixels)
    assert math.isclose(plate.side(0.04), 0.0533, rel_tol=0.01)


@pytest.mark.parametrize("name", sorted(DICTIONARIES))
def test_every_cell_edge_on_the_texel_grid_of_the_coarse_mip_levels(name):
    """A mip level's texel holding an edge would render it displaced (module docstring)."""
    plate = marker_plate(name, 3)
    cells = plate.square_pixels // (dictionary(name).markerSize + 2)
    margin = (plate.image.shape[1] - plate.square_pixels) // 2
    assert cells % ALIGN == 0 and margin % ALIGN == 0 and margin >= QUIET_ZONE * plate.square_pixels


def test_corners_in_opencv_order():
    c = marker_corners(0.1)
    assert c[0].tolist() == [-0.05, 0.05, 0.0]  # top-left: x right, y up
    assert np.cross(c[1] - c[0], c[3] - c[0])[2] < 0  # clockwise seen from +z, as OpenCV lists them
