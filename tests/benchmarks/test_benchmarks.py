"""The benchmark scripts' own logic: the scaling problems, the page's table blocks, the
comparison with HPP's faster settings (no HPP and no planning here)."""

import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path[:0] = [str(BENCH), str(BENCH / "hpp")]

import bench_scaling  # noqa: E402
import hpp_runner  # noqa: E402
import run_all  # noqa: E402


@pytest.mark.parametrize("n", [2, 3])
def test_scaling_problem_loads_with_the_counted_graph(tmp_path, n):
    path = bench_scaling.write_problem(n, tmp_path)
    row = bench_scaling.graph_row(path)
    # one gripper, n handles: n + 1 main states, 3 waypoint states and 15 transitions per grasp
    assert (row["main_states"], row["states"], row["transitions"]) == (n + 1, 4 * n + 1, 15 * n + 1)


def test_replace_block_keeps_the_rest_of_the_page():
    page = "a\n<!-- table:x -->\nold\n<!-- /table -->\nb\n<!-- table:y -->\nkeep\n<!-- /table -->\n"
    new = run_all.replace_block(page, "x", "| new |\n")
    assert new == "a\n<!-- table:x -->\n| new |\n\n<!-- /table -->\nb\n<!-- table:y -->\nkeep\n<!-- /table -->\n"
    with pytest.raises(KeyError):
        run_all.replace_block(page, "z", "")


def test_compare_uses_the_faster_settings_among_the_most_successes():
    slow_ok = {"success": 3, "runs": 3, "median_s": 2.0}
    fast_fails = {"success": 1, "runs": 3, "median_s": 0.5}
    hpp = {"benchmark": slow_ok, "defaults": fast_fails}
    hpp["best"] = hpp_runner.best_settings(hpp)
    assert hpp["best"] == "benchmark"
    assert hpp_runner.best_settings({"benchmark": {"success": 0, "runs": 3, "median_s": None}}) is None
    row = hpp_runner.compare({"success": 3, "runs": 3, "median_s": 1.0}, hpp)
    assert row == {"ratio_median": 0.5, "success_at_least_hpp": True}


def test_summary_counts_unfinished_runs_as_failures():
    runs, _ = hpp_runner.parse_runs('RUN {"success": true, "time_s": 1.0}\nRUN {"success": false, "time_s": 9}\n')
    s = hpp_runner.summarize(runs + [{"success": False}])
    assert (s["success"], s["runs"], s["median_s"]) == (1, 3, 1.0)


@pytest.mark.parametrize("name", ["handover", "carry"])
def test_hpp_dual_arm_geometry_is_the_yaml_one(name):
    """HPP's side must stay the problem file's geometry: handles, bodies, init, goal, margin."""
    import bench_hpp_dual_arm as hpp

    from manipulation.spec import load_problem

    p = load_problem(BENCH.parent / "problems" / f"dual_arm_{name}.yaml").problem
    spec = hpp.PROBLEMS[name]
    for handle in ("left_end", "right_end"):
        x, y, z, w = p.objects["bar"].handles[handle].pose.quat
        assert [float(v) for v in spec[handle].split()] == pytest.approx([w, x, y, z])
    assert p.planner.security_margin == spec["margin"]
    assert set(spec["environment"]) == set(p.environment)
    for body, (size, centre, polygon) in spec["environment"].items():
        env = p.environment[body]
        assert list(env.shape.size) == size and list(env.pose.xyz) == centre
        assert (polygon is None) == (not env.contact_surfaces)
    for which, config in (("init", p.init), ("goal", p.goal)):
        left, right, xyz = spec[which]
        assert list(config.objects["bar"].xyz) == xyz
        if config.robots:  # the handover's goal leaves the joints free; HPP's returns to the init posture
            assert (list(config.robots["left"]), list(config.robots["right"])) == (left, right)


def test_the_ur3_recovery_problem_is_ur3_box_table_with_eyes():
    """benchmarks/problems/ur3_box_table_camera.yaml adds a camera and a marker to the
    bundled problem and changes nothing else: its plans are ur3_box_table's."""
    from manipulation.spec import load_problem

    bundled = load_problem(BENCH.parent / "problems" / "ur3_box_table.yaml").problem.model_dump()
    seeing = load_problem(BENCH / "problems" / "ur3_box_table_camera.yaml").problem.model_dump()
    assert seeing["cameras"] and seeing["objects"]["box"]["markers"] and not bundled["cameras"]
    seeing["objects"]["box"]["markers"] = bundled["objects"]["box"]["markers"]
    for key in ("name", "cameras"):
        seeing.pop(key), bundled.pop(key)
    assert seeing == bundled


