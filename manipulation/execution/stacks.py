"""The task stack of each segment: hard limits > system tasks > transition task >
posture, with the transition task chosen by the segment's role (``segments.py``) and
its reference started from the world as the controller sees it (``references.py``)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.control import JointTrajectory, TaskFrame, TaskStack, stack_for_segment
from manipulation.execution.references import OffsetReference
from manipulation.execution.segments import SegmentRole

# how each kind treats the error found at its start: fade it out over the segment (the
# task corrects it) or keep it (the planned motion is applied from where things are)
FADES = {"approach": True, "grasp": True, "handover": True, "transfer": True, "put": True, "lift": False, "release": False}


def start_offset(scene, reference, a: TaskFrame, b: TaskFrame, q: np.ndarray, t: float, data=None) -> np.ndarray:
    """:math:`\\log_6(T^*(t)^{-1}\\,{}^oM_a^{-1}{}^oM_b)` at the composite configuration ``q``."""
    data = data if data is not None else scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    M = data.oMf[a.frame_id].actInv(data.oMf[b.frame_id])
    target, _ = reference(t)
    return pin.log6(target.actInv(M)).vector


def segment_stack(scene, role: SegmentRole, trajectory: JointTrajectory, q: np.ndarray | None = None,
                  settings=None) -> TaskStack:
    """The stack of one segment running along ``trajectory`` (absolute times). With the
    composite configuration ``q`` the controller sees at the start, the transition
    task's reference takes in the error found there; without, it is the plan's."""
    adapt = None
    if q is not None:
        fade = (trajectory.start, trajectory.end) if FADES.get(role.kind, False) else None

        def adapt(reference, a: TaskFrame, b: TaskFrame) -> OffsetReference:
            return OffsetReference(reference, start_offset(scene, reference, a, b, q, trajectory.start), fade)

    return stack_for_segment(scene, role.kind, trajectory, gripper=role.gripper, handle=role.handle,
                             holder=role.other_gripper, carrier=role.carrier, surface=role.surface, support=role.support,
                             settings=settings, name=f"{role.index}:{role.transition}", adapt_reference=adapt, stance=q,
                             to_goal=role.to_goal)


def planned_stacks(scene, plan, roles: tuple[SegmentRole, ...]) -> list[TaskStack]:
    """Every segment's stack on the plan's own timeline (segments back to back, the world
    as planned): what ``manip execute --dump-stacks`` writes."""
    stacks, t0 = [], 0.0
    for role, seg in zip(roles, plan.segments):
        times = np.asarray(seg.times, dtype=float) + t0
        stacks.append(segment_stack(scene, role, JointTrajectory.from_waypoints(scene.model, times, seg.waypoints)))
        t0 = float(times[-1])
    return stacks
