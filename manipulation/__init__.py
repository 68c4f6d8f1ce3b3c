"""Manipulation planning on constraint graphs, from one YAML problem file.

The Python API (``manipulation.api``, described in ``docs/api.md``)::

    import manipulation

    problem = manipulation.load("problem.yaml")
    plan = problem.plan(planner="rrt", seed=3)
    plan.save("plan.json")
    report = plan.execute(vision=True)
    print(report.success)

Its names are imported on first use, so ``import manipulation`` loads none of the
pipeline's stages (pinocchio, OMPL, MuJoCo)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from manipulation.errors import ExecutionFailed, ManipError, PlanningFailed, ProblemError

if TYPE_CHECKING:
    from manipulation.api import (Graph, InvalidArgument, Plan, PlanCheck, PlanInvalid, Problem, Report, bench_plan,
                                  load, load_plan)

_API = ("Graph", "InvalidArgument", "Plan", "PlanCheck", "PlanInvalid", "Problem", "Report", "bench_plan", "load",
        "load_plan")

__all__ = [*_API, "ExecutionFailed", "ManipError", "PlanningFailed", "ProblemError"]


def __getattr__(name: str) -> Any:
    if name in _API:
        from manipulation import api

        return getattr(api, name)
    raise AttributeError(f"module 'manipulation' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
