"""Plans executed in MuJoCo: the objects reach their goals, the hierarchy's limits hold,
the command is continuous across segments, and vision corrects a perturbed grasp that
fails open-loop, and a hidden marker is handled as the problem says."""

from __future__ import annotations

import numpy as np
import pytest

from manipulation.execution import ExecutionOptions, classify, execute, parse_perturbation
from manipulation.execution.report import ANGLE_TOLERANCE, POSITION_TOLERANCE
from manipulation.graph import compile_graph
from manipulation.planning.plan_file import Plan, Segment, file_sha256
from manipulation.planning.planner import time_segment
from manipulation.planning.problem import PlanningProblem
from manipulation.scene import build_scene
from manipulation.spec import load_problem
from tests.execution.conftest import PROBLEMS, graph_of, plan_of, scene_of

# commanded velocity change between two control steps (rad/s); a jump at a switch would
# be the planned speed itself (tenths of rad/s)
CONTINUOUS = 0.05


def run(name: str, seed: int | None = None, **options):
    scene, plan = scene_of(name), plan_of(name, seed)
    return execute(scene, plan, classify(graph_of(name), scene, plan), ExecutionOptions(**options))


def assert_reached_goal(report) -> None:
    assert report.failure is None, report.failure
    for obj, result in report.objects.items():
        assert result.position_error < POSITION_TOLERANCE and result.angle_error < ANGLE_TOLERANCE, (obj, result)
    assert report.success


@pytest.mark.slow
def test_ur3_box_table_puts_the_box_on_its_goal() -> None:
    report, trace = run("ur3_box_table", vision=False)
    assert_reached_goal(report)
    assert report.max_limit_violation == 0.0
    assert report.boundary_command_jump < CONTINUOUS and report.max_command_jump < CONTINUOUS
    assert len(report.segments) == len(plan_of("ur3_box_table").segments)
    for seg in report.segments:  # a segment ends when planned, give or take the tolerance's settling
        assert seg.end is not None and seg.end - seg.planned_end < 0.5
    assert len(trace.t) > 100 and len(trace.boundaries) == len(report.segments)


@pytest.mark.slow
def test_panda_box_holds_the_box_by_friction_to_its_goal() -> None:
    report, _ = run("panda_box", vision=False)
    assert_reached_goal(report)
    assert report.max_limit_violation == 0.0
    assert report.boundary_command_jump < CONTINUOUS


@pytest.mark.slow
def test_perturbed_grasp_succeeds_with_vision_and_fails_open_loop() -> None:
    shift = (parse_perturbation("box:0.02,-0.015,10deg", ["box"]),)
    seen, _ = run("panda_box", vision=True, perturbations=shift)
    assert_reached_goal(seen)
    assert seen.perception["detections"] > 0
    # the approach ends on the marker; the hand hides it for the last centimetres of the grasp
    assert seen.segments[0].vision == {"box": "vision"}
    assert seen.segments[1].vision["box"] in ("vision", "hold")
    blind, _ = run("panda_box", vision=False, perturbations=shift)
    assert not blind.success
    assert blind.failure is not None and blind.failure.reason in ("grasp_missed", "dropped")
    assert blind.failure.segment <= 2


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_dual_arm_handover_completes(seed: int) -> None:
    # without planner.security_margin a plan may pass within a millimetre of the other arm
    # (seed 1 did, 0.5 mm, before the margin) and the tracking error knock the bar out
    report, _ = run("dual_arm_handover", seed, vision=False)
    assert_reached_goal(report)
    kinds = [s.kind for s in report.segments]
    assert "handover" in kinds and all(s.end is not None for s in report.segments)


@pytest.mark.slow
def test_a_plan_that_starts_with_the_bar_in_both_grippers_carries_it() -> None:
    # dual_arm_carry: the closed-chain carry over the wall, planned in its one leaf; no
    # segment closes the grippers, the executor does at the start
    scene = scene_of("dual_arm_carry")
    pp = PlanningProblem.of(scene, 0, timeout=60)
    loop = next(t.name for t in pp.graph.out_transitions(pp.start_state) if t.is_loop)
    path = pp.connect(loop, pp.q_start, pp.q_goal, plan_budget=20.0)
    seg = time_segment(scene, Segment(loop, pp.start_state, pp.goal_state, path, np.zeros(len(path))))
    file = PROBLEMS / "dual_arm_carry.yaml"
    plan = Plan(str(file), file_sha256(file), 0, "sequence", 0.0, 0.0, tuple(scene.variable_names()), (seg,))
    report, _ = execute(scene, plan, classify(graph_of("dual_arm_carry"), scene, plan), ExecutionOptions(vision=False))
    assert_reached_goal(report)


@pytest.mark.slow
def test_a_marker_hidden_by_the_hand_stops_execution_when_the_policy_says_stop(tmp_path) -> None:
    path = tmp_path / "panda_box_stop.yaml"
    path.write_text((PROBLEMS / "panda_box.yaml").read_text() + "\nexecution: {marker_lost: stop}\n")
    scene, plan = build_scene(load_problem(path)), plan_of("panda_box")
    report, _ = execute(scene, plan, classify(compile_graph(scene), scene, plan), ExecutionOptions(vision=True))
    assert report.failure is not None and report.failure.reason == "marker_lost"
    # during the approach or the grasp: the hand ends over the marker
    assert report.failure.segment in (0, 1) and "box/top" in report.failure.message
