r"""Planning inside a closed-chain leaf: a constrained bidirectional RRT (CBiRRT).

A leaf whose constraints stay implicit after substitution (an object held by two
grippers: the second grasp closes a kinematic loop) is a manifold
:math:`\mathcal{L} = \{q : h(q) = h_0\}` of the configuration space with no chart of
robot joints to plan in (``leaf.ReducedLeaf`` does not apply). The planner moves on it
only through the leaf's own projector, as CBiRRT (Berenson et al., 2009) and OMPL's
``ProjectedStateSpace`` with RRTConnect do:

- **sample**: :math:`q_{rand}` draws the robot joints uniformly in their bounds (from the
  given ``np.random.Generator``) and is projected on :math:`\mathcal{L}` by the leaf's
  Levenberg-Marquardt solver (``ConstraintSet.project``);
- **extend** (RRT's EXTEND): from the nearest node :math:`q_{near}` of a tree (joint
  distance) toward :math:`q_{rand}`, at most ``range`` away, by one straight move
  projected step by step on the leaf (``ProgressiveProjector``: targets at most
  ``projection_step`` apart, each projected from the previous sample moved along the
  leaf's tangent space, a jump or a stall ending the move); the collision-free prefix of
  the projected samples is kept (``validator.is_valid_path`` chord by chord) and its end
  becomes a node;
- **connect** (RRTConnect's CONNECT): the other tree extends greedily toward that node,
  piece after piece, until it reaches it (the trees meet) or stops short;
- the trees swap roles every iteration, until they meet or the iteration budget is
  spent (an iteration: one sample, its extension and the other tree's connect).

Every chord between consecutive waypoints joins two projected samples at most
``2 projection_step`` apart (the projector's jump bound), so that the straight
Lie-group interpolation between them (``pinocchio.interpolate``, what the plan file
means) deviates from the leaf by :math:`O(\kappa\,\delta^2)` only; a chord whose midpoint
residual exceeds the leaf's error threshold is refined by projecting its midpoint (the
deviation of a chord shrinks as the square of its length), and a chord that does not
get there is cut off like a colliding one. The path found is the start tree's branch
and the goal tree's branch reversed; ``shortcut.py`` then shortens it with the same
projected straight moves (``leaf.LeafMotion``), whose chords are refined the same way.

The search is lazy first (:func:`lazy_path`): the trees and the shortcuts move at
:data:`LAZY_STEPS` times the projection step, :data:`LAZY_RANGE` far, with coarse chords, checked without the pairs
the grasps keep rigid, and only the path found is refined (every chord as above) and
checked with the proven bounds; when that check fails, the fine search runs with the
iterations left. Most projections of a search go into moves the path does not keep, and
at the fine step the leaf's curvature, not the step, sets how many samples a chord needs.

Same generator state, same path: the budget counts iterations, not seconds, so that a
loaded machine plans what a quiet one does; the deadline is a safety limit that only turns
a search still running into a failure, never into another path.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.constraints import ConstraintSet, ProgressiveProjector
from manipulation.planning.leaves.base import LeafMotion
from manipulation.planning.leaves.shortcut import shortcut
from manipulation.planning.validation.segment import SegmentValidator

RANGE = 0.5
"""Largest joint distance (rad) one extension moves toward a sample (OMPL's range)."""
REFINEMENTS = 4
"""A chord is cut into at most ``2**REFINEMENTS`` pieces to bring their midpoints on the
leaf (:func:`chord_on_leaf`)."""
CHORD_PIECES_MARGIN = 1.25
"""Safety factor on the midpoint residual from which :func:`chord_on_leaf` predicts how many
pieces a chord needs (a curvature that varies along the chord)."""
ITERATIONS_PER_SECOND = 40.0
"""Iteration budget per second of a motion's planning budget (``PlanningProblem.connect``):
about what a quiet machine runs on the two-arm problems, where most searches meet
within 30 iterations."""
LAZY_STEPS = 8
"""Projection steps of the lazy search's one (:func:`lazy_path`). The lazy path's chords are
refined once at the end (:func:`densified`: as many pieces as the leaf's curvature asks,
whatever the step), so a longer step saves the projections of the moves the path does not
keep: 8 (0.4 rad) takes 29 % fewer projections per plan than 4 on dual_arm_carry (seeds
1-20, path lengths within 1 %), 19 % on romeo_placard (1-10), 30 % on pr2_two_hand (1-3),
none of their lazy paths failing the final check; at 10 romeo_placard's searches take
more iterations (40 against 23 per plan) and more projections than at 8."""
LAZY_RANGE = 4 * RANGE
"""Largest joint distance (rad) of one extension of the lazy search: 5 projected samples at
its step (a longer one gives longer paths, a shorter one more iterations)."""
LAZY_DRIFT = 0.005
"""The lazy search's guess (m) of how far a coarse chord moves the bodies bound together
by the grasps relative to each other (its deviation from the leaf; the refined path is
checked with the proven bound, :func:`rigid_drift`)."""
CHORD_DRIFT = 4.0
"""Safety factor of :func:`rigid_drift` over the leading-order bound (2.25)."""
SHORTCUT_SLACK = 0.1
"""A shortcut attempt on a sub-path at most this much longer than the distance between its
ends is given up before its move is projected (``shortcut``'s ``slack``): it could save
little, and a projected move costs a projection per step and a collision check. On
romeo-placard's closed-chain paths (44 of them, seeds 1-20) it halves the shortcuts' time
and leaves the paths 1 % longer."""


@dataclass
class _Tree:
    """Nodes (configurations on the leaf), their parents and the projected waypoints from
    the parent (both ends included)."""

    qs: list[np.ndarray] = field(default_factory=list)
    parents: list[int] = field(default_factory=list)
    pieces: list[np.ndarray] = field(default_factory=list)
    _coords: list[np.ndarray] = field(default_factory=list)

    def add(self, q: np.ndarray, parent: int, piece: np.ndarray, slots: np.ndarray) -> int:
        self.qs.append(q)
        self.parents.append(parent)
        self.pieces.append(piece)
        self._coords.append(q[slots])
        return len(self.qs) - 1

    def nearest(self, x: np.ndarray) -> int:
        d = np.asarray(self._coords) - x
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def branch(self, i: int) -> np.ndarray:
        """Waypoints from the root to node ``i``."""
        pieces = []
        while self.parents[i] >= 0:
            pieces.append(self.pieces[i])
            i = self.parents[i]
        out = [self.qs[i]]
        for p in reversed(pieces):
            out.extend(p[1:])
        return np.array(out)


@dataclass
class ClosedChainRRT:
    """Constrained RRTConnect on the leaf ``constraints`` holds (rhs set, e.g. through
    ``GraphConstraints.path``), moving the configuration ``slots`` (the robot joints);
    see the module docstring."""

    constraints: ConstraintSet
    validator: SegmentValidator
    rng: np.random.Generator
    slots: np.ndarray
    projection_step: float = 0.05
    range: float = RANGE
    rigid: frozenset[int] = frozenset()
    refine: bool = True
    """Whether chords are refined on the leaf (:func:`chord_on_leaf`); the lazy search
    (:func:`plan_in_closed_chain_leaf`) keeps them coarse."""
    extensions: int = 0
    """Extensions tried in the last :meth:`plan` (for diagnostics and tests)."""
    iterations: int = 0
    """Iterations run in the last :meth:`plan`."""

    def __post_init__(self) -> None:
        self.slots = np.asarray(self.slots, dtype=int)
        model = self.constraints.model
        self._lower = model.lowerPositionLimit[self.slots]
        self._upper = model.upperPositionLimit[self.slots]
        self._projector = ProgressiveProjector(self.constraints, self.projection_step)

    @property
    def model(self) -> pin.Model:
        return self.constraints.model

    def plan(self, qa: np.ndarray, qb: np.ndarray, iterations: int, deadline: float = math.inf) -> np.ndarray | None:
        """Waypoints of a collision-free path on the leaf from ``qa`` to ``qb`` (both on
        it, both ends exact), or ``None`` when the trees have not met within
        ``iterations`` iterations or when the clock (``time.monotonic``) passes
        ``deadline`` first."""
        qa, qb = np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)
        trees = (_Tree(), _Tree())
        trees[0].add(qa, -1, qa[None, :], self.slots)
        trees[1].add(qb, -1, qb[None, :], self.slots)
        self.extensions = self.iterations = 0
        grow, other = 0, 1
        for _ in range(iterations):
            if time.monotonic() > deadline:
                return None
            self.iterations += 1
            target = self._sample(qa)
            if target is not None:
                i_new, _ = self._extend(trees[grow], trees[grow].nearest(target[self.slots]), target, self.range)
                if i_new is not None:
                    q_new = trees[grow].qs[i_new]
                    j, reached = self._connect(trees[other], q_new, deadline)
                    if reached:
                        return self._path(trees, grow, i_new, j)
            grow, other = other, grow
        return None

    # -- the RRTConnect steps -----------------------------------------------------------
    def _sample(self, template: np.ndarray) -> np.ndarray | None:
        """A random configuration of the slots projected on the leaf (``None`` when the
        projection fails: the leaf has no point near it)."""
        q = template.copy()
        q[self.slots] = self._lower + self.rng.random(len(self.slots)) * (self._upper - self._lower)
        r = self.constraints.project(q)
        return r.q if r.success else None

    def _connect(self, tree: _Tree, target: np.ndarray, deadline: float) -> tuple[int, bool]:
        """Extend ``tree`` from its node nearest ``target`` toward it, piece after piece
        (each at most ``range`` long), until it gets there or stops short."""
        i = tree.nearest(target[self.slots])
        while time.monotonic() <= deadline:
            j, reached = self._extend(tree, i, target, self.range)
            if j is None:
                return i, False
            if reached:
                return j, True
            i = j
        return i, False

    def _extend(self, tree: _Tree, i: int, target: np.ndarray, length: float) -> tuple[int | None, bool]:
        """One projected straight move from node ``i`` toward ``target`` (on the leaf), cut
        at ``length`` of joint distance: the new node and whether it is ``target`` itself
        (``None`` when not even the first chord is valid)."""
        self.extensions += 1
        q0 = tree.qs[i]
        d = float(np.linalg.norm(target[self.slots] - q0[self.slots]))
        if d < 1e-9:
            return i, True
        whole = d <= length
        q1 = target if whole else pin.interpolate(self.model, q0, target, length / d)
        # no chord into a sample in collision is valid: the samples beyond are not projected
        projected = self._projector.project(q0, q1, self.validator.is_free)
        waypoints = projected.waypoints
        reached = whole and projected.success
        if reached:
            waypoints = waypoints.copy()
            waypoints[-1] = target  # the projected end is the target itself, up to the solver's threshold
        kept, whole_piece = self._valid_prefix(waypoints)
        if len(kept) < 2:
            return None, False
        return tree.add(kept[-1], i, kept, self.slots), reached and whole_piece

    def _valid_prefix(self, waypoints: np.ndarray) -> tuple[np.ndarray, bool]:
        """The waypoints (refined chords included) up to the first chord that leaves the
        leaf after refinement or collides, and whether that is all of them. The refined
        chords are checked as one path (``validator.valid_prefix``: distances carry over
        from chord to chord) and kept whole."""
        out, ends = [waypoints[0]], [0]  # ends: index in ``out`` of each chord's end
        for b in waypoints[1:]:
            chord = chord_on_leaf(self.constraints, out[-1], b) if self.refine else (out[-1], b)
            if chord is None:
                break
            out.extend(chord[1:])
            ends.append(len(out) - 1)
        valid = self.validator.valid_prefix(np.array(out), self.rigid)
        kept = max(i for i, e in enumerate(ends) if e <= valid)
        return np.array(out[:ends[kept] + 1]), kept == len(waypoints) - 1

    def _path(self, trees: tuple[_Tree, _Tree], grow: int, i_new: int, j: int) -> np.ndarray:
        """The start tree's branch, then the goal tree's branch reversed (they meet at the
        configuration ``i_new`` of tree ``grow`` = ``j`` of the other)."""
        a, b = (i_new, j) if grow == 0 else (j, i_new)
        start, goal = trees[0].branch(a), trees[1].branch(b)
        return np.vstack([start, goal[::-1][1:]])


