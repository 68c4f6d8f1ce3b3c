"""What each segment of a plan does, read from the constraint graph: its kind, the
frames its transition task relates, and the gripper action at its ends.

A waypoint transition of the graph (grasp ``g > h`` or release ``g < h``) is crossed
as sub-transitions, one segment each:

=====================  ================  ==========================================
sub-transition         kind              transition task (frame b in frame a)
=====================  ================  ==========================================
main -> pregrasp       approach          handle in gripper (gripper in gripper when
                                         another gripper holds the object)
pregrasp -> intersec   grasp             same; the gripper closes at the end
intersec -> preplace   lift              object surface in environment surface
preplace -> main       transfer          none (posture only)
main -> preplace       transfer          object surface in environment surface
preplace -> intersec   put               object surface in environment surface
intersec -> pregrasp   release           handle in gripper; the gripper opens first
pregrasp -> main       transit           none
loop                   transit/transfer  none
=====================  ================  ==========================================

A handover has no intersec (the object is in the air): the second gripper's
pregrasp -> grasp segment is a ``handover`` (gripper in gripper), and the first
gripper's release goes straight from the double grasp to its pregrasp.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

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

    ``gripper``/``handle``: the grasp the transition changes; ``other_gripper``: the
    gripper that holds the same object meanwhile (handover); ``surface``/``support``:
    the object's and the environment's contact surfaces of a lift, transfer or put;
    ``action``: what the gripper does (``grasp`` at the end, ``release`` at the start).
    ``held``: the (gripper, handle) pairs holding during the segment (after a release
    at its start, before a grasp at its end)."""

    index: int
    transition: str
    kind: Kind
    held: tuple[tuple[str, str], ...]
    gripper: str | None = None
    handle: str | None = None
    obj: str | None = None
    other_gripper: str | None = None
    surface: str | None = None
    support: str | None = None
    action: Action | None = None


def _waypoint(graph: ConstraintGraph, state: str) -> str | None:
    return graph.state(state).waypoint


def _holder(held, obj: str, handles, but: str | None) -> str | None:
    """A gripper other than ``but`` holding ``obj``."""
    return next((g for g, h in held if handles[h].object == obj and g != but), None)


def classify(graph: ConstraintGraph, scene, plan) -> tuple[SegmentRole, ...]:
    """The role of every segment of ``plan``; :class:`PlanMismatch` when the plan names
    what the graph lacks (the plan was made for another problem)."""
    roles = []
    for k, seg in enumerate(plan.segments):
        try:
            t = graph.transition(seg.transition)
            source, target = graph.state(seg.from_state), graph.state(seg.to_state)
        except UnknownName as e:
            raise PlanMismatch(f"segment {k} of the plan: {e} The plan was made for another problem; "
                               "re-plan with 'manip plan' on this one.") from None
        roles.append(_role(k, seg, t, source, target, graph, scene))
    return tuple(roles)


def _role(k, seg, t, source, target, graph, scene) -> SegmentRole:
    held_before = tuple(source.grasps)
    if t.grasp is None:
        kind = "transfer" if held_before else "transit"
        return SegmentRole(k, t.name, kind, held_before)
    g, h = t.grasp
    obj = scene.handles[h].object
    other = _holder(held_before, obj, scene.handles, g)
    ws, wt = source.waypoint, target.waypoint
    held_after = tuple(target.grasps)
    common = dict(gripper=g, handle=h, obj=obj, other_gripper=other)
    if t.direction == "grasp":
        if wt == "pregrasp":
            return SegmentRole(k, t.name, "approach", held_before, **common)
        if ws == "pregrasp":  # to intersec, or to the double grasp of a handover
            kind = "handover" if other is not None else "grasp"
            return SegmentRole(k, t.name, kind, held_before, action="grasp", **common)
        if wt == "preplace":
            surface, support = _contact_pair(scene, seg, obj)
            return SegmentRole(k, t.name, "lift", held_before, surface=surface, support=support, **common)
        return SegmentRole(k, t.name, "transfer" if held_after else "transit", held_after, **common)
    # release
    if wt == "preplace":
        surface, support = _contact_pair(scene, seg, obj)
        return SegmentRole(k, t.name, "transfer", held_before, surface=surface, support=support, **common)
    if ws == "preplace":
        surface, support = _contact_pair(scene, seg, obj)
        return SegmentRole(k, t.name, "put", held_before, surface=surface, support=support, **common)
    if wt == "pregrasp":
        holder = _holder(held_after, obj, scene.handles, g)
        return SegmentRole(k, t.name, "release", held_after, action="release", gripper=g, handle=h, obj=obj,
                           other_gripper=holder)
    return SegmentRole(k, t.name, "transfer" if held_after else "transit", held_after, **common)


def _contact_pair(scene, seg, obj: str) -> tuple[str, str]:
    """The object surface and environment surface the plan places ``obj`` with: the pair
    closest to contact at either end of the segment (the end where the object lies).
    Score: the height of the object surface's centre over the environment polygon's
    plane, plus its distance outside the polygon."""
    model = scene.model
    data = model.createData()
    best, best_score = None, np.inf
    for q in (seg.waypoints[0], seg.waypoints[-1]):
        pin.framesForwardKinematics(model, data, q)
        for s in scene.surfaces.values():
            if not (s.on_object and s.owner == obj):
                continue
            p_world = data.oMf[s.frame_id].act(s.centre)
            for e in scene.surfaces.values():
                if e.on_object:
                    continue
                score = _off_polygon(e, data.oMf[e.frame_id].actInv(p_world))
                if score < best_score:
                    best, best_score = (s.name, e.name), score
    if best is None:
        raise PlanMismatch(f"object '{obj}' has no contact surface and the environment none to put it on; "
                           "the plan places it, so it was made for another problem.")
    return best


def _off_polygon(surface, p: np.ndarray) -> float:
    """|height| of ``p`` (in the surface frame) over the polygon's plane plus how far its
    projection lies outside the (convex, counter-clockwise) polygon."""
    n, v = surface.normal, surface.vertices
    height = float(n @ (p - v[0]))
    outside = 0.0
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        edge = b - a
        inward = np.cross(n, edge)
        inward /= np.linalg.norm(inward)
        outside = max(outside, -float(inward @ (p - a)))
    return abs(height) + outside
