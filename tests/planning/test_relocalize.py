"""Re-localization: a measured configuration lands in the state whose constraints it
meets within tolerance, with the measured poses snapped on their placement or grasp."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.planning.numerical import GraphConstraints
from manipulation.planning.relocalize import NotLocalized, relocalize
from tests.execution.conftest import graph_of, plan_of, scene_of


@pytest.fixture(scope="module")
def box():
    scene, graph = scene_of("panda_box"), graph_of("panda_box")
    return scene, graph, GraphConstraints.of(scene, graph)


def _with_box(scene, q, xyz, rpy=(0.0, 0.0, 0.0)):
    out = q.copy()
    i = scene.objects["box"].idx_q
    out[i:i + 7] = pin.SE3ToXYZQUAT(pin.SE3(pin.utils.rpyToMatrix(*rpy), np.asarray(xyz, dtype=float)))
    return out


def test_a_box_seen_beside_its_place_is_free_and_snapped_onto_the_table(box) -> None:
    scene, graph, gc = box
    q = _with_box(scene, scene.q_init, [0.55, -0.12, 0.029], [0.02, -0.01, 0.7])
    located = relocalize(scene, graph, gc, q)
    assert located.state == "free"
    pose = scene.object_pose(located.q, "box")
    assert pose.translation[:2] == pytest.approx([0.55, -0.12], abs=1e-3)  # where it is seen (its tilt undone), on the table
    assert pose.translation[2] == pytest.approx(0.0251, abs=1e-4)
    assert pin.utils.matrixToRpy(pose.rotation) == pytest.approx([0.0, 0.0, 0.7], abs=2e-2)
    assert np.array_equal(located.q[scene.robot_slice()], q[scene.robot_slice()])
    assert located.candidates[0].score <= 1 < located.candidates[-1].score


def test_a_box_in_the_closed_hand_is_grasped_and_an_empty_hand_rules_the_grasp_out(box) -> None:
    scene, graph, gc = box
    plan = plan_of("panda_box")
    carried = next(s for s in plan.segments if s.from_state == "panda/hand grasps box/top")
    q = np.asarray(carried.waypoints[len(carried.waypoints) // 2], dtype=float)
    i = scene.objects["box"].idx_q
    q[i:i + 3] += [0.004, -0.003, 0.002]  # the grasp believed a few millimetres off
    assert relocalize(scene, graph, gc, q).state == "panda/hand grasps box/top"
    with pytest.raises(NotLocalized, match="no state"):
        relocalize(scene, graph, gc, q, empty_grippers=frozenset({"panda/hand"}))


@pytest.mark.parametrize("xyz, rpy, why", [([0.5, -0.2, 0.025], [1.5708, 0, 0], "90 deg"),  # tipped onto a side
                                           ([0.5, -0.75, -0.4], [0, 0, 0], "mm")])  # fallen off the table
def test_a_box_in_no_state_cannot_be_localized(box, xyz, rpy, why) -> None:
    scene, graph, gc = box
    with pytest.raises(NotLocalized, match=why) as e:
        relocalize(scene, graph, gc, _with_box(scene, scene.q_init, xyz, rpy))
    assert e.value.exit_code == 4 and "can no longer be reached" in str(e.value)
