#!/usr/bin/env python
"""Projection speed and success on each state of ur3-spheres, side by side with HPP's
``peers/hpp/bench_hpp_projection.py`` (same random configurations for the same seed, or
the same ``--configs`` file).

usage: python benchmarks/bench_projection.py [--n 2000] [--seed 1] [--configs Q.npy]
                                             [--save-configs Q.npy] [--via constraints|graph]
prints one JSON line per state: {state, n, success_rate, t_median_us, t_p95_us, iterations_median}

The states are built here from ``manipulation.constraints`` directly, the way HPP's graph
builds them for this problem (HPP's names): placements explicit (the pose on the ground
read from the configuration being projected) except for the object the gripper
approaches (it may slide on the ground: implicit), the 5-D grasp of a symmetric handle,
the pregrasp and the preplacement implicit.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from manipulation.constraints import (
    ConstraintSet,
    ConvexPolygon,
    ExplicitPlacement,
    Implicit,
    Placement,
    grasp,
    pregrasp,
    preplacement,
)
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "ur3_spheres.yaml"
PREPLACEMENT_DISTANCE = 0.05  # HPP's factory default


def polygon(surface) -> ConvexPolygon:
    return ConvexPolygon(surface.frame_id, surface.vertices, surface.normal, surface.name)


def states(scene) -> dict[str, ConstraintSet]:
    model = scene.model
    ground = [polygon(scene.surfaces["ground/top"])]
    gripper = scene.grippers["ur3/gripper"]
    out: dict[str, ConstraintSet] = {}

    def place(o: str) -> ExplicitPlacement:
        return ExplicitPlacement(model, [polygon(scene.surfaces[f"{o}/bottom"])], ground, name=f"place_{o}")

    def grasp_of(o: str) -> Implicit:
        h = scene.handles[f"{o}/handle"]
        return Implicit.equal_to_zero(grasp(model, gripper.frame_id, h.frame_id, mask=h.mask,
                                            name=f"{gripper.name} grasps {h.name}"))

    objs = ("sphere0", "sphere1")
    p = {o: place(o) for o in objs}
    out["free"] = ConstraintSet(model, [], list(p.values()), rhs_from_input=[x.name for x in p.values()])
    for o in objs:
        other = [x for x in objs if x != o][0]
        h = scene.handles[f"{o}/handle"]
        g = grasp_of(o)
        out[f"{gripper.name} grasps {h.name}"] = ConstraintSet(
            model, [g], [p[other]], rhs_from_input=[p[other].name])
        c = h.clearance + gripper.clearance
        pg = Implicit.equal_to_zero(pregrasp(model, gripper.frame_id, h.frame_id, c, mask=h.mask,
                                             name=f"{gripper.name} pregrasps {h.name}"))
        # the grasped object's placement stays implicit: on a state (not a leaf) the
        # sphere may slide on the ground towards the gripper, as in HPP
        pl = Implicit.equal_to_zero(Placement(
            model, [polygon(scene.surfaces[f"{o}/bottom"])], ground, name=f"place_{o}"))
        out[f"{gripper.name} > {h.name} | f_pregrasp"] = ConstraintSet(
            model, [pg, pl], [p[other]], rhs_from_input=[p[other].name])
        out[f"{gripper.name} > {h.name} | f_intersec"] = ConstraintSet(
            model, [g, pl], [p[other]], rhs_from_input=[p[other].name])
        pre = Implicit.equal_to_zero(preplacement(
            model, [polygon(scene.surfaces[f"{o}/bottom"])], ground, PREPLACEMENT_DISTANCE, name=f"preplace_{o}"))
        out[f"{gripper.name} > {h.name} | f_preplace"] = ConstraintSet(
            model, [g, pre], [p[other]], rhs_from_input=[p[other].name])
    return out


def shoot(rng: np.random.Generator) -> np.ndarray:
    """HPP's script's sampler, draw for draw."""
    lo = np.array([-np.pi, -np.pi, -2.6, -2 * np.pi, -2 * np.pi, -2 * np.pi])
    hi = np.array([4.0, 0.0, 2.6, 2 * np.pi, 2 * np.pi, 2 * np.pi])
    q = list(rng.uniform(lo, hi))
    for _ in range(2):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        q += list(rng.uniform([-0.4, -0.4, 0.0], [0.4, 0.4, 0.4])) + list(quat)
    return np.array(q)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--configs", help="an (n, 20) .npy array of configurations to project")
    ap.add_argument("--save-configs", help="write the configurations used to this .npy file")
    ap.add_argument("--via", choices=("constraints", "graph"), default="constraints",
                    help="states built here (default) or by the compiled graph through "
                         "manipulation.planning.numerical")
    a = ap.parse_args()
    scene = build_scene(load_problem(PROBLEM))
    rng = np.random.default_rng(a.seed)
    Q = list(np.load(a.configs)) if a.configs else [shoot(rng) for _ in range(a.n)]
    if a.save_configs:
        np.save(a.save_configs, np.array(Q))
    if a.via == "graph":
        from manipulation.graph import compile_graph
        from manipulation.planning.numerical import GraphConstraints

        graph = compile_graph(scene)
        gc = GraphConstraints.of(scene, graph)
        sets = {s.name: gc.state(s.name) for s in graph.states}
    else:
        sets = states(scene)
    for name, cs in sets.items():
        ok, ts, its = 0, [], []
        for q in Q:
            t0 = time.perf_counter()
            res = cs.project(q)
            ts.append(time.perf_counter() - t0)
            ok += res.success
            its.append(res.iterations)
        ts = np.array(ts) * 1e6
        print(json.dumps(dict(peer="manip", via=a.via, problem="ur3_spheres", state=name, n=len(Q),
                              success_rate=round(ok / len(Q), 4),
                              t_median_us=round(float(np.median(ts)), 1),
                              t_p95_us=round(float(np.percentile(ts, 95)), 1),
                              iterations_median=float(np.median(its)))), flush=True)


if __name__ == "__main__":
    main()
