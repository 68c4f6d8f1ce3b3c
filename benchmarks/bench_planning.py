#!/usr/bin/env python
"""Planning time of both planners on the bundled problems, side by side with HPP's
M-RRT and StatesPathFinder on the same problems in the same run (``peers/hpp``).

Prints one JSON line per (problem, planner): successes out of the runs, median and max
solve time (planner only, from the projected start to the last segment, shortcuts
included; time parameterization excluded), and, where HPP has the problem, HPP's figures
and the ratio of medians (ours / HPP's; below 1 is faster).

    python benchmarks/bench_planning.py [--runs 20] [--timeout 60] [--problems ur3_box_table ur3_spheres]
                                        [--planners sequence rrt] [--hpp-peer DIR] [--no-hpp]
                                        [--security-margin M]

Runs are in one process, seeds 1..runs; a run depends only on its seed.
HPP: ``HPP_VENV`` (default ``~/.cache/manip-peers/hpp``) must hold the peer venv
(``setup.sh`` there); its scripts print a ``SUMMARY`` line that is parsed here.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

from manipulation.errors import ManipError
from manipulation.planning.planner import plan
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
# our problem -> (HPP script, extra arguments)
HPP_SCRIPTS = {
    "ur3_box_table": ("bench_hpp_ur3_box_table.py", []),
    "ur3_spheres": ("bench_hpp_ur3_spheres.py", ["--nspheres", "2"]),
    "romeo_placard": ("bench_hpp_romeo_placard.py", []),
}
TAKES_TIME_OUT = {"bench_hpp_romeo_placard.py"}  # M-RRT stops at --time-out there
HPP_PLANNER = {"sequence": "spf", "rrt": "mrrt"}


def ours(problem: str, planner: str, runs: int, timeout: float, settings: dict) -> dict:
    """``settings``: planner settings replacing the problem's (e.g. ``security_margin``)."""
    scene = build_scene(load_problem(PROBLEMS / f"{problem}.yaml")).with_planner_settings(**settings)
    times, failures = [], []
    for seed in range(1, runs + 1):
        t0 = time.monotonic()
        try:
            result = plan(scene, planner, seed, timeout)
            times.append(result.solve_s)
        except ManipError as e:
            failures.append({"seed": seed, "after_s": round(time.monotonic() - t0, 3), "error": str(e).split(".")[0]})
    return {
        "success": len(times), "runs": runs,
        "median_s": round(statistics.median(times), 4) if times else None,
        "max_s": round(max(times), 4) if times else None,
        "failures": failures,
    }


def hpp(problem: str, planner: str, runs: int, peer: Path, venv: Path, timeout: float) -> dict | None:
    if problem not in HPP_SCRIPTS:
        return None
    script, extra = HPP_SCRIPTS[problem]
    if script in TAKES_TIME_OUT and planner == "rrt":
        extra = [*extra, "--time-out", str(timeout)]
    cmd = [str(venv / "bin" / "python"), str(peer / script), "--seed", "1", "--runs", str(runs),
           "--planner", HPP_PLANNER[planner], *extra]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=3600, cwd=peer).stdout
    except (OSError, subprocess.TimeoutExpired) as e:
        return {"error": str(e)}
    line = next((x for x in out.splitlines() if x.startswith("SUMMARY ")), None)
    if line is None:
        return {"error": "no SUMMARY line", "tail": out[-300:]}
    s = json.loads(line[len("SUMMARY "):])
    return {"success_rate": s.get("success_rate"), "median_s": s.get("t_median"), "max_s": s.get("t_max")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--problems", nargs="+", default=["ur3_box_table", "ur3_spheres", "panda_box", "dual_arm_handover", "dual_arm_carry",
                                                      "pr2_boxes", "talos_box", "romeo_placard"])
    ap.add_argument("--planners", nargs="+", default=["sequence", "rrt"])
    ap.add_argument("--hpp-peer", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "peers" / "hpp")
    ap.add_argument("--no-hpp", action="store_true")
    ap.add_argument("--security-margin", type=float, default=None, help="planner.security_margin (m); the problem's when omitted")
    ap.add_argument("--leaf-planner", choices=["ompl", "builtin"], default=None,
                    help="planner.leaf_planner; the problem's (ompl) when omitted")
    args = ap.parse_args()
    settings = {k: v for k, v in (("security_margin", args.security_margin), ("leaf_planner", args.leaf_planner)) if v is not None}
    venv = Path(os.environ.get("HPP_VENV", Path.home() / ".cache" / "manip-peers" / "hpp"))
    for problem in args.problems:
        for planner in args.planners:
            row = {"problem": problem, "planner": planner, **ours(problem, planner, args.runs, args.timeout, settings)}
            peer = None if args.no_hpp else hpp(problem, planner, args.runs, args.hpp_peer, venv, args.timeout)
            if peer is not None:
                row["hpp"] = peer
                if row["median_s"] and peer.get("median_s"):
                    row["ratio_median"] = round(row["median_s"] / peer["median_s"], 2)
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