def test_the_reach_oracle_proves_a_box_by_the_ur3_base_ungraspable_and_finds_grasps_on_the_table():
    """grasp_reach.py: a box pushed to 11.7 cm from the UR3's base axis (a push draw of the
    recovery benchmark) has all 8 inverse kinematics solutions of its grasp and pregrasp
    out of the joint limits; the box where the problem starts has kept configurations."""
    import numpy as np
    import pinocchio as pin

    import grasp_reach
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    scene = build_scene(load_problem(BENCH / "problems" / "ur3_box_table_camera.yaml"))
    i = scene.objects["box"].idx_q
    q = scene.q_init.copy()
    q[i:i + 7] = pin.SE3ToXYZQUAT(pin.SE3(pin.utils.rotate("z", np.radians(8.66)), np.array([0.1107, -0.0379, 0.02])))
    near = grasp_reach.reach(scene, q, "box", 8, 150)["ur3/gripper > box/handle"]
    assert near["impossible"] and (near["grasp"]["solutions"], near["grasp"]["kept"]) == (8, 0)
    assert not near["grasp"]["inner_cylinder"]  # 117 mm from the base axis: solutions exist, none usable
    start = grasp_reach.reach(scene, scene.q_init, "box", 8, 150)["ur3/gripper > box/handle"]
    assert not start["impossible"] and start["grasp"]["kept"] > 0 and start["pregrasp"]["kept"] > 0
    assert not start["grasp"]["inner_cylinder"] and not start["pregrasp"]["inner_cylinder"]


def test_the_reach_oracle_proves_a_box_inside_the_ur3_inner_cylinder_has_no_solution():
    """grasp_reach.py: a box perturbed to 10.8 cm from the UR3's base axis (perturbed draw
    15 of the recovery benchmark) has no inverse kinematics solution at all, which no
    count of solutions found proves: its grasp's wrist point is nearer the first axis than
    the shoulder offset d4 (112.35 mm, measured on the model), which it never comes. A
    wrist point is checked against solutions: every one found keeps d4."""
    import numpy as np
    import pinocchio as pin

    import grasp_reach
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    scene = build_scene(load_problem(BENCH / "problems" / "ur3_box_table_camera.yaml"))
    i = scene.objects["box"].idx_q
    q = scene.q_init.copy()
    q[i:i + 7] = pin.SE3ToXYZQUAT(pin.SE3(pin.utils.rotate("z", np.radians(-73.07)), np.array([0.0972, 0.0478, 0.02])))
    row = grasp_reach.reach(scene, q, "box", 8, 100)["ur3/gripper > box/handle"]
    assert row["d4"] == pytest.approx(0.11235, abs=1e-5)
    assert row["grasp"]["solutions"] == 0 and row["grasp"]["inner_cylinder"] and row["impossible"]
    assert row["grasp"]["wrist_from_first_axis"] == pytest.approx(np.hypot(0.0972, 0.0478), abs=1e-4)
    assert "108.32 mm from the first axis, which it never comes nearer than d4 = 112.35 mm" in grasp_reach._why({"ur3/gripper > box/handle": row}, 8)
    # the invariant itself: at random joints the wrist point is d4 from the first axis along the second
    chain = list(range(6))
    d4, wrist, first = grasp_reach.inner_cylinder(scene, q, scene.grippers["ur3/gripper"].frame_id, chain)
    data = scene.model.createData()
    for c in np.random.default_rng(3).uniform(-np.pi, np.pi, (5, 6)):
        qc = q.copy()
        qc[:6] = c
        pin.framesForwardKinematics(scene.model, data, qc)
        assert grasp_reach._from_axis(data.oMf[scene.grippers["ur3/gripper"].frame_id].act(wrist), first) >= d4 - 1e-9


def test_the_pr2_vision_problem_is_pr2_boxes_with_eyes():
    """benchmarks/problems/pr2_boxes_camera.yaml adds the head camera, a marker on the box
    and the execution's vision settings to the bundled problem, and frees the head (pan
    and tilt, for the gaze), tilted as pr2_boxes locks it at the start; nothing else."""
    from manipulation.spec import load_problem

    bundled = load_problem(BENCH.parent / "problems" / "pr2_boxes.yaml").problem.model_dump()
    seeing = load_problem(BENCH / "problems" / "pr2_boxes_camera.yaml").problem.model_dump()
    assert seeing["cameras"]["head"]["parent"] == "pr2/wide_stereo_optical_frame" and not bundled["cameras"]
    assert seeing["objects"]["box"]["markers"] and seeing["execution"]["vision"]
    seeing["objects"]["box"]["markers"] = bundled["objects"]["box"]["markers"]
    locked, init = bundled["robots"]["pr2"]["locked_joints"], seeing["init"]["robots"]["pr2"]
    assert init.pop("head_tilt_joint") == locked["head_tilt_joint"]
    for joint in ("head_pan_joint", "head_tilt_joint"):
        assert joint not in seeing["robots"]["pr2"]["locked_joints"]
        seeing["robots"]["pr2"]["locked_joints"][joint] = locked[joint]
    for key in ("name", "cameras", "execution"):
        seeing.pop(key), bundled.pop(key)
    assert seeing == bundled
