#!/usr/bin/env python
"""Minimum clearance along the transit and transfer motions of plans of the bundled
problems, and the planning time, with the problem's ``planner.security_margin`` or
another one.

Prints one JSON line per (problem, planner): over seeds 1..runs, the smallest distance
(on the meshes) between two bodies that move relative to each other along a loop
transit or transfer segment (the pairs that ``planning.clearance.pair_margins`` gives a
margin), the pair
and seed where it occurs, and the median and max solve time.

    python benchmarks/bench_clearance.py [--runs 5] [--margin M] [--problems ...] [--planners sequence rrt]
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.errors import ManipError
from manipulation.graph import compile_graph
from manipulation.planning.validation.clearance import pair_margins, with_security_margin
from manipulation.planning.plan_file import Plan
from manipulation.planning.planner import plan
from manipulation.planning.validation.segment import SegmentValidator, with_convex_hulls
from manipulation.scene import Scene, build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _distances(checker, q: np.ndarray) -> np.ndarray:
    pin.computeDistances(checker.model, checker.data, checker.geom, checker.gdata, q)
    return np.array([r.min_distance for r in checker.gdata.distanceResults])


def loop_clearance(scene: Scene, graph, result: Plan) -> tuple[float, str]:
    """The smallest distance (meshes) of a margin pair along the transit and transfer
    segments of ``result``, and the pair, sampled so that no body point moves more than
    ``collision_step`` between two samples. Convex hulls first: a hull distance is a lower
    bound of the mesh one, so the meshes are measured only where the hulls come closer
    than the smallest distance found so far."""
    meshes = SegmentValidator(scene, scene.problem.planner.collision_step)
    hulls = SegmentValidator(with_convex_hulls(scene), scene.problem.planner.collision_step)
    static = ~np.asarray(meshes.checker.gdata.activeCollisionPairs, dtype=bool)
    geom = scene.geom
    best, where = np.inf, ""
    for seg in result.segments:
        mask = (pair_margins(scene, graph, seg.transition, 1.0) > 0) & ~static
        if not mask.any():
            continue
        for v in (meshes, hulls):
            v.checker.set_active_pairs(mask)
        w = seg.waypoints
        for a, b in zip(w[:-1], w[1:]):
            n = meshes.intervals(a, b)
            for k in range(n + 1):
                q = pin.interpolate(scene.model, a, b, k / n)
                if np.where(mask, _distances(hulls.checker, q), np.inf).min() >= best:
                    continue
                d = np.where(mask, _distances(meshes.checker, q), np.inf)
                i = int(np.argmin(d))
                if d[i] < best:
                    p = geom.collisionPairs[i]
                    best = float(d[i])
                    where = f"{geom.geometryObjects[p.first].name} <-> {geom.geometryObjects[p.second].name}"
    return best, where


def measure(problem: str, planner: str, runs: int, timeout: float, margin: float | None) -> dict:
    scene = build_scene(load_problem(PROBLEMS / f"{problem}.yaml"))
    scene = scene if margin is None else with_security_margin(scene, margin)
    graph = compile_graph(scene)
    times, failures, closest = [], [], (np.inf, "", -1)
    for seed in range(1, runs + 1):
        try:
            result = plan(scene, planner, seed, timeout)
        except ManipError as e:
            failures.append({"seed": seed, "error": str(e).split(".")[0]})
            continue
        times.append(result.solve_s)
        d, pair = loop_clearance(scene, graph, result)
        if d < closest[0]:
            closest = (d, pair, seed)
    return {
        "problem": problem, "planner": planner, "security_margin": scene.problem.planner.security_margin,
        "success": len(times), "runs": runs,
        "min_clearance_m": round(closest[0], 5) if np.isfinite(closest[0]) else None,
        "pair": closest[1], "seed": closest[2],
        "median_s": round(statistics.median(times), 4) if times else None,
        "max_s": round(max(times), 4) if times else None,
        "failures": failures,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--margin", type=float, default=None, help="planner.security_margin (m); the problem's when omitted")
    ap.add_argument("--problems", nargs="+", default=["ur3_box_table", "ur3_spheres", "panda_box", "dual_arm_handover"])
    ap.add_argument("--planners", nargs="+", default=["sequence"])
    args = ap.parse_args()
    for problem in args.problems:
        for planner in args.planners:
            print(json.dumps(measure(problem, planner, args.runs, args.timeout, args.margin)), flush=True)


if __name__ == "__main__":
    main()
