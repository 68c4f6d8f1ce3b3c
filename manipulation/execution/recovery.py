"""Recovery: when a segment's monitor raises an alarm (``monitors.py``), find where the
world stands in the constraint graph, plan again from there and go on.

1. **Stop.** The robot holds still where it is; if it was in contact with an object it
   does not hold (a grasp segment, its fingers around the handle) it first backs out
   to the segment's pregrasp. A gripper whose grasp was lost is opened: what it holds
   now is nothing. Every move of the recovery (this one, and the way back to where the
   run started) is checked first against the world as the robot believes it: the
   joint-space line if none of its samples collides, else a path planned in the leaf
   of the re-localized state, else the robot stays where it is.
2. **Look.** The cameras watch every object not held, with fresh filters, until each
   has been seen at rest (:data:`OBSERVE_FRAMES` frames in a row within :data:`REST` of
   the previous one: a dropped box bounces and rolls first) or
   ``execution.recovery.observe_time`` has passed; standing still, the cameras search the
   whole image upsampled for a marker not where expected. If an object whose pose is in
   doubt (the alarm's, a dropped one, looked for first where the hand held it) was not
   seen (the arm above it hides it), the robot goes back to where the run started, from
   where the cameras saw the scene, and looks again; still unseen, it moves to a
   configuration chosen so that a camera sees where the object was last estimated
   (``viewpoint.py``) and looks again. One still unseen cannot be re-localized: the run
   stops.
3. **Re-localize** (``manipulation.planning.relocalize``): the measured joints, the seen
   poses and the held objects where their grasps put them, projected on the closest
   state of the graph. None within tolerance: the goal can no longer be reached, and
   the run stops (exit 4) saying why.
4. **Replan** from that configuration to the problem's goal with the plan's planner,
   up to :data:`PLAN_TRIES` seeds within ``execution.recovery.planning_time`` in all,
   the last without ``planner.security_margin``; no plan for an object that moved while
   nobody held it: the interrupted plan resumes, the servo left to absorb the
   difference (once per object);
   the robot keeps holding still in the simulation for as long as planning took.
5. **Continue** with the new plan's segments, each with its own stack.

At the end of every segment, an object let go of at its last placement of the plan and
seen off it by a camera fine enough is ``misplaced`` (``monitors.py``: a grasp that crept
while carried); it is recovered as the others, and left where it lies if it cannot be
put again.

At most ``execution.recovery.max_attempts`` recoveries per run; each is in the report
(time, cause, state, planning time, outcome, time added).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.errors import ManipError
from manipulation.execution.monitors import Alarm, SegmentMonitor, outside
from manipulation.execution.report import Failure, pose_error
from manipulation.execution.segments import SegmentRole, classify
from manipulation.planning.numerical import GraphConstraints
from manipulation.planning.plan_file import Segment
from manipulation.planning.relocalize import NotLocalized, relocalize
from manipulation.vision import MarkerLost

OBSERVE_FRAMES = 3  # camera frames that see an object at rest before its filtered pose is trusted
REST = (0.003, np.radians(5.0))  # m, rad between two frames' estimates of an object at rest: a bouncing box moves more, a marker seen from afar jitters less
PLAN_TRIES = 3  # seeds a replanning may try within its time budget
HOME_REACHED = 0.01  # rad: the robot is already where the run started
SERVOABLE = ("moved", "off_plan")  # alarms whose plan the servo may still carry out when no new one is found
RETREAT = {"grasp": 0}  # segment kind -> the waypoint it backs out to: in contact with what it does not hold


def fallen(held: pin.SE3, rested: pin.SE3) -> pin.SE3:
    """Where an object that slipped out of a hand at ``held`` is first looked for: straight
    below, at the height it rested at before it was grasped (``rested``), as held. The
    camera's search window goes there: a small marker is found upsampled in its window
    (``vision/detection.py``), less surely in the whole image."""
    return pin.SE3(held.rotation, np.array([held.translation[0], held.translation[1], rested.translation[2]]))


@dataclass
class RecoveryRecord:
    t: float  # s, simulated time of the alarm
    segment: int
    cause: str
    message: str
    state: str | None = None  # the state re-localized
    planning_s: float | None = None  # wall time of the replanning
    outcome: str = "failed"  # 'replanned', 'resumed', 'left', 'unreachable', 'not_seen', 'planning_failed', 'exhausted'
    added_s: float = 0.0  # simulated time spent stopping, looking and planning
    notes: list[str] = field(default_factory=list)  # what did not go as the recovery would have it

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


class RecoveryStop(Exception):
    """Recovery is not possible: the run stops with ``failure``."""

    def __init__(self, failure: Failure) -> None:
        super().__init__(failure.message)
        self.failure = failure


class Recovery:
    """The recovery of one :class:`~manipulation.execution.executor.Executor` run (it
    drives the executor's simulator, perception and beliefs)."""

    def __init__(self, executor) -> None:
        self.ex = executor
        self.settings = executor.execution.recovery
        self._graph = None
        self._constraints: GraphConstraints | None = None
        self.servoed: set[str] = set()  # objects left to the servo after a replanning failed (_resume)
        self.released: set[str] = set()  # objects a segment of the run let go of (check_placed)
        self._validator = None  # collision checks of the ways the robot moves while recovering
        self._viewpoints = None  # the search for a configuration to look from (viewpoint.py)
        self._active: np.ndarray | None = None
        self.records: list[RecoveryRecord] = []

    # ------------------------------------------------------------------ monitors
    def monitor(self, seg, tracked: tuple[str, ...], watched: tuple[str, ...] = ()) -> SegmentMonitor:
        """The monitor of a segment: the tracked and the watched objects' poses as planned
        at its start."""
        q0 = np.asarray(seg.waypoints[0], dtype=float)
        return SegmentMonitor({o: self.ex.scene.object_pose(q0, o) for o in tracked},
                              {o: self.ex.scene.object_pose(q0, o) for o in watched}, frozenset(self.servoed))

    def check_placed(self, role: SegmentRole, seg, rest: list) -> Alarm | None:
        """At the end of each segment from the one that let go of an object at its last
        placement of the plan (no segment of ``rest`` grasps it again): the ``misplaced``
        alarm if a camera fine enough sees it off that placement (``monitors.py``); never
        when no recovery is left to correct it."""
        ex = self.ex
        if role.action == "release" and role.obj is not None and ex.scene.problem.objects[role.obj].movable:
            self.released.add(role.obj)
        if ex.perception is None or len(self.records) >= self.settings.max_attempts:
            return None
        held = {grip.obj for grip in ex.grips.values()}
        again = {r.obj for r, _ in rest if r.action == "grasp"}
        q_end = np.asarray(seg.waypoints[-1], dtype=float)
        for obj in sorted(self.released - held - again):
            alarm = SegmentMonitor.check_placed(obj, ex.scene.object_pose(q_end, obj), ex.perception.glimpses,
                                                ex.perception.glimpse_pixels)
            if alarm is not None:
                return alarm
        return None

    # ------------------------------------------------------------------ recovery
    def recover(self, alarm: Alarm, role: SegmentRole, seg, rest: list | None = None) -> list[tuple[SegmentRole, Segment]]:
        """The segments to run next, from where the world is (``rest``: those the plan had
        left after ``seg``); :class:`RecoveryStop` when the run cannot go on. A misplaced
        object that cannot be put again (not re-localized, no plan) is left where it lies
        and the plan goes on (outcome ``left``): it is a few millimetres off, not lost."""
        if alarm.cause != "misplaced":
            return self._recover(alarm, role, seg, rest)
        try:
            return self._recover(alarm, role, seg, rest)
        except RecoveryStop as stop:
            record = self.records[-1]
            record.outcome = "left"
            record.notes.append(f"{stop.failure.reason}: '{alarm.obj}' left where it lies, the plan goes on")
            self.released.discard(alarm.obj)  # not checked again: it stays where it is
            offset = len(self.ex.report.segments)
            return [(dataclasses.replace(r, index=offset + k), s) for k, (r, s) in enumerate(rest or [])]

    def _recover(self, alarm: Alarm, role: SegmentRole, seg, rest: list | None) -> list[tuple[SegmentRole, Segment]]:
        ex = self.ex
        record = RecoveryRecord(ex.t, role.index, alarm.cause, alarm.message)
        self.records.append(record)
        ex.trace.recoveries.append(ex.t)
        if len(self.records) > self.settings.max_attempts:
            self._give_up(record, role, "exhausted", "recovery_exhausted",
                          f"{alarm.message}, and the {self.settings.max_attempts} recoveries execution.recovery.max_attempts "
                          "allows are spent")
        self._stop_and_look(alarm, role, seg, record)
        try:
            located = self._relocalize()
        except NotLocalized as e:
            # a box leaning on the open fingers, still sliding, is in no state yet: look
            # again with the arm out of the way (where the run started)
            if not self._go_home(role, record):
                self._give_up(record, role, "unreachable", "unreachable", f"{alarm.message}; {str(e).rstrip('.')}")
            record.notes.append(f"not re-localized at first ({str(e).split(': ', 1)[-1].split(' (re-localization')[0]}): "
                                "looked again from the start")
            self._look({alarm.obj} if alarm.obj is not None else set())
            try:
                located = self._relocalize()
            except NotLocalized as e:
                self._give_up(record, role, "unreachable", "unreachable", f"{alarm.message}; {str(e).rstrip('.')}")
        record.state = located.state
        plan, record.planning_s, error = self._replan(located.q, len(self.records), record)
        ex.hold_still(record.planning_s)  # the robot waits, still, for the planner
        if plan is None and alarm.cause in SERVOABLE and alarm.obj is not None and alarm.obj not in self.servoed:
            return self._resume(record, role, seg, rest or [], alarm.obj, error)
        if plan is None:
            self._give_up(record, role, "planning_failed", "planning_failed",
                          f"{alarm.message}; re-localized in '{located.state}', but {error}")
        record.outcome, record.added_s = "replanned", ex.t - record.t
        ex.trace.resumed.append(ex.t)
        ex.adopt(located.q)
        offset = len(ex.report.segments)
        roles = classify(self.graph, ex.scene, plan)
        return [(dataclasses.replace(r, index=offset + k), s) for k, (r, s) in enumerate(zip(roles, plan.segments))]

    def _resume(self, record: RecoveryRecord, role: SegmentRole, seg, rest: list, obj: str, error: str):
        """No new plan for an object that moved while nobody held it: the interrupted
        segment is run again from where the robot is, and the plan goes on, the servo
        left to absorb how far ``obj`` is from the plan (no tube for it from now on; a
        motion it cannot make ends in a ``timeout`` alarm)."""
        ex = self.ex
        self.servoed.add(obj)
        record.outcome, record.added_s = "resumed", ex.t - record.t
        record.notes.append(f"{error.split(': ', 1)[0]}: the interrupted plan resumed, the servo absorbing where '{obj}' is")
        ex.trace.resumed.append(ex.t)
        offset = len(ex.report.segments)
        return [(dataclasses.replace(r, index=offset + k), s) for k, (r, s) in enumerate([(role, seg)] + list(rest))]

    def _stop_and_look(self, alarm: Alarm, role: SegmentRole, seg, record: RecoveryRecord) -> None:
        """Steps 1 and 2 of the module docstring: stop (or back out), then look until the
        objects in doubt are seen, from where the run started if need be."""
        ex = self.ex
        last = self._last_estimates()
        if alarm.cause == "grasp_lost":
            ex.let_go(alarm.gripper)
            if alarm.obj is not None:  # it fell from the hand: looked for first below where the hand held it
                last[alarm.obj] = ex.belief[alarm.obj] = fallen(last[alarm.obj], ex.belief[alarm.obj])
        ex.hold_still(0.0)
        if role.kind in RETREAT and role.action == "grasp":
            self._move_to(role, np.asarray(seg.waypoints[RETREAT[role.kind]], dtype=float), record, role.obj)
        doubtful = {alarm.obj} if alarm.obj is not None else set()
        unseen = self._look(doubtful)
        if unseen and self._go_home(role, record):
            unseen = self._look(doubtful)
        if unseen and self._look_from_elsewhere(role, record, unseen, last):
            unseen = self._look(doubtful)
        if unseen:
            self._give_up(record, role, "not_seen", "not_seen",
                          f"{alarm.message}; then no camera saw {', '.join(repr(o) for o in unseen)} within "
                          f"{self.settings.observe_time:g} s (execution.recovery.observe_time), so where it is is unknown "
                          "(fallen out of the cameras' view?) and the goal can no longer be reached from what the robot "
                          "knows. Give the scene a camera that sees the workspace, or raise observe_time")

    def _last_estimates(self) -> dict:
        """Where each object was last estimated: seen (a tracked or a watched one), held
        (where its grasp puts it), or believed."""
        ex = self.ex
        q = ex.measured_configuration()
        out = {o: ex.scene.object_pose(q, o) for o in ex.scene.objects}
        if ex.perception is not None:
            out.update(ex.perception.glimpses)
            out.update({o: M for o, M in ex.perception.estimates.items() if ex.perception.sources.get(o) != "model"})
        return out

    def _look_from_elsewhere(self, role: SegmentRole, record: RecoveryRecord, unseen: list[str], last: dict) -> bool:
        """Move to a configuration from which a camera would see each of ``unseen`` where it
        was last estimated (``viewpoint.py``), collision-checked as the recovery's other
        moves; whether the robot moved there. Not for a robot that stands or rolls: its
        balance and its base are the controller's, not a free choice of joints."""
        from manipulation.execution.viewpoint import Viewpoints

        ex = self.ex
        if ex.perception is None or ex.stance is not None or ex.bases is not None:
            return False
        if self._viewpoints is None:
            self._viewpoints = Viewpoints(ex.scene)
        q0 = ex.measured_configuration()
        where = {o: last[o] for o in unseen if o in last}
        validator = self._line_validator(None, q0, resting=tuple(where))
        rng = np.random.default_rng(ex.plan.seed + 7919 * len(self.records))
        t0 = time.perf_counter()
        view = self._viewpoints.search(q0, where, validator.is_free, rng)
        ex.hold_still(time.perf_counter() - t0)  # the robot waits, still, for the search
        if view is None:
            record.notes.append(f"no collision-free configuration found from which a camera sees "
                                f"{', '.join(repr(o) for o in unseen)} where last estimated")
            return False
        record.notes.append(f"looked again from a configuration chosen to see {', '.join(repr(o) for o in unseen)}")
        return self._move_to(role, view, record, what="the pose to look from")

    def _relocalize(self):
        """The state the measured world is in (``planning/relocalize.py``)."""
        ex = self.ex
        return relocalize(ex.scene, self.graph, self.constraints, ex.measured_configuration(),
                          frozenset(g for g in ex.scene.grippers if g not in ex.grips))

    def _go_home(self, role: SegmentRole, record: RecoveryRecord) -> bool:
        """Move back to where the run started (from where the cameras saw the scene);
        whether the robot is there now, and was not before."""
        ex = self.ex
        home = np.asarray(ex.plan.segments[0].waypoints[0], dtype=float)
        robot = ex.scene.robot_slice()
        if np.max(np.abs(ex.sim.configuration()[robot] - home[robot]), initial=0.0) <= HOME_REACHED:
            return False
        return self._move_to(role, home, record)

    def _move_to(self, role: SegmentRole, target: np.ndarray, record: RecoveryRecord, touching: str | None = None,
                 what: str | None = None) -> bool:
        """Move the robot to the joints of ``target`` (``what``: its name in the notes)
        along a collision-free way in the world as the robot believes it (:meth:`_way`);
        stay put when there is none (``record.notes`` says so). Whether it moved."""
        way = self._way(target, touching)
        if way is None:
            what = what or ("the pregrasp" if touching else "the start")
            record.notes.append(f"no collision-free way to the robot's configuration of {what}: stayed where it was")
            return False
        self.ex.retreat(role, way)
        return True

    def _way(self, target: np.ndarray, touching: str | None) -> np.ndarray | None:
        """Waypoints from where the robot is to the robot joints of ``target``, objects
        where the robot believes them: the joint-space line if no sample of it collides
        (:meth:`_line_validator`), else a path planned by RRTConnect in the leaf of the
        state the world is re-localized in (``execution.recovery.planning_time``), else None."""
        ex = self.ex
        q0 = ex.measured_configuration()
        q1 = q0.copy()
        robot = ex.scene.robot_slice()
        q1[robot] = target[robot]
        validator = self._line_validator(touching, q0)
        if validator.is_valid_path(np.array([q0, q1]), check_start=False):
            return np.array([q0, q1])
        from manipulation.planning.problem import PlanningProblem

        try:
            located = self._relocalize()
            loop = next(t for t in self.graph.out_transitions(located.state) if t.is_loop)
            qa = located.q
            qb = self.constraints.path(loop.name, qa).apply_explicit(np.concatenate([q1[robot], qa[robot.stop:]]))
            pp = PlanningProblem.of(dataclasses.replace(ex.scene, q_init=qa), ex.plan.seed, self.settings.planning_time)
            t0 = time.perf_counter()
            path = pp.connect(loop.name, qa, qb, self.settings.planning_time)
            ex.hold_still(time.perf_counter() - t0)  # the robot waits, still, for the planner
        except (ManipError, StopIteration):
            return None
        return path

    def _line_validator(self, touching: str | None, q0: np.ndarray, resting: tuple[str, ...] = ()):
        """A collision checker of the scene for joint-space lines from ``q0``: every pair
        of a held object left out (its pose in the configuration does not follow the
        hand), those of ``touching`` with the robot's bodies, those of ``resting`` with
        what is not the robot (an object where it was last estimated, on its support
        give or take the estimate's error), and those already in contact at ``q0`` (a box
        leaning on the open fingers: the move is away from it)."""
        from manipulation.planning.validation.segment import SegmentValidator

        ex = self.ex
        if self._validator is None:
            self._validator = SegmentValidator(ex.scene, ex.scene.problem.planner.collision_step)
            self._active = np.asarray(self._validator.checker.gdata.activeCollisionPairs, dtype=bool).copy()
        v = self._validator
        active = self._active.copy()
        owners, kind = ex.scene.geometry_owner, ex.scene.owner_kind
        skipped = {grip.obj for grip in ex.grips.values()}
        for k, p in enumerate(ex.scene.geom.collisionPairs):
            a, b = owners[p.first], owners[p.second]
            robot_pair = "robot" in (kind.get(a), kind.get(b))
            if a in skipped or b in skipped or (touching in (a, b) and robot_pair) \
                    or ((a in resting or b in resting) and not robot_pair):
                active[k] = False
        v.checker.set_active_pairs(active)
        in_contact = {(c.geometry_a, c.geometry_b) for c in v.checker.contacts(q0)}
        names = [g.name for g in ex.scene.geom.geometryObjects]
        for k, p in enumerate(ex.scene.geom.collisionPairs):
            if (names[p.first], names[p.second]) in in_contact or (names[p.second], names[p.first]) in in_contact:
                active[k] = False
        v.checker.set_active_pairs(active)
        return v

    def _give_up(self, record: RecoveryRecord, role: SegmentRole, outcome: str, reason: str, message: str) -> None:
        record.outcome, record.added_s = outcome, self.ex.t - record.t
        raise RecoveryStop(Failure(role.index, role.transition, None, reason,
                                   f"segment {role.index} ('{role.transition}', {role.kind}): {message}."))

    @property
    def graph(self):
        if self._graph is None:
            from manipulation.graph import compile_graph

            self._graph = compile_graph(self.ex.scene)
        return self._graph

    @property
    def constraints(self) -> GraphConstraints:
        if self._constraints is None:
            self._constraints = GraphConstraints.of(self.ex.scene, self.graph)
        return self._constraints

    def _look(self, doubtful: set[str]) -> list[str]:
        """Watch every object not held with fresh filters (module docstring, 2.) until each
        is seen at rest; the doubtful ones not seen so."""
        ex = self.ex
        held = {grip.obj for grip in ex.grips.values()}
        watched = tuple(o for o in ex.scene.objects if o not in held and ex.perception is not None
                        and ex.perception.can_see(o))
        for o in watched:
            ex.perception.start_tracking(o)
        still = {o: 0 for o in watched}  # consecutive frames that saw it where the previous one did
        last: dict = {}
        end = ex.t + self.settings.observe_time
        if ex.perception is not None:  # standing still: time to search every image for a small marker
            ex.perception.thorough = True
        try:
            self._watch_until_still(watched, still, last, end)
        finally:
            if ex.perception is not None:
                ex.perception.thorough = False
        seen = {o for o, n in still.items() if n >= OBSERVE_FRAMES}
        for o in seen:
            ex.belief[o] = ex.perception.estimates[o]
        return sorted(o for o in doubtful if o not in seen and o not in held)

    def _watch_until_still(self, watched: tuple[str, ...], still: dict, last: dict, end: float) -> None:
        """Look at ``watched`` until each is seen at rest :data:`OBSERVE_FRAMES` frames in a
        row (``still`` counts them, ``last`` keeps the pose of the frame before) or ``end``."""
        ex = self.ex
        while watched and ex.t < end and min(still.values()) < OBSERVE_FRAMES:
            before = ex.perception.stats.frames
            try:
                ex.observe(watched)
            except MarkerLost:
                for o in watched:
                    if ex.perception.sources.get(o) != "vision":
                        ex.perception.start_tracking(o)
            if ex.perception.stats.frames > before:
                for o in watched:
                    if ex.perception.sources.get(o) == "vision":
                        seen = ex.perception.estimates[o]
                        at_rest = o in last and not outside(pose_error(seen, last[o]), REST)
                        still[o], last[o] = (still[o] + 1 if at_rest else 0), seen
            ex.hold_still(ex.dt)

    def _replan(self, q: np.ndarray, attempt: int, record: RecoveryRecord):
        """(plan or None, planning wall time, why it failed): up to :data:`PLAN_TRIES`
        seeds within one ``planning_time`` budget (a sequence planner that fails fast
        from an unusual start often succeeds with another seed); the last without
        ``planner.security_margin`` (a disturbed world may leave the robot only a folded
        posture, whose own links pass closer than the margin: a plan that passes close
        beats stopping; ``record.notes`` says so)."""
        from manipulation.planning.planner import plan as run_planner

        scene = dataclasses.replace(self.ex.scene, q_init=q)
        margin = scene.problem.planner.security_margin
        t0 = time.perf_counter()
        error = ""
        for k in range(PLAN_TRIES):
            left = self.settings.planning_time - (time.perf_counter() - t0)
            if left <= 0:
                break
            close = k == PLAN_TRIES - 1 and margin > 0
            try:
                seed = self.ex.plan.seed + attempt + k * (self.settings.max_attempts + 1)  # unique per (attempt, try)
                plan = run_planner(scene.with_planner_settings(security_margin=0.0) if close else scene,
                                   self.ex.plan.planner, seed, left)
                if close:
                    record.notes.append(f"planned without planner.security_margin ({margin:g} m): "
                                        f"{k} tries with it failed")
                return plan, time.perf_counter() - t0, ""
            except ManipError as e:
                error = f"replanning failed ({k + 1} seeds in {time.perf_counter() - t0:.1f} s): {str(e).rstrip('.')}"
        return None, time.perf_counter() - t0, error
