"""Intrinsics agree with what MuJoCo renders (depth images are exact)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from manipulation.simulation import Simulator
from manipulation.vision.camera import Intrinsics
from tests.simulation.conftest import compiled


def test_fovy_intrinsics():
    K = Intrinsics.from_fovy((640, 480), math.radians(60))
    assert K.fx == K.fy == pytest.approx(240 / math.tan(math.radians(30)))
    assert (K.cx, K.cy) == (319.5, 239.5)
    assert K.fovy == pytest.approx(math.radians(60))


def test_mujoco_camera_intrinsics_match_the_declared_camera():
    scene, mj = compiled("panda_box")
    for name, cam in scene.cameras.items():
        assert Intrinsics.from_mujoco(mj.model, mj.camera_ids[name]) == pytest.approx(Intrinsics.from_fovy(cam.resolution, cam.fovy))


def test_projection_matches_the_rendered_depth():
    """Back-projecting depth pixels with K lands on the box's top face (z = 0.05 in the world)."""
    scene, mj = compiled("panda_box")
    with Simulator(mj) as sim:
        depth = sim.render("scene", depth=True)
        T_wc = sim.camera_pose("scene")
        top = sim.object_pose("box").translation + [0.0, 0.0, 0.025]
    K = Intrinsics.from_mujoco(mj.model, mj.camera_ids["scene"])
    centre = T_wc.inverse().act(top)
    u, v = np.round(K.project(centre[None, :])[0]).astype(int)
    heights = []
    for du in (-2, 0, 2):
        for dv in (-2, 0, 2):
            z = float(depth[v + dv, u + du])
            ray = np.array([(u + du - K.cx) / K.fx, (v + dv - K.cy) / K.fy, 1.0])
            heights.append(T_wc.act(ray * z)[2])
    assert np.allclose(heights, top[2], atol=2e-4)


def test_sees():
    K = Intrinsics.from_fovy((640, 480), 1.0)
    assert K.sees(np.array([0.0, 0.0, 1.0]))
    assert not K.sees(np.array([0.0, 0.0, -1.0]))
    assert not K.sees(np.array([2.0, 0.0, 1.0]))
