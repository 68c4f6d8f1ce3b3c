"""The graph for people and for programs: Graphviz DOT (and SVG/PNG through ``dot``), JSON.

DOT: main states are filled ellipses, waypoint states small dashed boxes; waypoint
transitions are dotted (as in HPP's dumps), their sub-transitions solid and thin, level-set
ones orange. Every node and edge has a tooltip listing its constraints (shown by SVG
viewers and browsers on hover).

JSON (``format`` :data:`JSON_FORMAT`, ``version`` :data:`JSON_VERSION`): ``constraints``
(name -> descriptor), ``states`` (name, waypoint, kind, priority, constraint names) and
``transitions`` (name, from, to, in, leaf, path, waypoints, weight, short, level_set,
grasp, direction), in the compiler's order.
"""

from __future__ import annotations

import shutil
import subprocess
from typing import Literal

from manipulation.errors import ManipError
from manipulation.graph.model import ConstraintGraph, State, Transition
from manipulation.graph.symbols import Constraint, constraint_record

JSON_FORMAT = "manip-constraint-graph"
JSON_VERSION = 1
RENDER_TIMEOUT_S = 120
NEWLINE = "&#10;"  # a line break inside a Graphviz tooltip


class GraphvizMissing(ManipError):
    """Graphviz's ``dot`` program is not installed."""

    exit_code = 69  # EX_UNAVAILABLE


class RenderFailed(ManipError):
    """``dot`` ran but could not render the graph."""

    exit_code = 70


# ---------------------------------------------------------------- DOT
def _quoted(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", NEWLINE) + '"'


def _attributes(**attrs: str | float) -> str:
    return "[" + ", ".join(f"{k}={_quoted(str(v))}" for k, v in attrs.items()) + "]"


def _listing(title: str, constraints: tuple[Constraint, ...]) -> str:
    lines = [title] + [f"- {c.describe()}" for c in constraints]
    return NEWLINE.join(lines) if constraints else f"{title} none"


def _state_tooltip(s: State) -> str:
    kind = f"waypoint state ({s.waypoint})" if s.is_waypoint else f"state, priority {s.priority}"
    return f"{s.name}{NEWLINE}{kind}{NEWLINE}{_listing('constraints:', s.constraints)}"


def _transition_tooltip(t: Transition, graph: ConstraintGraph) -> str:
    parts = [t.name, f"in '{t.containing}', weight {t.weight}" + (", short" if t.short else "")]
    if t.is_waypoint_transition:
        parts.append(NEWLINE.join(["through:"] + [f"- {w}" for w in graph.waypoint_states_of(t.name)]))
    else:
        parts.append(_listing("leaf (parameterizable):", t.leaf))
        parts.append(_listing("path constraints:", t.path))
    if t.level_set is not None:
        parts.append(_listing("level set, condition:", t.level_set.condition))
        parts.append(_listing("level set, parameters:", t.level_set.parameters))
    return NEWLINE.join(parts)


def _state_line(s: State) -> str:
    if s.is_waypoint:
        style = dict(shape="box", style="dashed,rounded", fontsize=9, color="gray40", fontcolor="gray25")
    else:
        style = dict(shape="ellipse", style="filled,bold", fillcolor="#dbe9f6", fontsize=14)
    return f"  {_quoted(s.name)} {_attributes(label=s.name, tooltip=_state_tooltip(s), **style)};"


def _transition_line(t: Transition, graph: ConstraintGraph) -> str:
    if t.is_waypoint_transition:
        style = dict(style="dotted", dir="both", arrowtail="dot", penwidth=2, fontsize=11)
    elif t.is_loop:
        style = dict(penwidth=0.7, fontsize=10)
    else:
        style = dict(penwidth=1, fontsize=8, color="gray30")
    if t.level_set is not None or t.name.endswith("_ls"):
        style["color"] = "darkorange"
    tip = _transition_tooltip(t, graph)
    return (f"  {_quoted(t.source)} -> {_quoted(t.target)} "
            f"{_attributes(label=t.name, tooltip=tip, labeltooltip=tip, **style)};")


def to_dot(graph: ConstraintGraph, sub_transitions: bool = True) -> str:
    """The graph in Graphviz DOT; ``sub_transitions=False`` leaves out the sub-transitions
    of waypoint transitions (and so the waypoint states)."""
    states = graph.states if sub_transitions else graph.main_states
    transitions = [t for t in graph.transitions if sub_transitions or not t.is_sub_transition]
    lines = ["digraph constraint_graph {",
             f"  graph {_attributes(tooltip='constraint graph', fontname='Helvetica', overlap='false')};",
             f"  node {_attributes(fontname='Helvetica')};",
             f"  edge {_attributes(fontname='Helvetica')};"]
    lines += [_state_line(s) for s in states]
    lines += [_transition_line(t, graph) for t in transitions]
    lines.append("}")
    return "\n".join(lines) + "\n"


def render(dot: str, fmt: Literal["svg", "png"]) -> bytes:
    """``dot`` text rendered by Graphviz to SVG or PNG."""
    exe = shutil.which("dot")
    if exe is None:
        raise GraphvizMissing(
            "rendering the graph needs Graphviz's 'dot' program, which is not on the PATH. Install Graphviz "
            "(Debian/Ubuntu: apt-get install graphviz; macOS: brew install graphviz), or write DOT with "
            "`manip graph FILE --dot -o graph.dot` and render it elsewhere.")
    try:
        done = subprocess.run([exe, f"-T{fmt}"], input=dot.encode(), capture_output=True, timeout=RENDER_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise RenderFailed(f"Graphviz's dot took more than {RENDER_TIMEOUT_S} s to lay the graph out; it is too large "
                           f"to draw: prune it with 'rules', or use --json.") from None
    if done.returncode != 0:
        raise RenderFailed(f"Graphviz's dot could not render the graph ({done.stderr.decode(errors='replace').strip()}). "
                           f"This is a bug of manip; report it with the DOT from `manip graph FILE --dot`.")
    return done.stdout


# ---------------------------------------------------------------- JSON
def _names(constraints: tuple[Constraint, ...]) -> list[str]:
    return [c.name for c in constraints]


def _state_record(s: State) -> dict:
    return {"name": s.name, "waypoint": s.is_waypoint, "kind": s.waypoint, "priority": s.priority,
            "constraints": _names(s.constraints)}


def _transition_record(t: Transition) -> dict:
    return {
        "name": t.name, "from": t.source, "to": t.target, "in": t.containing,
        "leaf": _names(t.leaf), "path": _names(t.path), "waypoints": list(t.chain),
        "weight": t.weight, "short": t.short,
        "level_set": None if t.level_set is None else {
            "condition": _names(t.level_set.condition), "parameters": _names(t.level_set.parameters)},
        "grasp": None if t.grasp is None else list(t.grasp), "direction": t.direction,
    }


def to_json(graph: ConstraintGraph) -> dict:
    """A JSON-ready dictionary of the whole graph (see the module docstring)."""
    return {
        "format": JSON_FORMAT,
        "version": JSON_VERSION,
        "grippers": list(graph.grippers),
        "handles": list(graph.handles),
        "objects": list(graph.objects),
        "constraints": {c.name: constraint_record(c) for c in graph.constraints()},
        "states": [_state_record(s) for s in graph.states],
        "transitions": [_transition_record(t) for t in graph.transitions],
    }
