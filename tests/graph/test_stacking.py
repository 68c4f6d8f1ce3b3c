"""Stacks and object grippers in the graph: the construction set compiles to HPP's graphs
(sizes HPP's factory prints for the same grasps), an object's surfaces support the
others as the rules and flags say, an object's gripper never holds its own handles."""

from __future__ import annotations

from pathlib import Path

import pytest

from manipulation.graph import Placement, compile_graph, inventory
from manipulation.scene import build_scene
from manipulation.spec import load_problem
from manipulation.spec.models import PlacementRule, Rule

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


@pytest.fixture(scope="module")
def construction_set():
    return build_scene(load_problem(PROBLEMS / "construction_set.yaml"))


@pytest.fixture(scope="module")
def tower():
    return build_scene(load_problem(PROBLEMS / "ur3_tower.yaml"))


def test_construction_set_mrrt_graph_has_hpps_size(construction_set):
    # bench_hpp_construction_set.py --planner mrrt: 28 states (9 main), 111 transitions
    g = compile_graph(construction_set)
    assert (len(g.main_states), len(g.states), len(g.transitions)) == (9, 28, 111)
    goal = g.state("cylinder0/magnet0 grasps sphere0/magnet : cylinder0/magnet1 grasps sphere1/magnet")
    assert goal.placed == ("cylinder0", "cylinder1")  # the spheres ride on the magnets


def test_construction_set_possible_grasps_graph_has_hpps_size(construction_set):
    # --planner spf: possibleGrasps r0, r1 -> every sphere/cylinder handle, magnet0 -> sphere0, magnet1 -> sphere1
    scene = construction_set.with_planner_settings()
    rules = [Rule(gripper="r[01]/gripper", handle="(sphere[01]|cylinder[01])/handle"),
             Rule(gripper="cylinder0/magnet0", handle="sphere0/magnet"),
             Rule(gripper="cylinder0/magnet1", handle="sphere1/magnet"), Rule(allow=False)]
    inv = inventory(scene, rules)
    import dataclasses
    g = compile_graph(dataclasses.replace(inv, states=None))
    assert (len(g.main_states), len(g.states), len(g.transitions)) == (84, 592, 2668)


def test_object_gripper_never_holds_its_own_handle(construction_set):
    import dataclasses
    inv = dataclasses.replace(inventory(construction_set, []), states=None)
    g = compile_graph(inv, max_states=100000)
    for s in g.main_states:
        for gripper, handle in s.grasps:
            assert gripper.split("/")[0] != handle.split("/")[0]
        holders = {h.split("/")[0]: gr.split("/")[0] for gr, h in s.grasps if gr.startswith("cylinder")}
        assert not any(holders.get(holders.get(o)) == o for o in holders)  # no A holds B holds A


def test_placements_on_object_surfaces_follow_flags_and_rules(tower):
    inv = inventory(tower)
    supports = dict(zip(inv.objects, inv.supports_of))
    assert supports == {"cube_a": ("table/top",), "cube_b": ("table/top", "cube_a/top"),
                        "cube_c": ("table/top", "cube_a/top", "cube_b/top")}
    # the tops are supports only ('rest: false'), the bottoms never support ('support: false')
    assert inv.object_surfaces == (("cube_a/bottom",), ("cube_b/bottom",), ("cube_c/bottom",))
    free = compile_graph(tower).state("free")
    place_c = next(c for c in free.constraints if isinstance(c, Placement) and c.object == "cube_c")
    assert place_c.supports == ("table/top", "cube_a/top", "cube_b/top")
    # without the rules every top supports every other cube
    unruled = inventory(tower, [PlacementRule(object="cube_a", support="table/top")])
    assert unruled.supports_of[0] == ("table/top", "cube_b/top", "cube_c/top")


def test_objects_that_may_lie_on_each_other_are_warned_of(tower):
    from manipulation.graph.checks import check_support_cycles

    assert check_support_cycles(inventory(tower)) == []  # the tower's rules order the supports
    unruled = check_support_cycles(inventory(tower, []))
    assert [f.subject for f in unruled] == ["cube_a, cube_b", "cube_a, cube_c", "cube_b, cube_c"]
    assert "{object: 'cube_a', support: 'cube_b/.*', allow: false}" in unruled[0].message
