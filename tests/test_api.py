"""The Python API (``manipulation.api``): what the commands do, as objects, with the
commands' errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import manipulation
from manipulation.errors import InvalidArgument, ManipError, ProblemError
from manipulation.execution.plan_input import PlanProblemMismatch

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
BOX = PROBLEMS / "ur3_box_table.yaml"


@pytest.fixture(scope="module")
def box() -> manipulation.Problem:
    return manipulation.load(BOX)


@pytest.fixture(scope="module")
def box_plan(box, tmp_path_factory) -> manipulation.Plan:
    plan = box.plan(planner="sequence", seed=1)
    plan.save(tmp_path_factory.mktemp("api") / "plan.json")
    return plan


def test_import_loads_no_stage() -> None:
    code = "import sys, manipulation; print(sorted(m for m in ('pinocchio', 'ompl', 'mujoco', 'manipulation.api') if m in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"
    assert callable(manipulation.load) and "load_plan" in dir(manipulation)


def test_load_raises_the_located_problem_error(problem_variant) -> None:
    bad = problem_variant("ur3_box_table", ("clearance: 0.025", "clearance: 0.025\n        grip: 1"))
    with pytest.raises(ProblemError) as e:
        manipulation.load(bad)
    assert str(e.value).startswith(f"{bad}:19:") and "grip" in str(e.value) and e.value.exit_code == 2


def test_summary_and_graph(box, tmp_path: Path) -> None:
    assert box.summary()["nq"] == 13 and box.path == BOX
    graph = box.graph()
    assert graph is box.graph()  # compiled once
    assert graph.state_at("init").name == "free" and not graph.errors
    assert len(json.loads(graph.export("json"))["transitions"]) == 12
    assert graph.save(tmp_path / "g.dot").read_text().startswith("digraph constraint_graph {")
    with pytest.raises(InvalidArgument, match="cannot tell the format"):
        graph.save(tmp_path / "g.txt")


def test_an_unknown_planner_is_refused(box) -> None:
    with pytest.raises(InvalidArgument, match="'prm' is not a planner; use one of sequence, rrt"):
        box.plan(planner="prm")


def test_plan_save_load_check(box, box_plan) -> None:
    assert box_plan.problem is box and box_plan.record.seed == 1 and box_plan.record.planner == "sequence"
    assert len(box_plan.segments) >= 3 and box_plan.duration > 0
    again = manipulation.load_plan(box_plan.path)
    assert [s.transition for s in again.segments] == [s.transition for s in box_plan.segments]
    check = again.check()
    assert check.valid and not check.problem_changed and check.segments == len(box_plan.segments)
    check.raise_for_failures()
    assert again.problem.path.resolve() == BOX.resolve()


def test_a_plan_checked_against_an_edited_problem_says_so(box_plan, problem_variant) -> None:
    moved = problem_variant("ur3_box_table", ("objects: {box: {xyz: [0.2, 0.0, 0.02]}}", "objects: {box: {xyz: [0.25, 0.0, 0.02]}}"))
    check = manipulation.load_plan(box_plan.path, problem=moved).check()
    assert check.problem_changed and not check.valid
    with pytest.raises(manipulation.PlanInvalid, match="invalid plan.*Re-plan") as e:
        check.raise_for_failures()
    assert e.value.exit_code == 1
    with pytest.raises(PlanProblemMismatch, match="SHA-256"):  # executing it is refused outright
        manipulation.load_plan(box_plan.path, problem=moved).problem


def test_perturbations_parse_as_the_command_line(box_plan) -> None:
    (p,) = box_plan.perturbations(["box:0.01,0,10deg"])
    assert p.text().startswith("box:")
    assert len(box_plan.perturbations(perturb_range=(0.01, 0.1), seed=4)) == 1
    with pytest.raises(ManipError, match="no object 'cup'"):
        box_plan.perturbations(["cup:0,0,0"])
