r"""The ``sequence`` planner, in the spirit of HPP's StatesPathFinder.

1. **State sequences.** Paths from the start state to the goal state in the graph of
   main states (edges: the grasp and release waypoint transitions), shortest first,
   keeping those that move every object whose goal pose differs from its start.
2. **Waypoints.** For one sequence, the waypoint configurations of every transition
   are solved in order, consecutive ones sharing their leaf: each is projected on its
   waypoint state intersected with the leaf of the sub-transition that reaches it,
   through the previous one. A release is solved from its ``intersec`` waypoint (the
   object on the support, in the gripper) with the object's placement fixed: the goal
   pose for the object's last release, a sampled placement near it otherwise; its other
   waypoints follow from that one (preplace on the same grasp leaf, pregrasp on the same
   placement leaf). The grasp of a symmetric handle keeps its free rotation from the
   pick to the release (the same transfer leaf).
3. **Motions.** Between consecutive waypoints the path lies in one leaf: the straight
   move when it is valid, else RRTConnect in the leaf (``leaf_rrt.py``), shortened.
4. **Backtracking.** A failed waypoint or motion re-draws the transition (a new guess,
   a new placement) a few times, then backs up to the previous transition.
5. **Rounds.** The sequences share the search in rounds, as iterative deepening does:
   round :math:`r` gives each sequence of at most :math:`L_0 + 2r` transitions
   (:math:`L_0` the shortest) :math:`B \cdot 2^r` attempts of a waypoint transition,
   each sequence starting afresh with new draws. The depth-first search of one
   sequence grows exponentially with its length when a late step is hard or impossible
   (a magnet that must pick a sphere up from the ground, which the arm holding its
   cylinder cannot bring that low), so a sequence that is searched to its end before
   the next starts can take the whole time limit from a feasible sequence one grasp
   longer. A budget counted in attempts, not seconds, keeps "same seed, same plan".
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.graph import Grasp, Placement, Transition
from manipulation.planning.plan_file import Segment
from manipulation.planning.problem import PlanningProblem
from manipulation.planning.validation.visibility import WaypointVisibility

PICK_ATTEMPTS = 25
RELEASE_ATTEMPTS = 8
UNREACHABLE_AFTER = 8  # attempts of a step that all fail its first projection before giving it up
TRANSIT_BUDGET = 3.0  # s of RRTConnect per long motion
SHORT_BUDGET = 0.5  # s of RRTConnect per approach / lift motion
GUESS_SPREAD = 4  # attempts before a waypoint's guess is drawn anywhere in the bounds
ROUND_BUDGET = 64  # attempts of a waypoint transition each sequence gets in the first round


class _Blocked(Exception):
    """A goal placement is taken by a body that does not move before it: the sequence
    cannot succeed."""


class _OutOfBudget(Exception):
    """The sequence used its round's attempts (:func:`plan_sequence`)."""


@dataclass(frozen=True)
class _Piece:
    """A segment of the plan being built: ``pending`` when it holds only its two ends
    (a long motion planned at the end), ``step`` the step that chose them."""

    segment: Segment
    step: int
    pending: bool


@dataclass(frozen=True)
class Step:
    """One waypoint transition of a sequence, with what its release places where."""

    transition: Transition
    obj: str
    final_release: bool
    final_grasp: bool = False  # a grasp the sequence keeps to its end (the goal state holds it)


def state_sequences(pp: PlanningProblem, max_length: int) -> Iterator[list[Step]]:
    """Sequences of waypoint transitions from the start state to the goal state, shortest
    first, that grasp every object to be moved and move none twice in a row."""
    graph = pp.graph
    edges = {s.name: [t for t in graph.out_transitions(s.name) if t.is_waypoint_transition and t.level_set is None
                      and t.weight > 0 and not t.name.endswith("_ls")]
             for s in graph.main_states}
    must_move = _objects_to_move(pp)
    must_regrasp = _grasps_to_redo(pp)
    queue: deque[tuple[str, tuple[Transition, ...]]] = deque([(pp.start_state, ())])
    while queue:
        state, seq = queue.popleft()
        if state == pp.goal_state and _moves_all(pp, seq, must_move) and _regrasps_all(seq, must_regrasp):
            yield _steps(pp, seq)
        if len(seq) >= max_length:
            continue
        for t in edges.get(state, ()):
            if seq and _same_object_again(pp, seq, t) and tuple(t.grasp) not in must_regrasp:
                continue
            queue.append((t.target, seq + (t,)))


