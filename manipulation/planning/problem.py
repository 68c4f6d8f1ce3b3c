"""What both planners share: the graph and its constraint sets, the validator, the start
and goal (checked and named when wrong), the deadline, and motions inside one leaf
(straight first, then RRTConnect: OMPL's or the built-in one, then shortcuts)."""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.constraints import ConstraintSet
from manipulation.errors import ManipError, PlanningFailed
from manipulation.graph import ConstraintGraph, Fixed, Grasp, Placement, PlacementComplement, PreGrasp, compile_graph
from manipulation.graph.checks import grasps_at
from manipulation.planning.validation.clearance import MarginViews, is_grasp_contact
from manipulation.planning.leaves.closed_chain import closed_chain_iterations, lazy_straight, lazy_validator, plan_in_closed_chain_leaf, rigid_drift
from manipulation.planning.diagnostics import Diagnostics
from manipulation.planning.leaves.base import LeafMotion
from manipulation.planning.numerical import GraphConstraints
from manipulation.planning.leaves.builtin import plan_in_reduced_leaf
from manipulation.planning.leaves.ompl import plan_in_reduced_leaf_ompl
from manipulation.planning.leaves.shortcut import shortcut
from manipulation.planning.validation.segment import ContinuousValidator, SegmentValidator, with_convex_hulls
from manipulation.scene import Scene
from manipulation.scene.roots import sample_roots
from manipulation.scene.stacking import resting_contact

STATE_TOLERANCE = 1e-3
"""How far (configuration distance) the init or goal may be from its state: an object
resting exactly on a surface is 0.1 mm (the placement margin) off the placement."""


class BadStartOrGoal(ManipError):
    """The init or goal configuration is in collision or in no state of the graph."""

    exit_code = 2


class Timeout(Exception):
    """The deadline passed (turned into :class:`PlanningFailed` with the diagnostic)."""


@dataclass
class _Checking:
    """One way of checking a scene's paths (exact shapes or convex hulls): the validator,
    its views keeping the security margin, and whether the transitions' views, rigid pairs
    and bounds are built yet (:meth:`PlanningProblem._warm_up`)."""

    validator: SegmentValidator
    views: MarginViews
    warm: bool = False


LEAF_SETS_KEPT = 512
"""Constraint sets of leaves a plan keeps for its next requests (:meth:`PlanningProblem.leaf_set`)."""

REACH_SLACK = 1e-3
"""m added to a gripper's reach before a waypoint is found out of it: the projection's
threshold lets the gripper frame miss its target by far less."""


@dataclass(frozen=True)
class Reach:
    r"""How far a gripper can get from its arm's base: the arm's joints from the world to
    the gripper are revolute or prismatic (a fixed base), so that the origin of the
    gripper's joint lies within ``span`` of ``anchor`` (the first joint's origin, fixed in
    the world) whatever the joints: the sum of the distances between consecutive joint
    origins (constant under a rotation) and of the prismatic joints' strokes. A grasp or
    pregrasp whose gripper frame must be farther cannot be projected, which this tells for
    a few flops where a failed projection costs a millisecond or more (a handle on the
    other arm's table)."""

    anchor: np.ndarray
    span: float
    wrist: pin.SE3  # the gripper frame in its joint's frame

    @classmethod
    def of(cls, model: pin.Model, frame_id: int) -> "Reach | None":
        """The reach of the gripper at frame ``frame_id``; ``None`` when a joint of its
        chain moves it unboundedly (a floating or planar root: a mobile or standing robot)."""
        frame = model.frames[frame_id]
        chain = [int(j) for j in model.supports[frame.parentJoint]][1:]
        if not chain:
            return None
        span = 0.0
        for k, j in enumerate(chain):
            kind = model.joints[j].shortname()
            if k > 0:
                span += float(np.linalg.norm(model.jointPlacements[j].translation))
            if kind.startswith("JointModelP") and not kind.startswith("JointModelPlanar"):  # prismatic: its stroke
                i = model.joints[j].idx_q
                span += float(max(abs(model.lowerPositionLimit[i]), abs(model.upperPositionLimit[i])))
            elif not kind.startswith(("JointModelR", "JointModelSpherical")):
                return None
        return cls(model.jointPlacements[chain[0]].translation.copy(), span, frame.placement)

    def reaches(self, target: pin.SE3, full: bool, slack: float = 0.0) -> bool:
        """Whether the gripper frame can be at ``target``: its joint's origin is then at a
        known point when the whole pose is given (``full``); otherwise the frame's origin
        must be within ``slack`` of the target's, a wrist's length farther."""
        if full:
            return float(np.linalg.norm((target * self.wrist.inverse()).translation - self.anchor)) <= self.span + REACH_SLACK
        reach = self.span + float(np.linalg.norm(self.wrist.translation)) + slack
        return float(np.linalg.norm(target.translation - self.anchor)) <= reach + REACH_SLACK


