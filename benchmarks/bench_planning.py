#!/usr/bin/env python
"""Planning time of both planners on the bundled problems, side by side with HPP's
M-RRT and StatesPathFinder on the same problems in the same run (``hpp_runner.py``).

Prints one JSON line per (problem, planner): successes out of the runs, median and max
solve time (planner only, from the projected start to the last segment, shortcuts
included; time parameterization excluded), and, where HPP has the problem, HPP's figures
under both of its settings (``hpp.benchmark``: hpp_benchmark's Dichotomy validation and
Progressive projector; ``hpp.defaults``: pyhpp's), which one is compared (``hpp.best``: the
faster median among those with the most successes) and the ratio of medians (ours / HPP's
best; below 1 is faster).

    python benchmarks/bench_planning.py [--runs 20] [--timeout 60] [--problems ur3_box_table ur3_spheres]
                                        [--planners sequence rrt] [--hpp-peer DIR] [--no-hpp]
                                        [--security-margin M]

Runs are in one process, seeds 1..runs; a run depends only on its seed (OMPL's
generator is reseeded at each plan, ``planning/leaves/ompl.py``). With
``--chunk K`` ours and HPP's alternate every K seeds, so that a change of the machine's
load during the benchmark falls on both sides alike (the ratios of a loaded machine are
otherwise those of two different loads).
HPP: ``HPP_VENV`` (default ``~/.cache/manip-peers/hpp``) must hold the HPP venv; the
scripts are ours (``benchmarks/hpp/``) or the HPP peer's (``--hpp-peer``), see
``hpp_runner.py``. M-RRT gets ``--timeout`` per run where its script takes one.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from hpp_runner import HPP_SETTINGS, HppScript, compare, default_peer, merged, run_hpp, time_stats, with_best
from manipulation.errors import ManipError
from manipulation.planning.planner import plan
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
# one row per problem that HPP has too: its HPP side (a script of benchmarks/hpp/ or of the peer)
HPP_SIDES = {
    "ur3_box_table": HppScript("bench_hpp_ur3_box_table.py", peer=True, timeout_flag=None),
    "ur3_spheres": HppScript("bench_hpp_ur3_spheres.py", ("--nspheres", "2"), peer=True, timeout_flag=None),
    "dual_arm_handover": HppScript("bench_hpp_dual_arm.py", ("--problem", "handover")),
    "dual_arm_carry": HppScript("bench_hpp_dual_arm.py", ("--problem", "carry")),
    # our problem lists construction-set-mrrt's states: HPP's planners on that graph too
    "construction_set": HppScript("bench_hpp_construction_set.py", ("--graph", "sequence"), peer=True, timeout_flag="--time-out"),
    "romeo_placard": HppScript("bench_hpp_romeo_placard.py", peer=True, timeout_flag="--time-out"),
}


def ours(problem: str | Path, planner: str, runs: int, timeout: float, settings: dict | None = None,
         first_seed: int = 1) -> dict:
    """A bundled problem's name or a problem file, seeds ``first_seed`` on; ``settings``:
    planner settings replacing the problem's (e.g. ``security_margin``)."""
    path = problem if isinstance(problem, Path) else PROBLEMS / f"{problem}.yaml"
    scene = build_scene(load_problem(path)).with_planner_settings(**(settings or {}))
    times, failures = [], []
    for seed in range(first_seed, first_seed + runs):
        t0 = time.monotonic()
        try:
            result = plan(scene, planner, seed, timeout)
            times.append(result.solve_s)
        except ManipError as e:
            failures.append({"seed": seed, "after_s": round(time.monotonic() - t0, 3), "error": str(e).split(".")[0]})
    return {"success": len(times), "runs": runs, "times": times, "failures": failures, **time_stats(times)}


def side_by_side(problem: str, planner: str, args, settings: dict) -> dict:
    """Our row and HPP's for ``problem``, alternating every ``args.chunk`` seeds."""
    chunk = args.chunk or args.runs
    mine, theirs, unshortened = [], {k: [] for k in HPP_SETTINGS}, []
    both = getattr(args, "shortcuts", "on") == "both"
    side = None if args.no_hpp else HPP_SIDES.get(problem)
    for first in range(1, args.runs + 1, chunk):
        n = min(chunk, args.runs + 1 - first)
        mine.append(ours(problem, planner, n, args.timeout, settings, first_seed=first))
        if both:
            unshortened.append(ours(problem, planner, n, args.timeout, {**settings, "shortcuts": False}, first_seed=first))
        if side is not None:
            for k in HPP_SETTINGS:
                theirs[k].append(run_hpp(side, planner, n, args.timeout, k, peer_dir=args.hpp_peer, first_seed=first))
    times = [t for m in mine for t in m["times"]]
    row = {"problem": problem, "planner": planner, "success": len(times), "runs": args.runs, **time_stats(times),
           "failures": [f for m in mine for f in m["failures"]]}
    if side is not None:
        row["hpp"] = with_best({k: merged(v) for k, v in theirs.items()})
        row.update(compare(row, row["hpp"]))
    if both:
        bare = [t for m in unshortened for t in m["times"]]
        row["without_shortcuts"] = {"success": len(bare), "runs": args.runs, **time_stats(bare),
                                    "failures": [f for m in unshortened for f in m["failures"]]}
        if side is not None:
            row["without_shortcuts"].update(compare(row["without_shortcuts"], row["hpp"]))
    if side is not None:
        for k in HPP_SETTINGS:
            row["hpp"][k].pop("times", None)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--problems", nargs="+", default=["ur3_box_table", "ur3_spheres", "panda_box", "dual_arm_handover", "dual_arm_carry",
                                                         "ur3_tower", "ur3_tower_unstack", "construction_set",
                                                         "pr2_boxes", "pr2_two_hand", "talos_box", "romeo_placard"])
    ap.add_argument("--planners", nargs="+", default=["sequence", "rrt"])
    ap.add_argument("--hpp-peer", type=Path, default=default_peer(), help="folder of the HPP peer scripts")
    ap.add_argument("--no-hpp", action="store_true")
    ap.add_argument("--security-margin", type=float, default=None, help="planner.security_margin (m); the problem's when omitted")
    ap.add_argument("--shortcuts", choices=["on", "off", "both"], default="on",
                    help="planner.shortcuts: on (the product's default), off (our paths as the searches find them, as "
                         "HPP's solve() returns its own: its path optimizers are no part of solve()), or both in the "
                         "same alternating run (the row's 'without_shortcuts')")
    ap.add_argument("--leaf-planner", choices=["ompl", "builtin"], default=None,
                    help="planner.leaf_planner; the problem's (ompl) when omitted")
    ap.add_argument("--chunk", type=int, default=None, help="alternate ours and HPP's every CHUNK seeds (default: all ours, then HPP's)")
    args = ap.parse_args()
    settings = {k: v for k, v in (("security_margin", args.security_margin), ("leaf_planner", args.leaf_planner)) if v is not None}
    if args.shortcuts == "off":
        settings["shortcuts"] = False
    for problem in args.problems:
        for planner in args.planners:
            print(json.dumps(side_by_side(problem, planner, args, settings)), flush=True)


if __name__ == "__main__":
    main()
