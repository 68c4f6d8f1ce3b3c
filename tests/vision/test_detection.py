"""Marker poses from rendered images against MuJoCo's ground truth."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.simulation import Simulator
from manipulation.vision import Intrinsics, MarkerDetector
from tests.simulation.conftest import compiled, grasp_configuration
from tests.vision.conftest import marker_scene, pose_error, true_marker_pose


def _random_placements(n: int, spread: float, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield pin.SE3(pin.utils.rotate("z", rng.uniform(-np.pi, np.pi)), np.array([*rng.uniform(-spread, spread, 2), 0.0]))


def _errors(size: float, n: int, seed: int) -> np.ndarray:
    """Translation (m) and rotation (rad) errors of ``n`` random placements of a marker of
    side ``size`` seen from 0.5 m, 0.6 rad off its normal."""
    scene, mj = marker_scene(size=size, distance=0.5, tilt=0.6)
    detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids["cam"]))
    out = []
    with Simulator(mj) as sim:
        for placement in _random_placements(n, 0.05, seed):
            sim.set_object_pose("box", placement)
            seen = detector.detect(sim.render("cam"), sim.camera_pose("cam"))["box/tag"]
            assert seen.distance == pytest.approx(0.5, abs=0.06)
            assert seen.reprojection_error < 0.5
            out.append(pose_error(true_marker_pose(scene, sim.configuration(), "box/tag"), seen.world_marker))
    return np.array(out)


def test_pose_within_2mm_and_1deg_at_half_a_metre():
    errors = _errors(size=0.06, n=10, seed=4)
    assert errors[:, 0].max() < 2e-3 and errors[:, 1].max() < np.radians(1.0)


def test_a_4cm_marker_at_half_a_metre():
    """panda_box's marker: about 45 pixels wide at 0.5 m. AprilTag corners are within
    0.1-0.4 px, which leaves an occasional rotation error above 1 degree."""
    errors = _errors(size=0.04, n=12, seed=4)
    assert errors[:, 0].max() < 3e-3 and np.median(errors[:, 0]) < 1.5e-3
    assert np.median(errors[:, 1]) < np.radians(0.5) and errors[:, 1].max() < np.radians(2.0)


def test_body_pose_from_the_marker():
    scene, mj = marker_scene()
    detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids["cam"]))
    with Simulator(mj) as sim:
        placement = pin.SE3(pin.utils.rotate("z", 0.7), np.array([0.02, -0.03, 0.0]))
        sim.set_object_pose("box", placement)
        seen = detector.detect(sim.render("cam"), sim.camera_pose("cam"))["box/tag"]
    body_marker = scene.model.frames[scene.markers["box/tag"].frame_id].placement
    translation, rotation = pose_error(placement, seen.body_pose(body_marker))
    assert translation < 3e-3 and rotation < np.radians(1.0)


def test_fixed_camera_of_panda_box():
    """0.55-0.8 m away at a grazing angle, a 4 cm marker: the bound is looser than at 0.5 m."""
    scene, mj = compiled("panda_box")
    detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids["scene"]))
    rng = np.random.default_rng(1)
    with Simulator(mj) as sim:
        for _ in range(5):
            xy = rng.uniform([0.35, -0.25], [0.65, 0.25])
            sim.set_object_pose("box", pin.SE3(pin.utils.rotate("z", rng.uniform(-np.pi, np.pi)), np.array([*xy, 0.025])))
            seen = detector.detect(sim.render("scene"), sim.camera_pose("scene"))
            translation, rotation = pose_error(true_marker_pose(scene, sim.configuration(), "box/top"), seen["box/top"].world_marker)
            assert translation < 6e-3 and rotation < np.radians(1.0)


def test_wrist_camera_pose_from_forward_kinematics():
    """The wrist camera's pose comes from pinocchio on the simulated joints, not from MuJoCo."""
    scene, mj = compiled("panda_box")
    q = grasp_configuration(scene, "panda/hand", "box/top", scene.q_init, offset=0.15)
    data = scene.model.createData()
    with Simulator(mj, q) as sim:
        pin.framesForwardKinematics(scene.model, data, sim.configuration())
        T_wc = data.oMf[scene.cameras["wrist"].frame_id]
        detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids["wrist"]))
        seen = detector.detect(sim.render("wrist"), T_wc)
    translation, rotation = pose_error(true_marker_pose(scene, q, "box/top"), seen["box/top"].world_marker)
    assert translation < 2e-3 and rotation < np.radians(1.0)


