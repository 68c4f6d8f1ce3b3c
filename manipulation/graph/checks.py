"""What to fix before planning, read off the compiled graph and the scene.

Each finding is a frozen record (``level``, ``code``, ``subject``, ``message``):

- ``size`` (info, or warning past :data:`WARN_MAIN_STATES` / :data:`WARN_TRANSITIONS`):
  the number of states and transitions; a warning names the rule that prunes most;
- ``init-state`` / ``goal-state`` (error): the initial (goal) configuration holds a set of
  grasps that is no state of the graph;
- ``unreachable`` (warning): main states no transition path leads to from the init state;
- ``ungraspable-handle`` (warning; error when its object has a goal): no gripper may grasp
  the handle, with the rules that forbid it;
- ``unplaceable-object`` (info): an object with no contact surface, or no support to lie
  on, is held in every state;
- ``unused-surface`` (warning): an environment surface nothing can be placed on (no
  object has a contact surface, or it faces down), an object surface with no support;
- ``support-cycle`` (warning): two objects may each lie on the other, so their
  placements depend on each other and are solved by Newton instead of substitution.
"""

from __future__ import annotations

import re
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from manipulation.constraints import grasp as grasp_function
from manipulation.graph.factory import (
    Inventory,
    deciding_rule,
    grasp_allowed,
    grasp_counts,
    inventory,
    pruning_rule,
)
from manipulation.graph.model import ConstraintGraph
from manipulation.scene.builder import Scene

WARN_MAIN_STATES = 100
WARN_TRANSITIONS = 2000
GRASP_TOLERANCE = 1e-3  # m and rad: a gripper this close to a handle at init holds it
MIN_SUPPORT_NORMAL_Z = 0.5  # a support tilted more than 60 degrees holds nothing

Level = Literal["info", "warning", "error"]


@dataclass(frozen=True)
class Finding:
    level: Level
    code: str
    subject: str
    message: str

    def line(self) -> str:
        return f"{self.level}: {self.message}"


def grasps_at(scene: Scene, q: np.ndarray, tolerance: float = GRASP_TOLERANCE) -> frozenset[tuple[str, str]]:
    """(gripper, handle) pairs whose frames coincide at ``q`` on the handle's mask rows."""
    held = set()
    for g in scene.grippers.values():
        for h in scene.handles.values():
            f = grasp_function(scene.model, g.frame_id, h.frame_id, mask=h.mask)
            if np.max(np.abs(f.value(q))) < tolerance:
                held.add((g.name, h.name))
    return frozenset(held)


def reachable_states(graph: ConstraintGraph, start: str) -> set[str]:
    """States a sequence of transitions (sub-transitions included) leads to from ``start``."""
    seen, todo = {start}, deque([start])
    while todo:
        for t in graph.out_transitions(todo.popleft(), sub=True):
            if t.target not in seen:
                seen.add(t.target)
                todo.append(t.target)
    return seen


def check_size(graph: ConstraintGraph) -> Finding:
    main, wp, nt = len(graph.main_states), len(graph.waypoint_states), len(graph.transitions)
    selectable = sum(not t.is_sub_transition for t in graph.transitions)
    text = (f"{main + wp} states ({main} main, {wp} waypoint), {nt} transitions "
            f"({selectable} loops and waypoint transitions, {nt - selectable} sub-transitions)")
    if main <= WARN_MAIN_STATES and nt <= WARN_TRANSITIONS:
        return Finding("info", "size", "graph", text + ".")
    counts = grasp_counts(graph.grippers, graph.objects, graph.main_states)
    (g, o), k = max(counts.items(), key=lambda kv: kv[1])
    return Finding("warning", "size", "graph",
                   f"{text}: the combinatorics of grasps explode and planning will be slow. If '{g}' never "
                   f"needs to hold '{o}', add the rule {pruning_rule(g, o)} at the top of 'rules': it removes "
                   f"{k} of the {main} main states.")


def check_configuration(graph: ConstraintGraph, grasps: frozenset[tuple[str, str]], which: str,
                        inv: Inventory) -> Finding | None:
    """An error when the grasps held at the init (goal) configuration are no state."""
    if graph.state_with_grasps(grasps) is not None:
        return None
    held = ", ".join(f"{g} grasps {h}" for g, h in sorted(grasps)) or "nothing"
    held_objects = {h.split("/", 1)[0] for _, h in grasps}
    free_unplaceable = [o for i, o in enumerate(inv.objects) if not inv.placeable(i) and o not in held_objects]
    why = (f" '{free_unplaceable[0]}' cannot be placed (it has no contact surface, or the environment has none) "
           f"and so must be held, but the {which} configuration puts no gripper on its handles: give it a contact "
           f"surface, or pose it in a gripper in '{which}'." if free_unplaceable else
           " A rule forbids one of these grasps: change 'rules', or move the object out of the gripper.")
    return Finding("error", f"{which}-state", which,
                   f"the {which} configuration (holding {held}) is in no state of the constraint graph.{why}")


def check_reachable(graph: ConstraintGraph, init: str) -> list[Finding]:
    reached = reachable_states(graph, init)
    return [Finding("warning", "unreachable", s.name,
                    f"state '{s.name}' cannot be reached from the init state '{init}': no sequence of grasps and "
                    f"releases allowed by the rules leads to it.")
            for s in graph.main_states if s.name not in reached]


