"""The sequence planner's search over state sequences: the rounds that share it, and
which releases can be found blocked."""

import pytest

from manipulation.errors import PlanningFailed
from manipulation.planning.planners.sequence import ROUND_BUDGET, SequenceSolver, plan_sequence, state_sequences
from manipulation.planning.problem import PlanningProblem

from ..conftest import scene_of


def _recording_solver(monkeypatch, solved_at: int | None, cut: bool = True) -> list[tuple[int, float]]:
    """Replace :meth:`SequenceSolver.solve` by one that records ``(length, attempts)`` of
    each call and plans nothing (each call cut by its budget when ``cut``), but for call
    number ``solved_at``, which returns a plan."""
    calls: list[tuple[int, float]] = []

    def solve(self, steps, attempts=float("inf")):
        calls.append((len(steps), attempts))
        self.cut = cut
        return ["plan"] if len(calls) - 1 == solved_at else None

    monkeypatch.setattr(SequenceSolver, "solve", solve)
    return calls


def test_rounds_give_longer_sequences_their_turn_before_the_shortest_is_searched_to_its_end(monkeypatch) -> None:
    pp = PlanningProblem.of(scene_of("construction_set"), seed=0, timeout=30)
    lengths = [len(s) for s in state_sequences(pp, 8)]
    shortest = lengths[0]
    calls = _recording_solver(monkeypatch, solved_at=len(lengths) + 3)
    assert plan_sequence(pp) == ["plan"]
    # round 0: the shortest sequences, ROUND_BUDGET attempts each; round 1: two
    # transitions longer, twice the attempts; each round starts again from the shortest
    first = [n for n in lengths if n <= shortest]
    second = [n for n in lengths if n <= shortest + 2]
    assert len(second) > len(first)
    assert calls[:len(first)] == [(n, ROUND_BUDGET) for n in first]
    assert calls[len(first):len(first) + len(second)] == [(n, 2 * ROUND_BUDGET) for n in second][:len(calls) - len(first)]


def test_a_round_that_searches_every_sequence_to_its_end_fails_the_plan(monkeypatch) -> None:
    pp = PlanningProblem.of(scene_of("ur3_box_table"), seed=0, timeout=30)
    calls = _recording_solver(monkeypatch, solved_at=None, cut=False)
    with pytest.raises(PlanningFailed, match="no sequence of at most"):
        plan_sequence(pp)
    total = sum(1 for _ in state_sequences(pp, 4 * len(pp.scene.objects) + 2))
    # rounds widen by two transitions until every sequence is in, then one more round
    # that cuts none ends the search (the first that holds them all)
    assert len(calls) >= total
    assert {a for _, a in calls[-total:]} == {max(a for _, a in calls)}


def test_only_a_release_onto_a_support_can_be_found_blocked() -> None:
    """A release that leaves the object to another gripper (a sphere left on a magnet) has
    no goal placement to find out of reach: failing it says nothing of the sequence."""
    pp = PlanningProblem.of(scene_of("construction_set"), seed=0, timeout=30)
    solver = SequenceSolver(pp)
    steps = next(s for s in state_sequences(pp, 8) if len(s) == 8)
    releases = {(s.transition.grasp[0], s.transition.grasp[1]): solver._places(s) for s in steps if s.transition.direction == "release"}
    assert releases[("r0/gripper", "sphere0/handle")] is False  # sphere0 stays on magnet0
    assert releases[("r1/gripper", "cylinder0/handle")] is True  # the assembly put on the ground



def test_a_sequence_whose_goal_placement_an_unmoved_object_takes_is_dropped_before_its_first_step(monkeypatch) -> None:
    """ur3_spheres swaps two spheres: a sequence that puts the first sphere down at its goal
    before the other has moved finds that goal taken; it is dropped before any step is
    crossed, in every round, and the sequence that moves the other sphere out first is not."""
    pp = PlanningProblem.of(scene_of("ur3_spheres"), seed=0, timeout=30)
    solver = SequenceSolver(pp)
    crossed: list[str] = []
    monkeypatch.setattr(SequenceSolver, "cross", lambda self, step, q, attempt: crossed.append(step.obj))
    sequences = list(state_sequences(pp, 6))
    direct = [s for s in sequences if len(s) == 4]
    assert direct and all(solver.solve(s) is None for s in direct)
    assert crossed == [] and all(solver._free_goals[tuple(st.transition.name for st in s)] is None for s in direct)
    detour = next(s for s in sequences if len(s) == 6 and s[1].obj == s[0].obj and not s[1].final_release)
    assert solver._free_goals_of(detour) is not None


def test_a_goal_placement_found_free_is_not_checked_again_at_its_release() -> None:
    """With one object (ur3_box_table) nothing can come onto its goal: its release is
    settled before the search."""
    pp = PlanningProblem.of(scene_of("ur3_box_table"), seed=0, timeout=30)
    solver = SequenceSolver(pp)
    steps = next(iter(state_sequences(pp, 2)))
    assert solver._free_goals_of(steps) == (steps[-1],)