def rigid_drift(constraints: ConstraintSet, validator: SegmentValidator, rigid: frozenset[int], span: float = 0.0) -> float:
    r"""Bound (m) on how much the collision pairs ``rigid`` (a held object and the link of a
    gripper holding it, the links of two grippers holding one object) close along one
    chord of a path on the leaf, for ``validator.with_rigid_drift``: their distance then
    certifies a chord from one query instead of the sum of their motions (a closed chain
    moves the object with both arms, yet keeps it in both grippers).

    On the leaf the two bodies keep their relative pose; off it, their relative pose
    differs from the leaf's by the residual :math:`e` of the constraints (the grasp's
    pose error :math:`[t, \log_3 R]`, or the object's root minus its substituted pose),
    which moves a point at most :math:`\lVert e \rVert (1 + \rho)`, :math:`\rho` the
    lever arm (``validator.rigid_reach``). Along a chord refined by
    :func:`chord_on_leaf` the residual is at most the leaf's threshold :math:`\tau` at
    both ends and at the midpoint; to leading order it is quadratic in the chord's
    parameter, and a quadratic bounded by :math:`\tau` at 0, 1/2 and 1 is bounded by
    :math:`1.25\,\tau` on [0, 1], so the relative pose changes by at most
    :math:`2.25\,\tau` from either end: :data:`CHORD_DRIFT` :math:`\tau (1 + \rho)`.
    Two gripper links are bound through the object by both grasps: their errors add and
    a rotation error acts over the distance between their joints too (at most ``span``,
    ``PlanningProblem.rigid_span``): :math:`2\,` :data:`CHORD_DRIFT`
    :math:`\tau (1 + \rho + \mathrm{span})` when ``span`` > 0."""
    tau = constraints.settings.error_threshold
    reach = validator.rigid_reach(rigid)
    one = CHORD_DRIFT * tau * (1.0 + reach)
    return max(one, 2.0 * CHORD_DRIFT * tau * (1.0 + reach + span)) if span > 0.0 else one


