"""The constrained RRTConnect (``closed_chain.py``) on dual_arm_carry, whose bar is held by
both grippers from start to goal: the straight projected move runs into the wall, the
planner lifts the bar over it. Paths are checked by ``conftest``'s checker (scene
geometry only), by ``manip check-plan``'s and by the residual of a fresh leaf at samples
between waypoints."""

from __future__ import annotations

import dataclasses
import itertools
import time

import numpy as np
import pinocchio as pin

from manipulation.planning.validation.check import PlanChecker
from manipulation.planning.leaves import closed_chain
from manipulation.planning.leaves.closed_chain import ClosedChainRRT, shortened
from manipulation.planning.leaves.base import LeafMotion
from manipulation.planning.leaves.shortcut import shortcut
from manipulation.planning.plan_file import Plan, Segment, file_sha256
from manipulation.planning.planner import time_segment
from manipulation.planning.problem import PlanningProblem
from manipulation.scene import build_scene
from manipulation.spec import load_problem

from ..conftest import PROBLEMS, dense_problems, scene_of

PROBLEM = "dual_arm_carry"
WALL_TOP = 0.12
BAR_HALF_HEIGHT = 0.02


def _problem(seed: int = 0, scene=None) -> PlanningProblem:
    return PlanningProblem.of(scene or scene_of(PROBLEM), seed, timeout=120)


def _loop(pp: PlanningProblem) -> str:
    """The loop of the two-grasp state: its leaf is the closed chain."""
    return next(t.name for t in pp.graph.out_transitions(pp.start_state) if t.is_loop)


def _motion(pp: PlanningProblem) -> LeafMotion:
    return LeafMotion.of(pp.constraints.path(_loop(pp), pp.q_start), pp.q_start, pp.settings.projection_step)


def _planner(pp: PlanningProblem) -> ClosedChainRRT:
    """The planner as ``PlanningProblem.connect`` makes it: the loop's validator, the bar
    and the grippers holding it certified by their distance (``closed_chain.rigid_drift``)."""
    r, motion = pp.scene.robot_slice(), _motion(pp)
    validator, rigid = pp.leaf_validator(_loop(pp), motion)
    assert rigid and validator.rigid_drift > 0
    return ClosedChainRRT(motion.constraints, validator, pp.rng, np.arange(r.start, r.stop), pp.settings.projection_step,
                          rigid=rigid)


def _as_plan(pp: PlanningProblem, path: np.ndarray) -> Plan:
    scene, loop = pp.scene, _loop(pp)
    seg = time_segment(scene, Segment(loop, pp.start_state, pp.goal_state, path, np.zeros(len(path))))
    file = PROBLEMS / f"{PROBLEM}.yaml"
    return Plan(str(file), file_sha256(file), 0, "sequence", 0.0, 0.0, tuple(scene.variable_names()), (seg,))


def test_the_leaf_is_a_closed_chain_and_its_straight_move_collides() -> None:
    pp = _problem()
    assert pp.start_state == pp.goal_state and len(pp.graph.state(pp.start_state).grasps) == 2
    # the two wrists hold the bar: rigid on the leaf, bound through both grasps
    geom, model = pp.scene.geom, pp.scene.model
    wrists = {model.getJointId(f"{arm}/wrist_3_joint") for arm in ("left", "right")}
    between = {k for k, p in enumerate(geom.collisionPairs)
               if {geom.geometryObjects[p.first].parentJoint, geom.geometryObjects[p.second].parentJoint} == wrists}
    assert between and between <= pp.rigid_pairs(_loop(pp)) and pp.rigid_span(_loop(pp)) > 0.14
    one_hand = next(t.name for t in pp.graph.transitions if len(pp.graph.state(t.containing).grasps) == 1)
    assert not between & pp.rigid_pairs(one_hand) and pp.rigid_span(one_hand) == 0.0
    motion = _motion(pp)
    assert motion.reduced is None  # the second grasp stays implicit
    straight = motion.straight(pp.q_start, pp.q_goal)
    assert straight is not None  # projected all the way...
    assert not pp.validator.is_valid_path(straight, check_start=False)  # ...through the wall
    assert pp.connect(_loop(pp), pp.q_start, pp.q_goal, plan_budget=0.0) is None