@dataclass(frozen=True)
class _Setup:
    """What a plan needs that depends on the scene only: the graph, its constraint sets
    (every shape built), the exact and the convex-hull checking. Built once per scene
    and shared by its plans, as HPP builds its graph once for many ``solve()`` calls:
    0.1-0.35 s per plan on the bundled problems, several times the solve itself on the
    small ones (and the margin views of each transition, 3 ms a plan on ur3_box_table).
    Sharing is safe: planners copy constraint sets before setting their
    right-hand sides, and validators keep no state between queries but counters."""

    graph: ConstraintGraph
    constraints: GraphConstraints
    exact: _Checking
    hulls: _Checking
    # per transition, the pairs its leaves keep rigid and their span (PlanningProblem.rigid_pairs)
    rigid: dict[str, tuple[frozenset[int], float]] = field(default_factory=dict)
    joints_of_pairs: list[tuple[int, int]] = field(default_factory=list)
    # per gripper, its reach (None: a mobile base); per transition, the grasps to test (PlanningProblem.reachable)
    reach: dict[str, Reach | None] = field(default_factory=dict)
    reach_tests: dict[str, tuple] = field(default_factory=dict)

    @classmethod
    def of(cls, scene: Scene, graph: ConstraintGraph) -> "_Setup":
        gc = GraphConstraints.of(scene, graph)
        gc.warm_up()
        step = scene.problem.planner.collision_step
        exact, hulls = SegmentValidator(scene, step), ContinuousValidator(with_convex_hulls(scene), step)
        reach = {name: None if g.on_object else Reach.of(scene.model, g.frame_id) for name, g in scene.grippers.items()}
        return cls(graph, gc, *(_Checking(v, MarginViews(scene, graph, v)) for v in (exact, hulls)), reach=reach)


_SETUPS: dict[int, _Setup] = {}


def _setup_of(scene: Scene) -> _Setup:
    """The scene's :class:`_Setup`, built on its first plan (dropped with the scene)."""
    key = id(scene)
    if key not in _SETUPS:
        _SETUPS[key] = _Setup.of(scene, compile_graph(scene))
        weakref.finalize(scene, _SETUPS.pop, key, None)
    return _SETUPS[key]


