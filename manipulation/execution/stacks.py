"""The task stack of each segment: hard limits > system tasks > transition task >
posture, with the transition task chosen by the segment's role (``segments.py``) and
its reference started from the world as the controller sees it (``references.py``)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.control import JointLimits, JointTrajectory, Level, PlannedRelativePose, PostureTask, RelativePoseTask, TaskFrame, TaskStack
from manipulation.control.state import robot_velocity_count
from manipulation.control.synthesis import gain_from_settings
from manipulation.control.tasks import system_tasks
from manipulation.execution.references import OffsetReference
from manipulation.execution.segments import SegmentRole

# how each kind treats the error found at its start: fade it out over the segment (the
# task corrects it) or keep it (the planned motion is applied from where things are)
FADES = {"approach": True, "grasp": True, "handover": True, "transfer": True, "put": True, "lift": False, "release": False}


def _frames(scene, role: SegmentRole) -> tuple[TaskFrame, TaskFrame] | None:
    """(frame a, frame b) of the segment's transition task, or None (posture only)."""
    if role.kind in ("approach", "grasp", "handover", "release"):
        g = scene.grippers[role.gripper]
        h = scene.handles[role.handle]
        holder = scene.grippers[role.other_gripper] if role.other_gripper else None
        # a handle another gripper holds moves with that gripper: gripper vs gripper,
        # through the grasp the other gripper actually has
        b = TaskFrame(h.name, h.frame_id) if holder is None else TaskFrame(h.name, h.frame_id, holder.frame_id, holder.name)
        return TaskFrame(g.name, g.frame_id), b
    if role.surface is not None:
        g = scene.grippers[role.gripper]
        obj, env = scene.surfaces[role.surface], scene.surfaces[role.support]
        return TaskFrame(env.name, env.frame_id), TaskFrame(obj.name, obj.frame_id, g.frame_id, g.name)
    return None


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
    settings = settings if settings is not None else scene.problem.controller
    nv = robot_velocity_count(scene)
    limits = JointLimits.from_model(scene.model, nv, 1.0 / settings.rate)
    levels = []
    system = system_tasks(scene.model, nv)
    if system:
        levels.append(Level("system", system))
    frames = _frames(scene, role)
    task = None
    if frames is not None:
        a, b = frames
        reference = PlannedRelativePose.along(trajectory, a.frame_id, b.frame_id)
        if q is not None:
            offset = start_offset(scene, reference, a, b, q, trajectory.start)
            fade = (trajectory.start, trajectory.end) if FADES[role.kind] else None
            reference = OffsetReference(reference, offset, fade)
        mask = scene.handles[role.handle].mask if role.surface is None else (True,) * 6
        gain = gain_from_settings(settings.transition_gain, settings.adaptive_gain)
        task = RelativePoseTask(f"{role.kind}:{a.name}->{b.name}", a, b, reference, gain, mask=mask,
                                position_tolerance=settings.tolerance_position,
                                orientation_tolerance=settings.tolerance_orientation)
        levels.append(Level("transition", (task,)))
    posture = PostureTask("posture", trajectory, gain_from_settings(settings.posture_gain, False),
                          tolerance=None if task is not None else 10 * settings.tolerance_orientation)
    levels.append(Level("posture", (posture,)))
    return TaskStack(f"{role.index}:{role.transition}", role.kind, limits, tuple(levels), trajectory.start,
                     trajectory.end, trajectory)


def planned_stacks(scene, plan, roles: tuple[SegmentRole, ...]) -> list[TaskStack]:
    """Every segment's stack on the plan's own timeline (segments back to back, the world
    as planned): what ``manip execute --dump-stacks`` writes."""
    stacks, t0 = [], 0.0
    for role, seg in zip(roles, plan.segments):
        times = np.asarray(seg.times, dtype=float) + t0
        stacks.append(segment_stack(scene, role, JointTrajectory.from_waypoints(scene.model, times, seg.waypoints)))
        t0 = float(times[-1])
    return stacks
