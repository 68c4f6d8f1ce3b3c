"""A plan exported for other tools: a ROS JointTrajectory per robot that follows the plan
at its knots, and an MCAP whose channels Foxglove recognizes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.planning.export import joint_trajectories, knot_velocities, plan_timeline, write_plan_mcap
from manipulation.planning.plan_file import Plan, Segment, read_plan
from tests.mcap_files import channels, messages
from tests.planning.conftest import scene_of


@pytest.fixture(scope="module")
def panda(panda_box_plan):
    return scene_of("panda_box"), read_plan(panda_box_plan)


def _seconds(stamp: dict) -> float:
    return stamp["sec"] + 1e-9 * stamp["nanosec"]


def test_joint_trajectory_follows_the_plan_at_its_knots(panda) -> None:
    scene, plan = panda
    doc = joint_trajectories(scene, plan)
    assert doc["format"] == "manip-joint-trajectory/1" and list(doc["trajectories"]) == ["panda"]
    traj = doc["trajectories"]["panda"]
    assert traj["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)]
    points = traj["points"]
    times = np.array([_seconds(p["time_from_start"]) for p in points])
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    ends = np.cumsum([s.times[-1] for s in plan.segments])
    assert times[-1] == pytest.approx(ends[-1], abs=1e-9)
    # one point per distinct knot: each segment's first knot is the previous one's last
    assert len(points) == sum(len(s.times) for s in plan.segments) - (len(plan.segments) - 1)
    assert all(len(p["positions"]) == len(p["velocities"]) == 7 for p in points)
    starts = np.concatenate(([0.0], ends[:-1]))
    for k, seg in enumerate(plan.segments):
        for t, q in zip(seg.times + starts[k], seg.waypoints):
            i = int(np.argmin(np.abs(times - t)))
            assert abs(times[i] - t) < 1e-9
            np.testing.assert_allclose(points[i]["positions"], q[:7], atol=1e-12)
    # every segment starts and ends at rest; between, the joints move
    for t in np.concatenate(([0.0], ends)):
        i = int(np.argmin(np.abs(times - t)))
        assert points[i]["velocities"] == [0.0] * 7
    assert max(max(abs(v) for v in p["velocities"]) for p in points) > 0.05
    assert [s["transition"] for s in doc["segments"]] == [s.transition for s in plan.segments]


def test_each_robot_gets_its_own_joints(tmp_path) -> None:
    scene = scene_of("dual_arm_handover")
    q0 = scene.q_init.copy()
    q1, q2 = q0.copy(), q0.copy()
    q1[0] += 0.3  # the left arm turns, then the right one
    q2[:] = q1
    q2[6] -= 0.2
    mid = pin.interpolate(scene.model, q0, q1, 0.5)
    plan = Plan("p.yaml", "0" * 64, 0, "sequence", 0.0, 0.0, tuple(scene.variable_names()),
                (Segment("a", "s0", "s1", np.array([q0, mid, q1]), np.array([0.0, 0.5, 1.0])),
                 Segment("b", "s1", "s2", np.array([q1, q2]), np.array([0.0, 0.8]))))
    doc = joint_trajectories(scene, plan)
    left, right = doc["trajectories"]["left"], doc["trajectories"]["right"]
    assert left["joint_names"] == right["joint_names"] == [j.split("/")[1] for j in scene.robots["left"]]
    assert [_seconds(p["time_from_start"]) for p in left["points"]] == [0.0, 0.5, 1.0, 1.8]
    assert [p["positions"][0] for p in left["points"]] == pytest.approx([q0[0], mid[0], q1[0], q1[0]])
    assert [p["positions"][0] for p in right["points"]] == pytest.approx([q0[6], q0[6], q0[6], q2[6]])
    assert left["points"][1]["velocities"][0] == pytest.approx(0.3)  # the parabola through 0, 0.15, 0.3
    assert left["points"][2]["velocities"] == [0.0] * 6  # the end of a segment: at rest
    assert [s["start"] for s in doc["segments"]] == [0.0, 1.0] and doc["segments"][1]["end"] == 1.8


def test_knot_velocities_are_exact_on_a_parabola() -> None:
    scene = scene_of("ur3_box_table")
    times = np.array([0.0, 0.1, 0.35, 0.4, 0.7])
    a, b = np.linspace(-0.3, 0.3, 6), np.linspace(0.2, -0.1, 6)
    configs = np.tile(scene.q_init, (len(times), 1))
    configs[:, :6] += a * times[:, None] ** 2 + b * times[:, None]
    rest = np.zeros(len(times), dtype=bool)
    v = knot_velocities(scene.model, times, configs, rest)
    np.testing.assert_allclose(v[1:-1, :6], 2 * a * times[1:-1, None] + b, atol=1e-12)
    assert np.all(v[:, 6:] == 0.0)  # the object does not move


def test_timeline_sample_is_the_plan_at_its_knots_and_geodesic_between(panda) -> None:
    scene, plan = panda
    timeline = plan_timeline(scene.model, plan)
    seg = plan.segments[0]
    q, _, k = timeline.sample(scene.model, float(seg.times[3]))
    np.testing.assert_allclose(q, seg.waypoints[3], atol=1e-12)
    mid = 0.5 * (seg.times[3] + seg.times[4])
    q, _, k = timeline.sample(scene.model, float(mid))
    np.testing.assert_allclose(q, pin.interpolate(scene.model, seg.waypoints[3], seg.waypoints[4], 0.5), atol=1e-12)
    assert k == 0


def test_plan_mcap_has_foxglove_channels_and_one_state_per_sample(panda, tmp_path) -> None:
    scene, plan = panda
    path = tmp_path / "plan.mcap"
    n = write_plan_mcap(path, scene, plan, rate=20.0)
    duration = sum(float(s.times[-1]) for s in plan.segments)
    assert n == int(np.ceil(duration * 20.0 - 1e-9)) + 1
    found = channels(path)
    assert {t: (c.schema, c.encoding) for t, c in found.items()} == {
        "/scene": ("foxglove.SceneUpdate", "protobuf"), "/joint_states": ("foxglove.JointStates", "protobuf"),
        "/tf": ("foxglove.FrameTransforms", "protobuf"), "/plan/segment": ("manip.Segment", "json")}
    assert found["/joint_states"].count == found["/tf"].count == n
    assert found["/plan/segment"].count == len(plan.segments) and found["/scene"].count == 1
    t, first = messages(path, "/joint_states")[0]
    assert t == 0.0 and [j.name for j in first.joints] == list(scene.robots["panda"])
    np.testing.assert_allclose([j.position for j in first.joints], plan.segments[0].waypoints[0][:7], atol=1e-12)
    t, last = messages(path, "/tf")[-1]
    assert t == pytest.approx(duration, abs=1e-9)
    box = next(tf for tf in last.transforms if tf.child_frame_id == "box/base_link")
    assert box.parent_frame_id == "world"
    goal = plan.segments[-1].waypoints[-1]
    np.testing.assert_allclose([box.translation.x, box.translation.y, box.translation.z],
                               goal[scene.objects["box"].idx_q:][:3], atol=1e-9)
    entities = messages(path, "/scene")[0][1].entities
    assert {"panda/panda_link0", "box/base_link", "table/base_link"} <= {e.frame_id for e in entities}