def chord_on_leaf(constraints: ConstraintSet, a: np.ndarray, b: np.ndarray, depth: int = REFINEMENTS) -> np.ndarray | None:
    r"""``[a, ..., b]``: the chord ``a -> b`` (both on the leaf) cut at projected points
    until the midpoint of every piece is within the leaf's error threshold :math:`\tau`;
    ``None`` when that takes more than ``2**depth`` pieces or a point projects far from
    the chord (a jump).

    The residual along a chord between two points of the leaf is quadratic in its length
    to leading order: a chord whose midpoint residual is :math:`r` is cut at once into
    :math:`n = \lceil \sqrt{}` :data:`CHORD_PIECES_MARGIN` :math:`r / \tau \rceil` even
    pieces (their midpoints :math:`\approx r / n^2`), where halving it again and again
    would project :math:`2^k - 1` points for the first power of two above that; a piece
    that is still off (a curvature that varies along the chord) is cut the same way."""
    model = constraints.model
    tau = constraints.settings.error_threshold
    r = constraints.residual(pin.interpolate(model, a, b, 0.5))
    if r <= tau:
        return np.array([a, b])
    if depth <= 0:
        return None
    n = min(2 ** depth, max(2, int(math.ceil(math.sqrt(CHORD_PIECES_MARGIN * r / tau)))))
    length = float(pin.distance(model, a, b))
    points = [a]
    for i in range(1, n):
        guess = pin.interpolate(model, a, b, i / n)
        p = constraints.project(guess, wrap_angles=False)
        if not p.success or pin.distance(model, p.q, guess) > 0.5 * length / (n - 1):
            return None
        points.append(p.q)
    points.append(b)
    left = depth - int(math.ceil(math.log2(n)))
    out = [a]
    for p, q in zip(points[:-1], points[1:]):
        piece = chord_on_leaf(constraints, p, q, left)
        if piece is None:
            return None
        out.extend(piece[1:])
    return np.array(out)


