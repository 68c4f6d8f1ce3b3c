"""The compiler against HPP's own graphs (names, counts, ends, weights, containing states,
leaf constraints, waypoint chains), handover, rules, unplaceable objects, order."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from manipulation.graph import (
    ConstraintGraph,
    GraphTooLarge,
    Grasp,
    GraspComplement,
    PlacementComplement,
    PreGrasp,
    PrePlacement,
    compile_graph,
)
from manipulation.graph.factory import HandleInfo, Inventory, deciding_rule, grasp_allowed
from manipulation.spec.models import Rule

from .conftest import ROOT, HppGraph, problem_text, scene_from_text, without_object_surface

FULL = (True,) * 6


def assert_same_as_hpp(graph: ConstraintGraph, hpp: HppGraph) -> None:
    assert {s.name for s in graph.states} == set(hpp.states)
    for s in graph.states:
        assert {c.name for c in s.constraints} == hpp.states[s.name], s.name
    assert {t.name for t in graph.transitions} == set(hpp.transitions)
    for t in graph.transitions:
        h = hpp.transitions[t.name]
        ours = (t.source, t.target, t.weight, t.containing, t.short, {c.name for c in t.leaf}, t.chain)
        assert ours == (h.source, h.target, h.weight, h.containing, h.short, h.leaf, h.chain), t.name


def test_box_table_is_hpps_graph(box_table, hpp_dump) -> None:
    graph = compile_graph(box_table)
    assert [s.name for s in graph.main_states] == ["free", "ur3/gripper grasps box/handle"]
    assert [s.waypoint for s in graph.waypoint_states] == ["pregrasp", "intersec", "preplace"]
    assert len(graph.transitions) == 12
    assert_same_as_hpp(graph, hpp_dump("box"))


def test_spheres_is_hpps_graph(spheres, hpp_dump) -> None:
    # hpp_benchmark's ur3-spheres keeps the placement complement on intersec -> preplace
    graph = compile_graph(spheres, preplace_guide=True)
    assert len(graph.main_states) == 3 and len(graph.waypoint_states) == 6
    assert len(graph.transitions) == 31
    assert_same_as_hpp(graph, hpp_dump("spheres2"))


def test_one_sphere_is_hpps_graph(hpp_dump) -> None:
    text = problem_text("ur3_spheres")
    text = text.replace("  sphere1: *sphere\n", "").replace("    sphere1: {xyz: [0.3, 0, 0.02]}\n", "")
    text = text.replace("    sphere1: {xyz: [0.2, 0, 0.02]}\n", "")
    graph = compile_graph(scene_from_text(text), preplace_guide=True)
    assert len(graph.transitions) == 16
    assert_same_as_hpp(graph, hpp_dump("sphere1"))


def test_without_preplace_guide_only_intersec_preplace_differs(spheres) -> None:
    guided, plain = compile_graph(spheres, preplace_guide=True), compile_graph(spheres)
    differ = sorted(t.name for t, u in zip(guided.transitions, plain.transitions) if t.leaf != u.leaf)
    assert differ == ["ur3/gripper < sphere0/handle | 0-0_32", "ur3/gripper < sphere1/handle | 0-1_32",
                      "ur3/gripper > sphere0/handle | f_23", "ur3/gripper > sphere1/handle | f_23"]
    f23 = plain.transition("ur3/gripper > sphere0/handle | f_23")
    assert {c.name for c in f23.leaf} == {"ur3/gripper grasps sphere0/handle/complement", "place_sphere1/complement"}


def test_no_transition_between_the_two_grasp_states(spheres) -> None:
    graph = compile_graph(spheres)
    grasp_states = {s.name for s in graph.main_states if s.grasps}
    assert len(grasp_states) == 2
    assert not [t for t in graph.transitions if t.source in grasp_states and t.target in grasp_states and not t.is_loop]


def test_symmetric_handle_makes_level_set_transitions(spheres) -> None:
    graph = compile_graph(spheres)
    grasp, gcc = graph.state("ur3/gripper grasps sphere0/handle").constraints[0], None
    assert isinstance(grasp, Grasp) and grasp.mask == (True, True, True, False, True, True)
    loop = graph.transition("Loop | 0-0")
    gcc = next(c for c in loop.leaf if isinstance(c, GraspComplement))
    assert gcc.mask == (False, False, False, True, False, False) and gcc.parameterizable
    ls = graph.transition("ur3/gripper > sphere0/handle | f_ls")
    assert ls.weight == 10 and ls.chain[0] == "ur3/gripper > sphere0/handle | f_01_ls"
    first = graph.transition(ls.chain[0])
    assert first.level_set is not None
    assert first.level_set.condition == (grasp,)
    assert first.level_set.parameters == (gcc,)
    back = graph.transition(graph.transition("ur3/gripper < sphere0/handle | 0-0_ls").chain[0])
    assert back.containing == "ur3/gripper grasps sphere0/handle"
    assert back.level_set is not None and back.level_set.condition == graph.state("free").constraints


def test_full_grasp_has_no_level_set_with_one_object(box_table) -> None:
    graph = compile_graph(box_table)
    assert not [t for t in graph.transitions if t.name.endswith("_ls") or t.level_set]
    assert graph.transition("Loop | 0-0").leaf == ()


def test_clearance_and_preplacement_distance_come_from_the_problem(box_table) -> None:
    graph = compile_graph(box_table)
    pregrasp = graph.state("ur3/gripper > box/handle | f_pregrasp")
    pg = next(c for c in pregrasp.constraints if isinstance(c, PreGrasp))
    assert pg.clearance == pytest.approx(0.025 + box_table.grippers["ur3/gripper"].clearance)
    preplace = graph.state("ur3/gripper > box/handle | f_preplace")
    pp = next(c for c in preplace.constraints if isinstance(c, PrePlacement))
    assert pp.distance == box_table.problem.planner.preplacement_distance
    assert pp.surfaces == ("box/bottom",) and pp.supports == ("table/top",)


def test_handover_states_and_edges(handover) -> None:
    graph = compile_graph(handover)
    both = "left/gripper grasps bar/left_end : right/gripper grasps bar/right_end"
    assert [s.name for s in graph.main_states] == [
        "free", "left/gripper grasps bar/left_end", both, "right/gripper grasps bar/right_end"]
    give = graph.transition("right/gripper > bar/right_end | 0-0")
    assert (give.source, give.target, give.weight) == ("left/gripper grasps bar/left_end", both, 1)
    # the bar is held: no placement, so the only waypoint is the pregrasp
    assert graph.waypoint_states_of(give.name) == ("right/gripper > bar/right_end | 0-0_pregrasp",)
    wp = graph.state("right/gripper > bar/right_end | 0-0_pregrasp")
    assert {c.name for c in wp.constraints} == {"left/gripper grasps bar/left_end", "right/gripper pregrasps bar/right_end"}
    for sub in give.chain:
        assert graph.transition(sub).containing == "left/gripper grasps bar/left_end"
    take_back = graph.transition("left/gripper < bar/left_end | 0-0:1-1")
    assert take_back.target == "right/gripper grasps bar/right_end" and len(take_back.chain) == 2
    assert both in {t.target for t in graph.out_transitions("right/gripper grasps bar/right_end")}


def test_rules_prune_grasps(handover) -> None:
    everything = compile_graph(handover, rules=[])
    # each gripper may hold either end: 1 + 2 x 2 single grasps + 2 handovers
    assert len(everything.main_states) == 7
    left_only = compile_graph(handover, rules=[Rule(gripper="right/.*", allow=False)])
    assert [s.name for s in left_only.main_states] == [
        "free", "left/gripper grasps bar/left_end", "left/gripper grasps bar/right_end"]
    problem_rules = compile_graph(handover)
    assert not [s for s in problem_rules.main_states if ("left/gripper", "bar/right_end") in s.grasps]


def test_first_matching_rule_decides() -> None:
    rules = [Rule(gripper="left/gripper", handle="bar/left_end"), Rule(allow=False)]
    assert grasp_allowed(rules, "left/gripper", "bar/left_end")
    assert not grasp_allowed(rules, "left/gripper", "bar/right_end")
    assert deciding_rule(rules, "right/gripper", "bar/left_end") == 1
    assert grasp_allowed([], "any/gripper", "any/handle")
    assert grasp_allowed([Rule(gripper="left", allow=False)], "left/gripper", "h/h")  # full match only


def test_object_without_contact_surface_is_always_held(handover) -> None:
    text = problem_text("dual_arm_handover")
    graph = compile_graph(scene_from_text(without_object_surface(text)))
    assert [s.name for s in graph.main_states] == [
        "left/gripper grasps bar/left_end",
        "left/gripper grasps bar/left_end : right/gripper grasps bar/right_end",
        "right/gripper grasps bar/right_end"]
    assert not [s for s in graph.states if s.waypoint in ("intersec", "preplace")]
    assert not [c for c in graph.constraints() if isinstance(c, PlacementComplement)]


def test_order_is_stable_across_processes(spheres) -> None:
    script = ("import json; from manipulation.graph import compile_graph; from manipulation.graph.export import to_json;"
              "from manipulation.scene import build_scene; from manipulation.spec import load_problem;"
              "print(json.dumps(to_json(compile_graph(build_scene(load_problem('problems/ur3_spheres.yaml'))))))")
    outputs = [subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, check=True,
                              env={**os.environ, "PYTHONHASHSEED": seed}).stdout for seed in ("1", "2")]
    assert outputs[0] == outputs[1]
    from manipulation.graph.export import to_json
    assert json.loads(outputs[0]) == json.loads(json.dumps(to_json(compile_graph(spheres))))


def _inventory(grippers: int, objects: int) -> Inventory:
    return Inventory(
        grippers=tuple(f"r{i}/hand" for i in range(grippers)), gripper_clearance=(0.0,) * grippers,
        handles=tuple(HandleInfo(f"o{j}/h", f"o{j}", FULL, 0.05) for j in range(objects)),
        objects=tuple(f"o{j}" for j in range(objects)), object_surfaces=tuple((f"o{j}/bottom",) for j in range(objects)),
        supports=("table/top",), preplacement_distance=0.05)


def test_state_count_is_the_number_of_partial_matchings() -> None:
    # sum_k C(G, k) H! / (H - k)!: 2 grippers, 3 handles -> 1 + 6 + 6
    graph = compile_graph(_inventory(2, 3))
    assert len(graph.main_states) == 13
    assert len({s.name for s in graph.states}) == len(graph.states)
    assert len({t.name for t in graph.transitions}) == len(graph.transitions)


def test_too_many_states_is_an_error_that_names_a_rule() -> None:
    with pytest.raises(GraphTooLarge) as e:
        compile_graph(_inventory(3, 6), max_states=50)
    assert "more than 50 main states" in str(e.value)
    assert "{gripper: 'r0/hand', handle: 'o0/.*', allow: false}" in str(e.value)
    assert e.value.exit_code == 2
