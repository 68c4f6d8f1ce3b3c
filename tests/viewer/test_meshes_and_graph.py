"""The meshes drawn for the scene's coal geometry, and the graph SVG's highlighting."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET

import coal
import numpy as np
import pytest

from manipulation.graph import compile_graph
from manipulation.scene import build_scene
from manipulation.spec import load_problem
from manipulation.viewer.graph_svg import EDGE_COLOUR, STATE_FILL, SVG, graph_svg, highlighted
from manipulation.viewer.meshes import geometry_mesh, scene_meshes

from .conftest import UR3_BOX


@pytest.mark.parametrize("geometry, extent", [
    (coal.Box(0.1, 0.2, 0.3), (0.1, 0.2, 0.3)),
    (coal.Cylinder(0.05, 0.4), (0.1, 0.1, 0.4)),
    (coal.Sphere(0.1), (0.2, 0.2, 0.2)),
])
def test_primitives_are_tessellated_at_their_size(geometry, extent) -> None:
    mesh = geometry_mesh(geometry)
    assert np.allclose(mesh.vertices.max(axis=0) - mesh.vertices.min(axis=0), extent, atol=2e-3)
    assert mesh.faces.max() < len(mesh.vertices)


def test_every_body_of_the_scene_gets_a_mesh_of_its_kind() -> None:
    scene = build_scene(load_problem(UR3_BOX))
    meshes = scene_meshes(scene)
    assert len(meshes) == len(scene.geom.geometryObjects)
    assert {b.kind for b in meshes} == {"robot", "object", "environment"}
    urdf_mesh = next(b for b in meshes if b.kind == "robot")
    geometry = scene.geom.geometryObjects[urdf_mesh.index].geometry
    assert len(urdf_mesh.mesh.faces) == geometry.num_tris and len(urdf_mesh.mesh.vertices) == geometry.num_vertices


def _shapes_of(svg: str, kind: str, match) -> list[ET.Element]:
    root = ET.fromstring(svg)
    out = []
    for g in root.iter(f"{{{SVG}}}g"):
        if g.get("class") == kind and match(g):
            out += [e for e in g.iter() if e.tag.rsplit("}", 1)[-1] in ("ellipse", "polygon", "path")]
    return out


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed (apt-get install graphviz)")
def test_the_current_state_and_transition_are_highlighted() -> None:
    graph = compile_graph(build_scene(load_problem(UR3_BOX)))
    svg = graph_svg(graph)
    transition = next(t for t in graph.transitions if not t.is_loop and not t.is_waypoint_transition)
    out = highlighted(svg, transition.source, transition.name)

    def is_state(g):
        return g.find(f"{{{SVG}}}title").text == transition.source

    def is_edge(g):
        return transition.name in [t.text for t in g.iter(f"{{{SVG}}}text")]

    assert all(e.get("fill") == STATE_FILL for e in _shapes_of(out, "node", is_state))
    assert all(e.get("stroke") == EDGE_COLOUR for e in _shapes_of(out, "edge", is_edge))
    assert _shapes_of(out, "edge", is_edge)
    others = _shapes_of(out, "node", lambda g: not is_state(g))
    assert others and not any(e.get("fill") == STATE_FILL for e in others)
    assert not any(e.get("fill") == STATE_FILL for e in _shapes_of(svg, "node", is_state))
