"""One task stack per segment of the plan: hard limits > system tasks (a standing robot's
feet, then its CoM in the support polygon; a mobile base's planned pose) > transition
task > posture, as the method prescribes."""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import replace
from typing import Literal

import numpy as np

from manipulation.control.gains import AdaptiveGain, ConstantGain, Gain
from manipulation.control.stack import Level, TaskStack
from manipulation.control.state import robot_velocity_count
from manipulation.control.tasks import JointLimits, PostureTask, RelativePoseTask, TaskFrame, planar_base_tasks, system_tasks
from manipulation.control.tasks.balance import balance_levels
from manipulation.control.tasks.gaze import GazeTask, gaze_columns
from manipulation.control.trajectory import JointTrajectory, PlannedRelativePose
from manipulation.errors import ProblemError
from manipulation.spec.models import ControllerSettings

TransitionKind = Literal["transit", "grasp", "transfer", "release", "put", "lift", "handover"]
KINDS: tuple[str, ...] = ("transit", "grasp", "transfer", "release", "put", "lift", "handover")
ALIASES = {"approach": "grasp"}

# an adaptive gain is this many times its configured value at zero error, the configured
# value for large errors, and halves its excess over an error of about 0.14 (m or rad)
ADAPTIVE_RATIO = 3.0
ADAPTIVE_SLOPE = 10.0


def gain_from_settings(value: float, adaptive: bool) -> Gain:
    if not adaptive:
        return ConstantGain(value)
    return AdaptiveGain(ADAPTIVE_RATIO * value, value, ADAPTIVE_SLOPE * value)


def posture_gain(scene, settings: ControllerSettings) -> float:
    """The posture level's gain: a standing robot's is ``standing_posture_gain``. At
    the default 8 /s, a Talos whose hand was freed at a release 0.15 rad from its planned
    posture (the cube grasped 3 cm and 0.2 rad off the plan) sent its base at 18 cm/s
    within 40 ms, 90 N on its feet that slid 2.6 mm; at 2 /s, 0.3 mm. Over 20 draws of
    the cube (3 cm, 15 deg) on one plan, 19 succeeded at 2 /s (a foot slipped 5 mm once
    as the turned cube was carried) and 20 at 1 /s."""
    return settings.standing_posture_gain if getattr(scene, "balance", None) else settings.posture_gain


def trajectory_of(scene, trajectory, start_time: float = 0.0) -> JointTrajectory:
    """A :class:`JointTrajectory` from one, or from ``(times (K,), configs (K, nq))``,
    its times shifted by ``start_time``."""
    if isinstance(trajectory, JointTrajectory):
        if start_time == 0.0:
            return trajectory
        return JointTrajectory.from_waypoints(scene.model, trajectory.times + start_time, trajectory.configs, trajectory.velocities)
    times, configs = trajectory
    return JointTrajectory.from_waypoints(scene.model, np.asarray(times, dtype=float) + start_time, configs)


def _named(table: dict, name: str | None, what: str, kind: str):
    if name is None:
        raise ProblemError(f"a '{kind}' segment needs a {what}; the plan gives none. Re-run 'manip plan' on this problem.")
    if name not in table:
        close = difflib.get_close_matches(name, list(table), n=1)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        raise ProblemError(f"the plan names {what} '{name}', which the problem does not declare ({', '.join(table) or 'none'}).{hint} "
                           "The plan was made for another problem: re-run 'manip plan' on this one.")
    return table[name]


def _handle_frame(scene, handle: str | None, holder: str | None, kind: str) -> TaskFrame:
    h = _named(scene.handles, handle, "handle", kind)
    if holder is None:
        return TaskFrame(h.name, h.frame_id)
    other = _named(scene.grippers, holder, "gripper holding the object", kind)
    return TaskFrame(h.name, h.frame_id, other.frame_id, other.name)


# turns the planned relative-pose reference of a transition task between two frames into
# the one the controller follows (e.g. started from the error measured at the start)
ReferenceAdapter = Callable[[PlannedRelativePose, TaskFrame, TaskFrame], object]