@dataclass
class PlanningProblem:
    scene: Scene
    graph: ConstraintGraph
    constraints: GraphConstraints
    validator: SegmentValidator
    rng: np.random.Generator
    deadline: float
    q_start: np.ndarray
    start_state: str
    goal_state: str
    q_goal: np.ndarray
    margin_views: MarginViews  # the scene's, for ``validator`` (built once for every plan)
    diagnostics: Diagnostics = field(default_factory=Diagnostics)
    _rigid: dict[str, tuple[frozenset[int], float]] = field(default_factory=dict)
    _joints_of_pairs: list[tuple[int, int]] = field(default_factory=list)
    _reach: dict[str, Reach | None] = field(default_factory=dict)
    _reach_tests: dict[str, tuple] = field(default_factory=dict)
    _leaf_sets: dict[tuple[str, bool, bytes], ConstraintSet] = field(default_factory=dict)

    @classmethod
    def of(cls, scene: Scene, seed: int, timeout: float, graph: ConstraintGraph | None = None) -> "PlanningProblem":
        setup = _setup_of(scene) if graph is None else _Setup.of(scene, graph)
        graph, gc, exact = setup.graph, setup.constraints, setup.exact.validator
        _refuse_collisions(scene, exact)
        start_state, q_start = _state_of(scene, graph, gc, scene.q_init, "init", compare=None)
        compare = _goal_slots(scene)
        goal_state, q_goal = _state_of(scene, graph, gc, scene.q_goal, "goal", compare=compare)
        held = graph.state(start_state).grasps
        contacts = [c for c in exact.checker.contacts(q_start) if not is_grasp_contact(scene, held, c)]
        if contacts:
            raise BadStartOrGoal(_collision_message(exact, q_start, "init", contacts))
        # plan with convex hulls unless they make the start collide (a concave part in use)
        checking = setup.hulls if setup.hulls.validator.is_free(q_start) else setup.exact
        pp = cls(scene, graph, gc, checking.validator, np.random.default_rng(seed), time.monotonic() + timeout,
                 q_start, start_state, goal_state, q_goal, checking.views,
                 _rigid=setup.rigid, _joints_of_pairs=setup.joints_of_pairs, _reach=setup.reach,
                 _reach_tests=setup.reach_tests)
        if not checking.warm:
            pp._warm_up()
            checking.warm = True
        pp._refuse_start_within_margin()
        return pp

    def _warm_up(self) -> None:
        """Build what paths along each transition are checked with, once per scene, before
        the first plan's search (as HPP builds its path validations with the graph, before
        ``solve()``): the transition's view keeping the security margin (its own collision
        data), its rigid pairs, and the view's bounds for them. A plan's search then finds
        them built: on ur3_box_table their first building was a third of a plan's search.
        A closed chain's transition (two grippers on one object) also gets the view its lazy
        search checks with (``closed_chain.lazy_validator``): 8 ms of dual_arm_carry's first
        plan otherwise."""
        for t in self.graph.transitions:
            view = self.validator_for(t.name)
            rigid = self.rigid_pairs(t.name)
            if isinstance(view, ContinuousValidator):
                view.prepare(rigid)
                if self.rigid_span(t.name) > 0.0:
                    lazy_validator(view, rigid).prepare(rigid)

    def _refuse_start_within_margin(self) -> None:
        """The first motion from the init is a transit or transfer: it must start
        ``planner.security_margin`` clear, or no plan can leave the init."""
        loop = next((t for t in self.graph.out_transitions(self.start_state) if t.is_loop), None)
        short = self.validator_for(loop.name).closest_pair(self.q_start) if loop is not None else None
        if short is not None:
            pair, d = short
            raise BadStartOrGoal(
                f"the init configuration is closer than planner.security_margin ({self.settings.security_margin:g} m): "
                f"{pair} are {d:.3g} m apart, and transit and transfer motions keep that margin. Move the bodies apart "
                "in 'init', or lower planner.security_margin (0 turns it off).")

    @property
    def model(self) -> pin.Model:
        return self.scene.model

    @property
    def settings(self):
        return self.scene.problem.planner

    def time_left(self) -> float:
        return self.deadline - time.monotonic()

    def check_time(self) -> None:
        if time.monotonic() > self.deadline:
            raise Timeout()

    def failed(self, what: str) -> PlanningFailed:
        return PlanningFailed(f"{what}. {self.diagnostics.report()}")

    def random_robot(self, q: np.ndarray, robot: str | None = None) -> np.ndarray:
        """``q`` with the joints of ``robot`` (of every robot when ``None``) drawn uniformly
        in their bounds; objects and the other robots kept."""
        out = q.copy()
        roots = [r for name, r in self.scene.roots.items() if robot is None or name == robot]
        if robot is None:
            r = np.arange(self.scene.robot_slice().start, self.scene.robot_slice().stop)
        else:
            r = np.array([self.model.joints[self.model.getJointId(j)].idx_q for j in self.scene.robots[robot]], dtype=int)
        lo, hi = self.model.lowerPositionLimit[r], self.model.upperPositionLimit[r]
        out[r] = lo + self.rng.random(len(lo)) * (hi - lo)
        sample_roots(out, roots, self.model, self.rng)  # Lie groups: unit rotations, yaw in its range
        for i in (j.idx_q for j in self.model.joints[1:] if j.nq == 2 and j.nv == 1 and j.idx_q in r):
            angle = self.rng.uniform(-np.pi, np.pi)  # a continuous joint: (cos, sin) on the circle
            out[i:i + 2] = (np.cos(angle), np.sin(angle))
        legs = self._standing_slots(robot)
        out[legs] = q[legs]
        self._slide_stances(out, robot)
        return out

    def _slide_stances(self, q: np.ndarray, robot: str | None) -> None:
        """Move each robot standing on sliding feet, stance and all, to a random place of
        its floor: the root's x, y uniform in its bounds and a random turn about the
        vertical, its height and tilt (hence the feet flat on the floor) kept."""
        for name, info in self.scene.balance.items():
            if info.mode != "sliding_feet" or (robot is not None and name != robot):
                continue
            root = self.scene.roots[name]
            t = root.translation_slots
            M = pin.XYZQUATToSE3(q[root.idx_q:root.idx_q + 7])
            yaw = self.rng.uniform(-np.pi, np.pi)
            M.rotation = pin.utils.rotate("z", yaw) @ M.rotation
            lo, hi = self.model.lowerPositionLimit[t[:2]], self.model.upperPositionLimit[t[:2]]
            M.translation = np.array([*(lo + self.rng.random(2) * (hi - lo)), M.translation[2]])
            q[root.idx_q:root.idx_q + 7] = pin.SE3ToXYZQUAT(M)

    def _standing_slots(self, robot: str | None) -> np.ndarray:
        """Configuration slots of the joints that carry the feet of the standing robots
        (the root and the legs): a sample keeps them where they are, so that projecting
        it on the balance constraints starts from a stance and only bends the legs to
        follow the centre of mass (a uniform draw of the legs seldom projects back onto
        the feet's fixed poses)."""
        slots: list[int] = []
        for name, info in self.scene.balance.items():
            if robot is not None and name != robot:
                continue
            joints = {int(j) for f in info.foot_frames for j in self.model.supports[self.model.frames[f].parentJoint] if j}
            for j in sorted(joints):
                jm = self.model.joints[j]
                slots.extend(range(jm.idx_q, jm.idx_q + jm.nq))
        return np.array(slots, dtype=int)

    @property
    def yaw_bounds(self) -> dict[int, tuple[float, float]]:
        """First configuration slot of each planar root -> its yaw range."""
        return {r.idx_q: r.yaw for r in self.scene.roots.values() if r.kind == "planar"}

    def goal_reached(self, q: np.ndarray) -> bool:
        slots = _goal_slots(self.scene)
        return _moved(self.scene, self.q_goal, q, slots) <= STATE_TOLERANCE

    # -- motions inside one leaf ---------------------------------------------------------
    def connect(self, transition: str, qa: np.ndarray, qb: np.ndarray, plan_budget: float = 0.0,
                closed_chains: bool = True, leaf: ConstraintSet | None = None) -> np.ndarray | None:
        """Waypoints of a valid path along ``transition`` from ``qa`` to ``qb`` (``qb`` on
        the leaf through ``qa``): the straight move if valid, else (``plan_budget`` > 0)
        RRTConnect in the leaf for at most that many seconds (on a closed chain, as many
        iterations as ``closed_chain_iterations`` gives it, and only with
        ``closed_chains``), shortened by shortcuts. ``leaf``: the constraint set of the
        paths along ``transition`` through ``qa`` when the caller has it (read only)."""
        self.check_time()
        cs = leaf if leaf is not None else self.leaf_set(transition, qa)
        if not cs.is_satisfied(qb, 10 * cs.settings.error_threshold):
            self.diagnostics.projection_failures[transition] += 1
            return None
        motion = LeafMotion.of(cs, qa, self.settings.projection_step, self.yaw_bounds)
        validator, rigid = self.leaf_validator(transition, motion)
        if motion.reduced is None:  # a closed chain: a coarse move first, refined only when it passes
            straight = lazy_straight(motion, qa, qb, validator, rigid)
        else:
            straight = motion.straight(qa, qb)
            straight = straight if straight is not None and validator.is_valid_path(straight, check_start=False, rigid=rigid) else None
        if straight is not None:
            return straight
        if plan_budget <= 0 or (motion.reduced is None and not closed_chains):
            self.diagnostics.collision_failures[transition] += 1
            return None
        budget = min(plan_budget, max(0.0, self.time_left()))
        if motion.reduced is None:
            # a closed chain (implicit constraints left): the constrained RRTConnect, which
            # shortens its path itself (its chords refined on the leaf); it counts
            # iterations, so that a seed plans the same path on any machine, and stops at
            # the plan's deadline only to fail
            robots = self.scene.robot_slice()
            path = plan_in_closed_chain_leaf(motion, qa, qb, validator, self.rng, closed_chain_iterations(plan_budget),
                                              np.arange(robots.start, robots.stop), rigid, self.deadline,
                                              shortcuts=self.settings.shortcuts)
        elif self.settings.leaf_planner == "ompl":
            path = plan_in_reduced_leaf_ompl(motion.reduced, qa, qb, validator, budget, rigid=rigid)
        else:
            path = plan_in_reduced_leaf(motion.reduced, qa, qb, validator, self.rng, budget, rigid=rigid)
        if path is None:
            self.diagnostics.collision_failures[transition] += 1
            self.check_time()
            return None
        if motion.reduced is None or not self.settings.shortcuts:
            return path
        # its straight move was found invalid above: no shortcut tries it again
        return shortcut(path, motion, validator, self.rng, rigid=rigid, whole_first=False)

    def leaf_set(self, transition: str, q: np.ndarray, target: bool = False) -> ConstraintSet:
        """``constraints.path(transition, q)`` (``constraints.target`` with ``target``),
        kept for the next request with the same arguments: a search asks for one leaf
        several times (a motion's ends checked, then the motion planned; a node extended
        along the same chain again), and setting a set's right-hand sides from a
        configuration costs a tenth of a millisecond. Read only: no caller sets its rhs."""
        key = (transition, target, np.ascontiguousarray(q).tobytes())
        cs = self._leaf_sets.get(key)
        if cs is None:
            if len(self._leaf_sets) >= LEAF_SETS_KEPT:
                self._leaf_sets.clear()
            cs = self._leaf_sets[key] = (self.constraints.target if target else self.constraints.path)(transition, q)
        return cs

    def validator_for(self, transition: str) -> SegmentValidator:
        """The validator of paths along ``transition``: :attr:`validator` keeping
        ``planner.security_margin`` between the bodies that move relative to each other on
        a transit or transfer, the plain one elsewhere (``clearance.py``)."""
        return self.margin_views(transition)

    def leaf_validator(self, transition: str, motion: LeafMotion) -> tuple[SegmentValidator, frozenset[int]]:
        """The validator of paths of ``motion`` along ``transition`` and the collision pairs
        that keep their relative pose there (:meth:`rigid_pairs`): on a closed chain their
        drift along a chord is the refined chords' (``closed_chain.rigid_drift``), on an
        explicit leaf the lifted chords' (the validator's default)."""
        validator, rigid = self.validator_for(transition), self.rigid_pairs(transition)
        if motion.reduced is None:
            validator = validator.with_rigid_drift(rigid_drift(motion.constraints, validator, rigid, self.rigid_span(transition)))
        return validator, rigid

    def rigid_pairs(self, transition: str) -> frozenset[int]:
        """Collision pairs of bodies whose relative pose is constant on the leaves of
        ``transition``: a held object and the link of a gripper holding it, and the links of
        two grippers holding the same object (a closed chain: both are bound to it)."""
        return self._rigid_of(transition)[0]

    def rigid_span(self, transition: str) -> float:
        """Bound (m) on the distance between the joints of two gripper links that hold the
        same object along ``transition`` (0 when none do): gripper frame to joint, handle to
        object, both sides summed (the lever arm of the two grasps' errors, for
        ``closed_chain.rigid_drift``)."""
        return self._rigid_of(transition)[1]

    def _rigid_of(self, transition: str) -> tuple[frozenset[int], float]:
        if transition not in self._rigid:
            scene, model = self.scene, self.scene.model
            state = self.graph.state(self.graph.transition(transition).containing)
            holders: dict[int, list[tuple[int, float]]] = {}  # object joint -> (gripper joint, its distance to the object)
            for g, h in state.grasps:
                handle, frame = scene.handles[h], model.frames[scene.grippers[g].frame_id]
                reach = float(np.linalg.norm(frame.placement.translation) + np.linalg.norm(handle.placement.translation))
                holders.setdefault(scene.objects[handle.object].joint_id, []).append((int(frame.parentJoint), reach))
            held = {(o, j) for o, grips in holders.items() for j, _ in grips}
            span = 0.0
            for grips in holders.values():  # two grippers on one object: a closed chain
                for i, (ja, ra) in enumerate(grips):
                    for jb, rb in grips[i + 1:]:
                        held.add((ja, jb))
                        span = max(span, ra + rb)
            pairs = {k for k, (ja, jb) in enumerate(self._pair_joints()) if (ja, jb) in held or (jb, ja) in held}
            self._rigid[transition] = (frozenset(pairs), span)
        return self._rigid[transition]

    def _pair_joints(self) -> list[tuple[int, int]]:
        """The parent joints of the two geometries of every collision pair (read once: a
        pinocchio attribute read costs more than the test)."""
        if not self._joints_of_pairs:
            geom = self.scene.geom
            parents = [go.parentJoint for go in geom.geometryObjects]
            self._joints_of_pairs.extend((parents[p.first], parents[p.second]) for p in geom.collisionPairs)
        return self._joints_of_pairs

    def reachable(self, transition: str, q: np.ndarray) -> bool:
        """``False`` when the target of ``transition`` (a sub-transition) from ``q`` needs a
        gripper on a handle out of the gripper's :class:`Reach`: a handle of an object that
        lies still on the leaf (placed on the environment or not movable, held by no
        gripper), at its pose in ``q``. ``True`` says nothing: the projection decides."""
        return all(self._within_reach(test, q) for test in self._reach_test(transition))

    def grasp_reachable(self, grasp: Grasp, q: np.ndarray) -> bool:
        """``False`` when ``grasp`` cannot hold with its handle's object where ``q`` has it
        (a release's placement out of the gripper's :class:`Reach`; the caller knows the
        object stays there); ``True`` says nothing."""
        test = self._grasp_test(grasp)
        return test is None or self._within_reach(test, q)

    def _within_reach(self, test: tuple, q: np.ndarray) -> bool:
        reach, handle, offset, full, slack = test
        return reach.reaches(self.scene.object_pose(q, handle.object) * handle.placement * offset, full, slack)

    def _grasp_test(self, c: Grasp | PreGrasp) -> tuple | None:
        """:meth:`_reach_test`'s entry for ``c``, ``None`` when its gripper has no reach
        or it leaves a translation free."""
        reach, handle = self._reach.get(c.gripper), self.scene.handles[c.handle]
        if reach is None or not all(c.mask[:3]):
            return None
        back = c.clearance if isinstance(c, PreGrasp) else 0.0  # the gripper backed off along its x
        if all(c.mask):
            return reach, handle, pin.SE3(np.eye(3), np.array([-back, 0.0, 0.0])), True, 0.0
        return reach, handle, pin.SE3.Identity(), False, back

    def _reach_test(self, transition: str) -> tuple:
        """``(reach, handle, offset, full, slack)`` per grasp or pregrasp of ``transition``'s
        target that :meth:`reachable` can test: the gripper frame is at the handle frame
        times ``offset`` when the grasp holds every row (``full``); otherwise (a free
        rotation) its origin is within ``slack`` of the handle's."""
        if transition not in self._reach_tests:
            t = self.graph.transition(transition)
            source, target = self.graph.state(t.source), self.graph.state(t.target)
            # the leaf keeps the object where it lies (its placement's complement, or its lock)
            kept = {c.object for c in t.leaf if isinstance(c, (PlacementComplement, Fixed))}
            still = {o for o in kept if self.lies_still(source, o)}
            tests = [self._grasp_test(c) for c in target.constraints
                     if isinstance(c, (Grasp, PreGrasp)) and self.scene.handles[c.handle].object in still]
            self._reach_tests[transition] = tuple(t for t in tests if t is not None)
        return self._reach_tests[transition]

    def lies_still(self, state, obj: str) -> bool:
        """Whether ``obj`` keeps its pose on every leaf of ``state``: no gripper holds it and
        it lies on environment surfaces only (or cannot move)."""
        if any(self.scene.handles[h].object == obj for _, h in state.grasps):
            return False
        return self.on_environment(state, obj)

    def on_environment(self, state, obj: str) -> bool:
        """Whether ``state`` places ``obj`` on environment surfaces only (or fixes it):
        its pose is then the same all along a leaf of a state that does not hold it."""
        for c in state.constraints:
            if isinstance(c, Fixed) and c.object == obj:
                return True
            if isinstance(c, Placement) and c.object == obj:
                return all(s in self.scene.surfaces and not self.scene.surfaces[s].on_object for s in c.supports)
        return False

    def project(self, cs, guess: np.ndarray, transition: str) -> np.ndarray | None:
        """A collision-free projection of ``guess`` on ``cs`` (counted in the diagnostics)."""
        r = cs.project(guess)
        if not r.success:
            self.diagnostics.projection_failures[transition] += 1
            return None
        if not self.validator_for(transition).is_free(r.q):
            self.diagnostics.collision_failures[transition] += 1
            return None
        return r.q


