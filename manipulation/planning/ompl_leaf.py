"""Planning inside one leaf with OMPL's RRTConnect.

An explicit leaf (:class:`~manipulation.planning.leaf.ReducedLeaf`) is planned in the box
of its free robot joints (a ``RealVectorStateSpace`` with the joint bounds); the objects
are placed by the explicit constraints, a held one following its gripper in the
collision model. OMPL's motions are checked by our own motion validator: a motion is
the lifted path of the straight move (see ``leaf.py``), each of its straight pieces
collision-checked with the proven motion bound (``validation.py``), so that what OMPL
accepts is exactly what the plan file will hold.

A leaf with implicit constraints left (a closed chain: an object held by two grippers)
is not planned here: the planners move in it by straight moves projected step by step
(``leaf.LeafMotion``); none of the bundled problems has a path inside such a leaf.

OMPL's random numbers come from one process-wide seed that must be set before any other
OMPL call (:func:`seed_ompl`); planning never depends on the clock except through the
time limit, so a seeded process plans the same paths.
"""

from __future__ import annotations

import numpy as np

from manipulation.planning.leaf import ReducedLeaf
from manipulation.planning.validation import SegmentValidator

_seeded: int | None = None


def seed_ompl(seed: int) -> None:
    """Seed OMPL, once per process: a later call changes nothing (OMPL ignores seeds set
    after its first random draw), so only a process's first plan repeats bit for bit."""
    global _seeded
    from ompl import util as ou

    if _seeded is None:
        ou.RNG.setSeed(int(seed) + 1)  # OMPL treats 0 as "no seed given"
        ou.setLogLevel(ou.LOG_ERROR)
        _seeded = int(seed)


def _ompl():
    from ompl import base as ob, geometric as og, util as ou

    ou.setLogLevel(ou.LOG_ERROR)

    return ob, og


def plan_in_reduced_leaf(leaf: ReducedLeaf, q0: np.ndarray, q1: np.ndarray, validator: SegmentValidator,
                         timeout: float, range_: float = 0.5, rigid: frozenset[int] = frozenset()) -> np.ndarray | None:
    """Lifted waypoints of a collision-free path in ``leaf`` from ``q0`` to ``q1`` (both on
    the leaf), or ``None`` when RRTConnect finds none within ``timeout`` seconds.
    ``rigid``: collision pairs that keep their relative pose on the leaf (see
    ``validation.ContinuousValidator``)."""
    ob, og = _ompl()
    n = len(leaf.slots)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i, (lo, hi) in enumerate(zip(leaf.lower, leaf.upper)):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)

    def coords(state) -> np.ndarray:
        return np.array([state[i] for i in range(n)])

    def valid(state) -> bool:
        return bool(validator.is_free(leaf.lift(coords(state))))

    class LiftedMotion(ob.MotionValidator):
        def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
            return bool(_lifted_motion_valid(leaf, coords(s1), coords(s2), validator, rigid))

    si.setStateValidityChecker(valid)
    motion = LiftedMotion(si)
    si.setMotionValidator(motion)
    si.setup()
    start, goal = space.allocState(), space.allocState()
    x0, x1 = leaf.coordinates(q0), leaf.coordinates(q1)
    for i in range(n):
        start[i] = float(x0[i])
        goal[i] = float(x1[i])
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(si)
    planner.setRange(range_)
    planner.setProblemDefinition(pdef)
    planner.setup()
    planner.solve(float(timeout))
    if not pdef.hasExactSolution():
        return None
    path = pdef.getSolutionPath()
    xs = np.array([coords(path.getState(k)) for k in range(path.getStateCount())])  # copy before the path dies
    path = lifted_polyline(leaf, xs)
    path[0], path[-1] = q0, q1  # exactly where the neighbouring segments meet
    return path


def lifted_polyline(leaf: ReducedLeaf, xs: np.ndarray) -> np.ndarray:
    """The lifted path through the reduced points ``xs`` (each straight move lifted)."""
    out = [leaf.lift(xs[0])]
    for a, b in zip(xs[:-1], xs[1:]):
        out.extend(leaf.lifted_path(a, b)[1:])
    return np.array(out)


def _lifted_motion_valid(leaf: ReducedLeaf, x0: np.ndarray, x1: np.ndarray, validator: SegmentValidator,
                         rigid: frozenset[int]) -> bool:
    qs = leaf.lifted_path(x0, x1)
    return validator.is_valid_path(qs, check_start=False, rigid=rigid)

