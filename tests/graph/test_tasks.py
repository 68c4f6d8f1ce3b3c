"""Task goals: a part that is not movable keeps its pose in every state of the graph, and
a ``goal.visit`` that names no handle, a movable part or a pair the rules forbid is a
located error (exit 2) of ``manip validate``."""

from __future__ import annotations

import re

import pytest

from manipulation.cli import main
from manipulation.graph import Fixed, compile_graph, inventory
from manipulation.graph.checks import check_surfaces
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PLATE = "ur10_plate"


def test_fixed_part_keeps_its_pose_in_every_state_and_grasps_have_no_intersec(problem_variant) -> None:
    scene = build_scene(load_problem(problem_variant(PLATE)))
    assert check_surfaces(inventory(scene), ()) == []  # on its fixture, not 'only held'
    graph = compile_graph(scene)
    assert len(graph.main_states) == 1 + 8  # free, and the drill on each hole
    for t in graph.transitions:
        if t.path:
            assert Fixed("plate") in t.leaf, t.name
    kinds = {s.waypoint for s in graph.waypoint_states}
    assert kinds == {"pregrasp"}


def _validate(path, capsys) -> tuple[int, str]:
    code = main(["validate", str(path)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("edit,on_line,words", [
    (('handles: "plate/hole_.*"', 'handles: "plate/slot_.*"'), "visit:", "matches no handle"),
    (('handles: "plate/hole_.*"', 'handles: [plate/hole_1, plate/hole_9]'), "visit:", "'plate/hole_9' is not a handle"),
    (("movable: false", "movable: true"), "movable", "set 'movable: false' on objects.plate"),
    (("gripper: ur10/drill, handles", "gripper: ur10/hand, handles"), "visit:", "is not a gripper"),
    (("workspace:", "rules: [{gripper: .*, handle: plate/hole_3, allow: false}]\nworkspace:"), "rules:",
     "rules[0] forbids"),
    (('handles: "plate/hole_.*"}]', 'handles: "plate/hole_.*"}, {gripper: ur10/drill, handles: [plate/hole_2]}]'),
     "visit:", "visited by goal.visit[0] and again"),
])
def test_bad_visit_goals_are_located_errors(problem_variant, capsys, edit, on_line, words) -> None:
    path = problem_variant(PLATE, edit)
    code, err = _validate(path, capsys)
    assert code == 2
    assert words in err
    line = int(re.search(rf"{re.escape(str(path))}:(\d+):\d+", err).group(1))
    assert on_line in path.read_text().splitlines()[line - 1]  # the error points at the key to fix


def test_visit_and_object_poses_are_exclusive(problem_variant, capsys) -> None:
    path = problem_variant(PLATE, ("  order: shortest", "  objects: {plate: {xyz: [0.95, 0, 0.6]}}\n  order: shortest"))
    code, err = _validate(path, capsys)
    assert code == 2 and "either object poses or 'visit'" in err


def test_a_movable_part_without_the_key_points_at_the_object(problem_variant, capsys) -> None:
    path = problem_variant(PLATE, ("    movable: false  # on its fixture: the drill touches it, never carries it\n", ""))
    code, err = _validate(path, capsys)
    line = int(re.search(rf"{re.escape(str(path))}:(\d+):\d+", err).group(1))
    assert code == 2 and path.read_text().splitlines()[line - 2].strip() == "plate:"  # the object's first key


def test_visit_and_robot_goal_joints_are_exclusive(problem_variant, capsys) -> None:
    path = problem_variant(PLATE, ("  order: shortest", "  robots: {ur10: [0, -1.9, 1.9, 0, 1.57, 0]}\n  order: shortest"))
    code, err = _validate(path, capsys)
    assert code == 2 and "remove goal.robots" in err
