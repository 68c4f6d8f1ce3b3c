"""Planners measured over many seeds (``manip bench plan``): every (problem, seed,
planner) planned in a process of its own, locally or on a Ray cluster, one line per run
and a table per problem and planner.

A run's ``time`` is the wall time of the planner call in its worker (building the
planning problem, planning, shortcuts, timing), the same for a success and for a failure
(then close to the timeout); loading the problem and starting the process are left out.
A success's ``solve_s`` is the planner alone, from the projected start to the last segment
(what ``benchmarks/bench_planning.py`` and HPP's ``solve()`` time): in a fresh process
``time`` also holds the one-off set-up of the graph's constraints and validators."""

from __future__ import annotations

import statistics
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from manipulation.errors import InvalidArgument, ManipError
from manipulation.parallel import Workers, run_each


@dataclass(frozen=True)
class PlanRun:
    problem: str  # as the user named it, for the lines
    path: str  # absolute, for the worker (a Ray worker runs elsewhere)
    planner: str
    seed: int
    timeout: float | None  # None: the problem's planner.timeout


def parse_seeds(text: str) -> list[int]:
    """``"1-100"``, ``"7"``, ``"1,5,9"`` or ``"1-10,20-29"``: the seeds, in order, once each."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            first, last = int(lo), int(hi) if sep else int(lo)
        except ValueError:
            raise InvalidArgument(f"'{text}' is not a list of seeds: write a seed (7), a range (1-100) or both "
                                  "separated by commas (1-10,20).") from None
        if last < first:
            raise InvalidArgument(f"seed range '{part.strip()}' is empty: write the smaller seed first.")
        seeds += [s for s in range(first, last + 1) if s not in seeds]
    return seeds


def runs_of(files: Sequence[Path], seeds: Sequence[int], planners: Sequence[Sequence[str]],
            timeout: float | None) -> list[PlanRun]:
    """Every (problem, planner, seed), problem by problem, planner by planner;
    ``planners[k]`` are the planners of ``files[k]``."""
    return [PlanRun(str(f), str(Path(f).resolve()), planner, seed, timeout)
            for f, names in zip(files, planners) for planner in names for seed in seeds]


def plan_once(run: PlanRun) -> dict[str, Any]:
    """Plan one run; its line: problem, planner, seed, success, time (s), segments, error
    (``{"type", "message"}`` of what stopped it, or null)."""
    from manipulation.planning.planner import plan
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    line: dict[str, Any] = {"problem": run.problem, "planner": run.planner, "seed": run.seed}
    started = time.monotonic()
    try:
        scene = build_scene(load_problem(run.path))
        started = time.monotonic()
        timeout = scene.problem.planner.timeout if run.timeout is None else run.timeout
        record = plan(scene, run.planner, run.seed, timeout)
    except ManipError as e:  # no plan in time, a start in collision, a file missing on this worker
        return {**line, "success": False, "time": _since(started), "segments": None,
                "error": {"type": type(e).__name__, "message": str(e)}}
    except Exception as e:  # a bug: the batch goes on and the line says what it was
        return {**line, "success": False, "time": _since(started), "segments": None,
                "error": {"type": type(e).__name__, "message": f"internal error: {e}. This is a bug of manip."}}
    return {**line, "success": True, "time": _since(started), "solve_s": round(record.solve_s, 4),
            "segments": len(record.segments), "error": None}


def _since(started: float) -> float:
    return round(time.monotonic() - started, 4)


def worker_died(run: PlanRun, why: str) -> dict[str, Any]:
    return {"problem": run.problem, "planner": run.planner, "seed": run.seed, "success": False, "time": None,
            "segments": None, "error": {"type": "WorkerDied", "message": why}}


def bench_plan(files: Sequence[Path], seeds: Sequence[int], planners: Sequence[str] | None = None,
               timeout: float | None = None, jobs: int = 1, ray: str | None = None) -> Iterator[dict[str, Any]]:
    """One line per (problem, planner, seed), in that order, planned on ``jobs`` local
    processes or on the Ray cluster at ``ray``; ``planners`` default to each problem's
    ``planner.planner``. Every problem is loaded here first, so a file that is wrong stops
    the batch before it starts (``ProblemError``, located)."""
    from manipulation.planning.planner import check_planner
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    for planner in planners or ():
        check_planner(planner)
    if not seeds:
        raise InvalidArgument("no seed to plan with: give --seeds, e.g. --seeds 1-20.")
    if timeout is not None and timeout <= 0:
        raise InvalidArgument(f"--timeout {timeout:g}: give a positive number of seconds.")
    per_file = []
    for f in files:
        settings = build_scene(load_problem(f)).problem.planner
        per_file.append(tuple(planners) if planners else (settings.planner,))
    return run_each(plan_once, runs_of(files, seeds, per_file, timeout), Workers(jobs, ray), worker_died)


def summary_rows(lines: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (problem, planner), in first-seen order: runs, success rate, and the median and
    largest time of the successful runs (``None`` when none succeeded)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for x in lines:
        groups.setdefault((x["problem"], x["planner"]), []).append(x)
    rows = []
    for (problem, planner), runs in groups.items():
        times = [x["time"] for x in runs if x["success"]]
        solves = [x["solve_s"] for x in runs if x["success"] and x.get("solve_s") is not None]
        rows.append({"problem": problem, "planner": planner, "runs": len(runs),
                     "success_rate": len(times) / len(runs),
                     "median_s": statistics.median(times) if times else None,
                     "max_s": max(times) if times else None,
                     "solve_median_s": statistics.median(solves) if solves else None})
    return rows


def _seconds(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def summary_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as an aligned text table."""
    head = ("problem", "planner", "runs", "success", "median s", "max s", "solve median s")
    body = [(r["problem"], r["planner"], str(r["runs"]), f"{100 * r['success_rate']:.0f}%",
             _seconds(r["median_s"]), _seconds(r["max_s"]), _seconds(r.get("solve_median_s"), 3))
            for r in rows]
    widths = [max(len(c[i]) for c in (head, *body)) for i in range(len(head))]

    def line(cells: Sequence[str]) -> str:  # names left-aligned, numbers right-aligned
        return "  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    return "\n".join([line(head), *(line(c) for c in body)])