def test_the_planner_lifts_the_bar_over_the_wall() -> None:
    pp = _problem()
    path = pp.connect(_loop(pp), pp.q_start, pp.q_goal, plan_budget=20.0)
    assert path is not None
    assert np.array_equal(path[0], pp.q_start) and np.array_equal(path[-1], pp.q_goal)
    scene = pp.scene
    plan = _as_plan(pp, path)
    assert dense_problems(scene, plan) == []
    checker = PlanChecker(scene)
    assert [str(f) for f in checker.failures(plan)] == []
    # a fresh leaf through the start: the residual between waypoints, where the plan file
    # means the straight Lie-group interpolation
    leaf = checker.constraints.path(_loop(pp), path[0])
    worst = max(leaf.residual(pin.interpolate(scene.model, a, b, s))
                for a, b in zip(path[:-1], path[1:]) for s in np.linspace(0.0, 1.0, 9))
    assert worst <= checker.tolerance
    bar = scene.objects["bar"].idx_q
    assert np.max(path[:, bar + 2]) - BAR_HALF_HEIGHT > WALL_TOP  # over the wall, not through it


def test_shortcuts_shorten_a_projected_path_and_keep_it_valid() -> None:
    pp = _problem(seed=1)
    planner, motion = _planner(pp), _motion(pp)
    raw = planner.plan(pp.q_start, pp.q_goal, 500)
    assert raw is not None and planner.extensions > 1
    short = shortened(raw, motion, pp.validator, pp.rng)
    assert motion.length(short) < motion.length(raw)
    assert np.array_equal(short[0], raw[0]) and np.array_equal(short[-1], raw[-1])
    assert dense_problems(pp.scene, _as_plan(pp, short)) == []


def test_a_shortcut_on_a_nearly_straight_sub_path_is_given_up_before_its_move_is_projected(monkeypatch) -> None:
    pp = _problem(seed=1)
    planner, motion = _planner(pp), _motion(pp)
    raw = planner.plan(pp.q_start, pp.q_goal, 500)
    assert raw is not None and len(raw) > 3
    moves = []
    projected = LeafMotion.projected
    monkeypatch.setattr(LeafMotion, "projected", lambda self, qa, qb, accept=None: moves.append(1) or projected(self, qa, qb, accept))
    # every sub-path is within a slack that large of its ends' distance: every attempt is
    # given up, no move projected
    same = shortcut(raw, motion, pp.validator, np.random.default_rng(0), slack=1e9, whole_first=False)
    assert np.array_equal(same, raw) and moves == []
    # without slack the same draws project their moves and shorten the path
    short = shortcut(raw, motion, pp.validator, np.random.default_rng(0), whole_first=False)
    assert moves and motion.length(short) < motion.length(raw)


def test_the_lazy_search_refines_its_path_once_and_falls_back_to_the_fine_one(monkeypatch) -> None:
    pp = _problem(seed=2)
    loop, motion = _loop(pp), _motion(pp)
    validator, rigid = pp.leaf_validator(loop, motion)
    r = pp.scene.robot_slice()
    slots = np.arange(r.start, r.stop)
    # the coarse path, refined: every chord's midpoint on the leaf, valid with the bar's
    # pairs the lazy search switched off
    path, used = closed_chain.lazy_path(motion, pp.q_start, pp.q_goal, validator, pp.rng, 120, slots, rigid)
    assert path is not None and 0 < used <= 120
    assert np.array_equal(path[0], pp.q_start) and np.array_equal(path[-1], pp.q_goal)
    for a, b in zip(path[:-1], path[1:]):
        assert motion.constraints.is_satisfied(pin.interpolate(pp.scene.model, a, b, 0.5))
    assert validator.is_valid_path(path, rigid=rigid)
    assert dense_problems(pp.scene, _as_plan(pp, path)) == []
    # a refined path that collides: the fine search plans, with the iterations left
    monkeypatch.setattr(closed_chain, "densified", lambda *args, **kwargs: None)
    fine = []
    plan = closed_chain.ClosedChainRRT.plan
    monkeypatch.setattr(closed_chain.ClosedChainRRT, "plan",
                        lambda self, qa, qb, iterations, deadline=np.inf: fine.append((self.refine, iterations)) or plan(self, qa, qb, iterations, deadline))
    path = closed_chain.plan_in_closed_chain_leaf(motion, pp.q_start, pp.q_goal, validator, pp.rng, 120, slots, rigid)
    assert path is not None and validator.is_valid_path(path, rigid=rigid)
    assert [refine for refine, _ in fine] == [False, True] and fine[1][1] < 120
    assert PlanChecker(pp.scene).failures(_as_plan(pp, path)) == []


