"""The constraint graph as an SVG (``manip graph --svg``'s drawing) with one state and one
transition highlighted: the ones a plan's current segment leaves from and follows.

Graphviz writes each node as ``<g class="node"><title>NAME</title>...`` and each edge as
``<g class="edge">`` whose label ``<text>`` is the transition's name; highlighting
recolours those groups' shapes, so the layout is computed once."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from manipulation.graph.export import render, to_dot
from manipulation.graph.model import ConstraintGraph

SVG = "http://www.w3.org/2000/svg"
XLINK = "http://www.w3.org/1999/xlink"
ET.register_namespace("", SVG)
ET.register_namespace("xlink", XLINK)

STATE_FILL = "#f5b041"
EDGE_COLOUR = "#d35400"
SHAPES = ("ellipse", "polygon", "path")


def graph_svg(graph: ConstraintGraph) -> str:
    """The whole graph (waypoint states included: a plan's segments run between them)
    rendered by Graphviz's ``dot``; raises ``GraphvizMissing`` when it is not installed."""
    return render(to_dot(graph, sub_transitions=True), "svg").decode()


def _groups(root: ET.Element, kind: str):
    return (g for g in root.iter(f"{{{SVG}}}g") if g.get("class") == kind)


def _title(g: ET.Element) -> str:
    t = g.find(f"{{{SVG}}}title")
    return "" if t is None or t.text is None else t.text


def _label(g: ET.Element) -> str:
    return " ".join(t.text or "" for t in g.iter(f"{{{SVG}}}text"))


def highlighted(svg: str, state: str | None, transition: str | None) -> str:
    """``svg`` with the node ``state`` filled and the edge labelled ``transition`` drawn
    thick and coloured; fitted to its container's width."""
    root = ET.fromstring(svg)
    for g in _groups(root, "node"):
        if _title(g) == state:
            for shape in g.iter():
                if shape.tag.rsplit("}", 1)[-1] in SHAPES:
                    shape.set("fill", STATE_FILL)
                    shape.set("stroke-width", "3")
    for g in _groups(root, "edge"):
        if transition is not None and _label(g) == transition:
            for shape in g.iter():
                tag = shape.tag.rsplit("}", 1)[-1]
                if tag in SHAPES:
                    shape.set("stroke", EDGE_COLOUR)
                    shape.set("stroke-width", "3")
                    if tag == "polygon":
                        shape.set("fill", EDGE_COLOUR)
                if tag == "text":
                    shape.set("fill", EDGE_COLOUR)
                    shape.set("font-weight", "bold")
    root.set("width", "100%")
    root.attrib.pop("height", None)
    return ET.tostring(root, encoding="unicode")
