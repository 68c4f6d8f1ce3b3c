"""Running a plan in MuJoCo: one task stack per segment, the controller closed on the
simulated joints, the grippers acting at the ends of their segments.

Each control period :math:`\\Delta t = 1/\\text{rate}`:

1. read the simulated joints :math:`q_r` (never the planned ones);
2. place each object where the executor believes it is: held, at
   :math:`{}^oM_g(q_r)\\,{}^gM_o` with the grasp measured when it closed; else where it
   was last seen or left (the plan's pose at first), blended with the filtered marker
   pose when a camera sees it (vision on);
3. solve the stack for :math:`\\dot q_r`, integrate the joint reference
   :math:`q^* \\leftarrow q^* \\oplus \\dot q_r\\Delta t` and send :math:`(q^*, \\dot q_r)` to
   the servos; step MuJoCo.

A segment is complete when its tasks are within tolerance and its planned time has
elapsed; it fails when that takes more than ``max_extra_time`` past the planned end.
A weld gripper welds when its grasp segment completes (the relative pose taken as it
is, and refused if the handle is not at the gripper: a grasp missed); a finger gripper
closes then, and opens at the start of its release segment, each followed by
``execution.settle_time`` for the fingers to move. A gripper already on a handle at the
plan's first configuration (a plan that starts in a grasp state) holds it from the
start. Ground truth is used only to judge (an object dropped, a grasp missed, the final
errors), never to control.

Disturbances (``disturbance.py``) change the simulated world as their time comes. With
recovery on (``recovery.py``), each segment has a monitor (``monitors.py``) fed with the
same measurements as the controller; its alarm (or a hidden marker, or a segment late
past ``max_extra_time``) ends the segment, and the recovery gives the segments to run
next, planned from where the world is.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.control import Controller, JointTrajectory
from manipulation.control.measurement import MeasurementBlender
from manipulation.errors import ExecutionFailed, ManipError
from manipulation.execution.disturbance import Disturbance, DisturbanceSchedule
from manipulation.execution.monitors import Alarm
from manipulation.execution.bases import BaseMonitor
from manipulation.execution.standing import StanceMonitor
from manipulation.execution.perception import Perception
from manipulation.execution.localization import fixed_parts_with_markers, localize, measured_scene
from manipulation.execution.perturbation import Perturbation
from manipulation.execution.recovery import Recovery, RecoveryStop
from manipulation.execution.report import (ExecutionReport, Failure, ObjectResult, SegmentRecord, hole_error, pose_error,
                                          task_error_summary)
from manipulation.execution.segments import SegmentRole, classify
from manipulation.execution.stacks import segment_stack
from manipulation.graph.checks import grasps_at
from manipulation.planning.plan_file import Segment
from manipulation.vision import MarkerLost

WELD_REACH = (0.01, 0.1)  # m, rad: a weld closes only on a handle this close to the gripper
DROP_DISTANCE = (0.02, 0.35)  # m, rad: a held object this far from where it was grasped has slipped out
LIMIT_MARGIN = 0.01  # rad or m past a position limit that counts as hitting it
WINDUP = 0.05  # largest gap kept between the integrated joint reference and the joints
REST_SPEED = 0.005  # rad/s, m/s: a robot whose joints and root move no faster ...
REST_TIME = 0.1  # s ... for this long is at rest
TRACKED_KINDS = ("approach", "grasp")  # segments whose task needs the pose of an object not held


@dataclass(frozen=True)
class ExecutionOptions:
    vision: bool = True
    perturbations: tuple[Perturbation, ...] = ()
    realtime: bool = False
    max_extra_time: float = 2.0  # s past a segment's planned end
    record_every: int = 5  # control steps between two samples of the error traces
    trajectory_every: int = 20  # control steps between two samples of the simulated configuration
    progress: Callable[[float], None] | None = None  # simulated time so far
    on_step: Callable[[object, float], None] | None = None  # (simulator, time): video frames
    on_image: Callable[[str, float, np.ndarray, dict], None] | None = None  # (camera, time, image, observations)
    on_trace: Callable[[float, dict], None] | None = None  # (time, the errors sampled then, by name)
    disturbances: tuple[Disturbance, ...] = ()  # changes of the world during the run (disturbance.py)
    recover: bool | None = None  # monitor, re-localize and replan (recovery.py); None: the problem's execution.recover


@dataclass
class Trace:
    """Task errors over time, sampled every ``record_every`` control steps."""

    t: list[float] = field(default_factory=list)
    segment: list[int] = field(default_factory=list)
    transition_position: list[float] = field(default_factory=list)  # m (nan: no transition task)
    transition_orientation: list[float] = field(default_factory=list)  # rad
    posture: list[float] = field(default_factory=list)  # rad
    boundaries: list[float] = field(default_factory=list)
    q_t: list[float] = field(default_factory=list)  # s, times of the samples of ``q``
    q: list[list[float]] = field(default_factory=list)  # simulated composite configurations (layout order)
    recoveries: list[float] = field(default_factory=list)  # times of the alarms that started a recovery
    resumed: list[float] = field(default_factory=list)  # times the replanned motion started, one per recovery that did
    stance: dict = field(default_factory=dict)  # standing robot -> CoM track and support polygon (``standing.py``)

    def to_dict(self) -> dict:
        """The report's ``trace``: error samples (nan written as null) and the simulated
        trajectory, sampled more sparsely."""
        def finite(values: list[float]) -> list[float | None]:
            return [v if np.isfinite(v) else None for v in values]

        return {"t": self.t, "segment": self.segment, "transition_position": finite(self.transition_position),
                "transition_orientation": finite(self.transition_orientation), "posture": self.posture,
                "boundaries": self.boundaries, "q_t": self.q_t, "q": self.q,
                "recoveries": self.recoveries, "resumed": self.resumed,
                **({"stance": self.stance} if self.stance else {})}


def vision_active(scene, requested: bool) -> bool:
    """Whether an execution with vision ``requested`` sees: the scene needs a camera and a marker."""
    return requested and bool(scene.cameras) and bool(scene.markers)


class _Stop(Exception):
    def __init__(self, failure: Failure) -> None:
        super().__init__(failure.message)
        self.failure = failure


class _Alarmed(Exception):
    """A monitor saw the world leave the plan (recovery on)."""

    def __init__(self, alarm: Alarm) -> None:
        super().__init__(alarm.message)
        self.alarm = alarm


@dataclass
class _Grip:
    handle: str
    obj: str
    offset: pin.SE3  # object in gripper, as the executor believes it
    truth: pin.SE3 | None = None  # object in gripper in the simulator, once the fingers settled
    segment: int = 0  # the segment that closed the gripper
    fingers: np.ndarray | None = None  # finger joint positions once settled on the object (finger grippers)


class Executor:
    """Executes ``plan`` (segments with their ``roles``) on the MuJoCo model of ``scene``."""

    def __init__(self, scene, plan, roles: tuple[SegmentRole, ...], sim, options: ExecutionOptions = ExecutionOptions(),
                 plan_path: str = "") -> None:
        self.scene = scene
        self.plan = plan
        self.roles = roles
        self.sim = sim
        self.options = options
        self.settings = scene.problem.controller
        self.execution = scene.problem.execution
        self.data = scene.model.createData()
        self.controller = Controller.for_scene(scene)
        self.dt = 1.0 / self.settings.rate
        self.substeps = max(1, int(round(self.dt / sim.timestep)))
        self.vision = vision_active(scene, options.vision)
        self.perception = Perception.of(scene, sim) if self.vision else None
        if self.perception is not None:
            self.perception.on_image = options.on_image
        self.blender = MeasurementBlender(0.1)
        self.belief: dict[str, pin.SE3] = {}
        self.grips: dict[str, _Grip] = {}
        self.dropped: set[str] = set()
        self.trace = Trace()
        self.report = ExecutionReport(plan_path, plan.problem, plan.problem_sha256, self.vision, self.controller.solver.name,
                                      [p.to_dict() for p in options.perturbations])
        self._nq_robot = self.controller.nq_robot
        self._nv = self.controller.nv
        self._last_qdot: np.ndarray | None = None
        self._previous: SegmentRole | None = None  # the segment run before the current one
        self._segment = 0  # index of the segment running (disturbances at a segment)
        self.schedule = DisturbanceSchedule(tuple(options.disturbances), sim, scene)
        recover = self.execution.recover if options.recover is None else options.recover
        self.recovery = Recovery(self) if recover else None
        self.localized: set[str] = set()
        self._recovering = False  # the recovery's own moves are running
        self.bases = BaseMonitor.of(scene, sim)
        self.stance = StanceMonitor.of(scene)

    # ------------------------------------------------------------------ setup
    def _start(self) -> None:
        q0 = np.array(self.plan.segments[0].waypoints[0], dtype=float)
        self.sim.reset(q0)
        for obj in self.scene.objects:
            self.belief[obj] = self.scene.object_pose(q0, obj)
        # what the grippers hold at the start (a plan that starts in a grasp state): no
        # segment of the plan closes them
        pin.framesForwardKinematics(self.scene.model, self.data, q0)
        for g, h in sorted(grasps_at(self.scene, q0)):
            self.sim.grasp(g, h)
            obj = self.scene.handles[h].object
            oMg = self.data.oMf[self.scene.grippers[g].frame_id]
            self.grips[g] = _Grip(h, obj, oMg.actInv(self.scene.object_pose(q0, obj)), segment=-1)
        for p in self.options.perturbations:
            self.sim.set_object_pose(p.obj, p.apply(self.sim.object_pose(p.obj)))
        self.q_ref = self.sim.configuration()
        self.t = 0.0
        if self.stance is not None:
            self.stance.start(self.q_ref)

    # ------------------------------------------------------------------ beliefs
    def _model_pose(self, obj: str) -> pin.SE3:
        for g, grip in self.grips.items():
            if grip.obj == obj:
                return self.data.oMf[self.scene.grippers[g].frame_id] * grip.offset
        return self.belief[obj]

    def _composite(self, q_sim: np.ndarray, tracked: tuple[str, ...],
                   watched: tuple[str, ...] = ()) -> tuple[np.ndarray, dict[str, pin.SE3]]:
        """The composite configuration the tasks see, and the measured object poses
        (``watched``: objects the monitor looks at, in ``perception.glimpses``)."""
        q = q_sim.copy()
        pin.framesForwardKinematics(self.scene.model, self.data, q)  # gripper and camera frames: robot joints only
        model = {o: self._model_pose(o) for o in self.scene.objects}
        measured = {}
        if self.perception is not None:
            self.perception.held = {grip.obj for grip in self.grips.values()}
            measured = self.perception.update(self.t, q, self.data, model, tracked, watched)
        slots = {o: info.idx_q for o, info in self.scene.objects.items()}
        seen = self.blender.blend(slots, lambda o: model[o], measured, self.t)
        for o, info in self.scene.objects.items():
            q[info.idx_q:info.idx_q + 7] = pin.SE3ToXYZQUAT(seen.get(o, model[o]))
        return q, measured

    # ------------------------------------------------------------------ grippers
    def _close(self, role: SegmentRole, q: np.ndarray) -> None:
        g, h = role.gripper, role.handle
        if not self.scene.problem.objects[role.obj].movable:
            # a tool at the bottom of a hole of a fixed part: a contact, nothing to hold;
            # judged in the simulated world's truth
            self.report.holes[h] = hole_error(self.sim.gripper_pose(g), self.sim.handle_pose(h))
            return
        if g not in self.sim.mj.fingers:
            dp, da = self._handle_offset(g, h)
            if dp > WELD_REACH[0] or da > WELD_REACH[1]:
                message = (f"grasp missed: when '{g}' closed, handle '{h}' was {1000 * dp:.1f} mm and {np.degrees(da):.1f} deg "
                           f"away from it (a weld needs {1000 * WELD_REACH[0]:.0f} mm and {np.degrees(WELD_REACH[1]):.0f} deg)")
                if self.recovery is not None:  # a vacuum or magnet senses that it holds nothing
                    raise _Alarmed(Alarm("grasp_missed", role.obj, g, message.replace("grasp missed: ", "the weld did not take: ")))
                self._fail(role, None, "grasp_missed", message)
        self.sim.grasp(g, h)
        oMg = self.data.oMf[self.scene.grippers[g].frame_id]
        obj_pose = self.scene.object_pose(q, role.obj)
        self.grips[g] = _Grip(h, role.obj, oMg.actInv(obj_pose), segment=role.index)
        self.blender.reset()
        if self.perception is not None:
            self.perception.start_tracking(role.obj)

    def _handle_offset(self, gripper: str, handle: str) -> tuple[float, float]:
        """Distance and angle of the true handle from the gripper, over the rows the
        handle constrains (a symmetric handle may turn freely about its axis)."""
        rel = self.sim.gripper_pose(gripper).actInv(self.sim.handle_pose(handle))
        mask = np.asarray(self.scene.handles[handle].mask, dtype=float)
        return (float(np.linalg.norm(mask[:3] * rel.translation)),
                float(np.linalg.norm(mask[3:] * pin.log3(rel.rotation))))

    def _open(self, role: SegmentRole) -> None:
        g = role.gripper
        grip = self.grips.pop(g, None)
        if grip is not None:
            q = self.sim.configuration()
            pin.framesForwardKinematics(self.scene.model, self.data, q)
            self.belief[grip.obj] = self.data.oMf[self.scene.grippers[g].frame_id] * grip.offset
        self.sim.release(g)
        self.blender.reset()

    def _settle_time(self, gripper: str | None) -> float:
        return self.execution.settle_time if gripper in self.sim.mj.fingers else 0.0

    # ------------------------------------------------------------------ checks
    def _fail(self, role: SegmentRole, task: str | None, reason: str, message: str) -> None:
        """Stop, naming the segment and the task: ``task``, else the segment's transition task."""
        if task is None and self._transition_task() is not None:
            task = self._transition_task().name
        where = f"segment {role.index} ('{role.transition}', {role.kind})" + (f", task '{task}'" if task else "")
        raise _Stop(Failure(role.index, role.transition, task, reason, f"{where}: {message}."))

    def _check(self, role: SegmentRole, q_sim: np.ndarray) -> None:
        if self.stance is not None:
            self._check_stance(role, q_sim)
        model = self.scene.model
        qr = q_sim[: self._nq_robot]
        lo, hi = model.lowerPositionLimit[: self._nq_robot], model.upperPositionLimit[: self._nq_robot]
        finite = (np.abs(lo) < 1e10) & (np.abs(hi) < 1e10)
        over = np.maximum(lo - qr, qr - hi)
        over = np.where(finite, over, 0.0)
        worst = float(np.max(over, initial=0.0))
        self.report.max_limit_violation = max(self.report.max_limit_violation, worst)
        if worst > LIMIT_MARGIN:
            k = int(np.argmax(over))
            name = self.scene.variable_names()[k]
            self._fail(role, "joint_limits", "limit", f"joint '{name}' went {worst:.3f} past its limit [{lo[k]:.3f}, {hi[k]:.3f}]")
        for g, grip in self.grips.items():
            rel = self.sim.gripper_pose(g).actInv(self.sim.object_pose(grip.obj))
            if grip.truth is None:
                continue
            dp, da = pose_error(rel, grip.truth)
            if dp > DROP_DISTANCE[0] or da > DROP_DISTANCE[1]:
                self.dropped.add(grip.obj)
                # slipping out as soon as the gripper moves means it never held the object
                reason = "grasp_missed" if role.index == grip.segment + 1 else "dropped"
                self._fail(role, None, reason, f"object '{grip.obj}' {reason.replace('_', ' ')}: it moved {1000 * dp:.0f} mm "
                           f"and {np.degrees(da):.0f} deg away from where '{g}' closed on it")
        if self.bases is not None:
            self._check_bases(role, q_sim)

    def _check_stance(self, role: SegmentRole, q_sim: np.ndarray) -> None:
        lost = self.stance.update(q_sim, self.t)
        self.report.segments[-1].roots.update(self.stance.summary())
        if lost is not None:
            self._fail(role, lost.task, lost.reason, lost.message)

    def _check_bases(self, role: SegmentRole, q_sim: np.ndarray) -> None:
        self.bases.update(q_sim, self.t)
        self.report.segments[-1].roots.update(self.bases.summary())
        hit = self.bases.collision(self.sim.data)
        if hit is not None:
            task = next((t.name for t in self.controller.stack.tasks() if t.name.startswith(f"base:{hit.robot}/")), None)
            self._fail(role, task, "base_collision", f"the base of '{hit.robot}' collided: '{hit.body}' went {1000 * hit.depth:.1f} mm "
                       f"into '{hit.other}', which the plan keeps it clear of (the world is not as planned)")

    # ------------------------------------------------------------------ the loop
    def run(self) -> ExecutionReport:
        wall = self._wall_start = time.perf_counter()
        self._start()
        try:
            if self.vision:
                self._localize_fixed_parts()
            queue = list(zip(self.roles, self.plan.segments))  # the plan made again from the measured world, if it was
            while queue:
                role, seg = queue.pop(0)
                try:
                    self._run_segment(role, seg)
                    placed = self.recovery.check_placed(role, seg, queue) if self.recovery is not None else None
                    if placed is not None:
                        raise _Alarmed(placed)
                except _Alarmed as alarmed:
                    queue = self.recovery.recover(alarmed.alarm, role, seg, queue)
                    self._previous = None
            self._hold(self.execution.settle_time)
            self._settle()
        except (_Stop, RecoveryStop) as stop:
            self.report.failure = stop.failure
        self.report.disturbances = [{"t": t, "what": text} for t, text in self.schedule.applied]
        if self.recovery is not None:
            self.report.recoveries = [r.to_dict() for r in self.recovery.records]
        self.report.simulated_s = self.t
        self.report.wall_s = time.perf_counter() - wall
        if self.stance is not None:
            self.trace.stance = self.stance.tracks_dict()
        self._judge()
        if self.perception is not None:
            s = self.perception.stats
            self.report.perception = {"frames": s.frames, "skipped": s.skipped, "detections": s.detections,
                                      "render_ms": 1000 * s.render_s / max(s.frames, 1),
                                      "detect_ms": 1000 * s.detect_s / max(s.frames, 1)}
        return self.report

    def _localize_fixed_parts(self) -> None:
        """Parts that are not movable, seen before anything moves (``localization.py``):
        believed where measured, and the plan made again from the measured world (the
        plan's stand-offs and insertions are where the model had the part)."""
        parts = fixed_parts_with_markers(self.scene)
        if not parts:
            return
        q = self.sim.configuration()
        measured = {}
        for obj in parts:
            loc = localize(self.scene, self.sim, q, obj)
            if loc is None:
                self.report.localization.append({"object": obj, "seen": False})
                continue
            self.report.localization.append(loc.to_dict(self.belief[obj]))
            measured[obj] = loc.pose
        if not measured:
            return
        from manipulation.graph import compile_graph
        from manipulation.planning.planner import plan as make_plan

        t0 = time.perf_counter()
        world = measured_scene(self.scene, measured)
        try:
            self.plan = make_plan(world, self.plan.planner, self.plan.seed, self.scene.problem.planner.timeout)
        except ManipError as e:
            raise _Stop(Failure(0, self.plan.segments[0].transition, None, "replan",
                                f"re-planning from the measured pose of {', '.join(measured)} failed: {e}")) from None
        self.roles = classify(compile_graph(world), world, self.plan)
        self.report.replan_s = time.perf_counter() - t0
        self.belief.update(measured)
        self.localized = set(measured)

    def _judge(self) -> None:
        for obj in self.scene.goal_objects:
            dp, da = pose_error(self.sim.object_pose(obj), self.scene.object_pose(self.scene.q_goal, obj))
            self.report.objects[obj] = ObjectResult(dp, da, obj in self.dropped)

    def _run_segment(self, role: SegmentRole, seg) -> None:
        dwell = 0.0
        previous, self._previous, self._segment = self._previous, role, role.index
        if role.action == "release":
            self._open(role)
            dwell = self._settle_time(role.gripper)
        elif previous is not None and previous.action == "grasp":
            dwell = self._settle_time(previous.gripper)
        t0 = self.t + dwell
        times = np.asarray(seg.times, dtype=float) + t0
        trajectory = JointTrajectory.from_waypoints(self.scene.model, times, seg.waypoints)
        # a localized part does not move: its measured pose stays believed (one marker's
        # pose per frame is less accurate than the localization, docs/drilling.md)
        tracked = (role.obj,) if role.kind in TRACKED_KINDS and role.obj is not None and role.obj not in self.localized else ()
        if self.perception is not None:
            for obj in tracked:
                if obj not in self.perception.estimates:
                    self.perception.start_tracking(obj)
        watched = self._watched(tracked)
        monitor = self.recovery.monitor(seg, tracked, watched) if self.recovery is not None else None
        q = self._sense(role, self.sim.configuration(), tracked, monitor, watched)
        stack = segment_stack(self.scene, role, trajectory, q)
        self.controller.set_stack(stack, self.t)
        record = SegmentRecord(role.index, role.transition, role.kind, self.t, t0, trajectory.end)
        self.report.segments.append(record)
        if self.bases is not None:
            self.bases.begin(trajectory)
        if self.stance is not None:
            self.stance.begin()
        self.trace.boundaries.append(self.t)
        steps = 0
        while True:
            q_sim = self.sim.configuration()
            if self.t >= t0:
                self._note_holds()
            self._check(role, q_sim)
            q = self._sense(role, q_sim, tracked, monitor, watched)
            if monitor is not None:
                alarm = self._watch(monitor, tracked)
                if alarm is not None:
                    raise _Alarmed(alarm)
            out = self.controller.step(q, self.t)
            posture = out.errors["posture"]
            record.add_tracking(float(np.linalg.norm(posture)))
            self._trace(role, out, steps, q_sim)
            self._note_command(out.qdot, at_switch=steps < 3)
            if out.complete:
                break
            if self.t > trajectory.end + self.options.max_extra_time:
                self._timeout(role, stack, out)
            self._advance(out.qdot)
            steps += 1
        record.end = self.t
        for task in stack.tasks():
            record.task_errors[task.name] = task_error_summary(out.errors[task.name], getattr(task, "rows", None))
        for obj in tracked:
            record.vision[obj] = self.perception.sources.get(obj, "model") if self.perception is not None else "model"
        if role.action == "grasp":
            self._close(role, q)
        for obj in tracked:  # what was seen stays believed
            self.belief[obj] = self.scene.object_pose(q, obj)

    def _watched(self, tracked: tuple[str, ...]) -> tuple[str, ...]:
        """With recovery on, the objects a segment's monitor watches beside the tracked
        ones: every other object with a marker that nothing holds (what a camera sees of
        them is compared with the plan); the others are watched afresh later."""
        if self.recovery is None or self.perception is None or self._recovering:
            return ()  # the recovery's own moves: it looks at the objects itself, afterwards
        held = {grip.obj for grip in self.grips.values()}
        watched = tuple(o for o in self.scene.objects if o not in tracked and o not in held and self.perception.can_see(o))
        for o in self.scene.objects:
            if o not in watched:
                self.perception.forget_glimpses(o)
        return watched

    def _sense(self, role: SegmentRole, q_sim: np.ndarray, tracked: tuple[str, ...], monitor,
               watched: tuple[str, ...] = ()) -> np.ndarray:
        """The composite configuration the tasks see; a marker lost as the policy says
        stops the run, or (recovery on) raises the alarm."""
        try:
            return self._composite(q_sim, tracked, watched)[0]
        except MarkerLost as e:
            if monitor is not None:
                raise _Alarmed(Alarm("marker_lost", tracked[0] if tracked else None, None,
                                     str(e).split(" and execution.marker_lost")[0])) from None
            self._fail(role, None, "marker_lost", str(e).rstrip("."))

    def _note_holds(self) -> None:
        """Once the fingers have closed, what holding looks like in the simulator."""
        for g, grip in self.grips.items():
            if grip.truth is None:
                grip.truth = self.sim.gripper_pose(g).actInv(self.sim.object_pose(grip.obj))
                if g in self.sim.mj.fingers:
                    grip.fingers = self.sim.finger_positions(g)

    def _note_command(self, qdot: np.ndarray, at_switch: bool) -> None:
        jump = 0.0 if self._last_qdot is None else float(np.max(np.abs(qdot - self._last_qdot)))
        self.report.max_command_jump = max(self.report.max_command_jump, jump)
        if at_switch:
            self.report.boundary_command_jump = max(self.report.boundary_command_jump, jump)
        self._last_qdot = qdot

    def _timeout(self, role: SegmentRole, stack, out) -> None:
        late = [t for t in stack.tasks() if not out.converged[t.name]]
        task = late[0] if late else None
        detail = ", ".join(f"'{t.name}' error {np.linalg.norm(out.errors[t.name]):.4f}" for t in late)
        if self.recovery is not None:  # the planned motion no longer suits the world: plan another
            raise _Alarmed(Alarm("timeout", role.obj, None, f"segment not complete {self.options.max_extra_time:g} s after "
                                 f"its planned end ({detail or 'no task late'})"))
        self._fail(role, task.name if task else None, "timeout",
                   f"not complete {self.options.max_extra_time:g} s after its planned end ({detail or 'no task late'}); "
                   "something blocks the motion or the world is too far from the plan")

    def _hold(self, duration: float) -> None:
        """Keep the last stack running (its references at rest) for ``duration`` seconds."""
        end = self.t + duration
        while self.t < end:
            q, _ = self._composite(self.sim.configuration(), ())
            out = self.controller.step(q, self.t)
            self._advance(out.qdot)

    def _settle(self) -> None:
        """Keep holding until the robot is at rest (no velocity variable of its joints and
        root, as its encoders and IMU give them, above :data:`REST_SPEED` for
        :data:`REST_TIME`: one low reading may be a swing's turning point), at most
        ``max_extra_time``: an arm whose servo is at its torque limit swings when the
        motion stops (Romeo's left wrist yaw under the placard: a 0.3 s swing that carried
        the placard from 0.6 to 2.9 mm off its goal and back to 0.5 mm), and the run is
        judged once the robot is still."""
        end, still = self.t + self.options.max_extra_time, 0.0
        while self.t < end and still < REST_TIME:
            q, _ = self._composite(self.sim.configuration(), ())
            self._advance(self.controller.step(q, self.t).qdot)
            moving = np.abs(self.sim.velocity()[: self._nv]).max(initial=0.0) > REST_SPEED
            still = 0.0 if moving else still + self.dt

    def _advance(self, qdot: np.ndarray) -> None:
        self.schedule.step(self.t, self._segment)
        v = np.zeros(self.scene.nv)
        v[: self._nv] = qdot
        self.q_ref = pin.integrate(self.scene.model, self.q_ref, v * self.dt)
        q_sim = self.sim.configuration()
        gap = self.q_ref[: self._nq_robot] - q_sim[: self._nq_robot]
        self.q_ref[: self._nq_robot] = q_sim[: self._nq_robot] + np.clip(gap, -WINDUP, WINDUP)
        self.sim.command(self.q_ref, v)
        self.sim.step(self.substeps)
        self.t += self.dt
        if self.options.on_step is not None:
            self.options.on_step(self.sim, self.t)
        if self.options.progress is not None:
            self.options.progress(self.t)
        if self.options.realtime:
            ahead = self.t - (time.perf_counter() - self._wall_start)
            if ahead > 0:
                time.sleep(ahead)

    # ------------------------------------------------------------------ recovery hooks
    def _watch(self, monitor, tracked: tuple[str, ...]) -> Alarm | None:
        """The monitor's verdict on this step's measurements (recovery.py)."""
        if self.perception is not None:
            alarm = monitor.check_vision(self.perception.estimates, self.perception.sources) \
                or monitor.check_others(self.perception.glimpses)
            if alarm is not None:
                return alarm
        settled = {g: (grip.handle, grip.obj, grip.fingers) for g, grip in self.grips.items() if grip.truth is not None}
        return monitor.check_grasps(self.sim, settled)

    def hold_still(self, duration: float) -> None:
        """Stop where the joints are and stay there ``duration`` seconds (0: just stop)."""
        q = self.sim.configuration()
        self.q_ref[: self._nq_robot] = q[: self._nq_robot]
        self._note_command(np.zeros(self._nv), at_switch=True)
        end = self.t + duration
        while self.t < end - 1e-9:
            self._advance(np.zeros(self._nv))

    def observe(self, objects: tuple[str, ...]) -> None:
        """Let the cameras look at ``objects`` this step (raises MarkerLost as the filter says)."""
        self._composite(self.sim.configuration(), objects)

    def let_go(self, gripper: str) -> None:
        """The grasp of ``gripper`` is lost: open it and believe it holds nothing."""
        self.grips.pop(gripper, None)
        self.sim.release(gripper)
        self.blender.reset()

    def retreat(self, role: SegmentRole, waypoints: np.ndarray) -> None:
        """Move the robot joints along ``waypoints`` (composite configurations whose robot
        joints are followed, the first where the robot is; a transit segment of its own in
        the report)."""
        from manipulation.planning.planner import time_segment

        q_now = self.sim.configuration()
        path = np.repeat(q_now[None, :], len(waypoints), axis=0)
        path[:, : self._nq_robot] = np.asarray(waypoints)[:, : self._nq_robot]
        path[0] = q_now
        seg = time_segment(self.scene, Segment(role.transition, "", "", path, np.zeros(len(path))))
        back = SegmentRole(len(self.report.segments), role.transition, "transit")
        self._previous = None
        self._recovering = True
        try:
            self._run_segment(back, seg)
        except _Alarmed as alarmed:  # a second alarm while recovering from the first: no recovery of a recovery
            self._fail(back, None, alarmed.alarm.cause, f"while backing out: {alarmed.alarm.message}")
        finally:
            self._recovering = False

    def measured_configuration(self) -> np.ndarray:
        """The joints as read, each object where the executor believes it (seen, held or left)."""
        q = self.sim.configuration()
        pin.framesForwardKinematics(self.scene.model, self.data, q)
        for o, info in self.scene.objects.items():
            q[info.idx_q:info.idx_q + 7] = pin.SE3ToXYZQUAT(self._model_pose(o))
        return q

    def adopt(self, q: np.ndarray) -> None:
        """Believe the objects not held are where the re-localized ``q`` puts them."""
        held = {grip.obj for grip in self.grips.values()}
        for o in self.scene.objects:
            if o not in held:
                self.belief[o] = self.scene.object_pose(q, o)
                if self.perception is not None:  # seen before planning: the new segments look afresh
                    self.perception.start_tracking(o)
        self.blender.reset()

    def _trace(self, role: SegmentRole, out, steps: int, q_sim: np.ndarray) -> None:
        tr = self.trace
        if steps % self.options.trajectory_every == 0:
            tr.q_t.append(self.t)
            tr.q.append([float(x) for x in q_sim])
        if steps % self.options.record_every:
            return
        tr.t.append(self.t)
        tr.segment.append(role.index)
        tr.posture.append(float(np.linalg.norm(out.errors["posture"])))
        task = self._transition_task()
        summary = task_error_summary(out.errors[task.name], task.rows) if task is not None else {}
        tr.transition_position.append(summary.get("position", float("nan")))
        tr.transition_orientation.append(summary.get("orientation", float("nan")))
        if self.options.on_trace is not None:
            self.options.on_trace(self.t, {
                "segment": role.index, "transition": role.transition, "kind": role.kind,
                "transition_position": tr.transition_position[-1], "transition_orientation": tr.transition_orientation[-1],
                "posture": tr.posture[-1], "tasks": {name: float(np.linalg.norm(e)) for name, e in out.errors.items()}})

    def _transition_task(self):
        """The running stack's transition task, if it has one."""
        stack = self.controller.stack
        return next((lv.tasks[0] for lv in stack.levels if lv.name == "transition"), None) if stack is not None else None


