"""Mechanisms of the manipulation RRT, each on a small case."""

import numpy as np
import pinocchio as pin

from manipulation.planning.planners.rrt import ManipulationRRT, Tree
from manipulation.planning.planners.sequence import Step
from manipulation.planning.problem import PlanningProblem

from ..conftest import scene_of


def _grasp_end(rrt: ManipulationRRT, q: np.ndarray, seed_attempts: int = 20):
    """A configuration holding the box where it lies, reached from ``q`` through the grasp."""
    pp = rrt.pp
    t = next(t for t in pp.graph.out_transitions(pp.start_state) if t.is_waypoint_transition and t.direction == "grasp")
    for attempt in range(seed_attempts):
        rrt.extender.q_rand = pp.random_robot(q)
        rrt.extender.placement = rrt.extender.rotation = None
        crossed = rrt.extender.cross(Step(t, "box", False), q, attempt)
        if crossed is not None:
            segments = rrt._straight_pending(crossed, 1.0)
            if segments is not None:
                return t, segments[-1].waypoints[-1]
    raise AssertionError("no grasp of the box from the start")


def test_trees_join_across_a_waypoint_transition():
    # HPP's connect over the edges between two states: a node of the other tree in the
    # grasped state, on the leaf of the grasp through the start, is joined by the chain
    pp = PlanningProblem.of(scene_of("ur3_box_table"), 0, 60.0)
    rrt = ManipulationRRT(pp)
    t, held = _grasp_end(rrt, pp.q_start)
    start, other = Tree(), Tree()
    start.add(rrt._node(pp.q_start, pp.start_state, -1, ()))
    other.add(rrt._node(held, t.target, -1, ()))
    assert rrt._connect_on_leaf(start, 0, other, None) is None  # two states: no shared leaf
    i, j, link = rrt._connect(start, 0, other)
    assert [s.transition for s in link] == list(t.chain)
    assert np.allclose(link[0].waypoints[0], pp.q_start) and np.allclose(link[-1].waypoints[-1], held)
    for a, b in zip(link[:-1], link[1:]):
        assert pin.distance(pp.model, a.waypoints[-1], b.waypoints[0]) < 1e-9
    # seen from the grasped node, the same chain is solved from the start and reversed
    i, j, back = rrt._connect(other, 0, start)
    assert np.allclose(back[0].waypoints[0], held) and np.allclose(back[-1].waypoints[-1], pp.q_start)
    # a node whose box lies elsewhere is on another leaf of the grasp: no candidate
    moved = held.copy()
    moved[pp.scene.objects["box"].idx_q] += 0.05
    far = Tree()
    far.add(rrt._node(moved, pp.start_state, -1, ()))
    assert rrt._connect_across(other, 0, far) is None


def test_every_state_of_a_tree_is_extended_each_iteration():
    # HPP's oneStep: the nearest node *of each state*, so that a tree deep in the graph
    # grows there too, not only in the state that holds most of its nodes
    pp = PlanningProblem.of(scene_of("ur3_box_table"), 0, 60.0)
    rrt = ManipulationRRT(pp)
    t, held = _grasp_end(rrt, pp.q_start)
    tree = Tree()
    for _ in range(30):
        tree.add(rrt._node(pp.random_robot(pp.q_start), pp.start_state, -1, ()))
    deep = tree.add(rrt._node(held, t.target, 0, ()))
    q = pp.random_robot(pp.q_start)
    assert tree.states() == [pp.start_state, t.target]
    assert tree.nearest(q, rrt.weights, t.target) == deep
    assert tree.nodes[tree.nearest(q, rrt.weights, pp.start_state)].state == pp.start_state


def test_chain_waypoints_are_solved_once_per_leaf_and_other_node():
    # the waypoints of a connection across a chain depend on the new node only through
    # the leaf of its first waypoint: a second node that moved the robot alone (the box
    # where it lies) reuses them, and they are those a fresh solve finds
    pp = PlanningProblem.of(scene_of("ur3_box_table"), 0, 60.0)
    rrt = ManipulationRRT(pp)
    t, held = _grasp_end(rrt, pp.q_start)
    subs = [pp.graph.transition(n) for n in t.chain]
    first = rrt._chain_waypoints(t, subs, pp.q_start, held)
    assert first is not None and len(first) == len(subs) - 1
    moved = pp.random_robot(pp.q_start)  # the robot elsewhere, the box where it lies
    assert len(rrt._waypoints_memo) == 1
    again = rrt._chain_waypoints(t, subs, moved, held)
    assert len(rrt._waypoints_memo) == 1 and again is first
    fresh = ManipulationRRT(pp)._chain_waypoints(t, subs, moved, held)
    assert all(np.array_equal(a, b) for a, b in zip(fresh, first))
    # another leaf (the box moved) is solved on its own: its first waypoint has the box
    # where that node has it
    box = moved.copy()
    i = pp.scene.objects["box"].idx_q
    box[i] += 0.05
    other = rrt._chain_waypoints(t, subs, box, held)
    assert len(rrt._waypoints_memo) == 2
    assert other is not None and np.allclose(other[0][i:i + 3], box[i:i + 3], atol=1e-6)