def _goal_slots(scene: Scene) -> np.ndarray:
    """Configuration slots the goal fixes: the objects given a goal pose, the robots given
    goal joints."""
    slots = []
    for o in scene.goal_objects:
        i = scene.objects[o].idx_q
        slots.extend(range(i, i + 7))
    for r in scene.goal_robots:
        for j in scene.robots[r]:
            if r not in scene.roots or j != f"{r}/root_joint":
                joint = scene.model.joints[scene.model.getJointId(j)]
                slots.extend(range(joint.idx_q, joint.idx_q + joint.nq))
    for r in scene.goal_roots:
        root = scene.roots[r]
        slots.extend(range(root.idx_q, root.idx_q + root.nq))
    return np.array(sorted(slots), dtype=int)


def _state_of(scene: Scene, graph: ConstraintGraph, gc: GraphConstraints, q: np.ndarray, which: str,
              compare: np.ndarray | None) -> tuple[str, np.ndarray]:
    """The main state ``q`` lies in (most grasps first) and ``q`` projected on it; the
    projection may move ``q`` by :data:`STATE_TOLERANCE` on the slots compared."""
    best: tuple[float, str, dict] | None = None
    for state in sorted(graph.main_states, key=lambda s: -s.priority):
        cs = gc.state(state.name)
        r = cs.project(q)
        moved = _moved(scene, q, r.q, compare)
        if r.success and moved <= STATE_TOLERANCE:
            return state.name, r.q
        errors = {n: float(np.linalg.norm(e)) for n, e in cs.errors(q).items()}
        errors.update(explicit_errors(scene, cs, q, r.q))
        if best is None or moved < best[0]:
            best = (moved, state.name, errors)
    _, name, errors = best
    worst = max(errors, key=errors.get) if errors else "?"
    raise BadStartOrGoal(
        f"the {which} configuration is in no state of the constraint graph: the closest is '{name}', whose constraint "
        f"'{worst}' it violates by {errors.get(worst, float('nan')):.3g}. Put every object on a contact surface "
        f"(inside its polygon, flat) or in a gripper in '{which}', or add the contact surface it lies on.")