def test_undeclared_markers_and_empty_images_give_nothing():
    scene, mj = compiled("panda_box")
    K = Intrinsics.from_mujoco(mj.model, mj.camera_ids["scene"])
    assert MarkerDetector([], K).detect(np.zeros((480, 640, 3), np.uint8)) == {}
    with Simulator(mj) as sim:
        image = sim.render("scene")
    assert MarkerDetector([], K).detect(image) == {}
    assert set(MarkerDetector(scene.markers.values(), K).detect(image)) == {"box/top"}


def test_expected_poses_give_the_same_result_from_a_window():
    scene, mj = compiled("panda_box")
    detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids["scene"]))
    with Simulator(mj) as sim:
        image, T_wc = sim.render("scene"), sim.camera_pose("scene")
        truth = true_marker_pose(scene, sim.configuration(), "box/top")
    full = detector.detect(image, T_wc)["box/top"]
    near = truth * pin.SE3(pin.utils.rotate("z", 0.3), np.array([0.015, -0.01, 0.0]))
    windowed = detector.detect(image, T_wc, expected={"box/top": near})["box/top"]
    assert np.allclose(windowed.corners, full.corners, atol=1e-3)
    # a wrong belief (behind the camera, or elsewhere) falls back to the whole image
    for wrong in (T_wc * pin.SE3(np.eye(3), np.array([0.0, 0.0, -1.0])), pin.SE3(np.eye(3), np.array([0.5, 0.5, 0.0]))):
        assert np.allclose(detector.detect(image, T_wc, expected={"box/top": wrong})["box/top"].corners, full.corners)


def test_the_same_image_seen_again_gives_the_last_detections_without_searching_it(monkeypatch):
    scene, mj = compiled("panda_box")
    detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids["scene"]))
    with Simulator(mj) as sim:
        image, T_wc = sim.render("scene"), sim.camera_pose("scene")
    first = detector.detect(image, T_wc, thorough=True)
    searched = []
    corners = MarkerDetector.corners
    monkeypatch.setattr(MarkerDetector, "corners", lambda self, im: searched.append(1) or corners(self, im))
    again = detector.detect(image.copy(), T_wc, thorough=True)
    assert set(again) == {"box/top"} and again["box/top"] is first["box/top"] and searched == []
    # another image, camera pose or belief is searched
    moved = T_wc * pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.01]))
    for args in ((image[::-1].copy(), T_wc), (image, moved), (image, T_wc, {"box/top": first["box/top"].world_marker})):
        searched.clear()
        detector.detect(*args, thorough=True)
        assert searched


def _small_marker_shots(distance: float, tilt: float):
    """A 32 mm marker ``distance`` away and ``tilt`` rad off its normal, at 12 placements:
    the detector and (image, camera pose, true marker pose) of each."""
    scene, mj = marker_scene(size=0.032, distance=distance, tilt=tilt)
    detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids["cam"]))
    shots = []
    with Simulator(mj) as sim:
        for placement in _random_placements(12, 0.03, 4):
            sim.set_object_pose("box", placement)
            shots.append((sim.render("cam"), sim.camera_pose("cam"), true_marker_pose(scene, sim.configuration(), "box/tag")))
    return detector, shots


def test_a_small_oblique_marker_missed_in_the_image_is_found_upsampled_where_expected():
    """A 32 mm marker 0.9 m away, 63 deg off its normal: under 2 pixels per cell across."""
    detector, shots = _small_marker_shots(0.9, 1.1)
    plain = sum("box/tag" in detector.corners(image) for image, _, _ in shots)
    seen = [(detector.detect(image, T_wc, expected={"box/tag": truth}).get("box/tag"), truth) for image, T_wc, truth in shots]
    errors = [pose_error(truth, s.world_marker)[0] for s, truth in seen if s is not None]
    assert plain <= 6 and len(errors) >= 10
    assert max(errors) < 0.015


