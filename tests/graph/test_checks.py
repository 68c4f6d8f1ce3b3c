"""Checks before planning: size and the rule that prunes it, init/goal states, reachability,
ungraspable handles, unplaceable objects, unused surfaces."""

from __future__ import annotations

import re

import yaml

from manipulation.graph import compile_graph
from manipulation.graph.checks import check_graph, check_reachable, check_size, grasps_at
from manipulation.graph.factory import HandleInfo, Inventory
from manipulation.spec.models import Rule

from .conftest import problem_text, scene_from_text, without_object_surface

FULL = (True,) * 6


def codes(findings) -> list[tuple[str, str, str]]:
    return [(f.level, f.code, f.subject) for f in findings]


def test_bundled_problems_have_nothing_to_fix(box_table, spheres, handover) -> None:
    for scene in (box_table, spheres, handover):
        findings = check_graph(compile_graph(scene), scene)
        assert codes(findings) == [("info", "size", "graph")]


def test_size_counts_states_and_transitions(box_table) -> None:
    (size,) = [f for f in check_graph(compile_graph(box_table), box_table) if f.code == "size"]
    assert "5 states (2 main, 3 waypoint), 12 transitions (4 loops and waypoint transitions, 8 sub-transitions)" in size.message


def test_explosion_warning_names_a_rule_that_prunes_what_it_says() -> None:
    inv = Inventory(
        grippers=("a/hand", "b/hand", "c/hand"), gripper_clearance=(0.0,) * 3,
        handles=tuple(HandleInfo(f"o{j}/h", f"o{j}", FULL, 0.05) for j in range(6)),
        objects=tuple(f"o{j}" for j in range(6)), object_surfaces=tuple((f"o{j}/bottom",) for j in range(6)),
        supports=("table/top",), preplacement_distance=0.05)
    graph = compile_graph(inv)
    finding = check_size(graph)
    assert finding.level == "warning"
    rule_text = re.search(r"add the rule (\{.*?\})", finding.message).group(1)
    removed = int(re.search(r"it removes (\d+) of the (\d+) main states", finding.message).group(1))
    pruned = compile_graph(inv, rules=[Rule(**yaml.safe_load(rule_text))])
    assert len(graph.main_states) - len(pruned.main_states) == removed > 0


def test_grasps_at_reads_who_holds_what(box_table) -> None:
    assert grasps_at(box_table, box_table.q_init) == frozenset()
    import pinocchio as pin
    model, data = box_table.model, box_table.model.createData()
    q = box_table.q_init.copy()
    pin.framesForwardKinematics(model, data, q)
    g, h, box = box_table.grippers["ur3/gripper"], box_table.handles["box/handle"], box_table.objects["box"]
    # put the box where the gripper holds it: oM_box = oM_g (M_h in the box)^-1
    q[box.idx_q:box.idx_q + 7] = pin.SE3ToXYZQUAT(data.oMf[g.frame_id] * h.placement.inverse())
    assert grasps_at(box_table, q) == frozenset({("ur3/gripper", "box/handle")})


def test_unreachable_states_are_reported() -> None:
    # A cannot be placed, so it is always held; from "g1 holds A" no grasp or release leads
    # to "g2 holds A" (the handle is taken and A cannot be put down)
    inv = Inventory(
        grippers=("g1/hand", "g2/hand"), gripper_clearance=(0.0, 0.0),
        handles=(HandleInfo("A/h", "A", FULL, 0.05), HandleInfo("B/h", "B", FULL, 0.05)),
        objects=("A", "B"), object_surfaces=((), ("B/bottom",)), supports=("table/top",), preplacement_distance=0.05)
    graph = compile_graph(inv)
    assert [s.name for s in graph.main_states] == [
        "g1/hand grasps A/h", "g1/hand grasps A/h : g2/hand grasps B/h",
        "g1/hand grasps B/h : g2/hand grasps A/h", "g2/hand grasps A/h"]
    unreachable = check_reachable(graph, "g1/hand grasps A/h")
    assert sorted(f.subject for f in unreachable) == ["g1/hand grasps B/h : g2/hand grasps A/h", "g2/hand grasps A/h"]
    assert all(f.level == "warning" for f in unreachable)


def test_handle_no_gripper_may_grasp(handover) -> None:
    text = problem_text("dual_arm_handover")
    rules = "rules:  # first match decides: each gripper holds the end on its own side only\n"
    one_end = scene_from_text(text.replace(rules, rules + "  - {handle: bar/right_end, allow: false}\n"))
    findings = check_graph(compile_graph(one_end), one_end)
    (f,) = [f for f in findings if f.code == "ungraspable-handle"]
    assert (f.level, f.subject) == ("warning", "bar/right_end")
    assert "rule #1 of 'rules'" in f.message
    nothing = scene_from_text(text.replace(rules, rules + "  - {allow: false}\n"))
    findings = check_graph(compile_graph(nothing), nothing)
    assert {(f.level, f.subject) for f in findings if f.code == "ungraspable-handle"} == {
        ("error", "bar/left_end"), ("error", "bar/right_end")}  # the bar has a goal: it cannot move


def test_init_in_no_state_when_an_unplaceable_object_is_free() -> None:
    text = problem_text("dual_arm_handover")
    scene = scene_from_text(without_object_surface(text))
    findings = check_graph(compile_graph(scene), scene)
    assert ("error", "init-state", "init") in codes(findings)
    assert ("info", "unplaceable-object", "bar") in codes(findings)
    init = next(f for f in findings if f.code == "init-state")
    assert "'bar' cannot be placed" in init.message and findings[0] is init  # errors first


def test_surfaces_nothing_can_be_placed_on() -> None:
    text = problem_text("ur3_box_table")
    # the table's surface on its underside, facing down: a valid surface nothing can rest on
    down = text.replace("[[-0.1, -0.3, 0.011], [0.25, -0.3, 0.011], [0.25, 0.3, 0.011], [-0.1, 0.3, 0.011]]",
                        "[[-0.1, 0.3, -0.011], [0.25, 0.3, -0.011], [0.25, -0.3, -0.011], [-0.1, -0.3, -0.011]]")
    assert down != text
    scene = scene_from_text(down)
    assert ("warning", "unused-surface", "table/top") in codes(check_graph(compile_graph(scene), scene))
    no_object_surface = scene_from_text(without_object_surface(text))
    found = codes(check_graph(compile_graph(no_object_surface), no_object_surface))
    assert ("warning", "unused-surface", "table/top") in found
    assert ("error", "init-state", "init") in found