def check_handles(inv: Inventory, goal_objects: Sequence[str]) -> list[Finding]:
    if not inv.grippers:
        return [Finding("warning", "ungraspable-handle", "grippers",
                        "the problem has no gripper: nothing can be grasped. Declare grippers in 'grippers' or in "
                        "a robot's SRDF.")] if inv.handles else []
    graspable = {h.name for h in inv.handles if any(grasp_allowed(inv.rules, g, h.name) for g in inv.grippers)}
    out = []
    for h in inv.handles:
        if h.name in graspable:
            continue
        deciding = sorted({deciding_rule(inv.rules, g, h.name) for g in inv.grippers})
        rules = ("rule " if len(deciding) == 1 else "rules ") + ", ".join(f"#{i + 1}" for i in deciding)
        stuck = h.object in goal_objects and not any(o.object == h.object and o.name in graspable for o in inv.handles)
        out.append(Finding(
            "error" if stuck else "warning", "ungraspable-handle", h.name,
            f"no gripper may grasp handle '{h.name}': {rules} of 'rules' forbid it to every gripper"
            + (f", and no other handle of '{h.object}' can be grasped although it has a goal pose" if stuck else "")
            + ". Allow one gripper with a rule placed before them, or remove the handle."))
    return out


def check_surfaces(inv: Inventory, facing_down: Sequence[str]) -> list[Finding]:
    out = []
    for i, o in enumerate(inv.objects):
        if not inv.placeable(i) and o not in inv.fixed:  # a fixed part lies on its fixture
            reason = "has no contact surface" if not inv.object_surfaces[i] else "has nothing to lie on"
            out.append(Finding("info", "unplaceable-object", o,
                               f"object '{o}' {reason}: it can only be held, so the graph has no state where it "
                               f"is free (give it a contact surface to put it down)."))
    if not any(inv.object_surfaces):
        out += [Finding("warning", "unused-surface", s,
                        f"nothing can be placed on '{s}': no object has a contact surface. Give the objects "
                        f"'contact_surfaces', or remove this one.") for s in inv.supports]
    out += [Finding("warning", "unused-surface", s,
                    f"nothing can rest on '{s}': its normal points down or sideways in the world (a support's "
                    f"polygon is counter-clockwise seen from above). Reverse the order of its vertices if it "
                    f"should hold objects.") for s in facing_down]
    if not inv.supports:
        out += [Finding("warning", "unused-surface", s,
                        f"object surface '{s}' has nothing to be placed on: the environment has no contact "
                        f"surface.") for surfaces in inv.object_surfaces for s in surfaces]
    return out


def check_support_cycles(inv: Inventory) -> list[Finding]:
    """A warning per pair of objects that may lie on each other (their placements read
    each other's pose), naming the rule that breaks it."""
    on = {o: {s.split("/", 1)[0] for s in inv.object_supports(i)} & set(inv.objects) if inv.object_surfaces[i] else set()
          for i, o in enumerate(inv.objects)}
    out = []
    for i, a in enumerate(inv.objects):
        for b in inv.objects[i + 1:]:
            if b in on[a] and a in on[b]:
                out.append(Finding("warning", "support-cycle", f"{a}, {b}",
                                   f"'{a}' may lie on '{b}' and '{b}' on '{a}': their placements depend on each other and are "
                                   f"solved by Newton, slower than by substitution. If '{a}' never goes on '{b}', add the rule "
                                   f"{{object: '{re.escape(a)}', support: '{re.escape(b)}/.*', allow: false}} to 'rules', or "
                                   f"set 'support: false' on the surfaces nothing rests on."))
    return out


def supports_facing_down(scene: Scene) -> tuple[str, ...]:
    """Environment surfaces whose normal, in the world, points less than 60 degrees from up."""
    out = []
    for s in scene.surfaces.values():
        if not s.on_object:
            R = scene.model.frames[s.frame_id].placement.rotation  # environment frames hang on the world
            if (R @ s.normal)[2] < MIN_SUPPORT_NORMAL_Z:
                out.append(s.name)
    return tuple(out)


def check_graph(graph: ConstraintGraph, scene: Scene) -> tuple[Finding, ...]:
    """Every finding about ``graph`` compiled from ``scene``: errors first, then warnings, then infos."""
    inv = inventory(scene)
    findings: list[Finding] = [check_size(graph)]
    init = check_configuration(graph, grasps_at(scene, scene.q_init), "init", inv)
    goal = check_configuration(graph, grasps_at(scene, scene.q_goal), "goal", inv)
    findings += [f for f in (init, goal) if f is not None]
    if init is None:
        start = graph.state_with_grasps(grasps_at(scene, scene.q_init))
        assert start is not None
        findings += check_reachable(graph, start.name)
    findings += check_handles(inv, scene.goal_objects)
    findings += check_surfaces(inv, supports_facing_down(scene))
    findings += check_support_cycles(inv)
    rank = {"error": 0, "warning": 1, "info": 2}
    return tuple(sorted(findings, key=lambda f: rank[f.level]))
