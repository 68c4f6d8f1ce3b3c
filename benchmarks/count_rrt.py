#!/usr/bin/env python
"""What the ``rrt`` planner spends per plan, counted: iterations, nodes, extensions (along
a loop or a waypoint chain) and how many fail, connections on a shared leaf and across a
chain and how many fail, projections and how many fail, distance queries (whole and
refreshes of a few pairs) and how many times each kind of transition was drawn. One JSON
line per seed, then the medians (``"seed": "median"``); HPP's side reports its roadmap's
nodes per run (``benchmarks/hpp/``).

    python benchmarks/count_rrt.py --problem dual_arm_handover [--seeds 1 10] [--shortcuts on|off]

The counts come from wrappers around the planner's methods (the plans are the same; the
times printed are CPU seconds with the wrappers' overhead).
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import time
from collections import Counter
from pathlib import Path

from manipulation.planning import problem as planning_problem
from manipulation.planning.planner import plan
from manipulation.planning.planners import rrt
from manipulation.planning.validation import segment
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
COUNTED = {  # what each wrapped method is: it failed when it returns None (or (None, ...))
    rrt.ManipulationRRT: {"_extend": "extensions", "_extend_loop": "loop_extensions", "_extend_chain": "chain_extensions",
                          "_connect_on_leaf": "connections_on_leaf", "_connect_across": "connections_across",
                          "_chain_between": "chains_between_trees"},
    planning_problem.PlanningProblem: {"project": "projections", "connect": "leaf_moves"},
}


def _counted(counts: Counter, f, name: str, failures: bool):
    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        counts[name] += 1
        out = f(*args, **kwargs)
        if failures and (out is None or (isinstance(out, tuple) and out and out[0] is None)):
            counts[name + "_failed"] += 1
        return out
    return wrapper


def instrument(counts: Counter) -> None:
    """Wrap the counted methods, the validators' distance queries and the rrt's choice of
    transition so that they add to ``counts``."""
    for cls, names in COUNTED.items():
        for method, name in names.items():
            setattr(cls, method, _counted(counts, getattr(cls, method), name, True))
    for cls in (c for c in vars(segment).values() if isinstance(c, type)):
        for method, name in (("_distances", "distance_queries"), ("_refresh", "distance_refreshes")):
            if method in vars(cls):
                setattr(cls, method, _counted(counts, getattr(cls, method), name, False))
    select, solve = rrt.ManipulationRRT._select, rrt.ManipulationRRT.solve

    def counted_select(self, state):
        e = select(self, state)
        counts["drawn_" + ("loop" if e.is_loop else e.direction)] += 1
        return e

    def counted_solve(self, progress=None):
        try:
            return solve(self, progress)
        finally:
            counts["iterations"] += self.pp.diagnostics.iterations
            counts["nodes"] += self.pp.diagnostics.nodes

    rrt.ManipulationRRT._select, rrt.ManipulationRRT.solve = counted_select, counted_solve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problem", required=True, help="a bundled problem's name")
    ap.add_argument("--seeds", type=int, nargs=2, default=(1, 10), metavar=("FIRST", "LAST"))
    ap.add_argument("--shortcuts", choices=["on", "off"], default="off")
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args()
    counts: Counter = Counter()
    instrument(counts)
    scene = build_scene(load_problem(PROBLEMS / f"{args.problem}.yaml")).with_planner_settings(shortcuts=args.shortcuts == "on")
    rows = []
    for seed in range(args.seeds[0], args.seeds[1] + 1):
        counts.clear()
        t0 = time.process_time()
        plan(scene, "rrt", seed, args.timeout)
        rows.append({"seed": seed, "cpu_s": round(time.process_time() - t0, 3), **dict(sorted(counts.items()))})
        print(json.dumps(rows[-1]), flush=True)
    keys = sorted({k for r in rows for k in r} - {"seed"})
    print(json.dumps({"problem": args.problem, "seed": "median", **{k: statistics.median(r.get(k, 0) for r in rows) for k in keys}}))


if __name__ == "__main__":
    main()