def test_same_seed_same_path(monkeypatch) -> None:
    paths = []
    for _ in range(2):
        pp = _problem(seed=3)
        paths.append(pp.connect(_loop(pp), pp.q_start, pp.q_goal, plan_budget=20.0))
    assert paths[0] is not None and np.array_equal(paths[0], paths[1])
    # a machine 1000 times slower plans the same path: the budget counts iterations
    clock = itertools.count(0.0, 1.0)  # a second per reading (lazily: an array of them took 8 GB)
    monkeypatch.setattr(closed_chain.time, "monotonic", lambda: float(next(clock)))
    pp = _problem(seed=3)
    pp.deadline = np.inf
    assert np.array_equal(pp.connect(_loop(pp), pp.q_start, pp.q_goal, plan_budget=20.0), paths[0])


def test_the_iteration_budget_and_the_deadline_are_honoured(problem_variant) -> None:
    # a wall 2 m high: the chain cannot get the bar over it
    tall = problem_variant(PROBLEM, ("size: [0.3, 0.04, 0.12]}\n    pose: {xyz: [0.4, 0.0, 0.06]}",
                                     "size: [0.3, 0.04, 2.0]}\n    pose: {xyz: [0.4, 0.0, 1.0]}"))
    pp = _problem(scene=build_scene(load_problem(tall)))
    planner = _planner(pp)
    assert planner.plan(pp.q_start, pp.q_goal, 5) is None
    assert planner.iterations == 5 and planner.extensions > 0
    # the deadline only fails: a passed one stops the search before its first iteration
    assert planner.plan(pp.q_start, pp.q_goal, 1000, deadline=time.monotonic()) is None
    assert planner.iterations == 0
    assert pp.connect(_loop(pp), pp.q_start, pp.q_goal, plan_budget=0.1) is None
    assert pp.diagnostics.collision_failures[_loop(pp)] == 1


def test_a_chord_is_cut_at_once_into_the_pieces_its_midpoint_residual_asks_for() -> None:
    """The coarse chords of a lazy path (0.2 rad): each refined chord is on the leaf at
    every piece's midpoint and the points are on it; a chord whose midpoint residual is
    r times the threshold is cut into about sqrt(r) pieces, fewer than the power of two
    above that which halving would give."""
    pp = _problem(seed=1)
    motion = _motion(pp)
    cs, model = motion.constraints, pp.scene.model
    tau = cs.settings.error_threshold
    lazy = dataclasses.replace(motion, projection_step=closed_chain.LAZY_STEPS * motion.projection_step)
    coarse = lazy.projected(pp.q_start, pp.q_goal)
    assert coarse.success
    halving = cut = 0
    for a, b in zip(coarse.waypoints[:-1], coarse.waypoints[1:]):
        r = cs.residual(pin.interpolate(model, a, b, 0.5)) / tau
        chord = closed_chain.chord_on_leaf(cs, a, b)
        assert chord is not None and np.array_equal(chord[0], a) and np.array_equal(chord[-1], b)
        assert all(cs.is_satisfied(q) for q in chord)
        assert all(cs.is_satisfied(pin.interpolate(model, p, q, 0.5)) for p, q in zip(chord[:-1], chord[1:]))
        cut += len(chord) - 1
        halving += 1 if r <= 1.0 else 2 ** int(np.ceil(np.log2(np.sqrt(r))))
    assert cut < halving


def test_a_plan_s_shortcut_on_a_closed_chain_is_tried_coarse_first(monkeypatch) -> None:
    """``shortcut`` with a plan's motion (chords refined): each attempt is projected at the
    lazy step first and refined only when it passes, fewer projections than the refined
    move's; the path is shorter, its chords on the leaf and valid."""
    pp = _problem(seed=1)
    planner, motion = _planner(pp), _motion(pp)
    raw = planner.plan(pp.q_start, pp.q_goal, 500)
    assert raw is not None and len(raw) > 3
    validator, rigid = pp.leaf_validator(_loop(pp), motion)
    steps = []
    projected = LeafMotion.projected
    monkeypatch.setattr(LeafMotion, "projected", lambda self, qa, qb, accept=None: steps.append(self.projection_step) or projected(self, qa, qb, accept))
    short = shortcut(raw, motion, validator, np.random.default_rng(0), rigid=rigid, whole_first=False)
    assert steps and steps[0] == closed_chain.LAZY_STEPS * motion.projection_step
    assert motion.length(short) < motion.length(raw)
    assert np.array_equal(short[0], raw[0]) and np.array_equal(short[-1], raw[-1])
    cs, model = motion.constraints, pp.scene.model
    assert all(cs.is_satisfied(pin.interpolate(model, a, b, 0.5)) for a, b in zip(short[:-1], short[1:]))
    assert validator.is_valid_path(short, check_start=False, rigid=rigid)
