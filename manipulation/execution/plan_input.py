"""A plan and the problem it was made for, checked to belong together before anything
runs: the problem file's SHA-256 and the configuration layout must match the plan's."""

from __future__ import annotations

from pathlib import Path

from manipulation.errors import ManipError
from manipulation.planning.plan_file import Plan, file_sha256


class PlanProblemMismatch(ManipError):
    """The plan was made for another problem (or another version of it)."""

    exit_code = 2


def problem_path(plan: Plan, plan_path: Path, problem: Path | None = None) -> Path:
    """``problem`` if given; else the plan's problem path, as written or relative to the plan file."""
    if problem is not None:
        return problem
    named = Path(plan.problem)
    if named.is_absolute() or named.exists():
        return named
    beside = plan_path.parent / named
    return beside if beside.exists() else named


def scene_for(plan: Plan, plan_path: Path, problem: Path | None = None):
    """``(scene, problem path)`` of the problem ``plan`` was made for (read from
    ``plan_path``); :class:`PlanProblemMismatch` when the plan does not belong to it."""
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    path = problem_path(plan, plan_path, problem)
    if not path.exists():
        raise PlanProblemMismatch(f"{plan_path}: the plan was made for '{plan.problem}', which does not exist here. "
                                  "Give the problem file with --problem.")
    digest = file_sha256(path)
    if digest != plan.problem_sha256:
        raise PlanProblemMismatch(
            f"{plan_path} was made for a problem file with SHA-256 {plan.problem_sha256[:12]}..., and '{path}' has "
            f"{digest[:12]}...: it is another problem, or this one changed since. Re-plan with 'manip plan {path}'.")
    scene = build_scene(load_problem(path))
    names = tuple(scene.variable_names())
    if names != tuple(plan.layout):
        raise PlanProblemMismatch(f"{plan_path}: the plan's configuration layout ({len(plan.layout)} variables) is not "
                                  f"the one of '{path}' ({len(names)}). Re-plan with 'manip plan {path}'.")
    return scene, path
