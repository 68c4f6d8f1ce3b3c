import numpy as np
import pinocchio as pin
import pytest

import manipulation.planning.problem as problem_module
from manipulation.planning.leaves.base import LeafMotion
from manipulation.planning.leaves.builtin import plan_in_reduced_leaf
from manipulation.planning.leaves.ompl import plan_in_reduced_leaf_ompl
from manipulation.planning.planner import plan
from manipulation.planning.problem import PlanningProblem

from ..conftest import dense_problems, scene_of


def _count_calls(monkeypatch, name: str, function) -> list:
    """The leaves ``problem.<name>`` is called on from now on (it still runs ``function``)."""
    calls = []

    def counted(*args, **kwargs):
        calls.append(args[0])
        return function(*args, **kwargs)

    monkeypatch.setattr(problem_module, name, counted)
    return calls


def _first_plan_with_a_leaf_planned(scene, calls: list):
    """The first seed of 1-20 whose plan needs RRTConnect in a leaf (a straight transfer
    collides), and its plan."""
    for seed in range(1, 21):
        result = plan(scene, "sequence", seed, 60)
        if calls:
            return seed, result
    raise AssertionError("no seed of 1-20 needed a leaf planned")


@pytest.mark.parametrize("leaf_planner", ["builtin", "ompl"])
def test_same_seed_same_plan_in_one_process_after_another_seed(monkeypatch, leaf_planner: str) -> None:
    """A plan whose leaf needs RRTConnect repeats after another seed's plan in the same
    process, with either leaf planner (OMPL's generator of seeds restarts with each plan)."""
    planned_by = {"builtin": ("plan_in_reduced_leaf", plan_in_reduced_leaf),
                  "ompl": ("plan_in_reduced_leaf_ompl", plan_in_reduced_leaf_ompl)}[leaf_planner]
    calls = _count_calls(monkeypatch, *planned_by)
    scene = scene_of("ur3_spheres").with_planner_settings(leaf_planner=leaf_planner)
    seed, first = _first_plan_with_a_leaf_planned(scene, calls)
    other = plan(scene, "sequence", seed + 100, 60)
    again = plan(scene, "sequence", seed, 60)
    assert len(first.segments) == len(again.segments)
    for a, b in zip(first.segments, again.segments):
        assert a.transition == b.transition and np.array_equal(a.waypoints, b.waypoints) and np.array_equal(a.times, b.times)
    # the other seed planned its own leaves: the repeat is not one fixed answer
    assert not np.array_equal(other.configurations, first.configurations)


def test_default_leaf_planner_is_ompl(monkeypatch) -> None:
    """Without ``leaf_planner`` a leaf is planned by OMPL's RRTConnect, and its path is valid."""
    calls = _count_calls(monkeypatch, "plan_in_reduced_leaf_ompl", plan_in_reduced_leaf_ompl)
    scene = scene_of("ur3_spheres")
    assert scene.problem.planner.leaf_planner == "ompl"
    _, result = _first_plan_with_a_leaf_planned(scene, calls)
    assert dense_problems(scene, result) == []


def _start_leaf(scene):
    """The planning problem, the start state's loop constraints and its leaf motion."""
    pp = PlanningProblem.of(scene, 0, 60.0)
    loop = next(t for t in pp.graph.transitions if t.is_loop and t.source == pp.start_state)
    cs = pp.constraints.path(loop.name, pp.q_start)
    return pp, cs, LeafMotion.of(cs, pp.q_start, pp.settings.projection_step)


def _leaf_sample(pp, motion, seed: int, accept) -> np.ndarray:
    """The first uniform sample of the leaf's box (lifted) that ``accept`` takes."""
    rng, leaf = np.random.default_rng(seed), motion.reduced
    while True:
        q = leaf.lift(leaf.lower + rng.random(len(leaf.slots)) * (leaf.upper - leaf.lower))
        if accept(q):
            return q


def test_rrt_connect_path_is_valid_and_follows_its_generator() -> None:
    """Around a sphere of ur3_spheres that blocks the straight move: every lifted piece of
    the path valid, the ends exact, the same generator state the same path."""
    scene = scene_of("ur3_spheres")
    pp, cs, motion = _start_leaf(scene)
    # a free goal in the leaf that the straight move does not reach
    qb = _leaf_sample(pp, motion, 6, lambda q: pp.validator.is_free(q) and not pp.validator.is_valid_path(
        motion.straight(pp.q_start, q), check_start=False))
    paths = [plan_in_reduced_leaf(motion.reduced, pp.q_start, qb, pp.validator, np.random.default_rng(7), 20.0) for _ in range(2)]
    path = paths[0]
    assert path is not None and np.array_equal(path, paths[1])
    assert np.array_equal(path[0], pp.q_start) and np.array_equal(path[-1], qb)
    assert pp.validator.is_valid_path(path)
    assert all(cs.residual(q) <= 10 * cs.settings.error_threshold for q in path)
    assert max(pin.distance(scene.model, a, b) for a, b in zip(path[:-1], path[1:])) <= 0.5 + 1e-9


def test_ompl_leaf_with_an_end_in_collision_is_no_path_and_says_nothing(capfd) -> None:
    pp, _, motion = _start_leaf(scene_of("ur3_spheres"))
    qb = _leaf_sample(pp, motion, 3, lambda q: not pp.validator.is_free(q))  # where the arm hits something
    capfd.readouterr()
    assert plan_in_reduced_leaf_ompl(motion.reduced, qb, pp.q_start, pp.validator, 1.0) is None
    assert plan_in_reduced_leaf_ompl(motion.reduced, pp.q_start, qb, pp.validator, 1.0) is None
    assert "RRTConnect" not in capfd.readouterr().err
