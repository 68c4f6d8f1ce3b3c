"""Planning inside one explicit leaf with OMPL's RRTConnect (``planner.leaf_planner:
ompl``, the default).

An explicit leaf (:class:`~manipulation.planning.leaves.base.ReducedLeaf`) is planned in the box
of its free robot joints (a ``RealVectorStateSpace`` with the joint bounds); the objects
are placed by the explicit constraints, a held one following its gripper in the
collision model. OMPL's motions are checked by our own motion validator, in the
direction OMPL asks for (its goal tree grows backwards): a motion is the lifted path of
the straight move (see ``leaf.py``), each of its straight pieces collision-checked with
the proven motion bound (``validation.py``), so that what OMPL accepts is exactly what
the plan file will hold (``leaf_rrt.lifted_motion_valid``, shared with the built-in
planner).

OMPL's random numbers come from one process-wide generator of seeds: every RNG that OMPL
creates (a planner's, a state sampler's) takes the next seed it draws. The python
bindings cannot give a planner a sampler of ours, but every leaf builds its planner and
space anew, so reseeding that generator at the start of each plan (:func:`seed_ompl`)
gives every OMPL draw of the plan from the plan's seed alone: the same seed gives the
same plan in a fresh process and after any other plan in the same one.
``planner.leaf_planner: builtin`` (``leaves/builtin.py``) runs the same algorithm on the
plan's own generator.
"""

from __future__ import annotations

import numpy as np

from manipulation.planning.leaves.base import ReducedLeaf, lifted_polyline
from manipulation.planning.leaves.builtin import lifted_motion_valid
from manipulation.planning.validation.segment import SegmentValidator

def seed_ompl(seed: int) -> None:
    """Restart OMPL's generator of seeds from ``seed``: the RNGs created from now on (those
    of the leaves planned next) draw what they draw in a fresh process seeded so.

    OMPL logs an error when its generator is reseeded after a first draw (RNGs created
    before keep their streams); no RNG outlives a leaf here, so the log is silenced for
    the call."""
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)  # OMPL treats 0 as "no seed given"
    ou.setLogLevel(ou.LOG_ERROR)


def plan_in_reduced_leaf_ompl(leaf: ReducedLeaf, q0: np.ndarray, q1: np.ndarray, validator: SegmentValidator,
                              timeout: float, range_: float = 0.5, rigid: frozenset[int] = frozenset()) -> np.ndarray | None:
    """Lifted waypoints of a collision-free path in ``leaf`` from ``q0`` to ``q1`` (both on
    the leaf), or ``None`` when RRTConnect finds none within ``timeout`` seconds.
    ``rigid``: collision pairs that keep their relative pose on the leaf (see
    ``validation.ContinuousValidator``)."""
    from ompl import base as ob, geometric as og, util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    x0, x1 = leaf.coordinates(q0), leaf.coordinates(q1)
    if not (validator.is_free(leaf.lift(x0)) and validator.is_free(leaf.lift(x1))):
        # an end out of the free space (closer than its margins): no path, which RRTConnect
        # would only say on the terminal ("start tree could not be initialized")
        return None
    n = leaf.dimension
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i, (lo, hi) in enumerate(zip(leaf.lower, leaf.upper)):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)

    def coords(state) -> np.ndarray:
        return np.array([state[i] for i in range(n)])

    class LiftedMotion(ob.MotionValidator):
        def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
            return bool(lifted_motion_valid(leaf, validator, coords(s1), coords(s2), rigid))

    si.setStateValidityChecker(lambda state: bool(validator.is_free(leaf.lift(coords(state)))))
    si.setMotionValidator(LiftedMotion(si))
    si.setup()
    start, goal = space.allocState(), space.allocState()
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
