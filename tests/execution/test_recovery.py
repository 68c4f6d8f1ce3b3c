"""Recovery end to end on panda_box: each kind of disturbance, applied in the simulator
during the run, is detected by its monitor, re-localized on the graph and replanned,
and the box still reaches its goal; without recovery the same disturbance fails."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.errors import ProblemError
from manipulation.execution import ExecutionOptions, Executor, classify, execute
from manipulation.execution.disturbance import parse_disturbance
from manipulation.execution.perturbation import Perturbation
from manipulation.scene import build_scene
from manipulation.simulation import Simulator, build_mujoco_model
from manipulation.spec import load_problem
from tests.execution.conftest import graph_of, plan_of, scene_of


def run(disturbance: str | None, recover: bool = True, perturbations: tuple = ()):
    scene, plan = scene_of("panda_box"), plan_of("panda_box")
    disturbances = (parse_disturbance(disturbance, scene.objects),) if disturbance else ()
    options = ExecutionOptions(vision=True, recover=recover, disturbances=disturbances, perturbations=perturbations)
    report, trace = execute(scene, plan, classify(graph_of("panda_box"), scene, plan), options)
    return report, trace


def assert_recovered(report, trace, cause: str) -> None:
    assert report.success, report.failure
    assert [r["cause"] for r in report.recoveries] == [cause]
    record = report.recoveries[0]
    assert record["outcome"] == "replanned" and record["state"] == "free"
    assert record["planning_s"] > 0 and record["added_s"] >= record["planning_s"] - 0.01
    assert trace.recoveries == [record["t"]]


@pytest.mark.slow
def test_a_box_far_from_where_the_plan_has_it_is_seen_at_once_and_replanned_for() -> None:
    report, trace = run(None, perturbations=(Perturbation("box", 0.15, 0.1, 1.4),))  # 18 cm and 80 deg
    assert_recovered(report, trace, "off_plan")
    assert report.recoveries[0]["t"] < 0.1


@pytest.mark.slow
def test_a_push_during_the_approach_is_seen_and_replanned() -> None:
    report, trace = run("box:push:0.08,0.05,30deg@t=1.5")
    assert_recovered(report, trace, "moved")
    assert len(report.disturbances) == 1
    assert report.recoveries[0]["t"] - 1.5 < 0.3  # a few camera frames after the push


@pytest.mark.slow
def test_a_drop_during_the_transfer_is_felt_and_the_box_grasped_again() -> None:
    report, trace = run("box:drop@segment=4")
    assert_recovered(report, trace, "grasp_lost")
    kinds = [s.kind for s in report.segments]
    assert kinds.count("grasp") == 2  # grasped again where it fell


@pytest.mark.slow
def test_a_marker_hidden_longer_than_the_hold_time_is_waited_for() -> None:
    report, trace = run("box:occlude@t=1.0..3.0")
    assert_recovered(report, trace, "marker_lost")
    assert report.recoveries[0]["t"] == pytest.approx(1.5, abs=0.05)  # hold_time (0.5 s) after it was hidden
    # the robot waited, still, until it saw the marker again
    assert report.recoveries[0]["t"] + report.recoveries[0]["added_s"] > 3.0


@pytest.mark.slow
def test_without_recovery_the_hidden_marker_stops_the_run() -> None:
    report, _ = run("box:occlude@t=1.0..3.0", recover=False)
    assert not report.success and report.failure.reason == "marker_lost"


def test_the_problem_turns_recovery_on_and_the_option_overrides_it(problem_variant) -> None:
    path = problem_variant("ur3_box_table", ("workspace:", "execution: {recover: true, recovery: {max_attempts: 2}}\nworkspace:"))
    scene = build_scene(load_problem(path))
    plan = plan_of("ur3_box_table")
    roles = classify(graph_of("ur3_box_table"), scene, plan)
    with Simulator(build_mujoco_model(scene)) as sim:
        on = Executor(scene, plan, roles, sim, ExecutionOptions(vision=False))
        assert on.recovery is not None and on.recovery.settings.max_attempts == 2
        assert Executor(scene, plan, roles, sim, ExecutionOptions(vision=False, recover=False)).recovery is None


def test_a_bad_recovery_setting_is_located(problem_variant) -> None:
    path = problem_variant("ur3_box_table", ("workspace:", "execution: {recovery: {max_attempts: 0}}\nworkspace:"))
    with pytest.raises(ProblemError, match="max_attempts") as e:
        load_problem(path)
    assert f"{path.name}:" in str(e.value)


@pytest.mark.slow
def test_a_box_pushed_off_its_goal_after_the_release_is_seen_and_placed_again() -> None:
    # the last segment, the way home, uses no object: the box is only watched
    report, trace = run("box:push:0.06,0,0@segment=8")
    assert_recovered(report, trace, "off_plan")
    assert "does not use" in report.recoveries[0]["message"]
    assert [s.kind for s in report.segments].count("grasp") == 2


def test_a_move_of_the_recovery_goes_around_what_the_robot_believes_in_its_way() -> None:
    scene, plan = scene_of("panda_box"), plan_of("panda_box")
    grasp, place = np.array(plan.segments[1].waypoints[-1]), np.array(plan.segments[5].waypoints[-1])
    mid = pin.interpolate(scene.model, grasp, place, 0.5)
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, mid)
    hand = data.oMf[scene.grippers["panda/hand"].frame_id].translation
    with Simulator(build_mujoco_model(scene)) as sim:
        ex = Executor(scene, plan, classify(graph_of("panda_box"), scene, plan), sim, ExecutionOptions(vision=False, recover=True))
        ex._start()
        sim.reset(grasp)  # the hand low over the table, at the box's place
        ex.belief["box"] = pin.SE3(np.eye(3), np.array([hand[0], hand[1], 0.025]))  # halfway, on the table
        way = ex.recovery._way(place, None)
        assert way is not None and len(way) > 2  # planned around the box
        assert ex.recovery._line_validator(None, way[0]).is_valid_path(way, check_start=False)
        ex.belief["box"] = pin.SE3(np.eye(3), np.array([0.7, -0.4, 0.025]))  # out of the way
        assert len(ex.recovery._way(place, None)) == 2  # the joint-space line


def test_a_weld_that_does_not_take_is_an_alarm_and_a_blind_robot_says_it_cannot_see() -> None:
    scene, plan = scene_of("ur3_box_table"), plan_of("ur3_box_table")  # no camera: the box moved is not seen
    options = ExecutionOptions(vision=True, recover=True, perturbations=(Perturbation("box", 0.03, 0.0, 0.0),))
    report, _ = execute(scene, plan, classify(graph_of("ur3_box_table"), scene, plan), options)
    assert [r["cause"] for r in report.recoveries] == ["grasp_missed"]
    assert report.failure.reason == "not_seen" and "the weld did not take" in report.failure.message


@pytest.mark.slow
@pytest.mark.slow
def test_a_grasp_that_moved_in_the_hand_is_seen_after_the_release_and_the_box_placed_again(monkeypatch) -> None:
    """The hand believes its first grasp 8 mm from where it is (as a grasp that creeps
    while carried: no sensor sees it while held), so the put drives the believed pose to
    the goal and the box lands 8 mm off; the wrist camera sees it from the pregrasp after
    the release (``misplaced``), the box is grasped again (that grasp measured afresh)
    and put within a millimetre. Without recovery the same run ends off its goal."""
    from manipulation.execution.executor import Executor

    close = Executor._close

    def creeping(self, role, q):
        close(self, role, q)
        grip = self.grips.get(role.gripper)
        if grip is not None and role.index == 1:  # the plan's own grasp, not a recovery's
            grip.offset = grip.offset * pin.SE3(np.eye(3), np.array([0.008, 0.0, 0.0]))  # along the pads

    monkeypatch.setattr(Executor, "_close", creeping)
    report, trace = run(None)
    assert report.success, report.failure
    assert [(r["cause"], r["outcome"]) for r in report.recoveries] == [("misplaced", "replanned")]
    assert "released at its last placement" in report.recoveries[0]["message"]
    assert report.objects["box"].position_error < 0.002
    assert [s.kind for s in report.segments].count("grasp") == 2
    off, _ = run(None, recover=False)
    assert not off.success and off.failure is None and off.objects["box"].position_error > 0.005


@pytest.mark.slow
def test_a_misplaced_box_that_cannot_be_put_again_is_left_and_the_plan_goes_on(monkeypatch) -> None:
    """No plan to put it again: the box lies a few millimetres off, not lost; the run
    ends its plan (the way home) with no failure, judged off its goal."""
    from manipulation.execution.executor import Executor
    from manipulation.execution.recovery import Recovery

    close = Executor._close

    def creeping(self, role, q):
        close(self, role, q)
        self.grips[role.gripper].offset = self.grips[role.gripper].offset * pin.SE3(np.eye(3), np.array([0.008, 0.0, 0.0]))

    monkeypatch.setattr(Executor, "_close", creeping)
    monkeypatch.setattr(Recovery, "_replan", lambda self, q, attempt, record: (None, 0.0, "replanning failed: none"))
    report, _ = run(None)
    assert report.failure is None and not report.success
    assert [(r["cause"], r["outcome"]) for r in report.recoveries] == [("misplaced", "left")]
    assert "left where it lies" in report.recoveries[0]["notes"][-1]
    assert report.segments[-1].kind == "transit"  # the way home was run


def test_with_no_new_plan_for_a_pushed_box_the_interrupted_plan_resumes_on_the_servo(monkeypatch) -> None:
    from manipulation.execution.recovery import Recovery

    monkeypatch.setattr(Recovery, "_replan", lambda self, q, attempt, record: (None, 0.0, "replanning failed: none"))
    report, _ = run("box:push:0.05,0.03,20deg@t=1.5")
    assert report.success, report.failure
    assert [(r["cause"], r["outcome"]) for r in report.recoveries] == [("moved", "resumed")]


@pytest.mark.slow
def test_a_box_no_camera_sees_from_where_the_arm_is_is_looked_for_from_a_chosen_pose() -> None:
    """The table's far corner, outside the fixed camera's view: the wrist camera loses the
    box during the replanned approach, and the start pose sees nothing either; the arm
    moves to where the wrist camera sees where the box was last estimated."""
    report, _ = run(None, perturbations=(Perturbation("box", 0.1063, -0.1365, np.radians(55.98)),))
    assert report.success, report.failure
    assert any("a configuration chosen to see 'box'" in n for r in report.recoveries for n in r["notes"])


@pytest.mark.slow
def test_a_small_marker_far_from_where_it_was_planned_is_found_by_the_recovery_looking_thoroughly() -> None:
    """The UR3's box perturbed 11 cm towards its base: its marker, 2 pixels per cell in the
    one fixed camera, is found only in the whole image upsampled, which the recovery's
    look searches (the robot stands still)."""
    from manipulation.graph import compile_graph
    from manipulation.planning.planner import plan as run_planner

    scene = build_scene(load_problem("benchmarks/problems/ur3_box_table_camera.yaml"))
    plan = run_planner(scene, "sequence", 1, scene.problem.planner.timeout)
    options = ExecutionOptions(vision=True, recover=True, perturbations=(Perturbation("box", -0.0595, 0.0897, np.radians(-23.57)),))
    report, _ = execute(scene, plan, classify(compile_graph(scene), scene, plan), options)
    assert report.success, report.failure
    assert [r["outcome"] for r in report.recoveries] == ["replanned"]