def transition_task(scene, kind: str, trajectory: JointTrajectory, gain: Gain, settings: ControllerSettings, *,
                    gripper: str | None = None, handle: str | None = None, holder: str | None = None,
                    carrier: str | None = None, surface: str | None = None, support: str | None = None,
                    adapt_reference: ReferenceAdapter | None = None, name: str | None = None,
                    to_goal: bool = False) -> RelativePoseTask | None:
    """The transition task of a segment, or ``None`` for transit, and for transfer unless
    it ends on a placement (``surface`` on ``support``) or carries the object held by
    ``gripper`` at ``handle`` to where the plan ends with it held (``to_goal``: the
    object's pose in the world). Its reference is the relative pose along the planned
    trajectory, so it agrees with the posture task wherever the world is as planned, and
    wins where it is not; ``adapt_reference`` may change it."""
    if kind == "transit" or (kind == "transfer" and surface is None and not to_goal):
        return None
    g = _named(scene.grippers, gripper, "gripper", kind)
    # a magnet moves with the robot gripper holding its object (``carrier``)
    c = _named(scene.grippers, carrier, "gripper carrying the gripper", kind) if carrier is not None else None
    frame_a, mask = TaskFrame(g.name, g.frame_id, c.frame_id, c.name) if c else TaskFrame(g.name, g.frame_id), (True,) * 6
    if kind in ("grasp", "release"):
        frame_b, mask = _handle_frame(scene, handle, holder, kind), scene.handles[handle].mask
    elif kind == "handover":
        if handle is None:  # the two grippers themselves
            other = _named(scene.grippers, holder, "gripper holding the object", kind)
            frame_b = TaskFrame(other.name, other.frame_id)
        else:
            frame_b, mask = _handle_frame(scene, handle, holder, kind), scene.handles[handle].mask
    elif kind == "transfer" and surface is None:  # the held object in the world
        h = _named(scene.handles, handle, "handle", kind)
        o = scene.objects[h.object]
        frame_a, frame_b = TaskFrame("world", 0), TaskFrame(o.name, o.frame_id, (c or g).frame_id, (c or g).name)
    else:  # put, lift, a transfer ending on a placement: the held object's surface on the support
        obj = _named(scene.surfaces, surface, "object contact surface", kind)
        env = _named(scene.surfaces, support, "environment contact surface", kind)
        holding = c or g
        frame_a, frame_b = TaskFrame(env.name, env.frame_id), TaskFrame(obj.name, obj.frame_id, holding.frame_id, holding.name)
    reference = PlannedRelativePose.along(trajectory, frame_a.frame_id, frame_b.frame_id)
    if adapt_reference is not None:
        reference = adapt_reference(reference, frame_a, frame_b)
    return RelativePoseTask(f"{name or kind}:{frame_a.name}->{frame_b.name}", frame_a, frame_b, reference, gain, mask=mask,
                            position_tolerance=settings.tolerance_position, orientation_tolerance=settings.tolerance_orientation)


def free_rotation_task(task: RelativePoseTask, holder: str | None) -> RelativePoseTask | None:
    """The rows a symmetric handle's mask leaves out, on a handle whose object another
    gripper ``holder`` holds, following the same reference one level below the transition
    task. The plan fixed that rotation; with the object in the air nothing else does: in
    romeo_placard's second handover the left hand closed 0.07 rad about the placard's
    handle axis from the plan, and the placard, carried to its goal by the posture, ended
    4.4 deg off. On an object that lies the rows stay free, so that a hand turned less than
    the object takes it as it comes. Never counted for completion."""
    if holder is None or all(task.mask):
        return None
    return replace(task, name=f"{task.name}:free", mask=tuple(not m for m in task.mask),
                   position_tolerance=math.inf, orientation_tolerance=math.inf)


def system_levels(scene, nv: int, trajectory: JointTrajectory, settings: ControllerSettings,
                  stance: np.ndarray | None = None) -> tuple[Level, ...]:
    """The levels above the transition task: a standing robot's feet (each held where it
    stands at ``stance``, the configuration the segment starts from; the plan's init
    without, equality) then its CoM in the support polygon (inequality); for other
    free-flyers the CoM task of :func:`system_tasks`. A mobile base's planned pose is
    :func:`base_levels`, under the transition task."""
    levels = []
    if getattr(scene, "balance", None):
        feet, coms = balance_levels(scene, scene.model.createData(), scene.q_init if stance is None else stance)
        levels += [Level("feet", feet), Level("com", coms)]
    else:
        system = system_tasks(scene.model, nv)
        if system:
            levels.append(Level("system", system))
    return tuple(levels)


def base_levels(scene, nv: int, trajectory: JointTrajectory, settings: ControllerSettings,
                under_transition: bool = False) -> tuple[Level, ...]:
    """A mobile base's planned SE(2) pose, one level under the transition task: where the
    world is as planned the two agree; where an object is found off its plan, the
    transition task takes the base along within its velocity limits rather than leaving
    the offset to the arm alone (pr2_boxes: 5 joints an arm; above the transition, the base
    held its planned pose and a box 3 cm off was not reached). Under a transition task the
    base, like the posture, gives way and does not decide completion."""
    base = planar_base_tasks(scene.model, nv, trajectory, gain_from_settings(settings.posture_gain, False))
    if under_transition:
        base = tuple(replace(t, tolerance=None) for t in base)
    return (Level("base", base),) if base else ()


