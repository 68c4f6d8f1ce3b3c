"""Planning inside one explicit leaf with RRTConnect (Kuffner and LaValle, 2000), driven
by the planning problem's random generator.

An explicit leaf (:class:`~manipulation.planning.leaves.base.ReducedLeaf`) is planned in the box
of its free robot joints; the objects are placed by the explicit constraints, a held one
following its gripper in the collision model. A motion between two points of the box is
the lifted path of the straight move (see ``leaf.py``), each of its straight pieces
collision-checked with the proven motion bound (``validation.py``) in the direction the
path will run, so that what the planner accepts is exactly what the plan file holds.

The algorithm is OMPL's ``RRTConnect`` (same range, same growth and connection rules):
two trees, from the start and from the goal, take turns; the growing tree extends its
node nearest (Euclidean in the box) to a uniform sample by at most ``range``; the other
tree then extends toward the new node greedily until it reaches it (a path) or is
trapped. It is ``planner.leaf_planner: builtin``, the alternative to OMPL's own
(``leaves/ompl.py``, the default), whose samples come from OMPL's process-wide generator
(reseeded from the plan's seed) since the installed python bindings cannot give a
planner another state sampler. Every sample here comes from the ``np.random.Generator``
it is given. The nearest
node is the first of the smallest distances, so ties are broken the same way every time.

A leaf with implicit constraints left (a closed chain: an object held by two grippers)
is planned by ``closed_chain.py``.
"""

from __future__ import annotations

import time
from enum import Enum

import numpy as np

from manipulation.planning.leaves.base import ReducedLeaf, lifted_polyline
from manipulation.planning.validation.segment import SegmentValidator


class _Grown(Enum):
    TRAPPED = 0  # the move toward the target collides
    ADVANCED = 1  # moved ``range`` toward the target
    REACHED = 2  # the target is a node now


class _Tree:
    """Nodes in the box of a leaf's coordinates, with their parents; ``forward``: paths run
    from the root (start tree) or to it (goal tree)."""

    def __init__(self, root: np.ndarray, forward: bool) -> None:
        self.xs = np.empty((64, len(root)))
        self.xs[0] = root
        self.parents = [-1]
        self.forward = forward

    def __len__(self) -> int:
        return len(self.parents)

    def add(self, x: np.ndarray, parent: int) -> int:
        n = len(self.parents)
        if n == len(self.xs):
            self.xs = np.vstack([self.xs, np.empty_like(self.xs)])
        self.xs[n] = x
        self.parents.append(parent)
        return n

    def nearest(self, x: np.ndarray) -> int:
        d = self.xs[:len(self.parents)] - x
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def branch(self, i: int) -> np.ndarray:
        """The nodes from the root to ``i``."""
        out = []
        while i >= 0:
            out.append(self.xs[i])
            i = self.parents[i]
        return np.array(out[::-1])


def lifted_motion_valid(leaf: ReducedLeaf, validator: SegmentValidator, x0: np.ndarray, x1: np.ndarray,
                        rigid: frozenset[int]) -> bool:
    """The lifted path of the straight move ``x0 -> x1`` in ``leaf`` valid after its start."""
    return validator.is_valid_path(leaf.lifted_path(x0, x1), check_start=False, rigid=rigid)


class _RRTConnect:
    def __init__(self, leaf: ReducedLeaf, validator: SegmentValidator, rigid: frozenset[int], range_: float) -> None:
        self.leaf, self.validator, self.rigid, self.range = leaf, validator, rigid, range_

    def motion_valid(self, x0: np.ndarray, x1: np.ndarray) -> bool:
        return lifted_motion_valid(self.leaf, self.validator, x0, x1, self.rigid)

    def grow(self, tree: _Tree, target: np.ndarray) -> tuple[_Grown, int]:
        """Extend ``tree`` from its node nearest to ``target`` by at most the range."""
        i = tree.nearest(target)
        near = tree.xs[i]
        d = float(np.linalg.norm(target - near))
        reached = d <= self.range
        x = target.copy() if reached else near + (target - near) * (self.range / d)
        if d == 0.0:
            return _Grown.REACHED, i
        if not (self.motion_valid(near, x) if tree.forward else self.motion_valid(x, near)):
            return _Grown.TRAPPED, -1
        return (_Grown.REACHED if reached else _Grown.ADVANCED), tree.add(x, i)

    def solve(self, x0: np.ndarray, x1: np.ndarray, rng: np.random.Generator, deadline: float) -> np.ndarray | None:
        """Nodes of a path from ``x0`` to ``x1``, or ``None`` at the deadline."""
        trees = (_Tree(x0, True), _Tree(x1, False))
        lower, upper = self.leaf.lower, self.leaf.upper
        k = 0
        while time.monotonic() < deadline:
            grow, other = trees[k % 2], trees[1 - k % 2]
            k += 1
            sample = lower + rng.random(len(lower)) * (upper - lower)
            grown, i = self.grow(grow, sample)
            if grown is _Grown.TRAPPED:
                continue
            target = grow.xs[i].copy()
            connected = _Grown.ADVANCED
            while connected is _Grown.ADVANCED:
                connected, j = self.grow(other, target)
            if connected is _Grown.REACHED:
                start, goal = (grow, other) if grow.forward else (other, grow)
                a, b = (i, j) if grow.forward else (j, i)
                return np.vstack([start.branch(a), goal.branch(b)[::-1][1:]])  # the meeting node once
        return None


def plan_in_reduced_leaf(leaf: ReducedLeaf, q0: np.ndarray, q1: np.ndarray, validator: SegmentValidator,
                         rng: np.random.Generator, timeout: float, range_: float = 0.5,
                         rigid: frozenset[int] = frozenset()) -> np.ndarray | None:
    """Lifted waypoints of a collision-free path in ``leaf`` from ``q0`` to ``q1`` (both on
    the leaf), or ``None`` when RRTConnect finds none within ``timeout`` seconds; the
    samples come from ``rng`` (same generator state, same path). ``rigid``: collision
    pairs that keep their relative pose on the leaf (see
    ``validation.ContinuousValidator``)."""
    planner = _RRTConnect(leaf, validator, rigid, range_)
    xs = planner.solve(leaf.coordinates(q0), leaf.coordinates(q1), rng, time.monotonic() + timeout)
    if xs is None:
        return None
    path = lifted_polyline(leaf, xs)
    path[0], path[-1] = q0, q1  # exactly where the neighbouring segments meet
    return path