def chords_on_leaf(constraints: ConstraintSet, waypoints: np.ndarray) -> np.ndarray | None:
    """``waypoints`` (all on the leaf) with every chord refined by :func:`chord_on_leaf`;
    ``None`` when one cannot be."""
    out = [waypoints[0]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        chord = chord_on_leaf(constraints, a, b)
        if chord is None:
            return None
        out.extend(chord[1:])
    return np.array(out)


def plan_in_closed_chain_leaf(motion: LeafMotion, qa: np.ndarray, qb: np.ndarray, validator: SegmentValidator,
                              rng: np.random.Generator, iterations: int, slots: np.ndarray,
                              rigid: frozenset[int] = frozenset(), deadline: float = math.inf,
                              shortcuts: bool = True) -> np.ndarray | None:
    """Waypoints of a valid path from ``qa`` to ``qb`` on the closed-chain leaf of
    ``motion``, or ``None`` when the trees have not met within ``iterations`` iterations
    (or before ``deadline``, a safety limit). ``validator``: the leaf's
    (``PlanningProblem.leaf_validator``).

    Lazy first (:func:`lazy_path`): the search and its shortcuts move in steps of
    :data:`LAZY_STEPS` projection steps with coarse chords, and only the path found is
    refined and checked with ``validator``; when that check fails, the fine search
    (:class:`ClosedChainRRT`, then ``shortcut.py``) plans with the iterations left.
    ``shortcuts=False`` returns both searches' paths unshortened (``planner.shortcuts``)."""
    if iterations <= 0:
        return None
    path, used = lazy_path(motion, qa, qb, validator, rng, iterations, slots, rigid, deadline, shortcuts)
    if path is not None or used >= iterations or time.monotonic() > deadline:
        return path
    planner = ClosedChainRRT(motion.constraints, validator, rng, slots, motion.projection_step, rigid=rigid)
    path = planner.plan(qa, qb, iterations - used, deadline)
    if path is None or not shortcuts:
        return path
    # the straight move between the ends was tried first (``PlanningProblem.connect``)
    return shortened(path, motion, validator, rng, rigid, whole_first=False)


def lazy_path(motion: LeafMotion, qa: np.ndarray, qb: np.ndarray, validator: SegmentValidator,
              rng: np.random.Generator, iterations: int, slots: np.ndarray, rigid: frozenset[int] = frozenset(),
              deadline: float = math.inf, shortcuts: bool = True) -> tuple[np.ndarray | None, int]:
    r"""``(path, iterations used)``: a lazy search of the closed-chain leaf. Most of a
    search's projections go into extensions and shortcuts that the path found does not
    keep, and at the fine step the leaf's curvature, not the step, decides how many
    samples a chord needs; so the search (:class:`ClosedChainRRT`) and its shortcuts
    project at :data:`LAZY_STEPS` times the step, their extensions :data:`LAZY_RANGE`
    long, without refining chords, the pairs
    ``rigid`` switched off (off the leaf, a coarse chord moves the bar against the fingers
    holding it by its deviation, of a few millimetres). The path they find is then made
    what a plan needs once: each coarse chord refined (:func:`densified`), the whole
    checked with ``validator`` and its rigid pairs. ``path`` is ``None`` when the search
    fails or that check does (a coarse chord close to an obstacle)."""
    coarse, lazy = _lazy(motion, validator, rigid)
    # an extension as long as its step is coarse: as many projected samples as the fine one's
    planner = ClosedChainRRT(motion.constraints, lazy, rng, slots, coarse.projection_step, LAZY_RANGE, rigid, refine=False)
    path = planner.plan(qa, qb, iterations, deadline)
    if path is None:
        return None, planner.iterations
    if shortcuts:
        path = shortcut(path, coarse, lazy, rng, rigid=rigid, whole_first=False, slack=SHORTCUT_SLACK)
    return densified(path, motion, validator, rigid), planner.iterations


def lazy_straight(motion: LeafMotion, qa: np.ndarray, qb: np.ndarray, validator: SegmentValidator,
                  rigid: frozenset[int] = frozenset(), shorter_than: float = math.inf) -> np.ndarray | None:
    """The straight move ``qa -> qb`` on the closed-chain leaf of ``motion`` when it is
    valid (``motion.straight``'s waypoints, refined), else ``None``, found lazily: the move
    is projected at :data:`LAZY_STEPS` times the step and checked as :func:`lazy_path`'s
    search checks, and only a move that passes is refined and checked with ``validator``
    (most straight moves a planner tries collide: those cost a coarse projection only).
    A coarse projection that fails (a jump at the coarse step) leaves it to the fine one.
    ``shorter_than``: ``None`` too when the move is not shorter than that (a shortcut),
    found before it is checked (the coarse move first: refining only lengthens it)."""
    coarse, lazy = _lazy(motion, validator, rigid)
    projected = coarse.projected(qa, qb, lazy.is_free)
    if projected.reason == "rejected":  # a coarse sample collides: so does the move refined from them
        return None
    if not projected.success:
        w = motion.straight(qa, qb, validator.is_free)
        return w if w is not None and motion.length(w) < shorter_than and validator.is_valid_path(w, check_start=False, rigid=rigid) else None
    w = projected.waypoints.copy()
    w[-1] = qb  # the projected end is qb itself, up to the solver's threshold
    if motion.length(w) >= shorter_than or not lazy.is_valid_path(w, check_start=False, rigid=rigid):
        return None
    dense = densified(w, motion, validator, rigid)
    return dense if dense is not None and motion.length(dense) < shorter_than else None


def _lazy(motion: LeafMotion, validator: SegmentValidator, rigid: frozenset[int]) -> tuple[LeafMotion, SegmentValidator]:
    """The lazy search's motion (:data:`LAZY_STEPS` times the step, chords not refined) and
    validator (the ``rigid`` pairs off, their group's bound with :data:`LAZY_DRIFT`)."""
    coarse = dataclasses.replace(motion, projection_step=LAZY_STEPS * motion.projection_step, refine_chords=False)
    return coarse, lazy_validator(validator, rigid)


def lazy_validator(validator: SegmentValidator, rigid: frozenset[int]) -> SegmentValidator:
    """The lazy search's view of ``validator``: the ``rigid`` pairs off, their group's bound
    with :data:`LAZY_DRIFT` (a view kept by ``validator``: built once per scene)."""
    margins = validator.margins.copy()
    margins[list(rigid)] = -np.inf
    return validator.with_margin(margins).with_rigid_drift(LAZY_DRIFT)


def densified(path: np.ndarray, motion: LeafMotion, validator: SegmentValidator,
              rigid: frozenset[int] = frozenset()) -> np.ndarray | None:
    """``path`` (on the leaf) with each chord cut at projected midpoints until it is on the
    leaf (:func:`chord_on_leaf`: as many samples as the leaf's curvature asks, no more),
    or where that jumps replaced by its projected straight move (``motion.straight``),
    when the result is valid; ``None`` when a chord does neither or the result collides."""
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        w = chord_on_leaf(motion.constraints, a, b)
        if w is None:
            w = motion.straight(a, b)
        if w is None:
            return None
        out.extend(w[1:])
    dense = np.array(out)
    return dense if validator.is_valid_path(dense, check_start=False, rigid=rigid) else None


def closed_chain_iterations(budget: float) -> int:
    """The iteration budget of a closed-chain search given ``budget`` seconds of planning
    (:data:`ITERATIONS_PER_SECOND`)."""
    return int(math.ceil(ITERATIONS_PER_SECOND * budget))


def shortened(path: np.ndarray, motion: LeafMotion, validator: SegmentValidator, rng: np.random.Generator,
              rigid: frozenset[int] = frozenset(), whole_first: bool = True) -> np.ndarray:
    """``path`` after random shortcuts (projected straight moves, ``shortcut.py``), its
    chords refined as the planner's are (:func:`chord_on_leaf`; a refined chord is
    collision-checked again); ``path`` itself when a chord cannot be refined. ``whole_first``:
    as ``shortcut``'s."""
    short = shortcut(path, motion, validator, rng, rigid=rigid, whole_first=whole_first, slack=SHORTCUT_SLACK)
    out = [short[0]]
    for a, b in zip(short[:-1], short[1:]):
        chord = chord_on_leaf(motion.constraints, a, b)
        if chord is None or (len(chord) > 2 and not validator.is_valid_path(chord, check_start=False, rigid=rigid)):
            return path
        out.extend(chord[1:])
    return np.array(out)
