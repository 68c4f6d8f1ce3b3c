"""A mobile base in MuJoCo: it drives as planned (pr2_boxes end to end) and a base that
hits what the plan avoided is reported."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from manipulation.execution import ExecutionOptions, classify, execute
from manipulation.execution.bases import BaseMonitor
from manipulation.execution.report import ANGLE_TOLERANCE, POSITION_TOLERANCE
from manipulation.scene import build_scene
from manipulation.simulation import Simulator, build_mujoco_model
from manipulation.spec import load_problem
from tests.execution.conftest import PROBLEMS, graph_of, plan_of, scene_of


@pytest.mark.slow
def test_pr2_boxes_drives_the_box_to_the_other_table() -> None:
    scene, plan = scene_of("pr2_boxes"), plan_of("pr2_boxes", 0)
    report, _ = execute(scene, plan, classify(graph_of("pr2_boxes"), scene, plan), ExecutionOptions(vision=False))
    assert report.failure is None, report.failure
    box = report.objects["box"]
    assert box.position_error < POSITION_TOLERANCE and box.angle_error < ANGLE_TOLERANCE and report.success
    # the base drives 2 m and keeps within a few millimetres of its planned pose
    start, end = plan.segments[0].waypoints[0], plan.segments[-1].waypoints[-1]
    assert abs(end[1] - start[1]) > 1.5
    for seg in report.segments:
        assert seg.roots["pr2"]["base_position_error"] < 0.005 and seg.roots["pr2"]["base_yaw_error"] < 0.005


def _pr2_with_a_wall_behind(tmp_path):
    data = yaml.safe_load((PROBLEMS / "pr2_boxes.yaml").read_text())
    data["environment"]["wall"] = {"shape": {"type": "box", "size": [0.1, 1.0, 0.3]}, "pose": {"xyz": [-0.62, 0.0, 0.15]}}
    path = tmp_path / "pr2_wall.yaml"
    path.write_text(yaml.safe_dump(data))
    return build_scene(load_problem(path))


def test_a_base_driven_into_a_wall_is_a_collision_and_the_servos_drive_it(tmp_path) -> None:
    scene = _pr2_with_a_wall_behind(tmp_path)
    with Simulator(build_mujoco_model(scene)) as sim:
        monitor = BaseMonitor.of(scene, sim)
        slot = sim.mj.layout.roots[0]
        i = slot.idx_q
        target = sim.configuration()
        target[i:i + 4] = [0.2, 0.1, np.cos(0.3), np.sin(0.3)]
        for _ in range(300):
            sim.command(target)
            sim.step()
        q = sim.configuration()
        assert np.allclose(q[i:i + 4], target[i:i + 4], atol=1e-3)  # the holonomic base reaches x, y, yaw
        assert monitor.collision(sim.data) is None
        target[i:i + 4] = [-0.3, 0.0, 1.0, 0.0]  # backwards into the wall
        hit = None
        for _ in range(1000):
            sim.command(target)
            sim.step()
            hit = monitor.collision(sim.data)
            if hit is not None:
                break
        assert hit is not None and hit.robot == "pr2" and hit.other.startswith("wall/")
        assert sim.configuration()[i] > -0.3 + 0.01  # the wall stops it: the base collides like the rest


def test_the_base_errors_are_measured_against_the_planned_pose() -> None:
    from manipulation.control import JointTrajectory

    scene = scene_of("pr2_boxes")
    with Simulator(build_mujoco_model(scene)) as sim:
        monitor = BaseMonitor.of(scene, sim)
        q0 = sim.configuration()
        monitor.begin(JointTrajectory.from_waypoints(scene.model, np.array([0.0, 1.0]), np.array([q0, q0])))
        q = q0.copy()
        i = sim.mj.layout.roots[0].idx_q
        q[i:i + 4] = [0.03, -0.04, np.cos(0.1), np.sin(0.1)]
        monitor.update(q, 0.5)
        summary = monitor.summary()["pr2"]
        assert summary["base_position_error"] == pytest.approx(0.05) and summary["base_yaw_error"] == pytest.approx(0.1)


@pytest.mark.slow
def test_a_wall_across_the_planned_drive_stops_the_run_as_a_base_collision(tmp_path) -> None:
    data = yaml.safe_load((PROBLEMS / "pr2_boxes.yaml").read_text())
    data["environment"]["wall"] = {"shape": {"type": "box", "size": [1.2, 0.1, 0.3]}, "pose": {"xyz": [0.0, 1.0, 0.15]}}
    path = tmp_path / "pr2_wall.yaml"
    path.write_text(yaml.safe_dump(data))
    walled = build_scene(load_problem(path))
    scene, plan = scene_of("pr2_boxes"), plan_of("pr2_boxes", 0)
    report, _ = execute(walled, plan, classify(graph_of("pr2_boxes"), scene, plan), ExecutionOptions(vision=False))
    assert report.failure is not None and report.failure.reason == "base_collision", report.failure
    assert report.failure.task == "base:pr2/root_joint" and "wall/" in report.failure.message
    assert not report.success


@pytest.mark.slow
def test_pr2_s_head_keeps_the_box_in_view_and_the_box_is_grasped_where_it_is() -> None:
    """pr2_boxes_camera, the box moved 2 cm, -1.5 cm and 10 deg: the gaze turns the head so
    that the camera sees the marker until the grasp closes (the estimate at the end of the
    approach and of the grasp is a detection, not a held one), and the box ends within
    5 mm / 3 deg of its goal."""
    from manipulation.graph import compile_graph
    from manipulation.execution.perturbation import Perturbation
    from manipulation.planning.planner import plan as run_planner

    scene = build_scene(load_problem(PROBLEMS.parent / "benchmarks" / "problems" / "pr2_boxes_camera.yaml"))
    plan = run_planner(scene, "sequence", 0, scene.problem.planner.timeout)
    roles = classify(compile_graph(scene), scene, plan)
    moved = (Perturbation("box", 0.02, -0.015, np.radians(10.0)),)
    report, _ = execute(scene, plan, roles, ExecutionOptions(vision=True, perturbations=moved))
    assert report.failure is None and report.success, report.failure
    seen = [seg for seg in report.segments if seg.kind in ("approach", "grasp")]
    assert seen and all(seg.vision == {"box": "vision"} for seg in seen)
    gaze = [seg.task_errors["gaze:head->box/top"]["norm"] for seg in report.segments if "gaze:head->box/top" in seg.task_errors]
    assert len(gaze) >= 6 and max(gaze) < 0.05  # rad: the marker near the image's centre at every segment's end