def _object_of(pp: PlanningProblem, t: Transition) -> str:
    return pp.scene.handles[t.grasp[1]].object


def _objects_to_move(pp: PlanningProblem) -> set[str]:
    """Objects whose goal pose differs from their start and that the goal state does not
    hold: each must be released on the way (a held one goes there with its grippers in
    the final transfer)."""
    held = {pp.scene.handles[h].object for _, h in pp.graph.state(pp.goal_state).grasps}
    out = set()
    for o in pp.scene.goal_objects:
        if o in held:
            continue
        i = pp.scene.objects[o].idx_q
        if pin.distance(pp.model, pp.q_start, _with_object(pp.q_start, pp.q_goal, i)) > 1e-3:
            out.add(o)
    return out


def _grasps_to_redo(pp: PlanningProblem) -> set[tuple[str, str]]:
    """Grasps that the start and the goal state both hold with the handle at two poses in
    its gripper (a symmetric handle turned about its free axis: a placard spun about its
    pole): no motion of the state changes that pose, so the sequence must let go of the
    grasp and take it again."""
    start = set(pp.graph.state(pp.start_state).grasps)
    out = set()
    both = [gh for gh in pp.graph.state(pp.goal_state).grasps if gh in start]
    data = pp.model.createData() if both else None  # a tenth of a millisecond: only when needed
    for g, h in both:
        gripper, handle = pp.scene.grippers[g].frame_id, pp.scene.handles[h].frame_id
        poses = []
        for q in (pp.q_start, pp.q_goal):
            pin.framesForwardKinematics(pp.model, data, q)
            poses.append(data.oMf[gripper].actInv(data.oMf[handle]))
        if np.max(np.abs(pin.log6(poses[0].actInv(poses[1])).vector)) > 1e-3:
            out.add((g, h))
    return out


def _regrasps_all(seq: tuple[Transition, ...], must_regrasp: set[tuple[str, str]]) -> bool:
    """Whether each grasp of ``must_regrasp`` is taken in ``seq`` and kept to its end."""
    last: dict[tuple[str, str], str] = {}
    for t in seq:
        last[tuple(t.grasp)] = t.direction
    return all(last.get(g) == "grasp" for g in must_regrasp)


def _with_object(q: np.ndarray, source: np.ndarray, i: int) -> np.ndarray:
    out = q.copy()
    out[i:i + 7] = source[i:i + 7]
    return out


def _moves_all(pp: PlanningProblem, seq: tuple[Transition, ...], must_move: set[str]) -> bool:
    released = {_object_of(pp, t) for t in seq if t.direction == "release"}
    return must_move <= released


def _same_object_again(pp: PlanningProblem, seq: tuple[Transition, ...], t: Transition) -> bool:
    """A grasp of the object just released by the same gripper undoes nothing useful
    (but for a grasp to be taken again at another pose, :func:`_grasps_to_redo`)."""
    last = seq[-1]
    return last.direction == "release" and t.direction == "grasp" and last.grasp == t.grasp


def _steps(pp: PlanningProblem, seq: tuple[Transition, ...]) -> list[Step]:
    out = []
    for k, t in enumerate(seq):
        o = _object_of(pp, t)
        later = any(_object_of(pp, u) == o and u.direction == "release" for u in seq[k + 1:])
        kept = t.direction == "grasp" and not any(u.direction == "release" and u.grasp == t.grasp for u in seq[k + 1:])
        out.append(Step(t, o, t.direction == "release" and not later, kept))
    return out


