"""DOT (rendered by Graphviz), JSON that lists exactly the compiled graph, a clear error
without ``dot``."""

from __future__ import annotations

import json
import re
import shutil

import pytest

from manipulation.graph import compile_graph
from manipulation.graph.export import GraphvizMissing, render, to_dot, to_json

needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed")
NODE = re.compile(r'^  "([^"]+)" \[(.*)\];$')
EDGE = re.compile(r'^  "([^"]+)" -> "([^"]+)" \[label="([^"]+)", tooltip="([^"]*)"')


def test_dot_has_one_node_per_state_and_one_edge_per_transition(spheres) -> None:
    graph = compile_graph(spheres)
    lines = to_dot(graph).splitlines()
    nodes = {m.group(1): m.group(2) for line in lines if (m := NODE.match(line))}
    edges = [m.groups() for line in lines if (m := EDGE.match(line))]
    assert set(nodes) == {s.name for s in graph.states}
    assert [(a, b, name) for a, b, name, _ in edges] == [(t.source, t.target, t.name) for t in graph.transitions]
    for s in graph.states:
        assert ("dashed" in nodes[s.name]) == s.is_waypoint
        for c in s.constraints:
            assert c.name in nodes[s.name]  # in the tooltip
    tooltip = dict((name, tip) for _, _, name, tip in edges)["Loop | f"]
    assert "place_sphere0/complement" in tooltip and "place_sphere1/complement" in tooltip


def test_dot_without_sub_transitions(box_table) -> None:
    lines = to_dot(compile_graph(box_table), sub_transitions=False).splitlines()
    assert [m.group(1) for line in lines if (m := NODE.match(line))] == ["free", "ur3/gripper grasps box/handle"]
    assert len([line for line in lines if EDGE.match(line)]) == 4


@needs_dot
def test_dot_renders_with_graphviz(handover) -> None:
    text = to_dot(compile_graph(handover))
    svg = render(text, "svg")
    assert b"<svg" in svg and b"right/gripper &gt; bar/right_end | 0&#45;0" in svg
    assert render(text, "png").startswith(b"\x89PNG")


def test_missing_dot_is_a_clear_error(box_table, monkeypatch) -> None:
    monkeypatch.setattr("manipulation.graph.export.shutil.which", lambda name: None)
    with pytest.raises(GraphvizMissing, match="apt-get install graphviz"):
        render(to_dot(compile_graph(box_table)), "svg")


def test_json_lists_exactly_the_compiled_graph(handover) -> None:
    graph = compile_graph(handover)
    doc = json.loads(json.dumps(to_json(graph)))
    assert doc["format"] == "manip-constraint-graph" and doc["version"] == 1
    assert [(s["name"], s["waypoint"], s["constraints"]) for s in doc["states"]] == [
        (s.name, s.is_waypoint, [c.name for c in s.constraints]) for s in graph.states]
    assert [(t["name"], t["from"], t["to"], t["in"], t["leaf"], t["waypoints"], t["weight"]) for t in doc["transitions"]] == [
        (t.name, t.source, t.target, t.containing, [c.name for c in t.leaf], list(t.chain), t.weight)
        for t in graph.transitions]
    used = {n for s in doc["states"] for n in s["constraints"]} | {n for t in doc["transitions"] for n in t["path"]}
    assert set(doc["constraints"]) == used
    grasp = doc["constraints"]["left/gripper grasps bar/left_end"]
    assert grasp["kind"] == "Grasp" and grasp["mask"] == [True] * 6 and not grasp["parameterizable"]
    assert doc["constraints"]["place_bar"]["supports"] == ["left_table/top", "right_table/top"]
