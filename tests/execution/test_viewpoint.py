"""Where to look from (execution/viewpoint.py): a configuration from which a camera sees an
object the robot's arm hides, or that no camera sees from where the arm is."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.execution.viewpoint import Viewpoints
from manipulation.planning.validation.segment import SegmentValidator
from manipulation.scene import build_scene
from manipulation.spec import load_problem
from tests.execution.conftest import scene_of

UR3_CAMERA = "benchmarks/problems/ur3_box_table_camera.yaml"


def _box_at(scene, q: np.ndarray, xyz, yaw: float = 0.0) -> tuple[np.ndarray, pin.SE3]:
    q = q.copy()
    M = pin.SE3(pin.utils.rotate("z", yaw), np.array(xyz, dtype=float))
    i = scene.objects["box"].idx_q
    q[i:i + 7] = pin.SE3ToXYZQUAT(M)
    return q, M


def test_a_box_the_arm_hides_from_the_one_fixed_camera_is_seen_from_a_configuration_nearby() -> None:
    scene = build_scene(load_problem(UR3_CAMERA))
    views, free = Viewpoints(scene), SegmentValidator(scene, scene.problem.planner.collision_step).is_free
    q, box = _box_at(scene, scene.q_init, (0.2, 0.0, 0.02))
    q[:6] = [-0.896, -0.834, 1.775, 0.254, 0.223, 0.23]  # the tool between the camera and the box's top
    camera = views._views("box")[0]
    pin.framesForwardKinematics(scene.model, views.data, q)
    assert camera(views.data).reason == "occluded" and free(q)
    view = views.search(q, {"box": box}, free, np.random.default_rng(0))
    assert view is not None and views.sees(view, ("box",)) and free(view)
    assert np.array_equal(view[6:], q[6:])  # only the arm moves
    # the closest of the draws: no larger joint move than a uniform draw would take
    assert np.max(np.abs(view[:6] - q[:6])) < 1.5


def test_a_box_outside_the_fixed_camera_view_is_looked_at_with_the_wrist_camera() -> None:
    scene = scene_of("panda_box")
    views, free = Viewpoints(scene), SegmentValidator(scene, scene.problem.planner.collision_step).is_free
    q, box = _box_at(scene, scene.q_init, (0.61, -0.34, 0.025), 0.4)  # the table's far corner
    assert not views.sees(q, ("box",))
    view = views.search(q, {"box": box}, free, np.random.default_rng(1))
    assert view is not None and free(view)
    pin.framesForwardKinematics(scene.model, views.data, view)
    seen = {c.camera.name: c(views.data).reason for c in views._views("box")}
    assert seen == {"scene": "outside", "wrist": "visible"}
    assert np.array_equal(view[7:], q[7:])  # the box where it was estimated


def test_no_configuration_is_returned_when_none_is_free() -> None:
    scene = build_scene(load_problem(UR3_CAMERA))
    q, box = _box_at(scene, scene.q_init, (0.2, 0.0, 0.02))
    assert Viewpoints(scene).search(q, {"box": box}, lambda q: False, np.random.default_rng(0)) is None
