"""Visibility of a marker from a camera: the pregrasp that ``manip plan`` chooses on
panda_box sees the marker, configurations that hide it are rejected for the right
reason, the projection is OpenCV's, and the planner's requirement names what exists."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pinocchio as pin
import pytest

from manipulation.errors import ProblemError
from manipulation.planning.plan_file import Plan, read_plan
from manipulation.scene import Scene, build_scene
from manipulation.scene.visibility import VisibilityChecker, camera_matrix, marker_visibility, square_corners
from manipulation.spec import load_problem

from .conftest import bundled_scene

PREGRASP = "panda/hand > box/top | f_pregrasp"
REQUIREMENT = "visibility: [{camera: wrist, marker: box/top, max_angle: 1.0, margin: 5, waypoints: [pregrasp]}]"
# a 4 mm ball halfway between the fixed camera and the marker of the box at the start: on
# the line to the marker's centre, 6 mm and more from the lines to its corners
BALL = """  ball:
    shape: {type: sphere, radius: 0.004}
    pose: {xyz: [0.75, -0.1, 0.25]}
"""


@pytest.fixture(scope="module")
def planned(panda_box_plan: Path) -> Plan:
    return read_plan(panda_box_plan)


def _pregrasp(plan: Plan) -> np.ndarray:
    return next(s for s in plan.segments if s.to_state == PREGRASP).waypoints[-1]


def _wrist(scene: Scene, margin_px: float = 5.0) -> VisibilityChecker:
    return VisibilityChecker(scene, "wrist", "box/top", max_angle=1.0, margin_px=margin_px, min_side_px=20.0)


# ---------------------------------------------------------------- the planned approach
def test_the_planned_pregrasps_see_the_marker(planned: Plan) -> None:
    scene = bundled_scene("panda_box")
    ends = [s.waypoints[-1] for s in planned.segments if s.to_state == PREGRASP]
    assert len(ends) == 2  # the grasp at the start and the retreat after the release
    for q in ends:
        seen = marker_visibility(scene, q, "wrist", "box/top", max_angle=1.0, margin_px=5.0, min_side_px=20.0)
        assert seen.visible, str(seen)
        assert seen.angle < 1.0 and 0.05 < seen.distance < 0.3 and seen.side_px > 60
        assert np.all((seen.pixels > 4.5) & (seen.pixels < np.array([634.5, 474.5])))


# ---------------------------------------------------------------- hidden markers
def test_a_marker_turned_away_is_rejected(planned: Plan) -> None:
    scene = bundled_scene("panda_box")
    q = _pregrasp(planned).copy()
    i = scene.objects["box"].idx_q
    q[i + 3:i + 7] = [1.0, 0.0, 0.0, 0.0]  # upside down: the marker faces the table
    seen = _wrist(scene)(q)
    assert seen.reason == "facing_away" and not seen.visible
    assert seen.angle > 2.0 and "faces away" in str(seen)


def test_a_camera_looking_elsewhere_names_the_corner_and_edge(planned: Plan) -> None:
    scene = bundled_scene("panda_box")
    q = _pregrasp(planned).copy()
    q[5] += 0.5  # the wrist's pitch joint turns the camera away
    seen = _wrist(scene)(q)
    assert seen.reason == "outside" and seen.overshoot_px > 1.0
    u, v = seen.pixels[seen.corner]
    lo, width, height = 5.0 - 0.5, 640, 480
    past = {"left": lo - u, "right": u - (width - 1 - lo), "top": lo - v, "bottom": v - (height - 1 - lo)}
    assert past[seen.edge] == pytest.approx(seen.overshoot_px)
    assert max(past.values()) == pytest.approx(seen.overshoot_px)


def test_the_margin_is_counted_in_pixels_from_the_image_border(planned: Plan) -> None:
    scene = bundled_scene("panda_box")
    q = _pregrasp(planned)
    pixels = _wrist(scene, 0.0)(q).pixels
    inside = min(np.min(pixels + 0.5), np.min(np.array([639.5, 479.5]) - pixels))
    assert _wrist(scene, inside - 1.0)(q).visible
    outside = _wrist(scene, inside + 1.0)(q)
    assert outside.reason == "outside" and outside.overshoot_px == pytest.approx(1.0)


def test_a_marker_too_small_in_the_image_is_too_far() -> None:
    scene = bundled_scene("panda_box")
    checker = VisibilityChecker(scene, "scene", "box/top", max_angle=1.2, margin_px=5.0, min_side_px=40.0)
    seen = checker(scene.q_init)
    assert seen.reason == "too_far" and 15.0 < seen.side_px < 40.0 and seen.distance > 0.6


def test_a_ball_between_camera_and_marker_occludes_it(problem_variant) -> None:
    """The ball misses every ray to a corner: only the frustum to the whole square finds it."""
    scene = build_scene(load_problem(problem_variant("panda_box", ("environment:\n", "environment:\n" + BALL))))
    seen = marker_visibility(scene, scene.q_init, "scene", "box/top", max_angle=1.2)
    assert seen.reason == "occluded" and seen.occluder == "ball/shape"
    assert "hidden by 'ball/shape'" in str(seen)
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, scene.q_init)
    camera = data.oMf[scene.cameras["scene"].frame_id].translation
    corners = [data.oMf[scene.markers["box/top"].frame_id].act(c) for c in square_corners(0.04)]
    ball = np.array([0.75, -0.1, 0.25])
    assert min(_segment_distance(ball, camera, c) for c in corners) > 0.004
    # the same scene without the ball sees the marker
    assert marker_visibility(bundled_scene("panda_box"), scene.q_init, "scene", "box/top", max_angle=1.2).visible


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(a + t * (b - a) - p))


def test_the_pinhole_is_opencvs(planned: Plan) -> None:
    scene = bundled_scene("panda_box")
    for camera, q in (("wrist", _pregrasp(planned)), ("scene", scene.q_init)):
        seen = VisibilityChecker(scene, camera, "box/top", max_angle=1.5)(q)
        data = scene.model.createData()
        pin.framesForwardKinematics(scene.model, data, q)
        cMm = data.oMf[scene.cameras[camera].frame_id].actInv(data.oMf[scene.markers["box/top"].frame_id])
        rvec, _ = cv2.Rodrigues(cMm.rotation)
        expected, _ = cv2.projectPoints(square_corners(0.04), rvec, cMm.translation, camera_matrix(scene.cameras[camera]), np.zeros(5))
        np.testing.assert_allclose(seen.pixels, expected.reshape(4, 2), atol=1e-6)


def test_a_data_with_current_placements_answers_as_the_configuration(planned: Plan) -> None:
    scene = bundled_scene("panda_box")
    q = _pregrasp(planned)
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    checker = _wrist(scene)
    np.testing.assert_array_equal(checker(data).pixels, checker(q).pixels)


# ---------------------------------------------------------------- the setting
@pytest.mark.parametrize("key, wrong, hint", [("camera", "wirst", "Did you mean 'wrist'?"),
                                              ("marker", "box/side", "Known markers: box/top")])
def test_unknown_camera_or_marker_is_a_located_error(problem_variant, key: str, wrong: str, hint: str) -> None:
    right = "wrist" if key == "camera" else "box/top"
    path = problem_variant("panda_box", (REQUIREMENT, REQUIREMENT.replace(f"{key}: {right}", f"{key}: {wrong}")))
    with pytest.raises(ProblemError) as e:
        build_scene(load_problem(path))
    line = next(n for n, text in enumerate(path.read_text().splitlines(), 1) if text.lstrip().startswith("visibility:"))
    assert f"{path}:{line}:" in str(e.value) and f"'{wrong}'" in str(e.value) and hint in str(e.value)
