#!/usr/bin/env python
"""Where the planning time goes: cProfile over the rows of the planning benchmark
(a bundled problem and a planner, seeds 1..runs), and over the projection benchmark.

    python benchmarks/profile_planning.py [--rows ur3_box_table:sequence ur3_spheres:rrt ...]
                                          [--runs 5] [--projection] [--flame] [--out benchmarks/profiles]

For each row it writes ``OUT/<problem>_<planner>.txt`` (the shares below, then the top 30
functions by cumulative time) and prints one JSON line with the shares of the profiled
time (``plan()`` for every seed):

* ``setup``: ``PlanningProblem.of`` (graph, constraint sets, validator, the start and goal
  projected); it is also profiled on its own for the same seeds, and what it spends in
  projection and validation is taken off those two, so that they are the search's;
* ``projection``: ``ConstraintSet.project`` (every Newton projection: waypoints, leaves,
  path projection) outside the set-up;
* ``validation``: the own time of ``planning/validation/segment.py`` and
  ``scene/collision.py`` (path and configuration validation: interpolation, certified
  steps, and the pinocchio distance and collision queries they make) outside the set-up;
* ``timing``: the time parameterization of the plan's segments;
* ``search``: the rest (the planners' own Python, steering, OMPL, shortcuts' bookkeeping).

``distance_queries`` (not a share of its own: it lies inside ``validation``) is the time in pinocchio's ``computeDistances`` and
``computeCollisions`` calls.
``solve_shares`` are the last three relative to their sum: what the benchmark's ``solve_s``
(the figure compared with HPP's ``solve()``) is made of.

Every file also lists the own time per source file (an exclusive breakdown: pinocchio's
and coal's bindings count in the Python function that calls them).
``--projection`` profiles ``bench_projection.py`` on ur3_spheres (``projection.txt``).
``--flame`` also records each row with py-spy (``<row>.folded.gz``: folded stacks, which
speedscope, inferno or flamegraph.pl turn into a flame graph; py-spy must be installed
and allowed to trace).
Times under cProfile are about 1.5-2x the plain ones; the shares are what counts.
"""

from __future__ import annotations

import argparse
import cProfile
import gzip
import io
import json
import os
import pstats
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from manipulation.errors import ManipError
from manipulation.io import write_atomic
from manipulation.planning.planner import plan
from manipulation.planning.problem import PlanningProblem
from manipulation.scene import build_scene
from manipulation.spec import load_problem

HERE = Path(__file__).resolve().parent
PROBLEMS = HERE.parent / "problems"
ROWS = ("ur3_box_table:sequence", "ur3_box_table:rrt", "ur3_spheres:sequence", "ur3_spheres:rrt")
# pinocchio's bindings are no built-ins to cProfile: a query's time is the tottime of the
# thin Python function that calls it
DISTANCE = (("segment.py", "_distances"), ("segment.py", "closest_pair"), ("collision.py", "is_collision_free"),
            ("collision.py", "contacts"))
VALIDATION = ("planning/validation/segment.py", "scene/collision.py")


def _entries(stats: pstats.Stats):
    for (file, line, name), (cc, nc, tt, ct, _callers) in stats.stats.items():
        yield file, name, tt, ct


def cumulative(stats: pstats.Stats, file_end: str, name: str) -> float:
    return sum(ct for f, n, _, ct in _entries(stats) if f.endswith(file_end) and n == name)


def own_time(stats: pstats.Stats, functions: tuple[tuple[str, str], ...]) -> float:
    return sum(tt for f, n, tt, _ in _entries(stats) if any(f.endswith(e) and n == m for e, m in functions))


def own_file_time(stats: pstats.Stats, file_ends: tuple[str, ...]) -> float:
    return sum(tt for f, _, tt, _ in _entries(stats) if f.endswith(file_ends))


def by_file(stats: pstats.Stats, n: int = 12) -> str:
    """Own time (tottime) summed per source file: an exclusive breakdown."""
    files: dict[str, float] = {}
    for f, _, tt, _ in _entries(stats):
        key = package_paths(f) if f != "~" else "built-ins (numpy, C)"
        files[key] = files.get(key, 0.0) + tt
    t = total(stats)
    rows = sorted(files.items(), key=lambda kv: -kv[1])[:n]
    return "own time by file:\n" + "".join(f"  {100 * v / t:5.1f} %  {k}\n" for k, v in rows)


def total(stats: pstats.Stats) -> float:
    return stats.total_tt


def top(stats: pstats.Stats, n: int = 30) -> str:
    buf = io.StringIO()
    stats.stream = buf
    stats.sort_stats("cumulative").print_stats(n)
    return package_paths(buf.getvalue())


