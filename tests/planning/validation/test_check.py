"""check-plan on stacks: an object resting on another keeps its pose on it, so a cube
carried with the cube below keeps its reference pose and one sliding on it does not."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.planning.validation.check import PlanChecker

from ..conftest import scene_of


def test_a_stacked_object_is_referred_to_the_object_it_rests_on():
    scene = scene_of("ur3_tower")
    checker = PlanChecker(scene)
    q0 = checker.constraints.state("free").project(scene.q_goal).q  # the tower, 0.1 mm gaps
    stacked = checker._stacked(q0, {})
    frame = {o: scene.objects[o].frame_id for o in scene.objects}
    assert stacked == {"cube_b": frame["cube_a"], "cube_c": frame["cube_b"]}
    ref = checker._object_reference(q0, stacked)
    lifted = q0.copy()
    for o in ("cube_a", "cube_b", "cube_c"):  # the whole tower 1 cm up and 0.3 rad about z
        i = scene.objects[o].idx_q
        M = pin.SE3(pin.utils.rpyToMatrix(0, 0, 0.3), np.array([0, 0, 0.01])) * scene.object_pose(q0, o)
        lifted[i:i + 7] = pin.SE3ToXYZQUAT(M)
    moved = checker._object_reference(lifted, stacked)
    for o in ("cube_b", "cube_c"):
        assert np.max(np.abs(pin.log6(ref[o].inverse() * moved[o]).vector)) < 1e-9
    slid = lifted.copy()
    slid[scene.objects["cube_c"].idx_q] += 0.005
    assert np.max(np.abs(pin.log6(ref["cube_c"].inverse() * checker._object_reference(slid, stacked)["cube_c"]).vector)) > 4e-3