# ---------------------------------------------------------------------------- solving
class SequenceSolver:
    """Depth-first solution of one sequence, with backtracking (module docstring)."""

    def __init__(self, pp: PlanningProblem, progress=None) -> None:
        self.pp = pp
        self.progress = progress
        self.graph = pp.graph
        self.gc = pp.constraints
        self.visibility = WaypointVisibility(pp.scene, pp.graph, pp.diagnostics)
        self._anchors_solved = 0
        self._firsts_solved = 0
        self._robot: str | None = None
        self._attempts_left: float = np.inf
        self.cut = False  # the last :meth:`solve` ran out of its attempts
        # per sequence (its transitions), the final releases whose goal placement is known
        # free (None: one is taken for good), found once for every round (_free_goals)
        self._free_goals: dict[tuple[str, ...], tuple[Step, ...] | None] = {}
        self._settled: tuple[Step, ...] = ()

    def solve(self, steps: list[Step], attempts: float = np.inf) -> list[Segment] | None:
        """The plan along ``steps`` within ``attempts`` waypoint-transition attempts, or
        ``None`` (then :attr:`cut` says whether it only ran out of attempts)."""
        self._attempts_left = attempts
        self.cut = False
        key = tuple(step.transition.name for step in steps)
        if key not in self._free_goals:
            self._free_goals[key] = self._free_goals_of(steps)
        settled = self._free_goals[key]
        if settled is None:
            return None
        self._settled = settled
        try:
            segments, _ = self._solve_from(steps, 0, self.pp.q_start, [])
        except _Blocked:
            return None
        except _OutOfBudget:
            self.cut = True
            return None
        return segments

    def _solve_from(self, steps: list[Step], k: int, q: np.ndarray, done: list[_Piece]) -> tuple[list[Segment] | None, int]:
        """``(segments, k_failed)``: the whole plan from step ``k`` on, or ``None`` and the
        step to back up to (a long motion that failed sends the search back to the step
        that chose its ends)."""
        pp = self.pp
        if k == len(steps):
            return self._plan_long_motions(done)
        step = steps[k]
        attempts = PICK_ATTEMPTS if step.transition.direction == "grasp" else RELEASE_ATTEMPTS
        anchors_before, firsts_before = self._anchors_solved, self._firsts_solved
        for attempt in range(attempts):
            if attempt >= UNREACHABLE_AFTER and self._firsts_solved == firsts_before and self._anchors_solved == anchors_before:
                break  # no attempt even reached the first waypoint: the handle is out of reach from here
            pp.check_time()
            if self._attempts_left <= 0:
                raise _OutOfBudget()
            self._attempts_left -= 1
            pp.diagnostics.iterations += 1
            pp.diagnostics.tried[step.transition.name] += 1
            if self.progress is not None:
                self.progress(pp.diagnostics)
            crossed = self.cross(step, q, attempt)
            if crossed is None:
                continue
            pp.diagnostics.reached(step.transition.target, k + 1)
            pp.diagnostics.nodes += len(crossed)
            pieces = [_Piece(seg, k, pending) for seg, pending in crossed]
            result, failed = self._solve_from(steps, k + 1, crossed[-1][0].waypoints[-1], done + pieces)
            if result is not None:
                return result, -1
            if failed < k:
                return None, failed
        if step.final_release and self._places(step) and self._anchors_solved == anchors_before and self._fixed_grasp(step):
            # no attempt reached the goal placement (the projection failed, collisions
            # aside), and nothing an earlier step chose changes that: the grasp is full
            raise _Blocked()
        return None, k - 1

    def _free_goals_of(self, steps: list[Step]) -> tuple[Step, ...] | None:
        """The final releases of ``steps`` whose goal placement is free whatever the search
        does before them, or ``None`` when one is taken by a body that stays where it is
        until then: the environment, or an object lying still at its start pose that no
        earlier step moves (the other sphere on the goal of the one a short sequence moves
        first). The search would find that out at the release, after crossing every step
        before it, and in every round; a placement free here is free at the release when
        every other object lies still and no earlier step moves one (nothing can come in
        its way), and the release does not check it again."""
        pp = self.pp
        start = self.graph.state(pp.start_state)
        still = {o for o in pp.scene.objects if pp.lies_still(start, o)}
        moved: set[str] = set()
        free = []
        for step in steps:
            subs = [self.graph.transition(n) for n in step.transition.chain]
            if step.final_release and step.obj in pp.scene.goal_objects and self._anchor(step, subs) is not None:
                placed = _with_object(pp.q_start, pp.q_goal, pp.scene.objects[step.obj].idx_q)
                blockers = self._blockers(step.obj, placed)
                if any(b not in pp.scene.objects or (b in still and b not in moved) for b in blockers):
                    pp.diagnostics.collision_failures[f"place {step.obj}"] += 1
                    return None
                if not blockers and moved <= {step.obj} and still >= set(pp.scene.objects) - {step.obj}:
                    free.append(step)
            moved.add(step.obj)
        return tuple(free)

    def _places(self, step: Step) -> bool:
        """Whether ``step`` lets its object go onto a support (a placement it must reach),
        rather than leaving it to another gripper (a sphere left on a magnet): only the
        former has a goal placement that can be found out of reach."""
        return any(isinstance(c, Placement) and c.object == step.obj for c in self.graph.state(step.transition.target).constraints)

    def _fixed_grasp(self, step: Step) -> bool:
        return all(self.pp.scene.handles[step.transition.grasp[1]].mask)

    def _plan_long_motions(self, pieces: list[_Piece]) -> tuple[list[Segment] | None, int]:
        """Plan the transit and transfer motions left as their two ends (the cheap parts
        of every step were solved first, as StatesPathFinder solves the waypoints first)."""
        pp = self.pp
        out = []
        for piece in pieces:
            seg = piece.segment
            if piece.pending:
                path = pp.connect(seg.transition, seg.waypoints[0], seg.waypoints[1], TRANSIT_BUDGET)
                if path is None:
                    return None, piece.step
                seg = seg.with_path(path)
            out.append(seg)
        # with no step before it, nothing could be re-drawn if it failed: the whole time left
        budget = TRANSIT_BUDGET if pieces else pp.time_left()
        final = self._to_goal(out[-1].waypoints[-1] if out else pp.q_start, budget)
        if final is None:
            return None, pieces[-1].step if pieces else -1
        return out + final, -1

    # -- one waypoint transition ----------------------------------------------------------
    def cross(self, step: Step, q: np.ndarray, attempt: int) -> list[tuple[Segment, bool]] | None:
        t = step.transition
        gripper = self.pp.scene.grippers[t.grasp[0]]
        # an object's gripper moves with whatever holds the object: any robot may have to move
        self._robot = None if gripper.on_object else gripper.robot
        subs = [self.graph.transition(n) for n in t.chain]
        waypoints = self._release_waypoints(step, subs, q, attempt) if t.direction == "release" \
            else self._forward_waypoints(subs, q, attempt, self._goal_rotation(step))
        if waypoints is None or not all(self.visibility.accepts(e.target, qi) for e, qi in zip(subs, waypoints)):
            return None
        return self._motions(subs, [q] + waypoints)

    def _guess(self, q: np.ndarray, attempt: int) -> np.ndarray:
        """Where a waypoint's projection starts when the current configuration did not do:
        the joints of the robot whose gripper the step uses drawn at random, the other
        robots kept where earlier steps left them. For a robot that keeps its balance,
        early attempts draw near ``q`` (a fraction ``attempt / GUESS_SPREAD`` of the way
        to a uniform draw), as a waypoint near where the robot is makes a short motion to
        it: a long one through its closed-chain leaf (feet that stay put) costs seconds
        of planning. Any other robot draws uniformly from the first: its motions are
        cheap, and the spread of the guesses is what finds a waypoint in a cluttered
        place (dual_arm_handover's seed 6 found none with nearby guesses)."""
        far = self.pp.random_robot(q, self._robot)
        if self._robot not in self.pp.scene.balance:
            return far
        return pin.interpolate(self.pp.model, q, far, min(1.0, attempt / GUESS_SPREAD))

    def _goal_rotation(self, step: Step) -> tuple[str, np.ndarray] | None:
        """The grasp complement (numerical name) of a symmetric handle that ``step``
        grasps and the goal state still holds, with a goal pose for its object, and the
        goal configuration: the rotation the goal gives the object in the gripper must be
        the one grasped (a sphere on a magnet), since no later transition can turn it there."""
        t, pp = step.transition, self.pp
        if not step.final_grasp or step.obj not in pp.scene.goal_objects or tuple(t.grasp) not in pp.graph.state(pp.goal_state).grasps:
            return None
        if pp.scene.handles[t.grasp[1]].is_partial:
            return complement_name(t), pp.q_goal
        return None

    def _forward_waypoints(self, subs: list[Transition], q: np.ndarray, attempt: int,
                           rotation: tuple[str, np.ndarray] | None = None) -> list[np.ndarray] | None:
        """Waypoints of the chain's targets, each on the leaf through the previous one;
        with ``rotation`` (a grasp complement's name, a configuration), the pregrasp takes
        that complement from that configuration."""
        pp = self.pp
        out, previous = [], q
        for i, e in enumerate(subs):
            if i == 0 and rotation is not None and len(subs) > 1:
                cs = self.gc.waypoint(e.target, subs[1].name, previous, fixed={rotation[0]: rotation[1]})
            else:
                cs = pp.leaf_set(e.name, previous, target=True)
            if cs.is_satisfied(previous):
                out.append(previous.copy())
                continue
            guess = previous if i > 0 or attempt == 0 else self._guess(previous, attempt)
            if i == 0 and not pp.reachable(e.name, previous):
                pp.diagnostics.projection_failures[e.name] += 1  # what the projection would have found
                return None
            qi = pp.project(cs, guess, e.name)
            if qi is None:
                return None
            if i == 0:
                self._firsts_solved += 1
            out.append(qi)
            previous = qi
        return out

    def _release_waypoints(self, step: Step, subs: list[Transition], q: np.ndarray, attempt: int) -> list[np.ndarray] | None:
        """Waypoints of a release, solved from the one where the object lies on its
        support in the gripper (placement fixed), then backwards and forwards."""
        pp = self.pp
        anchor = self._anchor(step, subs)
        if anchor is None:
            return self._forward_waypoints(subs, q, attempt)
        placed = self._placement_source(step, q, attempt)
        if placed is None:
            return None
        if not any(step is s for s in self._settled) and self._placement_blocked(step.obj, placed):
            if step.final_release:
                # the goal pose is taken by a body that stays put during this release: no
                # other attempt of this step can do better, the sequence is hopeless
                raise _Blocked()
            return None
        e = subs[anchor]
        state = e.target
        grasp = next(c for c in self.graph.state(state).constraints if isinstance(c, Grasp) and c.handle == step.transition.grasp[1])
        guess = q if attempt == 0 else self._guess(q, attempt)
        guess = _with_object(guess, placed, pp.scene.objects[step.obj].idx_q)
        # the placement fixes the object where ``placed`` has it: a gripper that cannot get
        # there is found out without the projection
        if pp.on_environment(self.graph.state(state), step.obj) and not pp.grasp_reachable(grasp, placed):
            pp.diagnostics.projection_failures[e.name] += 1
            return None
        # every grasp keeps the rotation a symmetric handle has in its gripper now (the
        # transfer's leaf): also those of objects riding on the released one (a magnet's)
        kept = {c.name: q for c in self.graph.state(state).constraints if isinstance(c, Grasp) and not all(c.mask)}
        cs = self.gc.waypoint(state, fixed={**kept, f"place_{step.obj}": placed, grasp.name: q}, first=f"place_{step.obj}")
        r = cs.project(guess)
        if not r.success:
            pp.diagnostics.projection_failures[e.name] += 1
            return None
        # reachable: what collides may be a body an earlier step placed (another arm)
        self._anchors_solved += 1
        if not pp.validator_for(e.name).is_free(r.q):
            pp.diagnostics.collision_failures[e.name] += 1
            return None
        q_anchor = r.q
        out: list[np.ndarray | None] = [None] * len(subs)
        out[anchor] = q_anchor
        for i in range(anchor - 1, -1, -1):  # backwards: on the leaf of the sub-transition that leaves it
            cs = self.gc.waypoint(subs[i].target, subs[i + 1].name, out[i + 1])
            qi = out[i + 1] if cs.is_satisfied(out[i + 1]) else pp.project(cs, out[i + 1], subs[i].name)
            if qi is None:
                return None
            out[i] = qi
        previous = q_anchor
        for i in range(anchor + 1, len(subs)):
            cs = pp.leaf_set(subs[i].name, previous, target=True)
            qi = previous.copy() if cs.is_satisfied(previous) else pp.project(cs, previous, subs[i].name)
            if qi is None:
                return None
            out[i] = qi
            previous = qi
        # the transfer reaches the first waypoint on the grasp leaf of the current configuration
        if not pp.leaf_set(subs[0].name, q).is_satisfied(out[0], 10 * pp.settings.error_threshold):
            pp.diagnostics.projection_failures[subs[0].name] += 1
            return None
        return out  # type: ignore[return-value]

    def _anchor(self, step: Step, subs: list[Transition]) -> int | None:
        """Index of the sub-transition reaching the state where the released object is
        both placed and grasped (HPP's ``intersec``)."""
        for i, e in enumerate(subs[:-1]):
            cons = self.graph.state(e.target).constraints
            if any(isinstance(c, Placement) and c.object == step.obj for c in cons) and \
                    any(isinstance(c, Grasp) and c.handle == step.transition.grasp[1] for c in cons):
                return i
        return None

    def _placement_source(self, step: Step, q: np.ndarray, attempt: int) -> np.ndarray | None:
        """A configuration with the released object where it is to be placed: its goal pose
        on its last release, otherwise a placement drawn near where it is."""
        pp = self.pp
        i = pp.scene.objects[step.obj].idx_q
        if step.final_release and step.obj in pp.scene.goal_objects:
            return _with_object(q, pp.q_goal, i)
        guess = q.copy()
        radius = 0.25
        guess[i:i + 2] += pp.rng.uniform(-radius, radius, 2)
        yaw = pp.rng.uniform(-np.pi, np.pi)
        guess[i + 3:i + 7] = [0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]
        target_state = self.graph.state(step.transition.target).name
        r = self.gc.state(target_state).project(guess)
        if not r.success or self._blocks_a_goal(step.obj, r.q):
            return None
        return r.q

    def _placement_blocked(self, obj: str, q: np.ndarray) -> bool:
        """Whether ``obj`` placed as in ``q`` collides with a body other than a robot."""
        if self._blockers(obj, q):
            self.pp.diagnostics.collision_failures[f"place {obj}"] += 1
            return True
        return False

    def _blockers(self, obj: str, q: np.ndarray) -> set[str]:
        """The bodies other than robots that ``obj`` placed as in ``q`` collides with."""
        scene = self.pp.scene
        out: set[str] = set()
        for c in self.pp.validator.checker.contacts(q):
            owners = {c.owner_a, c.owner_b}
            if obj in owners and not any(scene.owner_kind.get(o) == "robot" for o in owners):
                out |= (owners - {obj}) or {obj}
        return out

    def _blocks_a_goal(self, obj: str, q: np.ndarray) -> bool:
        """Whether ``obj`` placed in ``q`` sits where another object must go."""
        pp = self.pp
        p = q[pp.scene.objects[obj].idx_q:][:3]
        for o in pp.scene.goal_objects:
            if o == obj:
                continue
            g = pp.q_goal[pp.scene.objects[o].idx_q:][:3]
            if np.linalg.norm(p[:2] - g[:2]) < 2.5 * _object_radius(pp, o) + 0.02:
                return True
        return False

    # -- motions ---------------------------------------------------------------------------
    def _motions(self, subs: list[Transition], qs: list[np.ndarray]) -> list[tuple[Segment, bool]] | None:
        """One segment per sub-transition: the first (transit or transfer) may need a
        planner, the approach and lift moves are short."""
        pp = self.pp
        segments = []
        for i, e in enumerate(subs):
            qa, qb = qs[i], qs[i + 1]
            pending = False
            if pin.distance(pp.model, qa, qb) < 1e-9:
                path = qa[None, :].copy()
            elif i == 0:
                # the transit or transfer: planned once every waypoint of the sequence is
                # solved; only its ends are checked now (on one leaf)
                if not pp.leaf_set(e.name, qa).is_satisfied(qb, 10 * pp.settings.error_threshold):
                    pp.diagnostics.projection_failures[e.name] += 1
                    return None
                # its ends must keep the margin it keeps, with the room a sample needs
                # (segment.py): otherwise no path exists, and its planning budget is lost
                sampler = pp.validator_for(e.name).sampler
                if not (sampler.is_collision_free(qa) and sampler.is_collision_free(qb)):
                    pp.diagnostics.collision_failures[e.name] += 1
                    return None
                path, pending = np.array([qa, qb]), True
            else:
                path = pp.connect(e.name, qa, qb, SHORT_BUDGET)
                if path is None:
                    return None
            segments.append((Segment(e.name, e.source, e.target, path, np.zeros(len(path))), pending))
        return segments

    def _to_goal(self, q: np.ndarray, budget: float) -> list[Segment] | None:
        """The last transit to the robots' goal joints when the goal gives them."""
        pp = self.pp
        if not pp.scene.goal_configures_robots:
            return [] if pp.goal_reached(q) else None
        loop = next((t for t in self.graph.out_transitions(pp.goal_state) if t.is_loop), None)
        if loop is None:
            return None
        target = q.copy()
        r = pp.scene.robot_slice()
        target[r] = pp.q_goal[r]
        # what the grippers hold goes with them
        target = pp.constraints.path(loop.name, q).apply_explicit(target)
        if not pp.validator_for(loop.name).is_free(target):
            return None
        path = pp.connect(loop.name, q, target, budget)
        if path is None or not pp.goal_reached(path[-1]):
            return None
        return [Segment(loop.name, loop.source, loop.target, path, np.zeros(len(path)))]