def test_a_marker_missed_upsampled_twice_is_found_at_three_times(monkeypatch):
    """A 32 mm marker 1 m away, 63 deg off its normal: about 1.5 pixels per cell across."""
    import manipulation.vision.detection as detection

    detector, shots = _small_marker_shots(1.0, 1.1)
    found, every = {}, detection.UPSAMPLE
    for factors in ((2,), every):
        monkeypatch.setattr(detection, "UPSAMPLE", factors)
        seen = [detector.detect(image, T_wc, expected={"box/tag": truth}).get("box/tag") for image, T_wc, truth in shots]
        found[factors] = [(s, truth) for s, (_, _, truth) in zip(seen, shots) if s is not None]
    assert len(found[(2,)]) < len(found[every]) >= len(shots) - 1
    assert max(pose_error(truth, s.world_marker)[0] for s, truth in found[every]) < 0.04


def test_a_small_marker_not_where_expected_is_found_by_a_thorough_search_of_the_whole_image():
    """The placements above, each expected 20 cm from where it is (its window misses it):
    the plain search of the whole image finds at most two, the thorough one all but one."""
    detector, shots = _small_marker_shots(1.0, 1.1)
    plain, errors = 0, []
    for image, T_wc, truth in shots:
        wrong = {"box/tag": pin.SE3(truth.rotation, truth.translation + np.array([0.0, 0.2, 0.0]))}
        plain += "box/tag" in detector.detect(image, T_wc, expected=wrong)
        seen = detector.detect(image, T_wc, expected=wrong, thorough=True).get("box/tag")
        if seen is not None:
            errors.append(pose_error(truth, seen.world_marker)[0])
    assert plain <= 2 and len(errors) >= 11
    assert max(errors) < 0.04


def _corner_errors(refinement: str, size: float, distance: float, n: int, seed: int) -> np.ndarray:
    """Pixel errors (n, 4, 2) of the corners found with ``refinement`` against the true
    projection of the rendered plate's face (``PLATE_THICKNESS / 2`` out of the marker frame)."""
    from manipulation.simulation.mjcf import PLATE_THICKNESS
    from manipulation.vision.markers import marker_corners

    scene, mj = marker_scene(size=size, distance=distance, tilt=0.6)
    K = Intrinsics.from_mujoco(mj.model, mj.camera_ids["cam"])
    detector = MarkerDetector(scene.markers.values(), K, refinement)
    face = marker_corners(size) + np.array([0.0, 0.0, PLATE_THICKNESS / 2])
    out = []
    with Simulator(mj) as sim:
        for placement in _random_placements(n, 0.05, seed):
            sim.set_object_pose("box", placement)
            found = detector.corners(sim.render("cam"))["box/tag"]
            T_cm = sim.camera_pose("cam").actInv(true_marker_pose(scene, sim.configuration(), "box/tag"))
            out.append(found - K.project(face @ T_cm.rotation.T + T_cm.translation))
    return np.array(out)


@pytest.mark.parametrize("size, distance", [(0.05, 1.0), (0.06, 0.5)])
def test_corners_from_the_edges_lines_are_nearer_the_truth_than_apriltags(size, distance):
    """The localization's refinement: the lines fitted to the black square's outer edges
    put its corners nearer their true pixels than AprilTag's corners do (RMS 0.11 against
    0.17 px at 1 m, 0.011 against 0.10 px at 0.5 m)."""
    apriltag, edges = (_corner_errors(r, size, distance, n=6, seed=2) for r in ("apriltag", "edges"))
    rms = {k: float(np.sqrt(np.mean(np.sum(e ** 2, axis=-1)))) for k, e in (("apriltag", apriltag), ("edges", edges))}
    assert rms["edges"] < 0.8 * rms["apriltag"] and rms["edges"] < 0.2, rms
