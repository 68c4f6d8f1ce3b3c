"""Lines of sight against the robot's own geometry (execution/occlusion.py), on
panda_box's fixed camera."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.execution.occlusion import RobotOcclusion
from tests.execution.conftest import scene_of


def _at(scene, q):
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    return data


def test_a_marker_behind_a_robot_link_is_hidden_and_one_in_the_open_is_not() -> None:
    scene = scene_of("panda_box")
    occlusion = RobotOcclusion(scene)
    q = scene.q_init.copy()
    data = _at(scene, q)
    camera = pin.SE3(np.eye(3), np.array([1.0, 0.0, 0.45]))  # the fixed camera's centre
    gdata = pin.GeometryData(scene.geom)
    pin.updateGeometryPlacements(scene.model, data, scene.geom, gdata)
    link = next(k for k, g in enumerate(scene.geom.geometryObjects) if "link4" in g.name)
    p = gdata.oMg[link].translation
    behind = pin.SE3(np.eye(3), p + 0.3 * (p - camera.translation))  # beyond the link, seen from the camera
    assert occlusion.hides(data, camera, behind, 0.04)
    box = scene.object_pose(q, "box") * pin.SE3(np.eye(3), np.array([0, 0, 0.025]))  # its top marker, on the table
    assert not occlusion.hides(data, camera, box, 0.04)


def test_the_robot_hides_a_marker_only_where_its_joints_put_it() -> None:
    scene = scene_of("panda_box")
    occlusion = RobotOcclusion(scene)
    camera = pin.SE3(np.eye(3), np.array([1.0, 0.0, 0.45]))
    q = scene.q_init.copy()
    data = _at(scene, q)
    gdata = pin.GeometryData(scene.geom)
    pin.updateGeometryPlacements(scene.model, data, scene.geom, gdata)
    hand = next(k for k, g in enumerate(scene.geom.geometryObjects) if "hand" in g.name)
    p = gdata.oMg[hand].translation
    d = p - camera.translation
    behind = pin.SE3(np.eye(3), p + 0.1 * d / np.linalg.norm(d))  # 10 cm beyond the hand
    assert occlusion.hides(data, camera, behind, 0.04)
    q[0] += 1.2  # the arm swung aside about its first joint
    assert not occlusion.hides(_at(scene, q), camera, behind, 0.04)


def test_a_marker_seen_too_far_along_the_line_of_sight_is_brought_to_its_height() -> None:
    from manipulation.execution.perception import along_the_ray_to_height

    camera = np.array([0.8, 0.0, 0.45])
    true = np.array([0.19, 0.004, 0.04])
    seen = pin.SE3(pin.utils.rotate("z", 0.1), camera + 1.025 * (true - camera))  # 2.5 % too far: 1.9 cm
    fixed = along_the_ray_to_height(camera, seen, 0.04)
    assert np.linalg.norm(fixed.translation - true) < 1e-9 and np.allclose(fixed.rotation, seen.rotation)
    # lifted (held, fallen on something): not on the model's support, left as seen
    lifted = pin.SE3(np.eye(3), np.array([0.19, 0.0, 0.10]))
    assert along_the_ray_to_height(camera, lifted, 0.04) == lifted
    # a line of sight nearly level says little about height
    level = pin.SE3(np.eye(3), np.array([0.19, 0.0, 0.44]))
    assert along_the_ray_to_height(camera, level, 0.43) == level
