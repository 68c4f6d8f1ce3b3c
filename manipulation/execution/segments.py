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
from manipulation.execution.report import pose_error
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
    ``carrier``: the robot gripper that moves ``gripper`` when an object carries it;
    ``to_goal``: a transfer that carries ``obj``, held by ``gripper`` alone, to where the
    plan leaves it held (``carried_to_goal``)."""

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
    to_goal: bool = False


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
    for k, role in enumerate(roles):
        carried = carried_to_goal(graph, scene, plan, k) if role.kind == "transfer" and role.surface is None else None
        if carried is not None:
            roles[k] = replace(role, gripper=carried[0], handle=carried[1], obj=scene.handles[carried[1]].object, to_goal=True)
    return tuple(roles)


END_MATCH = 1e-6  # m, rad: an object this close to its pose at the plan's end is there


def carried_to_goal(graph: ConstraintGraph, scene, plan, k: int) -> tuple[str, str] | None:
    """``(gripper, handle)`` when segment ``k`` (a transfer) carries an object with a goal,
    held by one robot gripper, to the pose the plan ends with it in: nothing places such
    an object but the hand (no support, no put), so its transfer servos the object's world
    pose along the plan rather than leave it to the arm's posture, whose errors (a grasp
    closed at the tolerance in the air, a wrist sagging at its torque limit) the object
    would keep (romeo_placard)."""
    seg = plan.segments[k]
    grasps = graph.state(graph.transition(seg.transition).containing).grasps
    end, last = np.asarray(seg.waypoints[-1]), np.asarray(plan.segments[-1].waypoints[-1])
    for obj in scene.goal_objects:
        holders = [(g, h) for g, h in grasps if scene.handles[h].object == obj]
        if len(holders) != 1 or scene.grippers[holders[0][0]].on_object:
            continue
        dp, da = pose_error(scene.object_pose(end, obj), scene.object_pose(last, obj))
        if dp < END_MATCH and da < END_MATCH:
            return holders[0]
    return None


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
