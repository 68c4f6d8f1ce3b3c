"""``planner.visibility`` in the planners: which waypoint states a requirement constrains,
the predicate and its count in the diagnostics, both planners rejecting blind waypoints,
and check-plan verifying the requirement."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from manipulation.cli import main
from manipulation.graph import compile_graph
from manipulation.planning.diagnostics import Diagnostics
from manipulation.planning.plan_file import read_plan
from manipulation.planning.validation.visibility import WaypointVisibility
from manipulation.scene import build_scene
from manipulation.spec import load_problem

from ..conftest import PROBLEMS, scene_of

PREGRASP = "panda/hand > box/top | f_pregrasp"
PREPLACE = "panda/hand > box/top | f_preplace"
REQUIREMENT = "visibility: [{camera: wrist, marker: box/top, max_angle: 1.0, margin: 5, waypoints: [pregrasp]}]"
# halfway between the fixed camera and the box's marker at the start, in the line of sight
BALL = "  ball: {shape: {type: sphere, radius: 0.004}, pose: {xyz: [0.75, -0.1, 0.25]}}\n"


@pytest.fixture
def panda_variant(problem_variant):
    """panda_box with another ``planner.visibility`` and, with ``ball``, the ball."""

    def make(requirement: str, ball: bool = False) -> Path:
        edits = [(REQUIREMENT, requirement)] + ([("environment:\n", "environment:\n" + BALL)] if ball else [])
        return problem_variant("panda_box", *edits)

    return make


def test_panda_box_requires_the_wrist_camera_at_its_pregrasp_only() -> None:
    scene = scene_of("panda_box")
    required = WaypointVisibility(scene, compile_graph(scene)).required
    assert list(required) == [PREGRASP]
    assert [c.camera.name for c in required[PREGRASP]] == ["wrist"]


def test_a_wrist_camera_constrains_its_own_arm_a_fixed_one_every_arm(tmp_path: Path) -> None:
    text = (PROBLEMS / "dual_arm_handover.yaml").read_text()
    text = text.replace("    contact_surfaces:\n      bottom:", "    markers: {top: {id: 3, size: 0.03, pose: {xyz: [0, 0, 0.02]}}}\n"
                                                           "    contact_surfaces:\n      bottom:", 1)
    text = text.replace("rules:", "cameras:\n  hand: {parent: left/wrist_3_link, pose: {xyz: [0, 0.05, 0]}}\n"
                                  "  fixed: {pose: {xyz: [0.4, 0, 1.0], rpy: [3.141592653589793, 0, 0]}}\n"
                                  "planner:\n  visibility:\n"
                                  "    - {camera: hand, marker: bar/top, waypoints: [pregrasp, preplace]}\n"
                                  "    - {camera: fixed, marker: bar/top}\n"
                                  "rules:", 1)
    path = tmp_path / "dual.yaml"
    path.write_text(text)
    scene = build_scene(load_problem(path))
    graph = compile_graph(scene)
    required = WaypointVisibility(scene, graph).required
    by_camera: dict[str, set[str]] = {}
    for state, checkers in required.items():
        for c in checkers:
            by_camera.setdefault(c.camera.name, set()).add(state)
    assert {graph.state(s).waypoint for s in by_camera["hand"]} == {"pregrasp", "preplace"}
    assert all(s.startswith("left/gripper > ") for s in by_camera["hand"])
    assert {graph.state(s).waypoint for s in by_camera["fixed"]} == {"pregrasp"}
    assert {s.split(" > ")[0] for s in by_camera["fixed"]} == {"left/gripper", "right/gripper"}


def test_the_predicate_rejects_a_blind_waypoint_and_counts_it(panda_box_plan: Path) -> None:
    scene = scene_of("panda_box")
    q = next(s for s in read_plan(panda_box_plan).segments if s.to_state == PREGRASP).waypoints[-1]
    turned = q.copy()
    i = scene.objects["box"].idx_q
    turned[i + 3:i + 7] = [1.0, 0.0, 0.0, 0.0]  # the box upside down: its marker faces the table
    diagnostics = Diagnostics()
    visibility = WaypointVisibility(scene, compile_graph(scene), diagnostics)
    assert visibility.accepts(PREGRASP, q)
    assert not visibility.accepts(PREGRASP, turned)
    assert visibility.accepts("free", turned)  # no requirement there
    assert sum(diagnostics.visibility_rejections.values()) == 1
    report = diagnostics.report()
    assert "visibility rejected 1 waypoint:" in report and "facing away" in report


@pytest.mark.parametrize("planner", ["sequence", "rrt"])
def test_the_planners_reject_every_occluded_pregrasp(tmp_path: Path, capsys, planner: str, panda_variant) -> None:
    path = panda_variant("visibility: [{camera: scene, marker: box/top}]", ball=True)
    assert main(["plan", str(path), "-o", str(tmp_path / "plan.json"), "--quiet", "--planner", planner, "--timeout", "4"]) == 3
    err = capsys.readouterr().err
    assert "visibility rejected" in err and "occluded by 'ball/shape'" in err


def test_without_the_requirement_the_ball_is_no_obstacle(tmp_path: Path, panda_variant) -> None:
    path = panda_variant("visibility: []", ball=True)
    assert main(["plan", str(path), "-o", str(tmp_path / "plan.json"), "--quiet"]) == 0


def test_a_preplace_requirement_is_checked_at_the_preplace(tmp_path: Path, capsys, panda_variant) -> None:
    """Once grasped, the box's marker is under the hand: the wrist camera cannot see it."""
    path = panda_variant(REQUIREMENT.replace("[pregrasp]", "[pregrasp, preplace]"))
    assert main(["plan", str(path), "-o", str(tmp_path / "plan.json"), "--quiet", "--timeout", "10"]) == 3
    err = capsys.readouterr().err
    assert f"'{PREPLACE}': camera 'wrist'" in err and f"'{PREGRASP}'" not in err


def test_check_plan_recomputes_visibility(panda_box_plan: Path, tmp_path: Path, capsys) -> None:
    """check-plan passes the plan, and fails it once its pregrasp is made blind (the box
    turned over there; the edit breaks the segment's constraints too, the visibility
    failure is reported beside them)."""
    assert main(["check-plan", str(panda_box_plan)]) == 0
    d = json.loads(panda_box_plan.read_text())
    k = next(i for i, s in enumerate(d["segments"]) if s["to_state"] == PREGRASP)
    i = scene_of("panda_box").objects["box"].idx_q
    d["segments"][k]["waypoints"][-1][i + 3:i + 7] = [1.0, 0.0, 0.0, 0.0]
    out = tmp_path / "blind.json"
    out.write_text(json.dumps(d))
    capsys.readouterr()
    assert main(["check-plan", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"segment {k}" in err and "planner.visibility" in err and "faces away" in err