def execute(scene, plan, roles: tuple[SegmentRole, ...], options: ExecutionOptions = ExecutionOptions(), plan_path: str = "",
            mj=None) -> tuple[ExecutionReport, Trace]:
    """Build the simulation of ``scene`` (or use ``mj``), run ``plan`` in it and return the
    report and the error traces. Failures are in ``report.failure``, not raised."""
    from manipulation.simulation import Simulator, build_mujoco_model

    mj = mj if mj is not None else build_mujoco_model(scene)
    with Simulator(mj) as sim:
        executor = Executor(scene, plan, roles, sim, options, plan_path)
        report = executor.run()
    return report, executor.trace


def failure_error(report: ExecutionReport) -> ExecutionFailed:
    """The :class:`ExecutionFailed` (exit code 4) a failed report stands for."""
    if report.failure is not None:
        return ExecutionFailed(f"execution failed in {report.failure.message} "
                               "The report names every segment's errors; 'manip execute --plot' shows them over time.")
    far = [f"'{k}' ended {1000 * v.position_error:.1f} mm and {np.degrees(v.angle_error):.2f} deg from its goal"
           for k, v in report.objects.items() if not v.within_tolerance]
    missed = [f"'{k}' was reached {1000 * v.position_error:.2f} mm and {np.degrees(v.axis_error):.2f} deg off"
              for k, v in report.holes.items() if not v.within_tolerance]
    if missed:
        return ExecutionFailed("execution completed but " + "; ".join(missed) + " (tolerance 1 mm and 1 deg). The part "
                               "is not where the plan has it: run with vision on, or see the report's task errors.")
    return ExecutionFailed("execution completed but " + "; ".join(far or ["no object has a goal"])
                           + " (tolerance 5 mm and 3 deg). The grasp or the placement drifted: see the report's task errors.")