def complement_name(t: Transition) -> str:
    """The numerical name of the complement of the grasp that ``t`` takes or lets go."""
    return f"{t.grasp[0]} grasps {t.grasp[1]}/complement"


def _object_radius(pp: PlanningProblem, obj: str) -> float:
    j = pp.scene.objects[obj].joint_id
    radii = [go.geometry.aabb_radius for go in pp.scene.geom.geometryObjects if go.parentJoint == j]
    return float(max(radii, default=0.05))


def plan_sequence(pp: PlanningProblem, progress=None) -> list[Segment]:
    """Segments from the start to the goal, searched in rounds (module docstring); raises
    ``Timeout`` (the caller reports it), or ``PlanningFailed`` once a round has searched
    every sequence to its end without a plan."""
    solver = SequenceSolver(pp, progress)
    max_length = 4 * max(1, len(pp.scene.objects)) + 2
    sequences = _Sequences(state_sequences(pp, max_length))
    for r in itertools.count():
        complete = sequences.up_to(sequences.shortest + 2 * r)
        cut = False
        # a sequence found blocked is tried again: the test is a cheap heuristic (a few
        # projections that failed), and a later round's draws may pass it
        for steps in sequences.found:
            segments = solver.solve(steps, ROUND_BUDGET << r)
            if segments is not None:
                return segments
            cut = cut or solver.cut
        if complete and not cut:
            break
    raise pp.failed(f"no sequence of at most {max_length} grasps and releases led to the goal ({len(sequences.found)} tried)")


class _Sequences:
    """The state sequences of a search, shortest first, drawn from their generator as
    the rounds admit longer ones."""

    def __init__(self, source: Iterator[list[Step]]) -> None:
        self._source = source
        self._next = next(source, None)
        self.shortest = len(self._next) if self._next is not None else 0
        self.found: list[list[Step]] = []

    def up_to(self, length: int) -> bool:
        """Extend :attr:`found` with the sequences of at most ``length`` transitions;
        whether every sequence has been found."""
        while self._next is not None and len(self._next) <= length:
            self.found.append(self._next)
            self._next = next(self._source, None)
        return self._next is None
