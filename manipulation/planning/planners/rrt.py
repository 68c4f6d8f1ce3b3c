r"""The ``rrt`` planner: the manipulation RRT of the method (HPP's M-RRT), two trees.

One tree grows from the start, one from a goal configuration (the goal's object poses,
the robot where the goal puts it or anywhere collision-free). Each iteration draws
:math:`q_{rand}` (robot joints in their bounds), then, for each tree and each state the
tree has nodes in (HPP's ``oneStep``: a tree deep in the graph keeps growing there):

1. :math:`q_{near}` = the nearest node of that state or, a quarter of the time, a node
   of it that meets the other tree halfway (below);
2. a transition :math:`e` leaving the state, drawn by weight (the loop of the state counts
   as weight 1: a transit or transfer inside the leaf);
3. :math:`q_{proj}` = :math:`q_{rand}` projected on the leaf of :math:`e` through
   :math:`q_{near}` (for a waypoint transition: each waypoint in turn, as the ``sequence``
   planner does);
4. extend: the straight move on the leaf, collision-checked; a loop keeps its valid
   prefix; a waypoint transition must be valid as a whole, but when its move to the first
   waypoint is blocked, the valid part of that move stays (a node of the same state);
5. insert the new node, then try to connect it to the other tree: to the nodes that share
   its leaf (same state, same right-hand sides) by a straight move, else across one
   waypoint transition to a node of a neighbouring state that lies on what the chain
   keeps of the leaf through the new node (HPP's ``connect`` over the edges between two
   states): the chain's waypoints projected from that node, straight moves between them.

Leaves of the two trees meet only where both trees put every object at the same pose,
which random placements never do. A release therefore places its object (HPP's
level-set edges):

- where a node of the other tree has it, when that node is in the release's target
  state with every other object where :math:`q_{near}` has them: the new node lies on
  that node's leaf and step 5 can join the trees at once;
- otherwise, half of the time, at one of the distinct poses the other tree placed the
  object at (the new node *meets the other tree halfway*: one object agrees; the nodes
  that keep such an object in place are extended preferentially in step 1, so that the
  next matching release follows soon);
- otherwise where the sequence planner would put it (near where it is).

The grasp of a symmetric handle fixes, from then on, the rotation the handle has about
its free axes (a sphere on a position-only magnet): half of such grasps take the rotation
of a node of the other tree holding the same grasp. A matching extension (placement or
rotation from the other tree) plans its transit on the leaf for ``MATCHING_BUDGET`` s when
the straight move fails.

The trees meet when a connection is valid; the path is the start tree's branch, the
connection and the goal tree's branch reversed (each sub-transition by its reverse).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.constraints import ConstraintSet
from manipulation.graph import Transition
from manipulation.planning.plan_file import Segment
from manipulation.planning.problem import PlanningProblem, explicit_errors
from manipulation.planning.planners.sequence import SequenceSolver, Step, complement_name

MAX_STEP = 1.0  # rad: q_rand is brought at most this far from q_near (robot joints)
LEVEL_SET_PROBABILITY = 0.5
FOCUS_PROBABILITY = 0.25  # of extending a node that shares a placement with the other tree
CONNECT_CANDIDATES = 4
MATCHING_BUDGET = 0.5  # s of leaf planning for the transit of an extension that matches the other tree
CROSS_CANDIDATES = 2  # nodes of the other tree tried across a waypoint transition, per new node
OBJECT_WEIGHT = 0.3  # of an object's coordinates against a joint's (rad) in the nearest-node distance
SHORTCUT_ATTEMPTS = 5  # per segment of the found path: a tree's branches are already short moves


@dataclass
class Node:
    q: np.ndarray
    state: str
    parent: int  # -1 for the root
    segments: tuple[Segment, ...]  # from the parent to this node
    leaf: np.ndarray = field(default_factory=lambda: np.zeros(0))  # rhs of its state's loop through q
    # the constraint set of its state's loop through q (the node's leaf): the extensions
    # along the loop and the connections from the node read it, none sets its rhs
    leaf_set: ConstraintSet | None = None
    met: frozenset[str] = frozenset()  # objects lying where the other tree placed them (level-set releases)


@dataclass
class Tree:
    nodes: list[Node] = field(default_factory=list)
    _qs: list[np.ndarray] = field(default_factory=list)

    _by_state: dict[str, list[int]] = field(default_factory=dict)
    _leaves: dict[str, list[np.ndarray]] = field(default_factory=dict)
    meeting: list[int] = field(default_factory=list)  # nodes that meet the other tree halfway

    def add(self, node: Node) -> int:
        if node.met:
            self.meeting.append(len(self.nodes))
        self.nodes.append(node)
        self._qs.append(node.q)
        self._by_state.setdefault(node.state, []).append(len(self.nodes) - 1)
        self._leaves.setdefault(node.state, []).append(node.leaf)
        return len(self.nodes) - 1

    def in_states(self, states: list[str]) -> list[int]:
        """Nodes in any of ``states``."""
        return [j for s in states for j in self._by_state.get(s, ())]

    def on_leaf(self, state: str, leaf: np.ndarray, tolerance: float = 1e-6) -> list[int]:
        """Nodes in ``state`` whose leaf is ``leaf`` (same right-hand sides)."""
        ids = self._by_state.get(state, [])
        if not ids or not leaf.size:
            return list(ids)
        others = np.asarray(self._leaves[state])
        return [ids[k] for k in np.flatnonzero(np.max(np.abs(others - leaf), axis=1) <= tolerance)]

    def states(self) -> list[str]:
        """The states the tree has nodes in, in the order it reached them."""
        return list(self._by_state)

    def nearest(self, q: np.ndarray, weights: np.ndarray, state: str | None = None) -> int:
        """The node nearest to ``q`` (weighted distance), among those in ``state`` if given."""
        ids = self._by_state[state] if state is not None else range(len(self._qs))
        qs = np.asarray(self._qs)[ids] if state is not None else np.asarray(self._qs)
        d = (qs - q) * weights
        return int(ids[int(np.argmin(np.einsum("ij,ij->i", d, d)))])

    def branch(self, i: int) -> list[Segment]:
        """Segments from the root to node ``i``."""
        out: list[Segment] = []
        while self.nodes[i].parent >= 0:
            out = list(self.nodes[i].segments) + out
            i = self.nodes[i].parent
        return out


class _Extender(SequenceSolver):
    """Waypoint chains solved as the sequence planner does, from the random configuration."""

    def __init__(self, pp: PlanningProblem) -> None:
        super().__init__(pp)
        self.q_rand: np.ndarray | None = None
        self.placement: np.ndarray | None = None
        self.rotation: tuple[str, np.ndarray] | None = None

    def _goal_rotation(self, step: Step) -> tuple[str, np.ndarray] | None:
        return self.rotation

    def _guess(self, q: np.ndarray, attempt: int) -> np.ndarray:
        out = q.copy()
        r = self.pp.scene.robot_slice()
        out[r] = self.q_rand[r]
        return out

    def _placement_source(self, step: Step, q: np.ndarray, attempt: int) -> np.ndarray | None:
        if self.placement is not None:
            return self.placement
        return super()._placement_source(step, q, attempt)


class ManipulationRRT:
    def __init__(self, pp: PlanningProblem) -> None:
        self.pp = pp
        self.graph = pp.graph
        self.extender = _Extender(pp)
        self.weights = np.ones(pp.model.nq)
        self.weights[pp.scene.robot_slice().stop:] = OBJECT_WEIGHT
        self.reverse = _reverse_names(pp)
        self._other_object_slots = {o: np.array([k for p in pp.scene.objects.values() if p is not pp.scene.objects[o]
                                                 for k in range(p.idx_q, p.idx_q + 7)], dtype=int) for o in pp.scene.objects}
        self._placing = {o: [s.name for s in self.graph.states if o in s.placed] for o in pp.scene.objects}
        self._holding = {tuple(g): [s.name for s in self.graph.states if tuple(g) in s.grasps]
                         for t in self.graph.transitions if t.grasp is not None for g in [t.grasp]}
        self._chains = [t for t in self.graph.transitions if t.is_waypoint_transition and not t.name.endswith("_ls")]
        # chain waypoints solved by _connect_across, by (chain, leaf of its first waypoint, other node)
        self._waypoints_memo: dict[tuple[str, bytes, bytes], list[np.ndarray] | None] = {}
        self._kept: dict[str, set[str]] = {}  # per chain, _kept_names

    def _goal_root(self) -> np.ndarray | None:
        pp = self.pp
        q = pp.q_goal.copy()
        if not pp.scene.goal_configures_robots:
            q[pp.scene.robot_slice()] = pp.q_start[pp.scene.robot_slice()]
        loop = self._loop_of(pp.goal_state)
        validator = pp.validator_for(loop.name) if loop is not None else pp.validator
        for _ in range(100):
            r = pp.constraints.state(pp.goal_state).project(q)
            if r.success and validator.is_free(r.q) and pp.goal_reached(r.q):
                return r.q
            q = pp.random_robot(pp.q_goal)
        return None

    def solve(self, progress=None) -> list[Segment]:
        pp = self.pp
        q_goal = self._goal_root()
        if q_goal is None:
            raise pp.failed("no collision-free robot configuration reaches the goal poses")
        trees = (Tree(), Tree())
        trees[0].add(self._node(pp.q_start, pp.start_state, -1, ()))
        trees[1].add(self._node(q_goal, pp.goal_state, -1, ()))
        direct = self._connect(trees[0], 0, trees[1], only=[0])
        if direct is not None:
            return self._path(trees, *direct)
        while True:
            pp.check_time()
            pp.diagnostics.iterations += 1
            q_rand = self._shoot()
            for k in (0, 1):
                tree, other = trees[k], trees[1 - k]
                for state in tree.states():
                    i_new = self._extend(tree, other, q_rand.copy(), state)
                    if i_new is None:
                        continue
                    node = tree.nodes[i_new]
                    pp.diagnostics.nodes += 1
                    pp.diagnostics.reached(node.state, self._depth(tree, i_new) if k == 0 else 0)
                    hit = self._connect(tree, i_new, other)
                    if hit is not None:
                        a, b, link = hit
                        return self._path(trees, a, b, link) if k == 0 else self._path(trees, b, a, self._reversed_all(link))
            if progress is not None and pp.diagnostics.iterations % 10 == 0:
                progress(pp.diagnostics)

    def _depth(self, tree: Tree, i: int) -> int:
        d = 0
        while tree.nodes[i].parent >= 0:
            d += 1
            i = tree.nodes[i].parent
        return d

    # -- extension ---------------------------------------------------------------------------
    def _extend(self, tree: Tree, other: Tree, q_rand: np.ndarray, state: str) -> int | None:
        """The new node of ``tree`` grown from its node in ``state`` nearest to ``q_rand``
        along a transition drawn from that state, or ``None``."""
        pp = self.pp
        i_near = self._near(tree, q_rand, state)
        near = tree.nodes[i_near]
        r = pp.scene.robot_slice()
        step = q_rand[r] - near.q[r]
        norm = np.linalg.norm(step)
        if norm > MAX_STEP:
            q_rand[r] = near.q[r] + step * (MAX_STEP / norm)
            q_rand = pin.normalize(pp.model, q_rand)  # a floating root's rotation stays unit
        e = self._select(near.state)
        pp.diagnostics.tried[e.name] += 1
        met = near.met
        if e.is_loop:
            segments = self._extend_loop(e, near.q, q_rand, near.leaf_set)
        else:
            segments, level_set = self._extend_chain(e, near.q, q_rand, other, near.leaf_set)
            obj = pp.scene.handles[e.grasp[1]].object
            if segments is not None and segments[-1].to_state != near.state:
                met = met | {obj} if level_set else met - {obj}
        if segments is None:
            return None
        return tree.add(self._node(segments[-1].waypoints[-1], segments[-1].to_state, i_near, tuple(segments), met))

    def _near(self, tree: Tree, q_rand: np.ndarray, state: str) -> int:
        """The node of ``state`` to extend: now and then one that meets the other tree
        halfway (a level-set release put an object where the other tree has it; one more
        matching move can bring both onto one leaf), otherwise the nearest to ``q_rand``."""
        meeting = [j for j in tree.meeting if tree.nodes[j].state == state]
        if meeting and self.pp.rng.random() < FOCUS_PROBABILITY:
            return meeting[int(self.pp.rng.integers(len(meeting)))]
        return tree.nearest(q_rand, self.weights, state)

    def _loop_of(self, state: str) -> Transition | None:
        return next((t for t in self.graph.out_transitions(state) if t.is_loop), None)

    def _node(self, q: np.ndarray, state: str, parent: int, segments: tuple[Segment, ...],
              met: frozenset[str] = frozenset()) -> Node:
        loop = self._loop_of(state)
        cs = self.pp.leaf_set(loop.name, q) if loop is not None else None
        return Node(q, state, parent, segments, cs.rhs_vector() if cs is not None else np.zeros(0), met=met, leaf_set=cs)

    def _shoot(self) -> np.ndarray:
        """Robot joints uniform in their bounds, objects' positions uniform in the
        workspace (orientations kept), so that no tree is drawn to the start's poses."""
        pp = self.pp
        q = pp.random_robot(pp.q_start)
        lo, hi = pp.model.lowerPositionLimit, pp.model.upperPositionLimit
        for o in pp.scene.objects.values():
            i = o.idx_q
            q[i:i + 3] = lo[i:i + 3] + pp.rng.random(3) * (hi[i:i + 3] - lo[i:i + 3])
        return q

    def _select(self, state: str) -> Transition:
        out = [t for t in self.graph.out_transitions(state) if (t.is_loop or t.is_waypoint_transition) and not t.name.endswith("_ls")]
        w = np.array([max(1.0, float(t.weight)) if t.is_loop else float(t.weight) for t in out])
        return out[int(self.pp.rng.choice(len(out), p=w / w.sum()))]

    def _extend_loop(self, e: Transition, q_near: np.ndarray, q_rand: np.ndarray,
                     leaf: ConstraintSet | None = None) -> list[Segment] | None:
        """The valid prefix of the straight move along loop ``e`` toward ``q_rand`` projected
        on the leaf through ``q_near`` (``leaf``, the node's, when given)."""
        pp = self.pp
        cs = leaf if leaf is not None else pp.leaf_set(e.name, q_near)
        guess = q_near.copy()
        guess[pp.scene.robot_slice()] = q_rand[pp.scene.robot_slice()]
        target = pp.project(cs, guess, e.name) if cs.implicit else cs.apply_explicit(guess)
        if target is None:
            return None
        return self._toward(e, q_near, target, cs)

    def _toward(self, e: Transition, q_near: np.ndarray, target: np.ndarray,
                leaf: ConstraintSet | None = None) -> list[Segment] | None:
        """The valid prefix of the straight move along loop ``e`` from ``q_near`` to
        ``target`` (on its leaf, ``leaf`` when given), as one segment; ``None`` when it is
        too short."""
        from manipulation.planning.leaves.base import LeafMotion

        pp = self.pp
        cs = leaf if leaf is not None else pp.leaf_set(e.name, q_near)
        motion = LeafMotion.of(cs, q_near, pp.settings.projection_step, pp.yaw_bounds)
        path = motion.straight(q_near, target)
        if path is None:
            pp.diagnostics.projection_failures[e.name] += 1
            return None
        validator, rigid = pp.leaf_validator(e.name, motion)
        kept = path[:validator.valid_prefix(path, rigid) + 1]
        if len(kept) < len(path):
            pp.diagnostics.collision_failures[e.name] += 1
        if len(kept) < 2 or pin.distance(pp.model, kept[0], kept[-1]) < 1e-3:
            return None
        return [Segment(e.name, e.source, e.target, np.array(kept), np.zeros(len(kept)))]

    def _extend_chain(self, e: Transition, q_near: np.ndarray, q_rand: np.ndarray,
                      other: Tree, leaf: ConstraintSet | None = None) -> tuple[list[Segment] | None, bool]:
        """The segments crossing waypoint transition ``e`` from ``q_near``, and whether a
        release put the object where ``other`` has it (a level-set release); ``leaf``: the
        leaf of ``q_near``'s state loop through it, when known."""
        pp, ex = self.pp, self.extender
        ex.q_rand = q_rand
        ex.placement, ex.rotation = None, None
        obj = pp.scene.handles[e.grasp[1]].object
        if e.direction == "release":
            ex.placement = self._placement_from(other, obj, q_near, e.target)
        else:
            ex.rotation = self._rotation_from(other, e)
        step = Step(e, obj, False)
        crossed = ex.cross(step, q_near, attempt=1)
        if crossed is None:
            return None, False
        matching = ex.placement is not None or ex.rotation is not None
        # an extension that brings a leaf parameter onto the other tree's is rare and worth
        # a planned transit: an RRT extension otherwise moves straight
        segments = self._straight_pending(crossed, MATCHING_BUDGET if matching else 0.0)
        if segments is None and crossed[0][1]:
            # the move to the first waypoint is blocked: its valid part stays in the tree,
            # a node of the same state nearer that waypoint (HPP keeps the valid part of
            # an extension whatever transition it follows)
            loop = self._loop_of(e.source)
            first = crossed[0][0].waypoints[-1]
            cs = None if loop is None else leaf if leaf is not None else pp.leaf_set(loop.name, q_near)
            if cs is not None and cs.is_satisfied(first, 10 * pp.settings.error_threshold):
                return self._toward(loop, q_near, first, cs), False
        return segments, matching

    def _straight_pending(self, crossed: list[tuple[Segment, bool]], budget: float = 0.0) -> list[Segment] | None:
        """The segments of a crossed chain, the long motion left as its two ends made the
        straight move on its leaf or, with a ``budget`` (s), planned on it; ``None`` when
        it fails. A closed-chain leaf (two hands on one object, feet that stay put) is
        never planned here: its search counts iterations that cost up to a second each on
        a standing humanoid, and an extension is one of many."""
        out = []
        for seg, pending in crossed:
            if pending:
                path = self.pp.connect(seg.transition, seg.waypoints[0], seg.waypoints[1], plan_budget=budget,
                                       closed_chains=False)
                if path is None:
                    return None
                seg = seg.with_path(path)
            out.append(seg)
        return out

    def _placement_from(self, other: Tree, obj: str, q: np.ndarray, target: str) -> np.ndarray | None:
        """A configuration like ``q`` with ``obj`` where a node of ``other`` placed it, or
        ``None`` (the release draws a placement of its own). A node in the release's
        ``target`` state whose other objects lie where ``q`` has them is always taken:
        the release then lands on that node's leaf, and the trees can connect at once.
        Otherwise, half of the time, one of the distinct poses ``other`` placed ``obj``
        at, each as likely (most nodes still have the root's pose; the poses a tree moved
        the object to are the ones worth meeting)."""
        pp = self.pp
        i = pp.scene.objects[obj].idx_q
        same = self._same_others(other, target, obj, q)
        if same:
            pose = other.nodes[same[int(pp.rng.integers(len(same)))]].q[i:i + 7]
        elif pp.rng.random() < LEVEL_SET_PROBABILITY:
            placed = other.in_states(self._placing[obj])
            if not placed:
                return None
            poses = np.array([other.nodes[j].q[i:i + 7] for j in placed])
            _, first = np.unique(np.round(poses, 9), axis=0, return_index=True)
            pose = poses[np.sort(first)[int(pp.rng.integers(len(first)))]]
        else:
            return None
        out = q.copy()
        out[i:i + 7] = pose
        return out

    def _rotation_from(self, other: Tree, e: Transition) -> tuple[str, np.ndarray] | None:
        """Half of the time, for the grasp of a symmetric handle (its rotation about the
        free axes is a leaf parameter from the grasp on): the rotation a node of ``other``
        holding the same grasp has, one per leaf of ``other``, each as likely; ``None``
        otherwise (the rotation follows from the approach). The nodes in ``e``'s target
        state are drawn from when there are some. A position-only magnet grasps a sphere
        at one relative rotation per leaf, a placard may be turned in the hand, and the
        trees' leaves agree only where both take the same one, as a level-set release for
        a placement."""
        pp = self.pp
        if not pp.scene.handles[e.grasp[1]].is_partial or pp.rng.random() >= LEVEL_SET_PROBABILITY:
            return None
        holding = other.in_states([e.target]) or other.in_states(self._holding[tuple(e.grasp)])
        if not holding:
            return None
        # one node per distinct leaf: the nodes of a leaf share the rotation
        firsts = list({(other.nodes[j].state, tuple(np.round(other.nodes[j].leaf, 6))): j for j in reversed(holding)}.values())
        j = firsts[int(pp.rng.integers(len(firsts)))]
        return complement_name(e), other.nodes[j].q

    def _same_others(self, other: Tree, state: str, obj: str, q: np.ndarray) -> list[int]:
        """Nodes of ``other`` in ``state`` with every object but ``obj`` where ``q`` has it."""
        ids = other.in_states([state])
        slots = self._other_object_slots[obj]
        if not ids or not slots.size:
            return ids
        qs = np.asarray([other.nodes[j].q[slots] for j in ids])
        return [ids[k] for k in np.flatnonzero(np.max(np.abs(qs - q[slots]), axis=1) <= 1e-6)]

    # -- connection --------------------------------------------------------------------------
    def _connect(self, tree: Tree, i: int, other: Tree, only: list[int] | None = None):
        """``(i, j, segments)``: node ``i`` of ``tree`` joined to node ``j`` of ``other`` by a
        straight move on their shared leaf or, failing that (and unless ``only`` restricts
        the candidates), across one waypoint transition between their states (HPP's
        ``connect`` over the edges from one state to the other); ``None`` when no
        candidate is valid."""
        hit = self._connect_on_leaf(tree, i, other, only)
        if hit is None and only is None:
            hit = self._connect_across(tree, i, other)
        return hit

    def _connect_on_leaf(self, tree: Tree, i: int, other: Tree, only: list[int] | None):
        pp = self.pp
        node = tree.nodes[i]
        loop = self._loop_of(node.state)
        if loop is None:
            return None
        cs = node.leaf_set if node.leaf_set is not None else pp.leaf_set(loop.name, node.q)
        candidates = only if only is not None else other.on_leaf(node.state, node.leaf)
        candidates = [j for j in candidates if cs.is_satisfied(other.nodes[j].q, 10 * pp.settings.error_threshold)]
        candidates.sort(key=lambda j: float(pin.distance(pp.model, node.q, other.nodes[j].q)))
        for j in candidates[:CONNECT_CANDIDATES]:
            path = pp.connect(loop.name, node.q, other.nodes[j].q, plan_budget=0.0, leaf=cs)
            if path is not None:
                return i, j, [Segment(loop.name, loop.source, loop.target, path, np.zeros(len(path)))]
        return None

    def _connect_across(self, tree: Tree, i: int, other: Tree):
        """Node ``i`` joined to a node of ``other`` in a neighbouring state by the chain of
        one waypoint transition. A chain from state :math:`s_a` (configuration
        :math:`q_a`) to :math:`s_b` (:math:`q_b`) stays on the leaf its first
        sub-transition has through :math:`q_a`: only the nodes :math:`q_b` on that leaf
        are candidates (cheap to test); its waypoints are then projected from
        :math:`q_b`, each on the leaf through the previous one, and the last one must
        reach :math:`q_b` on its own leaf. A chain into the node's state is solved from
        the other node and reversed."""
        node = tree.nodes[i]
        there = set(other.states())
        tried = 0
        for t in self._chains:
            if t.source == node.state and t.target in there:
                forward = True
            elif t.target == node.state and t.source in there:
                forward = False
            else:
                continue
            ids = other.in_states([t.target if forward else t.source])
            for j in self._on_chain_leaf(t, node.q, other, ids):
                if tried == CROSS_CANDIDATES:
                    return None
                tried += 1
                qa, qb = (node.q, other.nodes[j].q) if forward else (other.nodes[j].q, node.q)
                link = self._chain_between(t, qa, qb)
                if link is not None:
                    return i, j, link if forward else self._reversed_all(link)
        return None

    def _on_chain_leaf(self, t: Transition, q: np.ndarray, other: Tree, ids: list[int]) -> list[int]:
        """Nodes ``ids`` of ``other`` that share with ``q`` what the whole chain ``t`` keeps:
        the constraints of its first sub-transition's leaf (through ``q``, whichever end of
        the chain it is) that its last sub-transition has too (a placement the chain lifts the object from
        is not among them), nearest first."""
        pp = self.pp
        if not ids:
            return []
        # the leaf is taken through q whichever end of the chain q is: two configurations
        # share a leaf when each constraint's value is the same at both, a symmetric test,
        # so one constraint set serves every candidate
        first = pp.leaf_set(t.chain[0], q)
        kept = self._kept_names(t, first)
        ok = [j for j in ids if self._on_leaf_of(first, kept, other.nodes[j].q)]
        ok.sort(key=lambda j: float(pin.distance(pp.model, q, other.nodes[j].q)))
        return ok

    def _kept_names(self, t: Transition, first: ConstraintSet) -> set[str]:
        """The constraints of ``first`` (the leaf of chain ``t``'s first sub-transition)
        that its last sub-transition's leaf has too: names only, the same for every leaf."""
        if t.name not in self._kept:
            self._kept[t.name] = set(first.names) & set(self.pp.constraints.path(t.chain[-1], self.pp.q_start).names)
        return self._kept[t.name]

    def _on_leaf_of(self, cs, kept: set[str], q: np.ndarray) -> bool:
        """Whether ``q`` satisfies the constraints ``kept`` of leaf ``cs``."""
        pp = self.pp
        errors = {n: float(np.max(np.abs(e), initial=0.0)) for n, e in cs.errors(q).items()}
        errors.update(explicit_errors(pp.scene, cs, q, cs.apply_explicit(q)))
        return all(errors.get(n, 0.0) <= 10 * pp.settings.error_threshold for n in kept)

    def _chain_between(self, t: Transition, qa: np.ndarray, qb: np.ndarray) -> list[Segment] | None:
        """The segments of waypoint transition ``t`` from ``qa`` to ``qb``, straight moves
        on their leaves, or ``None``."""
        pp, ex = self.pp, self.extender
        subs = [self.graph.transition(n) for n in t.chain]
        waypoints = self._chain_waypoints(t, subs, qa, qb)
        if waypoints is None:
            return None
        gripper = pp.scene.grippers[t.grasp[0]]
        ex._robot = None if gripper.on_object else gripper.robot
        crossed = ex._motions(subs, [qa] + waypoints + [qb])
        return None if crossed is None else self._straight_pending(crossed)

    def _chain_waypoints(self, t: Transition, subs: list[Transition], qa: np.ndarray,
                         qb: np.ndarray) -> list[np.ndarray] | None:
        """The waypoints of chain ``t`` between ``qa`` and ``qb``, each projected from
        ``qb`` on the leaf through the previous one, or ``None``. They depend on ``qa``
        only through the leaf its first waypoint lies on, so that they are solved once per
        (chain, that leaf, ``qb``): the nodes of a tree that moved the robot alone share
        their leaves (an object left where it lies), and each meets the same nearest nodes of the
        other tree (on dual_arm_handover 60 % of the attempts repeat one, most of them a
        projection that fails; a memo hit draws nothing from the planner's generator, so
        the plans are the same)."""
        pp, ex = self.pp, self.extender
        tolerance = 10 * pp.settings.error_threshold
        if len(subs) < 2:  # no waypoint: the check depends on qa's own leaf
            return [] if pp.leaf_set(subs[0].name, qa).is_satisfied(qb, tolerance) else None
        first = pp.leaf_set(subs[0].name, qa, target=True)
        key = (t.name, first.rhs_vector().tobytes(), qb.tobytes())
        if key in self._waypoints_memo:
            return self._waypoints_memo[key]
        waypoints: list[np.ndarray] | None = []
        for e in subs[:-1]:
            previous = waypoints[-1] if waypoints else qa
            cs = pp.leaf_set(e.name, previous, target=True) if waypoints else first
            if cs.is_satisfied(qb, tolerance):
                w = qb.copy()
            elif not pp.reachable(e.name, previous):  # the same leaf, the same answer: memoized too
                pp.diagnostics.projection_failures[e.name] += 1
                w = None
            else:
                w = pp.project(cs, qb, e.name)
            if w is None or not ex.visibility.accepts(e.target, w):
                waypoints = None
                break
            waypoints.append(w)
        if waypoints is not None and not pp.leaf_set(subs[-1].name, waypoints[-1]).is_satisfied(qb, tolerance):
            waypoints = None
        self._waypoints_memo[key] = waypoints
        return waypoints

    def _reversed_all(self, link: list[Segment]) -> list[Segment]:
        """``link`` travelled backwards."""
        return [self._reversed(s) for s in reversed(link)]

    def _path(self, trees: tuple[Tree, Tree], a: int, b: int, link: list[Segment]) -> list[Segment]:
        """Start tree to node ``a``, ``link``, then node ``b`` of the goal tree back to its root."""
        start = trees[0].branch(a)
        return start + link + self._reversed_all(trees[1].branch(b))

    def _reversed(self, s: Segment) -> Segment:
        name = self.reverse.get(s.transition, s.transition)
        t = self.graph.transition(name)
        return Segment(name, t.source, t.target, s.waypoints[::-1].copy(), np.zeros(len(s.waypoints)))


