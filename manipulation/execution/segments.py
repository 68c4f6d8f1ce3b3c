"""What each segment of a plan does for the executor: the kind and frames of its
transition task (``manipulation.control.segments``), refined with what the executor
needs besides: when the gripper acts, which object the task must see, and a place task
for the transfer that ends above the object's place.

=====================  ==========  =========================================
sub-transition         kind        executor
=====================  ==========  =========================================
main -> pregrasp       approach    handle in gripper (held by another gripper
                                   in a handover)
pregrasp -> intersec   grasp       the gripper closes at the end
pregrasp -> main       handover    (the object in the air) closes at the end
intersec -> preplace   lift        object surface in environment surface
main -> preplace       transfer    object surface in environment surface, as
                                   the put that follows
preplace -> intersec   put         object surface in environment surface
intersec -> pregrasp   release     the gripper opens first (also main ->
                                   pregrasp: a handover's first gripper)
=====================  ==========  =========================================
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from manipulation.control.segments import segment_frames
from manipulation.errors import ManipError
from manipulation.graph import ConstraintGraph, UnknownName

Kind = Literal["transit", "approach", "grasp", "lift", "transfer", "put", "release", "handover"]
Action = Literal["grasp", "release"]


class PlanMismatch(ManipError):
    """The plan names states or transitions the problem's graph does not have."""

    exit_code = 2


@dataclass(frozen=True)
class SegmentRole:
    """What segment ``index`` (transition ``transition``) does.

    ``gripper``/``handle``/``obj``: the grasp the transition changes; ``other_gripper``:
    the gripper that holds the same object meanwhile (handover); ``surface``/``support``:
    the object's and the environment's contact surfaces of a lift, transfer or put;
    ``action``: what the gripper does (``grasp`` at the end, ``release`` at the start);
    ``carrier``: the robot gripper that moves ``gripper`` when an object carries it."""

    index: int
    transition: str
    kind: Kind
    gripper: str | None = None
    handle: str | None = None
    obj: str | None = None
    other_gripper: str | None = None
    surface: str | None = None
    support: str | None = None
    action: Action | None = None
    carrier: str | None = None


def classify(graph: ConstraintGraph, scene, plan) -> tuple[SegmentRole, ...]:
    """The role of every segment of ``plan``; :class:`PlanMismatch` when the plan names
    what the graph lacks (the plan was made for another problem)."""
    roles = []
    for k, seg in enumerate(plan.segments):
        try:
            t = graph.transition(seg.transition)
            ends = (graph.state(seg.from_state).waypoint, graph.state(seg.to_state).waypoint)
        except UnknownName as e:
            raise PlanMismatch(f"segment {k} of the plan: {e} The plan was made for another problem; "
                               "re-plan with 'manip plan' on this one.") from None
        roles.append(_role(k, t, ends, segment_frames(scene, graph, seg.transition, np.asarray(seg.waypoints)), scene))
    for k, role in enumerate(roles[:-1]):
        after = roles[k + 1]
        if role.kind == "transfer" and role.action is None and after.kind == "put" and after.obj == role.obj:
            # bring the object above its place through the place task, whatever the grasp
            roles[k] = replace(role, surface=after.surface, support=after.support)
    return tuple(roles)


def _role(k: int, t, ends: tuple[str | None, str | None], f, scene) -> SegmentRole:
    source, target = ends
    kind, action = f.kind, None
    if kind in ("grasp", "handover"):
        if target == "pregrasp":
            kind = "approach"
        elif source == "pregrasp":
            action = "grasp"
    elif kind == "release" and source != "pregrasp":
        action = "release"
    gripper, handle = t.grasp if t.grasp is not None else (f.gripper, f.handle)
    obj = scene.handles[handle].object if handle is not None else None
    return SegmentRole(k, t.name, kind, gripper, handle, obj, f.holder, f.surface, f.support, action, f.carrier)
