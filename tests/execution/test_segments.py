"""Segment roles read from the graph: kinds, gripper actions, the place task of the
transfer to preplace, the holder of a handover."""

from __future__ import annotations

from dataclasses import replace

import pytest

from manipulation.execution import PlanMismatch, classify
from tests.execution.conftest import graph_of, plan_of, scene_of


def roles_of(name: str):
    return classify(graph_of(name), scene_of(name), plan_of(name))


def test_pick_and_place_kinds_and_actions() -> None:
    roles = roles_of("ur3_box_table")
    assert [r.kind for r in roles] == ["approach", "grasp", "lift", "transfer", "transfer", "put", "release", "release"]
    assert [r.action for r in roles] == [None, "grasp", None, None, None, None, "release", None]
    assert all(r.gripper == "ur3/gripper" and r.obj == "box" for r in roles)


def test_transfer_to_preplace_places_the_object_as_the_put_does() -> None:
    roles = roles_of("ur3_box_table")
    transfer, put = roles[4], roles[5]
    assert (transfer.surface, transfer.support) == (put.surface, put.support) == ("box/bottom", "table/top")
    assert roles[3].surface is None  # preplace -> grasp: posture only
    assert not any(r.to_goal for r in roles)  # the box ends on the table, placed by the put


def test_an_object_the_plan_leaves_in_a_hand_is_carried_to_its_goal_in_the_world() -> None:
    """romeo_placard ends with the placard in the left hand: its last transfer (a loop of
    that state) servos the placard's world pose; the transfers while both hands hold it
    (a closed chain) and the others do not."""
    from manipulation.planning.planner import plan as run_planner

    scene = scene_of("romeo_placard")
    plan = run_planner(scene, "sequence", 0, 120.0)
    roles = classify(graph_of("romeo_placard"), scene, plan)
    assert [r.index for r in roles if r.to_goal] == [len(roles) - 1]
    last = roles[-1]
    assert (last.kind, last.gripper, last.handle, last.obj) == ("transfer", "romeo/l_hand", "placard/low", "placard")


@pytest.mark.slow
def test_handover_grasps_with_the_second_gripper_then_releases_the_first() -> None:
    roles = roles_of("dual_arm_handover")
    handover = next(r for r in roles if r.kind == "handover")
    assert (handover.gripper, handover.other_gripper, handover.action) == ("right/gripper", "left/gripper", "grasp")
    first_release = next(r for r in roles if r.action == "release")
    assert (first_release.gripper, first_release.other_gripper) == ("left/gripper", "right/gripper")
    assert first_release.index == handover.index + 1


def test_a_plan_of_another_problem_is_refused() -> None:
    plan = plan_of("ur3_box_table")
    renamed = replace(plan, segments=(replace(plan.segments[0], transition="panda/hand > box/top | f_01"),) + plan.segments[1:])
    with pytest.raises(PlanMismatch, match="another problem") as e:
        classify(graph_of("ur3_box_table"), scene_of("ur3_box_table"), renamed)
    assert e.value.exit_code == 2
