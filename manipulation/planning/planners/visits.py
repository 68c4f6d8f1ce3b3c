r"""The ``visit`` planner: a task goal (``goal.visit``, ``docs/drilling.md``) as a sequence
of graph transitions, one grasp and one release of each handle by its tool.

1. **Reach.** For every handle: the stand-off configuration (the grasp transition's
   ``pregrasp`` waypoint: the tool on the handle's x axis, ``clearance`` back, the part
   where it is), projected from the home configuration first, then from random postures
   of the tool's robot; the bottom configuration (the grasp state, the rotation about the
   free axis kept from the stand-off); and the insertion between them, straight along
   the axis: configurations projected on the pregrasp at clearances decreasing by at
   most :data:`INSERTION_STEP` (each from the previous one), so that the tool tip stays
   on the axis between samples to second order. Every handle is tried; those with no
   collision-free stand-off, bottom or insertion fail the plan (exit 3), each named with
   its reason.
2. **Order.** ``given``: the order written; ``shortest``: the tour of least estimated
   transit time between stand-offs (``tour.py``).
3. **Motions.** Per handle: transit to the stand-off (``g > h | S_01``: straight or
   RRTConnect, shortened), the insertion (``_12``), the dwell (the grasp state's loop,
   ``goal.dwell_s`` at rest), the retraction (``g < h | S'_21``: the insertion
   reversed), the exit of the stand-off (``_10``, no motion); then, with
   ``return_home``, the transit back to the init joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.constraints import Comparison, ConstraintSet, ExplicitLockedJoint, Implicit, pregrasp
from manipulation.graph import PreGrasp, Transition
from manipulation.graph.tasks import VisitTarget, visit_targets
from manipulation.planning.plan_file import Segment
from manipulation.planning.problem import PlanningProblem
from manipulation.planning.timing import limits_of, tangent_slice
from manipulation.planning.tour import shortest_order, transit_estimate

REACH_ATTEMPTS = 30  # stand-off projections per handle (the first from home)
INSERTION_STEP = 0.005  # m between two insertion samples
TRANSIT_BUDGET = 3.0  # s of RRTConnect per transit, at least


@dataclass(frozen=True)
class Reach:
    """How a tool reaches one handle: its grasp and release transitions, the stand-off and
    bottom configurations and the insertion path between them."""

    target: VisitTarget
    grasp: Transition
    release: Transition
    standoff: np.ndarray
    bottom: np.ndarray
    insertion: np.ndarray  # (k, nq), standoff first, bottom last


class Unreachable(Exception):
    """A handle the tool cannot visit, with the reason."""


def plan_visits(pp: PlanningProblem, progress=None) -> list[Segment]:
    """Segments of the whole visit task; :class:`~manipulation.errors.PlanningFailed`
    naming every handle that cannot be visited, after trying them all."""
    targets = visit_targets(pp.scene)
    reaches, failures = [], []
    for t in targets:
        pp.check_time()
        try:
            reaches.append(reach(pp, t))
        except Unreachable as e:
            failures.append(f"'{t.handle}' by '{t.gripper}': {e}")
        if progress is not None:
            progress(pp.diagnostics)
    if failures:
        raise pp.failed(f"{len(failures)} of the {len(targets)} handles to visit cannot be reached, the others can: "
                        + "; ".join(failures) + ". Move the part or the robot, or change the handle's pose or clearance")
    order = visit_order(pp, reaches)
    segments: list[Segment] = []
    q = pp.q_start
    home = pp.scene.problem.goal.return_home
    for i, k in enumerate(order):
        segments += visit_segments(pp, reaches[k], q, transit_budget(pp, len(order) - i + home))
        q = reaches[k].standoff
    if home:
        segments += _transit_home(pp, q, transit_budget(pp, 1))
    return segments


def transit_budget(pp: PlanningProblem, transits_left: int) -> float:
    """Seconds of RRTConnect for the next transit: an equal share of the time left to the
    plan among the transits still to plan, and at least :data:`TRANSIT_BUDGET`. A transit
    has no alternative (every handle must be visited), so a long one, from a start far from
    the part, may use the time the others did not need."""
    return max(TRANSIT_BUDGET, pp.time_left() / max(1, transits_left))


def visit_order(pp: PlanningProblem, reaches: list[Reach]) -> list[int]:
    """Indices of ``reaches`` in the order of ``goal.order``."""
    goal = pp.scene.problem.goal
    if goal.order == "given" or len(reaches) < 2:
        return list(range(len(reaches)))
    return shortest_order(transit_costs(pp, [r.standoff for r in reaches]), goal.return_home)


def transit_costs(pp: PlanningProblem, standoffs: list[np.ndarray]) -> np.ndarray:
    """Estimated transit durations between the stand-offs, home last (``tour.py``)."""
    p = pp.settings
    robots = pp.scene.robot_slice()
    limits = limits_of(pp.model, robots, p.max_velocity_scale, p.max_acceleration)
    # the displacement on the joints' Lie groups: a planar root's (cos, sin) pair is one
    # yaw velocity, and the limits are per tangent column
    cols = tangent_slice(pp.model, robots)
    stops = list(standoffs) + [pp.q_start]
    zero = np.zeros(cols.stop - cols.start)
    return np.array([[transit_estimate(zero, pin.difference(pp.model, a, b)[cols], limits) for b in stops] for a in stops])


# ---------------------------------------------------------------------------- reach
def visit_transitions(pp: PlanningProblem, target: VisitTarget) -> tuple[Transition, Transition]:
    """The grasp of ``target`` from the start state and the release back to it."""
    pair = (target.gripper, target.handle)
    candidates = [t for t in pp.graph.out_transitions(pp.start_state)
                  if t.grasp == pair and t.direction == "grasp" and t.level_set is None and not t.name.endswith("_ls")]
    if not candidates:
        raise Unreachable(f"the graph has no grasp of it from the state '{pp.start_state}'")
    grasp = candidates[0]
    release = next(t for t in pp.graph.out_transitions(grasp.target)
                   if t.grasp == pair and t.direction == "release" and t.target == pp.start_state
                   and not t.name.endswith("_ls"))
    return grasp, release


def reach(pp: PlanningProblem, target: VisitTarget) -> Reach:
    """The stand-off, bottom and insertion of ``target`` (module docstring, 1); raises
    :class:`Unreachable` with the reason."""
    grasp, release = visit_transitions(pp, target)
    to_standoff, insert = (pp.graph.transition(n) for n in grasp.chain)
    robot = pp.scene.grippers[target.gripper].robot
    solved, collisions = 0, {}
    no_insertion = ""
    for attempt in range(REACH_ATTEMPTS):
        pp.check_time()
        guess = pp.q_start if attempt == 0 else pp.random_robot(pp.q_start, robot)
        r = pp.constraints.target(to_standoff.name, pp.q_start).project(guess)
        if not r.success:
            pp.diagnostics.projection_failures[to_standoff.name] += 1
            continue
        solved += 1
        standoff = r.q
        if not pp.validator_for(to_standoff.name).is_free(standoff):
            pp.diagnostics.collision_failures[to_standoff.name] += 1
            contact = _first_contact(pp, standoff)
            collisions[contact] = collisions.get(contact, 0) + 1
            continue
        path = insertion_path(pp, target, insert, standoff)
        if path is None:
            no_insertion = "no straight insertion from a collision-free stand-off to the bottom"
            continue
        return Reach(target, grasp, release, standoff, path[-1], path)
    if not solved:
        raise Unreachable(f"out of reach: no posture of '{robot}' puts the tool at the stand-off "
                          f"({REACH_ATTEMPTS} tries)")
    if collisions:
        worst = max(collisions, key=collisions.get)
        raise Unreachable(f"in collision at the stand-off ({worst}, in {collisions[worst]} of {solved} postures "
                          "that reach it)")
    raise Unreachable(no_insertion)


def _first_contact(pp: PlanningProblem, q: np.ndarray) -> str:
    contacts = pp.validator.checker.contacts(q)
    if contacts:
        c = contacts[0]
        return f"{c.owner_a} touches {c.owner_b}"
    return "closer than planner.security_margin to another body"


def insertion_path(pp: PlanningProblem, target: VisitTarget, insert: Transition, standoff: np.ndarray) -> np.ndarray | None:
    """Configurations from ``standoff`` to the bottom, the tool on the handle's axis at
    each (module docstring, 1); ``None`` when one does not project or the path collides."""
    r = pp.constraints.target(insert.name, standoff).project(standoff)
    if not r.success:
        pp.diagnostics.projection_failures[insert.name] += 1
        return None
    bottom = r.q
    clearance = _clearance(pp, insert.source, target)
    n = max(1, math.ceil(clearance / INSERTION_STEP))
    path = [standoff]
    for k in range(1, n):
        cs = _on_axis(pp, target, clearance * (1 - k / n), standoff)
        rk = cs.project(path[-1], wrap_angles=False)
        if not rk.success:
            pp.diagnostics.projection_failures[insert.name] += 1
            return None
        path.append(rk.q)
    path.append(bottom)
    path_array = np.array(path)
    if not pp.validator_for(insert.name).is_valid_path(path_array, check_start=False):
        pp.diagnostics.collision_failures[insert.name] += 1
        return None
    return path_array


def _clearance(pp: PlanningProblem, waypoint_state: str, target: VisitTarget) -> float:
    return next(c.clearance for c in pp.graph.state(waypoint_state).constraints
                if isinstance(c, PreGrasp) and c.handle == target.handle)


def _on_axis(pp: PlanningProblem, target: VisitTarget, clearance: float, standoff: np.ndarray) -> ConstraintSet:
    """The tool ``clearance`` back on the handle's axis, turned about the free axis as at
    ``standoff``, every object as at ``standoff``."""
    scene = pp.scene
    handle = scene.handles[target.handle]
    f = pregrasp(scene.model, scene.grippers[target.gripper].frame_id, handle.frame_id, clearance, name="on axis")
    comparison = [Comparison.EQUAL_TO_ZERO if m else Comparison.EQUALITY for m in handle.mask]
    locks = [ExplicitLockedJoint(scene.model, o.joint_id, standoff[o.idx_q:o.idx_q + 7], name=f"fixed {name}")
             for name, o in scene.objects.items()]
    cs = ConstraintSet(scene.model, [Implicit(f, tuple(comparison), 0, "on axis")], locks, pp.constraints.settings)
    cs.set_rhs_from(standoff, ["on axis"])
    return cs


# ---------------------------------------------------------------------------- motions
def visit_segments(pp: PlanningProblem, r: Reach, q: np.ndarray, budget: float = TRANSIT_BUDGET) -> list[Segment]:
    """Transit from ``q`` (at most ``budget`` s of RRTConnect), insertion, dwell,
    retraction, exit of the stand-off."""
    to_standoff, insert = (pp.graph.transition(n) for n in r.grasp.chain)
    retract, leave = (pp.graph.transition(n) for n in r.release.chain)
    transit = pp.connect(to_standoff.name, q, r.standoff, budget)
    if transit is None:
        raise pp.failed(f"no collision-free transit to the stand-off of '{r.target.handle}' within "
                        f"{budget:.3g} s of RRTConnect; give the plan more time (planner.timeout or --timeout) or start nearer the part")
    dwell = next(t for t in pp.graph.out_transitions(r.grasp.target) if t.is_loop)
    still = np.zeros(1)
    return [
        _segment(to_standoff, transit),
        _segment(insert, r.insertion),
        Segment(dwell.name, dwell.source, dwell.target, np.array([r.bottom, r.bottom]), np.zeros(2)),
        _segment(retract, r.insertion[::-1].copy()),
        Segment(leave.name, leave.source, leave.target, r.standoff[None, :].copy(), still),
    ]


def _segment(t: Transition, path: np.ndarray) -> Segment:
    return Segment(t.name, t.source, t.target, path, np.zeros(len(path)))


def _transit_home(pp: PlanningProblem, q: np.ndarray, budget: float) -> list[Segment]:
    loop = next(t for t in pp.graph.out_transitions(pp.start_state) if t.is_loop)
    path = pp.connect(loop.name, q, pp.q_start, budget)
    if path is None:
        raise pp.failed(f"no collision-free transit home within {budget:.3g} s of RRTConnect; "
                        "give the plan more time (planner.timeout or --timeout)")
    return [_segment(loop, path)]


def is_dwell(pp_graph, segment: Segment) -> bool:
    """Whether ``segment`` is a dwell: a loop of a state where a tool is on a handle."""
    t = pp_graph.transition(segment.transition)
    return t.is_loop and bool(pp_graph.state(t.source).grasps)