def _moved(scene: Scene, q: np.ndarray, p: np.ndarray, compare: np.ndarray | None) -> float:
    if compare is None:
        return float(pin.distance(scene.model, q, p))
    return float(np.max(np.abs(q[compare] - _same_hemisphere(scene, q, p)[compare]), initial=0.0))


def _same_hemisphere(scene: Scene, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``p`` with each object's quaternion negated where it points away from ``q``'s (the
    same rotation: a projection may return either sign)."""
    out = p.copy()
    for o in scene.objects.values():
        k = slice(o.idx_q + 3, o.idx_q + 7)
        if q[k] @ p[k] < 0:
            out[k] = -p[k]
    return out


def explicit_errors(scene: Scene, cs, q: np.ndarray, projected: np.ndarray) -> dict[str, float]:
    """How far the projection moved the output of each explicit constraint (its error)."""
    d = pin.difference(scene.model, q, projected)
    return {e.name: float(np.linalg.norm(d[e.out_v])) for e in cs.explicit}


def _refuse_collisions(scene: Scene, validator: SegmentValidator) -> None:
    if validator.static_contacts:
        raise BadStartOrGoal(f"fixed bodies collide with each other: {'; '.join(validator.static_contacts)}. "
                             "Move the robot base or the environment bodies apart.")
    for which, q in (("init", scene.q_init), ("goal", scene.q_goal)):
        held = grasps_at(scene, q)  # a held object may touch its gripper's body
        contacts = [c for c in validator.checker.contacts(q)
                    if (which == "init" or _goal_contact(scene, c)) and not resting_contact(scene, q, c)
                    and not is_grasp_contact(scene, held, c)]
        if contacts:
            raise BadStartOrGoal(_collision_message(validator, q, which, contacts))


def _goal_contact(scene: Scene, c) -> bool:
    """A contact that the goal itself causes: a goal object in it, and a robot only when
    the goal gives its joints (otherwise the robot is wherever the plan leaves it)."""
    owners = {c.owner_a, c.owner_b}
    robots = {o for o in owners if scene.owner_kind.get(o) == "robot"}
    return bool(owners & set(scene.goal_objects)) and robots <= set(scene.goal_robots)


def _collision_message(validator: SegmentValidator, q: np.ndarray, which: str, contacts=None) -> str:
    contacts = contacts if contacts is not None else validator.checker.contacts(q)
    pairs = "; ".join(str(c) for c in contacts) or "after projection on its state"
    return (f"the {which} configuration is in collision: {pairs}. Move the bodies apart in '{which}' "
            "(an object resting on a surface must not penetrate it).")