def _reverse_names(pp: PlanningProblem) -> dict[str, str]:
    """Each sub-transition's reverse: the same leaf crossed the other way (``f_01`` of a
    grasp is ``_10`` of the matching release); loops are their own."""
    graph = pp.graph
    out = {}
    chains = [t for t in graph.transitions if t.is_waypoint_transition and not t.name.endswith("_ls")]
    for t in chains:
        back = next((u for u in chains if u.grasp == t.grasp and u.source == t.target and u.target == t.source), None)
        if back is None:
            continue
        for a, b in zip(t.chain, reversed(back.chain)):
            out[a] = b
    return out


def plan_rrt(pp: PlanningProblem, progress=None) -> list[Segment]:
    segments = ManipulationRRT(pp).solve(progress)
    return _merged_loops(pp, segments)


def _merged_loops(pp: PlanningProblem, segments: list[Segment]) -> list[Segment]:
    """Consecutive segments along one loop (one leaf) joined and shortened. Every segment
    of the trees is one straight move (lifted or projected on its leaf), which a shortcut
    between its own waypoints shortens by next to nothing (the same straight line again;
    on dual_arm_carry 6 mrad in all over 15 such segments of 4 plans): only the joined
    ones are shortened."""
    from manipulation.planning.leaves.base import LeafMotion
    from manipulation.planning.leaves.shortcut import shortcut

    out: list[Segment] = []
    moves: list[int] = []
    for s in segments:
        if out and out[-1].transition == s.transition and pp.graph.transition(s.transition).is_loop:
            out[-1] = out[-1].with_path(np.vstack([out[-1].waypoints, s.waypoints[1:]]))
            moves[-1] += 1
        else:
            out.append(s)
            moves.append(1)
    result = []
    for s, n in zip(out, moves):
        if n > 1 and len(s.waypoints) > 2 and pp.settings.shortcuts:
            cs = pp.constraints.path(s.transition, s.waypoints[0])
            motion = LeafMotion.of(cs, s.waypoints[0], pp.settings.projection_step, pp.yaw_bounds)
            validator, rigid = pp.leaf_validator(s.transition, motion)
            s = s.with_path(shortcut(s.waypoints, motion, validator, pp.rng, attempts=SHORTCUT_ATTEMPTS, rigid=rigid))
        result.append(s)
    return result
