import numpy as np
import pytest

from manipulation.graph import compile_graph
from manipulation.planning.validation.check import PlanChecker
from manipulation.planning.validation.clearance import is_free_motion, pair_margins, with_security_margin
from manipulation.planning.planner import plan
from manipulation.planning.problem import BadStartOrGoal, PlanningProblem
from ..conftest import scene_of


def _pairs_between(scene, owner_a: str, owner_b: str) -> list[int]:
    owners = scene.geometry_owner
    return [k for k, p in enumerate(scene.geom.collisionPairs) if {owners[p.first], owners[p.second]} == {owner_a, owner_b}]


def test_transits_and_transfers_keep_the_margin_approaches_do_not() -> None:
    scene = scene_of("dual_arm_handover")
    graph = compile_graph(scene)
    free = {t.name for t in graph.transitions if is_free_motion(scene, graph, t)}
    assert "Loop | f" in free and "left/gripper > bar/left_end | f_01" in free  # transit to the pregrasp
    assert "left/gripper < bar/left_end | 0-0_43" in free  # transfer to the preplace
    assert "left/gripper > bar/left_end | f_12" not in free  # pregrasp -> grasp
    assert "left/gripper < bar/left_end | 0-0_32" not in free  # preplace -> placed
    # a handover has no intersec: the pregrasp leads to the state with both grasps
    assert "right/gripper > bar/right_end | 0-0_01" in free
    assert "right/gripper > bar/right_end | 0-0_12" not in free
    assert "left/gripper < bar/left_end | 0-0:1-1_21" not in free  # the left hand lets go


def test_pairs_rigid_on_the_leaf_keep_no_margin() -> None:
    scene = scene_of("dual_arm_handover")
    graph = compile_graph(scene)
    transfer = pair_margins(scene, graph, "Loop | 0-0", 0.01)  # the left arm holds the bar
    transit = pair_margins(scene, graph, "Loop | f", 0.01)
    bar_left, bar_right = _pairs_between(scene, "bar", "left"), _pairs_between(scene, "bar", "right")
    bar_tables = _pairs_between(scene, "bar", "left_table") + _pairs_between(scene, "bar", "right_table")
    left_wrist = {int(scene.model.frames[scene.grippers["left/gripper"].frame_id].parentJoint)}
    joints = [go.parentJoint for go in scene.geom.geometryObjects]
    cp = scene.geom.collisionPairs
    on_wrist = [k for k in bar_left if {joints[cp[k].first], joints[cp[k].second]} & left_wrist]
    assert on_wrist and np.all(transfer[on_wrist] == 0.0)  # held bar and the hand holding it (fingers included)
    assert np.all(transfer[bar_right] == 0.01) and np.all(transfer[bar_tables] == 0.01)
    assert np.all(transit[bar_tables] == 0.0)  # the placed bar and the tables are both still
    arm = [k for k in bar_left if joints[cp[k].first] > 0 and joints[cp[k].second] > 0]  # the base is still too
    assert arm and np.all(transit[arm] == 0.01)
    assert np.all(transit[[k for k in bar_left if k not in arm]] == 0.0)
    assert np.all(pair_margins(scene, graph, "left/gripper > bar/left_end | f_12", 0.01) == 0.0)
    assert np.all(pair_margins(scene, graph, "Loop | f", 0.0) == 0.0)


def test_check_plan_names_the_pair_closer_than_the_margin() -> None:
    # seed 1 of ur3_spheres planned without a margin carries a sphere closer than 1 cm to the other
    scene = scene_of("ur3_spheres")
    result = plan(with_security_margin(scene, 0.0), "sequence", 1, 60)
    assert PlanChecker(with_security_margin(scene, 0.0)).failures(result) == []
    failures = PlanChecker(with_security_margin(scene, 0.01)).failures(result)
    assert len(failures) == 1 and "closer than the security margin (0.01 m)" in failures[0].what
    assert "sphere" in failures[0].what and " m apart" in failures[0].what
    # planned with it, the same seed keeps it
    assert PlanChecker(with_security_margin(scene, 0.01)).failures(plan(with_security_margin(scene, 0.01), "sequence", 1, 60)) == []


def test_an_init_closer_than_the_margin_is_refused_with_the_pair() -> None:
    # the ur3's shoulder starts 8.7 cm above the table
    scene = with_security_margin(scene_of("ur3_box_table"), 0.2)
    with pytest.raises(BadStartOrGoal, match=r"closer than planner.security_margin \(0.2 m\): .* <-> .* m apart"):
        PlanningProblem.of(scene, 0, 10.0)
    PlanningProblem.of(with_security_margin(scene, 0.01), 0, 10.0)
