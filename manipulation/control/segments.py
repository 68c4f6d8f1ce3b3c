"""From a segment of the plan to its task stack: which kind of motion a transition of the
constraint graph is, and which frames its transition task relates.

A grasp is crossed through its waypoint states (``docs/graph.md``):
``S -> pregrasp -> intersec -> preplace -> S'`` and back. Reading the two ends of a
sub-transition:

=====================  ===========  =====================  ===========
forward (grasp)        kind         backward (release)     kind
=====================  ===========  =====================  ===========
S -> pregrasp          grasp        S' -> preplace         transfer
pregrasp -> intersec   grasp        preplace -> intersec   put
intersec -> preplace   lift         intersec -> pregrasp   release
preplace -> S'         transfer     pregrasp -> S          release
=====================  ===========  =====================  ===========

When another gripper already holds the object (a handover: S -> pregrasp -> S'), the
approach is ``handover``, with the handle held by that gripper. Loops are ``transit``
(nothing held) or ``transfer``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.control.stack import TaskStack
from manipulation.control.synthesis import stack_for_segment
from manipulation.graph import ConstraintGraph, Placement, Transition
from manipulation.spec.models import ControllerSettings

FORWARD = {(None, "pregrasp"): "grasp", ("pregrasp", "intersec"): "grasp", ("intersec", "preplace"): "lift",
           ("preplace", None): "transfer", ("pregrasp", None): "grasp"}
BACKWARD = {(None, "preplace"): "transfer", ("preplace", "intersec"): "put", ("intersec", "pregrasp"): "release",
            ("pregrasp", None): "release", (None, "pregrasp"): "release"}


@dataclass(frozen=True)
class SegmentFrames:
    """What :func:`stack_for_segment` needs besides the trajectory."""

    kind: str
    gripper: str | None = None
    handle: str | None = None
    holder: str | None = None  # the robot gripper holding the handle's object, itself or through a magnet
    surface: str | None = None  # put, lift: the object's contact surface ...
    support: str | None = None  # ... and the environment's
    carrier: str | None = None  # the robot gripper holding the object that carries ``gripper`` (a magnet's)


def segment_frames(scene, graph: ConstraintGraph, transition: str, waypoints: np.ndarray) -> SegmentFrames:
    """Kind and frames of a plan segment along ``transition`` (its waypoints pick the
    contact surfaces of a put or lift)."""
    t = graph.transition(transition)
    if t.grasp is None:
        return SegmentFrames("transfer" if graph.state(t.containing).grasps else "transit")
    gripper, handle = t.grasp
    ends = (graph.state(t.source).waypoint, graph.state(t.target).waypoint)
    holder = _holder(scene, graph, t)
    grasps = graph.state(t.containing).grasps
    carrier = robot_carrier(scene, grasps, scene.grippers[gripper].robot, gripper) if scene.grippers[gripper].on_object else None
    if not t.is_sub_transition:  # a whole waypoint transition given as one segment
        kind = t.direction
    else:
        kind = (FORWARD if t.direction == "grasp" else BACKWARD).get(ends, "transfer")
    if kind == "grasp" and holder is not None:
        kind = "handover"
    if kind in ("put", "lift"):
        # put ends on the support, lift starts on it
        surface, support = _contact(scene, graph, t, waypoints[-1] if kind == "put" else waypoints[0])
        return SegmentFrames(kind, gripper, handle, None, surface, support, carrier=carrier)
    if kind == "transfer":
        return SegmentFrames(kind)
    robot_holder = holder if holder is None or not scene.grippers[holder].on_object \
        else robot_carrier(scene, grasps, scene.handles[handle].object, gripper)
    return SegmentFrames(kind, gripper, handle, robot_holder, carrier=carrier)


def segment_stack(scene, graph: ConstraintGraph, segment, start_time: float = 0.0,
                  settings: ControllerSettings | None = None, name: str | None = None) -> TaskStack:
    """The stack of a plan segment (``transition``, ``waypoints`` (K, nq), ``times`` (K,)
    from the segment's start), run from ``start_time``."""
    frames = segment_frames(scene, graph, segment.transition, np.asarray(segment.waypoints))
    return stack_for_segment(scene, frames.kind, (segment.times, segment.waypoints), gripper=frames.gripper,
                             handle=frames.handle, holder=frames.holder, carrier=frames.carrier,
                             surface=frames.surface, support=frames.support,
                             settings=settings, start_time=start_time, name=name or segment.transition)


def _holder(scene, graph: ConstraintGraph, t: Transition) -> str | None:
    """A gripper other than the transition's that holds the same object in the state the
    transition lies in."""
    gripper, handle = t.grasp
    obj = scene.handles[handle].object
    for g, h in graph.state(t.containing).grasps:
        if g != gripper and scene.handles[h].object == obj:
            return g
    return None


def robot_carrier(scene, grasps, obj: str, exclude: str | None = None) -> str | None:
    """The robot gripper that holds ``obj`` among ``grasps`` (but ``exclude``), directly or
    through grippers carried by objects (a sphere on a magnet of a cylinder in a hand);
    ``None`` when no robot holds it (it lies, or rests on what lies)."""
    seen = set()
    while obj not in seen:
        seen.add(obj)
        holders = [g for g, h in grasps if g != exclude and scene.handles[h].object == obj]
        robot = next((g for g in holders if not scene.grippers[g].on_object), None)
        if robot is not None or not holders:
            return robot
        obj = scene.grippers[holders[0]].robot
    return None


def _contact(scene, graph: ConstraintGraph, t: Transition, q: np.ndarray) -> tuple[str, str]:
    """The (object surface, support) pair that touch at ``q``, among those of the
    placement of the grasped object in the intersec state the transition starts or ends
    at: the smallest distance of the surface's centre to the support's plane, then to its
    centre. (The other objects lying there have placements too, and touch their supports.)"""
    obj = scene.handles[t.grasp[1]].object
    constraints = graph.state(t.source).constraints + graph.state(t.target).constraints
    placement = next((c for c in constraints if isinstance(c, Placement) and c.object == obj), None)
    if placement is None:
        raise ValueError(f"transition '{t.name}' has no placement to put on or lift from")
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)

    def gap(pair: tuple[str, str]) -> tuple[float, float]:
        s, e = scene.surfaces[pair[0]], scene.surfaces[pair[1]]
        centre = data.oMf[s.frame_id].act(s.centre)
        M = data.oMf[e.frame_id]
        local = M.actInv(centre)
        return abs(float((local - e.centre) @ e.normal)), float(np.linalg.norm(local - e.centre))

    return min(((s, e) for s in placement.surfaces for e in placement.supports), key=gap)
