"""From a loaded problem to a plan: build the planning problem, run a planner, time the
segments, and assemble the :class:`~manipulation.planning.plan_file.Plan`."""

from __future__ import annotations

import time
from collections.abc import Callable

from manipulation.errors import InvalidArgument
from manipulation.planning.diagnostics import Diagnostics
from manipulation.planning.leaves.ompl import seed_ompl
from manipulation.planning.plan_file import Plan, Segment, file_sha256
from manipulation.planning.problem import PlanningProblem, Timeout
from manipulation.planning.timing import limits_of, parameterize
from manipulation.scene import Scene

PLANNERS = ("sequence", "rrt")


def check_planner(name: str) -> str:
    """``name`` when it is a planner; :class:`~manipulation.errors.InvalidArgument` otherwise."""
    if name not in PLANNERS:
        raise InvalidArgument(f"'{name}' is not a planner; use one of {', '.join(PLANNERS)}.")
    return name


def plan(scene: Scene, planner: str, seed: int, timeout: float,
         progress: Callable[[Diagnostics], None] | None = None, started: float | None = None) -> Plan:
    """Plan ``scene``'s problem; :class:`~manipulation.errors.PlanningFailed` (exit 3)
    when no plan is found within ``timeout`` seconds, with the diagnostic."""
    started = time.monotonic() if started is None else started
    if scene.problem.planner.leaf_planner == "ompl":
        seed_ompl(seed)
    pp = PlanningProblem.of(scene, seed, timeout)
    t0 = time.monotonic()  # the planner's time, as HPP's solve(): the graph and start are set up
    try:
        if planner == "sequence":
            from manipulation.planning.planners.sequence import plan_sequence

            segments = plan_sequence(pp, progress)
        elif planner == "rrt":
            from manipulation.planning.planners.rrt import plan_rrt

            segments = plan_rrt(pp, progress)
        else:
            raise ValueError(f"unknown planner {planner!r}; one of {PLANNERS}")
    except Timeout:
        raise pp.failed(f"no plan within the timeout of {timeout:g} s") from None
    solve_s = time.monotonic() - t0
    timed = tuple(time_segment(scene, s) for s in segments)
    path = scene.loaded.path
    return Plan(str(path), file_sha256(path), seed, planner, solve_s, time.monotonic() - started,
                tuple(scene.variable_names()), timed)


def time_segment(scene: Scene, segment: Segment) -> Segment:
    """The segment time-parameterized under the problem's joint limits (rest to rest)."""
    p = scene.problem.planner
    limits = limits_of(scene.model, scene.robot_slice(), p.max_velocity_scale, p.max_acceleration)
    waypoints, times = parameterize(scene.model, segment.waypoints, scene.robot_slice(), limits)
    return segment.with_path(waypoints, times)


