#!/usr/bin/env python
"""Cost of the path validators' collision and distance queries, on the configurations a
plan queries them at, with the alternatives that could cut the work per query.

usage: python benchmarks/bench_collision_queries.py [--problems romeo_placard ur3_box_table]
           [--seeds 3] [--planner sequence] [--out FILE]

Each problem is planned for seeds 1..``--seeds`` (after one plan not recorded: set-up and
first-use caches) while the configurations of every ``CollisionChecker.is_collision_free``
and ``ContinuousValidator._distances`` call are recorded. They are replayed (best of 3
passes, wall clock per query, microseconds) with:

- collision checks of the busiest checker: pinocchio's pairwise loop over the active pairs
  (``computeCollisions`` on the geometry model) against the broad phase the checker uses
  (``BroadPhaseManager``, sweep and prune), with the number of answers that differ;
- distance queries of the busiest continuous validator: every active pair
  (``computeDistances``) against a bounding-sphere lower bound that certifies the far pairs
  (spheres about each geometry's joint from the forward kinematics, vectorized in numpy) and
  a query of the pairs it does not certify only (``setActiveCollisionPairs``), with the
  smallest margin ``true distance - bound`` seen (non-negative: the bound is sound) and the
  share of pairs it certifies.

prints one JSON line per problem and appends it to ``--out`` when given.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.planning.planner import plan
from manipulation.planning.validation import segment
from manipulation.scene import CollisionChecker, build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def per_query_us(f, qs: list[np.ndarray], passes: int = 3) -> float:
    best = np.inf
    for _ in range(passes):
        t = time.perf_counter()
        for q in qs:
            f(q)
        best = min(best, time.perf_counter() - t)
    return best / len(qs) * 1e6


def record(problem: str, planner: str, seeds: int):
    """Per checker and per continuous validator, the configurations queried in the plans."""
    scene = build_scene(load_problem(PROBLEMS / f"{problem}.yaml"))
    plan(scene, planner, 0, 60)
    checks, distances, owner = collections.defaultdict(list), collections.defaultdict(list), {}
    free, dist = CollisionChecker.is_collision_free, segment.ContinuousValidator._distances

    def free_rec(self, q):
        checks[id(self)].append(q.copy())
        owner[id(self)] = self
        return free(self, q)

    def dist_rec(self, q, *need):
        distances[id(self)].append(q.copy())
        owner[id(self)] = self
        return dist(self, q, *need)

    CollisionChecker.is_collision_free, segment.ContinuousValidator._distances = free_rec, dist_rec
    try:
        for seed in range(1, seeds + 1):
            plan(scene, planner, seed, 60)
    finally:
        CollisionChecker.is_collision_free, segment.ContinuousValidator._distances = free, dist
    busiest = lambda rec: owner[max(rec, key=lambda k: len(rec[k]))] if rec else None
    return busiest(checks), checks, busiest(distances), distances


def collision_row(c: CollisionChecker, qs: list[np.ndarray]) -> dict:
    pairwise = lambda q: not pin.computeCollisions(c.model, c.data, c.geom, c.gdata, q, True)
    differ = sum(pairwise(q) != c.is_collision_free(q) for q in qs)
    return {"checks": len(qs), "active_pairs": int(np.sum(c.gdata.activeCollisionPairs)),
            "free_share": float(np.mean([pairwise(q) for q in qs])),
            "pairwise_us": per_query_us(pairwise, qs), "broad_phase_us": per_query_us(c.is_collision_free, qs),
            "broad_phase_used": c._broad is not None, "answers_differ": int(differ)}


def sphere_bound(v: segment.ContinuousValidator):
    """``q -> lower bounds`` of the active pairs' distances: each geometry inside the sphere
    about its local box's centre that holds the box, placed by its joint."""
    c, geom = v.checker, v.checker.geom
    centres, radii = [], []
    for go in geom.geometryObjects:
        go.geometry.computeLocalAABB()
        centres.append(go.placement.act(np.asarray(go.geometry.aabb_center)))
        radii.append(go.geometry.aabb_radius)
    joints, radii = [go.parentJoint for go in geom.geometryObjects], np.array(radii)
    a, b = v._a, v._b

    def lower(q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(c.model, c.data, q)
        w = np.array([c.data.oMi[j].act(x) for j, x in zip(joints, centres)])
        return np.linalg.norm(w[a] - w[b], axis=1) - radii[a] - radii[b]
    return lower


def distance_row(v: segment.ContinuousValidator, qs: list[np.ndarray]) -> dict:
    c, geom = v.checker, v.checker.geom
    lower = sphere_bound(v)
    slack, certified = np.inf, []
    for q in qs:
        d, lb = v._distances(q), lower(q)
        slack = min(slack, float(np.min(d - lb)))
        certified.append(float(np.mean(lb > 0.0)))
    active = np.asarray(c.gdata.activeCollisionPairs, dtype=bool).copy()
    n = len(geom.geometryObjects)

    def near_only(q: np.ndarray) -> np.ndarray:
        lb = lower(q)
        near = lb <= 0.0
        m = np.zeros((n, n), dtype=bool)
        m[v._a[near], v._b[near]] = True
        c.gdata.setActiveCollisionPairs(geom, m, True)
        pin.computeDistances(c.model, c.data, c.geom, c.gdata, q)
        lb[near] = [v._results[i].min_distance for i in np.flatnonzero(near)]
        return lb
    try:
        row = {"queries": len(qs), "active_pairs": len(v._results),
               "all_pairs_us": per_query_us(lambda q: v._distances(q), qs),
               "sphere_bound_us": per_query_us(lower, qs),
               "bound_then_near_pairs_us": per_query_us(near_only, qs),
               "certified_share": float(np.mean(certified)), "min_distance_minus_bound": slack}
    finally:
        c.set_active_pairs(active)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", nargs="+", default=["romeo_placard", "ur3_box_table"])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--planner", default="sequence")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    for problem in args.problems:
        checker, checks, validator, distances = record(problem, args.planner, args.seeds)
        row = {"benchmark": "collision_queries", "problem": problem, "planner": args.planner,
               "seeds": args.seeds, "load_average": os.getloadavg()[0]}
        if checker is not None:
            row["collision"] = collision_row(checker, checks[id(checker)][:3000])
        if validator is not None:
            row["distance"] = distance_row(validator, distances[id(validator)][:2000])
        line = json.dumps(row)
        print(line, flush=True)
        if args.out:
            with args.out.open("a") as f:
                f.write(line + "\n")


if __name__ == "__main__":
    main()