def package_paths(text: str) -> str:
    """The absolute paths of the machine say nothing to a reader: keep the package paths."""
    text = text.replace(str(HERE.parent) + "/", "")
    return re.sub(r"[^\s;(]*(site-packages|lib/python3\.\d+)/", "", text)


def profile_row(problem: str, planner: str, runs: int, timeout: float) -> tuple[dict, pstats.Stats]:
    scene = build_scene(load_problem(PROBLEMS / f"{problem}.yaml"))
    plan(scene, planner, runs + 1, timeout)  # not profiled: the lazy imports and first-use caches
    setup, whole = cProfile.Profile(), cProfile.Profile()
    failures = 0
    for seed in range(1, runs + 1):
        setup.runcall(PlanningProblem.of, scene, seed, timeout)
        try:
            whole.runcall(plan, scene, planner, seed, timeout)
        except ManipError:
            failures += 1
    s, w = pstats.Stats(setup), pstats.Stats(whole)
    t = total(w)
    def search_part(measure, *what) -> float:
        """Its time in ``plan()`` less its time in the set-up (small: the start and goal)."""
        return max(0.0, measure(w, *what) - measure(s, *what))

    part = {
        "setup": cumulative(w, "planning/problem.py", "of"),
        "projection": search_part(cumulative, "constraint_set.py", "project"),
        "validation": search_part(own_file_time, VALIDATION),
        "timing": cumulative(w, "planner.py", "time_segment"),
    }
    part["search"] = t - sum(part.values())
    row = {"problem": problem, "planner": planner, "runs": runs, "failures": failures,
           "profiled_s_per_run": round(t / runs, 4),
           "shares": {k: round(v / t, 3) for k, v in part.items()},
           "distance_queries": round(search_part(own_time, DISTANCE) / t, 3)}
    solve = t - part["setup"] - part["timing"]  # what solve_s measures
    row["solve_shares"] = {k: round(part[k] / solve, 3) for k in ("projection", "validation", "search")}
    row["solve_shares"]["distance_queries"] = round(search_part(own_time, DISTANCE) / solve, 3)
    return row, w


def profile_projection() -> tuple[dict, pstats.Stats]:
    sys.argv = ["bench_projection.py", "--problems", "ur3_spheres", "--n", "200"]
    os.environ.pop("HPP_VENV", None)  # ours only: HPP's projection runs in its own process
    sys.path.insert(0, str(HERE))
    import bench_projection

    prof = cProfile.Profile()
    prof.runcall(bench_projection.main)
    st = pstats.Stats(prof)
    t = cumulative(st, "constraint_set.py", "project")
    row = {"bench": "projection", "problem": "ur3_spheres", "project_s": round(t, 3),
           "profiled_s": round(total(st), 3)}
    return row, st


def flame(problem: str, planner: str, runs: int, out: Path) -> str | None:
    """A py-spy recording of the row, as gzipped folded stacks (a few tens of kB; speedscope,
    inferno or flamegraph.pl draw them); None when written, else why not."""
    spy = shutil.which("py-spy")
    if spy is None:
        return "py-spy not installed (pip install py-spy)"
    code = (f"from manipulation.planning.planner import plan; from manipulation.scene import build_scene; "
            f"from manipulation.spec import load_problem; s = build_scene(load_problem({str(PROBLEMS / (problem + '.yaml'))!r}));"
            f"[plan(s, {planner!r}, k, 60) for k in range(1, {runs + 1})]")
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "stacks.txt"
        r = subprocess.run([spy, "record", "--rate", "100", "--format", "raw", "--nonblocking", "-o", str(raw), "--",
                            sys.executable, "-c", code], capture_output=True, text=True)
        if r.returncode != 0 or not raw.exists():
            return (r.stderr.strip().splitlines() or ["py-spy failed"])[-1]
        text = package_paths(raw.read_text())
        write_atomic(out, gzip.compress(text.encode(), mtime=0))
    return None


def write(out: Path, row: dict, stats: pstats.Stats) -> None:
    out.write_text(json.dumps(row) + "\n\n" + by_file(stats) + top(stats))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", nargs="+", default=list(ROWS), help="problem:planner")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--projection", action="store_true", help="also profile the projection benchmark")
    ap.add_argument("--flame", action="store_true", help="also record a py-spy flame graph per row")
    ap.add_argument("--out", type=Path, default=HERE / "profiles")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for spec in args.rows:
        problem, _, planner = spec.partition(":")
        row, stats = profile_row(problem, planner or "sequence", args.runs, args.timeout)
        write(args.out / f"{problem}_{planner}.txt", row, stats)
        if args.flame:
            row["flame_error"] = flame(problem, planner, args.runs, args.out / f"{problem}_{planner}.folded.gz")
        print(json.dumps(row), flush=True)
    if args.projection:
        row, stats = profile_projection()
        write(args.out / "projection.txt", row, stats)
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
