"""The benchmark's oracle of infeasible draws (execution/bench.py, off_every_support): an
object the simulator's world puts on no support is in no state of any graph."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.execution.bench import off_every_support
from manipulation.scene import build_scene
from manipulation.spec import load_problem
from tests.execution.conftest import scene_of


def _with_box(scene, xyz, R=np.eye(3)) -> np.ndarray:
    q = scene.q_init.copy()
    i = scene.objects["box"].idx_q
    q[i:i + 7] = pin.SE3ToXYZQUAT(pin.SE3(R, np.array(xyz, dtype=float)))
    return q


def test_a_cube_lying_on_a_side_is_on_no_support_and_one_slightly_tilted_is() -> None:
    scene = scene_of("panda_box")
    assert off_every_support(scene, scene.q_init) == {}
    tipped = off_every_support(scene, _with_box(scene, (0.5, -0.2, 0.025), pin.utils.rotate("x", np.pi / 2)))
    assert set(tipped) == {"box"} and "90 deg from lying on 'table/top'" in tipped["box"]
    # leaning on a finger by 8 deg: within what re-localization accepts
    assert off_every_support(scene, _with_box(scene, (0.5, -0.2, 0.027), pin.utils.rotate("y", 0.14))) == {}


def test_a_box_past_the_edge_of_the_table_polygon_is_on_no_support() -> None:
    scene = build_scene(load_problem("benchmarks/problems/ur3_box_table_camera.yaml"))  # the polygon starts at x = 0.1
    assert off_every_support(scene, _with_box(scene, (0.11, 0.0, 0.02))) == {}
    assert off_every_support(scene, _with_box(scene, (0.085, 0.0, 0.02))) == {}  # 15 mm past: within the tolerance
    off = off_every_support(scene, _with_box(scene, (0.012, -0.013, 0.02)))
    assert "88 mm outside its polygon" in off["box"]
    assert "box" in off_every_support(scene, _with_box(scene, (0.2, 0.0, 0.1)))  # 8 cm above the table
