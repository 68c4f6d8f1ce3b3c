#!/usr/bin/env python
"""Recovery measured: the four scenarios of docs/recovery.md on one problem, each trial
run open loop, with vision, and with vision and recovery on the same draws.

usage: python benchmarks/bench_recovery.py PROBLEM.yaml [--trials 5] [--first 0] [--modes open_loop,vision,recovery]
                                          [--scenarios perturbed,pushed,dropped,hidden]
                                          [--seed 1] [--jobs 2] [-o OUT.jsonl]
       python benchmarks/bench_recovery.py --table OUT.jsonl...
The first form prints one JSON line per trial (with its "scenario") and writes them to
OUT.jsonl; the second prints the markdown table of docs/recovery.md from such files. A
recovery run that stopped with an object on no support of the problem at the end (the
simulator's truth: ``off_support``), or whose grasps ``grasp_reach.py`` proves out of
the arm's reach (``unreachable_grasp``), is a draw whose goal is infeasible: the table
gives the success rate over every draw and over the feasible ones.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

SCENARIOS = {  # name -> (--perturb-range, --disturb-range)
    "perturbed 20 cm / 90 deg before the run": ("0.20,90deg", ()),
    "pushed up to 10 cm / 30 deg during the approach": ("0,0deg", ("push:0.10,30deg@approach",)),
    "dropped during the transfer": ("0,0deg", ("drop@transfer",)),
    "marker hidden 2 s during the approach": ("0,0deg", ("occlude:2@approach",)),
}
MODES = ("open_loop", "vision", "recovery")


def run(problem: str, trials: int, first: int, seed: int, jobs: int, out: Path | None, modes: tuple[str, ...] = MODES,
        scenarios: tuple[str, ...] = ()) -> None:
    """``scenarios``: the first words of the scenarios to run (all if empty)."""
    from manipulation.simulation import build_mujoco_model  # noqa: F401  (first: sets MUJOCO_GL)
    from manipulation.execution import classify, parse_range
    from manipulation.execution.bench import draw_trials, trial_lines
    from manipulation.parallel import Workers
    from manipulation.execution.disturbance import parse_disturbance_range, segment_windows
    from manipulation.graph import compile_graph
    from manipulation.planning.planner import plan as run_planner
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    scene = build_scene(load_problem(problem))
    plan = run_planner(scene, scene.problem.planner.planner, seed, scene.problem.planner.timeout)
    roles = classify(compile_graph(scene), scene, plan)
    windows = segment_windows(scene, roles, plan)
    lines = []
    for name, (perturb, disturb) in SCENARIOS.items():
        if scenarios and name.split()[0] not in scenarios:
            continue
        shift, turn = parse_range(perturb)
        draws = draw_trials(scene.objects, trials, shift, turn, seed, modes,
                            tuple(parse_disturbance_range(d) for d in disturb), windows, first)

        def emit(line: dict, name: str = name) -> None:
            line = {"problem": scene.problem.name, "scenario": name, **line}
            lines.append(line)
            print(json.dumps(line), flush=True)

        for line in trial_lines(scene, plan, roles, draws, Workers(jobs, None)):
            emit(line)
    if out is not None:
        from manipulation.io import write_atomic

        write_atomic(out, "".join(json.dumps(x) + "\n" for x in lines))


def table(paths: list[str]) -> str:
    """Success per mode, the recoveries' causes and their median added time."""
    rows = [json.loads(x) for p in paths for x in Path(p).read_text().splitlines() if x.startswith("{")]
    rows = [r for r in rows if "scenario" in r]
    out = ["| problem | scenario | open loop | vision | vision + recovery | vision + recovery, feasible draws | "
           "recoveries (cause: count) | median added time per recovery | failures with recovery |",
           "|---|---|---|---|---|---|---|---|---|"]
    for problem in dict.fromkeys(r["problem"] for r in rows):
        for scenario in dict.fromkeys(r["scenario"] for r in rows if r["problem"] == problem):
            mine = [r for r in rows if r["problem"] == problem and r["scenario"] == scenario]
            cells = []
            for mode in MODES:
                m = [r for r in mine if r["mode"] == mode]
                cells.append(f"{sum(r['success'] for r in m)} / {len(m)}")
            rec = [r for r in mine if r["mode"] == "recovery"]
            # a run stopped with an object on no support (bench.off_every_support) or whose
            # grasps grasp_reach.py proves impossible: the draw's goal is infeasible for the
            # problem; lines from before the oracles have no key
            feasible = [r for r in rec if not r.get("off_support") and not r.get("unreachable_grasp")]
            cells.append(f"{sum(r['success'] for r in feasible)} / {len(feasible)}" if rec else "-")
            causes: dict[str, int] = {}
            added = []
            for r in rec:
                for x in r["recoveries"]:
                    causes[x["cause"]] = causes.get(x["cause"], 0) + 1
                    if x["outcome"] in ("replanned", "resumed"):
                        added.append(x["added_s"])
            failed: dict[str, int] = {}
            for r in rec:
                if not r["success"]:
                    why = r["failure"]["reason"] if r["failure"] else "off_goal"
                    failed[why] = failed.get(why, 0) + 1
            out.append(f"| {problem} | {scenario} | " + " | ".join(cells) + " | "
                       + (", ".join(f"{k}: {v}" for k, v in sorted(causes.items())) or "none") + " | "
                       + (f"{np.median(added):.2f} s" if added else "-") + " | "
                       + (", ".join(f"{k}: {v}" for k, v in sorted(failed.items())) or "none") + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("problem", nargs="?")
    p.add_argument("--trials", type=int, default=5)
    p.add_argument("--first", type=int, default=0, help="index of the first trial (trial k draws with seed + k)")
    p.add_argument("--modes", default=",".join(MODES), help="comma-separated among " + ", ".join(MODES))
    p.add_argument("--scenarios", default="", help="comma-separated first words of the scenarios (default: all)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("-o", "--output", type=Path)
    p.add_argument("--table", nargs="+")
    args = p.parse_args(argv)
    if args.table:
        print(table(args.table))
    elif args.problem:
        run(args.problem, args.trials, args.first, args.seed, args.jobs, args.output, tuple(args.modes.split(",")),
            tuple(x for x in args.scenarios.split(",") if x))
    else:
        p.error("give a problem file, or --table with result files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
