"""A scene built for vision tests: a box with a marker on its top face, a camera that
looks at it from ``distance`` with its axis ``tilt`` radians off the face normal."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.scene import Scene, build_scene
from manipulation.simulation import MujocoScene, build_mujoco_model
from manipulation.spec.loader import parse_problem

FACE = 0.025  # the marker face's height above the box frame


def _looking_down(distance: float, tilt: float) -> tuple[list[float], list[float]]:
    """Camera position and quaternion (x y z w), OpenCV frame, aimed at (0, 0, FACE)."""
    z = np.array([-math.sin(tilt), 0.0, -math.cos(tilt)])
    x = np.array([0.0, -1.0, 0.0])
    R = np.column_stack((x, np.cross(z, x), z))
    position = [distance * math.sin(tilt), 0.0, FACE + distance * math.cos(tilt)]
    return position, [float(c) for c in pin.Quaternion(R).coeffs()]


def marker_problem(size: float, distance: float, tilt: float, **execution) -> str:
    position, quat = _looking_down(distance, tilt)
    settings = ", ".join(f"{k}: {v}" for k, v in execution.items())
    return f"""
name: vision_bench
robots:
  ur3:  # out of the camera's view
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    base: {{xyz: [0, 3, 0]}}
objects:
  box:
    shape: {{type: box, size: [0.07, 0.07, 0.05]}}
    color: [0.9, 0.5, 0.1, 1]
    markers:
      tag: {{dictionary: DICT_4X4_50, id: 3, size: {size}, pose: {{xyz: [0, 0, {FACE}]}}}}
environment:
  table:
    shape: {{type: box, size: [1, 1, 0.02]}}
    pose: {{xyz: [0, 0, -0.036]}}
cameras:
  cam: {{pose: {{xyz: {position}, quat: {quat}}}, resolution: [640, 480], fovy: 0.785}}
workspace: {{lower: [-1, -1, -0.1], upper: [3, 1, 1]}}
init:
  robots: {{ur3: [0, 0, 0, 0, 0, 0]}}
  objects: {{box: {{xyz: [0, 0, 0]}}}}
execution: {{{settings}}}
"""


def marker_scene(size: float = 0.05, distance: float = 0.5, tilt: float = 0.6, **execution) -> tuple[Scene, MujocoScene]:
    scene = build_scene(parse_problem(marker_problem(size, distance, tilt, **execution), Path("vision_bench.yaml")))
    return scene, build_mujoco_model(scene)


def true_marker_pose(scene: Scene, q: np.ndarray, marker: str) -> pin.SE3:
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    return data.oMf[scene.markers[marker].frame_id].copy()


def pose_error(A: pin.SE3, B: pin.SE3) -> tuple[float, float]:
    """Translation (m) and rotation (rad) from A to B."""
    d = A.inverse() * B
    return float(np.linalg.norm(d.translation)), float(np.linalg.norm(pin.log3(d.rotation)))