def gaze_levels(scene, nv: int, obj: str | None, busy: tuple[int, ...], gain: Gain) -> tuple[Level, ...]:
    """A camera on actuated joints that carry none of the frames ``busy`` (those the
    transition task relates or holds the object by) keeps ``obj`` in view: its marker
    (the first one it has; the object's frame without). A head camera then follows the
    object the arm approaches, carries or puts rather than look where the plan had it.
    Under the transition task, over the posture; its columns are the head's only, so it
    takes nothing from the levels above and wins over the posture's planned head."""
    if obj is None or obj not in scene.objects:
        return ()
    marker = next((m for m in scene.markers.values() if m.owner == obj), None)
    target = (marker.name, marker.frame_id) if marker is not None else (obj, scene.objects[obj].frame_id)
    tasks = []
    for cam in scene.cameras.values():
        if cam.parent is None:
            continue
        columns = gaze_columns(scene.model, cam.frame_id, busy, nv)
        if columns:
            tasks.append(GazeTask(f"gaze:{cam.name}->{target[0]}", cam.frame_id, target[1], columns, gain,
                                  camera_name=cam.name, target_name=target[0]))
    return (Level("gaze", tuple(tasks)),) if tasks else ()


def _busy_frames(scene, gripper: str | None, holder: str | None, carrier: str | None) -> tuple[int, ...]:
    """The robot frames a segment's transition task moves or holds its object by."""
    return tuple(scene.grippers[g].frame_id for g in (gripper, holder, carrier) if g is not None and g in scene.grippers)


def stack_for_segment(scene, kind: str, trajectory, *, gripper: str | None = None, handle: str | None = None,
                      holder: str | None = None, carrier: str | None = None, surface: str | None = None, support: str | None = None,
                      settings: ControllerSettings | None = None, start_time: float = 0.0, name: str | None = None,
                      adapt_reference: ReferenceAdapter | None = None, stance: np.ndarray | None = None,
                      to_goal: bool = False) -> TaskStack:
    """The task stack of one segment of the plan.

    ``kind``: transit, grasp (or approach), transfer, release, put, lift, handover.
    ``trajectory``: the planned segment, a :class:`JointTrajectory` or
    ``(times (K,), configs (K, nq))`` of the composite configuration, times shifted by
    ``start_time``. Frames by name: ``gripper`` and ``handle`` (grasp, release, handover),
    ``holder`` the gripper that holds the handle's object (handover, or a release after
    one; None when the object lies); for put and lift ``gripper`` holds the object whose
    ``surface`` meets the environment's ``support``. Gains, tolerances and the control
    rate come from ``settings`` (default: the problem's ``controller`` section).
    ``adapt_reference`` changes the transition task's planned reference (see
    :func:`transition_task`). ``stance``: the composite configuration the segment starts
    from, where a standing robot's feet are held (:func:`system_levels`); ``to_goal``: a
    transfer servos the held object's world pose (:func:`transition_task`). The stack and
    its task keep the kind as given (an ``approach`` stays named so).
    """
    given = kind
    kind = ALIASES.get(kind, kind)
    if kind not in KINDS:
        raise ValueError(f"unknown segment kind '{kind}' (known: {', '.join(KINDS)})")
    settings = settings if settings is not None else scene.problem.controller
    traj = trajectory_of(scene, trajectory, start_time)
    nv = robot_velocity_count(scene)
    limits = JointLimits.from_model(scene.model, nv, 1.0 / settings.rate)
    levels = list(system_levels(scene, nv, traj, settings, stance))
    task = transition_task(scene, kind, traj, gain_from_settings(settings.transition_gain, settings.adaptive_gain), settings,
                           gripper=gripper, handle=handle, holder=holder, carrier=carrier, surface=surface, support=support,
                           adapt_reference=adapt_reference, name=given, to_goal=to_goal)
    if task is not None:
        levels.append(Level("transition", (task,)))
        free = free_rotation_task(task, holder)
        if free is not None:
            levels.append(Level("transition_free", (free,)))
    obj = scene.handles[handle].object if handle in scene.handles else None
    gaze = gaze_levels(scene, nv, obj, _busy_frames(scene, gripper, holder, carrier), gain_from_settings(settings.posture_gain, False))
    levels += gaze
    levels += base_levels(scene, nv, traj, settings, under_transition=task is not None)
    # with a transition task the posture gives way wherever the world differs from the
    # plan, so only the transition task decides completion
    # so does the posture of the joints the gaze turns away from the plan
    looked = tuple(sorted({k for lv in gaze for t in lv.tasks for k in t.columns}))
    posture = PostureTask("posture", traj, gain_from_settings(posture_gain(scene, settings), False),
                          tolerance=None if task is not None else 10 * settings.tolerance_orientation, exclude=looked)
    levels.append(Level("posture", (posture,)))
    return TaskStack(name or given, given, limits, tuple(levels), traj.start, traj.end, traj)
