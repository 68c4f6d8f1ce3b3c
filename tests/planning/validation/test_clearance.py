import numpy as np
import pytest

from manipulation.graph import compile_graph
from manipulation.planning.validation.check import PlanChecker
from manipulation.planning.validation.clearance import is_free_motion, pair_margins, touches_at_grasp, with_security_margin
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
    # held bar and the hand holding it: rigid on the leaf, checked with no margin (the
    # grasp leaves them apart: touches_at_grasp)
    assert on_wrist and np.all(transfer[on_wrist] == 0.0)
    assert np.all(transfer[bar_right] == 0.01) and np.all(transfer[bar_tables] == 0.01)
    assert np.all(transit[bar_tables] == 0.0)  # the placed bar and the tables are both still
    arm = [k for k in bar_left if joints[cp[k].first] > 0 and joints[cp[k].second] > 0]  # the base is still too
    assert arm and np.all(transit[arm] == 0.01)
    assert np.all(transit[[k for k in bar_left if k not in arm]] == 0.0)
    approach = pair_margins(scene, graph, "left/gripper > bar/left_end | f_12", 0.01)
    assert np.all(approach == 0.0)
    assert np.all(pair_margins(scene, graph, "Loop | f", 0.0) == 0.0)


def test_check_plan_names_the_pair_closer_than_the_margin() -> None:
    # ur3_spheres planned without a margin: a seed whose plan carries a sphere closer
    # than 1 cm to the other (seed 3 did, 9.8 mm, before the waypoint guesses changed)
    scene = scene_of("ur3_spheres")
    checker = PlanChecker(with_security_margin(scene, 0.01))
    for seed in range(1, 31):
        result = plan(with_security_margin(scene, 0.0), "sequence", seed, 60)
        failures = checker.failures(result)
        if failures and "sphere" in failures[0].what:
            break
    assert PlanChecker(with_security_margin(scene, 0.0)).failures(result) == []
    assert len(failures) == 1 and "closer than the security margin (0.01 m)" in failures[0].what
    assert "sphere" in failures[0].what and " m apart" in failures[0].what
    # planned with it, the same seed keeps it
    assert checker.failures(plan(with_security_margin(scene, 0.01), "sequence", seed, 60)) == []


def test_an_init_closer_than_the_margin_is_refused_with_the_pair() -> None:
    # the ur3's shoulder starts 8.7 cm above the table
    scene = with_security_margin(scene_of("ur3_box_table"), 0.2)
    with pytest.raises(BadStartOrGoal, match=r"closer than planner.security_margin \(0.2 m\): .* <-> .* m apart"):
        PlanningProblem.of(scene, 0, 10.0)
    PlanningProblem.of(with_security_margin(scene, 0.01), 0, 10.0)


def _variant(tmp_path, name: str, *changes: tuple[str, str]):
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    from ..conftest import PROBLEMS

    text = (PROBLEMS / f"{name}.yaml").read_text()
    for old, new in changes:
        assert old in text
        text = text.replace(old, new, 1)
    path = tmp_path / f"{name}_touching.yaml"
    path.write_text(text)
    return build_scene(load_problem(path))


def _touching_at_grasp(scene, state: str, q, holder: str, held: str) -> None:
    """At ``q`` (in ``state``) the held object and its gripper's body touch: a collision
    for the bare checker, none for the state's validator and the plan checker."""
    graph = compile_graph(scene)
    pp = PlanningProblem.of(scene, 0, 10.0, graph)
    r = pp.constraints.state(state).project(q)
    assert r.success
    contacts = pp.validator.checker.contacts(r.q)
    assert contacts and all({c.owner_a, c.owner_b} == {holder, held} for c in contacts), contacts
    loop = next(t for t in graph.out_transitions(state) if t.is_loop)
    assert pp.validator_for(loop.name).is_free(r.q)
    assert pp.validator_for(loop.name).is_valid_path(np.array([r.q, r.q]))
    return r.q


def test_a_robot_gripper_may_touch_the_object_it_holds(tmp_path) -> None:
    # the handle 8 mm off centre: a pad of the UR3's tool link sinks 0.5 mm into the box it holds
    scene = _variant(tmp_path, "ur3_box_table", ("        pose: {quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}",
                                                 "        pose: {xyz: [0, 0.008, 0], quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}"))
    _touching_at_grasp(scene, "ur3/gripper grasps box/handle", scene.q_init, "ur3", "box")
    assert touches_at_grasp(scene, "ur3/gripper", "box/handle")
    assert not touches_at_grasp(scene_of("ur3_box_table"), "ur3/gripper", "box/handle")
    result = plan(scene, "sequence", seed=0, timeout=60)  # the pick and place, through the grasp
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []


def test_a_magnet_may_touch_the_sphere_it_holds(tmp_path) -> None:
    # magnet0 2.5 mm nearer the cylinder's centre: the sphere on it sinks 0.5 mm into the cylinder
    scene = _variant(tmp_path, "construction_set", ("    color: [0.2, 0.4, 0.9, 1.0]\n",
                                                    "    color: [0.2, 0.4, 0.9, 1.0]\n    grippers: {magnet0: {pose: {xyz: [-0.0595, 0, 0]}}}\n"),
                     ("sphere0: {xyz: [-0.06202136144745322,", "sphere0: {xyz: [-0.05952136144745322,"))
    state = "r1/gripper grasps cylinder0/handle : cylinder0/magnet0 grasps sphere0/magnet"
    q = _touching_at_grasp(scene, state, scene.q_goal, "cylinder0", "sphere0")
    # touching is allowed only where the magnet holds the sphere: elsewhere it is a collision
    graph = compile_graph(scene)
    free_loop = next(t for t in graph.out_transitions("free") if t.is_loop)
    assert not PlanningProblem.of(scene, 0, 10.0, graph).validator_for(free_loop.name).is_free(q)
